"""Scale benchmark: 1 thread vs 2 threads vs 2 Dask workers on the city generator at three sizes.

For ``environments/make_city.py`` districts of 3 × 3, 6 × 6 and 10 × 10 blocks, the visibility
matrix is built in a fresh Python process per mode: one thread, two threads, a 2-worker Dask
``LocalCluster`` (worker processes, one thread each) returning sparse blocks, and the same
cluster writing shards (each worker holds one tile's block at a time). Reported per run: wall
seconds, pairs per second, peak resident memory of the process (threads) or of each worker
(Dask; Python, numba and Embree included), bytes moved (the context broadcast to each worker
plus the blocks returned), and whether the matrix equals the 1-thread one bit for bit. The
load average before each run is recorded: the machine is shared.

The measured cost per pair (CPU seconds of the 1-thread build at the largest size) and the
per-task overhead are then extrapolated, with the formula shown, to 10^5 candidates × 10^7
targets on 100 workers. Lazy greedy, plain greedy, stochastic greedy and randgreedi solve the
largest district; and a dense room10 whose matrix exceeds each worker's memory limit is built
through shards and solved. Writes ``results/scale.md``.

    python benchmarks/scale.py            # three sizes (a few minutes on an idle machine)
    python benchmarks/scale.py --quick    # sizes 1 and 2 only
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import pickle
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _report import ENVIRONMENTS, markdown_table, write_result

#: Per-worker memory limit of the out-of-core run.
BIG_LIMIT = "500MB"
#: Pairs per tile of the out-of-core run (small tiles keep each worker's peak low).
BIG_TILE_PAIRS = 1 << 21
MODES = {"threads-1": "1 thread", "threads-2": "2 threads", "dask-2": "2 Dask workers",
         "dask-2-shards": "2 Dask workers, shards"}


def _make_city():
    spec = importlib.util.spec_from_file_location("make_city", ENVIRONMENTS / "make_city.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _digest(matrix) -> str:
    return hashlib.sha256(matrix.indptr.tobytes() + matrix.indices.tobytes()
                          + matrix.data.tobytes()).hexdigest()


def run_one(study_path: str, mode: str) -> dict:
    """One build in this (fresh) process; the numbers as a dictionary."""
    import numpy as np

    import camplan
    from camplan.visibility import visibility_matrix
    from camplan.visibility.cluster import client_from_options
    from camplan.visibility.tiles import BuildContext

    study = camplan.load_study(study_path)
    env, cands, targets = study.environment, study.candidates, study.targets
    visibility_matrix(env, cands.subset(np.arange(1)), targets, progress=False)  # warm kernels
    out: dict = {"candidates": len(cands), "targets": len(targets),
                 "pairs": len(cands) * len(targets)}
    if mode.startswith("threads"):
        workers = int(mode.split("-")[1])
        started, cpu = time.perf_counter(), time.process_time()
        vm = visibility_matrix(env, cands, targets, progress=False, workers=workers)
        out.update(seconds=time.perf_counter() - started, cpu=time.process_time() - cpu,
                   peak_mb=[resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024],
                   moved=0, tiles=vm.stats.chunks, nnz=vm.matrix.nnz, digest=_digest(vm.matrix))
        if workers == 1:
            out["solvers"] = _solvers(study.problem(vm))
        return out
    context = BuildContext(env.mesh, cands, targets, "embree", 1e-3, "binary")
    with client_from_options(workers=2) as client, tempfile.TemporaryDirectory() as scratch:
        client.wait_for_workers(2)
        shard_dir = Path(scratch) / "shards" if mode.endswith("shards") else None
        _warm_workers(client, env, cands, targets)
        started = time.perf_counter()
        vm = visibility_matrix(env, cands, targets, progress=False, client=client,
                               shard_dir=shard_dir)
        seconds = time.perf_counter() - started
        peaks = sorted(client.run(_peak_mb).values())
        if shard_dir is not None:
            vm = vm.to_visibility()
        context_bytes = len(pickle.dumps(context))
        out.update(seconds=seconds, cpu=None, peak_mb=peaks, tiles=vm.stats.chunks,
                   context_bytes=context_bytes, moved=2 * context_bytes + vm.stats.bytes_returned,
                   nnz=vm.matrix.nnz, digest=_digest(vm.matrix))
    return out


SOLVER_RUNS = {"lazy greedy": ("greedy", {}), "plain greedy": ("greedy", {"lazy": False}),
               "stochastic greedy ε = 0.01": ("stochastic-greedy", {"epsilon": 0.01}),
               "stochastic greedy ε = 0.1": ("stochastic-greedy", {"epsilon": 0.1}),
               "randgreedi, 2 parts": ("randgreedi", {"parts": 2})}


def _solvers(problem) -> dict:
    from camplan.solvers import solve

    out = {}
    for label, (solver, options) in SOLVER_RUNS.items():
        result = solve(problem, solver, seed=0, **options)
        out[label] = {"objective": result.objective, "seconds": result.seconds,
                      "evaluations": result.info.get("evaluations")}
    return out


def run_big(spacing: float) -> dict:
    """Dense room10 at ``spacing`` metres: a matrix larger than each worker's memory limit,
    built through shards on a 2-worker cluster, then solved by greedy and stochastic greedy."""

    import camplan
    from camplan.solvers import solve
    from camplan.study import Study
    from camplan.visibility import visibility_matrix
    from camplan.visibility.cluster import client_from_options

    sys.path.insert(0, str(Path(__file__).parent))
    from visibility import dense_room10

    coarse = camplan.load_study(ENVIRONMENTS / "room10.yaml")
    spec = dense_room10(coarse.spec)
    sampling = spec.targets.sampling.model_copy(update={"spacing": spacing})
    spec = spec.model_copy(update={"targets": spec.targets.model_copy(
        update={"sampling": sampling})})
    study = Study.from_spec(spec, ENVIRONMENTS, name="room10-big")
    env, cands, targets = study.environment, study.candidates, study.targets
    out: dict = {"candidates": len(cands), "targets": len(targets),
                 "pairs": len(cands) * len(targets), "memory_limit": BIG_LIMIT}
    with client_from_options(workers=2, memory_limit=BIG_LIMIT) as client, \
            tempfile.TemporaryDirectory() as scratch:
        client.wait_for_workers(2)
        _warm_workers(client, env, cands, targets)
        started = time.perf_counter()
        sharded = visibility_matrix(env, cands, targets, progress=False, client=client,
                                    shard_dir=Path(scratch) / "shards",
                                    tile_pairs=BIG_TILE_PAIRS)
        out["seconds"] = time.perf_counter() - started
        out["worker_peak_mb"] = sorted(client.run(_peak_mb).values())
        out["nnz"] = sharded.nnz
        out["csr_mb"] = (sharded.nnz * 8 + (len(targets) + 1) * 8) / 1e6
        out["shards"] = len(sharded.manifest["shards"])
        out["disk_mb"] = sum(f.stat().st_size for f in sharded.directory.iterdir()) / 1e6
        out["unseen"] = int((sharded.times_seen() == 0).sum())
        out["client_peak_before_assembly_mb"] = _peak_mb()
        vm = sharded.to_visibility()
    problem = study.problem(vm)
    for solver in ("greedy", "stochastic-greedy"):
        result = solve(problem, solver, seed=0)
        out[solver] = {"objective": result.objective, "seconds": result.seconds,
                       "evaluations": result.info.get("evaluations")}
    out["client_peak_mb"] = _peak_mb()
    return out


def _warm_workers(client, env, cands, targets) -> None:
    """Load each worker's kernels and Embree scene on a two-candidate matrix (twice, so the
    first contact's costs are gone), then reset the workers' peak memory."""
    import numpy as np

    from camplan.visibility import visibility_matrix

    for _ in range(2):
        visibility_matrix(env, cands.subset(np.arange(2)), targets, progress=False,
                          client=client)
    client.run(_reset_peak)


def _reset_peak() -> None:
    """Linux: reset this process's peak RSS so it measures the timed build only."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass


def _peak_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def measure(study_path: Path, mode: str) -> dict:
    load = os.getloadavg()[0]
    completed = subprocess.run([sys.executable, __file__, "--one", str(study_path), mode],
                               capture_output=True, text=True, check=True)
    result = json.loads(completed.stdout.strip().splitlines()[-1])
    result["load"] = load
    return result


def extrapolation(largest: dict, dask: dict) -> str:
    """The formula and its numbers for 10^5 candidates × 10^7 targets on 100 workers."""
    n, m, workers = 1e5, 1e7, 100
    pairs = n * m
    per_pair = largest["cpu"] / largest["pairs"]
    tile_pairs = max(1 << 23, pairs / 1e5, 0.1 / per_pair)  # ≥ 100 ms, ≤ 1e5 tasks
    tasks = pairs / tile_pairs
    overhead = max(dask["seconds"] - largest["seconds"] / 2, 0.0) / max(dask["tiles"], 1)
    density = largest["nnz"] / largest["pairs"]
    compute = pairs * per_pair / workers
    scheduling = tasks * 1e-3  # Dask's documented ~1 ms of scheduler time per task
    bytes_out = density * pairs * 8
    per_target = dask["context_bytes"] / dask["targets"]  # mesh and candidates included
    context_bytes = m * per_target
    rows = [["pairs N·M", f"{pairs:.3g}"],
            ["c: CPU seconds per pair (1 thread, largest city)", f"{per_pair:.3g}"],
            ["tile size (pairs) = max(2^23, N·M / 10^5, 0.1 s / c)", f"{tile_pairs:.3g}"],
            ["tasks", f"{tasks:.3g}"],
            ["compute per tile = tile size × c (s)", f"{tile_pairs * per_pair:.3g}"],
            ["compute N·M·c / W (s)", f"{compute:.4g}"],
            ["scheduler: tasks × 1 ms (s)", f"{scheduling:.4g}"],
            ["measured extra Dask time per tile here (s)", f"{overhead:.3g}"],
            ["estimated wall ≈ max(compute, scheduler) + tasks/W × extra (s)",
             f"{max(compute, scheduling) + tasks / workers * overhead:.4g}"],
            ["nonzeros at the measured density", f"{density * pairs:.3g}"],
            ["blocks returned or sharded (8 B per binary nonzero)", f"{bytes_out / 1e9:.3g} GB"],
            [f"context per worker (measured {per_target:.0f} B per target, mesh and "
             "candidates included)", f"{context_bytes / 1e9:.3g} GB"]]
    return markdown_table(["quantity", "value"], rows)


def _solver_table(runs: dict) -> str:
    lazy = runs["lazy greedy"]
    rows = [[label, r["objective"], f"{r['objective'] / lazy['objective']:.4f}",
             r["evaluations"] if r["evaluations"] is not None else "—",
             f"{lazy['evaluations'] / r['evaluations']:.2f}" if r["evaluations"] else "—",
             f"{r['seconds']:.3f}"] for label, r in runs.items()]
    return ("FIX, k = 1, ten cameras per block, seed 0. Gain evaluations count single-candidate "
            "gains (randgreedi's are not counted).\n\n"
            + markdown_table(["solver", "objective", "÷ lazy greedy", "gain evaluations",
                              "lazy's evaluations ÷ these", "seconds"], rows))


def _big_text(big: dict) -> str:
    rows = [["candidates × targets", f"{big['candidates']:,} × {big['targets']:,}"],
            ["pairs", f"{big['pairs']:.3g}"], ["load avg before", f"{big['load']:.1f}"],
            ["nonzeros", f"{big['nnz']:.3g}"],
            ["CSR size in memory (MB)", f"{big['csr_mb']:.0f}"],
            ["memory limit per worker", big["memory_limit"]],
            ["build through shards, 2 workers (s)", f"{big['seconds']:.1f}"],
            ["pairs/s", f"{big['pairs'] / big['seconds']:.3g}"],
            ["worker peak MB (build)", " / ".join(f"{p:.0f}" for p in big["worker_peak_mb"])],
            ["shards / MB on disk", f"{big['shards']} / {big['disk_mb']:.0f}"],
            ["samples no candidate sees (streamed over the shards)", f"{big['unseen']:,}"],
            ["client peak MB before / after assembling and solving",
             f"{big['client_peak_before_assembly_mb']:.0f} / {big['client_peak_mb']:.0f}"]]
    for solver in ("greedy", "stochastic-greedy"):
        r = big[solver]
        rows.append([f"{solver}: objective, evaluations, seconds",
                     f"{r['objective']}, {r['evaluations']}, {r['seconds']:.1f}"])
    return ("room10 with the dense benchmark's cameras and a finer target grid (FIX, m = 8, "
            "k = 2), built as shards by a 2-worker cluster whose workers each have the "
            "memory limit below; the solvers then run on the assembled CSR in the client.\n\n"
            + markdown_table(["quantity", "value"], rows))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="sizes 1 and 2 only")
    parser.add_argument("--one", nargs=2, metavar=("STUDY", "MODE"), help=argparse.SUPPRESS)
    parser.add_argument("--big", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--big-spacing", type=float, default=0.09,
                        help="target grid (m) of the out-of-core room10 run (0: skip it)")
    args = parser.parse_args()
    if args.one:
        print(json.dumps(run_one(*args.one)))
        return
    if args.big:
        print(json.dumps(run_big(args.big)))
        return
    sizes = (1, 2) if args.quick else (3, 6, 10)
    make_city = _make_city()
    rows, by_size = [], {}
    with tempfile.TemporaryDirectory() as scratch:
        for blocks in sizes:
            path = make_city.write_city(blocks, Path(scratch) / f"city_{blocks}.yaml")
            results = {mode: measure(path, mode) for mode in MODES}
            by_size[blocks] = results
            base = results["threads-1"]
            for mode, r in results.items():
                rows.append([f"{blocks}×{blocks}", r["candidates"], r["targets"],
                             f"{r['pairs']:.3g}", MODES[mode], f"{r['load']:.1f}",
                             f"{r['seconds']:.2f}", f"{r['pairs'] / r['seconds']:.3g}",
                             f"{base['seconds'] / r['seconds']:.2f}×",
                             " / ".join(f"{p:.0f}" for p in r["peak_mb"]),
                             f"{r['moved'] / 1e6:.1f}", r["tiles"],
                             r["digest"] == base["digest"]])
                print(rows[-1], flush=True)
        big = None
        if args.big_spacing > 0:
            load = os.getloadavg()[0]
            completed = subprocess.run([sys.executable, __file__, "--big",
                                        str(args.big_spacing)], capture_output=True, text=True,
                                       check=True)
            big = json.loads(completed.stdout.strip().splitlines()[-1])
            big["load"] = load
            print(big, flush=True)
    largest = by_size[sizes[-1]]
    threads, dask = largest["threads-2"]["seconds"], largest["dask-2"]["seconds"]
    shard_peaks = [max(by_size[b]["dask-2-shards"]["peak_mb"]) for b in sizes]
    body = "\n\n".join([
        "Districts from `environments/make_city.py` (seed 0). Each run is a fresh process; "
        "the Dask runs start a 2-worker `LocalCluster` (processes, one thread each), warm the "
        "workers' kernels on a two-candidate matrix, then time the build. Peak MB is the "
        "process's peak resident memory (threads) or each worker's, reset before the timed "
        "build (Dask); MB moved is the context broadcast to both workers plus the sparse "
        "blocks returned (0 blocks with shards). *Same* compares the CSR with the 1-thread "
        "build bit for bit. The machine is shared: the 1-minute load average before each run "
        "is in the table, and a loaded machine slows the 2-way runs most.",
        markdown_table(["district", "candidates", "targets", "pairs", "mode", "load avg",
                        "wall s", "pairs/s", "speed-up vs 1 thread", "peak MB",
                        "MB moved", "tiles", "same"], rows),
        f"At the largest size: 2 threads {largest['threads-1']['seconds'] / threads:.2f}× "
        f"faster than 1 thread; 2 Dask workers {(dask / threads - 1) * 100:+.0f} % wall time "
        "over 2 threads. Worker peak memory of the sharded path across the sizes: "
        + ", ".join(f"{p:.0f} MB" for p in shard_peaks) + ".",
        "## Solvers on the largest district",
        _solver_table(largest["threads-1"]["solvers"]),
        *([] if big is None else ["## A matrix larger than the workers' memory limit",
                                  _big_text(big)]),
        "## Extrapolation to 10^5 candidates × 10^7 targets on 100 workers",
        extrapolation(largest["threads-1"], largest["dask-2"]),
        "The formula assumes the cost per pair measured here carries over. The kernel skips "
        "runs of 32 target positions whose bounding box lies beyond a candidate's depth of "
        "field, so c already includes that culling at the largest district measured; a larger "
        "district has a larger share of far pairs (lower c, lower density), which makes the "
        "compute and nonzero figures upper estimates. Left out: every worker receives the "
        "whole context (all targets), which at 10^7 targets is the figure above per worker — "
        "splitting targets per tile is not implemented; and the client assembles the CSR "
        "(O(nnz)) unless the shards are used.",
    ])
    write_result("scale.md", "Scale benchmark: threads and Dask on the city generator", body,
                 __file__)


if __name__ == "__main__":
    main()
