"""Shared helpers of the benchmark scripts: Markdown tables, atomic result files, and parts
run in fresh processes."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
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


def machine_and_load() -> str:
    """'Machine: …; load average (1 / 5 / 15 min) when written: …' (the 5- and 15-minute
    averages cover most runs)."""
    load = " / ".join(f"{value:.1f}" for value in os.getloadavg())
    return (f"Machine: {machine()}; load average (1 / 5 / 15 min) when written: {load} on "
            f"{os.cpu_count()} cores")


def run_seconds() -> float:
    """Seconds since the benchmark imported this module (about its run time)."""
    return time.perf_counter() - STARTED


def write_result(name: str, title: str, body: str, script: str) -> Path:
    """Write ``results/NAME`` atomically with a title, `machine_and_load` and the script's run
    time; print it too. ``script`` is the benchmark's ``__file__``."""
    text = (f"# {title}\n\n{machine_and_load()}. Produced by "
            f"`python benchmarks/{Path(script).name}` in {run_seconds():.0f} s."
            f"\n\n{body.strip()}\n")
    path = write_text(RESULTS / name, text)
    print(text)
    print(f"wrote {path}")
    return path


def fresh_run(script: str, args: list[str]) -> dict:
    """Run ``python SCRIPT ARGS`` in a fresh process (its own memory and compiled state) and
    return the JSON it printed last, with the 1-minute load average before it as ``load``."""
    load = os.getloadavg()[0]
    completed = subprocess.run([sys.executable, script, *args], capture_output=True,
                               text=True, check=True)
    result = json.loads(completed.stdout.strip().splitlines()[-1])
    result["load"] = load
    return result


def fresh_part(script: str, part: str, *args) -> dict:
    """`fresh_run` of ``SCRIPT --part PART JSON(args)``. ``script`` is the benchmark's
    ``__file__``."""
    return fresh_run(script, ["--part", part, json.dumps(args)])
