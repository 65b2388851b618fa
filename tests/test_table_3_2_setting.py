"""Table 3.2's setting as camplan reconstructs it: room10_wide (120° cameras — a fit to the
dissertation's numbers, see results/fov_reading.md) on Algorithm 1's third target grid in the
cell-centre reading (20 positions; the dissertation states no count)."""

from __future__ import annotations

from pathlib import Path

import pytest

import camplan
from camplan.evaluation import refinement_grid
from camplan.problems import Problem
from camplan.solvers import solve
from camplan.targets import samples_at
from camplan.visibility import visibility_matrix

ROOT = Path(__file__).resolve().parents[1]
#: Table 3.2, lp_solve's "visible targets" (fraction seen by two or more cameras).
DISSERTATION = {11: 0.99, 10: 0.98, 9: 0.97, 8: 0.96}


@pytest.fixture(scope="module")
def fig_3_6c_problem() -> Problem:
    study = camplan.load_study(ROOT / "environments" / "room10_wide.yaml")
    targets = samples_at(study.spec.targets, refinement_grid(study, 3, layout="cells"))
    matrix = visibility_matrix(study.environment, study.candidates, targets, progress=False)
    return study.problem(matrix)


def test_the_cell_centre_grid_has_20_positions(fig_3_6c_problem):
    # 20 free positions × 8 orientations: a property of this reading, not a number the
    # dissertation gives
    assert fig_3_6c_problem.n_targets == 20 * 8
    assert fig_3_6c_problem.n_candidates == 40 * 8


@pytest.mark.parametrize("m", sorted(DISSERTATION))
def test_bip_proves_the_optimum_and_matches_the_dissertation(fig_3_6c_problem, m):
    problem = fig_3_6c_problem.replace(cameras=m)
    result = solve(problem, "bip", time_limit=120)
    assert result.status == "optimal"
    assert result.objective == problem.objective(result.selected)
    fraction = result.objective / problem.weights.sum()
    # camplan's optimum is at least the dissertation's (ours may be better: HiGHS proves it)
    assert fraction >= DISSERTATION[m] - 0.005
    # the LP bound is at (or within one sample of) the optimum, hence a proof at the root
    assert solve(problem, "lp").bound <= result.objective + 1
