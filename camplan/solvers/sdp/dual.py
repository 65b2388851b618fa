"""The cvxpy solve of a lifted model and its safe dual bound (valid at any solver accuracy);
`sdp_bound` is the bound alone. See `camplan.solvers.sdp` for the derivation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from camplan.problems import Problem, formulate
from camplan.solvers.prepare import prepare
from camplan.solvers.sdp.lifting import LiftedModel, build
from camplan.solvers.sdp.sizing import DEFAULT_MEMORY_LIMIT, Shape, check_backend, check_options


@dataclass
class SdpSolution:
    """A solved (or partly solved) lifted model.

    ``Y`` (order × order) and ``u`` (None when the backend returned no point); ``bound``: the
    safe bound in the BIP's own sense (FIX: upper, MIN: lower; None without multipliers);
    ``value``: the backend's primal objective in the BIP's sense; ``psd_correction``: the
    PSD term of the safe bound (≤ 0; its size says how far the multipliers were from dual
    feasibility); ``status``: cvxpy's status; ``seconds``: compile + solve; ``multipliers``:
    (λ, μ) as the backend returned them (for `safe_bound`).
    """

    Y: np.ndarray | None
    u: np.ndarray | None
    bound: float | None
    value: float | None
    psd_correction: float | None
    status: str
    seconds: float
    multipliers: tuple[np.ndarray, np.ndarray] | None = None


def psd_correction(slack: np.ndarray, trace_bound: float) -> float:
    """A lower bound (≤ 0) on min ⟨S, Y⟩ over Y ⪰ 0 with tr(Y) ≤ T and diagonal ≤ 1.

    With S = Σ_k λ_k v_k v_kᵀ, ⟨S, Y⟩ ≥ Σ_{λ_k<0} λ_k q_k where q_k = v_kᵀ Y v_k ≥ 0,
    Σ q_k ≤ tr(Y) ≤ T and q_k ≤ (Σ_i |v_ik| √y_ii)² ≤ ‖v_k‖₁²: a fractional knapsack, filled
    from the most negative eigenvalue. Never weaker than T · min(0, λ_min(S)); much better
    when the offending eigenvectors are concentrated on a few rows of Y.
    """
    values, vectors = np.linalg.eigh(slack)
    negative = values < 0
    if not negative.any():
        return 0.0
    caps = np.minimum(trace_bound, np.abs(vectors[:, negative]).sum(axis=0) ** 2)
    before = np.cumsum(caps) - caps
    take = np.clip(trace_bound - before, 0.0, caps)  # eigh sorts ascending: most negative first
    return float(values[negative] @ take)


def safe_bound(model: LiftedModel, lam: np.ndarray, mu: np.ndarray) -> tuple[float, float]:
    """(a valid lower bound on the minimization form, its PSD correction term) from any
    multipliers λ (inequalities; negative entries are clipped to 0) and μ (equalities).

    min cost·v + offset  ≥  −λ·h − μ·e + offset + c(S) + Σ_k min(0, s_k),
    with S the symmetrized reduced-cost matrix of Y, c(S) ≥ T · min(0, λ_min(S)) its PSD
    correction (`_psd_correction`; T ≥ tr(Y)), s the reduced costs of u ∈ [0, 1].
    """
    d = model.order
    n_matrix = d * d
    lam = np.maximum(np.nan_to_num(np.asarray(lam, np.float64).ravel()), 0.0)
    mu = np.nan_to_num(np.asarray(mu, np.float64).ravel())
    reduced = model.cost + model.G.T @ lam + model.E.T @ mu
    slack = reduced[:n_matrix].reshape((d, d), order="F")
    slack = (slack + slack.T) / 2
    psd = psd_correction(slack, model.trace_bound)
    linear = float(np.minimum(reduced[n_matrix:], 0.0).sum())  # u ∈ [0, 1]
    value = float(-lam @ model.h - mu @ model.e + psd + linear + model.offset)
    # Floating-point evaluation error of the sums above (far below solver tolerances).
    scale = 1.0 + abs(value) + float(lam @ np.abs(model.h)) + float(np.abs(mu) @ np.abs(model.e))
    return value - 1e-9 * scale, psd


def solve_lifted(model: LiftedModel, backend: str = "scs", time_limit: float | None = None,
                 eps: float | None = None, max_iters: int | None = None,
                 verbose: bool = False, **backend_options: Any) -> SdpSolution:
    """Solve a lifted model with cvxpy (SCS or Clarabel) and compute its safe bound.

    ``eps``: SCS's eps_abs = eps_rel (default 1e-4) or Clarabel's gap/feasibility tolerance
    (default 1e-7); ``max_iters``: iteration cap; ``backend_options`` go to the backend.
    """
    import time
    import warnings

    import cvxpy as cp

    check_backend(backend)
    started = time.perf_counter()
    d = model.order
    Y = cp.Variable((d, d), symmetric=True)
    u = cp.Variable(model.n_linear) if model.n_linear else None
    v = cp.vec(Y, order="F") if u is None else cp.hstack([cp.vec(Y, order="F"), u])
    inequality = model.G @ v <= model.h
    equality = model.E @ v == model.e
    constraints = [inequality, equality, Y >> 0]
    if u is not None:
        constraints += [u >= 0, u <= 1]
    problem = cp.Problem(cp.Minimize(model.cost @ v), constraints)
    options: dict[str, Any] = {}
    if backend == "scs":
        solver = cp.SCS
        options.update(eps_abs=eps or 1e-4, eps_rel=eps or 1e-4, max_iters=max_iters or 20_000)
        if time_limit is not None:
            options["time_limit_secs"] = max(float(time_limit), 0.01)
    else:  # "clarabel"
        solver = cp.CLARABEL
        tolerance = eps or 1e-7
        options.update(tol_gap_abs=tolerance, tol_gap_rel=tolerance, tol_feas=tolerance)
        if max_iters is not None:
            options["max_iter"] = int(max_iters)
        if time_limit is not None:
            options["time_limit"] = max(float(time_limit), 0.01)
    options.update(backend_options)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=solver, verbose=verbose, **options)
    except cp.error.SolverError as error:
        return SdpSolution(None, None, None, None, None, f"solver_error: {error}",
                           time.perf_counter() - started)
    status = str(problem.status)
    lam, mu = inequality.dual_value, equality.dual_value
    bound = psd = None
    if lam is not None and mu is not None and np.all(np.isfinite(lam)) \
            and np.all(np.isfinite(mu)):
        lower, psd = safe_bound(model, lam, mu)
        bound = model.sign * lower
    value = None
    if problem.value is not None and np.isfinite(problem.value):
        value = model.sign * (float(problem.value) + model.offset)
    point = Y.value
    return SdpSolution(None if point is None else np.asarray(point),
                       None if u is None or u.value is None else np.asarray(u.value),
                       bound, value, psd, status, time.perf_counter() - started,
                       None if lam is None or mu is None else (np.asarray(lam), np.asarray(mu)))


def sdp_bound(problem: Problem, backend: str = "scs", lift: str = "auto",
              products: str = "related", memory_limit: float | None = DEFAULT_MEMORY_LIMIT,
              time_limit: float | None = None, eps: float | None = None,
              max_iters: int | None = None, collapse: bool = True,
              verbose: bool = False) -> tuple[float | None, dict[str, Any]]:
    """(the safe SDP bound of ``problem`` — not rounded to the objective's lattice —, info).

    The bound is ±inf when the LP relaxation is infeasible (no placement exists), None when
    the backend returned no multipliers. Raises `SdpTooLargeError` like `lift`.
    """
    check_backend(backend)
    check_options(lift, products)
    reduced = prepare(problem, collapse, reduce=False).problem
    shape = Shape(formulate(reduced))
    model = build(shape, lift, products, memory_limit, backend)
    info = model.size.as_info()
    if model.infeasible:
        info["message"] = model.infeasible
        return (-math.inf if problem.sense == "fix" else math.inf), info
    solution = solve_lifted(model, backend, time_limit, eps, max_iters, verbose)
    info.update(solution_info(solution, backend))
    return solution.bound, info


def solution_info(solution: SdpSolution, backend: str) -> dict[str, Any]:
    return {"backend": backend, "native_status": solution.status,
            "sdp_value": solution.value, "safe_bound": solution.bound,
            "psd_correction": solution.psd_correction, "sdp_seconds": solution.seconds}
