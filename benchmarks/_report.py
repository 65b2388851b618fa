"""Shared helpers of the benchmark scripts: Markdown tables and atomic result files."""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

from camplan.atomic import write_text

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
ENVIRONMENTS = ROOT / "environments"
#: When the benchmark imported this module (about when it started), for its run time.
STARTED = time.perf_counter()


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
    """Write ``results/NAME`` atomically with a title, the machine line, the script's run time
    and the load averages when written (the 5- and 15-minute ones cover most runs); print it.
    ``script`` is the benchmark's ``__file__``."""
    load = " / ".join(f"{value:.1f}" for value in os.getloadavg())
    text = (f"# {title}\n\nMachine: {machine()}; load average (1 / 5 / 15 min) when written: "
            f"{load} on {os.cpu_count()} cores. Produced by "
            f"`python benchmarks/{Path(script).name}` in {time.perf_counter() - STARTED:.0f} s."
            f"\n\n{body.strip()}\n")
    path = write_text(RESULTS / name, text)
    print(text)
    print(f"wrote {path}")
    return path
