"""The ``sdp`` solver: lift, solve with the safe dual bound, round the moment matrix into a
placement. See `camplan.solvers.sdp` for the relaxation."""

from __future__ import annotations

from typing import Any

import numpy as np

from camplan.problems import Formulation, Problem, formulate
from camplan.solvers._repair import best_rounding, round_and_repair
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.prepare import prepare
from camplan.solvers.registry import register
from camplan.solvers.sdp.dual import SdpSolution, solution_info, solve_lifted
from camplan.solvers.sdp.lifting import LiftedModel, build
from camplan.solvers.sdp.sizing import (
    DEFAULT_MEMORY_LIMIT,
    SUPPORTED,
    Shape,
    check_backend,
    check_options,
    plan,
    setup_seconds,
)
from camplan.solvers.termination import Clock

STATUS_MAP = {
    "optimal": "optimal", "optimal_inaccurate": "feasible", "user_limit": "time_limit",
    "infeasible": "infeasible", "infeasible_inaccurate": "infeasible",
    "unbounded": "error", "unbounded_inaccurate": "error", "solver_error": "error",
}


@register
class Sdp(Solver):
    """Lovász–Schrijver N+ bound and a placement rounded from the lifted matrix (cvxpy).

    Parameters
    ----------
    backend:
        "scs" (default; first-order, for size) or "clarabel" (interior point, accurate; its
        memory grows with the fourth power of the PSD order, so small and medium models).
    lift:
        "auto" (default: "all" up to PSD order `AUTO_FULL_ORDER`, "cameras" beyond), "all"
        (Y over every column) or "cameras" (Y over the camera columns only); see the module
        docstring for the effect on the bound.
    products:
        "related" (default), "own" (each constraint times its own variables only) or "all"
        (the full N+ operator).
    memory_limit:
        Bytes the lifted model may need (estimate; default `DEFAULT_MEMORY_LIMIT`, 8 GB);
        larger models raise `SdpTooLargeError` naming the options that would help. None
        disables the check.
    eps, max_iters:
        Backend tolerance and iteration cap (SCS: eps_abs = eps_rel, default 1e-4;
        Clarabel: default 1e-7). The bound is valid at any tolerance; a looser one only
        makes it weaker.
    rounds:
        Seeded randomized roundings (Gaussian, from the moment matrix) besides the
        deterministic rounding of the diagonal; the best placement is kept.
    collapse:
        Merge identical target rows before lifting (exact; fewer coverage indicators).
    verbose:
        Print cvxpy's and the backend's log.
    """

    name = "sdp"
    capabilities = Capabilities(features=frozenset(SUPPORTED), has_bound=True,
                                randomized=True)
    status_map = STATUS_MAP
    requires = (("cvxpy", "cvxpy"), ("scs", "scs"))

    def __init__(self, backend: str = "scs", lift: str = "auto", products: str = "related",
                 memory_limit: float | None = DEFAULT_MEMORY_LIMIT, eps: float | None = None,
                 max_iters: int | None = None, rounds: int = 16, collapse: bool = True,
                 verbose: bool = False) -> None:
        check_backend(backend)
        check_options(lift, products)
        if memory_limit is not None and not memory_limit > 0:
            raise ValueError(f"memory_limit must be None or > 0 bytes, got {memory_limit!r}")
        if eps is not None and not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"eps must be None or a number > 0, got {eps!r}")
        if isinstance(rounds, bool) or not isinstance(rounds, int | np.integer) or rounds < 0:
            raise ValueError(f"rounds must be an integer >= 0, got {rounds!r}")
        self.backend = backend
        self.lift = lift
        self.products = products
        self.memory_limit = memory_limit
        self.eps = eps
        self.max_iters = max_iters
        self.rounds = int(rounds)
        self.collapse = collapse
        self.verbose = verbose

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        if self.backend == "clarabel":
            try:
                import clarabel  # noqa: F401
            except Exception as error:
                from camplan.solvers.base import SolverUnavailableError

                raise SolverUnavailableError(
                    f"backend 'clarabel' needs the optional package 'clarabel' "
                    f"(pip install clarabel): {error}") from error
        reduced = prepare(problem, self.collapse, reduce=False).problem
        formulation = formulate(reduced)
        shape = Shape(formulation)
        in_y, mult_g, mult_e, size = plan(shape, self.lift, self.products, self.backend)
        info: dict[str, Any] = {"rows": problem.n_targets, "collapsed_rows": reduced.n_targets,
                                "backend": self.backend, **size.as_info()}
        if shape.infeasible:
            return self.finish(problem, clock, None, "infeasible", message=shape.infeasible,
                               info=info)
        remaining = clock.remaining()
        needed = setup_seconds(size.nonzeros)
        if remaining is not None and needed > remaining:
            message = (f"time limit too short to set up the lifted model ({size}; about "
                       f"{needed:.2g} s before the first iteration); returning the greedy "
                       f"placement without an SDP bound (lift='cameras' or products='own' "
                       f"shrink the model)")
            chosen = round_and_repair(problem)
            return self.finish(problem, clock, chosen, "time_limit", message=message,
                               info=info)
        model = build(shape, self.lift, self.products, self.memory_limit, self.backend,
                       planned=(in_y, mult_g, mult_e, size))
        info.update(model.size.as_info())
        info["build_seconds"] = clock.elapsed()
        if model.infeasible:
            return self.finish(problem, clock, None, "infeasible", message=model.infeasible,
                               info=info)
        solution = solve_lifted(model, self.backend, clock.remaining(), self.eps,
                                self.max_iters, self.verbose)
        info.update(solution_info(solution, self.backend))
        native = solution.status.split(":")[0]
        backend_status = self.status_map.get(native, "error")
        scores, covariance = _camera_moments(model, solution, formulation)
        chosen, how = self._round(problem, scores, covariance, seed)
        info["rounding"] = how
        bound = solution.bound
        message = ""
        if backend_status == "infeasible":
            if problem.is_feasible(chosen):
                message = (f"{self.backend} reported the relaxation infeasible, but a feasible "
                           "placement exists (numerical trouble); no bound")
                bound, backend_status = None, "feasible"
            else:
                return self.finish(problem, clock, None, "infeasible", message=(
                    f"the SDP relaxation is infeasible ({solution.status})"), info=info)
        if bound is None and not message:
            message = f"{self.backend} returned no multipliers ({solution.status}); no bound"
        status = "time_limit" if backend_status == "time_limit" or clock.expired() else "feasible"
        result = self.finish(problem, clock, chosen, status, bound, message=message, info=info)
        if (result.gap is not None and result.gap <= 1e-9 and result.status != "error"):
            result.status = "optimal"
        return result

    def _round(self, problem: Problem, scores: np.ndarray | None,
               covariance: np.ndarray | None, seed: int) -> tuple[np.ndarray, str]:
        """The best of the deterministic rounding of the diagonal and ``rounds`` Gaussian
        roundings b ~ N(scores, covariance) (each repaired), by (feasible, objective)."""
        fix = problem.sense == "fix"
        best = best_rounding(problem, scores)
        best_key = _key(problem, best, fix)
        how = "diagonal"
        if scores is None or covariance is None or not self.rounds:
            return best, how
        values, vectors = np.linalg.eigh((covariance + covariance.T) / 2)
        factor = vectors * np.sqrt(np.clip(values, 0.0, None))
        rng = np.random.default_rng(seed)
        draws = scores[None, :] + rng.standard_normal((self.rounds, scores.size)) @ factor.T
        for index, draw in enumerate(draws):
            placement = round_and_repair(problem, np.clip(draw, 0.0, 1.0))
            key = _key(problem, placement, fix)
            if key > best_key:
                best, best_key, how = placement, key, f"random {index + 1} of {self.rounds}"
        return best, how


def _key(problem: Problem, placement: np.ndarray, fix: bool) -> tuple[bool, float]:
    value = problem.objective(placement)
    return bool(problem.is_feasible(placement)), value if fix else -value


def _camera_moments(model: LiftedModel, solution: SdpSolution, formulation: Formulation
                    ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(y_0i of every candidate, covariance Y_bb − y_0b y_0bᵀ) from the solved matrix;
    forced candidates get their fixed value and no variance. (None, None) without Y."""
    if solution.Y is None:
        return None, None
    Y = solution.Y
    b = formulation.columns["b"]
    n_candidates = b.stop - b.start
    position = np.full(formulation.n_columns, -1, np.int64)
    position[model.lifted] = 1 + np.arange(model.lifted.size)
    where = position[b.start:b.stop]
    scores = np.zeros(n_candidates)
    lifted = where >= 0
    scores[lifted] = Y[0, where[lifted]]
    fixed = np.zeros(formulation.n_columns)
    fixed[model.fixed_columns] = model.fixed_values
    scores[~lifted] = fixed[b.start:b.stop][~lifted]
    covariance = np.zeros((n_candidates, n_candidates))
    index = np.flatnonzero(lifted)
    block = Y[np.ix_(where[lifted], where[lifted])]
    covariance[np.ix_(index, index)] = block - np.outer(scores[index], scores[index])
    return np.clip(scores, 0.0, 1.0), covariance
