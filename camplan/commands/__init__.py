"""The CLI's commands, one module each: every public module here exposes
``register(app)``, which adds its command(s) to the Typer app of `camplan.cli`."""

from __future__ import annotations

import importlib
import pkgutil

import typer


def register_all(app: typer.Typer) -> None:
    """Import every command module (cheap: heavy imports happen inside the commands) and let
    it add its commands to ``app``, in alphabetical order of the modules."""
    for module in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not module.name.startswith("_"):
            importlib.import_module(f"{__name__}.{module.name}").register(app)
