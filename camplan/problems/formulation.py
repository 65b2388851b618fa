"""The binary integer programme of a `Problem`, as solver-neutral sparse arrays.

    optimize  c·z + offset   s.t.  row_lower ≤ K z ≤ row_upper,  lower ≤ z ≤ upper,
                                   z_i integer where ``integer[i]``.

Column blocks (in this order, each present only when needed):

- ``b`` (N): a camera at candidate i (eq. 3.8); bounds fix forced-in (1) / forced-out (0).
- ``x`` (M'): sample j seen ≥ k times, for the rows in ``sample_rows`` — FIX and MIN with a
  coverage fraction p. Continuous (implied integral) for k = 1 and 0/1 coverage; integer else.
- ``stereo`` (P): y_ij = b_i b_j for every stereo pair (eq. 3.23, linearized as eq. 3.19).
- ``localization`` (Q): y_ij = b_i b_j for Ercan's objective (eq. 3.18–3.19).
- ``root`` (N), ``injection`` (N), ``flow`` (2E): the single-commodity connectivity flow.

Row blocks:

- ``coverage``: MIN without p: Σ_i a_ji b_i ≥ k for every sample (eq. 3.10); otherwise
  Σ_i a_ji b_i − k x_j ≥ 0 (eq. 3.14/3.21; the upper linking constraint 3.13/3.20 is not
  needed because nothing rewards x_j = 0). With stereo the sum runs over pair variables.
- ``fraction``: Σ ρ_j x_j ≥ p Σ ρ_j (eq. 4.1). ``tracking``: Σ_{j∈Ψ} x_j ≥ (1 − η)|Ψ|.
- ``cameras``: Σ b_i ≤ m (eq. 3.15); ``budget``: Σ cost_i b_i ≤ budget.
- ``groups``: Σ_{i∈g} b_i ≤ 1 (eq. 3.11); ``exactly_one``: Σ_{i∈g} b_i = 1 (eq. 3.22).
- ``stereo_link``, ``localization_link``: y ≤ b_i, y ≤ b_j (and b_i + b_j − y ≤ 1 for
  localization, eq. 3.19).
- ``connectivity``: Σ r ≤ 1, r ≤ b, g ≤ U r, inflow − outflow + g = b, f_ij ≤ U b_i, f_ij ≤ U b_j
  with U = (m or N) − 1.

Objective: MIN minimizes Σ cost_i b_i; FIX maximizes Σ ρ_j x_j − σ Σ b_i (eq. 3.16) plus the
weighted localization expansion. Zero-weight rows that no tracking path needs are left out of
FIX (they cannot change the objective).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from camplan.problems.problem import Problem

__all__ = ["Formulation", "formulate"]


@dataclass(frozen=True, eq=False)
class Formulation:
    """A MILP in array form (see module docstring). Shapes: n columns, r rows."""

    objective: np.ndarray  # (n,)
    offset: float
    maximize: bool
    constraints: sp.csr_matrix  # (r, n)
    row_lower: np.ndarray  # (r,), -inf where unbounded
    row_upper: np.ndarray  # (r,), +inf where unbounded
    lower: np.ndarray  # (n,)
    upper: np.ndarray  # (n,)
    integer: np.ndarray  # (n,) bool
    columns: dict[str, slice]
    rows: dict[str, slice]
    sample_rows: np.ndarray  # (M',) problem row of every x column
    stereo_pairs: np.ndarray | None  # (P, 2)
    localization_pairs: np.ndarray | None  # (Q, 2)
    problem: Problem

    @property
    def n_columns(self) -> int:
        return self.objective.size

    @property
    def n_rows(self) -> int:
        return self.row_lower.size

    def relaxed(self) -> Formulation:
        """The LP relaxation: the same arrays with no integrality."""
        return Formulation(**{**self.__dict__, "integer": np.zeros_like(self.integer)})

    def placement(self, solution: np.ndarray) -> np.ndarray:
        """Sorted candidate indices chosen by a solution vector (b_i > 0.5)."""
        return np.flatnonzero(np.asarray(solution)[self.columns["b"]] > 0.5)

    def start(self, placement: object) -> np.ndarray:
        """A full solution vector (n,) for a placement, for warm starts.

        x, pair and flow variables are derived from b, so a feasible placement gives a feasible
        start (flows follow a breadth-first spanning tree of the chosen cameras).
        """
        problem = self.problem
        mask = problem.mask(placement)
        z = np.zeros(self.n_columns)
        z[self.columns["b"]] = mask
        if "x" in self.columns:
            z[self.columns["x"]] = problem.covered(mask)[self.sample_rows]
        products = (("stereo", self.stereo_pairs), ("localization", self.localization_pairs))
        for name, pairs in products:
            if name in self.columns:
                z[self.columns[name]] = mask[pairs[:, 0]] & mask[pairs[:, 1]]
        if "flow" in self.columns:
            z[self.columns["root"]], z[self.columns["injection"]], z[self.columns["flow"]] = (
                _tree_flow(problem, mask)
            )
        return np.clip(z, self.lower, self.upper)


def _tree_flow(problem: Problem, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(root, injection, flow) values routing one unit to every chosen camera along a BFS tree."""
    from scipy.sparse.csgraph import breadth_first_order

    n = problem.n_candidates
    tails, heads = problem.connectivity.arcs
    root = np.zeros(n)
    injection = np.zeros(n)
    flow = np.zeros(tails.size)
    chosen = np.flatnonzero(mask)
    if chosen.size == 0:
        return root, injection, flow
    sub = problem.connectivity.adjacency[chosen][:, chosen]
    order, predecessors = breadth_first_order(sub, 0, directed=False, return_predecessors=True)
    subtree = np.ones(chosen.size)
    for node in order[::-1][:-1]:  # leaves first; one iteration per chosen camera
        subtree[predecessors[node]] += subtree[node]
    children = order[1:]
    # Arcs come from a canonical CSR matrix, so their keys tail * n + head are sorted.
    keys = tails * n + heads
    wanted = chosen[predecessors[children]] * n + chosen[children]
    flow[np.searchsorted(keys, wanted)] = subtree[children]
    root[chosen[0]] = 1.0
    injection[chosen[0]] = chosen.size  # the root consumes its own unit too
    return root, injection, flow


class _Builder:
    """Collects column blocks and sparse row blocks, then stacks them without Python loops
    over non-zeros (one concatenation of COO triplets)."""

    def __init__(self) -> None:
        self.columns: dict[str, slice] = {}
        self.column_data: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.rows: dict[str, slice] = {}
        self.row_bounds: list[tuple[np.ndarray, np.ndarray]] = []
        self.entries: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.n_columns = 0
        self.n_rows = 0

    def add_columns(self, name: str, count: int, cost: np.ndarray | float = 0.0,
                    lower: np.ndarray | float = 0.0, upper: np.ndarray | float = 1.0,
                    integer: bool = False) -> None:
        self.columns[name] = slice(self.n_columns, self.n_columns + count)
        self.column_data.append(tuple(np.broadcast_to(np.asarray(v, dtype=float), (count,))
                                      for v in (cost, lower, upper, float(integer))))
        self.n_columns += count

    def add_rows(self, name: str, blocks: dict[str, sp.spmatrix], lower: np.ndarray | float,
                 upper: np.ndarray | float) -> None:
        count = next(iter(blocks.values())).shape[0]
        for column, block in blocks.items():
            coo = sp.coo_matrix(block)
            start = self.columns[column].start
            self.entries.append((coo.row + self.n_rows, coo.col + start, coo.data))
        self.rows[name] = slice(self.n_rows, self.n_rows + count)
        self.row_bounds.append(tuple(np.broadcast_to(np.asarray(v, dtype=float), (count,))
                                     for v in (lower, upper)))
        self.n_rows += count

    def matrix(self) -> sp.csr_matrix:
        rows, columns, values = (np.concatenate([e[i] for e in self.entries]) if self.entries
                                 else np.zeros(0) for i in range(3))
        return sp.csr_matrix((values, (rows.astype(np.int64), columns.astype(np.int64))),
                             shape=(self.n_rows, self.n_columns))

    def stacked(self, index: int) -> np.ndarray:
        return np.concatenate([c[index] for c in self.column_data]).copy()


def _identity(n: int) -> sp.csr_matrix:
    return sp.identity(n, format="csr")


def _selector(indices: np.ndarray, n: int) -> sp.csr_matrix:
    """(len(indices), n) matrix with a single 1 per row at the given column."""
    return sp.csr_matrix((np.ones(indices.size), (np.arange(indices.size), indices)),
                         shape=(indices.size, n))


def formulate(problem: Problem) -> Formulation:
    """The BIP of a problem (see module docstring). Collapse rows first for speed."""
    n, m = problem.n_candidates, problem.n_targets
    fix = problem.sense == "fix"
    builder = _Builder()

    lower_b = np.zeros(n)
    lower_b[problem.forced_in] = 1.0
    upper_b = np.ones(n)
    upper_b[problem.forced_out] = 0.0
    cost_b = problem.costs.copy() if not fix else np.full(n, -problem.penalty)
    offset = 0.0
    localization_pairs = None
    if fix and problem.localization is not None:
        constant, linear, localization_pairs, coefficients = problem.localization.expansion()
        weight = problem.localization.weight
        cost_b = cost_b + weight * linear
        offset = weight * constant
    builder.add_columns("b", n, cost_b, lower_b, upper_b, integer=True)

    counting = problem.counting_matrix
    fractional = bool(counting.nnz and np.any(counting.data < 1))
    use_x = fix or problem.coverage is not None
    tracked = np.zeros(m, bool)
    if problem.tracking is not None:
        tracked[np.unique(problem.tracking.paths.indices)] = True
    # Rows that cannot matter are left out: zero weight, or (FIX) never seen k times even by
    # every candidate — unless a tracking path counts them.
    row_views = np.asarray(counting.sum(axis=1)).ravel()
    useful = (problem.weights > 0) & (row_views >= problem.k - 1e-9 if fix else True)
    sample_rows = np.flatnonzero(useful | tracked) if use_x else np.arange(m)
    if use_x:
        x_integer = problem.k > 1 or fractional
        builder.add_columns("x", sample_rows.size, problem.weights[sample_rows] if fix else 0.0,
                            integer=x_integer)
    stereo_pairs = None
    if problem.stereo is not None:
        stereo_pairs = problem.stereo_pairs[0]
        builder.add_columns("stereo", len(stereo_pairs))
    if localization_pairs is not None:
        builder.add_columns("localization", len(localization_pairs),
                            problem.localization.weight * coefficients)
    if problem.connectivity is not None:
        tails, heads = problem.connectivity.arcs
        capacity = float(max((problem.cameras if problem.cameras is not None
                              else n - problem.forced_out.size) - 1, 0))
        builder.add_columns("root", n, integer=True, upper=upper_b)
        builder.add_columns("injection", n, upper=capacity + 1)
        builder.add_columns("flow", tails.size, upper=capacity)

    views = "b" if stereo_pairs is None else "stereo"
    if use_x:
        builder.add_rows("coverage", {views: counting[sample_rows],
                                      "x": -problem.k * _identity(sample_rows.size)}, 0.0, np.inf)
    else:
        builder.add_rows("coverage", {views: counting}, float(problem.k), np.inf)
    if use_x and problem.coverage is not None:
        total = problem.weights.sum()
        builder.add_rows("fraction", {"x": sp.csr_matrix(problem.weights[sample_rows][None, :])},
                         problem.coverage * total - 1e-9 * max(total, 1.0), np.inf)
    if use_x and problem.tracking is not None:
        builder.add_rows("tracking", {"x": problem.tracking.paths[:, sample_rows]},
                         problem.tracking.required - 1e-9, np.inf)
    if problem.cameras is not None:
        builder.add_rows("cameras", {"b": sp.csr_matrix(np.ones((1, n)))}, -np.inf,
                         float(problem.cameras))
    if problem.budget is not None:
        builder.add_rows("budget", {"b": sp.csr_matrix(problem.costs[None, :])}, -np.inf,
                         problem.budget)
    if problem.groups.shape[0]:
        builder.add_rows("groups", {"b": problem.groups}, -np.inf, 1.0)
    if problem.exactly_one.shape[0]:
        builder.add_rows("exactly_one", {"b": problem.exactly_one}, 1.0, 1.0)
    for name, pairs in (("stereo", stereo_pairs), ("localization", localization_pairs)):
        if pairs is None:
            continue
        count = len(pairs)
        for end in (0, 1):
            builder.add_rows(f"{name}_link_{end}", {name: _identity(count),
                                                    "b": -_selector(pairs[:, end], n)},
                             -np.inf, 0.0)
        if name == "localization":
            builder.add_rows("localization_product", {
                name: -_identity(count),
                "b": _selector(pairs[:, 0], n) + _selector(pairs[:, 1], n)}, -np.inf, 1.0)
    if problem.connectivity is not None:
        arcs = tails.size
        builder.add_rows("connectivity_root", {"root": sp.csr_matrix(np.ones((1, n)))},
                         -np.inf, 1.0)
        builder.add_rows("connectivity_root_chosen", {"root": _identity(n), "b": -_identity(n)},
                         -np.inf, 0.0)
        builder.add_rows("connectivity_injection", {"injection": _identity(n),
                                                    "root": -(capacity + 1) * _identity(n)},
                         -np.inf, 0.0)
        incidence = (sp.csr_matrix((np.ones(arcs), (heads, np.arange(arcs))), shape=(n, arcs))
                     - sp.csr_matrix((np.ones(arcs), (tails, np.arange(arcs))), shape=(n, arcs)))
        builder.add_rows("connectivity_balance", {"flow": incidence, "injection": _identity(n),
                                                  "b": -_identity(n)}, 0.0, 0.0)
        for name, ends in (("tail", tails), ("head", heads)):
            builder.add_rows(f"connectivity_capacity_{name}", {
                "flow": _identity(arcs), "b": -capacity * _selector(ends, n)}, -np.inf, 0.0)

    return Formulation(
        objective=builder.stacked(0),
        offset=float(offset),
        maximize=fix,
        constraints=builder.matrix(),
        row_lower=np.concatenate([r[0] for r in builder.row_bounds]).copy(),
        row_upper=np.concatenate([r[1] for r in builder.row_bounds]).copy(),
        lower=builder.stacked(1),
        upper=builder.stacked(2),
        integer=builder.stacked(3) > 0,
        columns=builder.columns,
        rows=builder.rows,
        sample_rows=sample_rows,
        stereo_pairs=stereo_pairs,
        localization_pairs=localization_pairs,
        problem=problem,
    )
