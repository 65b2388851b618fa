"""The random-walk traffic prior (camplan.targets.traffic)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import camplan
from camplan.study import Study, parse_study
from camplan.targets import random_walk_prior

ROOT = Path(__file__).resolve().parents[1]
HALLWAY = ROOT / "environments" / "hallway.yaml"


@pytest.fixture(scope="module")
def hallway():
    return camplan.load_study(HALLWAY)


@pytest.mark.parametrize("destination", ["other", "nearest"])
def test_stationary_distribution_is_a_fixed_point_that_sums_to_one(hallway, destination):
    prior = random_walk_prior(hallway.environment, hallway.targets, 1.0,
                              destination=destination)
    assert prior.probability.sum() == pytest.approx(1.0)
    assert np.all(prior.probability >= 0)
    assert prior.residual < 1e-12
    assert prior.probability.shape == (hallway.targets.n_positions, 8)


def test_direct_and_power_iteration_agree(hallway):
    direct = random_walk_prior(hallway.environment, hallway.targets, 1.0)
    power = random_walk_prior(hallway.environment, hallway.targets, 1.0, method="power",
                              tolerance=1e-13)
    assert power.iterations > 10
    np.testing.assert_allclose(power.probability, direct.probability, atol=1e-9)
    with pytest.raises(RuntimeError, match="did not converge"):
        random_walk_prior(hallway.environment, hallway.targets, 1.0, method="power",
                          max_iterations=3)


def test_through_traffic_concentrates_in_the_corridor(hallway):
    prior = hallway.prior
    per_position = prior.probability.sum(axis=1)
    corridor = prior.positions[:, 1] > 6
    assert per_position[corridor].sum() > 0.9
    # the straight line between the doors (y = 7.5) carries more than the rows beside it
    middle_row = np.isclose(prior.positions[:, 1], 7.5)
    side_rows = corridor & ~middle_row
    assert per_position[middle_row].mean() > 3 * per_position[side_rows].mean()
    # walkers on the middle row mostly face along the corridor (east or west)
    east_west = np.isin(np.round(np.degrees(prior.thetas)), [0, 180])
    assert prior.probability[middle_row][:, east_west].sum() > 0.6 * per_position[
        middle_row].sum()


def test_nearest_destination_piles_up_at_the_exits(hallway):
    prior = random_walk_prior(hallway.environment, hallway.targets, 1.0, destination="nearest")
    assert prior.probability.sum(axis=1)[prior.exit_points].sum() > 0.95


def test_study_weights_follow_the_prior(hallway):
    weight = hallway.targets.weight
    assert weight.sum() == pytest.approx(len(weight))
    state = hallway.prior.probability.ravel()
    per_sample = state[hallway.targets.position_index * 8
                       + np.round(hallway.targets.theta / (np.pi / 4)).astype(int) % 8]
    np.testing.assert_allclose(weight / weight.sum(), per_sample / per_sample.sum())


def test_samples_come_from_the_cells_of_likely_states(hallway):
    xy, theta = hallway.prior.sample(np.random.default_rng(0), 50_000)
    assert xy.shape == (50_000, 2) and theta.shape == (50_000,)
    assert np.mean(xy[:, 1] > 6) > 0.9
    assert np.all((theta >= 0) & (theta < 2 * np.pi))


def test_no_opening_and_wrong_sampling_are_clear_errors(hallway):
    document = yaml.safe_load(HALLWAY.read_text())
    del document["environment"]["openings"]
    with pytest.raises(camplan.StudyError, match=r"targets\.traffic: .*opening"):
        Study.from_spec(parse_study(yaml.safe_dump(document), "h.yaml"))
    document = yaml.safe_load(HALLWAY.read_text())
    document["targets"]["sampling"] = {"method": "random", "count": 50}
    with pytest.raises(camplan.StudyError, match="targets: a traffic prior needs grid"):
        parse_study(yaml.safe_dump(document), "h.yaml")
