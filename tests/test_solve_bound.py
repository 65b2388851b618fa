"""camplan.solve(..., bound=) and camplan.bound: a heuristic's answer carries a proven gap."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import camplan


def _problem(seed: int = 3) -> camplan.Problem:
    rng = np.random.default_rng(seed)
    matrix = sp.csr_matrix((rng.random((40, 14)) < 0.25).astype(float))
    return camplan.Problem.from_coverage(matrix, sense="fix", k=2, cameras=3)


@pytest.mark.parametrize("method", ["lp", "sdp"])
def test_solve_with_a_bound_attaches_a_valid_tighter_bound(method):
    problem = _problem()
    optimum = camplan.solve(problem, "bip").objective
    plain = camplan.solve(problem, "greedy")
    bounded = camplan.solve(problem, "greedy", bound=method)
    assert bounded.chosen.tolist() == plain.chosen.tolist()
    assert bounded.bound is not None and bounded.bound >= optimum - 1e-6
    assert bounded.bound <= camplan.bound(problem, "lp") + 1e-6  # sdp also tries the LP
    assert bounded.gap == pytest.approx(abs(bounded.bound - bounded.objective)
                                        / abs(bounded.objective))


def test_unknown_bound_method_is_a_clear_error():
    with pytest.raises(ValueError, match="bound must be one of lp, sdp"):
        camplan.solve(_problem(), "greedy", bound="qp")
