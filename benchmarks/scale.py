"""Scale benchmark: 1 thread vs 2 threads vs 2 Dask workers on the city generator at four sizes.

For ``environments/make_city.py`` districts of 3 × 3, 6 × 6, 10 × 10 and 20 × 20 blocks, the
visibility matrix is built in a fresh Python process per mode: one thread, two threads, a
2-worker Dask ``LocalCluster`` (worker processes, one thread each) returning sparse blocks, and
the same cluster writing shards (each worker holds one tile's block at a time). Reported per
run: wall seconds, pairs per second, peak resident memory of the process (threads) or of each worker
(Dask; Python, numba and Embree included), bytes moved (the context broadcast to each worker
plus the blocks returned), and whether the matrix equals the 1-thread one bit for bit. The
load average before each run is recorded: the machine is shared.

The single-thread build's CPU seconds per phase (BuildStats: the fused kernel, the occlusion
queries, the rest of the tiles, the calling thread) give the serial fraction; the Dask build's
tasks, mean task CPU seconds, broadcast and assembly are broken down. The measured cost per
pair, task size, broadcast bandwidth and assembly cost are then extrapolated, with the formula
shown, to 10^5 candidates × 10^7 targets on 100 workers. Lazy greedy, plain greedy,
stochastic greedy and randgreedi solve the 10 × 10 district; and a dense room10 whose matrix
exceeds each worker's memory limit is built through shards and solved. Writes ``results/scale.md``.

    python benchmarks/scale.py            # four sizes (a few minutes on an idle machine)
    python benchmarks/scale.py --quick    # sizes 1 and 2 only
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import math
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
#: the district the solvers run on: the largest (plain greedy, which picks what lazy greedy
#: picks, is left to benchmarks/scale_solvers.py: it takes minutes beyond 10 × 10)
SOLVER_BLOCKS = 20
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


def run_one(study_path: str, mode: str, solve: bool = False) -> dict:
    """One build in this (fresh) process; the numbers as a dictionary (with the solvers'
    when ``solve`` and the build is single-threaded)."""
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
                   moved=0, tiles=vm.stats.chunks, nnz=vm.matrix.nnz, digest=_digest(vm.matrix),
                   phases=_phases(vm.stats))
        if workers == 1 and solve:
            out["solvers"] = _solvers(study.problem(vm))
        return out
    context = BuildContext(env.mesh, cands, targets, "embree", 1e-3, "binary")
    with client_from_options(workers=2) as client, tempfile.TemporaryDirectory() as scratch:
        client.wait_for_workers(2)
        shard_dir = Path(scratch) / "shards" if mode.endswith("shards") else None
        _warm_workers(client, env, cands, targets)
        broadcast = _broadcast_seconds(client, context)
        cpu_before = client.run(_cpu_seconds)
        started = time.perf_counter()
        vm = visibility_matrix(env, cands, targets, progress=False, client=client,
                               shard_dir=shard_dir)
        seconds = time.perf_counter() - started
        cpu_after = client.run(_cpu_seconds)
        peaks = sorted(client.run(_peak_mb).values())
        out.update(broadcast_seconds=broadcast, phases=_phases(vm.stats),
                   worker_cpu=sum(cpu_after[w] - cpu_before[w] for w in cpu_before),
                   assembly_seconds=vm.stats.assembly_seconds)
        if shard_dir is not None:
            vm = vm.to_visibility()
        context_bytes = len(pickle.dumps(context))
        out.update(seconds=seconds, cpu=None, peak_mb=peaks, tiles=vm.stats.chunks,
                   context_bytes=context_bytes, moved=2 * context_bytes + vm.stats.bytes_returned,
                   nnz=vm.matrix.nnz, digest=_digest(vm.matrix))
    return out


#: ε of the stochastic-greedy sweep, and the seeds each runs with.
EPSILONS = (0.5, 0.2, 0.1, 0.05, 0.01, 0.001)
SEEDS = (0, 1, 2)
#: the dense instance of ``benchmarks/scale_solvers.py`` where lazy greedy re-evaluates most
DENSE_SPACING, DENSE_K, DENSE_CAMERAS = 0.3, 3, 256


def _solvers(problem) -> dict:
    """Lazy greedy, stochastic greedy (lazy in the sample) over :data:`EPSILONS` ×
    :data:`SEEDS`, and randgreedi on 2 parts: objective, gain evaluations, the distinct
    candidates evaluated (lazy greedy's first pass evaluates every eligible one), seconds."""
    from camplan.solvers import solve

    def one(solver: str, seed: int, **options) -> dict:
        result = solve(problem, solver, seed=seed, **options)
        return {"objective": result.objective, "seconds": result.seconds,
                "evaluations": result.info.get("evaluations"),
                "distinct": result.info.get("distinct_evaluated")}

    lazy = one("greedy", 0)
    lazy["distinct"] = problem.n_candidates
    out = {"n": problem.n_candidates, "m": problem.cameras, "k": problem.k,
           "problem": repr(problem), "lazy greedy": [lazy]}
    for epsilon in EPSILONS:
        out[f"stochastic greedy ε = {epsilon:g}"] = [
            one("stochastic-greedy", seed, epsilon=epsilon) for seed in SEEDS]
    out["randgreedi, 2 parts"] = [one("randgreedi", seed, parts=2) for seed in SEEDS]
    return out


def run_dense() -> dict:
    """The solver sweep on dense room10 (:data:`DENSE_SPACING` m grid, k = DENSE_K,
    m = DENSE_CAMERAS), in this (fresh) process."""
    study = _dense_study(DENSE_SPACING)
    out = _solvers(study.problem(study.visibility(progress=False), k=DENSE_K,
                                 cameras=DENSE_CAMERAS))
    return out


def _dense_study(spacing: float):
    """room10 with the dense visibility benchmark's cameras and a ``spacing`` m target grid."""
    sys.path.insert(0, str(Path(__file__).parent))
    from visibility import dense_room10_study

    return dense_room10_study(spacing)


def run_big(spacing: float) -> dict:
    """Dense room10 at ``spacing`` metres: a matrix larger than each worker's memory limit,
    built through shards on a 2-worker cluster, then solved by greedy and stochastic greedy
    out of core, reading the shards block by block (never assembling the CSR)."""

    from camplan.solvers import solve
    from camplan.visibility import visibility_matrix
    from camplan.visibility.cluster import client_from_options

    study = _dense_study(spacing)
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
        out["client_peak_before_solving_mb"] = _peak_mb()
        problem = study.problem(sharded)  # out of core: a block source over the shards
        for solver in ("greedy", "stochastic-greedy"):
            result = solve(problem, solver, seed=0)
            out[solver] = {"objective": result.objective, "seconds": result.seconds,
                           "evaluations": result.info.get("evaluations")}
    out["client_peak_mb"] = _peak_mb()
    return out


def _warm_workers(client, env, cands, targets) -> None:
    """Load each worker's kernels and Embree scene on a two-candidate matrix (twice, so the
    first contact's costs are gone, then once more in every worker: the small build may run
    as one task), then reset the workers' peak memory."""
    import numpy as np

    from camplan.visibility import visibility_matrix

    for _ in range(2):
        visibility_matrix(env, cands.subset(np.arange(2)), targets, progress=False,
                          client=client)
    client.run(_warm_here, env, cands.subset(np.arange(2)), targets)  # every worker, surely
    client.run(_reset_peak)


def _warm_here(env, cands, targets) -> None:
    """Run one small tile in this process, so its kernels are loaded (a fresh process pays
    about 0.3 s once to load numba's cached kernels)."""
    from camplan.visibility.tiles import BuildContext, Tile, run_tile

    context = BuildContext(env.mesh, cands, targets, "embree", 1e-3, "binary")
    run_tile(context, Tile(0, len(cands), 0, len(context.centres)))


def _phases(stats) -> dict:
    """CPU seconds of the build's phases (see ``BuildStats``)."""
    return {"kernel": stats.kernel_cpu_seconds, "occlusion": stats.occlusion_cpu_seconds,
            "tiles": stats.tile_cpu_seconds, "caller": stats.caller_cpu_seconds,
            "assembly_seconds": stats.assembly_seconds}


def _broadcast_seconds(client, context) -> float:
    """Wall seconds to scatter ``context`` to every worker once (as the build does), timed
    apart from the build; the copy is released again."""
    started = time.perf_counter()
    shared = client.scatter(context, broadcast=True, hash=False)
    client.replicate([shared])  # returns once every worker holds it
    seconds = time.perf_counter() - started
    client.cancel(shared)
    return seconds


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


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


def measure(study_path: Path, mode: str, solve: bool = False) -> dict:
    load = os.getloadavg()[0]
    completed = subprocess.run([sys.executable, __file__, "--one", str(study_path), mode,
                                *(["--solve"] if solve else [])],
                               capture_output=True, text=True, check=True)
    result = json.loads(completed.stdout.strip().splitlines()[-1])
    result["load"] = load
    return result


def _amdahl(serial: float, workers: int = 2) -> float:
    return 1 / (serial + (1 - serial) / workers)


def phase_table(one: dict) -> str:
    """Single-thread CPU seconds per phase of the largest build and the serial share."""
    p = one["phases"]
    other = p["tiles"] - p["kernel"] - p["occlusion"]
    total = p["tiles"] + p["caller"]
    rows = [["fused cheap-test kernel (numba, nogil)", f"{p['kernel']:.3f}",
             f"{p['kernel'] / total:.1%}", "yes"],
            ["segment shortening (numba, nogil) and Embree queries (GIL released)",
             f"{p['occlusion']:.3f}", f"{p['occlusion'] / total:.1%}", "yes"],
            ["rest of the tiles: undecided pairs, visible pairs, Python glue",
             f"{other:.3f}", f"{other / total:.1%}", "partly (holds the GIL between calls)"],
            ["calling thread: context, work estimate and plan, CSR assembly, loop",
             f"{p['caller']:.3f}", f"{p['caller'] / total:.1%}",
             "assembly's fill on threads; the rest no"],
            ["total", f"{total:.3f}", "100%", ""]]
    strict, bound = p["caller"] / total, (p["caller"] + other) / total
    return (markdown_table(["phase (1 thread)", "CPU s", "share", "runs in parallel"], rows)
            + f"\n\nSerial fraction s between {strict:.1%} (the calling thread only) and "
            f"{bound:.1%} (all of the tiles' Python glue counted serial): Amdahl's 2-thread "
            f"speed-up 1/(s + (1 − s)/2) between {_amdahl(bound):.2f}× and "
            f"{_amdahl(strict):.2f}×. Load average before the run: {one['load']:.1f}.")


def dask_table(threads: dict, dask: dict) -> str:
    """Where the Dask build's time goes at the largest size."""
    p = dask["phases"]
    tasks = max(dask["tiles"], 1)
    rows = [["tasks", dask["tiles"]],
            ["mean task CPU s (tile work on the worker)", f"{p['tiles'] / tasks:.3f}"],
            ["task CPU s, all tasks", f"{p['tiles']:.3f}"],
            ["worker process CPU s during the build (both workers)", f"{dask['worker_cpu']:.3f}"],
            ["context broadcast to both workers, timed apart (s)",
             f"{dask['broadcast_seconds']:.3f}"],
            ["context bytes", f"{dask['context_bytes'] / 1e6:.1f} MB"],
            ["CSR assembly in the client (s)", f"{dask['assembly_seconds']:.3f}"],
            ["wall s: 2 Dask workers / 2 threads", f"{dask['seconds']:.2f} / "
             f"{threads['seconds']:.2f}"],
            ["load average before: Dask / threads", f"{dask['load']:.1f} / {threads['load']:.1f}"]]
    return markdown_table(["quantity", "value"], rows)


def extrapolation(largest: dict, dask: dict) -> str:
    """The formula and its numbers for 10^5 candidates × 10^7 targets on 100 workers."""
    n, m, workers = 1e5, 1e7, 100
    pairs = n * m
    per_pair = largest["cpu"] / largest["pairs"]
    task_seconds = dask["phases"]["tiles"] / max(dask["tiles"], 1)
    tasks = min(1e5, max(workers, pairs * per_pair / task_seconds))
    density = largest["nnz"] / largest["pairs"]
    nonzeros = density * pairs
    compute = pairs * per_pair / workers
    scheduling = tasks * 1e-3  # Dask's documented ~1 ms of scheduler time per task
    # Dask's scatter(broadcast=True): client → scheduler → one worker, then replicate() in
    # rounds where each holder serves up to 2 more (branching factor 2): 1, 3, 9, … holders.
    # With 2 workers that is 3 link transfers; with W, 2 + 2·⌈log₃ W⌉ of them.
    bandwidth = 3 * dask["context_bytes"] / dask["broadcast_seconds"]  # one link, B/s
    per_target = dask["context_bytes"] / dask["targets"]  # mesh and candidates included
    context_bytes = m * per_target
    hops = 2 + 2 * math.ceil(math.log(workers) / math.log(3))
    broadcast = hops * context_bytes / bandwidth
    returned = nonzeros * 4  # int32 rows; columns travel as one count per candidate
    back = returned / bandwidth
    assembly = dask["assembly_seconds"] / dask["nnz"] * nonzeros
    extra = max(dask["seconds"] - dask["broadcast_seconds"] - dask["assembly_seconds"]
                - dask["phases"]["tiles"] / 2, 0.0) / max(dask["tiles"], 1)
    core = max(compute, scheduling) + tasks / workers * extra
    rows = [["pairs N·M", f"{pairs:.3g}"],
            ["c: CPU s per pair (1 thread, largest city)", f"{per_pair:.3g}"],
            ["t: mean task CPU s (2 Dask workers, largest city)", f"{task_seconds:.3g}"],
            ["tasks = min(10^5, max(W, N·M·c / t))", f"{tasks:.3g}"],
            ["compute N·M·c / W (s)", f"{compute:.4g}"],
            ["scheduler: tasks × 1 ms (s)", f"{scheduling:.4g}"],
            ["e: measured extra time per task here (wall − broadcast − assembly − task CPU/2) "
             "/ tasks (s)", f"{extra:.3g}"],
            ["b: one link's effective bandwidth = 3 × context bytes / measured 2-worker "
             "broadcast (MB/s)",
             f"{bandwidth / 1e6:.0f}"],
            [f"context per worker B = M × {per_target:.0f} B (measured per target, mesh and "
             "candidates included)", f"{context_bytes / 1e9:.3g} GB"],
            [f"broadcast (2 + 2·⌈log₃ W⌉)·B / b = {hops}·B / b (s)", f"{broadcast:.4g}"],
            ["nonzeros at the measured density", f"{nonzeros:.3g}"],
            ["blocks returned (4 B per nonzero) / b (s)", f"{returned / 1e9:.3g} GB / "
             f"{back:.4g}"],
            ["CSR assembly in the client at the measured s per nonzero (s)", f"{assembly:.4g}"],
            ["estimated wall ≈ broadcast + max(compute, scheduler) + tasks/W·e (s), shards",
             f"{broadcast + core:.4g}"],
            ["… + blocks returned + assembly (s), in-memory CSR",
             f"{broadcast + core + back + assembly:.4g}"]]
    return markdown_table(["quantity", "value"], rows)


def _solver_table(runs: dict) -> str:
    """The sweep of :func:`_solvers` as a table: means over the seeds, the worst ratio, and
    the (1 − ε)·n candidates that s = (n/m)·ln(1/ε) draws over m steps reach on average."""
    n, lazy = runs["n"], runs["lazy greedy"][0]
    rows, close = [], []
    for label, values in runs.items():
        if not isinstance(values, list):
            continue
        ratios = [v["objective"] / lazy["objective"] for v in values]
        evaluations = sum(v["evaluations"] for v in values) / len(values)
        known = [v["distinct"] for v in values if v["distinct"] is not None]
        distinct = sum(known) / len(known) if known else None
        epsilon = float(label.split("= ")[1]) if label.startswith("stochastic") else None
        predicted = f"{(1 - epsilon) * n:,.0f}" if epsilon is not None else "—"
        most = (f"{lazy['evaluations'] / distinct:.2f}" if epsilon is not None else "—")
        rows.append([label, len(values), f"{sum(ratios) / len(ratios):.4f}",
                     f"{min(ratios):.4f}", f"{evaluations:,.0f}",
                     "—" if distinct is None else f"{distinct:,.0f}",
                     predicted, f"{lazy['evaluations'] / evaluations:.2f}", most,
                     f"{sum(v['seconds'] for v in values) / len(values):.3f}"])
        if epsilon is not None and min(ratios) >= 0.99:
            close.append((evaluations, label))
    table = markdown_table(["solver", "seeds", "objective ÷ lazy greedy (mean)", "(worst)",
                            "gain evaluations (mean)", "distinct candidates evaluated",
                            "(1 − ε)·n", "lazy's evaluations ÷ these",
                            "lazy's evaluations ÷ distinct", "seconds (mean)"], rows)
    text = (f"`{runs['problem']}`. Lazy greedy evaluated {lazy['evaluations']:,} gains, "
            f"{lazy['evaluations'] / n:.2f} per candidate (n = {n:,}, m = {runs['m']:,}). ")
    if close:
        evaluations, label = min(close)
        text += (f"Fewest evaluations within 1 % of lazy greedy on every seed: *{label}*, "
                 f"{lazy['evaluations'] / evaluations:.2f}× fewer than lazy greedy.")
    else:
        text += "No stochastic run came within 1 % of lazy greedy on every seed."
    return table + "\n\n" + text


SOLVER_TEXT = (
    "Stochastic greedy here evaluates lazily inside each sample (the same placement as "
    "evaluating the whole sample, fewer evaluations; `benchmarks/scale_solvers.py` shows both). "
    "Seeds 0, 1, 2 for the randomised solvers; gain evaluations count single-candidate gains "
    "alike for every solver (randgreedi: its parts' and its union's greedy runs together). "
    "Why the evaluations cannot fall far: each of the m steps draws s = ⌈(n/m)·ln(1/ε)⌉ "
    "candidates, so a candidate escapes all m draws with probability about (1 − s/n)^m ≈ "
    "e^(−ln(1/ε)) = ε, and about (1 − ε)·n distinct candidates are drawn (fewer where "
    "location groups take candidates out of the pool as cameras are placed). Every drawn "
    "candidate is evaluated at least once (its bound starts at +∞), so stochastic greedy "
    "needs at least as many evaluations as distinct candidates, and lazy greedy's "
    "evaluations ÷ the distinct candidates is the most it could save (last column). "
    "Lazy greedy needs its first pass (n) plus its "
    "re-evaluations: where those are few (cameras that see small neighbourhoods, as in the "
    "district), 5× fewer evaluations needs an ε at which the objective has fallen well below "
    "99 % of lazy greedy's; where each addition lowers many gains (dense room10, every camera "
    "sees much of the room), lazy greedy re-evaluates many candidates per step and the room "
    "is there.")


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
            ["client peak MB before / after solving from the shards",
             f"{big['client_peak_before_solving_mb']:.0f} / {big['client_peak_mb']:.0f}"]]
    for solver in ("greedy", "stochastic-greedy"):
        r = big[solver]
        rows.append([f"{solver}: objective, evaluations, seconds",
                     f"{r['objective']}, {r['evaluations']}, {r['seconds']:.1f}"])
    return ("room10 with the dense benchmark's cameras and a finer target grid (FIX, m = 8, "
            "k = 2), built as shards by a 2-worker cluster whose workers each have the "
            "memory limit below; the solvers then run in the client out of core, reading the "
            "shards block by block (the CSR is never assembled; `results/scale_solvers.md` "
            "measures that path's memory against the target count).\n\n"
            + markdown_table(["quantity", "value"], rows))


def _tile_sizes() -> tuple[int, int]:
    from camplan.visibility.build import DASK_TILE_WORK, TILE_WORK

    return TILE_WORK, DASK_TILE_WORK


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="sizes 1 and 2 only")
    parser.add_argument("--sizes", default="3,6,10,20",
                        help="district sizes in blocks per side (the largest: the goals)")
    parser.add_argument("--solve", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--one", nargs=2, metavar=("STUDY", "MODE"), help=argparse.SUPPRESS)
    parser.add_argument("--big", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--dense", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--big-spacing", type=float, default=0.09,
                        help="target grid (m) of the out-of-core room10 run (0: skip it)")
    args = parser.parse_args()
    if args.one:
        print(json.dumps(run_one(*args.one, solve=args.solve)))
        return
    if args.big:
        print(json.dumps(run_big(args.big)))
        return
    if args.dense:
        print(json.dumps(run_dense()))
        return
    sizes = (1, 2) if args.quick else tuple(int(b) for b in args.sizes.split(","))
    solver_blocks = min(sizes, key=lambda b: abs(b - SOLVER_BLOCKS))
    make_city = _make_city()
    rows, by_size = [], {}
    with tempfile.TemporaryDirectory() as scratch:
        for blocks in sizes:
            path = make_city.write_city(blocks, Path(scratch) / f"city_{blocks}.yaml")
            results = {mode: measure(path, mode, solve=blocks == solver_blocks and
                                     mode == "threads-1") for mode in MODES}
            by_size[blocks] = results
            base = results["threads-1"]
            for mode, r in results.items():
                rows.append([f"{blocks}×{blocks}", r["candidates"], r["targets"],
                             f"{r['pairs']:.3g}", MODES[mode], f"{r['load']:.1f}",
                             f"{r['seconds']:.2f}", f"{r['pairs'] / r['seconds']:.3g}",
                             f"{base['seconds'] / r['seconds']:.2f}×",
                             " / ".join(f"{p:.0f}" for p in r["peak_mb"]),
                             f"{r['moved'] / 1e6:.1f}", r["tiles"],
                             f"{r['phases']['tiles'] / max(r['tiles'], 1):.3f}",
                             r["digest"] == base["digest"]])
                print(rows[-1], flush=True)
        dense_load = os.getloadavg()[0]
        dense = json.loads(subprocess.run([sys.executable, __file__, "--dense"],
                                          capture_output=True, text=True, check=True)
                           .stdout.strip().splitlines()[-1])
        print("dense solvers done", flush=True)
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
    tile_work, dask_tile_work = _tile_sizes()
    body = "\n\n".join([
        "Districts from `environments/make_city.py` (seed 0). Each run is a fresh process; "
        "the Dask runs start a 2-worker `LocalCluster` (processes, one thread each), warm the "
        "workers' kernels on a two-candidate matrix, then time the build. Peak MB is the "
        "process's peak resident memory (threads) or each worker's, reset before the timed "
        "build (Dask); MB moved is the context broadcast to both workers plus the sparse "
        "blocks returned (0 blocks with shards). Tiles are sized by estimated work (target "
        f"samples within the candidates' depth of field): about 2^{tile_work.bit_length() - 1} "
        f"samples on threads, 2^{dask_tile_work.bit_length() - 1} per Dask task (at least "
        "four tiles per worker; Dask tasks are submitted largest estimated work first), and "
        "the context travels with each per-sample target field once per position where "
        "every position repeats it; *mean tile CPU s* is the tiles' own CPU time over their "
        "number. *Same* "
        "compares the CSR with the 1-thread build bit for bit. The machine is shared: the "
        "1-minute load average before each run is in the table, and a loaded machine slows "
        "the 2-way runs most.",
        markdown_table(["district", "candidates", "targets", "pairs", "mode", "load avg",
                        "wall s", "pairs/s", "speed-up vs 1 thread", "peak MB",
                        "MB moved", "tiles", "mean tile CPU s", "same"], rows),
        f"At the largest size: 2 threads run at {largest['threads-1']['seconds'] / threads:.2f}× "
        f"the speed of 1 thread; 2 Dask workers {(dask / threads - 1) * 100:+.0f} % wall time "
        "over 2 threads. Worker peak memory of the sharded path across the sizes: "
        + ", ".join(f"{p:.0f} MB" for p in shard_peaks) + ".",
        "## Where the single-thread build's time goes (largest district)",
        phase_table(largest["threads-1"]),
        "## Where the Dask build's time goes (largest district)",
        dask_table(largest["threads-2"], largest["dask-2"]),
        "The broadcast is timed on its own (a scatter of the same context to both workers) "
        "before the build, which then broadcasts it again. Worker CPU beyond the tasks' CPU is "
        "Dask's own work (unpickling the context, serialising blocks, heartbeats); on a loaded "
        "machine the wall times of both workers stretch most.",
        f"## Stochastic greedy against lazy greedy: the {solver_blocks}×{solver_blocks} "
        "district and dense room10",
        SOLVER_TEXT,
        f"### {solver_blocks}×{solver_blocks} district, FIX, k = 1, ten cameras per block "
        f"(load avg {by_size[solver_blocks]['threads-1']['load']:.1f})",
        _solver_table(by_size[solver_blocks]["threads-1"]["solvers"]),
        f"### Dense room10, {DENSE_SPACING} m target grid × 16 orientations, k = {DENSE_K}, "
        f"m = {DENSE_CAMERAS} (load avg {dense_load:.1f})",
        _solver_table(dense),
        *([] if big is None else ["## A matrix larger than the workers' memory limit",
                                  _big_text(big)]),
        "## Extrapolation to 10^5 candidates × 10^7 targets on 100 workers",
        extrapolation(largest["threads-1"], largest["dask-2"]),
        "The formula assumes the cost per pair measured here carries over. The kernel skips "
        "runs of 32 target positions whose bounding box lies beyond a candidate's depth of "
        "field or outside its field of view, so c already includes that culling at the "
        "largest district measured; a larger "
        "district has a larger share of far pairs (lower c, lower density), which makes the "
        "compute and nonzero figures upper estimates. The broadcast and the blocks' return "
        "are priced at the broadcast's effective bandwidth measured here over loopback "
        "(serialisation on both ends included; a real network may not reach it), with the "
        "rounds of Dask's broadcast: the client hands the context to "
        "the scheduler, which gives it to one worker and then replicates it with a branching "
        "factor of 2, so every round triples the holders. e is what the 2-worker build spent "
        "beyond compute, broadcast and assembly, per task; on a loaded machine it also holds "
        "the time the workers waited for a core. Every worker receives the whole context "
        "(all targets): splitting targets per tile is not implemented. The CSR assembly is "
        "priced at its measured seconds per nonzero on this client (its threads); with shards "
        "it is not needed.",
    ])
    write_result("scale.md", "Scale benchmark: threads and Dask on the city generator", body,
                 __file__)


if __name__ == "__main__":
    main()
