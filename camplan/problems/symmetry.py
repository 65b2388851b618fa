"""Candidate symmetries of a problem, found from its matrix, and constraints that break them.

A symmetry is a permutation σ of the candidates together with a permutation of the rows
(target samples, location groups, exactly-one groups) that maps the coverage and group
matrices onto themselves and keeps every weight, cost and forced-in / forced-out status: a
square room's rotations and mirror images, a regular grid's translations. Every placement and
its image have the same objective and feasibility.

Detection (vectorized; no loop over candidate × target pairs):

1. colour refinement (1-dimensional Weisfeiler–Leman) on the bipartite graph candidates ↔
   rows: colours start from the invariants (cost and forced status; row kind and weight) and
   are refined by hashing the multiset of the neighbours' colours — two sparse products per
   round, with integer hashes so that sums are exact;
2. individualization: the leader l (lowest index of the largest colour class) and, in turn,
   each other member j of its class are given a fresh colour and refined again; when both
   refinements end discrete with the same colours, matching colours defines σ with σ(l) = j;
3. verification: σ is kept only if it maps the matrices, weights, costs and forced sets onto
   themselves exactly.

Breaking (Schreier–Sims cuts, Liberti & Ostrowski 2014): with leaders l_1, l_2, … chosen level
by level (level i searches symmetries fixing l_1 … l_{i−1}), y_{l_i} ≥ y_j for every j in the
orbit of l_i under the symmetries found at levels ≥ i. Any placement has an image under
those symmetries that satisfies all these constraints, so they keep an optimal placement
(valid for every k, both senses). Found symmetries are a subgroup of all: the constraints stay
valid when some are missed; they only cut less.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from camplan.problems.problem import Problem

__all__ = ["Symmetries", "find_symmetries", "ordering_pairs"]

#: Problems with these features are left alone (their families name candidates by identity).
_UNSUPPORTED = frozenset({"connectivity", "tracking", "stereo", "localization"})


class Symmetries:
    """The symmetries found: ``levels`` — per level (leader, generators (g, N) int array)."""

    def __init__(self, n_candidates: int) -> None:
        self.n_candidates = n_candidates
        self.levels: list[tuple[int, np.ndarray]] = []

    @property
    def generators(self) -> np.ndarray:
        """(G, N) every verified candidate permutation (σ as an index array)."""
        if not self.levels:
            return np.zeros((0, self.n_candidates), np.int64)
        return np.vstack([generators for _, generators in self.levels])

    def orbits(self, from_level: int = 0) -> np.ndarray:
        """(N,) orbit label of every candidate under the generators of levels ≥ from_level."""
        generators = (np.vstack([g for _, g in self.levels[from_level:]])
                      if self.levels[from_level:] else np.zeros((0, self.n_candidates), int))
        n = self.n_candidates
        sources = np.tile(np.arange(n), generators.shape[0])
        graph = sp.csr_matrix((np.ones(sources.size), (sources, generators.ravel())),
                              shape=(n, n))
        return connected_components(graph, directed=True, connection="weak")[1]

    def pairs(self) -> list[tuple[int, int]]:
        """(leader, j): the Schreier–Sims constraints y_leader ≥ y_j of every level."""
        result = []
        for level, (leader, _) in enumerate(self.levels):
            label = self.orbits(level)
            orbit = np.flatnonzero(label == label[leader])
            result += [(leader, int(j)) for j in orbit if j != leader]
        return result

    def canonical(self, placement: np.ndarray) -> np.ndarray:
        """(K,) sorted candidate indices: an image of ``placement`` (indices) under the
        symmetries found that satisfies every `pairs` constraint — the same objective and
        feasibility, so it stays a valid start once the constraints are added. Level by
        level, a chosen member of the leader's orbit is mapped onto the leader by a product
        of that level's and later levels' generators (they fix the earlier leaders)."""
        chosen = np.asarray(placement, np.int64)
        for level, (leader, _) in enumerate(self.levels):
            label = self.orbits(level)
            members = chosen[label[chosen] == label[leader]]
            if members.size == 0 or leader in members:
                continue
            generators = np.vstack([g for _, g in self.levels[level:]])
            chosen = np.sort(_carrier(generators, int(members[0]), leader)[chosen])
        return chosen


def _carrier(generators: np.ndarray, source: int, target: int) -> np.ndarray:
    """(N,) a product h of ``generators`` (G, N) with h[source] = target (breadth-first over
    the orbit, at most one composition per orbit member); ``target`` must lie in the orbit."""
    identity = np.arange(generators.shape[1])
    reached = {source: identity}
    frontier = [source]
    while frontier and target not in reached:
        following = []
        for vertex in frontier:
            for generator in generators:
                image = int(generator[vertex])
                if image not in reached:
                    reached[image] = generator[reached[vertex]]
                    following.append(image)
        frontier = following
    return reached[target]


class _Refiner:
    """Colour refinement on the (R rows × N candidates) incidence matrix."""

    def __init__(self, problem: Problem) -> None:
        blocks = [problem.matrix, problem.groups, problem.exactly_one]
        self.incidence = sp.vstack(blocks).tocsr()
        self.transposed = self.incidence.T.tocsr()
        kinds = np.repeat(np.arange(3), [b.shape[0] for b in blocks])
        weights = np.r_[problem.weights, np.zeros(problem.groups.shape[0]
                                                  + problem.exactly_one.shape[0])]
        entries = _row_entry_signature(self.incidence)
        self.row_start = _ranks(np.column_stack([kinds, weights, entries]))
        forced = np.zeros((problem.n_candidates, 2))
        forced[problem.forced_in, 0] = 1
        forced[problem.forced_out, 1] = 1
        self.column_start = _ranks(np.column_stack([problem.costs, forced]))
        size = self.incidence.shape[0] + problem.n_candidates + 2
        rng = np.random.default_rng(20260101)
        self.hashes = rng.integers(1, 2**20, (size, 4)).astype(np.float64)
        # Exact integer hash of every candidate's column: equal ⇔ identical columns (twins).
        row_keys = rng.integers(1, 2**20, (self.incidence.shape[0], 2)).astype(np.float64)
        self.column_hash = np.column_stack([self.column_start,
                                            self.transposed @ row_keys])

    def refine(self, columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stable (column colours, row colours) from the given column colours."""
        rows = self.row_start
        count = -1
        for _ in range(64):
            row_signature = self.incidence @ self.hashes[columns, :2]
            rows = _ranks(np.column_stack([rows, row_signature]))
            column_signature = self.transposed @ self.hashes[rows, 2:]
            columns = _ranks(np.column_stack([columns, column_signature]))
            new_count = int(columns.max()) + int(rows.max()) + 2
            if new_count == count:
                break
            count = new_count
        return columns, rows


def _row_entry_signature(matrix: sp.csr_matrix) -> np.ndarray:
    """(R, 2) sum and sum of squares of every row's entries (fractional coverage values)."""
    squared = matrix.multiply(matrix)
    return np.column_stack([np.asarray(matrix.sum(axis=1)).ravel(),
                            np.asarray(squared.sum(axis=1)).ravel()])


def _ranks(keys: np.ndarray) -> np.ndarray:
    """(n,) dense rank of every row of ``keys`` (n, d) — an isomorphism-invariant colour."""
    return np.unique(keys, axis=0, return_inverse=True)[1].ravel().astype(np.int64)


def _verified(problem: Problem, refiner: _Refiner, candidate_map: np.ndarray,
              row_map: np.ndarray) -> bool:
    """Whether (σ_candidates, σ_rows) maps incidence, weights, costs and forced sets exactly."""
    incidence = refiner.incidence
    if not np.array_equal(problem.costs[candidate_map], problem.costs):
        return False
    for forced in (problem.forced_in, problem.forced_out):
        if not np.array_equal(np.sort(candidate_map[forced]), forced):
            return False
    weights = np.r_[problem.weights, np.zeros(incidence.shape[0] - problem.n_targets)]
    if not np.array_equal(weights[row_map], weights):
        return False
    image = incidence[row_map][:, candidate_map]
    return (image != incidence).nnz == 0


def find_symmetries(problem: Problem, levels: int = 3, tries: int = 64) -> Symmetries:
    """Verified candidate symmetries, level by level (see the module docstring). ``levels``:
    how many leaders; ``tries``: at most that many members of a leader's class are tested."""
    found = Symmetries(problem.n_candidates)
    if problem.features & _UNSUPPORTED or problem.n_candidates < 2:
        return found
    refiner = _Refiner(problem)
    columns, _ = refiner.refine(refiner.column_start)
    # Leaders come from candidates that can be chosen and see something: symmetries among
    # forced-out or blind candidates change nothing.
    usable = np.diff(problem.matrix.tocsc().indptr) > 0
    usable[problem.forced_out] = False
    fixed: list[int] = []
    for _ in range(levels):
        sizes = np.bincount(columns[usable], minlength=columns.max() + 1)
        if sizes.max() < 2:
            break
        big = int(np.argmax(sizes))
        members = np.flatnonzero((columns == big) & usable)
        leader = int(members[0])
        reference_columns, reference_rows, path = _leaf(refiner, columns, leader, usable)
        generators = []
        if path is not None:
            budget = [tries * 4]
            for j in members[1:tries + 1]:
                start, start_rows = _individualized(refiner, columns, int(j))
                mapped = _match_path(refiner, start, path, reference_columns, usable, budget)
                if mapped is None:
                    continue
                other_columns = mapped[0]
                other_rows = start_rows if mapped[1] is None else mapped[1]
                candidate_map = _matching(reference_columns, other_columns)
                row_map = _matching(reference_rows, other_rows)
                if candidate_map is None or row_map is None:
                    continue
                if _verified(problem, refiner, candidate_map, row_map):
                    generators.append(candidate_map)
        if generators:
            found.levels.append((leader, np.array(generators, np.int64)))
        fixed.append(leader)
        columns = _individualized(refiner, columns, leader)[0]
        if _discrete(refiner, columns, twins=False):
            break
    return found


def _leaf(refiner: _Refiner, columns: np.ndarray, leader: int, usable: np.ndarray,
          depth: int = 4):
    """Individualize the leader, then the first usable candidate of the smallest
    non-singleton class, until discrete: (columns, rows, the colour every individualized
    vertex had just before — after the leader's), or None for the last when not discrete
    within ``depth`` steps."""
    colours, rows = _individualized(refiner, columns, leader)
    path_colours: list[int] = []
    while not _discrete(refiner, colours):
        if len(path_colours) + 1 >= depth:
            return colours, rows, None
        sizes = np.bincount(colours[usable], minlength=colours.max() + 1)
        sizes[sizes < 2] = colours.size + 1
        if sizes.min() > colours.size:
            return colours, rows, None
        colour = int(np.argmin(sizes))
        vertex = int(np.flatnonzero((colours == colour) & usable)[0])
        path_colours.append(colour)
        colours, rows = _individualized(refiner, colours, vertex)
    return colours, rows, path_colours


def _match_path(refiner: _Refiner, colours: np.ndarray, path_colours: list[int],
                reference: np.ndarray, usable: np.ndarray, budget: list[int]):
    """From ``colours`` (the image of the leader already individualized), individualize for
    every step some candidate of the colour the reference path took (refinement is
    canonical, so colour ids correspond), searching the choices within ``budget``
    refinements, until discrete with the reference's colours: (columns, rows) or None."""
    if not path_colours:
        if _discrete(refiner, colours) and np.array_equal(np.sort(colours), np.sort(reference)):
            return colours, None
        return None
    for choice in np.flatnonzero((colours == path_colours[0]) & usable):
        budget[0] -= 1
        if budget[0] < 0:
            return None
        refined, rows = _individualized(refiner, colours, int(choice))
        found = _match_path(refiner, refined, path_colours[1:], reference, usable, budget)
        if found is not None:
            return found[0], rows if found[1] is None else found[1]
    return None


def _individualized(refiner: _Refiner, columns: np.ndarray, vertex: int):
    colours = columns.copy()
    colours[vertex] = columns.max() + 1
    return refiner.refine(colours)


def _discrete(refiner: _Refiner, columns: np.ndarray, twins: bool = True) -> bool:
    """Every colour class of candidates holds one candidate — or, with ``twins``, only
    candidates with identical columns (interchangeable copies, e.g. blind ones, paired in
    index order and checked by `_verified`, as rows of one colour are)."""
    classes = np.unique(columns).size
    if not twins:
        return classes == columns.size
    return np.unique(np.column_stack([columns, refiner.column_hash]), axis=0).shape[0] == classes


def _matching(reference: np.ndarray, other: np.ndarray) -> np.ndarray | None:
    """σ with other[σ[v]] = reference[v] (vertices of one colour paired in index order), or
    None when the colour counts differ."""
    first, second = np.argsort(reference, kind="stable"), np.argsort(other, kind="stable")
    if not np.array_equal(reference[first], other[second]):
        return None
    mapping = np.empty(reference.size, np.int64)
    mapping[first] = second
    return mapping


def ordering_pairs(problem: Problem, levels: int = 3) -> list[tuple[int, int]]:
    """Symmetry-breaking constraints y_a ≥ y_b as (a, b) pairs (`find_symmetries`)."""
    return find_symmetries(problem, levels).pairs()
