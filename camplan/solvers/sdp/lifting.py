"""SDP lifting: build the Lovász–Schrijver N+ model of a problem's BIP (`lifted_model`) at the
size `sizing` planned. See `camplan.solvers.sdp` for the relaxation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from camplan.problems import Problem, formulate
from camplan.solvers.prepare import prepare
from camplan.solvers.sdp.sizing import (
    DEFAULT_MEMORY_LIMIT,
    LiftedSize,
    SdpTooLargeError,
    Shape,
    all_multipliers,
    check_backend,
    check_options,
    plan,
    ragged,
    resolve_lift,
    too_large_message,
)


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


def lifted_model(problem: Problem, lift: str = "auto", products: str = "related",
         memory_limit: float | None = DEFAULT_MEMORY_LIMIT, backend: str = "scs",
         collapse: bool = True) -> LiftedModel:
    """Build the lifted SDP of ``problem`` (see the module docstring); raises
    `SdpTooLargeError` before allocating it when the estimate for ``backend`` exceeds
    ``memory_limit``."""
    check_options(lift, products)
    check_backend(backend)
    reduced = prepare(problem, collapse, reduce=False).problem
    return build(Shape(formulate(reduced)), lift, products, memory_limit, backend)


def build(shape: Shape, lift_mode: str, products: str, memory_limit: float | None,
           backend: str = "scs", planned: tuple | None = None) -> LiftedModel:
    in_y, mult_g, mult_e, size = planned or plan(shape, lift_mode, products, backend)
    if memory_limit is not None and size.estimated_bytes > memory_limit:
        raise SdpTooLargeError(too_large_message(
            size, memory_limit, resolve_lift(shape, lift_mode), products, backend), size)
    if mult_g is None:
        mult_g = all_multipliers(shape.G.shape[0], shape.n)
        mult_e = all_multipliers(shape.E.shape[0], shape.n)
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
    g_owner, g_i, g_a = ragged(shape.G, mult_g.row)
    e_owner, e_i, e_a = ragged(shape.E, mult_e.row)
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

    inequalities = Rows()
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

    equalities = Rows()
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
    trace_bound, infeasible = trace_limit(shape, in_y)
    size = LiftedSize(order=d, lifted_columns=lifted.size, linear_columns=n_linear,
                      products=size.products, rows=G.shape[0] + E.shape[0],
                      nonzeros=G.nnz + E.nnz, estimated_bytes=size.estimated_bytes,
                      options=size.options)
    return LiftedModel(order=d, cost=cost, offset=shape.offset, sign=shape.sign, G=G, h=h,
                       E=E, e=e, n_linear=n_linear, columns=shape.columns,
                       fixed_columns=shape.fixed_columns, fixed_values=shape.fixed_values,
                       lifted=shape.columns[lifted], linear=shape.columns[linear], size=size,
                       trace_bound=trace_bound, infeasible=shape.infeasible or infeasible)


def trace_limit(shape: Shape, in_y: np.ndarray) -> tuple[float, str]:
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


class Rows:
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
        return stack(self.pieces, self.count, n_cols), np.concatenate(self.rhs)


def stack(pieces: list, n_rows: int, n_cols: int) -> sp.csr_matrix:
    rows = np.concatenate([p[0] for p in pieces]).astype(np.int64)
    cols = np.concatenate([p[1] for p in pieces]).astype(np.int64)
    vals = np.concatenate([p[2] for p in pieces]).astype(np.float64)
    matrix = sp.csr_matrix((vals, (rows, cols)), shape=(n_rows, n_cols))
    matrix.sum_duplicates()
    matrix.eliminate_zeros()
    return matrix


# ---------------------------------------------------------------------------- solving
