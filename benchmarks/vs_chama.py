"""camplan's ``bip`` against chama's ``CoverageFormulation`` on the same coverage matrices.

chama (Sandia's sensor-placement package) builds a Pyomo model of the same FIX problem —
maximize the weighted samples seen by at least k = redundancy + 1 chosen sensors, at most m
sensors, at most one per location through its grouping constraints — and hands it to a MIP
solver; here HiGHS through Pyomo's ``appsi_highs`` interface (or ``highs``, whichever this
Pyomo offers), so both sides use the same HiGHS (highspy). Instances: every bundled study's
FIX problem (the requirement's m, or m = 8 for studies that ask for a coverage instead) and
synthetic wall-camera rooms of growing size. Both get the same time limit; a run that hits it
reports its incumbent and bound. Writes ``results/vs_chama.md``.

    pip install -e ".[bench]"        # chama, pyomo
    python benchmarks/vs_chama.py [--time-limit 60] [--studies room10 lab ...] [--no-synthetic]
"""

from __future__ import annotations

import argparse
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


def run_camplan(problem: Problem, time_limit: float) -> dict:
    start = time.perf_counter()
    result = solve(problem, solver="bip", time_limit=time_limit)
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


def instances(names: list[str] | None, with_synthetic: bool) -> list[tuple[str, Problem]]:
    found = []
    for path in sorted(ENVIRONMENTS.glob("*.yaml")):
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
    args = parser.parse_args()

    import chama
    import pyomo.version

    solver = pyomo_solver_name()
    problems = instances(args.studies, not args.no_synthetic)
    # Warm-up on the smallest instance: imports, Pyomo's solver plugin, HiGHS's thread pool.
    smallest = min(problems, key=lambda item: item[1].matrix.nnz)[1]
    run_camplan(smallest, args.time_limit)
    run_chama(smallest, solver, args.time_limit)

    rows, verdicts = [], []
    for name, problem in problems:
        ours = run_camplan(problem, args.time_limit)
        theirs = run_chama(problem, solver, args.time_limit)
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
    write_result("vs_chama.md", "camplan vs chama (same coverage matrices)", body, __file__)


if __name__ == "__main__":
    main()
