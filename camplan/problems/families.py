"""Optional constraint families of dissertation §3.4.3, as plain data attached to a `Problem`.

Each family is a small frozen dataclass holding arrays only (never geometry objects), so that
solvers can formulate it without importing anything from the geometry half of camplan.

- `Connectivity` — the chosen cameras must form a connected subgraph of a communication graph.
- `Tracking` — along every path Ψ at most a fraction η of the samples may be missed.
- `Stereo` — a sample counts only when seen by a stereo pair (baseline range, vergence angle).
- `Localization` — Ercan's quadratic localization objective (eq. 3.17), linearized (eq. 3.19).

Partial coverage (fractional visibility between two thresholds) is not a family of its own: it
is a fractional coverage matrix, built with `partial_coverage`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

__all__ = [
    "Connectivity",
    "Localization",
    "Stereo",
    "Tracking",
    "partial_coverage",
]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def partial_coverage(
    values: sp.spmatrix | npt.ArrayLike, lower: float, upper: float
) -> sp.csr_matrix:
    """Fuzzy visibility between two thresholds (dissertation §3.4.3, "Partial coverage").

    ``values`` (targets × candidates, e.g. pixel density in px/m; zero where not visible)
    becomes v = 0 below ``lower``, 1 at or above ``upper`` and (f − lower)/(upper − lower) in
    between (the dissertation's formula has a misplaced bracket; this is the continuous ramp
    it describes). The result is a CSR matrix with values in [0, 1] for `Problem.from_coverage`.
    """
    if not (np.isfinite(lower) and np.isfinite(upper)) or not 0 <= lower < upper:
        raise ValueError(f"partial coverage needs 0 <= lower < upper, got {lower}, {upper}")
    matrix = sp.csr_matrix(values, dtype=np.float64, copy=True)
    matrix.data = np.clip((matrix.data - lower) / (upper - lower), 0.0, 1.0)
    matrix.eliminate_zeros()
    return matrix


def _index_sets_to_matrix(
    sets: sp.spmatrix | Sequence[npt.ArrayLike], n_columns: int, what: str
) -> sp.csr_matrix:
    """(len(sets), n_columns) 0/1 CSR membership matrix from index arrays or a sparse matrix."""
    if sp.issparse(sets):
        matrix = sp.csr_matrix(sets, dtype=np.float64)
        if matrix.shape[1] != n_columns:
            raise ValueError(f"{what}: matrix has {matrix.shape[1]} columns, expected {n_columns}")
        return matrix
    # One Python iteration per set, never per member.
    arrays = [np.unique(np.asarray(s, dtype=np.int64).ravel()) for s in sets]
    members = np.concatenate(arrays) if arrays else np.zeros(0, np.int64)
    if members.size and (members.min() < 0 or members.max() >= n_columns):
        raise ValueError(f"{what}: indices must lie in [0, {n_columns})")
    rows = np.repeat(np.arange(len(arrays)), [a.size for a in arrays])
    return sp.csr_matrix(
        (np.ones(members.size), (rows, members)), shape=(len(arrays), n_columns)
    )


@dataclass(frozen=True, eq=False)
class Connectivity:
    """The chosen cameras must induce a connected subgraph of ``adjacency``.

    ``adjacency`` is an (N, N) symmetric 0/1 matrix over candidates (a_ij = 1: cameras i and j can
    talk, e.g. within radio range). The dissertation's flow inequalities (§3.4.3) only ask every
    chosen camera to have a chosen neighbour; camplan uses the standard single-commodity flow
    formulation instead, which guarantees one connected component: a root among the chosen
    cameras injects one unit of flow per other chosen camera, each chosen camera consumes one
    unit, and flow may only travel along edges whose two ends are chosen.
    """

    adjacency: sp.csr_matrix

    def __post_init__(self) -> None:
        adjacency = sp.csr_matrix(self.adjacency, dtype=np.float64)
        if adjacency.shape[0] != adjacency.shape[1]:
            raise ValueError(f"connectivity adjacency must be square, got {adjacency.shape}")
        # Symmetrize and drop self loops: a_ij = 1 means a two-way link.
        adjacency = ((adjacency + adjacency.T) != 0).astype(np.float64).tocsr()
        adjacency.setdiag(0)
        adjacency.eliminate_zeros()
        adjacency.sort_indices()
        object.__setattr__(self, "adjacency", adjacency)

    @classmethod
    def within(cls, positions: npt.ArrayLike, radius: float) -> Connectivity:
        """Link every pair of candidates closer than ``radius`` (positions: (N, 3) metres)."""
        from scipy.spatial import cKDTree

        points = np.asarray(positions, dtype=np.float64)
        pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
        n = points.shape[0]
        adjacency = sp.csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        return cls(adjacency)

    @property
    def arcs(self) -> tuple[np.ndarray, np.ndarray]:
        """(tails, heads) of the directed arcs, both directions of every edge; shapes (2E,)."""
        coo = self.adjacency.tocoo()
        return coo.row.astype(np.int64), coo.col.astype(np.int64)

    def is_connected(self, mask: np.ndarray) -> bool:
        """Whether the candidates selected by the (N,) boolean ``mask`` form one component."""
        from scipy.sparse.csgraph import connected_components

        chosen = np.flatnonzero(mask)
        if chosen.size <= 1:
            return True
        n_components, _ = connected_components(
            self.adjacency[chosen][:, chosen], directed=False
        )
        return n_components == 1


@dataclass(frozen=True, eq=False)
class Tracking:
    """Along every path Ψ (a set of target samples) at most a fraction η may be missed.

    The dissertation writes Σ_{j∈Ψ} x_j ≤ η|Ψ| with η "the tolerance of missing frames"; there
    x stands for a *missed* sample. With camplan's x_j = "sample j is seen k times" the constraint
    reads Σ_{j∈Ψ} (1 − x_j) ≤ η|Ψ|, i.e. Σ_{j∈Ψ} x_j ≥ (1 − η)|Ψ|.

    ``paths``: a sequence of sample-index arrays, or a (P, M) sparse matrix whose entries count
    how many samples of path p a (possibly collapsed) row stands for. ``tolerance``: η, a scalar
    or one value per path, in [0, 1].
    """

    paths: sp.csr_matrix | Sequence[npt.ArrayLike]
    tolerance: float | npt.ArrayLike = 0.0
    n_samples: int | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if sp.issparse(self.paths):
            membership = sp.csr_matrix(self.paths, dtype=np.float64)
        else:
            if self.n_samples is None:
                raise ValueError("Tracking from index arrays needs n_samples (the number of rows)")
            membership = _index_sets_to_matrix(self.paths, self.n_samples, "tracking paths")
        tolerance = np.broadcast_to(
            np.asarray(self.tolerance, dtype=np.float64), (membership.shape[0],)
        ).copy()
        if np.any(~np.isfinite(tolerance)) or np.any((tolerance < 0) | (tolerance > 1)):
            raise ValueError("tracking tolerance η must lie in [0, 1]")
        object.__setattr__(self, "paths", membership)
        object.__setattr__(self, "tolerance", _readonly(tolerance))
        object.__setattr__(self, "n_samples", membership.shape[1])

    @property
    def sizes(self) -> np.ndarray:
        """|Ψ| of every path, shape (P,)."""
        return np.asarray(self.paths.sum(axis=1)).ravel()

    @property
    def required(self) -> np.ndarray:
        """(1 − η)|Ψ|: how many samples of every path must be seen, shape (P,)."""
        return (1.0 - self.tolerance) * self.sizes

    def violated(self, covered: np.ndarray) -> np.ndarray:
        """Indices of the paths whose requirement the (M,) boolean ``covered`` misses."""
        seen = self.paths @ covered.astype(np.float64)
        return np.flatnonzero(seen < self.required - 1e-9)

    def select_rows(self, rows: np.ndarray) -> Tracking:
        """Paths restricted to the given sample rows (used when rows are dropped)."""
        return Tracking(self.paths[:, rows], self.tolerance)

    def merge_rows(self, inverse: np.ndarray, n_groups: int) -> Tracking:
        """Paths over collapsed rows: row j of the original becomes row inverse[j].

        The path sizes |Ψ| are unchanged; the entries count the merged samples.
        """
        grouping = sp.csr_matrix(
            (np.ones(inverse.size), (np.arange(inverse.size), inverse)),
            shape=(inverse.size, n_groups),
        )
        return Tracking((self.paths @ grouping).tocsr(), self.tolerance)


@dataclass(frozen=True, eq=False)
class Stereo:
    """A sample counts only when a *stereo pair* of chosen cameras sees it (eq. 3.23).

    The dissertation's rule (seed 003, eq. 3.23): pair (i, j) sees sample k when both cameras
    see it, d₁ ≤ d(Υ_ij, Λ_k) ≤ d₂ — the distance from the pair (the midpoint of its two camera
    centres) to the sample, ``distance`` = (d₁, d₂) metres — and the vergence angle
    ∠C_i T C_j lies in [``min_angle``, ``max_angle``] radians (θ = ``max_angle``). Extra rules:
    ``baseline`` = (b_min, b_max) metres on ‖C_i − C_j‖ and ``max_yaw_difference`` (radians)
    on the two optical axes. At least one of ``distance`` and ``baseline`` is needed. With this
    family "seen k times" means "seen by k chosen stereo pairs". Two candidates of one
    location or exactly-one group never form a pair (they cannot both be chosen).

    Needs the problem's ``candidate_positions`` (N, 3), ``target_positions`` (M, 3) and, for
    the yaw test, ``candidate_yaws`` (N,) — plain arrays, so no geometry is imported here.
    """

    distance: tuple[float, float] | None = None
    baseline: tuple[float, float] | None = None
    max_angle: float = np.pi / 2
    min_angle: float = 0.0
    max_yaw_difference: float | None = None

    def __post_init__(self) -> None:
        if self.distance is None and self.baseline is None:
            raise ValueError("stereo needs distance=(d1, d2) (eq. 3.23) and/or a baseline")
        for label in ("distance", "baseline"):
            bounds = getattr(self, label)
            if bounds is None:
                continue
            low, high = (float(v) for v in bounds)
            if not 0 <= low <= high or not np.isfinite(high):
                raise ValueError(f"stereo {label} must satisfy 0 <= min <= max, got {bounds}")
            object.__setattr__(self, label, (low, high))
        if not 0 <= self.min_angle <= self.max_angle <= np.pi:
            raise ValueError("stereo angles must satisfy 0 <= min_angle <= max_angle <= π")

    def pairs(
        self,
        candidate_positions: np.ndarray,
        candidate_yaws: np.ndarray | None,
        excluded_pairs: sp.csr_matrix,
        visible: sp.csr_matrix,
    ) -> np.ndarray:
        """(P, 2) sorted candidate index pairs (i < j) that may form a stereo rig: within the
        baseline (KD-tree) when one is given, else every two candidates seeing a common sample.

        ``excluded_pairs`` is an (N, N) sparse matrix, nonzero where two candidates can never
        both be chosen (shared group, forced out); ``visible`` (M, N) the coverage matrix.
        """
        from scipy.spatial import cKDTree

        if self.baseline is not None:
            b_min, b_max = self.baseline
            pairs = cKDTree(candidate_positions).query_pairs(b_max, output_type="ndarray")
            pairs = np.sort(pairs.reshape(-1, 2).astype(np.int64), axis=1)
            lengths = np.linalg.norm(candidate_positions[pairs[:, 0]]
                                     - candidate_positions[pairs[:, 1]], axis=1)
            pairs = pairs[lengths >= b_min]
        else:
            seen = sp.csr_matrix(visible != 0, dtype=np.float64)
            common = sp.triu(seen.T @ seen, k=1).tocoo()
            pairs = np.column_stack([common.row, common.col]).astype(np.int64)
        i, j = pairs[:, 0], pairs[:, 1]
        keep = np.ones(len(pairs), bool)
        if self.max_yaw_difference is not None:
            if candidate_yaws is None:
                raise ValueError("stereo max_yaw_difference needs the problem's candidate_yaws")
            difference = np.angle(np.exp(1j * (candidate_yaws[i] - candidate_yaws[j])))
            keep &= np.abs(difference) <= self.max_yaw_difference
        if excluded_pairs.nnz:
            keep &= np.asarray(excluded_pairs[i, j]).ravel() == 0
        pairs = pairs[keep]
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        return pairs[order]

    def pair_matrix(
        self,
        visible: sp.csr_matrix,
        pairs: np.ndarray,
        candidate_positions: np.ndarray,
        target_positions: np.ndarray,
    ) -> sp.csr_matrix:
        """(M, P) 0/1 matrix: pair p sees sample t (both see it, the vergence angle in range,
        and, with ``distance``, the pair's midpoint at a distance in range)."""
        seen = sp.csc_matrix(visible != 0, dtype=np.float64)
        both = seen[:, pairs[:, 0]].multiply(seen[:, pairs[:, 1]]).tocoo()
        rows, columns = both.row, both.col
        first = candidate_positions[pairs[columns, 0]]
        second = candidate_positions[pairs[columns, 1]]
        to_first, to_second = first - target_positions[rows], second - target_positions[rows]
        norms = np.linalg.norm(to_first, axis=1) * np.linalg.norm(to_second, axis=1)
        cosine = np.einsum("ij,ij->i", to_first, to_second) / np.maximum(norms, 1e-12)
        angle = np.arccos(np.clip(cosine, -1.0, 1.0))
        keep = (angle >= self.min_angle - 1e-12) & (angle <= self.max_angle + 1e-12)
        if self.distance is not None:
            d_min, d_max = self.distance
            reach = np.linalg.norm((to_first + to_second) / 2, axis=1)  # midpoint to sample
            keep &= (reach >= d_min - 1e-12) & (reach <= d_max + 1e-12)
        return sp.csr_matrix(
            (np.ones(int(keep.sum())), (rows[keep], columns[keep])),
            shape=(visible.shape[0], len(pairs)),
        )


@dataclass(frozen=True, eq=False)
class Localization:
    """Ercan et al.'s localization objective (eq. 3.17), added to the FIX objective.

    f(b) = (P + Σ w_i b_i)² − (Q + Σ w_i cos2θ_i b_i)² − (Σ w_i sin2θ_i b_i)²,
    P = (α + 1)/σ_x², Q = (α − 1)/σ_x², w_i = 1/σ_v,i.

    ``theta`` (N,): the angle of each candidate's ray to the localized point; ``sigma_v`` (N,):
    each candidate's measurement noise (np.inf for candidates that do not see the point: they
    contribute nothing); ``sigma_x``, ``alpha``: the prior. The FIX objective becomes
    Σ ρ_j x_j − σ Σ b_i + ``weight`` · f(b). f expands (eq. 3.18) into a constant, a linear term
    2 Σ w_i (P − Q cos2θ_i) b_i and 2 Σ_{i<j} w_i w_j (1 − cos 2(θ_i − θ_j)) b_i b_j (the
    diagonal terms vanish); each product b_i b_j becomes y_ij with y_ij ≤ b_i, y_ij ≤ b_j,
    b_i + b_j − y_ij ≤ 1 (eq. 3.19). The number of y variables is quadratic in the number of
    candidates with finite σ_v: meant for the few cameras around one point.
    """

    theta: npt.ArrayLike
    sigma_v: npt.ArrayLike
    sigma_x: float = 1.0
    alpha: float = 1.0
    weight: float = 1.0

    def __post_init__(self) -> None:
        theta = np.asarray(self.theta, dtype=np.float64).ravel().copy()
        sigma_v = np.broadcast_to(np.asarray(self.sigma_v, dtype=np.float64), theta.shape).copy()
        if np.any(~np.isfinite(theta)) or np.any(np.isnan(sigma_v)) or np.any(sigma_v <= 0):
            raise ValueError("localization needs finite theta and positive sigma_v (inf allowed)")
        if not (np.isfinite(self.sigma_x) and self.sigma_x > 0 and np.isfinite(self.alpha)):
            raise ValueError("localization needs a positive sigma_x and a finite alpha")
        if not (np.isfinite(self.weight) and self.weight >= 0):
            raise ValueError("localization weight must be finite and >= 0")
        object.__setattr__(self, "theta", _readonly(theta))
        object.__setattr__(self, "sigma_v", _readonly(sigma_v))

    @property
    def information(self) -> np.ndarray:
        """w_i = 1/σ_v,i, shape (N,); zero for candidates with σ_v = inf."""
        return 1.0 / self.sigma_v

    def _prior(self) -> tuple[float, float]:
        return (self.alpha + 1) / self.sigma_x**2, (self.alpha - 1) / self.sigma_x**2

    def value(self, mask: np.ndarray) -> float:
        """f(b) of eq. 3.17 for the (N,) boolean ``mask`` (unweighted)."""
        p, q = self._prior()
        w = self.information * mask
        return float(
            (p + w.sum()) ** 2
            - (q + w @ np.cos(2 * self.theta)) ** 2
            - (w @ np.sin(2 * self.theta)) ** 2
        )

    def gains(self, mask: np.ndarray) -> np.ndarray:
        """f(b + e_i) − f(b) for every candidate i, shape (N,) (0 where i is already chosen)."""
        p, q = self._prior()
        w_all = self.information
        w = w_all * mask
        c, s = np.cos(2 * self.theta), np.sin(2 * self.theta)
        total, total_c, total_s = p + w.sum(), q + w @ c, w @ s
        added = (
            (total + w_all) ** 2 - (total_c + w_all * c) ** 2 - (total_s + w_all * s) ** 2
        ) - (total**2 - total_c**2 - total_s**2)
        return np.where(mask, 0.0, added)

    def expansion(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """(constant, linear (N,), pairs (Q, 2), pair coefficients (Q,)) of eq. 3.18."""
        p, q = self._prior()
        w = self.information
        c = np.cos(2 * self.theta)
        linear = 2 * w * (p - q * c)
        active = np.flatnonzero(w > 0)
        first, second = np.triu_indices(active.size, k=1)
        pairs = np.column_stack([active[first], active[second]]).astype(np.int64)
        coefficients = (
            2 * w[pairs[:, 0]] * w[pairs[:, 1]]
            * (1 - np.cos(2 * (self.theta[pairs[:, 0]] - self.theta[pairs[:, 1]])))
        )
        keep = coefficients > 1e-15
        return p**2 - q**2, linear, pairs[keep], coefficients[keep]
