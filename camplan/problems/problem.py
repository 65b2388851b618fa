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

This module holds the problem, its validation and its evaluation (objective, feasibility);
reachability is `reachability`, exact row and candidate reductions `reductions`. None imports
the geometry half of camplan: a study's requirement becomes a problem in `camplan.study`.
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

from camplan.problems._checks import (
    Feasibility,
    UnreachableSamplesError,
    as_csr,
    few,
    group_matrix,
    index_array,
    nonnegative_vector,
    optional_array,
    readonly,
)
from camplan.problems.columns import ColumnSource
from camplan.problems.families import Connectivity, Localization, Stereo, Tracking

__all__ = ["Feasibility", "Problem", "UnreachableSamplesError"]

#: A sample is "seen k times" when its coverage count reaches k − COVERAGE_TOLERANCE; the slack
#: absorbs floating-point sums of fractional (partial-coverage) entries and MIP tolerances.
COVERAGE_TOLERANCE = 1e-6

#: A placement keeps the budget when its cost sum is at most budget + BUDGET_TOLERANCE (the
#: one budget slack; the search kernels use half of it, `camplan.solvers._packing`).
BUDGET_TOLERANCE = 1e-9

SENSES = {"min": "min", "min_cam": "min", "fix": "fix", "fix_cam": "fix"}

Placement = Any  # candidate indices, an (N,) boolean mask, or anything with a `.chosen` array


@dataclass(frozen=True, eq=False, repr=False)
class Problem:
    """A camera placement problem over a sparse coverage matrix. Immutable; see module docs.

    Fields are normalized on construction (``dataclasses.replace`` and `Problem.replace`
    re-validate), so after ``__init__``:

    - ``matrix``: (M, N) CSR float64 with entries in [0, 1] (targets × candidates), or a
      `camplan.problems.columns.ColumnSource` read block by block (``out_of_core``);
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
        if isinstance(self.matrix, ColumnSource):  # out of core: entries in (0, 1] by contract
            self._post_init_fields(put, self.matrix)
            if self.stereo is not None or self.tracking is not None:
                raise ValueError("stereo pairs and tracking need the matrix in memory")
            return
        matrix = as_csr(self.matrix)
        if matrix.nnz and not np.all(np.isfinite(matrix.data)):
            raise ValueError("coverage matrix must be finite")
        if matrix.nnz and (matrix.data.min() < 0 or matrix.data.max() > 1 + 1e-12):
            raise ValueError(
                "coverage matrix entries must lie in [0, 1] (1 = visible, fractional = partial "
                "coverage); convert pixel densities with camplan.problems.partial_coverage() or "
                "build it with Study.problem() (camplan.study.problem_from_visibility)"
            )
        np.minimum(matrix.data, 1.0, out=matrix.data)
        for array in (matrix.data, matrix.indices, matrix.indptr):
            array.flags.writeable = False
        self._post_init_fields(put, matrix)

    def _post_init_fields(self, put: Any, matrix: Any) -> None:
        """Every field but the matrix's entries, checked and normalized."""
        put("matrix", matrix)
        n_targets, n_candidates = matrix.shape

        sense = SENSES.get(str(self.sense).lower())
        if sense is None:
            raise ValueError(f"sense must be 'min' or 'fix', got {self.sense!r}")
        put("sense", sense)
        if isinstance(self.k, bool) or not isinstance(self.k, int | np.integer) or self.k < 1:
            raise ValueError(f"k (the number of cameras each sample must be seen by) must be an "
                             f"integer >= 1, got {self.k!r}")
        put("k", int(self.k))

        put("weights", nonnegative_vector(self.weights, n_targets, "weights",
                                          "target sample"))
        put("costs", nonnegative_vector(self.costs, n_candidates, "costs", "candidate"))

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

        put("groups", group_matrix(self.groups, n_candidates, "groups", drop_singletons=True))
        put("exactly_one", group_matrix(self.exactly_one, n_candidates, "exactly_one",
                                         drop_singletons=False))
        forced_in = index_array(self.forced_in, n_candidates, "forced_in")
        forced_out = index_array(self.forced_out, n_candidates, "forced_out")
        put("forced_in", forced_in)
        put("forced_out", forced_out)

        put("target_positions",
            optional_array(self.target_positions, (n_targets, 3), "target_positions"))
        put("candidate_positions",
            optional_array(self.candidate_positions, (n_candidates, 3), "candidate_positions"))
        put("candidate_yaws",
            optional_array(self.candidate_yaws, (n_candidates,), "candidate_yaws"))
        target_ids = (np.arange(n_targets) if self.target_ids is None
                      else np.array(self.target_ids, dtype=np.int64))
        if target_ids.shape != (n_targets,):
            raise ValueError(f"target_ids must have shape ({n_targets},)")
        put("target_ids", readonly(target_ids))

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
    def out_of_core(self) -> bool:
        """Whether ``matrix`` is a `ColumnSource` read block by block (never in memory)."""
        return isinstance(self.matrix, ColumnSource)

    @property
    def features(self) -> frozenset[str]:
        """The features this problem uses: a subset of `Problem.FEATURES`, plus
        ``out_of_core`` (a `ColumnSource` matrix), which only solvers listing it take."""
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
            "fractional": self.matrix.fractional if self.out_of_core
            else bool(self.matrix.nnz and np.any(self.matrix.data < 1)),
            "out_of_core": self.out_of_core,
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
            self.candidate_positions, self.candidate_yaws, sp.csr_matrix(exclusive), self.matrix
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
            reasons.append(f"forced-in candidates {few(missing)} are not chosen")
        present = np.intersect1d(self.forced_out, np.flatnonzero(mask))
        if present.size:
            reasons.append(f"forced-out candidates {few(present)} are chosen")
        if self.cameras is not None and mask.sum() > self.cameras:
            reasons.append(f"{int(mask.sum())} cameras chosen, at most {self.cameras} allowed")
        if self.budget is not None and self.costs @ chosen > self.budget + BUDGET_TOLERANCE:
            reasons.append(f"total cost {self.costs @ chosen:g} exceeds the budget {self.budget:g}")
        over = np.flatnonzero(self.groups @ chosen > 1)
        if over.size:
            reasons.append(f"{over.size} location groups hold more than one camera "
                           f"(groups {few(over)})")
        wrong = np.flatnonzero(self.exactly_one @ chosen != 1)
        if wrong.size:
            reasons.append(f"{wrong.size} exactly-one groups do not hold exactly one camera "
                           f"(groups {few(wrong)})")
        covered = self.covered(mask)
        if self.sense == "min":
            if self.coverage is None:
                short = np.flatnonzero(~covered)
                if short.size:
                    reasons.append(f"{short.size} target samples are seen fewer than {self.k} "
                                   f"times (rows {few(short)})")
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
                               f"(paths {few(broken)})")
        if self.connectivity is not None and not self.connectivity.is_connected(mask):
            reasons.append("the chosen cameras are not connected in the adjacency graph")
        return Feasibility(not reasons, tuple(reasons))

    # ------------------------------------------------------------------ reachability

    def max_coverage(self) -> np.ndarray:
        """(M,) an upper bound on how often each sample can be seen (`reachability`), read
        only: computed once (out of core a pass over the blocks; every solve checks it)."""
        return self._max_coverage

    @functools.cached_property
    def _max_coverage(self) -> np.ndarray:
        from camplan.problems.reachability import max_coverage

        return readonly(np.array(max_coverage(self), dtype=np.float64))

    def unreachable(self) -> np.ndarray:
        """Rows that no feasible placement can see k times (sorted indices)."""
        return np.flatnonzero(self.max_coverage() < self.k - COVERAGE_TOLERANCE)

    def check_reachable(self) -> None:
        """Raise `UnreachableSamplesError` when a MIN problem asks the impossible
        (`reachability.check_reachable`)."""
        from camplan.problems.reachability import check_reachable

        check_reachable(self)

    def drop_unreachable(self) -> Problem:
        """A new problem without the samples no placement can see k times (see `unreachable`)."""
        rows = self.unreachable()
        keep = np.setdiff1d(np.arange(self.n_targets), rows)
        return self.select_targets(keep)

    def select_targets(self, rows: npt.ArrayLike) -> Problem:
        """A new problem over a subset of the target rows (indices into this problem)."""
        rows = np.asarray(rows, dtype=np.int64)
        return self.replace(
            matrix=self.matrix.select_rows(rows) if self.out_of_core else self.matrix[rows],
            weights=self.weights[rows],
            tracking=None if self.tracking is None else self.tracking.select_rows(rows),
            target_positions=None if self.target_positions is None else self.target_positions[rows],
            target_ids=self.target_ids[rows],
        )

    def collapsed(self) -> tuple[Problem, np.ndarray]:
        """Identical target rows merged (exact; `reductions.collapse_rows`): (reduced problem,
        inverse (M,) the reduced row of every original row)."""
        from camplan.problems.reductions import collapse_rows

        return collapse_rows(self)
