"""The tables and prose of ``results/scale.md``, from the measurements ``scale.py`` takes.

Each function turns the dictionaries of ``scale.run_one``, ``run_dense`` or ``run_big`` (one
fresh process each, the best of three for the timed builds) into Markdown: the serial
fraction of the 1-thread build, where the Dask build's time goes, the extrapolation to
10^5 candidates × 10^7 targets on 100 workers, the solver sweeps and the out-of-core run.
"""

from __future__ import annotations

import math

import numpy as np
from _report import markdown_table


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
             "partly: the work estimate and the CSR fill on threads, each block's row "
             "count while the tiles run; the context and the rest no"],
            ["total", f"{total:.3f}", "100%", ""]]
    strict, bound = p["caller"] / total, (p["caller"] + other) / total
    return (markdown_table(["phase (1 thread)", "CPU s", "share", "runs in parallel"], rows)
            + f"\n\nSerial fraction s between {strict:.1%} (the calling thread only, all "
            "of it counted serial) and "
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
            ["scene (mesh, candidates) broadcast to both workers, timed apart (s)",
             f"{dask['broadcast_seconds']:.3f}"],
            ["scene bytes / the targets' spans, all together (sent once each)",
             f"{dask['scene_bytes'] / 1e6:.1f} MB / {dask['span_bytes'] / 1e6:.1f} MB"],
            ["the whole context, pickled (what each worker would otherwise hold)",
             f"{dask['context_bytes'] / 1e6:.1f} MB"],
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
    bandwidth = 3 * dask["scene_bytes"] / dask["broadcast_seconds"]  # one link, B/s
    per_candidate = dask["scene_bytes"] / dask["candidates"]  # the mesh included
    per_target = dask["span_bytes"] / dask["targets"]
    scene_bytes, span_bytes = n * per_candidate, m * per_target
    hops = 2 + 2 * math.ceil(math.log(workers) / math.log(3))
    broadcast = hops * scene_bytes / bandwidth
    upload = span_bytes / bandwidth  # every span once, out of the client's one link
    returned = nonzeros * 4  # int32 rows; columns travel as one count per candidate
    back = returned / bandwidth
    assembly = dask["assembly_seconds"] / dask["nnz"] * nonzeros
    extra = max(dask["seconds"] - dask["broadcast_seconds"] - dask["assembly_seconds"]
                - dask["phases"]["tiles"] / 2, 0.0) / max(dask["tiles"], 1)
    core = max(compute, scheduling, upload) + tasks / workers * extra
    rows = [["pairs N·M", f"{pairs:.3g}"],
            ["c: CPU s per pair (1 thread, largest city)", f"{per_pair:.3g}"],
            ["t: mean task CPU s (2 Dask workers, largest city)", f"{task_seconds:.3g}"],
            ["tasks = min(10^5, max(W, N·M·c / t))", f"{tasks:.3g}"],
            ["compute N·M·c / W (s)", f"{compute:.4g}"],
            ["scheduler: tasks × 1 ms (s)", f"{scheduling:.4g}"],
            ["e: measured extra time per task here (wall − broadcast − assembly − task CPU/2) "
             "/ tasks (s)", f"{extra:.3g}"],
            ["b: one link's effective bandwidth = 3 × scene bytes / measured 2-worker "
             "broadcast (MB/s)",
             f"{bandwidth / 1e6:.0f}"],
            [f"scene per worker B = N × {per_candidate:.0f} B (measured per candidate, mesh "
             "included)", f"{scene_bytes / 1e9:.3g} GB"],
            [f"broadcast (2 + 2·⌈log₃ W⌉)·B / b = {hops}·B / b (s)", f"{broadcast:.4g}"],
            [f"targets' spans S = M × {per_target:.1f} B (measured per target), each sent "
             "once: upload S / b (s)", f"{span_bytes / 1e9:.3g} GB / {upload:.4g}"],
            ["nonzeros at the measured density", f"{nonzeros:.3g}"],
            ["blocks returned (4 B per nonzero) / b (s)", f"{returned / 1e9:.3g} GB / "
             f"{back:.4g}"],
            ["CSR assembly in the client at the measured s per nonzero (s)", f"{assembly:.4g}"],
            ["estimated wall ≈ broadcast + max(compute, scheduler, upload) + tasks/W·e (s), "
             "shards",
             f"{broadcast + core:.4g}"],
            ["… + blocks returned + assembly (s), in-memory CSR",
             f"{broadcast + core + back + assembly:.4g}"]]
    return markdown_table(["quantity", "value"], rows)


def memory_table(runs: list[dict]) -> str:
    """Worker peak memory of the sharded build against the number of targets (one scene)."""
    rows = [[f"{r['spacing']:g}", r["targets"], f"{r['pairs']:.3g}",
             " / ".join(f"{p:.0f}" for p in r["peak_mb"]), r["tiles"],
             f"{r['span_bytes'] / 1e6:.1f}", f"{r['context_bytes'] / 1e6:.1f}",
             f"{r['seconds']:.2f}", f"{r['load']:.1f}"] for r in runs]
    return markdown_table(["target grid (m)", "targets", "pairs", "worker peak MB",
                           "tasks", "spans sent (MB)", "whole context pickled (MB)",
                           "wall s", "load avg before"], rows)


def intro_text(runs: int) -> str:
    """The paragraph before the sizes table (its tile sizes read from camplan)."""
    from camplan.visibility.build import DASK_TILE_WORK as dask_tile_work
    from camplan.visibility.build import TILE_WORK as tile_work
    from camplan.visibility.cluster import IN_FLIGHT_PER_WORKER as in_flight
    from camplan.visibility.tiles import SPAN_SAMPLES as task_span

    return (
        "Districts from `environments/make_city.py` (seed 0). Each run is a fresh process; "
        f"every mode runs {runs} times, the modes of a district taking turns, and the "
        "table shows the best run (minimum wall seconds: its pairs/s, speed-up, memory, bytes, "
        "tiles and CPU) beside every run's wall seconds and the load average before each. "
        "The Dask runs start a 2-worker `LocalCluster` (processes, one thread each), warm the "
        "workers' kernels on a two-candidate matrix, then time the build. Peak MB is the "
        "process's peak resident memory (threads) or each worker's, reset before the timed "
        "build (Dask); MB moved is what the client sent — the scene (mesh and candidates) "
        "to both workers, each task's span of the targets once — plus the sparse blocks "
        "returned (0 blocks with shards). Tiles are sized by estimated work (target "
        f"samples within the candidates' depth of field): about 2^{tile_work.bit_length() - 1} "
        f"samples on threads, 2^{dask_tile_work.bit_length() - 1} per Dask task (at least "
        "four tiles per worker). On Dask a tile column spans about "
        f"2^{task_span.bit_length() - 1} target samples at most; the spans go one after "
        "another (largest estimated work first, and each span's tasks largest first), at "
        f"most {in_flight} tasks per worker out at once, each span released once its tasks "
        "are done, so a worker holds about one span of the targets; a span travels with "
        "each per-sample target field once per position where every position repeats it. "
        "*Mean tile CPU s* is the tiles' own CPU time over their number. *Same* "
        "compares the best run's CSR with the best 1-thread run's bit for bit. The machine "
        "is shared: a loaded machine slows the 2-way runs most. The *control* runs two "
        "1-thread builds in two processes at once (its wall time: the later one's; its "
        "pairs/s and speed-up count both builds' work): see the section after the table.")


#: The prose after the extrapolation table.
EXTRAPOLATION_TEXT = (
    "The formula assumes the cost per pair measured here carries over. The kernel skips "
    "runs of 32 target positions whose bounding box lies beyond a candidate's depth of "
    "field or outside its field of view, so c already includes that culling at the "
    "largest district measured; a larger "
    "district has a larger share of far pairs (lower c, lower density), which makes the "
    "compute and nonzero figures upper estimates. The broadcast and the blocks' return "
    "are priced at the broadcast's effective bandwidth measured here over loopback "
    "(serialisation on both ends included; a real network may not reach it), with the "
    "rounds of Dask's broadcast: the client hands the scene to "
    "the scheduler, which gives it to one worker and then replicates it with a branching "
    "factor of 2, so every round triples the holders. e is what the 2-worker build spent "
    "beyond compute, broadcast and assembly, per task; on a loaded machine it also holds "
    "the time the workers waited for a core. The targets are not broadcast: each span "
    "leaves the client once, so their upload is priced at one link's bandwidth and "
    "overlaps the compute (the estimate takes the larger of the two). The CSR assembly is "
    "priced at its measured seconds per nonzero on this client (its threads); with shards "
    "it is not needed.")


def solver_table(runs: dict) -> str:
    """The sweep of ``scale._solvers`` as a table: means over the seeds, the worst ratio, and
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


def big_table(big: dict) -> str:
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


def speedup_table(largest: dict) -> tuple[str, dict]:
    """Turn by turn at the largest size: wall seconds, kernel CPU seconds and speed-ups, raw
    and divided by the machine's speed in that run (see `speedup_text`); with the medians
    over the turns (``medians``: raw and normalised 2-thread speed-up, the control's, and the
    Dask overheads over 2 threads)."""
    one, two, pair = largest["threads-1"], largest["threads-2"], largest["pair-1"]
    dask, shards = largest["dask-2"], largest["dask-2-shards"]

    def pace(mode: dict, turn: int) -> float:  # wall s per kernel CPU s in that run
        return mode["walls"][turn] / mode["kernels"][turn]

    rows, columns = [], {key: [] for key in ("raw", "norm", "pair", "pair_norm", "dask",
                                            "dask_norm", "shards_norm")}
    for turn in range(len(one["walls"])):
        values = {"raw": one["walls"][turn] / two["walls"][turn],
                  "norm": pace(one, turn) / pace(two, turn),
                  "pair": 2 * one["walls"][turn] / pair["walls"][turn],
                  "pair_norm": pace(one, turn) / pace(pair, turn),
                  "dask": dask["walls"][turn] / two["walls"][turn] - 1,
                  "dask_norm": pace(dask, turn) / pace(two, turn) - 1,
                  "shards_norm": pace(shards, turn) / pace(two, turn) - 1}
        for key, value in values.items():
            columns[key].append(value)
        rows.append([turn + 1, " / ".join(f"{m['loads'][turn]:.1f}" for m in (one, two, pair)),
                     *(f"{m['walls'][turn]:.2f} / {m['kernels'][turn]:.2f}"
                       for m in (one, two, pair, dask, shards)),
                     f"{two['kernels'][turn] / one['kernels'][turn]:.2f} / "
                     f"{pair['kernels'][turn] / (2 * one['kernels'][turn]):.2f}",
                     f"{values['raw']:.2f}× / {values['norm']:.2f}×",
                     f"{values['pair']:.2f}× / {values['pair_norm']:.2f}×",
                     f"{values['dask'] * 100:+.0f} % / {values['dask_norm'] * 100:+.0f} %",
                     f"{values['shards_norm'] * 100:+.0f} %"])
    medians = {key: float(np.median(values)) for key, values in columns.items()}
    rows.append(["median", "", "", "", "", "", "", "",
                 f"{medians['raw']:.2f}× / {medians['norm']:.2f}×",
                 f"{medians['pair']:.2f}× / {medians['pair_norm']:.2f}×",
                 f"{medians['dask'] * 100:+.0f} % / {medians['dask_norm'] * 100:+.0f} %",
                 f"{medians['shards_norm'] * 100:+.0f} %"])
    table = markdown_table(
        ["turn", "load before: 1 thread / 2 threads / control",
         "1 thread: wall s / kernel CPU s", "2 threads", "control (two builds at once; kernel "
         "CPU of both)", "2 Dask workers", "2 Dask workers, shards",
         "kernel CPU ÷ 1 thread's: 2 threads / control (per build)",
         "2 threads' speed-up: raw / normalised", "control's speed-up: raw / normalised",
         "Dask over 2 threads: raw / normalised", "Dask with shards over 2 threads, "
         "normalised"], rows)
    return table, medians


def speedup_text(largest: dict) -> str:
    """What the turn-by-turn table measures, with this run's spread of the 1-thread builds."""
    walls, kernels = largest["threads-1"]["walls"], largest["threads-1"]["kernels"]
    return (
        f"The 1-thread builds of this run took {min(walls):.2f}–{max(walls):.2f} s "
        f"({max(walls) / min(walls):.2f}× apart) and their fused kernel "
        f"{min(kernels):.2f}–{max(kernels):.2f} CPU s ({max(kernels) / min(kernels):.2f}× "
        "apart), although every run's kernel does the same work (the same candidates × "
        "positions, on any tiling): on this virtual machine the host lends each virtual core "
        "more or less of a physical one from run to run, idle or not. So a wall-time ratio of "
        "two runs measures the host as much as the build. Each run's *pace*, its wall seconds "
        "per kernel CPU second, divides that out: *normalised* speed-up = pace of the 1-thread "
        "run ÷ pace of the 2-thread run of the same turn (the kernel CPU of a 2-way run counts "
        "both threads). What it does not see is a slowdown the two threads cause each other "
        "(shared cache or memory bandwidth): that is what the *control* measures — two "
        "independent 1-thread builds started at once, sharing nothing but the machine. Its raw "
        "speed-up (twice the 1-thread wall time over the later build's) is the most any 2-way "
        "build could get from the machine in that turn, and its kernel CPU per build against "
        "the 1-thread run's shows what running two at once costs the kernel itself.")
