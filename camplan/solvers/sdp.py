"""``sdp``: the Lovász–Schrijver N+ lift-and-project relaxation of the BIP (§4.2.4, Table 4.2).

The BIP of `camplan.problems.formulation` (columns z = (b, x, pair variables), rows
``row_lower ≤ K z ≤ row_upper``) is lifted once (dissertation eq. 4.6 and steps 1–5):

- a symmetric matrix variable Y over (1, z_L) — the *lifted* columns L — with Y ⪰ 0,
  y_00 = 1 and y_ii = y_0i (the binary condition z_i² = z_i); y_0i stands for z_i;
- every linear constraint a·z ≤ c (each finite side of a row; equalities a·z = c) is kept and
  multiplied by z_l and by (1 − z_l) for its *multipliers* l ∈ L, and every product z_i z_l
  is replaced by the matrix entry y_il (or by a product variable w_il when z_i is not lifted);
- the bounds 0 ≤ z ≤ 1 multiplied the same way give, for every product that occurs,
  0 ≤ y_il ≤ y_0i, y_il ≤ y_0l, y_0i + y_0l − y_il ≤ 1 (the McCormick inequalities).

Every column of the supported BIPs may be taken binary without changing the optimum (x_j and
the stereo / localization pair variables equal 0/1 functions of b at some optimal solution),
so the lifted set is a valid relaxation, and it contains the LP relaxation's constraints:
``LP bound ≥ SDP bound ≥ optimum`` for FIX (reversed for MIN). Fixed columns (forced-in/out
candidates) are substituted before lifting. The connectivity family (flows with large bounds)
is not supported.

Size control (each choice only removes constraints or moves variables out of the PSD block, so
the bound can only get weaker — never invalid — and stays at least as tight as the LP bound,
whose constraints are always kept):

``products="related"`` (default)
    Lift only the products that occur: each constraint times the variables that appear in it
    and, for constraints without target indicators (camera limit, budget, location and
    exactly-one groups), the indicators x_j of the targets their cameras see (that share a
    coverage row with them) — "at most one camera of this group serves target j",
    "Σ_i y_ij ≤ m x_j". On the 56-variable Table 4.2 instance this gives the bound of the full
    operator (8, the optimum; LP 11.5) with 40 % of its non-zeros; on the 268-variable one
    the full operator is 8× larger and its SCS setup alone takes minutes.
``products="own"``
    Each constraint times its own variables only: the smallest model (half of "related"),
    weaker (8.01 and 162.33 instead of 8 and 162.02; ``results/table_4_2.md``).
``products="all"``
    Every constraint times every variable: the full N+ operator.
``lift="auto"`` (default)
    ``"all"`` while the PSD order 1 + columns is at most `AUTO_FULL_ORDER` (150), else
    ``"cameras"``: SCS converges much more slowly with the order, while the bound moves little
    (268-variable instance on 2 cores: full lift 162.02 in 51 s — backend value 161.62 —,
    cameras 161.88 in 4 s; LP 170.95, optimum 157).
``lift="all"``
    Y is indexed by every column (cameras, coverage indicators x, pair variables).
``lift="cameras"``
    Y is indexed by the camera columns b only; the other columns and their products with the
    multipliers (x_j b_l, ...) become ordinary variables in [0, 1] with their McCormick
    inequalities. The PSD order drops from 1 + N + M' to 1 + N (the M' target rows usually
    outnumber the N candidates).

The lifted size (PSD order, rows, non-zeros, estimated peak memory) is computed before
anything proportional to it is allocated and reported in ``result.info`` (``lifted_*``);
when the estimate exceeds ``memory_limit`` (bytes; default 8 GB, sane for a 24 GB machine)
the solver raises `SdpTooLargeError` naming the options that would shrink the model, instead
of exhausting memory. `lifted_size` reports the size without building anything. With a
``time_limit`` too short to even set the model up (estimated from its size), the greedy
placement is returned without a bound.

Backends, through cvxpy: SCS (default; first order, memory linear in the model) or Clarabel
(``backend="clarabel"``; interior point, accurate; its dense PSD block grows with the fourth
power of the order, so the memory check refuses it beyond an order of about 160, and it is
slow well before).

Valid bound at any accuracy: the reported bound is not the backend's primal objective (an
approximate SCS solution may lie on either side of the true SDP value) but a *safe dual bound*:
with the backend's multipliers λ ≥ 0 (inequalities; negative entries clipped) and μ
(equalities), weak duality gives, for every feasible (Y, u),

    c·v ≥ −λ·h − μ·e + T · min(0, λ_min(S)) + Σ_k min(0, s_k)   (minimization form)

where S = C + G_Yᵀλ + E_Yᵀμ (symmetrized) is the dual slack matrix, T ≥ tr(Y) = 1 + Σ y_0i
(1 + the LP relaxation's maximum of Σ z_L, one small HiGHS LP), and s the reduced costs of
the variables u ∈ [0, 1] outside Y. The PSD correction is the price of the multipliers' dual
infeasibility: zero for an exact dual solution, small for a converged one; the bound stays
valid for *any* multipliers — after a time limit, an iteration cap or an inaccurate solve too.
A relative margin of 1e-9 covers floating-point rounding in the evaluation. ``result.bound``
is this safe bound (rounded to the objective's integer lattice when it has one); ``info``
keeps ``safe_bound`` (not rounded), ``sdp_value`` (the backend's primal objective) and
``psd_correction``.

Placement: y_0i of the cameras are rounded and repaired as in ``lp``
(`camplan.solvers._repair.best_rounding`: rounding by decreasing value, greedy repair and
improvement), and ``rounds`` seeded randomized roundings draw b ~ N(y_0, Y_bb − y_0 y_0ᵀ) (the
moment matrix's mean and covariance), each repaired the same way; the best feasible placement
is kept (``info["rounding"]`` says which). The status is "optimal" when the placement meets
the bound, "time_limit" after a time limit, "feasible" otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from camplan.problems import Formulation, Problem, formulate
from camplan.solvers._repair import best_rounding, round_and_repair
from camplan.solvers.base import Capabilities, Solver, SolveResult, UnsupportedProblemError
from camplan.solvers.prepare import prepare
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock

__all__ = [
    "AUTO_FULL_ORDER",
    "BACKENDS",
    "DEFAULT_MEMORY_LIMIT",
    "LIFTS",
    "PRODUCTS",
    "LiftedModel",
    "LiftedSize",
    "Sdp",
    "SdpSolution",
    "SdpTooLargeError",
    "lift",
    "lifted_size",
    "safe_bound",
    "sdp_bound",
    "solve_lifted",
]

#: Default ``memory_limit`` in bytes: 8 GB, a third of a 24 GB machine.
DEFAULT_MEMORY_LIMIT = 8 * 10**9

#: ``lift`` options: every column in Y, only the cameras, or "auto": "all" while the PSD order
#: 1 + columns stays at most `AUTO_FULL_ORDER`, "cameras" beyond.
LIFTS = ("auto", "all", "cameras")
AUTO_FULL_ORDER = 150
#: ``products`` options, from the smallest model to the full N+ operator.
PRODUCTS = ("own", "related", "all")
#: Backends (through cvxpy).
BACKENDS = ("scs", "clarabel")

#: Estimated peak bytes per non-zero of the lifted constraint matrix (cvxpy's canonical copies,
#: the backend's copy and its sparse factorization) and per entry of the order × order PSD
#: matrix; peak RSS measured with SCS 3.3 (750–1600 B per non-zero, more for larger models
#: through fill-in) and Clarabel 0.11, rounded up.
BYTES_PER_NONZERO = {"scs": 1100, "clarabel": 1500}
BYTES_PER_MATRIX_ENTRY = 1000
#: Clarabel: bytes per entry of its dense (triangle × triangle) PSD block, factor included.
CLARABEL_BYTES_PER_BLOCK_ENTRY = 48

_SUPPORTED = Problem.FEATURES - {"connectivity"}


def _setup_seconds(nonzeros: int) -> float:
    """Rough seconds to build, compile and factorize a lifted model before the backend's first
    iteration (its own time limit only starts then): measured 1–2 s at 2.7e5 non-zeros and
    100–360 s at 2–2.5e6 on 2 busy cores (sparse fill-in grows faster than the model)."""
    return 0.1 + 2.0 * (nonzeros / 2.7e5) ** 2.2


def _psd_bytes(order: int, backend: str) -> int:
    """Memory that grows with the PSD matrix: SCS keeps dense order × order work arrays;
    Clarabel's interior-point KKT system holds a dense block (and its factor) over the
    order (order + 1) / 2 entries of the triangle."""
    if backend == "clarabel":
        triangle = order * (order + 1) // 2
        return (CLARABEL_BYTES_PER_BLOCK_ENTRY * triangle * triangle
                + BYTES_PER_MATRIX_ENTRY * order * order)
    return BYTES_PER_MATRIX_ENTRY * order * order


class SdpTooLargeError(UnsupportedProblemError):
    """The lifted model would exceed the memory limit; ``size`` is its `LiftedSize`."""

    def __init__(self, message: str, size: LiftedSize) -> None:
        super().__init__(message)
        self.size = size


@dataclass(frozen=True)
class LiftedSize:
    """Size of the lifted model, known before it is built.

    ``order``: the PSD matrix Y is order × order (1 + lifted columns); ``lifted_columns`` and
    ``linear_columns`` (variables outside Y: unlifted columns and their products);
    ``products``: pairs (constraint, multiplier); ``rows``: linear constraints;
    ``nonzeros``: of the linear constraint matrix (before merging duplicate entries, so
    slightly above the built model's; with ``products="all"`` the pair counts are upper
    estimates too); ``estimated_bytes``: peak memory of building and solving with the
    backend; ``options``: the size options used (an "auto" lift shows what it chose).
    """

    order: int
    lifted_columns: int
    linear_columns: int
    products: int
    rows: int
    nonzeros: int
    estimated_bytes: int
    options: str

    def as_info(self) -> dict[str, Any]:
        return {"lifted_order": self.order, "lifted_columns": self.lifted_columns,
                "linear_columns": self.linear_columns, "lifted_products": self.products,
                "lifted_rows": self.rows, "lifted_nonzeros": self.nonzeros,
                "lifted_estimated_bytes": self.estimated_bytes, "lift_options": self.options}

    def __str__(self) -> str:
        return (f"PSD order {self.order:,}, {self.rows:,} linear rows, {self.nonzeros:,} "
                f"non-zeros, ~{self.estimated_bytes / 1e9:.2f} GB ({self.options})")


@dataclass(eq=False)
class LiftedModel:
    """The lifted SDP in minimization form over v = (vec(Y) column-major, u):

        minimize  cost·v + offset   s.t.  G v ≤ h,  E v = e,  Y ⪰ 0,  0 ≤ u ≤ 1.

    Only upper-triangle entries (i ≤ j) of Y carry coefficients. ``sign`` is −1 when the BIP
    maximizes (the minimum is −(maximum)). ``lifted`` are the free formulation columns in Y
    (Y index 1 + position), ``linear`` those in u (u index = position); u continues with one
    variable per distinct product z_i z_l that involves a column outside Y.
    """

    order: int
    cost: np.ndarray
    offset: float
    sign: float
    G: sp.csr_matrix
    h: np.ndarray
    E: sp.csr_matrix
    e: np.ndarray
    n_linear: int
    columns: np.ndarray  # free formulation columns
    fixed_columns: np.ndarray
    fixed_values: np.ndarray
    lifted: np.ndarray  # formulation columns in Y, in Y order (1, 2, ...)
    linear: np.ndarray  # formulation columns in u, in u order
    size: LiftedSize
    trace_bound: float = 0.0  # T ≥ tr(Y) for every feasible Y
    infeasible: str = ""

    @property
    def n_matrix(self) -> int:
        return self.order * self.order


class _Shape:
    """The BIP after substituting fixed columns, as ≤ rows (G z ≤ h) and = rows (E z = e)."""

    def __init__(self, formulation: Formulation) -> None:
        f = formulation
        fixed = f.lower >= f.upper - 1e-12
        self.fixed_columns = np.flatnonzero(fixed)
        self.fixed_values = f.lower[fixed].copy()
        self.columns = np.flatnonzero(~fixed)
        if np.any(f.lower[~fixed] < -1e-12) or np.any(f.upper[~fixed] > 1 + 1e-12):
            raise UnsupportedProblemError("the sdp solver lifts 0/1 columns only (the "
                                          "connectivity flows are not supported)")
        matrix = f.constraints.tocsc()
        shift = matrix[:, self.fixed_columns] @ self.fixed_values
        K = sp.csr_matrix(matrix[:, self.columns])
        K.sum_duplicates()
        K.eliminate_zeros()
        lower, upper = f.row_lower - shift, f.row_upper - shift
        sign = -1.0 if f.maximize else 1.0
        self.sign = sign
        self.cost = sign * f.objective[self.columns]
        self.offset = sign * (f.offset + f.objective[self.fixed_columns] @ self.fixed_values)
        equal = np.isfinite(lower) & np.isfinite(upper) & (upper - lower <= 1e-12)
        has_upper = np.isfinite(upper) & ~equal
        has_lower = np.isfinite(lower) & ~equal
        G = sp.vstack([K[has_upper], -K[has_lower]]).tocsr()
        h = np.concatenate([upper[has_upper], -lower[has_lower]])
        E = K[equal]
        e = upper[equal]
        # Rows emptied by the substitution are checked here and dropped.
        self.infeasible = ""
        empty_g = np.diff(G.indptr) == 0
        empty_e = np.diff(E.indptr) == 0
        tolerance = 1e-9
        if np.any(h[empty_g] < -tolerance) or np.any(np.abs(e[empty_e]) > tolerance):
            self.infeasible = "the forced candidates violate a constraint"
        self.G, self.h = G[~empty_g], h[~empty_g]
        self.E, self.e = E[~empty_e], e[~empty_e]
        # Which rows of G / E are coverage rows (they define "shares a target").
        rows = np.arange(f.n_rows)
        coverage = np.zeros(f.n_rows, bool)
        if "coverage" in f.rows:
            coverage[rows[f.rows["coverage"]]] = True
        g_coverage = np.concatenate([coverage[has_upper], coverage[has_lower]])[~empty_g]
        self.coverage = sp.vstack([self.G[g_coverage], self.E[coverage[equal][~empty_e]]]).tocsr()
        self.n = self.columns.size
        names = np.empty(f.n_columns, dtype=object)
        for name, block in f.columns.items():
            names[block] = name
        self.names = names[self.columns]
        self.is_target = self.names == "x"


def _support(matrix: sp.csr_matrix) -> sp.csr_matrix:
    support = sp.csr_matrix(matrix, copy=True)
    support.data = np.ones_like(support.data)
    return support


def _multipliers(shape: _Shape, rows: sp.csr_matrix, products: str) -> sp.coo_matrix | None:
    """(rows, n) 0/1 COO: the columns that multiply each row (None: every column)."""
    if products == "all":
        return None
    support = _support(rows)
    if products == "related":
        # Rows without target columns (camera limit, budget, groups) also multiply the target
        # indicators x_j of the samples their cameras see (that share a coverage row with them).
        coverage = _support(shape.coverage)
        target = sp.diags(shape.is_target.astype(float))
        has_target = np.asarray((support @ target).sum(axis=1)).ravel() > 0
        plain = sp.diags((~has_target).astype(float)) @ support
        # (rows × coverage rows they touch) @ (coverage rows × their target columns)
        seen = (plain @ coverage.T) @ (coverage @ target)
        support = support + seen
    multipliers = sp.coo_matrix(support)
    multipliers.sum_duplicates()
    multipliers.eliminate_zeros()
    multipliers.data[:] = 1.0
    return multipliers


def _all_multipliers(n_rows: int, n: int) -> sp.coo_matrix:
    return sp.coo_matrix((np.ones(n_rows * n), (np.repeat(np.arange(n_rows), n),
                                                 np.tile(np.arange(n), n_rows))),
                         shape=(n_rows, n))


def _ragged(matrix: sp.csr_matrix, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the given row numbers (with repetition): (owner position, column, value) of every
    stored entry of those rows, without a Python loop."""
    starts = matrix.indptr[rows]
    counts = matrix.indptr[rows + 1] - starts
    total = int(counts.sum())
    owner = np.repeat(np.arange(rows.size), counts)
    offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    index = np.repeat(starts, counts) + offsets
    return owner, matrix.indices[index], matrix.data[index]


def _check_options(lift_mode: str, products: str) -> None:
    if lift_mode not in LIFTS:
        raise ValueError(f"lift must be one of {', '.join(map(repr, LIFTS))}, got {lift_mode!r}")
    if products not in PRODUCTS:
        raise ValueError(f"products must be one of {', '.join(map(repr, PRODUCTS))}, "
                         f"got {products!r}")


def _resolve_lift(shape: _Shape, lift_mode: str) -> str:
    if lift_mode == "auto":
        return "all" if 1 + shape.n <= AUTO_FULL_ORDER else "cameras"
    return lift_mode


def _plan(shape: _Shape, lift_mode: str, products: str,
          backend: str = "scs") -> tuple[np.ndarray, Any, Any, LiftedSize]:
    """Which columns go into Y, the multipliers of every row, and the size — counted before
    anything proportional to the lifted model is allocated."""
    n = shape.n
    requested = lift_mode
    lift_mode = _resolve_lift(shape, lift_mode)
    in_y = np.ones(n, bool) if lift_mode == "all" else shape.names == "b"
    s_g = np.diff(shape.G.indptr)
    s_e = np.diff(shape.E.indptr)
    mult_g = _multipliers(shape, shape.G, products)
    mult_e = _multipliers(shape, shape.E, products)
    if products == "all":
        pairs_g, pairs_e = shape.G.shape[0] * n, shape.E.shape[0] * n
        entries_g, entries_e = shape.G.nnz * n, shape.E.nnz * n
    else:
        pairs_g, pairs_e = mult_g.nnz, mult_e.nnz
        entries_g, entries_e = int(s_g[mult_g.row].sum()), int(s_e[mult_e.row].sum())
    lifted = int(in_y.sum())
    order = 1 + lifted
    linear = n - lifted
    if products == "all":  # distinct products z_i z_l (i ≠ l): at most every pair
        product_bound = min(entries_g + entries_e, n * (n - 1) // 2)
        outside = 0 if lift_mode == "all" else min(
            product_bound, n * (n - 1) // 2 - lifted * (lifted - 1) // 2)
    else:  # exactly: the pattern of (row supports)ᵀ × multipliers, symmetrized
        pattern = (_support(shape.G).T @ sp.csr_matrix(mult_g)
                   + _support(shape.E).T @ sp.csr_matrix(mult_e))
        pattern = sp.triu(pattern + pattern.T, k=1).tocoo()
        product_bound = int(pattern.nnz)
        outside = int(np.count_nonzero(~(in_y[pattern.row] & in_y[pattern.col])))
    # Rows: originals, ×z_l and ×(1 − z_l) per ≤ pair, ×z_l per = pair, 4 McCormick per
    # product, y_00 = 1 and y_ii = y_0i.
    rows = (shape.G.shape[0] + shape.E.shape[0] + 2 * pairs_g + pairs_e + 4 * product_bound
            + lifted + 1)
    nonzeros = (shape.G.nnz + shape.E.nnz + 3 * entries_g + 2 * pairs_g + entries_e + pairs_e
                + 8 * product_bound + 2 * lifted + 1)
    estimated = BYTES_PER_NONZERO[backend] * nonzeros + _psd_bytes(order, backend)
    size = LiftedSize(order=order, lifted_columns=lifted,
                      linear_columns=linear + outside, products=pairs_g + pairs_e,
                      rows=rows, nonzeros=nonzeros, estimated_bytes=int(estimated),
                      options=(f"lift={lift_mode!r}{' (auto)' if requested == 'auto' else ''}, "
                               f"products={products!r}, backend={backend!r}"))
    return in_y, mult_g, mult_e, size


def lifted_size(problem: Problem, lift: str = "auto", products: str = "related",
                backend: str = "scs", collapse: bool = True) -> LiftedSize:
    """The size of the lifted model of ``problem``, computed without building it (upper
    estimates of rows and non-zeros; `lift` reports the exact counts)."""
    _check_options(lift, products)
    _check_backend(backend)
    reduced = prepare(problem, collapse, reduce=False).problem
    return _plan(_Shape(formulate(reduced)), lift, products, backend)[3]


def _too_large_message(size: LiftedSize, limit: float, lift_mode: str, products: str,
                       backend: str) -> str:
    hints = []
    if backend == "clarabel":
        hints.append("backend='scs' (first order: memory linear in the model size)")
    if products == "all":
        hints.append("products='related' (multiply each constraint only by its own variables "
                     "and the targets its cameras see)")
    if products == "related":
        hints.append("products='own' (multiply each constraint only by its own variables)")
    if lift_mode == "all":
        hints.append("lift='cameras' (only the camera variables in the PSD matrix: order "
                     "1 + candidates)")
    elif products == "own":
        hints.append("lift='cameras' with fewer candidates")
    hints.append("fewer target rows or candidates (Problem.select_targets, a coarser grid)")
    hints.append(f"a larger memory_limit (now {limit / 1e9:g} GB) if the machine has the memory")
    return (f"sdp: the lifted model needs about {size.estimated_bytes / 1e9:.1f} GB, more than "
            f"memory_limit = {limit / 1e9:g} GB ({size}); refusing to build it. Try "
            + "; or ".join(hints) + ". The LP bound (solver 'lp') needs far less.")


def lift(problem: Problem, lift: str = "auto", products: str = "related",
         memory_limit: float | None = DEFAULT_MEMORY_LIMIT, backend: str = "scs",
         collapse: bool = True) -> LiftedModel:
    """Build the lifted SDP of ``problem`` (see the module docstring); raises
    `SdpTooLargeError` before allocating it when the estimate for ``backend`` exceeds
    ``memory_limit``."""
    _check_options(lift, products)
    _check_backend(backend)
    reduced = prepare(problem, collapse, reduce=False).problem
    return _build(_Shape(formulate(reduced)), lift, products, memory_limit, backend)


def _build(shape: _Shape, lift_mode: str, products: str, memory_limit: float | None,
           backend: str = "scs", plan: tuple | None = None) -> LiftedModel:
    in_y, mult_g, mult_e, size = plan or _plan(shape, lift_mode, products, backend)
    if memory_limit is not None and size.estimated_bytes > memory_limit:
        raise SdpTooLargeError(_too_large_message(
            size, memory_limit, _resolve_lift(shape, lift_mode), products, backend), size)
    if mult_g is None:
        mult_g = _all_multipliers(shape.G.shape[0], shape.n)
        mult_e = _all_multipliers(shape.E.shape[0], shape.n)
    n = shape.n
    d = size.order
    n_matrix = d * d
    lifted = np.flatnonzero(in_y)
    linear = np.flatnonzero(~in_y)
    y_pos = np.zeros(n, np.int64)
    y_pos[lifted] = 1 + np.arange(lifted.size)
    u_pos = np.zeros(n, np.int64)
    u_pos[linear] = np.arange(linear.size)

    def single(columns: np.ndarray) -> np.ndarray:
        """Variable index of z_i: y_0i (Y column-major), or its position in u."""
        return np.where(in_y[columns], y_pos[columns] * d, n_matrix + u_pos[columns])

    # Every (row, multiplier l, entry i of the row): the product z_i z_l.
    g_owner, g_i, g_a = _ragged(shape.G, mult_g.row)
    e_owner, e_i, e_a = _ragged(shape.E, mult_e.row)
    g_l, e_l = mult_g.col[g_owner], mult_e.col[e_owner]
    all_i = np.concatenate([g_i, e_i]).astype(np.int64)
    all_l = np.concatenate([g_l, e_l]).astype(np.int64)
    first, second = np.minimum(all_i, all_l), np.maximum(all_i, all_l)
    same = first == second
    in_matrix = in_y[first] & in_y[second] & ~same
    outside = ~in_y[first] | ~in_y[second]
    outside &= ~same
    product = np.empty(all_i.size, np.int64)
    product[same] = single(first[same])  # z_l² = z_l
    product[in_matrix] = y_pos[first[in_matrix]] + y_pos[second[in_matrix]] * d
    w_keys, w_index = np.unique(first[outside] * n + second[outside], return_inverse=True)
    product[outside] = n_matrix + linear.size + w_index.ravel()
    n_linear = linear.size + w_keys.size
    n_vars = n_matrix + n_linear

    inequalities = _Rows()
    coo = shape.G.tocoo()
    inequalities.add(coo.row, single(coo.col), coo.data, shape.h)  # the rows themselves
    n_g = mult_g.nnz
    gp = product[: g_i.size]
    h_pair = shape.h[mult_g.row]
    z_l = single(mult_g.col)
    # a·z ≤ h times z_l:  Σ a_i z_i z_l − h z_l ≤ 0.
    inequalities.add(np.r_[g_owner, np.arange(n_g)], np.r_[gp, z_l], np.r_[g_a, -h_pair],
                     np.zeros(n_g))
    # a·z ≤ h times (1 − z_l):  Σ a_i z_i − Σ a_i z_i z_l + h z_l ≤ h.
    inequalities.add(np.r_[g_owner, g_owner, np.arange(n_g)], np.r_[single(g_i), gp, z_l],
                     np.r_[g_a, -g_a, h_pair], h_pair)
    # 0 ≤ z ≤ 1 times z_l and (1 − z_l), for every product that occurs (McCormick).
    distinct = ~same
    pair_var, where = np.unique(product[distinct], return_index=True)
    f1 = single(first[distinct][where])
    f2 = single(second[distinct][where])
    p = pair_var.size
    r = np.arange(p)
    ones = np.ones(p)
    inequalities.add(r, pair_var, -ones, np.zeros(p))
    inequalities.add(np.r_[r, r], np.r_[pair_var, f1], np.r_[ones, -ones], np.zeros(p))
    inequalities.add(np.r_[r, r], np.r_[pair_var, f2], np.r_[ones, -ones], np.zeros(p))
    inequalities.add(np.r_[r, r, r], np.r_[f1, f2, pair_var], np.r_[ones, ones, -ones], ones)
    G, h = inequalities.matrix(n_vars)

    equalities = _Rows()
    equalities.add(np.zeros(1, np.int64), np.zeros(1, np.int64), np.ones(1), np.ones(1))
    diagonal = 1 + np.arange(lifted.size)
    rr = np.arange(lifted.size)
    equalities.add(np.r_[rr, rr], np.r_[diagonal * (d + 1), diagonal * d],
                   np.r_[np.ones(lifted.size), -np.ones(lifted.size)], np.zeros(lifted.size))
    coo = shape.E.tocoo()
    equalities.add(coo.row, single(coo.col), coo.data, shape.e)
    n_e = mult_e.nnz
    equalities.add(np.r_[e_owner, np.arange(n_e)], np.r_[product[g_i.size:], single(mult_e.col)],
                   np.r_[e_a, -shape.e[mult_e.row]], np.zeros(n_e))
    E, e = equalities.matrix(n_vars)

    cost = np.zeros(n_vars)
    np.add.at(cost, single(np.arange(n)), shape.cost)
    trace_bound, infeasible = _trace_bound(shape, in_y)
    size = LiftedSize(order=d, lifted_columns=lifted.size, linear_columns=n_linear,
                      products=size.products, rows=G.shape[0] + E.shape[0],
                      nonzeros=G.nnz + E.nnz, estimated_bytes=size.estimated_bytes,
                      options=size.options)
    return LiftedModel(order=d, cost=cost, offset=shape.offset, sign=shape.sign, G=G, h=h,
                       E=E, e=e, n_linear=n_linear, columns=shape.columns,
                       fixed_columns=shape.fixed_columns, fixed_values=shape.fixed_values,
                       lifted=shape.columns[lifted], linear=shape.columns[linear], size=size,
                       trace_bound=trace_bound, infeasible=shape.infeasible or infeasible)


def _trace_bound(shape: _Shape, in_y: np.ndarray) -> tuple[float, str]:
    """(T ≥ tr(Y) = 1 + Σ_{i∈L} z_i over the LP relaxation — a small HiGHS LP —, why the
    problem is infeasible when the LP says so). T = order when the LP fails."""
    from scipy.optimize import linprog

    order = 1.0 + float(in_y.sum())
    if shape.infeasible:
        return order, ""
    result = linprog(-in_y.astype(float), A_ub=shape.G if shape.G.shape[0] else None,
                     b_ub=shape.h if shape.G.shape[0] else None,
                     A_eq=shape.E if shape.E.shape[0] else None,
                     b_eq=shape.e if shape.E.shape[0] else None, bounds=(0.0, 1.0),
                     method="highs")
    if result.status == 2:
        return order, "the LP relaxation is infeasible"
    if result.status != 0:
        return order, ""
    # HiGHS's optimum is exact up to its feasibility tolerance (1e-7); pad generously.
    return min(order, 1.0 + float(-result.fun) * (1 + 1e-6) + 1e-5), ""


class _Rows:
    """Accumulates blocks of sparse rows (COO triplets) and right-hand sides."""

    def __init__(self) -> None:
        self.pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.rhs: list[np.ndarray] = []
        self.count = 0

    def add(self, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, rhs: np.ndarray) -> None:
        self.pieces.append((np.asarray(rows, np.int64) + self.count, cols, vals))
        self.rhs.append(np.asarray(rhs, np.float64))
        self.count += rhs.size

    def matrix(self, n_cols: int) -> tuple[sp.csr_matrix, np.ndarray]:
        return _stack(self.pieces, self.count, n_cols), np.concatenate(self.rhs)


def _stack(pieces: list, n_rows: int, n_cols: int) -> sp.csr_matrix:
    rows = np.concatenate([p[0] for p in pieces]).astype(np.int64)
    cols = np.concatenate([p[1] for p in pieces]).astype(np.int64)
    vals = np.concatenate([p[2] for p in pieces]).astype(np.float64)
    matrix = sp.csr_matrix((vals, (rows, cols)), shape=(n_rows, n_cols))
    matrix.sum_duplicates()
    matrix.eliminate_zeros()
    return matrix


# ---------------------------------------------------------------------------- solving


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


def _psd_correction(slack: np.ndarray, trace_bound: float) -> float:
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
    psd = _psd_correction(slack, model.trace_bound)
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

    _check_backend(backend)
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
    _check_backend(backend)
    _check_options(lift, products)
    reduced = prepare(problem, collapse, reduce=False).problem
    shape = _Shape(formulate(reduced))
    model = _build(shape, lift, products, memory_limit, backend)
    info = model.size.as_info()
    if model.infeasible:
        info["message"] = model.infeasible
        return (-math.inf if problem.sense == "fix" else math.inf), info
    solution = solve_lifted(model, backend, time_limit, eps, max_iters, verbose)
    info.update(_solution_info(solution, backend))
    return solution.bound, info


def _solution_info(solution: SdpSolution, backend: str) -> dict[str, Any]:
    return {"backend": backend, "native_status": solution.status,
            "sdp_value": solution.value, "safe_bound": solution.bound,
            "psd_correction": solution.psd_correction, "sdp_seconds": solution.seconds}


def _check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(map(repr, BACKENDS))}, "
                         f"got {backend!r}")


# ---------------------------------------------------------------------------- the solver

#: cvxpy status → camplan status of the relaxation (the placement decides the final status).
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
    capabilities = Capabilities(features=frozenset(_SUPPORTED), has_bound=True,
                                randomized=True)
    status_map = STATUS_MAP
    requires = (("cvxpy", "cvxpy"), ("scs", "scs"))

    def __init__(self, backend: str = "scs", lift: str = "auto", products: str = "related",
                 memory_limit: float | None = DEFAULT_MEMORY_LIMIT, eps: float | None = None,
                 max_iters: int | None = None, rounds: int = 16, collapse: bool = True,
                 verbose: bool = False) -> None:
        _check_backend(backend)
        _check_options(lift, products)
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
        shape = _Shape(formulation)
        in_y, mult_g, mult_e, size = _plan(shape, self.lift, self.products, self.backend)
        info: dict[str, Any] = {"rows": problem.n_targets, "collapsed_rows": reduced.n_targets,
                                "backend": self.backend, **size.as_info()}
        if shape.infeasible:
            return self.finish(problem, clock, None, "infeasible", message=shape.infeasible,
                               info=info)
        remaining = clock.remaining()
        needed = _setup_seconds(size.nonzeros)
        if remaining is not None and needed > remaining:
            message = (f"time limit too short to set up the lifted model ({size}; about "
                       f"{needed:.2g} s before the first iteration); returning the greedy "
                       f"placement without an SDP bound (lift='cameras' or products='own' "
                       f"shrink the model)")
            chosen = round_and_repair(problem)
            return self.finish(problem, clock, chosen, "time_limit", message=message,
                               info=info)
        model = _build(shape, self.lift, self.products, self.memory_limit, self.backend,
                       plan=(in_y, mult_g, mult_e, size))
        info.update(model.size.as_info())
        info["build_seconds"] = clock.elapsed()
        if model.infeasible:
            return self.finish(problem, clock, None, "infeasible", message=model.infeasible,
                               info=info)
        solution = solve_lifted(model, self.backend, clock.remaining(), self.eps,
                                self.max_iters, self.verbose)
        info.update(_solution_info(solution, self.backend))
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
