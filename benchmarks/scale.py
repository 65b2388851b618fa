"""Scale benchmark: 1 thread vs 2 threads vs 2 Dask workers on the city generator at four sizes.

For ``environments/make_city.py`` districts of 3 × 3, 6 × 6, 10 × 10 and 20 × 20 blocks, the
visibility matrix is built in a fresh Python process per run, three runs per mode (the modes
taking turns): one thread, two threads, a 2-worker Dask ``LocalCluster`` (worker processes, one
thread each) returning sparse blocks, the same cluster writing shards (each worker holds one
tile's block at a time), and a control: two 1-thread builds in two processes at once, the
machine's own 2-way throughput at that moment. Reported per mode, from its best run (minimum
wall seconds): wall seconds, pairs per second, peak resident memory of the process (threads) or
of each worker (Dask; Python, numba and Embree included), bytes moved (the scene broadcast to
each worker, the targets' spans sent once, the blocks returned), and whether the matrix equals
the 1-thread one bit for bit; beside them every run's wall seconds and the load average before
it: the machine is shared. The largest district's scene is then built with a coarser and a
finer target grid (sharded Dask): worker memory against the number of targets alone.

The single-thread build's CPU seconds per phase (BuildStats: the fused kernel, the occlusion
queries, the rest of the tiles, the calling thread) give the serial fraction; the Dask build's
tasks, mean task CPU seconds, broadcast and assembly are broken down. The measured cost per
pair, task size, broadcast bandwidth and assembly cost are then extrapolated, with the formula
shown, to 10^5 candidates × 10^7 targets on 100 workers. Lazy greedy, stochastic greedy and
randgreedi solve the 20 × 20 district and dense room10; and a dense room10 whose matrix
exceeds each worker's memory limit is built through shards and solved. The tables and prose
are written by ``_scale_report.py``, to ``results/scale.md``.

    python benchmarks/scale.py            # four sizes, three runs per mode (--runs 1: one)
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

from _report import ENVIRONMENTS, fresh_run, markdown_table, write_result
from _scale_report import (
    EXTRAPOLATION_TEXT,
    SOLVER_TEXT,
    big_table,
    dask_table,
    extrapolation,
    intro_text,
    memory_table,
    phase_table,
    solver_table,
    speedup_table,
    speedup_text,
)

#: Per-worker memory limit of the out-of-core run.
BIG_LIMIT = "500MB"
#: Pairs per tile of the out-of-core run (small tiles keep each worker's peak low).
BIG_TILE_PAIRS = 1 << 21
#: the district the solvers run on: the largest (plain greedy, which picks what lazy greedy
#: picks, is left to benchmarks/scale_solvers.py: it takes minutes beyond 10 × 10)
SOLVER_BLOCKS = 20
#: Fresh-process runs of each timed mode; the tables report the best (minimum wall) one.
RUNS = 3
MODES = {"threads-1": "1 thread", "threads-2": "2 threads", "dask-2": "2 Dask workers",
         "dask-2-shards": "2 Dask workers, shards",
         "pair-1": "control: two 1-thread builds at once"}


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
        broadcast = _broadcast_seconds(client, context.scene())
        client.run(_reset_peak)  # the broadcast's copy is not the build's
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
        scene_bytes = len(pickle.dumps(context.scene()))
        out.update(seconds=seconds, cpu=None, peak_mb=peaks, tiles=vm.stats.chunks,
                   scene_bytes=scene_bytes, span_bytes=vm.stats.bytes_sent - 2 * scene_bytes,
                   context_bytes=len(pickle.dumps(context)),
                   moved=vm.stats.bytes_sent + vm.stats.bytes_returned,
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
    run_tile(BuildContext.join(context.scene(), context.span(0, 1)), Tile(0, len(cands), 0, 1))


def _phases(stats) -> dict:
    """CPU seconds of the build's phases (see ``BuildStats``)."""
    return {"kernel": stats.kernel_cpu_seconds, "occlusion": stats.occlusion_cpu_seconds,
            "tiles": stats.tile_cpu_seconds, "caller": stats.caller_cpu_seconds,
            "assembly_seconds": stats.assembly_seconds}


def _broadcast_seconds(client, scene) -> float:
    """Wall seconds to scatter the context's ``scene`` to every worker once (as the build
    does), timed apart from the build; the copy is released again."""
    started = time.perf_counter()
    shared = client.scatter(scene, broadcast=True, hash=False)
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


def _run_pair(study_path: Path) -> dict:
    """Two 1-thread builds of ``study_path`` in two fresh processes at once: the work of two
    builds with nothing shared but the machine, so their throughput against one build alone
    is the most any 2-way build could get from this machine at that moment. ``seconds`` is
    the later one's wall time, ``work`` 2, the phases summed over both."""
    load = os.getloadavg()[0]
    command = [sys.executable, __file__, "--one", str(study_path), "threads-1"]
    runs = [subprocess.Popen(command, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    both = [json.loads(run.communicate()[0].strip().splitlines()[-1]) for run in runs]
    if any(run.returncode for run in runs):
        raise RuntimeError("a build of the pair failed")
    result = dict(both[0], seconds=max(r["seconds"] for r in both), work=2, load=load,
                  peak_mb=[p for r in both for p in r["peak_mb"]],
                  walls_of_pair=[r["seconds"] for r in both])
    result["phases"] = {key: sum(r["phases"][key] for r in both) for key in both[0]["phases"]}
    result["digest"] = both[0]["digest"] if both[0]["digest"] == both[1]["digest"] else "differ"
    return result


#: Target grids (m) of the memory runs: the largest district's scene with 1/4 to 4 times its
#: targets (its own grid is 2 m).
MEMORY_SPACINGS = (4.0, 2.0, 1.0)


def measure_memory(study_path: Path, spacings=MEMORY_SPACINGS) -> list[dict]:
    """The sharded Dask build of ``study_path``'s scene (its mesh and candidates) with the
    targets on each grid of ``spacings``, one fresh-process run each: worker peak memory
    against the number of targets at a fixed scene."""
    import yaml

    runs = []
    for spacing in spacings:
        study = yaml.safe_load(study_path.read_text())
        study["targets"]["sampling"]["spacing"] = spacing
        variant = study_path.with_name(f"{study_path.stem}_grid{spacing:g}.yaml")
        variant.write_text(yaml.safe_dump(study, sort_keys=False))
        run = fresh_run(__file__, ["--one", str(variant), "dask-2-shards"])
        runs.append(dict(run, spacing=spacing))
        print("memory", spacing, runs[-1]["peak_mb"], flush=True)
    return runs


def measure_size(study_path: Path, solve: bool = False, runs: int = RUNS) -> dict:
    """Every mode of :data:`MODES` on one district, ``runs`` fresh-process runs each, the
    modes taking turns (so a spell of load falls on all of them alike); per mode the best
    run (minimum wall seconds), with every run's wall seconds and load average before it
    (``walls``, ``loads``). ``solve``: the 1-thread mode's first run also runs the solver
    sweep (after its timed build)."""
    done: dict[str, list[dict]] = {mode: [] for mode in MODES}
    for run in range(runs):
        for mode in MODES:
            if mode == "pair-1":
                done[mode].append(_run_pair(study_path))
            else:
                extra = ["--solve"] if solve and run == 0 and mode == "threads-1" else []
                done[mode].append(fresh_run(__file__, ["--one", str(study_path), mode, *extra]))
            print(mode, f"{done[mode][-1]['seconds']:.2f} s", flush=True)
    best = {}
    for mode, results in done.items():
        best[mode] = dict(min(results, key=lambda r: r["seconds"]))
        best[mode]["walls"] = [r["seconds"] for r in results]
        best[mode]["loads"] = [r["load"] for r in results]
        best[mode]["kernels"] = [r["phases"]["kernel"] for r in results]
        if "solvers" in results[0]:
            best[mode]["solvers"] = results[0]["solvers"]
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="sizes 1 and 2 only")
    parser.add_argument("--sizes", default="3,6,10,20",
                        help="district sizes in blocks per side (the largest: the goals)")
    parser.add_argument("--runs", type=int, default=RUNS,
                        help="fresh-process runs per timed mode (the best is reported)")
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
            results = measure_size(path, solve=blocks == solver_blocks, runs=args.runs)
            by_size[blocks] = results
            base = results["threads-1"]
            for mode, r in results.items():
                rows.append([f"{blocks}×{blocks}", r["candidates"], r["targets"],
                             f"{r['pairs']:.3g}", MODES[mode],
                             " / ".join(f"{x:.1f}" for x in r["loads"]),
                             " / ".join(f"{x:.2f}" for x in r["walls"]),
                             f"{r['seconds']:.2f}",
                             f"{r.get('work', 1) * r['pairs'] / r['seconds']:.3g}",
                             f"{r.get('work', 1) * base['seconds'] / r['seconds']:.2f}×",
                             " / ".join(f"{p:.0f}" for p in r["peak_mb"]),
                             f"{r['moved'] / 1e6:.1f}", r["tiles"],
                             f"{r['phases']['tiles'] / max(r.get('work', 1) * r['tiles'], 1):.3f}",
                             r["digest"] == base["digest"]])
                print(rows[-1], flush=True)
        memory = measure_memory(path)  # the largest district's
        dense = fresh_run(__file__, ["--dense"])
        print("dense solvers done", flush=True)
        big = None
        if args.big_spacing > 0:
            big = fresh_run(__file__, ["--big", str(args.big_spacing)])
            print(big, flush=True)
    largest = by_size[sizes[-1]]
    threads, dask = largest["threads-2"]["seconds"], largest["dask-2"]["seconds"]
    shard_peaks = [max(by_size[b]["dask-2-shards"]["peak_mb"]) for b in sizes]
    speedup, medians = speedup_table(largest)
    body = "\n\n".join([
        intro_text(args.runs),
        markdown_table(["district", "candidates", "targets", "pairs", "mode",
                        "load avg before each run", "wall s, each run", "wall s (best)",
                        "pairs/s", "speed-up vs 1 thread", "peak MB",
                        "MB moved", "tiles", "mean tile CPU s", "same"], rows),
        f"At the largest size (best runs): 2 threads run at "
        f"{largest['threads-1']['seconds'] / threads:.2f}× the speed of 1 thread; 2 Dask "
        f"workers {(dask / threads - 1) * 100:+.0f} % wall time over 2 threads (run by run: "
        + ", ".join(f"{(d / t - 1) * 100:+.0f} %" for d, t in zip(
            largest["dask-2"]["walls"], largest["threads-2"]["walls"], strict=True))
        + "). Worker peak memory of the sharded path across the sizes: "
        + ", ".join(f"{p:.0f} MB" for p in shard_peaks) + " (the scene grows with the "
        "district: see the next section for the targets alone).",
        f"## Worker memory against the number of targets ({sizes[-1]}×{sizes[-1]} district, "
        "sharded Dask build)",
        "The largest district's scene (its mesh and candidates) with its targets on a coarser "
        "and a finer grid: only the number of targets changes. One fresh-process run each, "
        "peak resident memory of each worker reset after the warm-up and the timed scene "
        "broadcast, as above. *Whole context pickled* is what each worker would hold if the "
        "targets were broadcast with the scene.",
        memory_table(memory),
        "## Speed-up turn by turn, and the machine's own (largest district)",
        speedup_text(largest),
        speedup,
        f"Medians over the {args.runs} turns: 2 threads {medians['raw']:.2f}× raw, "
        f"{medians['norm']:.2f}× normalised (goal ≥ 1.8×); the control, two independent "
        f"builds, {medians['pair']:.2f}× raw, {medians['pair_norm']:.2f}× normalised; 2 Dask "
        f"workers {medians['dask'] * 100:+.0f} % raw, {medians['dask_norm'] * 100:+.0f} % "
        f"normalised over 2 threads, {medians['shards_norm'] * 100:+.0f} % with shards "
        "(goal ≤ +15 %).",
        "## Where the single-thread build's time goes (largest district)",
        phase_table(largest["threads-1"]),
        "## Where the Dask build's time goes (largest district)",
        dask_table(largest["threads-2"], largest["dask-2"]),
        "The broadcast is timed on its own (a scatter of the same scene to both workers) "
        "before the build, which then broadcasts it again. Worker CPU beyond the tasks' CPU is "
        "Dask's own work (unpickling the scene and spans, serialising blocks, heartbeats); on a "
        "loaded "
        "machine the wall times of both workers stretch most.",
        f"## Stochastic greedy against lazy greedy: the {solver_blocks}×{solver_blocks} "
        "district and dense room10",
        SOLVER_TEXT,
        f"### {solver_blocks}×{solver_blocks} district, FIX, k = 1, ten cameras per block "
        f"(load avg {by_size[solver_blocks]['threads-1']['loads'][0]:.1f})",
        solver_table(by_size[solver_blocks]["threads-1"]["solvers"]),
        f"### Dense room10, {DENSE_SPACING} m target grid × 16 orientations, k = {DENSE_K}, "
        f"m = {DENSE_CAMERAS} (load avg {dense['load']:.1f})",
        solver_table(dense),
        *([] if big is None else ["## A matrix larger than the workers' memory limit",
                                  big_table(big)]),
        "## Extrapolation to 10^5 candidates × 10^7 targets on 100 workers",
        extrapolation(largest["threads-1"], largest["dask-2"]),
        EXTRAPOLATION_TEXT,
    ])
    write_result("scale.md", "Scale benchmark: threads and Dask on the city generator", body,
                 __file__)


if __name__ == "__main__":
    main()
