"""camplan's ``bip`` against chama's ``CoverageFormulation`` on the same coverage matrices.

chama (Sandia's sensor-placement package) builds a Pyomo model of the same FIX problem —
maximize the weighted samples seen by at least k = redundancy + 1 chosen sensors, at most m
sensors, at most one per location through its grouping constraints — and hands it to a MIP
solver; here HiGHS through Pyomo's ``appsi_highs`` interface (or ``highs``, whichever this
Pyomo offers), so both sides use the same HiGHS (highspy). Instances: every bundled study's
FIX problem (the requirement's m, or m = 8 for studies that ask for a coverage instead) and
synthetic wall-camera rooms of growing size. Both get the same time limit; a run that hits it
reports its incumbent and bound. ``bip-benders`` (branch-and-Benders-cut, SCIP) runs beside
``bip`` on every k = 1 instance.

Writes ``results/vs_chama.md`` (run with ``--time-limit 30``: about 20 min here).

``--large`` runs, instead, k = 1 halls with about 10⁴, 10⁵ (and, with ``--huge``, 10⁶) target
rows *after collapsing* (`hall`; the same generator for all three, the 10⁶ one scaled to an
80 m hall) and writes ``results/vs_chama_large.md``. bip-benders runs first; bip and chama
then get at least RATIO (5) × its proof time, so that their stop at the limit is a proven
lower bound on the ratio (capped by ``--max-others-limit``). Every hall run is a fresh
process with a capped address space (``--memory-limit``), so its peak memory is measured
and an out-of-memory or a crash is recorded instead of ending the benchmark. The run time
of ``--large --huge`` is in the results file's first line. The halls' runs and their
report are in ``vs_chama_large.py``.

    pip install -e ".[bench]"        # chama, pyomo
    python benchmarks/vs_chama.py [--time-limit 60] [--studies room10 lab ...] [--no-synthetic]
                                  [--no-studies]
    python benchmarks/vs_chama.py --large [--huge | --huge-only] [--large-time-limit 300]
                                  [--huge-time-limit 600] [--max-others-limit 600]
                                  [--memory-limit 10]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import scipy.sparse as sp
from _report import ENVIRONMENTS, markdown_table, write_result

import camplan
from camplan.problems import Problem
from camplan.solvers import solve


def pyomo_solver_name() -> str:
    """``appsi_highs`` when this Pyomo has it and highspy is importable, else ``highs``."""
    import pyomo.environ as pe

    for name in ("appsi_highs", "highs"):
        try:
            if pe.SolverFactory(name).available(exception_flag=False):
                return name
        except Exception:  # an interface this Pyomo does not have
            continue
    raise SystemExit("Pyomo finds no HiGHS interface (pip install highspy)")


def chama_inputs(problem: Problem):
    """chama's input tables for a problem: coverage (Sensor, Coverage lists), entity weights,
    and the sensor names of every location group. Not timed: this is the conversion a chama
    user does once, from whatever they have."""
    import pandas as pd

    columns = problem.matrix.tocsc()
    sensors = [f"c{i}" for i in range(problem.n_candidates)]
    coverage = pd.DataFrame({
        "Sensor": sensors,
        "Coverage": [columns.indices[columns.indptr[i]:columns.indptr[i + 1]].tolist()
                     for i in range(problem.n_candidates)],
    })
    entity = pd.DataFrame({"Entity": np.arange(problem.n_targets), "Weight": problem.weights})
    rows = problem.groups.tocsr()
    groups = [[sensors[i] for i in rows.indices[rows.indptr[g]:rows.indptr[g + 1]]]
              for g in range(rows.shape[0])]
    return coverage, entity, groups, sensors


def run_chama(problem: Problem, solver: str, time_limit: float) -> dict:
    """chama's model building and solve, timed from its input tables to the chosen sensors."""
    import pyomo.environ as pe
    from chama.optimize import CoverageFormulation, _solve_pyomo_model

    coverage, entity, groups, sensors = chama_inputs(problem)
    start = time.perf_counter()
    formulation = CoverageFormulation()
    formulation.create_pyomo_model(coverage, entity=entity, sensor_budget=problem.cameras,
                                   use_entity_weight=True, redundancy=problem.k - 1)
    for group in groups:
        formulation.add_grouping_constraint(group, max_select=1)
    model = formulation._model
    # What CoverageFormulation.solve_pyomo_model does, keeping the results object so that an
    # incumbent at the time limit is not lost (chama's solve() raises unless optimal).
    solved, results = _solve_pyomo_model(model, mip_solver_name=solver,
                                         solver_options={"time_limit": time_limit},
                                         pyomo_options={"load_solutions": False})
    try:
        model.solutions.load_from(results)
        values = [pe.value(model.y[name], exception=False) or 0.0 for name in sensors]
    except Exception:  # no solution at all
        values = [0.0] * len(sensors)
    seconds = time.perf_counter() - start
    chosen = np.flatnonzero(np.asarray(values) > 0.5)
    bound = results.problem.upper_bound
    return {"seconds": seconds, "objective": problem.objective(chosen),
            "bound": float(bound) if bound is not None and np.isfinite(float(bound)) else None,
            "status": "optimal" if solved else str(results.solver.termination_condition),
            "feasible": bool(problem.is_feasible(chosen))}


def run_camplan(problem: Problem, time_limit: float, solver: str = "bip") -> dict:
    start = time.perf_counter()
    result = solve(problem, solver=solver, time_limit=time_limit)
    return {"seconds": time.perf_counter() - start, "objective": result.objective,
            "bound": result.bound, "status": result.status, "trace": result.trace,
            "dominated": result.info.get("dominated_candidates"),
            "collapsed": result.info.get("collapsed_rows")}


def synthetic(size: int, seed: int = 0) -> Problem:
    """A square room of side ``size`` metres: targets on a 0.5 m grid, a camera location every
    metre along the walls with 4 yaws, 60° field of view, 8 m range; k = 1, m = size // 2."""
    rng = np.random.default_rng(seed)
    grid = np.arange(0.25, size, 0.5)
    targets = np.stack(np.meshgrid(grid, grid), -1).reshape(-1, 2)
    targets = targets + rng.uniform(-0.2, 0.2, targets.shape)
    ticks = np.arange(0.5, size, 1.0)
    walls = [(np.c_[ticks, np.zeros_like(ticks)], np.pi / 2),
             (np.c_[ticks, np.full_like(ticks, size)], -np.pi / 2),
             (np.c_[np.zeros_like(ticks), ticks], 0.0),
             (np.c_[np.full_like(ticks, size), ticks], np.pi)]
    positions, yaws, locations = [], [], []
    for points, facing in walls:
        for point in points:
            for offset in np.linspace(-np.pi / 3, np.pi / 3, 4):
                positions.append(point)
                yaws.append(facing + offset)
                locations.append(len(locations) // 4)
    positions, yaws = np.array(positions), np.array(yaws)
    delta = targets[:, None, :] - positions[None, :, :]
    distance = np.hypot(delta[..., 0], delta[..., 1])
    bearing = np.arctan2(delta[..., 1], delta[..., 0]) - yaws[None, :]
    bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
    visible = (distance < 8.0) & (np.abs(bearing) < np.pi / 6)
    return Problem.from_coverage(sp.csr_matrix(visible.astype(float)), "fix", k=1,
                                 cameras=max(size // 2, 2), groups=np.array(locations))


def hall(positions: int, size: float = 40.0, orientations: int = 16, seed: int = 0,
         reach: float = 1.0, chunk: int = 20_000) -> Problem:
    """k = 1 FIX in a ``size`` m square hall, collapsed: a wall location every metre with 4
    yaws (60° field of view, reach uniform in ``reach`` × [6, 12] m per candidate),
    ``positions`` random target positions × ``orientations`` facings (seen from the front
    half-plane only); m = size / 2 cameras, one per location. Built in chunks of positions:
    the in-reach pairs of a chunk are found on a dense (chunk × N) distance array, the angle
    tests and the facings work on those pairs only, and the rows are collapsed every 2·10⁶
    (memory ~ chunk × N plus the distinct rows)."""
    rng = np.random.default_rng(seed)
    ticks = np.arange(0.5, size, 1.0)
    walls = [(np.c_[ticks, np.zeros_like(ticks)], np.pi / 2),
             (np.c_[ticks, np.full_like(ticks, size)], -np.pi / 2),
             (np.c_[np.zeros_like(ticks), ticks], 0.0),
             (np.c_[np.full_like(ticks, size), ticks], np.pi)]
    offsets = np.linspace(-np.pi / 3, np.pi / 3, 4)
    cameras = np.concatenate([np.repeat(points, 4, axis=0) for points, _ in walls])
    yaws = np.concatenate([np.tile(facing + offsets, len(points)) for points, facing in walls])
    locations = np.arange(yaws.size) // 4
    reach = reach * rng.uniform(6.0, 12.0, yaws.size)
    targets = rng.uniform(0, size, (positions, 2))
    facings = np.arange(orientations) * 2 * np.pi / orientations
    merged, weights, pieces = None, None, []
    for start in range(0, positions, chunk):
        delta = cameras[None] - targets[start:start + chunk, None]  # target → camera
        row, column = np.nonzero(np.hypot(delta[..., 0], delta[..., 1]) < reach[None])
        pair = delta[row, column]
        towards = np.arctan2(pair[:, 1], pair[:, 0])
        bearing = (towards + np.pi - yaws[column] + np.pi) % (2 * np.pi) - np.pi
        inside = np.abs(bearing) < np.pi / 6
        row, column, towards = row[inside], column[inside], towards[inside]
        # Row f·n + r: target position r of the chunk with facing f (chunk-major order).
        front = np.cos(towards[None] - facings[:, None]) > 0
        facing, which = np.nonzero(front)
        n = len(delta)
        pieces.append(sp.csr_matrix((np.ones(which.size), (facing * n + row[which],
                                                            column[which])),
                                    shape=(orientations * n, yaws.size)))
        if sum(piece.shape[0] for piece in pieces) >= 2_000_000 or start + chunk >= positions:
            # Collapse as we go (exact, and first-occurrence order is kept, so the result is
            # the one-shot collapse) to bound the memory by the distinct rows.
            blocks = ([merged] if merged is not None else []) + pieces
            counts = np.concatenate(([weights] if weights is not None else [])
                                    + [np.ones(piece.shape[0]) for piece in pieces])
            partial = Problem.from_coverage(sp.vstack(blocks, format="csr"), "fix",
                                            weights=counts).collapsed()[0]
            merged, weights, pieces = partial.matrix, partial.weights, []
    return Problem.from_coverage(merged, "fix", k=1, cameras=int(size // 2),
                                 groups=locations, weights=weights)


#: `hall` parameters of the large instances (rows counted after collapsing). The 40 m hall
#: saturates near 2·10⁵ distinct rows (400,000 positions × 16 facings collapse to 173,573),
#: so the ~10⁶-row hall is 80 m square with 1,280 candidates of twice the reach (800,000
#: positions give 668,694 rows, 21.3 M non-zeros, built in ~5 min at load 7).
LARGE = {"hall ~10⁴ rows": {"positions": 1_400},
         "hall ~10⁵ rows": {"positions": 40_000}}
HUGE = {"hall ~10⁶ rows": {"positions": 800_000, "size": 80.0, "reach": 2.0}}


def instances(names: list[str] | None, with_synthetic: bool,
              with_studies: bool = True) -> list[tuple[str, Problem]]:
    found = []
    for path in sorted(ENVIRONMENTS.glob("*.yaml")) if with_studies else []:
        if names and path.stem not in names:
            continue
        study = camplan.load_study(path)
        wants_cameras = getattr(study.requirement, "cameras", None) is not None
        problem = study.problem() if wants_cameras else study.problem(cameras=8)
        found.append((path.stem if wants_cameras else f"{path.stem} (m = 8)", problem))
    if with_synthetic:
        for size in (10, 20, 40):
            found.append((f"synthetic {size} m", synthetic(size)))
    return found


def time_to_reach(trace: list, value: float | None) -> float | None:
    """First second at which camplan's incumbent reached ``value`` (None: never)."""
    if value is None:
        return None
    for seconds, objective, _ in trace:
        if objective is not None and objective >= value - 1e-6:
            return seconds
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--studies", nargs="*", help="study names (default: all)")
    parser.add_argument("--no-synthetic", action="store_true")
    parser.add_argument("--no-studies", action="store_true")
    parser.add_argument("--large", action="store_true",
                        help="instead: the ~10⁴/10⁵-row halls → results/vs_chama_large.md")
    parser.add_argument("--huge", action="store_true", help="with --large: the ~10⁶-row hall")
    parser.add_argument("--huge-only", action="store_true",
                        help="with --large: only the ~10⁶-row hall → results/vs_chama_huge.md")
    parser.add_argument("--large-time-limit", type=float, default=300.0,
                        help="bip-benders' limit on the halls (s)")
    parser.add_argument("--huge-time-limit", type=float, default=600.0,
                        help="bip-benders' limit on the ~10⁶-row hall (s)")
    parser.add_argument("--max-others-limit", type=float, default=600.0,
                        help="the most bip and chama get on a hall (s)")
    parser.add_argument("--memory-limit", type=float, default=10.0,
                        help="address space of each hall run (GiB)")
    args = parser.parse_args()
    if args.large:
        from vs_chama_large import main_large

        return main_large(args)
    began = time.perf_counter()

    import chama
    import pyomo.version

    solver = pyomo_solver_name()
    problems = [(name, problem, args.time_limit) for name, problem in
                instances(args.studies, not args.no_synthetic, not args.no_studies)]
    # Warm-up on the smallest instance: imports, Pyomo's solver plugin, HiGHS's thread pool.
    smallest = min(problems, key=lambda item: item[1].matrix.nnz)[1]
    run_camplan(smallest, args.time_limit)
    run_camplan(smallest.replace(k=1), args.time_limit, "bip-benders")
    run_chama(smallest, solver, args.time_limit)

    rows, verdicts, benders_rows = [], [], []
    for name, problem, limit in problems:
        ours = run_camplan(problem, limit)
        benders = run_camplan(problem, limit, "bip-benders") if problem.k == 1 else None
        theirs = run_chama(problem, solver, limit)
        if benders is not None:
            benders_rows.append(benders_row(name, problem, limit, ours, benders, theirs))
            print(" | ".join(str(v) for v in benders_rows[-1]), flush=True)
        both_optimal = ours["status"] == "optimal" and theirs["status"] == "optimal"
        same = (ours["objective"] is not None
                and abs(ours["objective"] - theirs["objective"]) <= 1e-6 * max(
                    1.0, abs(theirs["objective"])))
        ratio = theirs["seconds"] / ours["seconds"]
        if both_optimal:
            verdict = "same optimum" if same else "DIFFERENT optima"
            verdicts.append(ratio >= 2.0 and same)
        else:
            reach = time_to_reach(ours["trace"], theirs["objective"])
            who = {(True, False): "camplan proved it, chama stopped at the limit",
                   (False, True): "chama proved it, camplan stopped at the limit",
                   (False, False): "both at the limit"}[(ours["status"] == "optimal",
                                                          theirs["status"] == "optimal")]
            verdict = (f"{who}; camplan reached chama's final incumbent after {reach:.1f} s"
                       if reach is not None else f"{who}; camplan's incumbent stayed below "
                       "chama's")
            verdicts.append(False)

        def bound(value: float | None) -> str:
            return "–" if value is None else f"{value:g}"

        rows.append([
            name, f"{problem.n_targets} × {problem.n_candidates}", problem.k, problem.cameras,
            f"{ours['objective']:g} / {bound(ours['bound'])} ({ours['status']})",
            f"{ours['seconds']:.2f}",
            f"{theirs['objective']:g} / {bound(theirs['bound'])} ({theirs['status']})",
            f"{theirs['seconds']:.2f}", f"{ratio:.2f}", verdict,
        ])
        print(" | ".join(str(v) for v in rows[-1]), flush=True)

    header = ["instance", "targets × candidates", "k", "m", "camplan bip: value / bound",
              "camplan s", "chama: value / bound", "chama s", "chama s / camplan s", "result"]
    met = sum(verdicts)
    body = "\n\n".join([
        f"chama {chama.__version__} (`CoverageFormulation`, redundancy = k − 1, one grouping "
        f"constraint per location, entity weights) on Pyomo {pyomo.version.version} with "
        f"HiGHS through `{solver}`, against `camplan.solve(problem, 'bip')` with its defaults "
        "(identical rows collapsed, dominated candidates forced out, HiGHS through highspy). "
        f"Both got a time limit of {args.time_limit:g} s and the default relative gap "
        "(1e-4). Timing: camplan from the `Problem` to the result; chama from its input "
        "tables (coverage lists, entity weights — built beforehand, not timed) through model "
        "building, solving and reading the chosen sensors. Both were warmed up once on the "
        "smallest instance first. Values are evaluated exactly on the same matrix "
        "(`Problem.objective`); bounds are each solver's proven upper bound.",
        markdown_table(header, rows),
        f"camplan is at least 2× faster with the same optimum on {met} of {len(rows)} "
        "instances. Where both stop at the time limit the seconds say nothing; compare the "
        "incumbents and bounds instead.",
    ])
    if benders_rows:
        body += "\n\n" + "\n\n".join([
            "## k = 1: bip-benders against bip and chama",
            "`bip-benders` (branch-and-Benders-cut after Cordeau, Furini & Ljubić 2019: "
            "SCIP master with the candidate variables and one θ per block of rows, cuts "
            "separated combinatorially by a PySCIPOpt constraint handler) on the k = 1 "
            "instances above, same time limit. The halls of 10⁴–10⁶ rows are in "
            "`results/vs_chama_large.md` (`--large --huge`).",
            markdown_table(["instance", "rows × candidates", "limit s",
                            "bip: value / bound (status)", "bip s",
                            "bip-benders: value / bound (status)", "bip-benders s",
                            "chama: value / bound (status)", "chama s",
                            "bip s / benders s", "chama s / benders s", "result"],
                           benders_rows),
            "Where two sides proved an optimum it is the same one, unless the row says "
            "otherwise.",
        ])
    if args.no_studies or args.no_synthetic:
        skipped = [what for what, off in (("the bundled studies", args.no_studies),
                                          ("the synthetic rooms", args.no_synthetic)) if off]
        body += (f"\n\nThis run left out {' and '.join(skipped)} "
                 "(`--no-studies` / `--no-synthetic`).")
    body += (f"\n\nRun time: {(time.perf_counter() - began) / 60:.0f} min. Machine load "
             f"(os.getloadavg, 1/5/15 min) at the end: {load()}.")
    write_result("vs_chama.md", "camplan vs chama (same coverage matrices)", body, __file__)


def shown(run: dict) -> str:
    """'value / bound (status)' of a run."""
    value = "–" if run["objective"] is None else f"{run['objective']:g}"
    bound = "–" if run["bound"] is None else f"{run['bound']:g}"
    return f"{value} / {bound} ({run['status']})"


def benders_result(benders: dict, ours: dict, theirs: dict) -> str:
    """Who proved the optimum, and whether the proved optima agree. An 'optimal' whose bound
    lies below its own value (bip on the ~10⁶-row hall) is no proof."""
    invalid = [run for run in (ours, theirs) if run["status"] == "optimal"
               and run["bound"] is not None and run["objective"] is not None
               and run["bound"] < run["objective"] - 1e-6 * max(1.0, abs(run["objective"]))]
    if invalid:
        return "INVALID: a side reports optimal with its bound below its value"
    proved = [run for run in (ours, theirs) if run["status"] == "optimal"]
    if benders["status"] == "optimal" and proved:
        same = all(abs(run["objective"] - benders["objective"])
                   <= 1e-6 * max(1.0, run["objective"]) for run in proved)
        result = "same optimum" if same else "DIFFERENT optima"
    elif benders["status"] == "optimal":
        result = "only bip-benders proved it"
    elif proved:
        result = "bip-benders stopped at the limit, another side proved it"
    else:
        result = "nobody proved it"
    return result


def load() -> str:
    return " / ".join(f"{value:.1f}" for value in os.getloadavg())


def benders_row(name: str, problem: Problem, limit: float, ours: dict, benders: dict,
                theirs: dict) -> list:
    result = benders_result(benders, ours, theirs)
    return [name, f"{problem.n_targets} × {problem.n_candidates}", f"{limit:g}", shown(ours),
            f"{ours['seconds']:.2f}", shown(benders), f"{benders['seconds']:.2f}",
            shown(theirs), f"{theirs['seconds']:.2f}",
            f"{ours['seconds'] / benders['seconds']:.2f}",
            f"{theirs['seconds'] / benders['seconds']:.2f}", result]


if __name__ == "__main__":
    main()
