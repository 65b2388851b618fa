"""SDP sizing: the options, the lifted model's size (PSD order, rows, non-zeros, peak memory)
estimated before anything proportional to it is allocated, and which products are lifted.
See `camplan.solvers.sdp` for the relaxation and docs/design.md, "Solvers"."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from camplan.problems import Formulation, Problem, formulate
from camplan.solvers.base import UnsupportedProblemError
from camplan.solvers.prepare import prepare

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

SUPPORTED = Problem.FEATURES - {"connectivity"}


def setup_seconds(nonzeros: int) -> float:
    """Rough seconds to build, compile and factorize a lifted model before the backend's first
    iteration (its own time limit only starts then): measured 1–2 s at 2.7e5 non-zeros and
    100–360 s at 2–2.5e6 on 2 busy cores (sparse fill-in grows faster than the model)."""
    return 0.1 + 2.0 * (nonzeros / 2.7e5) ** 2.2


def psd_bytes(order: int, backend: str) -> int:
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


class Shape:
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


def row_support(matrix: sp.csr_matrix) -> sp.csr_matrix:
    support = sp.csr_matrix(matrix, copy=True)
    support.data = np.ones_like(support.data)
    return support


def multipliers(shape: Shape, rows: sp.csr_matrix, products: str) -> sp.coo_matrix | None:
    """(rows, n) 0/1 COO: the columns that multiply each row (None: every column)."""
    if products == "all":
        return None
    support = row_support(rows)
    if products == "related":
        # Rows without target columns (camera limit, budget, groups) also multiply the target
        # indicators x_j of the samples their cameras see (that share a coverage row with them).
        coverage = row_support(shape.coverage)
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


def all_multipliers(n_rows: int, n: int) -> sp.coo_matrix:
    return sp.coo_matrix((np.ones(n_rows * n), (np.repeat(np.arange(n_rows), n),
                                                 np.tile(np.arange(n), n_rows))),
                         shape=(n_rows, n))


def ragged(matrix: sp.csr_matrix, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the given row numbers (with repetition): (owner position, column, value) of every
    stored entry of those rows, without a Python loop."""
    starts = matrix.indptr[rows]
    counts = matrix.indptr[rows + 1] - starts
    total = int(counts.sum())
    owner = np.repeat(np.arange(rows.size), counts)
    offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    index = np.repeat(starts, counts) + offsets
    return owner, matrix.indices[index], matrix.data[index]


def check_options(lift_mode: str, products: str) -> None:
    if lift_mode not in LIFTS:
        raise ValueError(f"lift must be one of {', '.join(map(repr, LIFTS))}, got {lift_mode!r}")
    if products not in PRODUCTS:
        raise ValueError(f"products must be one of {', '.join(map(repr, PRODUCTS))}, "
                         f"got {products!r}")


def resolve_lift(shape: Shape, lift_mode: str) -> str:
    if lift_mode == "auto":
        return "all" if 1 + shape.n <= AUTO_FULL_ORDER else "cameras"
    return lift_mode


def plan(shape: Shape, lift_mode: str, products: str,
          backend: str = "scs") -> tuple[np.ndarray, Any, Any, LiftedSize]:
    """Which columns go into Y, the multipliers of every row, and the size — counted before
    anything proportional to the lifted model is allocated."""
    n = shape.n
    requested = lift_mode
    lift_mode = resolve_lift(shape, lift_mode)
    in_y = np.ones(n, bool) if lift_mode == "all" else shape.names == "b"
    s_g = np.diff(shape.G.indptr)
    s_e = np.diff(shape.E.indptr)
    mult_g = multipliers(shape, shape.G, products)
    mult_e = multipliers(shape, shape.E, products)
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
        pattern = (row_support(shape.G).T @ sp.csr_matrix(mult_g)
                   + row_support(shape.E).T @ sp.csr_matrix(mult_e))
        pattern = sp.triu(pattern + pattern.T, k=1).tocoo()
        product_bound = int(pattern.nnz)
        outside = int(np.count_nonzero(~(in_y[pattern.row] & in_y[pattern.col])))
    # Rows: originals, ×z_l and ×(1 − z_l) per ≤ pair, ×z_l per = pair, 4 McCormick per
    # product, y_00 = 1 and y_ii = y_0i.
    rows = (shape.G.shape[0] + shape.E.shape[0] + 2 * pairs_g + pairs_e + 4 * product_bound
            + lifted + 1)
    nonzeros = (shape.G.nnz + shape.E.nnz + 3 * entries_g + 2 * pairs_g + entries_e + pairs_e
                + 8 * product_bound + 2 * lifted + 1)
    estimated = BYTES_PER_NONZERO[backend] * nonzeros + psd_bytes(order, backend)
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
    check_options(lift, products)
    check_backend(backend)
    reduced = prepare(problem, collapse, reduce=False).problem
    return plan(Shape(formulate(reduced)), lift, products, backend)[3]


def too_large_message(size: LiftedSize, limit: float, lift_mode: str, products: str,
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


def check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(map(repr, BACKENDS))}, "
                         f"got {backend!r}")


# ---------------------------------------------------------------------------- the solver

#: cvxpy status → camplan status of the relaxation (the placement decides the final status).
