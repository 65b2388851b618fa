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


def test_canonical_image_meets_the_ordering_constraints_and_keeps_the_objective():
    problem = ring(sense="fix", k=2, cameras=4)
    found = find_symmetries(problem)
    pairs = np.array(found.pairs())
    masks = all_masks(problem.n_candidates)
    moved = 0
    for mask in masks[masks.sum(axis=1) == 4]:
        image = problem.mask(found.canonical(np.flatnonzero(mask)))
        assert image.sum() == 4
        assert np.all(image[pairs[:, 0]] >= image[pairs[:, 1]])
        assert problem.objective(image) == problem.objective(mask)
        moved += not np.array_equal(image, mask)
    assert moved > 0


def test_bip_with_symmetry_rows_proves_the_optimum_from_a_violating_warm_start():
    from camplan.solvers import solve

    for k, cameras in ((1, 3), (2, 5)):
        problem = ring(sense="fix", k=k, cameras=cameras)
        leader = find_symmetries(problem).levels[0][0]
        start = [(leader + 1 + 2 * i) % 12 for i in range(cameras)]  # leaves the leader out
        assert leader not in start
        result = solve(problem, "bip", gap=0.0, symmetry=True, warm_start=start)
        assert result.status == "optimal"
        assert result.objective == brute_force(problem).value
        assert result.info["symmetry_pairs"] > 0
        assert result.info["warm_start_objective"] == problem.objective(start)
        # HiGHS took the start (mapped onto the rows' side) as its first incumbent
        first = next(value for _, value, _ in result.trace if value is not None)
        assert first == problem.objective(start)


def test_bip_benders_hands_scip_its_warm_start_mapped_onto_the_ordering_rows():
    from camplan.solvers import solve

    problem = ring(sense="fix", k=1, cameras=3)
    leader = find_symmetries(problem).levels[0][0]
    start = [(leader + 1 + 2 * i) % 12 for i in range(3)]  # leaves the leader out
    assert leader not in start and problem.objective(start) < brute_force(problem).value
    result = solve(problem, "bip-benders", gap=0.0, symmetry=True, warm_start=start)
    assert result.status == "optimal" and result.info["symmetry_pairs"] > 0
    assert result.objective == brute_force(problem).value >= problem.objective(start)
    assert result.info["warm_start_objective"] == problem.objective(start)
    # SCIP took the start (mapped onto the rows' side) as its first incumbent: stopped at its
    # first solution, it returns the start's value (the trace shows only improvements on it).
    first = solve(problem, "bip-benders", symmetry=True, warm_start=start, restricted_share=0.0,
                  scip_params={"limits/solutions": 1})
    assert first.info["native_status"] == "sollimit"
    assert first.objective == problem.objective(start)
