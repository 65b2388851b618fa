"""The placement problem every solver sees: a coverage matrix plus requirements (§3.4, §4.1).

Notation (dissertation §3.4): b_i ∈ {0, 1} — a camera at candidate i (N candidates);
x_j ∈ {0, 1} — target sample j is seen at least k times (M samples); A (M × N) the coverage
matrix with a_ji = v_ij ∈ [0, 1] (1 = visible; fractional = partial coverage).

- MIN (eq. 3.9–3.11, 4.1): minimize Σ cost_i b_i so that every sample is seen k times
  (A b ≥ k), or, with ``coverage`` = p, so that Σ ρ_j x_j ≥ p Σ ρ_j.
- FIX (eq. 3.12–3.16, 3.20–3.21): maximize Σ ρ_j x_j − σ Σ b_i subject to Σ b_i ≤ m and/or
  Σ cost_i b_i ≤ budget, with A b − k x ≥ 0.
- Both: Σ_{i∈g} b_i ≤ 1 for every location group g (eq. 3.11), = 1 for every exactly-one group
  (a fixed pan-tilt mount choosing its pose, eq. 3.22), forced-in and forced-out candidates, and
  the optional families of `camplan.problems.families`.

The module never imports the geometry half of camplan: `Problem.from_visibility` duck-types the
visibility matrix.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from camplan.problems.families import (
    Connectivity,
    Localization,
    Stereo,
    Tracking,
    _index_sets_to_matrix,
    partial_coverage,
)

__all__ = ["Feasibility", "Problem", "UnreachableSamplesError"]

#: A sample is "seen k times" when its coverage count reaches k − COVERAGE_TOLERANCE; the slack
#: absorbs floating-point sums of fractional (partial-coverage) entries and MIP tolerances.
COVERAGE_TOLERANCE = 1e-6

#: A placement keeps the budget when its cost sum is at most budget + BUDGET_TOLERANCE (the
#: one budget slack; the search kernels use half of it, `camplan.solvers._packing`).
BUDGET_TOLERANCE = 1e-9

_SENSES = {"min": "min", "min_cam": "min", "fix": "fix", "fix_cam": "fix"}

Placement = Any  # candidate indices, an (N,) boolean mask, or anything with a `.chosen` array


class UnreachableSamplesError(ValueError):
    """A MIN problem asks for samples that no choice of candidates can see k times.

    Attributes: ``indices`` (rows of the problem), ``target_ids`` (indices in the original
    sample set), ``positions`` ((n, 3) metres, or None when the problem has no positions).
    """

    def __init__(self, message: str, indices: np.ndarray, target_ids: np.ndarray,
                 positions: np.ndarray | None) -> None:
        super().__init__(message)
        self.indices = indices
        self.target_ids = target_ids
        self.positions = positions


@dataclass(frozen=True)
class Feasibility:
    """Result of `Problem.is_feasible`: truthy when feasible; ``reasons`` says what is violated.

    Unpacks as a pair: ``ok, reasons = problem.is_feasible(placement)``.
    """

    feasible: bool
    reasons: tuple[str, ...] = ()

    def __bool__(self) -> bool:
        return self.feasible

    def __iter__(self):
        return iter((self.feasible, self.reasons))

    def __str__(self) -> str:
        return "feasible" if self.feasible else "infeasible: " + "; ".join(self.reasons)


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _as_csr(matrix: Any) -> sp.csr_matrix:
    """Canonical CSR float64 copy: sorted indices, no explicit zeros, no duplicates."""
    if sp.issparse(matrix):
        result = sp.csr_matrix(matrix, dtype=np.float64, copy=True)
    else:
        dense = np.asarray(matrix, dtype=np.float64)
        if dense.ndim != 2:
            raise ValueError(
                f"coverage matrix must be 2-D (targets × candidates), got {dense.ndim}-D"
            )
        result = sp.csr_matrix(dense)
    result.sum_duplicates()
    result.eliminate_zeros()
    result.sort_indices()
    return result


def _group_matrix(
    groups: Any, n_candidates: int, what: str, drop_singletons: bool
) -> sp.csr_matrix:
    """(G, N) 0/1 membership matrix from labels, index sets or a sparse matrix.

    Accepted forms: None; an (N,) integer label array (negative = in no group); a sequence of
    candidate-index arrays; a (G, N) sparse 0/1 matrix.
    """
    if groups is None:
        return sp.csr_matrix((0, n_candidates))
    if sp.issparse(groups):
        matrix = sp.csr_matrix(groups != 0, dtype=np.float64)
        if matrix.shape[1] != n_candidates:
            raise ValueError(
                f"{what}: matrix has {matrix.shape[1]} columns, expected {n_candidates}"
            )
    else:
        try:
            labels = np.asarray(groups)
        except ValueError:  # ragged sequence of index sets
            labels = None
        if labels is not None and labels.ndim == 1 and labels.dtype.kind in "iu" \
                and labels.size == n_candidates and labels.dtype != object:
            grouped = np.flatnonzero(labels >= 0)
            _, row = np.unique(labels[grouped], return_inverse=True)
            matrix = sp.csr_matrix(
                (np.ones(grouped.size), (row, grouped)),
                shape=(int(row.max()) + 1 if row.size else 0, n_candidates),
            )
        else:
            matrix = _index_sets_to_matrix(list(groups), n_candidates, what)
    matrix.sum_duplicates()
    matrix.data[:] = 1.0
    sizes = np.diff(matrix.indptr)
    keep = sizes >= (2 if drop_singletons else 1)
    if not drop_singletons and np.any(sizes == 0):
        raise ValueError(f"{what}: an exactly-one group without candidates can never be satisfied")
    return matrix[keep] if not keep.all() else matrix


def _optional_array(value: Any, shape: tuple[int, ...], what: str) -> np.ndarray | None:
    if value is None:
        return None
    array = np.array(value, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be finite")
    return _readonly(array)


def _index_array(value: Any, n: int, what: str) -> np.ndarray:
    if value is None:
        return _readonly(np.zeros(0, np.int64))
    array = np.asarray(value)
    if array.dtype == bool:
        if array.shape != (n,):
            raise ValueError(f"{what}: a boolean mask must have shape ({n},), got {array.shape}")
        array = np.flatnonzero(array)
    array = np.unique(array.astype(np.int64).ravel())
    if array.size and (array[0] < 0 or array[-1] >= n):
        raise ValueError(f"{what}: candidate indices must lie in [0, {n})")
    return _readonly(array)


@dataclass(frozen=True, eq=False, repr=False)
class Problem:
    """A camera placement problem over a sparse coverage matrix. Immutable; see module docs.

    Fields are normalized on construction (``dataclasses.replace`` and `Problem.replace`
    re-validate), so after ``__init__``:

    - ``matrix``: (M, N) CSR float64 with entries in [0, 1] (targets × candidates);
    - ``sense``: "min" or "fix"; ``k``: int ≥ 1;
    - ``weights``: (M,) ρ_j ≥ 0 (default 1); ``costs``: (N,) ≥ 0 (default 1);
    - ``cameras``: m or None; ``budget``: cost budget or None; ``coverage``: p ∈ (0, 1] or None
      (MIN only; None = every sample); ``penalty``: σ ≥ 0 per camera (FIX only, eq. 3.16);
    - ``groups``: (G, N) CSR 0/1, at most one camera per row (locations, eq. 3.11);
    - ``exactly_one``: (E, N) CSR 0/1, exactly one camera per row (eq. 3.22);
    - ``forced_in`` / ``forced_out``: sorted candidate indices;
    - ``connectivity``, ``tracking``, ``stereo``, ``localization``: optional families;
    - ``target_positions`` (M, 3), ``candidate_positions`` (N, 3), ``candidate_yaws`` (N,):
      optional geometry as plain arrays (stereo needs them; messages cite positions);
    - ``target_ids``: (M,) index of every row in the original sample set (rows may be dropped
      or collapsed).
    """

    matrix: sp.csr_matrix
    sense: str = "fix"
    k: int = 1
    weights: npt.ArrayLike | None = None
    costs: npt.ArrayLike | None = None
    cameras: int | None = None
    budget: float | None = None
    coverage: float | None = None
    penalty: float = 0.0
    groups: Any = None
    exactly_one: Any = None
    forced_in: Any = None
    forced_out: Any = None
    connectivity: Connectivity | sp.spmatrix | None = None
    tracking: Tracking | Sequence[npt.ArrayLike] | None = None
    stereo: Stereo | None = None
    localization: Localization | None = None
    target_positions: npt.ArrayLike | None = None
    candidate_positions: npt.ArrayLike | None = None
    candidate_yaws: npt.ArrayLike | None = None
    target_ids: npt.ArrayLike | None = field(default=None)

    #: Names of the features a problem can use; solvers declare the subset they support.
    FEATURES: ClassVar[frozenset[str]] = frozenset({
        "costs", "cameras", "budget", "coverage", "penalty", "weights", "groups",
        "exactly_one", "forced", "fractional", "connectivity", "tracking", "stereo",
        "localization",
    })

    # ------------------------------------------------------------------ construction

    def __post_init__(self) -> None:
        put = functools.partial(object.__setattr__, self)
        matrix = _as_csr(self.matrix)
        n_targets, n_candidates = matrix.shape
        if matrix.nnz and not np.all(np.isfinite(matrix.data)):
            raise ValueError("coverage matrix must be finite")
        if matrix.nnz and (matrix.data.min() < 0 or matrix.data.max() > 1 + 1e-12):
            raise ValueError(
                "coverage matrix entries must lie in [0, 1] (1 = visible, fractional = partial "
                "coverage); convert pixel densities with camplan.problems.partial_coverage() or "
                "build the problem with Problem.from_visibility()"
            )
        np.minimum(matrix.data, 1.0, out=matrix.data)
        for array in (matrix.data, matrix.indices, matrix.indptr):
            array.flags.writeable = False
        put("matrix", matrix)

        sense = _SENSES.get(str(self.sense).lower())
        if sense is None:
            raise ValueError(f"sense must be 'min' or 'fix', got {self.sense!r}")
        put("sense", sense)
        if isinstance(self.k, bool) or not isinstance(self.k, int | np.integer) or self.k < 1:
            raise ValueError(f"k (the number of cameras each sample must be seen by) must be an "
                             f"integer >= 1, got {self.k!r}")
        put("k", int(self.k))

        weights = np.ones(n_targets) if self.weights is None else np.array(self.weights, float)
        if weights.shape != (n_targets,):
            raise ValueError(f"weights must have one value per target sample ({n_targets}), "
                             f"got shape {weights.shape}")
        if not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise ValueError("weights must be finite and >= 0")
        put("weights", _readonly(weights))
        costs = np.ones(n_candidates) if self.costs is None else np.array(self.costs, float)
        if costs.shape != (n_candidates,):
            raise ValueError(f"costs must have one value per candidate ({n_candidates}), "
                             f"got shape {costs.shape}")
        if not np.all(np.isfinite(costs)) or np.any(costs < 0):
            raise ValueError("costs must be finite and >= 0")
        put("costs", _readonly(costs))

        if self.cameras is not None:
            if isinstance(self.cameras, bool) or not isinstance(self.cameras, int | np.integer) \
                    or self.cameras < 0:
                raise ValueError(f"cameras (m) must be an integer >= 0, got {self.cameras!r}")
            put("cameras", int(self.cameras))
        if self.budget is not None:
            if not np.isfinite(self.budget) or self.budget < 0:
                raise ValueError(f"budget must be finite and >= 0, got {self.budget!r}")
            put("budget", float(self.budget))
        if self.coverage is not None:
            if sense != "min":
                raise ValueError("coverage (p) applies to MIN problems; FIX maximizes coverage")
            if not 0 < self.coverage <= 1:
                raise ValueError(f"coverage (p) must lie in (0, 1], got {self.coverage!r}")
            put("coverage", None if self.coverage == 1 else float(self.coverage))
        if not np.isfinite(self.penalty) or self.penalty < 0:
            raise ValueError(f"penalty (σ) must be finite and >= 0, got {self.penalty!r}")
        if self.penalty and sense != "fix":
            raise ValueError("penalty (σ, eq. 3.16) applies to FIX problems")
        put("penalty", float(self.penalty))

        put("groups", _group_matrix(self.groups, n_candidates, "groups", drop_singletons=True))
        put("exactly_one", _group_matrix(self.exactly_one, n_candidates, "exactly_one",
                                         drop_singletons=False))
        forced_in = _index_array(self.forced_in, n_candidates, "forced_in")
        forced_out = _index_array(self.forced_out, n_candidates, "forced_out")
        put("forced_in", forced_in)
        put("forced_out", forced_out)

        put("target_positions",
            _optional_array(self.target_positions, (n_targets, 3), "target_positions"))
        put("candidate_positions",
            _optional_array(self.candidate_positions, (n_candidates, 3), "candidate_positions"))
        put("candidate_yaws",
            _optional_array(self.candidate_yaws, (n_candidates,), "candidate_yaws"))
        target_ids = (np.arange(n_targets) if self.target_ids is None
                      else np.array(self.target_ids, dtype=np.int64))
        if target_ids.shape != (n_targets,):
            raise ValueError(f"target_ids must have shape ({n_targets},)")
        put("target_ids", _readonly(target_ids))

        connectivity = self.connectivity
        if connectivity is not None and not isinstance(connectivity, Connectivity):
            connectivity = Connectivity(connectivity)
        if connectivity is not None and connectivity.adjacency.shape[0] != n_candidates:
            raise ValueError(f"connectivity adjacency must be ({n_candidates}, {n_candidates})")
        put("connectivity", connectivity)
        tracking = self.tracking
        if tracking is not None and not isinstance(tracking, Tracking):
            tracking = Tracking(tracking, n_samples=n_targets)
        if tracking is not None and tracking.paths.shape[1] != n_targets:
            raise ValueError(f"tracking paths must index the {n_targets} target samples")
        put("tracking", tracking)
        if self.stereo is not None:
            if not isinstance(self.stereo, Stereo):
                raise TypeError("stereo must be a camplan.problems.Stereo")
            if self.candidate_positions is None or self.target_positions is None:
                raise ValueError("stereo pairs need candidate_positions and target_positions")
        if self.localization is not None:
            if not isinstance(self.localization, Localization):
                raise TypeError("localization must be a camplan.problems.Localization")
            if sense != "fix":
                raise ValueError("the localization objective (eq. 3.17) applies to FIX problems")
            if self.localization.theta.shape != (n_candidates,):
                raise ValueError(f"localization theta/sigma_v must have shape ({n_candidates},)")
        self._check_forced()

    def _check_forced(self) -> None:
        both = np.intersect1d(self.forced_in, self.forced_out)
        if both.size:
            raise ValueError(f"candidates {both.tolist()} are both forced in and forced out")
        forced = np.zeros(self.n_candidates)
        forced[self.forced_in] = 1.0
        if self.cameras is not None and self.forced_in.size > self.cameras:
            raise ValueError(
                f"{self.forced_in.size} candidates are forced in but cameras={self.cameras}"
            )
        if self.budget is not None and \
                self.costs[self.forced_in].sum() > self.budget + BUDGET_TOLERANCE:
            raise ValueError("the forced-in candidates alone exceed the budget")
        for name, matrix in (("group", self.groups), ("exactly-one group", self.exactly_one)):
            over = np.flatnonzero(matrix @ forced > 1)
            if over.size:
                raise ValueError(f"forced-in candidates put two cameras in {name} {over[0]}")
        allowed = np.ones(self.n_candidates)
        allowed[self.forced_out] = 0
        empty = np.flatnonzero(self.exactly_one @ allowed == 0)
        if empty.size:
            raise ValueError(f"every candidate of exactly-one group {empty[0]} is forced out")

    @classmethod
    def from_coverage(
        cls,
        matrix: sp.spmatrix | npt.ArrayLike,
        sense: str = "fix",
        k: int = 1,
        *,
        cameras: int | None = None,
        budget: float | None = None,
        coverage: float | None = None,
        penalty: float = 0.0,
        weights: npt.ArrayLike | None = None,
        costs: npt.ArrayLike | None = None,
        groups: Any = None,
        exactly_one: Any = None,
        forced_in: Any = None,
        forced_out: Any = None,
        **families: Any,
    ) -> Problem:
        """A problem from any (M targets × N candidates) coverage matrix, sparse or dense.

        Entries are 0/1 (visible or not) or fractional in [0, 1] (partial coverage). ``groups``
        and ``exactly_one`` accept (N,) labels (negative = none), index sets or a sparse
        membership matrix. ``families``: ``connectivity``, ``tracking``, ``stereo``,
        ``localization``, ``target_positions``, ``candidate_positions``, ``candidate_yaws``.
        """
        return cls(
            matrix=matrix, sense=sense, k=k, weights=weights, costs=costs, cameras=cameras,
            budget=budget, coverage=coverage, penalty=penalty, groups=groups,
            exactly_one=exactly_one, forced_in=forced_in, forced_out=forced_out, **families,
        )

    @classmethod
    def from_visibility(
        cls,
        visibility: Any,
        requirement: Any = None,
        *,
        sense: str | None = None,
        k: int | None = None,
        cameras: int | None = None,
        budget: float | None = None,
        coverage: float | None = None,
        min_density: float | None = None,
        partial: tuple[float, float] | None = None,
        **options: Any,
    ) -> Problem:
        """A problem from a `VisibilityMatrix` (duck-typed) and a study requirement.

        ``visibility.matrix`` (M, N) holds pixel densities (px/m, nonzero ⇔ visible);
        candidates' ``location`` become location groups, their ``cost`` the costs, targets'
        ``weight`` the weights; positions and yaws are kept for stereo pairs and messages.
        Keyword arguments override the requirement (``k``, ``cameras`` = m, ``coverage`` = p,
        ``budget``). Without an explicit ``sense`` a requirement with ``cameras`` or only a
        ``budget`` gives FIX, otherwise MIN; MIN ignores the requirement's ``cameras`` and
        ``budget`` (they are FIX goals) and FIX its ``coverage``. ``min_density`` raises the
        visibility bar; ``partial`` = (t1, t2) px/m gives fractional visibility
        (`partial_coverage`).
        ``options`` go to the constructor (penalty, exactly_one, forced_in, families...).
        """
        def pick(explicit: Any, attribute: str) -> Any:
            if explicit is not None:
                return explicit
            return getattr(requirement, attribute, None) if requirement is not None else None

        k = pick(k, "k")
        if k is None:
            k = 1  # an explicit k (even a bad one, e.g. 0) is left for __post_init__ to check
        if sense is None:
            goal_cameras, goal_budget = pick(cameras, "cameras"), pick(budget, "budget")
            goal_coverage = pick(coverage, "coverage")
            sense = "fix" if goal_cameras is not None or (
                goal_budget is not None and goal_coverage is None) else "min"
        sense = _SENSES.get(str(sense).lower(), sense)
        if sense == "min":
            # The requirement's m or budget is the FIX goal; MIN minimizes the cameras and
            # takes those limits only when they are passed explicitly.
            coverage = pick(coverage, "coverage")
        else:
            cameras, budget = pick(cameras, "cameras"), pick(budget, "budget")
        densities = sp.csr_matrix(visibility.matrix, dtype=np.float64)
        if min_density is not None:
            densities = densities.multiply(densities >= min_density).tocsr()
        if partial is not None:
            matrix = partial_coverage(densities, *partial)
        else:
            matrix = (densities != 0).astype(np.float64)
        candidates, targets = visibility.candidates, visibility.targets
        if sense == "min":
            options.setdefault("coverage", coverage)
        return cls(
            matrix=matrix, sense=sense, k=k, cameras=cameras, budget=budget,
            weights=getattr(targets, "weight", None),
            costs=getattr(candidates, "cost", None),
            groups=options.pop("groups", getattr(candidates, "location", None)),
            target_positions=getattr(targets, "position", None),
            candidate_positions=getattr(candidates, "position", None),
            candidate_yaws=getattr(candidates, "yaw", None),
            **options,
        )

    def replace(self, **changes: Any) -> Problem:
        """A copy with some fields changed (validated again): ``problem.replace(cameras=9)``."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ shape and features

    @property
    def n_targets(self) -> int:
        """M, the number of target samples (rows)."""
        return self.matrix.shape[0]

    @property
    def n_candidates(self) -> int:
        """N, the number of camera candidates (columns)."""
        return self.matrix.shape[1]

    @property
    def features(self) -> frozenset[str]:
        """The features this problem uses (a subset of `Problem.FEATURES`)."""
        used = {
            "costs": not np.all(self.costs == 1),
            "weights": not np.all(self.weights == 1),
            "cameras": self.cameras is not None,
            "budget": self.budget is not None,
            "coverage": self.coverage is not None,
            "penalty": self.penalty > 0,
            "groups": self.groups.shape[0] > 0,
            "exactly_one": self.exactly_one.shape[0] > 0,
            "forced": bool(self.forced_in.size or self.forced_out.size),
            "fractional": bool(self.matrix.nnz and np.any(self.matrix.data < 1)),
            "connectivity": self.connectivity is not None,
            "tracking": self.tracking is not None,
            "stereo": self.stereo is not None,
            "localization": self.localization is not None,
        }
        return frozenset(name for name, on in used.items() if on)

    def __repr__(self) -> str:
        parts = [f"sense={self.sense!r}", f"targets={self.n_targets}",
                 f"candidates={self.n_candidates}", f"nnz={self.matrix.nnz}", f"k={self.k}"]
        for name in ("cameras", "budget", "coverage"):
            if getattr(self, name) is not None:
                parts.append(f"{name}={getattr(self, name)}")
        extras = sorted(self.features - {"cameras", "budget", "coverage"})
        if extras:
            parts.append("features=" + ",".join(extras))
        return f"Problem({', '.join(parts)})"

    # ------------------------------------------------------------------ stereo pairs

    @functools.cached_property
    def stereo_pairs(self) -> tuple[np.ndarray, sp.csr_matrix] | None:
        """(pairs (P, 2), pair coverage (M, P) CSR) when the problem has the stereo family."""
        if self.stereo is None:
            return None
        exclusive = self.groups.T @ self.groups + self.exactly_one.T @ self.exactly_one
        pairs = self.stereo.pairs(
            self.candidate_positions, self.candidate_yaws, sp.csr_matrix(exclusive)
        )
        if self.forced_out.size:
            out = np.zeros(self.n_candidates, bool)
            out[self.forced_out] = True
            pairs = pairs[~(out[pairs[:, 0]] | out[pairs[:, 1]])]
        matrix = self.stereo.pair_matrix(
            self.matrix, pairs, self.candidate_positions, self.target_positions
        )
        return pairs, matrix

    @property
    def counting_matrix(self) -> sp.csr_matrix:
        """The matrix whose row sums over chosen columns count views: A, or the stereo pair
        coverage (M, P) when the stereo family is on."""
        return self.matrix if self.stereo is None else self.stereo_pairs[1]

    # ------------------------------------------------------------------ evaluation

    def mask(self, placement: Placement) -> np.ndarray:
        """(N,) boolean mask of a placement given as indices, a boolean mask or a result."""
        placement = getattr(placement, "chosen", placement)
        array = np.asarray(placement)
        if array.dtype == bool:
            if array.shape != (self.n_candidates,):
                raise ValueError(f"a boolean placement must have shape ({self.n_candidates},)")
            return array.copy()
        indices = array.astype(np.int64).ravel()
        if array.size and not np.array_equal(indices, array.ravel()):
            raise ValueError("placement indices must be integers")
        if indices.size and (indices.min() < 0 or indices.max() >= self.n_candidates):
            raise ValueError(f"placement indices must lie in [0, {self.n_candidates})")
        mask = np.zeros(self.n_candidates, bool)
        mask[indices] = True
        return mask

    def coverage_counts(self, placement: Placement) -> np.ndarray:
        """(M,) how many times each sample is seen (Σ_i a_ji b_i; stereo: chosen pairs)."""
        mask = self.mask(placement)
        if self.stereo is None:
            return self.matrix @ mask.astype(np.float64)
        pairs, pair_matrix = self.stereo_pairs
        return pair_matrix @ (mask[pairs[:, 0]] & mask[pairs[:, 1]]).astype(np.float64)

    def covered(self, placement: Placement) -> np.ndarray:
        """(M,) boolean: sample j is seen at least k times (x_j)."""
        return self.coverage_counts(placement) >= self.k - COVERAGE_TOLERANCE

    def covered_weight(self, placement: Placement) -> float:
        """Σ ρ_j x_j, the weighted number of samples seen k times."""
        return float(self.weights @ self.covered(placement))

    def objective(self, placement: Placement) -> float:
        """The exact objective of any placement (feasible or not).

        MIN: Σ cost_i b_i. FIX: Σ ρ_j x_j − σ Σ b_i (+ weight · f(b) with localization).
        """
        mask = self.mask(placement)
        if self.sense == "min":
            return float(self.costs @ mask)
        value = self.covered_weight(mask) - self.penalty * mask.sum()
        if self.localization is not None:
            value += self.localization.weight * self.localization.value(mask)
        return float(value)

    def is_feasible(self, placement: Placement) -> Feasibility:
        """Check every constraint; the result lists each violated one in words."""
        mask = self.mask(placement)
        reasons: list[str] = []
        chosen = mask.astype(np.float64)
        missing = np.setdiff1d(self.forced_in, np.flatnonzero(mask))
        if missing.size:
            reasons.append(f"forced-in candidates {_few(missing)} are not chosen")
        present = np.intersect1d(self.forced_out, np.flatnonzero(mask))
        if present.size:
            reasons.append(f"forced-out candidates {_few(present)} are chosen")
        if self.cameras is not None and mask.sum() > self.cameras:
            reasons.append(f"{int(mask.sum())} cameras chosen, at most {self.cameras} allowed")
        if self.budget is not None and self.costs @ chosen > self.budget + BUDGET_TOLERANCE:
            reasons.append(f"total cost {self.costs @ chosen:g} exceeds the budget {self.budget:g}")
        over = np.flatnonzero(self.groups @ chosen > 1)
        if over.size:
            reasons.append(f"{over.size} location groups hold more than one camera "
                           f"(groups {_few(over)})")
        wrong = np.flatnonzero(self.exactly_one @ chosen != 1)
        if wrong.size:
            reasons.append(f"{wrong.size} exactly-one groups do not hold exactly one camera "
                           f"(groups {_few(wrong)})")
        covered = self.covered(mask)
        if self.sense == "min":
            if self.coverage is None:
                short = np.flatnonzero(~covered)
                if short.size:
                    reasons.append(f"{short.size} target samples are seen fewer than {self.k} "
                                   f"times (rows {_few(short)})")
            else:
                total = self.weights.sum()
                fraction = self.weights @ covered / total if total else 1.0
                if fraction < self.coverage - 1e-9:
                    reasons.append(f"covered weight fraction {fraction:.6g} is below the required "
                                   f"coverage p = {self.coverage:g}")
        if self.tracking is not None:
            broken = self.tracking.violated(covered)
            if broken.size:
                reasons.append(f"{broken.size} tracking paths miss more than their tolerance "
                               f"(paths {_few(broken)})")
        if self.connectivity is not None and not self.connectivity.is_connected(mask):
            reasons.append("the chosen cameras are not connected in the adjacency graph")
        return Feasibility(not reasons, tuple(reasons))

    # ------------------------------------------------------------------ helpers for heuristics

    def addable(self, placement: Placement) -> np.ndarray:
        """(N,) boolean: candidates that can be added to the placement without breaking a
        packing constraint (cameras, budget, location groups, exactly-one groups, forced out) —
        and, with connectivity, adjacent to a chosen camera when one is chosen."""
        mask = self.mask(placement)
        chosen = mask.astype(np.float64)
        allowed = ~mask
        allowed[self.forced_out] = False
        if self.cameras is not None and mask.sum() >= self.cameras:
            allowed[:] = False
        if self.budget is not None:
            allowed &= self.costs <= self.budget - self.costs @ chosen + BUDGET_TOLERANCE
        for matrix in (self.groups, self.exactly_one):
            if matrix.shape[0]:
                full = (matrix @ chosen >= 1).astype(np.float64)
                allowed &= matrix.T @ full == 0
        if self.connectivity is not None and mask.any():
            allowed &= self.connectivity.adjacency @ chosen > 0
        return allowed

    def gains(self, placement: Placement) -> np.ndarray:
        """(N,) improvement from adding each candidate alone to the placement (0 if chosen).

        FIX: the exact objective change — the weight of the samples that reach k views, − σ,
        plus the localization change. MIN: `deficit_gains` with ρ' = 1 when every sample must be
        seen (coverage None) and ρ' = ρ otherwise: the set-multicover greedy score, to be
        divided by cost.
        """
        mask = self.mask(placement)
        if self.sense == "min":
            return self.deficit_gains(mask, None if self.coverage is None else self.weights)
        gain = self._view_gains(mask, self.weights, complete_only=True) - self.penalty
        if self.localization is not None:
            gain = gain + self.localization.weight * self.localization.gains(mask)
        gain[mask] = 0.0
        return gain

    def deficit_gains(self, placement: Placement,
                      row_values: npt.ArrayLike | None = None) -> np.ndarray:
        """(N,) Σ_j r_j min(a_ji, k − count_j)⁺: how much adding each candidate reduces the
        (row-valued) shortfall of views. ``row_values`` r: (M,), default 1. With stereo the
        views are the stereo pairs the candidate completes with chosen cameras."""
        mask = self.mask(placement)
        values = np.ones(self.n_targets) if row_values is None else np.asarray(row_values, float)
        gain = self._view_gains(mask, values, complete_only=False)
        gain[mask] = 0.0
        return gain

    def _view_gains(self, mask: np.ndarray, row_values: np.ndarray,
                    complete_only: bool) -> np.ndarray:
        """Σ over short samples of r_j · (1 if the new views reach k, when complete_only;
        else min(new views, deficit)), for every candidate; vectorized over non-zeros."""
        deficit = np.maximum(self.k - self.coverage_counts(mask), 0.0)
        deficit[deficit < COVERAGE_TOLERANCE] = 0.0
        short = np.flatnonzero((deficit > 0) & (row_values != 0))
        if self.stereo is None:
            new_views = self.matrix[short].tocoo()
        else:
            pairs, pair_matrix = self.stereo_pairs
            first, second = pairs[:, 0], pairs[:, 1]
            # Adding i completes every pair whose other end is already chosen.
            completes = np.where(mask[first] & ~mask[second], second,
                                 np.where(mask[second] & ~mask[first], first, -1))
            useful = np.flatnonzero(completes >= 0)
            to_candidate = sp.csr_matrix(
                (np.ones(useful.size), (np.arange(useful.size), completes[useful])),
                shape=(useful.size, self.n_candidates))
            new_views = (pair_matrix[short][:, useful] @ to_candidate).tocoo()
        rows = short[new_views.row]
        if complete_only:
            value = np.where(new_views.data >= deficit[rows] - COVERAGE_TOLERANCE,
                             row_values[rows], 0.0)
        else:
            value = row_values[rows] * np.minimum(new_views.data, deficit[rows])
        return np.bincount(new_views.col, weights=value, minlength=self.n_candidates)

    # ------------------------------------------------------------------ reachability

    def max_coverage(self) -> np.ndarray:
        """(M,) an upper bound on how often each sample can be seen by any feasible placement.

        Each location or exactly-one group contributes at most its best entry in the row
        (a candidate in several groups counts in the first); forced-out candidates count zero.
        With stereo, the number of allowed pairs seeing the sample.
        """
        if self.stereo is not None:
            return np.asarray(self.stereo_pairs[1].sum(axis=1)).ravel()
        allowed = np.ones(self.n_candidates, bool)
        allowed[self.forced_out] = False
        if not (self.groups.shape[0] or self.exactly_one.shape[0]):
            return self.matrix @ allowed.astype(np.float64)
        membership = sp.vstack([self.groups, self.exactly_one]).tocsc()
        label = np.full(self.n_candidates, -1, np.int64)
        if membership.shape[0]:
            has_group = np.diff(membership.indptr) > 0
            first_group = membership.indices[membership.indptr[:-1][has_group]]
            label[has_group] = first_group
        if not self.features & {"fractional"}:
            # 0/1 entries: a group's best entry is min(1, its row sum) — two sparse products.
            grouped = (label >= 0) & allowed
            assignment = sp.csr_matrix(
                (np.ones(int(grouped.sum())), (np.flatnonzero(grouped), label[grouped])),
                shape=(self.n_candidates, membership.shape[0]))
            per_group = (self.matrix @ assignment).tocsr()
            np.minimum(per_group.data, 1.0, out=per_group.data)
            alone = ((label < 0) & allowed).astype(np.float64)
            return np.asarray(per_group.sum(axis=1)).ravel() + self.matrix @ alone
        # Ungrouped candidates get a label of their own.
        alone = label < 0
        label[alone] = membership.shape[0] + np.flatnonzero(alone)
        coo = self.matrix[:, allowed].tocoo()
        columns = np.flatnonzero(allowed)[coo.col]
        n_labels = membership.shape[0] + self.n_candidates
        keys = coo.row.astype(np.int64) * n_labels + label[columns]
        order = np.argsort(keys, kind="stable")
        keys, values = keys[order], coo.data[order]
        starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]]) if keys.size else keys
        best = np.maximum.reduceat(values, starts) if keys.size else values
        return np.bincount(keys[starts] // n_labels, weights=best, minlength=self.n_targets)

    def unreachable(self) -> np.ndarray:
        """Rows that no feasible placement can see k times (sorted indices)."""
        return np.flatnonzero(self.max_coverage() < self.k - COVERAGE_TOLERANCE)

    def check_reachable(self) -> None:
        """Raise `UnreachableSamplesError` when a MIN problem asks the impossible.

        Every sample must be reachable (coverage None), or the reachable weight must reach
        p Σ ρ. The message names the samples and `Problem.drop_unreachable`.
        """
        if self.sense != "min":
            return
        rows = self.unreachable()
        if not rows.size:
            return
        where = ""
        positions = None if self.target_positions is None else self.target_positions[rows]
        if positions is not None:
            shown = "; ".join(f"({x:.2f}, {y:.2f}, {z:.2f})" for x, y, z in positions[:5])
            where = f" at {shown}{' …' if rows.size > 5 else ''}"
        if self.coverage is None:
            message = (f"MIN problem is infeasible: {rows.size} of {self.n_targets} target samples "
                       f"cannot be seen {self.k} times by any choice of candidates (sample ids "
                       f"{_few(self.target_ids[rows])}{where}). Call problem.drop_unreachable() to "
                       f"drop them explicitly, or add candidates that see them.")
        else:
            total = self.weights.sum()
            reachable = (total - self.weights[rows].sum()) / total if total else 1.0
            if reachable >= self.coverage - 1e-9:
                return
            message = (f"MIN problem is infeasible: even all candidates cover at most "
                       f"{reachable:.4%} of the sample weight, below p = {self.coverage:.4%}; "
                       f"{rows.size} samples are unreachable (sample ids "
                       f"{_few(self.target_ids[rows])}{where}). Call problem.drop_unreachable() "
                       f"to drop them explicitly.")
        raise UnreachableSamplesError(message, rows, self.target_ids[rows], positions)

    def drop_unreachable(self) -> Problem:
        """A new problem without the samples no placement can see k times (see `unreachable`)."""
        rows = self.unreachable()
        keep = np.setdiff1d(np.arange(self.n_targets), rows)
        return self.select_targets(keep)

    def select_targets(self, rows: npt.ArrayLike) -> Problem:
        """A new problem over a subset of the target rows (indices into this problem)."""
        rows = np.asarray(rows, dtype=np.int64)
        return self.replace(
            matrix=self.matrix[rows],
            weights=self.weights[rows],
            tracking=None if self.tracking is None else self.tracking.select_rows(rows),
            target_positions=None if self.target_positions is None else self.target_positions[rows],
            target_ids=self.target_ids[rows],
        )

    # ------------------------------------------------------------------ collapsing

    def collapsed(self) -> tuple[Problem, np.ndarray]:
        """Merge identical target rows into one row carrying the summed weight.

        Returns (reduced problem, inverse) with inverse (M,) the reduced row of every original
        row. Exact: identical rows are seen by the same placements, so every objective, bound
        and constraint is unchanged (tracking paths count the merged samples). Identical rows
        are found by hashing every row with two random projections, then verified exactly.
        """
        key = self.counting_matrix
        representatives, inverse = _identical_rows(key)
        if representatives.size == self.n_targets:
            return self, np.arange(self.n_targets)
        weights = np.bincount(inverse, weights=self.weights, minlength=representatives.size)
        reduced = self.replace(
            matrix=self.matrix[representatives],
            weights=weights,
            tracking=None if self.tracking is None
            else self.tracking.merge_rows(inverse, representatives.size),
            target_positions=None if self.target_positions is None
            else self.target_positions[representatives],
            target_ids=self.target_ids[representatives],
        )
        if self.stereo is not None:
            # Pair coverage depends on each row alone, so the reduced rows are a row subset.
            pairs, pair_matrix = self.stereo_pairs
            reduced.__dict__["stereo_pairs"] = (pairs, pair_matrix[representatives])
        return reduced, inverse


def _identical_rows(matrix: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray]:
    """(first row of every distinct row, sorted; inverse (M,) into that list)."""
    n_rows, n_columns = matrix.shape
    if n_rows == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    # Two random projections + the row length identify a row; canonical CSR (sorted indices)
    # makes the floating-point sums of equal rows bitwise equal.
    rng = np.random.default_rng(20080917)
    projections = rng.random((n_columns, 2)) + 0.5
    signature = np.column_stack([np.diff(matrix.indptr), matrix @ projections])
    _, first, inverse = np.unique(signature, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    representatives, inverse = first[order], rank[inverse]
    if (matrix != matrix[representatives[inverse]]).nnz:
        # A hash collision (never seen in practice): fall back to exact row bytes.
        keys = [matrix.indices[a:b].tobytes() + matrix.data[a:b].tobytes()
                for a, b in zip(matrix.indptr[:-1], matrix.indptr[1:], strict=True)]
        seen: dict[bytes, int] = {}
        inverse = np.array([seen.setdefault(key, len(seen)) for key in keys])
        representatives = np.unique(inverse, return_index=True)[1]
    return representatives.astype(np.int64), inverse.astype(np.int64)


def _few(indices: np.ndarray, limit: int = 8) -> str:
    shown = ", ".join(str(int(i)) for i in indices[:limit])
    return shown + (f", … ({len(indices)} in all)" if len(indices) > limit else "")
