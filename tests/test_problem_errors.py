"""Bad parameters give a clear error naming the parameter and the value, whichever way the
problem is built (from a matrix, by `Problem.replace`, from a study) or solved (`camplan.solve`,
`camplan.solvers.solve`, `get_solver`). Complements test_problems.py and the conformance tests
(which check the same through the `Problem` constructor with one spelling each)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import camplan
from camplan import solvers
from camplan.problems import Problem

MATRIX = sp.csr_matrix(np.array([[1, 1, 0], [0, 1, 1], [1, 0, 1], [1, 1, 1]], float))


@pytest.mark.parametrize("sense", ["fix", "min"])
@pytest.mark.parametrize("k", [0, -1, 2.0, "2", None])
def test_k_must_be_an_integer_of_at_least_one(sense, k):
    with pytest.raises(ValueError, match=rf"k .*integer >= 1, got {k!r}".replace("(", r"\(")):
        Problem.from_coverage(MATRIX, sense, k=k)
    with pytest.raises(ValueError, match="k "):
        Problem.from_coverage(MATRIX, sense).replace(k=k)


@pytest.mark.parametrize("cameras", [-1, -5, 1.5, True])
def test_cameras_must_be_a_non_negative_integer(cameras):
    with pytest.raises(ValueError, match=rf"cameras \(m\) must be an integer >= 0, got "
                                         rf"{cameras!r}"):
        Problem.from_coverage(MATRIX, "fix", cameras=cameras)
    with pytest.raises(ValueError, match=r"cameras \(m\)"):
        Problem.from_coverage(MATRIX, "fix", cameras=2).replace(cameras=cameras)


def test_zero_cameras_is_allowed_and_covers_nothing():
    problem = Problem.from_coverage(MATRIX, "fix", cameras=0)
    result = solvers.solve(problem, "bip")
    assert result.objective == 0.0 and result.chosen.size == 0


@pytest.mark.parametrize("weights", [[1, 2, 3], [1, 2, 3, 4, 5], np.ones((4, 1)), []])
def test_weights_need_one_value_per_target(weights):
    with pytest.raises(ValueError, match=r"weights must have one value per target sample \(4\), "
                                         r"got shape"):
        Problem.from_coverage(MATRIX, "fix", cameras=1, weights=weights)
    with pytest.raises(ValueError, match="one value per target sample"):
        Problem.from_coverage(MATRIX, "fix", cameras=1).replace(weights=weights)


@pytest.mark.parametrize("weights", [[1, -1, 1, 1], [1, np.nan, 1, 1], [1, np.inf, 1, 1]])
def test_weights_must_be_finite_and_non_negative(weights):
    with pytest.raises(ValueError, match="weights must be finite and >= 0"):
        Problem.from_coverage(MATRIX, "fix", cameras=1, weights=weights)


def test_costs_need_one_value_per_candidate():
    with pytest.raises(ValueError, match=r"costs must have one value per candidate \(3\)"):
        Problem.from_coverage(MATRIX, "min", costs=[1, 2])


def test_study_overrides_are_checked_too():
    from pathlib import Path

    study = camplan.load_study(Path(__file__).resolve().parents[1] / "environments"
                               / "square.yaml")
    visibility = study.visibility()
    with pytest.raises(ValueError, match=r"cameras \(m\) must be an integer >= 0, got -2"):
        study.problem(visibility, cameras=-2)
    for k in (0, -1, 1.5):
        # k = 0 was once silently read as "not given" (k = 1), and 1.5 truncated to 1.
        with pytest.raises(ValueError, match=rf"k .*integer >= 1, got {k}"):
            study.problem(visibility, k=k)


@pytest.mark.parametrize("solve", [camplan.solve, solvers.solve])
def test_an_unknown_solver_name_lists_the_registered_ones(solve):
    problem = Problem.from_coverage(MATRIX, "fix", cameras=1)
    with pytest.raises(ValueError, match=r"unknown solver 'Bip'; registered solvers: .*bip"):
        solve(problem, solver="Bip")
    with pytest.raises(ValueError, match=r"unknown solver ''"):
        solve(problem, solver="")


def test_get_solver_and_warm_start_names_are_checked():
    with pytest.raises(ValueError, match=r"unknown solver 'simplex'; registered solvers: "):
        solvers.get_solver("simplex")
    problem = Problem.from_coverage(MATRIX, "fix", cameras=1)
    with pytest.raises(ValueError, match=r"warm_start must be a placement or the name "
                                         r"of a solver \(.*lp.*\), got 'bip'"):
        solvers.solve(problem, "bip", warm_start="bip")  # not itself


def test_bad_solver_options_name_the_option():
    problem = Problem.from_coverage(MATRIX, "fix", cameras=1)
    with pytest.raises(TypeError, match="unexpected keyword argument 'cameras'"):
        solvers.solve(problem, "bip", cameras=3)
    with pytest.raises(ValueError, match="time_limit must be None or a finite number >= 0"):
        camplan.solve(problem, time_limit=float("nan"))
