"""stochastic-greedy and randgreedi on a city district: close to lazy greedy's objective,
stochastic greedy with fewer gain evaluations; the surrogate they are guaranteed on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import camplan
from camplan.solvers import solve
from camplan.solvers.randgreedi import surrogate_value
from camplan.solvers.stochastic_greedy import sample_size

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def problem():
    study = camplan.load_study(ROOT / "environments" / "city" / "city_2.yaml")
    return study.problem(study.visibility(progress=False))


def test_stochastic_greedy_is_close_to_lazy_greedy_with_fewer_evaluations(problem):
    lazy = solve(problem, "greedy")
    plain = solve(problem, "greedy", lazy=False)
    stochastic = solve(problem, "stochastic-greedy", seed=0, epsilon=0.05)
    assert stochastic.status == "feasible" and problem.is_feasible(stochastic.chosen)
    assert stochastic.objective >= 0.95 * lazy.objective
    assert stochastic.info["evaluations"] < plain.info["evaluations"] / 5
    assert stochastic.info["sample_size"] == sample_size(problem.n_candidates, 40, 0.05)


def test_randgreedi_is_close_to_greedy_and_reproducible(problem):
    lazy = solve(problem, "greedy")
    first = solve(problem, "randgreedi", seed=3, parts=4)
    again = solve(problem, "randgreedi", seed=3, parts=4)
    np.testing.assert_array_equal(first.chosen, again.chosen)
    assert problem.is_feasible(first.chosen)
    assert first.objective >= 0.9 * lazy.objective
    assert len(first.info["part_values"]) == 4
    best = max(first.info["part_values"] + [first.info["union_value"]])
    assert surrogate_value(problem, first.chosen) == best


def test_the_surrogate_is_the_objective_for_k_1(problem):
    chosen = solve(problem, "greedy").chosen
    assert problem.k == 1
    assert surrogate_value(problem, chosen) == pytest.approx(problem.objective(chosen))


@pytest.mark.parametrize("epsilon", [0, 1, -0.5, 2])
def test_epsilon_must_lie_in_the_open_unit_interval(problem, epsilon):
    with pytest.raises(ValueError, match="epsilon"):
        solve(problem, "stochastic-greedy", epsilon=epsilon)
