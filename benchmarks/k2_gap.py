"""k = 2: the gap at a time limit before and after coverage-aware presolve and symmetry.

On room10's own 1 m grid and on complex2 (their FIX problems: m = 8, k = 2):

- before: ``camplan.solve(problem, "bip", time_limit=T)`` — HiGHS on the compact BIP after
  bip's own row collapsing and grouped dominance;
- auto: the default portfolio (`camplan.solvers.auto`) at the same limit, i.e. a better
  incumbent (annealing beside bip) with bip's bound;
- after: `camplan.problems.presolve.presolve` (rules valid for k = 2: collapsing, grouped
  dominance; column dominance is k = 1 only), then the Schreier–Sims ordering constraints
  of `camplan.problems.symmetry` (y_a ≥ y_b) added to the same compact model, solved by the
  same HiGHS build with bip's options (relative gap 1e-4, the same seed), the placement
  mapped back (`reductions.lift`) and evaluated on the original problem.

The gap is (bound − value) / value as every solver reports it. HiGHS detects and handles
symmetry itself (``mip_detect_symmetry``, on by default) in both runs.

Beside them, the lifted SDP bound (`camplan.solvers.bounds.bound(problem, "sdp")`, its
default lift and memory limit) with its own, longer limit: the LP of max 2-coverage is weak
for a structural reason, and the SDP is the stronger relaxation camplan has. The last
columns put the best placement found against the tightest bound proven by anyone.
Writes ``results/k2_gap.md`` with the machine load.

    python benchmarks/k2_gap.py [--time-limit 60] [--sdp-time-limit 300]
                                [--studies room10 complex2]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from _report import ENVIRONMENTS, markdown_table, write_result

import camplan
from camplan.problems import Problem, formulate
from camplan.problems.presolve import presolve
from camplan.problems.reductions import lift
from camplan.problems.symmetry import find_symmetries
from camplan.solvers import _highs, solve
from camplan.solvers.base import _tightened
from camplan.solvers.bounds import bound
from camplan.solvers.sdp import SdpTooLargeError


def after(problem: Problem, time_limit: float) -> dict:
    """Presolve + symmetry breaking + HiGHS on the compact model (see the module docs)."""
    import highspy

    started = time.perf_counter()
    reduced, report = presolve(problem)
    symmetries = find_symmetries(reduced)
    pairs = symmetries.pairs()
    formulation = formulate(reduced)
    highs = _highs.new_highs()
    _highs.load(highs, formulation)
    columns = np.arange(formulation.n_columns)[formulation.columns["b"]]
    for a, b in pairs:
        highs.addRow(0.0, highspy.kHighsInf, 2, np.array([columns[a], columns[b]], np.int32),
                     np.array([1.0, -1.0]))
    _highs.set_options(highs, {"mip_rel_gap": 1e-4, "random_seed": 0,
                               "time_limit": max(time_limit - (time.perf_counter() - started),
                                                 0.01)})
    highs.run()
    info = highs.getInfo()
    chosen = lift(formulation.placement(highs.getSolution().col_value), report.dominator)
    value = problem.objective(chosen) if problem.is_feasible(chosen) else None
    bound = _tightened(problem, float(info.mip_dual_bound))
    return {"objective": value, "bound": bound,
            "gap": None if value is None else max(bound - value, 0.0) / max(abs(value), 1e-9),
            "status": _highs.model_status(highs), "seconds": time.perf_counter() - started,
            "presolve": report.summary(), "generators": int(symmetries.generators.shape[0]),
            "pairs": len(pairs), "nodes": int(info.mip_node_count)}


def sdp(problem: Problem, time_limit: float) -> tuple[float | None, str]:
    """The lifted SDP's proven bound (None when there is none) and what to show of it."""
    started = time.perf_counter()
    try:
        value = bound(problem, "sdp", time_limit=time_limit)
    except SdpTooLargeError as error:
        return None, f"not built: {str(error).split(' (')[0].removeprefix('sdp: ')}"
    except RuntimeError:
        return None, f"no bound within {time_limit:g} s"
    return value, f"{value:g} in {time.perf_counter() - started:.0f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--sdp-time-limit", type=float, default=300.0)
    parser.add_argument("--studies", nargs="*", default=["room10", "complex2"])
    args = parser.parse_args()

    rows, halved, auto_halved, best_halved = [], 0, 0, 0
    for name in args.studies:
        study = camplan.load_study(ENVIRONMENTS / f"{name}.yaml")
        problem = study.problem() if study.requirement.cameras is not None \
            else study.problem(cameras=8)
        problem = problem.replace(k=2)
        before = solve(problem, "bip", time_limit=args.time_limit)
        now = after(problem, args.time_limit)
        portfolio = solve(problem, "auto", time_limit=args.time_limit)
        auto_ratio = portfolio.gap / before.gap if before.gap and portfolio.gap is not None \
            else None
        ratio = (now["gap"] / before.gap) if before.gap and now["gap"] is not None else None
        halved += ratio is not None and ratio <= 0.5
        auto_halved += auto_ratio is not None and auto_ratio <= 0.5
        sdp_bound, sdp_shown = sdp(problem, args.sdp_time_limit)
        best = max(v for v in (before.objective, now["objective"], portfolio.objective)
                   if v is not None)
        tightest = min(b for b in (before.bound, now["bound"], portfolio.bound, sdp_bound)
                       if b is not None)
        best_gap = max(tightest - best, 0.0) / best
        best_ratio = best_gap / before.gap if before.gap else None
        best_halved += best_ratio is not None and best_ratio <= 0.5
        rows.append([
            name, f"{problem.n_targets} × {problem.n_candidates}", problem.cameras,
            f"{before.objective:g} / {before.bound:g}", f"{100 * before.gap:.2f} %",
            before.info.get("nodes"), now["presolve"],
            f"{now['generators']} generators, {now['pairs']} pairs",
            f"{now['objective']:g} / {now['bound']:g}", f"{100 * now['gap']:.2f} %",
            now["nodes"], "–" if ratio is None else f"{ratio:.2f}",
            f"{portfolio.objective:g} / {portfolio.bound:g}", f"{100 * portfolio.gap:.2f} %",
            portfolio.info.get("found_by", ""),
            "–" if auto_ratio is None else f"{auto_ratio:.2f}",
            sdp_shown, f"{best:g} / {tightest:g}", f"{100 * best_gap:.2f} %",
            "–" if best_ratio is None else f"{best_ratio:.2f}",
        ])
        print(" | ".join(str(v) for v in rows[-1]), flush=True)
    header = ["study", "targets × candidates", "m", "before: value / bound", "gap before",
              "nodes before", "presolve (k = 2 rules)", "symmetry found",
              "after: value / bound", "gap after", "nodes after", "gap after / before",
              "auto: value / bound", "auto gap", "auto's placement by", "auto gap / before",
              f"SDP bound (limit {args.sdp_time_limit:g} s)",
              "best value / tightest bound", "gap", "gap / before"]
    load = " / ".join(f"{value:.1f}" for value in os.getloadavg())
    body = "\n\n".join([
        f"FIX, k = 2, time limit {args.time_limit:g} s per run, seed 0, default threads. "
        "Before: `bip`. After: presolve + symmetry-breaking rows on the same compact model "
        "and the same HiGHS (see the script's docstring). auto: `camplan.solve(problem, "
        "'auto')` at the same limit — the better incumbent from annealing beside bip.",
        markdown_table(header, rows),
        f"The gap halved with presolve + symmetry on {halved} of {len(rows)} studies, with "
        f"auto on {auto_halved} of {len(rows)}, and between the best placement and the "
        f"tightest bound (the SDP's included, with its longer limit) on {best_halved} of "
        f"{len(rows)}.",
        "Why it may not move: for k = 2 only row collapsing and grouped dominance are valid, "
        "and `bip` applies both already; the ordering constraints only exist where "
        "`find_symmetries` verifies a symmetry (room10's obstacle and complex2's clutter "
        "leave none to find, unlike `square`, whose dihedral group it finds). The remaining "
        "gap is the weak LP of max 2-coverage (densest-subgraph-like), which neither rule "
        "touches. The SDP relaxation is stronger where it can be built, at a cost: its lifted "
        "model grows with the products of cameras that see a sample together, and it needs "
        "far more time than the MIP's limit.",
        f"Machine load (os.getloadavg, 1/5/15 min) at the end: {load} on 2 shared cores.",
    ])
    write_result("k2_gap.md", "k = 2 gap before / after presolve and symmetry", body, __file__)


if __name__ == "__main__":
    main()
