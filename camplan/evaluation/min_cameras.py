"""The minimum number of cameras for a target mean visibility η_t (§3.4.1, Algorithm 1).

* :func:`min_cameras_by_refinement` — MIN_CAM with target-grid refinement: start from one
  central target position, solve MIN_CAM, measure η by Monte Carlo; while η < η_t halve the grid
  spacing and add the new positions; when MIN_CAM becomes infeasible, drop half of the newly
  added positions at random (seeded) and solve again.
* :func:`min_cameras_by_fix` — the FIX-based search: solve FIX_CAM on the study's grid for
  m = m_start, m_start − 1, … and stop when η falls below η_t; the answer is the last m that
  reached it.

Both report every iteration (:class:`Step`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from camplan.evaluation.monte_carlo import monte_carlo
from camplan.problems import Problem
from camplan.solvers import solve
from camplan.study import Study
from camplan.targets import samples_at
from camplan.visibility import visibility_matrix


@dataclass(frozen=True)
class Step:
    """One iteration: the grid it solved on, what the solver said and the η it measured."""

    iteration: int
    spacing: float | None
    positions: int
    samples: int
    dropped_positions: int
    cameras: int | None
    status: str
    eta: float | None
    ci: tuple[float, float] | None
    seconds: float


@dataclass
class MinCamerasResult:
    """``cameras`` = the number found (None if η_t was never reached and nothing solved),
    ``placement`` its candidate indices, ``eta``/``ci`` its Monte-Carlo estimate, ``reached``
    whether η ≥ η_t, ``steps`` every iteration."""

    method: str
    eta_target: float
    cameras: int | None = None
    placement: np.ndarray | None = None
    eta: float | None = None
    ci: tuple[float, float] | None = None
    reached: bool = False
    steps: list[Step] = field(default_factory=list)


def _grid_positions(study: Study, spacing: float) -> np.ndarray:
    """(P, 2) cell centres of a ``spacing`` grid where a person can stand."""
    xmin, ymin, xmax, ymax = study.environment.bounds
    gx, gy = np.meshgrid(np.arange(xmin + spacing / 2, xmax, spacing),
                         np.arange(ymin + spacing / 2, ymax, spacing), indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    return xy[study.environment.floor_free(xy, float(study.spec.targets.height))]


def _central_position(study: Study) -> np.ndarray:
    """(1, 2) the free floor point nearest the boundary's centroid."""
    centre = np.asarray(study.environment.boundary.centroid.coords[0])
    side = max(study.environment.bounds[2] - study.environment.bounds[0],
               study.environment.bounds[3] - study.environment.bounds[1])
    fine = _grid_positions(study, side / 100)
    return fine[[np.argmin(np.linalg.norm(fine - centre, axis=1))]]


def refinement_grid(study: Study, iterations: int,
                    initial_spacing: float | None = None) -> np.ndarray:
    """(P, 2) target floor positions (metres) of Algorithm 1's first ``iterations`` grids,
    without dropping: the central position, then the cell centres of grids with spacing
    ``initial_spacing`` (default: half the floor's larger side), halved each iteration.
    ``refinement_grid(room10, 3)`` is the grid of the dissertation's Fig. 3.6c on which its
    Table 3.2 was solved (centre + 5 m cells + 2.5 m cells: 20 free positions)."""
    if iterations < 1:
        raise ValueError(f"iterations must be at least 1, got {iterations}")
    xmin, ymin, xmax, ymax = study.environment.bounds
    spacing = initial_spacing or max(xmax - xmin, ymax - ymin) / 2
    grids = [_central_position(study)]
    for _ in range(iterations - 1):
        grids.append(_grid_positions(study, spacing))
        spacing /= 2
    _, first = np.unique(np.round(np.concatenate(grids), 6), axis=0, return_index=True)
    return np.concatenate(grids)[np.sort(first)]


def _solve_min(study: Study, xy: np.ndarray, k: int, solver: str, time_limit: float | None,
               seed: int, options: dict[str, Any]):
    """MIN_CAM over target positions ``xy``: (result or None, number of samples)."""
    targets = samples_at(study.spec.targets, xy)
    vm = visibility_matrix(study.environment, study.candidates, targets, progress=False)
    problem = Problem.from_visibility(vm, sense="min", k=k, coverage=None)
    if problem.unreachable().size:
        return None, len(targets)
    result = solve(problem, solver, time_limit=time_limit, seed=seed, **options)
    return (result if result.has_placement else None), len(targets)


def min_cameras_by_refinement(
    study: Study,
    eta_target: float,
    solver: str = "bip",
    k: int | None = None,
    initial_spacing: float | None = None,
    max_iterations: int = 6,
    samples: int = 20_000,
    seed: int = 0,
    time_limit: float | None = 60.0,
    **solver_options: Any,
) -> MinCamerasResult:
    """Algorithm 1. ``initial_spacing`` (metres) is the first refinement's grid step (default:
    half the floor's larger side); each iteration halves it. ``time_limit`` is per solve.
    The Monte-Carlo estimate uses ``samples`` draws with ``seed``."""
    if not 0 < eta_target <= 1:
        raise ValueError("eta_target must lie in (0, 1]")
    k = study.requirement.k if k is None else k
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = study.environment.bounds
    spacing = initial_spacing or max(xmax - xmin, ymax - ymin) / 2
    kept = _central_position(study)
    new = np.zeros((0, 2))
    outcome = MinCamerasResult("refinement", eta_target)
    for iteration in range(max_iterations):
        started = time.perf_counter()
        dropped = 0
        while True:
            positions = np.concatenate([kept, new])
            result, n_samples = _solve_min(study, positions, k, solver, time_limit, seed,
                                           solver_options)
            if result is not None or len(new) == 0:
                break
            keep = rng.permutation(len(new))[: len(new) // 2]  # drop half of the new points
            dropped += len(new) - len(keep)
            new = new[np.sort(keep)]
        kept = positions
        eta = ci = None
        if result is not None:
            estimate = monte_carlo(study, result, samples=samples, seed=seed, k=k,
                                   progress=False)
            eta, ci = estimate.eta, estimate.ci
            outcome.cameras, outcome.placement = int(result.chosen.size), result.chosen
            outcome.eta, outcome.ci = eta, ci
        outcome.steps.append(Step(iteration, None if iteration == 0 else spacing * 2,
                                  len(positions), n_samples, dropped,
                                  None if result is None else int(result.chosen.size),
                                  "infeasible" if result is None else result.status, eta, ci,
                                  time.perf_counter() - started))
        if eta is not None and eta >= eta_target:
            outcome.reached = True
            break
        # Refine: the next grid's positions that are not already in the sample set.
        grid = _grid_positions(study, spacing)
        spacing /= 2
        known = {tuple(p) for p in np.round(kept, 6)}
        new = grid[[tuple(p) not in known for p in np.round(grid, 6)]]
        if len(new) == 0:
            break
    return outcome


def min_cameras_by_fix(
    study: Study,
    eta_target: float,
    m_start: int,
    solver: str = "bip",
    k: int | None = None,
    m_min: int = 1,
    samples: int = 20_000,
    seed: int = 0,
    time_limit: float | None = 60.0,
    **solver_options: Any,
) -> MinCamerasResult:
    """Solve FIX_CAM for m = m_start, m_start − 1, … ≥ m_min on the study's own grid until η
    drops below η_t; the answer is the smallest m that still reached it."""
    if not 0 < eta_target <= 1:
        raise ValueError("eta_target must lie in (0, 1]")
    k = study.requirement.k if k is None else k
    vm = study.visibility(progress=False)
    outcome = MinCamerasResult("fix", eta_target)
    for m in range(m_start, m_min - 1, -1):
        started = time.perf_counter()
        problem = Problem.from_visibility(vm, sense="fix", k=k, cameras=m)
        result = solve(problem, solver, time_limit=time_limit, seed=seed, **solver_options)
        estimate = monte_carlo(study, result, samples=samples, seed=seed, k=k, progress=False)
        outcome.steps.append(Step(m_start - m, None, vm.targets.n_positions, vm.shape[0], 0,
                                  int(result.chosen.size), result.status, estimate.eta,
                                  estimate.ci, time.perf_counter() - started))
        if estimate.eta < eta_target:
            break
        outcome.cameras, outcome.placement = int(result.chosen.size), result.chosen
        outcome.eta, outcome.ci, outcome.reached = estimate.eta, estimate.ci, True
    return outcome
