"""Occlusion backends: Embree and FCL agree exactly; backend choice; chunking."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

import camplan
from camplan import visibility_matrix
from camplan.visibility import EmbreeBackend, FclBackend, available_backends, make_backend

STUDIES = sorted((Path(__file__).resolve().parents[1] / "environments").glob("*.yaml"))


@pytest.fixture(scope="module", params=STUDIES, ids=lambda p: p.stem)
def study(request):
    return camplan.load_study(request.param)


def _same(a, b):
    a, b = a.matrix.tocsr(), b.matrix.tocsr()
    a.sort_indices()
    b.sort_indices()
    assert a.shape == b.shape
    np.testing.assert_array_equal(a.indptr, b.indptr)
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_array_equal(a.data, b.data)


def test_bundled_studies_exist():
    names = {p.stem for p in STUDIES}
    assert {"room10", "lab", "hallway", "square", "complex1", "complex2",
            "office_mesh"} <= names


def test_embree_and_fcl_give_identical_matrices(study):
    embree = study.visibility(backend="embree", progress=False)
    fcl = study.visibility(backend="fcl", progress=False)
    assert embree.stats.backend == "embree" and fcl.stats.backend == "fcl"
    assert embree.stats.segments_cast == fcl.stats.segments_cast > 0
    _same(embree, fcl)
    assert embree.matrix.nnz > 0
    # with furniture, environment occlusion hides something, so the agreement is not the
    # trivial "nothing blocked" (the empty square is convex: nothing can hide anything there)
    env = study.environment
    if env.obstacles or env.extra_meshes:
        assert embree.matrix.nnz < embree.stats.survived_cheap_tests
    else:
        assert embree.matrix.nnz == embree.stats.survived_cheap_tests


def test_embree_and_fcl_agree_on_random_segments():
    # A cluttered mesh: boxes, a sphere and a thin slab, segments of every length.
    parts = [trimesh.creation.box(extents=[1, 2, 3]).apply_translation([2, 0, 0]),
             trimesh.creation.icosphere(subdivisions=2, radius=0.8).apply_translation([0, 2, 1]),
             trimesh.creation.box(extents=[4, 4, 0.05]).apply_translation([0, 0, -1])]
    mesh = trimesh.util.concatenate(parts)
    rng = np.random.default_rng(7)
    start = rng.uniform(-3, 3, (3000, 3))
    end = start + rng.normal(0, 2.0, (3000, 3))
    embree = EmbreeBackend(mesh).blocked(start, end)
    fcl = FclBackend(mesh).blocked(start, end)
    assert 0.05 < embree.mean() < 0.95
    np.testing.assert_array_equal(embree, fcl)


def test_segment_shorter_than_twice_the_tolerance_is_never_blocked():
    mesh = trimesh.creation.box(extents=[1, 1, 1])
    start = np.array([[0.4999, 0, 0], [0, 0, 0]])
    end = np.array([[0.5001, 0, 0], [0, 0, 0]])  # crosses the face; then a zero-length one
    for backend in (EmbreeBackend(mesh), FclBackend(mesh)):
        assert backend.blocked(start, end).tolist() == [False, False]


def test_segment_through_a_box_is_blocked_and_one_beside_it_is_not():
    mesh = trimesh.creation.box(extents=[1, 1, 1])
    start = np.array([[-2.0, 0, 0], [-2.0, 0.6, 0], [-2.0, 0, 0]])
    end = np.array([[2.0, 0, 0], [2.0, 0.6, 0], [-0.6, 0, 0]])  # through, beside, short of it
    for backend in (EmbreeBackend(mesh), FclBackend(mesh)):
        assert backend.blocked(start, end).tolist() == [True, False, False]


def test_auto_picks_embree():
    assert available_backends() == ["embree", "fcl"]
    mesh = trimesh.creation.box()
    assert make_backend("auto", mesh).name == "embree"
    study = camplan.load_study(STUDIES[0])
    assert study.visibility(progress=False).stats.backend == "embree"
    assert study.visibility(backend="auto", progress=False).stats.backend == "embree"


def test_unknown_backend_raises_value_error():
    study = camplan.load_study(STUDIES[0])
    with pytest.raises(ValueError, match="unknown occlusion backend"):
        study.visibility(backend="optix", progress=False)
    with pytest.raises(ValueError):
        make_backend("", trimesh.creation.box())


def test_unknown_values_mode_raises():
    study = camplan.load_study(STUDIES[0])
    with pytest.raises(ValueError, match="values"):
        study.visibility(values="counts", progress=False)


@pytest.mark.parametrize("name", ["room10", "lab", "office_mesh"])
def test_chunking_gives_the_identical_matrix(name):
    study = camplan.load_study(STUDIES[0].parent / f"{name}.yaml")
    reference = study.visibility(backend="embree", progress=False)
    for chunk_size in (1, 7, len(study.candidates), 10 * len(study.candidates)):
        chunked = visibility_matrix(study.environment, study.candidates, study.targets,
                                    backend="embree", chunk_size=chunk_size, progress=False)
        _same(reference, chunked)
        assert chunked.stats.chunks == -(-len(study.candidates) // chunk_size)
        assert chunked.stats.segments_cast == reference.stats.segments_cast
    # the same holds with pixel densities as values
    dense = study.visibility(backend="embree", values="density", progress=False)
    dense7 = study.visibility(backend="embree", values="density", chunk_size=7,
                              progress=False)
    _same(dense, dense7)


def test_stats_are_consistent(study):
    result = study.visibility(backend="embree", progress=False)
    s = result.stats
    n, m = len(study.candidates), len(study.targets)
    assert result.shape == (m, n)
    assert s.pairs == n * m
    assert s.position_pairs == n * study.targets.n_positions
    assert s.visible == result.matrix.nnz <= s.survived_cheap_tests <= s.pairs
    assert s.segments_cast <= min(s.survived_cheap_tests, s.position_pairs)
    assert s.pruned_before_casting == s.pairs - s.survived_cheap_tests
    assert set(np.unique(result.matrix.data)) == {1.0}
