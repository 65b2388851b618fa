"""Target sampling (regions and their densities, the random samplers and their seeds,
obstacles) and the environment's free-space queries that sampling relies on."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import shapely
import yaml
from shapely.geometry import Polygon
from study_documents import BASE

import camplan
from camplan.study import Study, parse_study


# ---------------------------------------------------------------------- target sampling
def _grid_study(method="grid", seed=0, density=4.0, obstacles=(), **sampling):
    sampling = {"method": method, "seed": seed, **sampling}
    if method == "grid":
        sampling.setdefault("spacing", 1.0)
    else:
        sampling.setdefault("count", 400)
    document = copy.deepcopy(BASE)
    document["environment"] = {"boundary": [[0, 0], [10, 0], [10, 10], [0, 10]],
                               "wall_height": 3.0, "obstacles": list(obstacles)}
    document["targets"] = {"height": 1.5, "sampling": sampling, "orientations": 1,
                           "size": 0.2,
                           "regions": [{"name": "secured", "density": density,
                                        "polygon": [[0, 0], [4, 0], [4, 4], [0, 4]]}]}
    return Study.from_spec(parse_study(yaml.safe_dump(document), "grid.yaml"))


def _per_square_metre(study):
    region = study.targets.region
    return (region == 0).sum() / 16.0, (region == -1).sum() / 84.0


def test_region_with_density_4_on_a_grid_gets_4_times_the_samples():
    study = _grid_study()
    inner, outer = _per_square_metre(study)
    assert (inner, outer) == (4.0, 1.0)
    # the dense grid is the base grid halved: cell centres at 0.25 + 0.5 k
    xy = study.targets.position[study.targets.region == 0, :2]
    np.testing.assert_allclose(np.mod(xy - 0.25, 0.5), 0, atol=1e-9)
    # region samples lie in the region, base samples outside it
    region = Polygon([(0, 0), (4, 0), (4, 4), (0, 4)])
    base = study.targets.position[study.targets.region == -1, :2]
    assert shapely.contains_xy(region, xy[:, 0], xy[:, 1]).all()
    assert not shapely.intersects_xy(region, base[:, 0], base[:, 1]).any()


@pytest.mark.parametrize("method", ["random", "stratified", "systematic"])
def test_region_density_with_count_samplers(method):
    inner, outer = _per_square_metre(_grid_study(method, count=800))
    assert inner / outer == pytest.approx(4.0, rel=0.25)
    assert outer == pytest.approx(800 / 100, rel=0.25)


@pytest.mark.parametrize("method", ["random", "stratified", "systematic"])
def test_samplers_are_deterministic_per_seed_and_differ_across_seeds(method):
    a = _grid_study(method, seed=1).targets.position
    b = _grid_study(method, seed=1).targets.position
    c = _grid_study(method, seed=2).targets.position
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_grid_ignores_the_seed():
    np.testing.assert_array_equal(_grid_study(seed=1).targets.position,
                                  _grid_study(seed=2).targets.position)


def test_stratified_puts_one_sample_per_cell():
    study = _grid_study("stratified", count=100, density=1.0)
    xy = study.targets.position[:, :2]
    cells = {(int(x), int(y)) for x, y in xy}  # 100 cells of 1 m² on the 10 m × 10 m floor
    assert len(xy) == 100 and len(cells) == 100


def test_systematic_shares_one_offset():
    study = _grid_study("systematic", count=100, density=1.0)
    xy = study.targets.position[study.targets.region == -1, :2]
    offsets = np.mod(xy, 1.0)
    np.testing.assert_allclose(offsets, np.broadcast_to(offsets[0], offsets.shape), atol=1e-9)


OBSTACLES = [
    {"name": "pillar", "polygon": [[6, 6], [8, 6], [8, 8], [6, 8]], "height": 3.0},
    {"name": "table", "polygon": [[1, 5], [3.3, 5], [3.3, 6.7], [1, 6.7]], "height": 0.8},
    {"name": "triangle", "polygon": [[6, 1], [9, 1], [7.5, 3.5]], "height": 2.0},
    {"name": "beam", "polygon": [[0, 8.6], [10, 8.6], [10, 9.2], [0, 9.2]], "height": 0.4,
     "base": 2.2},
]


@pytest.mark.parametrize("method", ["grid", "random", "stratified", "systematic"])
def test_samples_never_inside_obstacles(method):
    study = _grid_study(method, obstacles=OBSTACLES, **({"spacing": 0.25}
                                                        if method == "grid" else {}))
    xy = study.targets.position[:, :2]
    assert len(xy) > 300
    for obstacle in OBSTACLES[:3]:  # standing obstacles, low table included
        footprint = Polygon(obstacle["polygon"])
        assert not shapely.intersects_xy(footprint, xy[:, 0], xy[:, 1]).any(), obstacle["name"]
    assert shapely.contains_xy(Polygon([(0, 0), (10, 0), (10, 10), (0, 10)]), xy[:, 0],
                               xy[:, 1]).all()
    # a beam above the target height does not keep people from standing under it
    under_beam = (xy[:, 1] > 8.6) & (xy[:, 1] < 9.2)
    assert under_beam.any()


# ---------------------------------------------------------------------- free-space queries
def _environment():
    from camplan.environment import ObstacleSpec

    return camplan.Environment.box(10, 10, 3.0, obstacles=[
        ObstacleSpec(polygon=[(6, 6), (8, 6), (8, 8), (6, 8)], height=3.0),
        ObstacleSpec(polygon=[(1, 1), (3, 1), (3, 2), (1, 2)], height=0.8),  # table
        ObstacleSpec(polygon=[(0, 9), (10, 9), (10, 9.5), (0, 9.5)], height=0.3, base=2.2),
    ])


def test_contains_is_inside_the_walls_and_outside_every_prism():
    env = _environment()
    points = np.array([
        [5, 5, 1.5],  # open floor
        [7, 7, 1.5],  # inside the pillar
        [2, 1.5, 0.5],  # inside the table
        [2, 1.5, 1.2],  # above the table
        [5, 9.2, 2.3],  # inside the beam
        [5, 9.2, 1.5],  # under the beam
        [5, 9.2, 2.8],  # above the beam
        [11, 5, 1.5],  # outside the boundary
        [5, 5, 3.2],  # above the walls
        [5, 5, -0.1],  # below the floor
    ])
    expected = [True, False, False, True, False, True, True, False, False, False]
    assert env.contains(points).tolist() == expected


def test_floor_free_is_where_a_person_can_stand():
    env = _environment()
    xy = np.array([[5, 5], [7, 7], [2, 1.5], [5, 9.2], [11, 5]])
    # the table keeps people out even though a 1.5 m target would be above it; the beam at
    # 2.2 m does not
    assert env.floor_free(xy, 1.5).tolist() == [True, False, False, True, False]
    # a target above the beam's base: nobody stands inside the beam
    assert env.floor_free(xy, 2.5).tolist() == [True, False, False, False, False]


def test_floor_area_subtracts_standing_obstacles_only():
    assert _environment().floor_area == pytest.approx(100 - 4 - 2)
