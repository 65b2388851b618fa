"""Shared helpers of the benchmark scripts: Markdown tables and atomic result files."""

from __future__ import annotations

import platform
import time
from pathlib import Path

import numpy as np

from camplan.atomic import write_text

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
ENVIRONMENTS = ROOT / "environments"


def markdown_table(header: list[str], rows: list[list]) -> str:
    """A Markdown table; floats are shown with 4 significant digits."""
    def cell(value) -> str:
        if isinstance(value, float | np.floating):
            return f"{value:.4g}"
        return str(value)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def timed(function, *args, **kwargs):
    """(``function(*args, **kwargs)``, its wall seconds)."""
    started = time.perf_counter()
    value = function(*args, **kwargs)
    return value, time.perf_counter() - started


def machine() -> str:
    return (f"{platform.processor() or platform.machine()}, {platform.python_implementation()} "
            f"{platform.python_version()}, numpy {np.__version__}")


def write_result(name: str, title: str, body: str, script: str) -> Path:
    """Write ``results/NAME`` atomically with a title and the machine line; print it too.
    ``script`` is the benchmark's ``__file__``."""
    text = (f"# {title}\n\nMachine: {machine()}. Produced by "
            f"`python benchmarks/{Path(script).name}`.\n\n{body.strip()}\n")
    path = write_text(RESULTS / name, text)
    print(text)
    print(f"wrote {path}")
    return path
