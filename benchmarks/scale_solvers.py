"""Solvers at scale: stochastic greedy against lazy greedy, and solving from a sharded matrix.

1. The largest city district of ``benchmarks/scale.py`` (10 × 10 blocks, FIX, k = 1,
   m = 1000): lazy and plain greedy, stochastic greedy over a range of ε with and without
   lazy evaluation inside the samples, randgreedi. Every solver counts gain evaluations the
   same way (one per candidate whose gain is computed) and the non-zeros those evaluations
   read (``entries``).
2. Dense room10 (the dense visibility benchmark's 3,200 cameras, 0.3 m target grid × 16
   orientations) with k ∈ {1, 3} and m up to 256: the instance where lazy greedy's stale
   bounds are often wrong, so it re-evaluates many candidates per step.
3. Out of core: dense room10 at three target grids, built as shards; greedy and stochastic
   greedy solve from the shards (`study.problem(sharded)`), each size in a fresh
   process; the peak memory the solve adds over the process before it, and — where the
   machine has room — the in-memory solve for comparison (same placement).
4. A 2-worker ``LocalCluster`` whose workers each have a memory limit below what the
   in-memory problem needs: greedy and stochastic greedy solve on a worker from the shards,
   and randgreedi runs its parts on both workers.

Writes ``results/scale_solvers.md``; the 1-minute load average is recorded beside each part
(the machine is shared).

    python benchmarks/scale_solvers.py            # everything (several minutes)
    python benchmarks/scale_solvers.py --quick    # smaller instances
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import tempfile
import time
from pathlib import Path

from _report import ENVIRONMENTS, fresh_part, markdown_table, write_result

SEEDS = (0, 1, 2)
EPSILONS = (0.1, 0.01, 1e-3, 1e-4, 1e-6)


def _peak_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _reset_peak() -> None:
    """Linux: make the peak resident memory restart from the current one."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass


def _work(result) -> dict:
    return {"objective": result.objective, "seconds": result.seconds,
            "evaluations": result.info.get("evaluations"), "entries": result.info.get("entries"),
            "blocks_read": result.info.get("blocks_read"),
            "chosen": [int(c) for c in result.chosen]}


def _runs(problem, epsilons, plain_greedy: bool) -> dict:
    """Every solver of parts 1–2 on ``problem``; stochastic runs per seed."""
    from camplan.solvers import solve

    out = {"lazy greedy": _work(solve(problem, "greedy"))}
    if plain_greedy:
        out["plain greedy"] = _work(solve(problem, "greedy", lazy=False))
    for epsilon in epsilons:
        for lazy in (False, True):
            label = f"stochastic ε = {epsilon:g}" + (", lazy in sample" if lazy else "")
            out[label] = [_work(solve(problem, "stochastic-greedy", seed=seed,
                                      epsilon=epsilon, lazy=lazy)) for seed in SEEDS]
    out["randgreedi, 2 parts"] = [_work(solve(problem, "randgreedi", seed=seed, parts=2))
                                  for seed in SEEDS]
    return out


def _run_table(runs: dict) -> str:
    lazy = runs["lazy greedy"]
    rows = []
    for label, value in runs.items():
        values = value if isinstance(value, list) else [value]
        ratios = [v["objective"] / lazy["objective"] for v in values]
        evaluations = sum(v["evaluations"] for v in values) / len(values)
        entries = sum(v["entries"] for v in values) / len(values)
        seconds = sum(v["seconds"] for v in values) / len(values)
        rows.append([label, len(values), f"{sum(ratios) / len(ratios):.4f}",
                     f"{min(ratios):.4f}", f"{evaluations:,.0f}",
                     f"{lazy['evaluations'] / evaluations:.2f}", f"{entries:.3g}",
                     f"{lazy['entries'] / entries:.2f}", f"{seconds:.3f}"])
    return markdown_table(["solver", "seeds", "objective ÷ lazy greedy (mean)", "(worst)",
                           "gain evaluations (mean)", "lazy's ÷ these", "non-zeros read",
                           "lazy's ÷ these", "seconds (mean)"], rows)


def _summary(runs: dict, n: int) -> str:
    """What the table says about the goal (within 1 % of lazy greedy at ≥ 5× fewer
    evaluations), computed from the runs."""
    lazy = runs["lazy greedy"]
    close = []
    for label, value in runs.items():
        if label.startswith("stochastic"):
            worst = min(v["objective"] for v in value) / lazy["objective"]
            evaluations = sum(v["evaluations"] for v in value) / len(value)
            if worst >= 0.99:
                close.append((evaluations, label))
    text = (f"Lazy greedy evaluated {lazy['evaluations']:,} gains, "
            f"{lazy['evaluations'] / n:.2f} per candidate. ")
    if not close:
        return text + "No stochastic run came within 1 % of lazy greedy on every seed."
    evaluations, label = min(close)
    return text + (f"Fewest evaluations within 1 % of lazy greedy on every seed: *{label}*, "
                   f"{evaluations:,.0f} ({lazy['evaluations'] / evaluations:.2f}× fewer than "
                   "lazy greedy).")


# ---------------------------------------------------------------------------- instances


def _city(blocks: int, directory: Path):
    import camplan

    spec = importlib.util.spec_from_file_location("make_city", ENVIRONMENTS / "make_city.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return camplan.load_study(module.write_city(blocks, directory / f"city_{blocks}.yaml"))


def _dense_room10(spacing: float):
    sys.path.insert(0, str(Path(__file__).parent))
    from visibility import dense_room10_study

    return dense_room10_study(spacing)


def part_city(blocks: int) -> dict:
    with tempfile.TemporaryDirectory() as scratch:
        study = _city(blocks, Path(scratch))
        problem = study.problem(study.visibility(progress=False))
    return {"problem": repr(problem), "n": problem.n_candidates, "m": problem.cameras,
            "runs": _runs(problem, EPSILONS, plain_greedy=True)}


def part_dense(spacing: float, settings: list[tuple[int, int]]) -> dict:
    study = _dense_room10(spacing)
    vm = study.visibility(progress=False)
    out = {}
    for k, m in settings:
        problem = study.problem(vm, k=k, cameras=m)
        out[f"k = {k}, m = {m}"] = {"problem": repr(problem), "n": problem.n_candidates,
                                    "runs": _runs(problem, (0.1, 0.01), plain_greedy=False)}
    return out


def part_out_of_core(spacing: float, in_memory: bool) -> dict:
    """Shards of dense room10 at ``spacing``; the solves from them, and in memory if asked."""
    from camplan.solvers import solve

    study = _dense_room10(spacing)
    with tempfile.TemporaryDirectory() as scratch:
        started = time.perf_counter()
        sharded = study.visibility(progress=False, shard_dir=Path(scratch) / "shards",
                                   tile_pairs=1 << 21)
        out = {"targets": sharded.shape[0], "candidates": sharded.shape[1], "nnz": sharded.nnz,
               "shards": len(sharded.manifest["shards"]),
               "largest_shard_nnz": max(s["nnz"] for s in sharded.manifest["shards"]),
               "build_seconds": time.perf_counter() - started,
               "problem_csr_mb": sharded.nnz * 12 / 1e6}
        for label, (solver, options) in {"greedy": ("greedy", {}),
                                         "stochastic-greedy": ("stochastic-greedy",
                                                               {"epsilon": 0.01})}.items():
            _reset_peak()
            before = _rss_mb()
            result = solve(study.problem(sharded), solver, seed=0, **options)
            out[f"{label} out of core"] = {**_work(result), "extra_mb": _peak_mb() - before}
        if in_memory:
            for label, (solver, options) in {"greedy": ("greedy", {}),
                                             "stochastic-greedy": ("stochastic-greedy",
                                                                   {"epsilon": 0.01})}.items():
                _reset_peak()
                before = _rss_mb()
                result = solve(study.problem(sharded.to_visibility()), solver, seed=0,
                               **options)
                out[f"{label} in memory"] = {**_work(result), "extra_mb": _peak_mb() - before}
    return out


def _solve_task(problem, solver: str, options: dict) -> dict:
    """A solve on a Dask worker: the result and the worker's peak memory around it."""
    from camplan.solvers import solve

    _reset_peak()
    before = _rss_mb()
    result = solve(problem, solver, seed=0, **options)
    return {**_work(result), "extra_mb": _peak_mb() - before, "peak_mb": _peak_mb()}


def _warm_up() -> None:
    """Import the solvers and compile (or load) their kernels, so a task measures its solve."""
    from camplan.solvers._coverage import warm_up
    from camplan.solvers.greedy import warm_up_kernels

    warm_up()
    warm_up_kernels()


def part_cluster(spacing: float, memory_limit: str) -> dict:
    from camplan.solvers import solve
    from camplan.visibility.cluster import client_from_options

    study = _dense_room10(spacing)
    with tempfile.TemporaryDirectory() as scratch:
        sharded = study.visibility(progress=False, shard_dir=Path(scratch) / "shards",
                                   tile_pairs=1 << 21)
        problem = study.problem(sharded)
        out = {"targets": sharded.shape[0], "candidates": sharded.shape[1],
               "nnz": sharded.nnz, "memory_limit": memory_limit,
               "problem_csr_mb": sharded.nnz * 12 / 1e6}
        here = {solver: _work(solve(problem, solver, seed=0, **options))
                for solver, options in (("greedy", {}), ("stochastic-greedy", {}),
                                        ("randgreedi", {"parts": 2}))}
        with client_from_options(workers=2, memory_limit=memory_limit) as client:
            client.wait_for_workers(2)
            client.run(_warm_up)
            out["worker_rss_mb"] = sorted(client.run(_rss_mb).values())
            for solver, options in (("greedy", {}), ("stochastic-greedy", {})):
                task = client.submit(_solve_task, problem, solver, options, pure=False)
                out[solver] = {**task.result(), "same": task.result()["chosen"]
                               == here[solver]["chosen"]}
            client.run(_reset_peak)
            result = solve(problem, "randgreedi", seed=0, client=client)
            out["randgreedi"] = {**_work(result), "same": _work(result)["chosen"]
                                 == here["randgreedi"]["chosen"],
                                 "peak_mb": sorted(client.run(_peak_mb).values())}
    return out


# ---------------------------------------------------------------------------- report



def _out_of_core_table(sizes: list[dict]) -> str:
    rows = []
    for r in sizes:
        for label in ("greedy", "stochastic-greedy"):
            streamed, memory = r[f"{label} out of core"], r.get(f"{label} in memory")
            rows.append([f"{r['targets']:,}", f"{r['nnz']:.3g}", r["shards"],
                         f"{r['problem_csr_mb']:.0f}", f"{r['load']:.1f}", label,
                         streamed["objective"], f"{streamed['seconds']:.1f}",
                         "—" if memory is None else f"{memory['seconds']:.1f}",
                         streamed["blocks_read"], f"{streamed['extra_mb']:.0f}",
                         "—" if memory is None else f"{memory['extra_mb']:.0f}",
                         "—" if memory is None else memory["chosen"] == streamed["chosen"]])
    return markdown_table(["targets M", "non-zeros", "shards", "CSR of the problem (MB)",
                           "load avg", "solver", "objective", "seconds out of core",
                           "seconds in memory", "blocks read", "MB added by the solve, out of core",
                           "MB added in memory", "same placement"], rows)


def _cluster_text(r: dict) -> str:
    rows = [["candidates × targets", f"{r['candidates']:,} × {r['targets']:,}"],
            ["non-zeros", f"{r['nnz']:.3g}"],
            ["the problem's CSR alone, in memory (12 B per non-zero)",
             f"{r['problem_csr_mb']:.0f} MB"],
            ["memory limit per worker", r["memory_limit"]],
            ["worker resident memory before the solves (kernels loaded)",
             " / ".join(f"{v:.0f}" for v in r["worker_rss_mb"]) + " MB"],
            ["load avg before", f"{r['load']:.1f}"]]
    for solver in ("greedy", "stochastic-greedy"):
        s = r[solver]
        rows.append([f"{solver} on a worker: objective, seconds, blocks read, worker peak "
                     "(MB added by the solve), same as in the client",
                     f"{s['objective']}, {s['seconds']:.1f} s, {s['blocks_read']}, "
                     f"{s['peak_mb']:.0f} MB (+{s['extra_mb']:.0f}), {s['same']}"])
    s = r["randgreedi"]
    rows.append(["randgreedi on both workers: objective, seconds, worker peaks, same as "
                 "without the cluster", f"{s['objective']}, {s['seconds']:.1f} s, "
                 + " / ".join(f"{v:.0f}" for v in s["peak_mb"]) + f" MB, {s['same']}"])
    return markdown_table(["quantity", "value"], rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller instances")
    parser.add_argument("--part", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.part:
        function = {"city": part_city, "dense": part_dense, "out_of_core": part_out_of_core,
                    "cluster": part_cluster}[args.part[0]]
        print(json.dumps(function(*json.loads(args.part[1]))))
        return
    blocks = 6 if args.quick else 10
    settings = [[1, 8], [3, 64]] if args.quick else [[1, 8], [1, 64], [3, 64], [3, 256]]
    spacings = [0.4, 0.3] if args.quick else [0.3, 0.2, 0.15]
    city = fresh_part(__file__, "city", blocks)
    print("city done", flush=True)
    dense = fresh_part(__file__, "dense", 0.3, settings)
    print("dense done", flush=True)
    sizes = [fresh_part(__file__, "out_of_core", s, s >= 0.2) for s in spacings]
    print("out of core done", flush=True)
    cluster = fresh_part(__file__, "cluster", spacings[-1], "600MB")
    dense_load = dense.pop("load")
    body = [
        f"## 1. Stochastic greedy on the largest city district ({blocks} × {blocks} blocks)",
        f"`{city['problem']}`, load avg {city['load']:.1f}. Stochastic greedy draws "
        "s = ⌈(n/m) ln(1/ε)⌉ candidates per step (n = "
        f"{city['n']:,}, m = {city['m']}); *lazy in sample* evaluates them in decreasing "
        "stale gain and stops once no bound can beat the best fresh gain — the same "
        "placement for the same seed. Gain evaluations are counted alike for every solver "
        "(one per candidate whose gain is computed; lazy greedy's first pass over all n "
        "included; randgreedi: its parts' and its union's greedy runs together).",
        _run_table(city["runs"]),
        _summary(city["runs"], city["n"]),
        "Stochastic greedy evaluates about n · ln(1/ε) gains in all (each of m steps draws "
        "(n/m) ln(1/ε)), lazy greedy here about 2n, so 5× fewer than lazy greedy would mean "
        "looking at under 0.4 n candidates; the objective, though, rises with the sample "
        "size alone (the rows by ε, every seed alike) — what a sample that misses the "
        "step's best candidate gives, on a district where each camera sees a small "
        "neighbourhood and m = 1000 of n are chosen (k = 1: the objective is the surrogate, "
        "no truncation). Lazy evaluation inside the sample keeps the "
        "placement and cuts the evaluations to about lazy greedy's first pass, which makes "
        "a small ε cheap.",
        f"## 2. Dense room10, 0.3 m target grid (load avg {dense_load:.1f})",
        "Every camera sees a large part of the room, so each addition lowers many "
        "candidates' gains and lazy greedy's stale bounds are often wrong: it re-evaluates "
        "many candidates per step, the more the larger m and k.",
        *[f"`{v['problem']}`\n\n" + _run_table(v["runs"]) + "\n\n"
          + _summary(v["runs"], v["n"]) for v in dense.values()],
        "## 3. Solving from shards: memory against the number of targets",
        "Dense room10 at three target grids, each size in a fresh process: the matrix built "
        "as shards of about 2²¹ pairs, then greedy and stochastic greedy (ε = 0.01) solve "
        "from the shards (`study.problem(sharded)`), reading one block at a time. "
        "*MB added* is the process's peak resident memory during the solve minus its "
        "resident memory just before (peak reset first). The in-memory solve (the CSR "
        "assembled) is run for comparison only where it fits this shared machine.",
        _out_of_core_table(sizes),
        "## 4. A matrix larger than the workers' memory limit",
        "The largest size of part 3, built as shards; a 2-worker `LocalCluster` whose "
        "workers each have the memory limit below (Dask pauses a worker at 80 % of it and "
        "restarts it at 95 %). The in-memory problem alone would need the CSR size below, "
        "and the solvers' column-wise copy as much again.",
        _cluster_text(cluster),
    ]
    write_result("scale_solvers.md", "Solvers at scale: stochastic greedy and out-of-core solving",
                 "\n\n".join(body), __file__)


if __name__ == "__main__":
    main()
