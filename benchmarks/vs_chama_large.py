"""The ``--large`` part of `vs_chama` (``python benchmarks/vs_chama.py --large [--huge]``):
bip-benders against bip and chama on the halls of ~10⁴–10⁶ collapsed rows, each run in its own
memory-capped process, and their report ``results/vs_chama_large.md`` (with ``--huge-only``,
``results/vs_chama_huge.md``: a run of the ~10⁶-row hall alone leaves the full table alone).

The instances (`vs_chama.hall`, `LARGE`, `HUGE`), the timed runs (`run_camplan`,
`run_chama`) and the verdict of a row (`benders_result`) are `vs_chama`'s; this module holds
the isolation of a run (`run_isolated`), the limits given to bip and chama (`RATIO`), and the
table.
"""

from __future__ import annotations

import argparse
import importlib.util
import multiprocessing
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from _report import markdown_table, write_result
from vs_chama import (
    HUGE,
    LARGE,
    benders_result,
    hall,
    load,
    pyomo_solver_name,
    run_camplan,
    run_chama,
    shown,
    synthetic,
)

from camplan.problems import Problem

#: The command's script, named in the results file.
SCRIPT = str(Path(__file__).with_name("vs_chama.py"))


def _isolated_child(kind: str, path: str, limit: float, memory_gib: float | None,
                    connection) -> None:
    """One timed run in a fresh process: warm-up on a small instance (imports, JIT, HiGHS's
    threads, Pyomo's plugin), then the instance of ``path``; sends the run's dict with the
    process's peak RSS. Above ``memory_gib`` of address space, allocations fail."""
    if memory_gib is not None:
        cap = int(memory_gib * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    saved = np.load(path)
    problem = Problem.from_coverage(
        sp.csr_matrix((saved["data"], saved["indices"], saved["indptr"]),
                      shape=tuple(saved["shape"])),
        "fix", k=1, cameras=int(saved["cameras"]), groups=saved["groups"],
        weights=saved["weights"])
    small = synthetic(10)
    try:
        if kind == "chama":
            solver = pyomo_solver_name()
            run_chama(small, solver, 10.0)
            run = run_chama(problem, solver, limit)
        else:
            run_camplan(small, 10.0, kind)
            run = run_camplan(problem, limit, kind)
            run.pop("trace")
    except MemoryError:
        run = {"seconds": None, "objective": None, "bound": None,
               "status": f"out of memory (address space capped at {memory_gib:g} GiB)"}
    run["peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    connection.send(run)


def run_isolated(kind: str, path: str, limit: float, memory_gib: float | None,
                 grace: float = 600.0) -> dict:
    """``kind`` ("bip", "bip-benders" or "chama") on the saved instance ``path`` in a spawned
    process, so that its peak memory is its own and an out-of-memory, a crash or a run past
    ``limit + grace`` seconds is recorded as its status instead of ending the benchmark."""
    context = multiprocessing.get_context("spawn")
    receiver, sender = context.Pipe(duplex=False)
    process = context.Process(target=_isolated_child,
                              args=(kind, path, limit, memory_gib, sender))
    started = time.perf_counter()
    process.start()
    sender.close()
    run = None
    try:
        if receiver.poll(limit + grace):
            run = receiver.recv()
    except EOFError:  # the child died without answering
        run = None
    process.join(timeout=10)
    if process.is_alive():
        process.kill()
        process.join()
    if run is None:
        status = (f"killed {limit + grace:g} s after the start" if process.exitcode in
                  (-9, None) else f"crashed (exit code {process.exitcode}; out of memory?)")
        run = {"seconds": time.perf_counter() - started, "objective": None, "bound": None,
               "status": status, "peak_mib": None}
    return run


def save_instance(problem: Problem, path: str) -> None:
    """What `_isolated_child` reads back: the (collapsed) matrix, weights, m and groups."""
    matrix = problem.matrix.tocsr()
    groups = np.full(problem.n_candidates, -1)
    members = problem.groups.tocoo()
    groups[members.col] = members.row
    np.savez(path, data=matrix.data, indices=matrix.indices, indptr=matrix.indptr,
             shape=np.array(matrix.shape), weights=problem.weights, groups=groups,
             cameras=problem.cameras)


#: bip and chama get at least this multiple of bip-benders' proof time on a hall, so that
#: a stop at their limit shows a ratio ≥ RATIO (their proof would take longer than the limit).
RATIO = 5.0

#: Seconds past its limit after which a hall run is killed (chama's Pyomo model building is
#: outside HiGHS's time limit).
GRACE = 120.0


#: chama's run when chama or Pyomo is not importable here (``pip install -e ".[bench]"``).
NOT_INSTALLED = {"seconds": None, "objective": None, "bound": None, "status": "not installed",
                 "peak_mib": None}


def chama_installed() -> bool:
    """Whether chama and Pyomo are importable (else chama's runs are recorded as not run)."""
    return all(importlib.util.find_spec(name) is not None for name in ("chama", "pyomo"))


def main_large(args: argparse.Namespace) -> None:
    """The halls: bip-benders first, then bip and chama with a limit of at least RATIO × its
    proof time; each run in its own process (peak memory, out-of-memory recorded). The
    results file is rewritten after every hall."""
    began = time.perf_counter()
    sizes = HUGE if args.huge_only else {**LARGE, **(HUGE if args.huge else {})}
    rows, verdicts = [], []
    with tempfile.TemporaryDirectory() as folder:
        for name, parameters in sizes.items():
            started = time.perf_counter()
            problem = hall(**parameters)
            built = time.perf_counter() - started
            print(f"{name}: {problem.n_targets} rows × {problem.n_candidates}, "
                  f"{problem.matrix.nnz} non-zeros, built in {built:.0f} s", flush=True)
            path = os.path.join(folder, "hall.npz")
            save_instance(problem, path)
            limit = args.huge_time_limit if name in HUGE else args.large_time_limit
            benders = run_isolated("bip-benders", path, limit, args.memory_limit, GRACE)
            others_limit = limit
            if benders["status"] == "optimal":
                others_limit = max(others_limit, np.ceil(1.02 * RATIO * benders["seconds"]))
            others_limit = min(others_limit, args.max_others_limit)
            ours = run_isolated("bip", path, others_limit, args.memory_limit, GRACE)
            theirs = (run_isolated("chama", path, others_limit, args.memory_limit, GRACE)
                      if chama_installed() else dict(NOT_INSTALLED))
            rows.append(large_row(name, problem, parameters, built, limit,
                                  others_limit, benders, ours, theirs))
            verdicts.append(benders_verdict(problem, ours, benders, theirs))
            print(" | ".join(str(v) for v in rows[-1]), flush=True)
            pending = [other for other in sizes if other not in
                       [row[0] for row in rows]]
            write_large(args, rows, verdicts, (time.perf_counter() - began) / 60, pending)


def write_large(args: argparse.Namespace, rows: list, verdicts: list, minutes: float,
                pending: list[str]) -> None:
    """results/vs_chama_large.md (vs_chama_huge.md with ``--huge-only``) from the halls run so
    far (``pending``: not yet run)."""
    if chama_installed():
        import chama
        import pyomo.version

        about_chama = (f"chama {chama.__version__} (Pyomo {pyomo.version.version}, HiGHS "
                       f"through `{pyomo_solver_name()}`)")
    else:
        about_chama = ("chama (NOT INSTALLED in this run: its column is empty and the "
                       "comparison with it is not judged; `pip install -e \".[bench]\"`)")
    met = [v for v in verdicts if v is not None]
    body = "\n\n".join([
        (f"PARTIAL: {', '.join(pending)} not run yet; " if pending else "")
        + f"Run time of this benchmark: {minutes:.0f} min "
        f"(`python benchmarks/vs_chama.py --large{flag(args)}`); "
        f"machine load (os.getloadavg, 1/5/15 min) at the end: {load()}.",
        "k = 1 FIX on synthetic halls (`hall` in the script: wall candidates, 60° field of "
        "view, random reach, random target positions × 16 facings), collapsed before anyone "
        "sees them, so all three solve the same rows. `bip-benders` (branch-and-Benders-cut "
        "after Cordeau, Furini & Ljubić 2019, SCIP) runs first with a limit of "
        f"{args.large_time_limit:g} s ({args.huge_time_limit:g} s on the ~10⁶-row hall); "
        f"`bip` (compact model, HiGHS) and {about_chama} then get "
        "max(that limit, "
        f"{RATIO:g} × 1.02 × bip-benders' proof time), at most {args.max_others_limit:g} s. "
        "So when they stop at that limit their proof would take longer than the seconds "
        "they ran, and the ratio shown as '≥ x' is a lower bound (their seconds / "
        "bip-benders' seconds). A run still "
        f"going {GRACE:g} s past its limit is killed and recorded so. Each run is a "
        "fresh process (warmed up on a 10 m room first; timing from the `Problem`, for chama "
        "from its input tables) with its address space capped at "
        f"{args.memory_limit:g} GiB; 'peak MiB' is that process's peak resident memory, the "
        "matrix included. Default relative gap 1e-4 everywhere.",
        markdown_table(["instance", "rows × candidates", "non-zeros", "m", "build s",
                        "limits s (benders / others)", "bip-benders: value / bound (status)",
                        "bip-benders s", "bip-benders peak MiB", "bip: value / bound (status)",
                        "bip s", "bip peak MiB", "chama: value / bound (status)", "chama s",
                        "chama peak MiB", "bip s / benders s", "chama s / benders s",
                        "result"], rows),
        f"At ≥ 10⁵ rows, bip-benders proved the optimum at least {RATIO:g}× faster than both "
        f"(a side stopped at its limit counts as slower only when that limit is ≥ {RATIO:g}× "
        f"bip-benders' time; a side that did not run leaves the instance unjudged) on "
        f"{sum(met)} of {len(met)} judged instances. Where two sides proved "
        "an optimum it is the same one, unless the row says otherwise.",
    ])
    name, rows_named = (("vs_chama_huge.md", "~10⁶") if args.huge_only
                        else ("vs_chama_large.md", "10⁴–10⁶"))
    write_result(name, f"bip-benders vs bip and chama at {rows_named} rows", body, SCRIPT)


def flag(args: argparse.Namespace) -> str:
    """The hall option of the command line that ran."""
    return " --huge-only" if args.huge_only else " --huge" if args.huge else ""


def large_row(name: str, problem: Problem, parameters: dict, built: float,
              benders_limit: float, others_limit: float, benders: dict, ours: dict,
              theirs: dict) -> list:
    def ratio(run: dict) -> str:
        if benders["status"] != "optimal" or not benders["seconds"]:
            return "–"
        if run["status"] == "optimal":
            return f"{run['seconds'] / benders['seconds']:.2f}"
        if run["objective"] is not None or run["status"].startswith("killed"):
            # It ran this long without a proof (HiGHS may stop a little before the limit we
            # gave, on its own clock), so its proof would take longer.
            return f"≥ {run['seconds'] / benders['seconds']:.2f}"
        return "–"  # out of memory or crashed: no time to compare

    def peak(run: dict) -> str:
        return "–" if run.get("peak_mib") is None else f"{run['peak_mib']:.0f}"

    def seconds(run: dict) -> str:
        return "–" if run["seconds"] is None else f"{run['seconds']:.2f}"

    result = benders_result(benders, ours, theirs)
    return [name, f"{problem.n_targets} × {problem.n_candidates}", problem.matrix.nnz,
            problem.cameras, f"{built:.0f}", f"{benders_limit:g} / {others_limit:g}",
            shown(benders), seconds(benders), peak(benders), shown(ours), seconds(ours),
            peak(ours), shown(theirs), seconds(theirs), peak(theirs), ratio(ours),
            ratio(theirs), result]


def benders_verdict(problem: Problem, ours: dict, benders: dict, theirs: dict) -> bool | None:
    """At ≥ 10⁵ rows: did bip-benders prove the optimum ≥ RATIO× faster than both? A side
    that stopped at its limit counts as slower only if it ran ≥ RATIO × bip-benders' time
    (a crash or an out-of-memory counts as not proving). None below 10⁵ rows, or when a side
    did not run (not installed)."""
    if problem.n_targets < 90_000 or NOT_INSTALLED["status"] in (ours["status"],
                                                                 theirs["status"]):
        return None
    if benders["status"] != "optimal":
        return False
    return all((other["seconds"] or 0.0) >= RATIO * benders["seconds"]
               if other["status"] == "optimal" or other["objective"] is not None
               else True for other in (ours, theirs))
