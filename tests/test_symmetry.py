"""Symmetry detection from the matrix and Schreier–Sims ordering constraints."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from solver_instances import all_masks, brute_force, random_coverage

from camplan.problems import Problem
from camplan.problems.symmetry import find_symmetries, ordering_pairs


def ring(n: int = 12, reach: int = 3, **options) -> Problem:
    """n candidates on a ring, each seeing ``reach`` consecutive samples: the dihedral group."""
    rows = np.repeat(np.arange(n), reach)
    columns = (rows + np.tile(np.arange(reach), n)) % n
    matrix = sp.csr_matrix((np.ones(rows.size), (columns, rows)), shape=(n, n))
    return Problem.from_coverage(matrix, **options)


def is_automorphism(problem: Problem, permutation: np.ndarray) -> bool:
    rows = problem.matrix[:, permutation].toarray()
    original = problem.matrix.toarray()
    key = lambda m: sorted(map(tuple, m))  # noqa: E731 - rows equal as a multiset
    return key(rows) == key(original)


def test_ring_symmetries_are_found_and_verified():
    problem = ring(sense="fix", cameras=3)
    found = find_symmetries(problem)
    assert found.levels, "the rotations of a ring must be found"
    leader, generators = found.levels[0]
    assert set(generators[:, leader]) == set(range(12)) - {leader}
    for permutation in found.generators:
        assert sorted(permutation) == list(range(12))
        assert is_automorphism(problem, permutation)


def test_ordering_constraints_keep_the_optimum():
    for k, sense, options in ((1, "fix", {"cameras": 3}), (2, "fix", {"cameras": 5}),
                              (2, "min", {})):
        problem = ring(sense=sense, k=k, **options)
        pairs = ordering_pairs(problem)
        assert pairs
        masks = all_masks(problem.n_candidates)
        allowed = np.ones(len(masks), bool)
        for a, b in pairs:
            allowed &= masks[:, a] >= masks[:, b]
        values = [problem.objective(m) for m in masks[allowed] if problem.is_feasible(m)]
        best = max(values) if sense == "fix" else min(values)
        assert best == brute_force(problem).value
        assert allowed.sum() < len(masks)  # the constraints cut placements away


def test_random_matrices_have_no_symmetry_and_weights_are_respected():
    rng = np.random.default_rng(0)
    assert not find_symmetries(Problem.from_coverage(random_coverage(rng, 60, 10, 0.3),
                                                     cameras=2)).levels
    weights = np.arange(12, dtype=float) + 1  # distinct weights break every rotation
    assert not find_symmetries(ring(sense="fix", cameras=3, weights=weights)).levels
    forced = find_symmetries(ring(sense="fix", cameras=3, forced_in=[0]))
    assert all(g[0] == 0 for g in forced.generators)  # the forced camera stays put
