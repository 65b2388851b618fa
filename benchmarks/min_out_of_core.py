"""MIN out of core: greedy's fewest cameras for a coverage p, solved from shards.

Dense room10 (the dense visibility benchmark's 3,200 cameras, one camera per location) at
target grids of growing size: the matrix built as shards of about 2²¹ pairs, then MIN
(k = 1 and 2, coverage p) solved by greedy from the shards — the reachability check (is p
reachable at all?) streamed first, then the greedy and its prune, reading one block at a
time — through the shard cache and without it, and, where the machine has room, in memory
for comparison (same placement); every run in a fresh process. Measured: the peak resident
memory the solve adds, the blocks read (all of them, and by the prune: the difference to a
run without it), CPU seconds.

Writes ``results/min_out_of_core.md``; the 1-minute load average is recorded beside each
size (the machine is shared).

    python benchmarks/min_out_of_core.py            # 0.3, 0.2, 0.15 m grids
    python benchmarks/min_out_of_core.py --quick    # 0.4, 0.3 m
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from _report import fresh_part, markdown_table, write_result
from scale_solvers import _dense_room10, _peak_mb, _reset_peak, _rss_mb

#: (k, coverage p) of the MIN problems solved at every size.
SETTINGS = ((1, 0.9), (2, 0.9))
#: How each run reads the matrix: from the shards (the default 64 MB shard cache, or none:
#: every block read from disk each time — the streaming floor), without the prune, or the
#: CSR assembled in memory.
MODES = ("streamed", "streamed, no cache", "unpruned", "memory")


def part_build(spacing: float, folder: str) -> dict:
    """Shards of dense room10 at ``spacing`` (m) written to ``folder``; their sizes."""
    sharded = _dense_room10(spacing).visibility(progress=False, shard_dir=Path(folder),
                                                tile_pairs=1 << 21)
    return {"targets": sharded.shape[0], "candidates": sharded.shape[1], "nnz": sharded.nnz,
            "shards": len(sharded.manifest["shards"]),
            "largest_shard_nnz": max(s["nnz"] for s in sharded.manifest["shards"]),
            "problem_csr_mb": sharded.nnz * 12 / 1e6}


def part_solve(spacing: float, folder: str, k: int, coverage: float, mode: str) -> dict:
    """Greedy on the MIN problem (k, ``coverage``) of the shards in ``folder``, read as
    ``mode`` says (`MODES`): what it found, its CPU seconds (the reachability check
    included), blocks read and the peak resident memory the call adds (MB)."""
    from camplan.problems.columns import ShardColumns
    from camplan.solvers import get_solver, solve
    from camplan.visibility import ShardedMatrix

    get_solver("greedy")().prepare()  # compiled before any measurement
    study = _dense_room10(spacing)
    sharded = ShardedMatrix(Path(folder))
    matrix = sharded.to_visibility() if mode == "memory" else sharded
    problem = study.problem(matrix, sense="min", k=k, coverage=coverage)
    if mode == "streamed, no cache":
        problem = problem.replace(matrix=ShardColumns(sharded, cache_mb=0))
    _reset_peak()
    before, started = _rss_mb(), time.process_time()
    result = solve(problem, "greedy", prune=mode != "unpruned")
    return {"problem": repr(problem), "status": result.status, "objective": result.objective,
            "cameras": int(result.chosen.size), "chosen": [int(c) for c in result.chosen],
            "cpu_seconds": time.process_time() - started,
            "blocks_read": result.info["blocks_read"], "extra_mb": _peak_mb() - before}



def measure_size(spacing: float, in_memory: bool) -> dict:
    """The shards at ``spacing`` and every `SETTINGS` × `MODES` run from them, each run in
    a fresh process (so that its peak memory is its own)."""
    with tempfile.TemporaryDirectory() as scratch:
        folder = str(Path(scratch) / "shards")
        size = fresh_part(__file__, "build", spacing, folder)
        size["runs"] = {f"k = {k}, p = {coverage:g}": {
            mode: fresh_part(__file__, "solve", spacing, folder, k, coverage, mode)
            for mode in MODES if in_memory or mode != "memory"} for k, coverage in SETTINGS}
    return size


def _table(sizes: list[dict]) -> str:
    rows = []
    for size in sizes:
        for label, run in size["runs"].items():
            streamed, bare, memory = run["streamed"], run["streamed, no cache"], run.get("memory")
            prune = streamed["blocks_read"] - run["unpruned"]["blocks_read"]
            same = all(r["chosen"] == streamed["chosen"] and r["status"] == streamed["status"]
                       for r in (bare, memory) if r is not None)
            rows.append([f"{size['targets']:,}", f"{size['nnz']:.3g}", size["shards"],
                         f"{size['largest_shard_nnz']:.3g}", f"{size['problem_csr_mb']:.0f}",
                         f"{min(r['load'] for r in run.values()):.1f}–"
                         f"{max(r['load'] for r in run.values()):.1f}", label,
                         streamed["status"], streamed["cameras"],
                         f"{run['unpruned']['cameras']} → {streamed['cameras']}",
                         streamed["blocks_read"], prune, f"{streamed['cpu_seconds']:.1f}",
                         f"{bare['cpu_seconds']:.1f}",
                         "—" if memory is None else f"{memory['cpu_seconds']:.1f}",
                         f"{streamed['extra_mb']:.0f}", f"{bare['extra_mb']:.0f}",
                         "—" if memory is None else f"{memory['extra_mb']:.0f}", same])
    return markdown_table(["targets M", "non-zeros", "shards", "largest shard (non-zeros)",
                           "CSR of the problem (MB)",
                           "load avg", "MIN", "status", "cameras", "prune",
                           "blocks read", "of which the prune", "CPU s, shards",
                           "CPU s, shards without cache", "CPU s in memory",
                           "MB added, shards", "MB added, shards without cache",
                           "MB added in memory", "same placement and status"], rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller instances")
    parser.add_argument("--part", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.part:
        function = {"build": part_build, "solve": part_solve}[args.part[0]]
        print(json.dumps(function(*json.loads(args.part[1]))))
        return
    spacings = [0.4, 0.3] if args.quick else [0.3, 0.2, 0.15]
    sizes = [measure_size(s, s >= 0.2) for s in spacings]
    body = [
        "Dense room10 (3,200 cameras, one per location) at several target grids: the matrix "
        "built as shards of about 2²¹ pairs, then MIN — the "
        "fewest cameras that see a fraction p of the samples k times — solved by greedy "
        "from the shards (`study.problem(sharded, sense=\"min\", ...)`): the reachability "
        "check streamed first, then the greedy's passes and its prune, one block at a time. "
        "Every run is a fresh process. *Blocks read* counts blocks visited (from disk or "
        "the shard cache), *of which the prune* the difference to the same run without the "
        "prune; *prune* the cameras before → after it. *CPU s* covers the whole call, the "
        "reachability check included. *MB added* is the process's peak resident memory "
        "during the call minus its resident memory just before (peak reset first); "
        "*shards* read through the default 64 MB shard cache, *without cache* every block "
        "from disk each time (the streaming floor). The in-memory solve (the CSR "
        "assembled before the call) is run for comparison only where it fits this shared "
        "machine; *same* compares every run's placement and status with the shards' one.",
        _table(sizes),
    ]
    write_result("min_out_of_core.md", "MIN out of core: greedy from shards",
                 "\n\n".join(body), __file__)


if __name__ == "__main__":
    main()
