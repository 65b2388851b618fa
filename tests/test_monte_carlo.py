"""Monte-Carlo η in the continuous space (camplan.evaluation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import camplan
from camplan.evaluation import FinitePrior, HeightModel, monte_carlo, wilson_interval
from camplan.targets import OcclusionSpec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def room10():
    return camplan.load_study(ROOT / "environments" / "room10.yaml")


@pytest.fixture(scope="module")
def room10_matrix(room10):
    return room10.visibility()


def _placement(n_candidates: int, m: int, seed: int) -> np.ndarray:
    return np.sort(np.random.default_rng(seed).choice(n_candidates, m, replace=False))


@pytest.mark.parametrize("k", [1, 2])
def test_converges_to_the_discrete_fraction_on_a_finite_target_set(room10, room10_matrix, k):
    chosen = _placement(len(room10.candidates), 8, seed=k)
    exact = float(np.mean(room10_matrix.times_seen(chosen) >= k))
    estimate = monte_carlo(room10, chosen, samples=40_000, seed=11, k=k,
                           prior=FinitePrior.of_targets(room10.targets))
    low, high = estimate.ci
    assert low <= exact <= high
    assert abs(estimate.eta - exact) < 0.015
    assert 0 < exact < 1


def test_weighted_finite_prior_matches_the_weighted_fraction(room10, room10_matrix):
    chosen = _placement(len(room10.candidates), 6, seed=5)
    weight = np.random.default_rng(0).random(len(room10.targets))
    seen = room10_matrix.times_seen(chosen) >= 2
    exact = float(weight[seen].sum() / weight.sum())
    prior = FinitePrior(room10.targets.position[:, :2], room10.targets.theta, weight)
    estimate = monte_carlo(room10, chosen, samples=40_000, seed=2, prior=prior)
    assert estimate.ci[0] <= exact <= estimate.ci[1]


def test_same_seed_same_estimate_and_batches_do_not_matter(room10):
    chosen = _placement(len(room10.candidates), 8, seed=0)
    one = monte_carlo(room10, chosen, samples=20_000, seed=4)
    two = monte_carlo(room10, chosen, samples=20_000, seed=4)
    assert one.eta == two.eta and one.ci == two.ci
    other = monte_carlo(room10, chosen, samples=20_000, seed=5)
    assert other.eta != one.eta
    assert abs(other.eta - one.eta) < 0.03


def test_more_cameras_see_more_and_no_camera_sees_nothing(room10):
    few = _placement(len(room10.candidates), 3, seed=1)
    many = np.union1d(few, _placement(len(room10.candidates), 20, seed=2))
    assert monte_carlo(room10, [], samples=2_000, seed=0).eta == 0.0
    assert (monte_carlo(room10, many, samples=20_000, seed=0, k=1).eta
            > monte_carlo(room10, few, samples=20_000, seed=0, k=1).eta)


def test_estimate_fields_map_and_per_camera(room10):
    chosen = _placement(len(room10.candidates), 8, seed=3)
    estimate = monte_carlo(room10, chosen, samples=30_000, seed=1)
    assert estimate.samples == 30_000 and estimate.k == 2
    assert estimate.ci[0] < estimate.eta < estimate.ci[1]
    grid = estimate.map
    assert grid.eta.shape == (len(grid.x_edges) - 1, len(grid.y_edges) - 1)
    assert grid.counts.sum() == 30_000
    # the pillar's footprint (x 6–7.5, y 3–5) gets no samples: nobody stands inside it
    inside = ((grid.x_edges[:-1] >= 6) & (grid.x_edges[1:] <= 7.5))[:, None] & (
        (grid.y_edges[:-1] >= 3) & (grid.y_edges[1:] <= 5))[None, :]
    assert inside.any() and grid.counts[inside].sum() == 0
    assert np.all(np.isnan(grid.eta[grid.counts == 0]))
    weighted = np.nansum(grid.eta * grid.counts) / grid.counts.sum()
    assert weighted == pytest.approx(estimate.eta)
    assert estimate.per_camera.shape == (8,) and np.all(estimate.per_camera > 0)
    assert "η =" in str(estimate)


def test_accepts_a_result_like_object_and_a_boolean_mask(room10):
    chosen = _placement(len(room10.candidates), 5, seed=9)

    class Result:  # anything with .chosen, as a solver result
        pass

    result = Result()
    result.chosen = chosen
    mask = np.zeros(len(room10.candidates), dtype=bool)
    mask[chosen] = True
    a = monte_carlo(room10, result, samples=5_000, seed=1)
    b = monte_carlo(room10, mask, samples=5_000, seed=1)
    c = monte_carlo(room10, list(chosen), samples=5_000, seed=1)
    assert a.eta == b.eta == c.eta


def test_height_models(room10):
    chosen = _placement(len(room10.candidates), 10, seed=2)
    rng = np.random.default_rng(0)
    assert np.all(HeightModel.fixed().draw(rng, 5) == 0)
    assert np.all(HeightModel.offset(0.2).draw(rng, 5) == 0.2)
    normal = HeightModel.normal(0.1).draw(rng, 100_000)
    assert abs(normal.mean()) < 0.002 and abs(normal.std() - 0.1) < 0.002
    census = HeightModel.census().draw(rng, 200_000)
    assert abs(census.mean()) < 0.002 and 0.08 < census.std() < 0.11
    base = monte_carlo(room10, chosen, samples=20_000, seed=3)
    # cameras at the plane height: lifting every target 20 cm tilts it out of the frusta
    lifted = monte_carlo(room10, chosen, samples=20_000, seed=3,
                         height_model=HeightModel.offset(0.2))
    assert lifted.eta <= base.eta + 0.01
    with pytest.raises(ValueError):
        HeightModel.normal(-1.0)


def test_mutual_occlusion_lowers_eta():
    lab = camplan.load_study(ROOT / "environments" / "lab.yaml")
    chosen = _placement(len(lab.candidates), 7, seed=4)
    with_occlusion = monte_carlo(lab, chosen, samples=20_000, seed=0, k=1)
    spec = lab.spec.model_copy(update={"targets": lab.spec.targets.model_copy(
        update={"occlusion": None})})
    clear = camplan.Study.from_spec(spec, ROOT / "environments")
    without = monte_carlo(clear, chosen, samples=20_000, seed=0, k=1)
    assert with_occlusion.eta < without.eta


def test_traffic_prior_draws_where_people_walk():
    hallway = camplan.load_study(ROOT / "environments" / "hallway.yaml")
    chosen = _placement(len(hallway.candidates), 4, seed=0)
    estimate = monte_carlo(hallway, chosen, samples=20_000, seed=0, prior=hallway.prior)
    corridor = hallway.environment.bounds  # the T's top bar is y 6–9
    y_centres = (estimate.map.y_edges[:-1] + estimate.map.y_edges[1:]) / 2
    in_corridor = estimate.map.counts[:, y_centres > 6].sum()
    assert in_corridor / estimate.samples > 0.9
    assert corridor[3] == 9


@pytest.mark.parametrize(("samples", "placement", "message"), [
    (0, [0], "positive integer"),
    (-5, [0], "positive integer"),
    (2.5, [0], "positive integer"),
    (100, [0, 999], "candidate 999"),
    (100, [-1], "candidate -1"),
    (100, [0.5], "candidate indices"),
])
def test_bad_inputs(room10, samples, placement, message):
    with pytest.raises(ValueError, match=message):
        monte_carlo(room10, placement, samples=samples)


def test_wilson_interval():
    low, high = wilson_interval(50, 100)
    assert low < 0.5 < high and high - low == pytest.approx(0.192, abs=0.002)
    assert wilson_interval(0, 10)[0] == 0.0
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0)


def test_the_random_occluder_has_the_guaranteed_width_beta_not_beta_m(room10):
    # One camera straight in front of one target (FinitePrior): only the random occluder can
    # hide it. The occluder start is uniform over [0, Θ − β) and hides the camera's direction
    # φ = Θ/2 when it starts in (φ − β, φ], so η = 1 − β / (Θ − β) = 0.857 for β = 22.5°,
    # Θ = 180°. The discretization's wider β_m = 32.5° would give 1 − β_m / (Θ − β_m) = 0.780.
    occlusion = OcclusionSpec(beta_deg=22.5, beta_m_deg=32.5)
    targets = room10.spec.targets.model_copy(update={"occlusion": occlusion})
    study = camplan.Study.from_spec(room10.spec.model_copy(update={"targets": targets}),
                                    ROOT / "environments")
    # the south-wall camera at x = 4.5 m looking 78.75° (into the room); the target 3 m along
    # its optical axis faces back at it
    candidates = study.candidates
    camera = np.flatnonzero((np.abs(candidates.position[:, 0] - 4.5) < 1e-6)
                            & (candidates.position[:, 1] < 0.1)
                            & (np.abs(np.degrees(candidates.yaw) - 78.75) < 1e-6))
    assert camera.size == 1
    yaw = float(candidates.yaw[camera[0]])
    xy = candidates.position[camera, :2] + 3.0 * np.array([[np.cos(yaw), np.sin(yaw)]])
    target = FinitePrior(xy, np.array([yaw + np.pi]), np.ones(1))
    unoccluded = monte_carlo(room10, camera, samples=1_000, seed=0, k=1, prior=target)
    assert unoccluded.eta == 1.0
    estimate = monte_carlo(study, camera, samples=40_000, seed=0, k=1, prior=target)
    expected = 1 - 22.5 / (180 - 22.5)
    assert estimate.ci[0] <= expected <= estimate.ci[1]
    assert abs(estimate.eta - (1 - 32.5 / (180 - 32.5))) > 0.05


def test_batches_have_their_own_reproducible_streams():
    from camplan.evaluation.monte_carlo import batch_rng

    assert batch_rng(3, 0).random() == np.random.default_rng(3).random()
    first = [batch_rng(3, b).random(4).tolist() for b in range(4)]
    assert first == [batch_rng(3, b).random(4).tolist() for b in range(4)]
    assert len({tuple(row) for row in first}) == 4  # independent streams
    children = np.random.SeedSequence(3).spawn(3)
    for b, child in enumerate(children, start=1):
        assert batch_rng(3, b).random() == np.random.default_rng(child).random()


def test_eta_does_not_depend_on_threads(room10):
    chosen = _placement(len(room10.candidates), 8, seed=1)
    one = monte_carlo(room10, chosen, samples=9_000, seed=4, batch_size=2_000, workers=1)
    two = monte_carlo(room10, chosen, samples=9_000, seed=4, batch_size=2_000, workers=2)
    assert one.eta == two.eta
    np.testing.assert_array_equal(one.per_camera, two.per_camera)
