"""MIN out of core: greedy's fewest cameras for a coverage p, solved from shards.

Dense room10 (the dense visibility benchmark's 3,200 cameras, one camera per location) at
target grids of growing size, each in a fresh process: the matrix built as shards of about
2²¹ pairs, then MIN (k = 1 and 2, coverage p) solved by greedy from the shards — the
reachability check (is p reachable at all?) streamed first, then the greedy and its prune,
reading one block at a time — and, where the machine has room, in memory for comparison
(same placement). Measured: the process's peak resident memory the solve adds, the blocks
read (all of them, and by the prune: the difference to a run without it), CPU seconds.

Writes ``results/min_out_of_core.md``; the 1-minute load average is recorded beside each
size (the machine is shared).

    python benchmarks/min_out_of_core.py            # 0.3, 0.2, 0.15 m grids
    python benchmarks/min_out_of_core.py --quick    # 0.4, 0.3 m
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _report import markdown_table, write_result
from scale_solvers import _dense_room10, _peak_mb, _reset_peak, _rss_mb

#: (k, coverage p) of the MIN problems solved at every size.
SETTINGS = ((1, 0.9), (2, 0.9))


def _measured(problem, **options) -> dict:
    """Greedy on ``problem``: what it found, its CPU seconds (the reachability check
    included), blocks read and the peak resident memory the call adds (MB)."""
    from camplan.solvers import solve

    _reset_peak()
    before, started = _rss_mb(), time.process_time()
    result = solve(problem, "greedy", **options)
    return {"status": result.status, "objective": result.objective,
            "cameras": int(result.chosen.size), "chosen": [int(c) for c in result.chosen],
            "cpu_seconds": time.process_time() - started,
            "blocks_read": result.info["blocks_read"], "extra_mb": _peak_mb() - before}


def part_size(spacing: float, in_memory: bool) -> dict:
    """Shards of dense room10 at ``spacing`` (m); every `SETTINGS` MIN solved from them."""
    from camplan.solvers import get_solver

    get_solver("greedy")().prepare()  # compiled before any measurement
    study = _dense_room10(spacing)
    with tempfile.TemporaryDirectory() as scratch:
        sharded = study.visibility(progress=False, shard_dir=Path(scratch) / "shards",
                                   tile_pairs=1 << 21)
        out = {"targets": sharded.shape[0], "candidates": sharded.shape[1], "nnz": sharded.nnz,
               "shards": len(sharded.manifest["shards"]),
               "problem_csr_mb": sharded.nnz * 12 / 1e6, "runs": {}}
        matrix = sharded.to_visibility() if in_memory else None
        for k, coverage in SETTINGS:
            problem = study.problem(sharded, sense="min", k=k, coverage=coverage)
            run = {"problem": repr(problem), "streamed": _measured(problem),
                   "unpruned": _measured(problem, prune=False)}
            if matrix is not None:
                run["memory"] = _measured(study.problem(matrix, sense="min", k=k,
                                                        coverage=coverage))
            out["runs"][f"k = {k}, p = {coverage:g}"] = run
    return out


def _fresh(*args) -> dict:
    """`part_size` in a fresh Python process; its JSON with the load average before it."""
    load = os.getloadavg()[0]
    completed = subprocess.run([sys.executable, __file__, "--part", json.dumps(args)],
                               capture_output=True, text=True, check=True)
    result = json.loads(completed.stdout.strip().splitlines()[-1])
    result["load"] = load
    return result


def _table(sizes: list[dict]) -> str:
    rows = []
    for size in sizes:
        for label, run in size["runs"].items():
            streamed, memory = run["streamed"], run.get("memory")
            prune = streamed["blocks_read"] - run["unpruned"]["blocks_read"]
            rows.append([f"{size['targets']:,}", f"{size['nnz']:.3g}", size["shards"],
                         f"{size['problem_csr_mb']:.0f}", f"{size['load']:.1f}", label,
                         streamed["status"], streamed["cameras"],
                         f"{run['unpruned']['cameras']} → {streamed['cameras']}",
                         streamed["blocks_read"], prune, f"{streamed['cpu_seconds']:.1f}",
                         "—" if memory is None else f"{memory['cpu_seconds']:.1f}",
                         f"{streamed['extra_mb']:.0f}",
                         "—" if memory is None else f"{memory['extra_mb']:.0f}",
                         "—" if memory is None else memory["chosen"] == streamed["chosen"]
                         and memory["status"] == streamed["status"]])
    return markdown_table(["targets M", "non-zeros", "shards", "CSR of the problem (MB)",
                           "load avg", "MIN", "status", "cameras", "prune",
                           "blocks read", "of which the prune", "CPU s out of core",
                           "CPU s in memory", "MB added out of core", "MB added in memory",
                           "same placement and status"], rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller instances")
    parser.add_argument("--part", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.part:
        print(json.dumps(part_size(*json.loads(args.part))))
        return
    spacings = [0.4, 0.3] if args.quick else [0.3, 0.2, 0.15]
    sizes = [_fresh(s, s >= 0.2) for s in spacings]
    body = [
        "Dense room10 (3,200 cameras, one per location) at several target grids, each size "
        "in a fresh process: the matrix built as shards of about 2²¹ pairs, then MIN — the "
        "fewest cameras that see a fraction p of the samples k times — solved by greedy "
        "from the shards (`study.problem(sharded, sense=\"min\", ...)`): the reachability "
        "check streamed first, then the greedy's passes and its prune, one block at a time. "
        "*Blocks read* counts blocks visited (from disk or the shard cache), *of which the "
        "prune* the difference to the same run without the prune; *prune* the cameras "
        "before → after it. *CPU s* covers the whole call, the reachability check included. "
        "*MB added* is the process's peak resident memory during the call minus its "
        "resident memory just before (peak reset first). The in-memory solve (the CSR "
        "assembled) is run for comparison only where it fits this shared machine.",
        _table(sizes),
    ]
    write_result("min_out_of_core.md", "MIN out of core: greedy from shards",
                 "\n\n".join(body), __file__)


if __name__ == "__main__":
    main()
