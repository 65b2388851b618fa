"""Combinatorial Benders cuts for weighted coverage with k = 1 (Cordeau, Furini & Ljubić 2019).

The coverage function of a 0/1 matrix A (M × N) with row weights w ≥ 0, restricted to a block
B of rows, is

    f_B(y) = Σ_{j∈B} w_j · min(1, Σ_i a_ji y_i),        y ∈ [0, 1]^N,

concave and piecewise linear. The master problem keeps one variable θ_B ≤ f_B(y) per block;
the Benders subproblem of a point y* is solved in closed form (no LP): every row with
coverage s_j = a_j·y* ≥ 1 takes the constant piece 1, every other row the linear piece, which
gives the cut (a supporting hyperplane of f_B at y*, the optimality cut of the LP subproblem)

    θ_B ≤ Σ_{j∈B, s_j≥1} w_j + Σ_i y_i · Σ_{j∈B, s_j<1} w_j a_ji.

It is valid for every y ∈ [0, 1]^N because each row's min(1, ·) is at most either piece; at an
integer y it is tight, so θ_B = f_B(y) exactly. The blocks asked for are separated at once
with two sparse products over their rows only (no loop over rows or pairs); since the cut at
any point, evaluated at y, is ≥ f_B(y), only blocks with θ_B > f_B(y) (found by one product,
`values`) can have a violated cut, and only they need computing. `core_point` is the interior
point of the candidate polytope at which ``bip-benders`` also takes cuts (in-out separation).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from camplan.problems import Problem

__all__ = ["CoverageBlocks", "core_point"]

#: A row counts as covered when its coverage reaches 1 − COVERED (the LP's tolerance).
COVERED = 1e-9


class CoverageBlocks:
    """The rows of a coverage matrix split into contiguous blocks, and their Benders cuts.

    ``matrix``: (M, N) CSR 0/1; ``weights``: (M,) ≥ 0; ``blocks``: how many θ variables
    (at most M). Rows are ordered by the first candidate that sees them, then split into
    blocks of nearly equal total weight: candidates are numbered along the mounts, so a
    block holds rows seen from one stretch of them, and a block's cut involves only the
    candidates whose views overlap there (on the 10⁵-row hall of `benchmarks/vs_chama.py`
    75 non-zeros per cut instead of 409 in the rows' own order — a sparser master LP).
    """

    def __init__(self, matrix: sp.csr_matrix, weights: np.ndarray, blocks: int) -> None:
        self.matrix = sp.csr_matrix(matrix, dtype=np.float64)
        self.weights = np.asarray(weights, dtype=np.float64)
        n_rows = self.matrix.shape[0]
        blocks = int(max(1, min(blocks, n_rows)))
        n_candidates = self.matrix.shape[1]
        first = np.full(n_rows, n_candidates, dtype=np.int64)
        seen = np.diff(self.matrix.indptr) > 0
        first[seen] = np.minimum.reduceat(self.matrix.indices, self.matrix.indptr[:-1][seen]) \
            if self.matrix.nnz else first[seen]
        order = np.argsort(first, kind="stable")
        ordered = self.weights[order]
        cumulative = np.cumsum(ordered)
        total = cumulative[-1] if n_rows else 0.0
        if total > 0:
            label = np.minimum((cumulative - ordered) * blocks // total, blocks - 1)
        else:
            label = np.arange(n_rows) * blocks // max(n_rows, 1)
        _, label = np.unique(label.astype(np.int64), return_inverse=True)
        self.label = np.empty(n_rows, dtype=np.int64)
        self.label[order] = label.ravel()
        self.n_blocks = int(self.label.max()) + 1 if n_rows else 0
        #: (n_blocks, M) sparse block membership scaled by the weights.
        self.weighted_membership = sp.csr_matrix(
            (self.weights, (self.label, np.arange(n_rows))), shape=(self.n_blocks, n_rows))
        #: (n_blocks,) Σ w over each block: θ_B's upper bound.
        self.block_weight = np.bincount(self.label, weights=self.weights,
                                        minlength=self.n_blocks)
        #: The rows grouped by block: block b holds rows ``by_block[start[b]:start[b + 1]]``.
        self.by_block = np.argsort(self.label, kind="stable")
        self.start = np.concatenate(([0], np.cumsum(np.bincount(self.label,
                                                                minlength=self.n_blocks))))

    def coverage(self, y: np.ndarray) -> np.ndarray:
        """(M,) Σ_i a_ji y_i."""
        return self.matrix @ np.asarray(y, dtype=np.float64)

    def values(self, y: np.ndarray) -> np.ndarray:
        """(n_blocks,) f_B(y)."""
        capped = np.minimum(self.coverage(y), 1.0)
        return self.weighted_membership @ capped

    def cuts(self, y: np.ndarray, which: np.ndarray | None = None
             ) -> tuple[np.ndarray, sp.csr_matrix]:
        """The cuts at y of the blocks ``which`` (default all; K of them): (constants (K,),
        coefficients (K, N) CSR) such that θ_B ≤ constant_B + coefficient_B · y' for every
        y' ∈ [0, 1]^N, with equality at y' = y (so constant_B + coefficient_B · y = f_B(y)).
        Only the rows of those blocks are read: the cost is their non-zeros."""
        if which is None:
            which = np.arange(self.n_blocks)
        which = np.asarray(which, dtype=np.int64)
        lengths = self.start[which + 1] - self.start[which]
        rows = self.by_block[np.repeat(self.start[which] - np.cumsum(lengths) + lengths,
                                       lengths) + np.arange(lengths.sum())]
        local = np.repeat(np.arange(which.size), lengths)  # row → its place in ``which``
        part = self.matrix[rows]
        covered = part @ np.asarray(y, dtype=np.float64) >= 1.0 - COVERED
        weights = self.weights[rows]
        constants = np.bincount(local[covered], weights=weights[covered],
                                minlength=which.size)
        open_weights = sp.csr_matrix((weights * ~covered, (local, np.arange(rows.size))),
                                     shape=(which.size, rows.size))
        coefficients = (open_weights @ part).tocsr()
        coefficients.eliminate_zeros()
        return constants, coefficients


def core_point(problem: Problem) -> np.ndarray:
    """(N,) an interior point of the candidate polytope, the core point of in-out separation
    (Ben-Ameur & Neto 2007) in ``bip-benders``: every usable candidate at the same fraction,
    so that the camera limit / budget / groups hold."""
    usable = np.ones(problem.n_candidates)
    usable[problem.forced_out] = 0.0
    fraction = 0.5
    if problem.cameras is not None and usable.sum():
        fraction = min(fraction, problem.cameras / usable.sum())
    if problem.budget is not None and problem.costs @ usable > 0:
        fraction = min(fraction, problem.budget / (problem.costs @ usable))
    if problem.groups.shape[0]:
        fraction = min(fraction, 1.0 / max(float((problem.groups @ usable).max()), 1.0))
    core = fraction * usable
    core[problem.forced_in] = 1.0
    return core
