"""The one solver registry: `register` (class decorator), `get_solver`, `registered`, `available`.

Every module of `camplan.solvers` that does not start with an underscore is imported on first
use (`discover`) and registers its solvers; a module that fails to import disables only its
own solvers (`available` says why).
"""

from __future__ import annotations

import importlib
import pkgutil

from camplan.solvers.base import STATUSES, Solver

__all__ = ["available", "discover", "get_solver", "register", "registered"]

_REGISTRY: dict[str, type[Solver]] = {}
_BROKEN_MODULES: dict[str, str] = {}
_discovered = False


def register(cls: type[Solver]) -> type[Solver]:
    """Class decorator: make a `Solver` subclass available by its ``name``."""
    if not (isinstance(cls, type) and issubclass(cls, Solver)):
        raise TypeError("register() decorates Solver subclasses")
    if not cls.name:
        raise ValueError(f"{cls.__name__} needs a non-empty name")
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        existing = _REGISTRY[cls.name]
        if (existing.__module__, existing.__qualname__) != (cls.__module__, cls.__qualname__):
            raise ValueError(f"solver name {cls.name!r} is already registered by "
                             f"{existing.__module__}.{existing.__qualname__}")
    unknown = set(cls.status_map.values()) - set(STATUSES)
    if unknown:
        raise ValueError(f"{cls.__name__}.status_map maps to unknown statuses {sorted(unknown)}")
    _REGISTRY[cls.name] = cls
    return cls


def discover() -> None:
    """Import every public module (and subpackage) of `camplan.solvers` once, so that their
    solvers register."""
    global _discovered
    if _discovered:
        return
    _discovered = True
    package = importlib.import_module("camplan.solvers")
    for module in pkgutil.iter_modules(package.__path__):
        if module.name.startswith("_"):
            continue
        try:
            importlib.import_module(f"camplan.solvers.{module.name}")
        except Exception as error:  # a broken module must not take the other solvers down
            _BROKEN_MODULES[module.name] = f"{type(error).__name__}: {error}"


def registered() -> list[str]:
    """Names of all registered solvers, sorted."""
    discover()
    return sorted(_REGISTRY)


def available() -> dict[str, tuple[bool, str]]:
    """For every solver: (can it run here, why not). Modules that failed to import appear as
    ``"<module> (module)"`` entries."""
    discover()
    status = {name: _REGISTRY[name].is_available() for name in sorted(_REGISTRY)}
    for module, error in _BROKEN_MODULES.items():
        status[f"{module} (module)"] = (
            False, f"camplan.solvers.{module} failed to import: {error}"
        )
    return status


def get_solver(name: str) -> type[Solver]:
    """The solver class registered as ``name`` (ValueError listing the names otherwise)."""
    discover()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown solver {name!r}; registered solvers: "
                         f"{', '.join(sorted(_REGISTRY))}") from None
