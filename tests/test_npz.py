"""VisibilityMatrix.save / load: one .npz, round trip, required keys, atomic write."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import camplan
from camplan import VisibilityMatrix

ENVIRONMENTS = Path(__file__).resolve().parents[1] / "environments"
REQUIRED_KEYS = {
    "data", "indices", "indptr", "shape", "candidate_position", "candidate_yaw",
    "candidate_pitch", "candidate_type", "candidate_location", "target_position",
    "target_theta", "target_beta_start", "target_weight",
}


@pytest.fixture(scope="module")
def room10():
    return camplan.load_study(ENVIRONMENTS / "room10.yaml").visibility(progress=False)


@pytest.fixture(scope="module")
def lab():
    return camplan.load_study(ENVIRONMENTS / "lab.yaml").visibility(progress=False)


@pytest.fixture(scope="module")
def office_density():
    study = camplan.load_study(ENVIRONMENTS / "office_mesh.yaml")
    return study.visibility(values="density", progress=False)


def _assert_same(a: VisibilityMatrix, b: VisibilityMatrix):
    assert a.shape == b.shape
    assert (a.matrix != b.matrix).nnz == 0
    np.testing.assert_array_equal(a.matrix.indptr, b.matrix.indptr)
    np.testing.assert_array_equal(a.matrix.indices, b.matrix.indices)
    np.testing.assert_array_equal(a.matrix.data, b.matrix.data)
    assert a.matrix.data.dtype == b.matrix.data.dtype
    for name in ("position", "yaw", "pitch", "type", "location", "mount"):
        np.testing.assert_array_equal(getattr(a.candidates, name), getattr(b.candidates, name))
    for name in ("fx", "fy", "width", "height", "d_min", "d_max", "cost"):
        np.testing.assert_array_equal(getattr(a.candidates, name), getattr(b.candidates, name))
    assert a.candidates.type_names == b.candidates.type_names
    for name in ("position", "theta", "beta_start", "weight", "position_index", "region"):
        np.testing.assert_array_equal(getattr(a.targets, name), getattr(b.targets, name))
    for name in ("half_width", "angle_of_view", "min_pixels", "occluder_width",
                 "guaranteed_occluder"):
        assert getattr(a.targets, name) == getattr(b.targets, name), name


@pytest.mark.parametrize("which", ["room10", "lab", "office_density"])
def test_round_trip(tmp_path, request, which):
    original = request.getfixturevalue(which)
    path = original.save(tmp_path / f"{which}.npz")
    assert path == tmp_path / f"{which}.npz" and path.is_file()
    loaded = VisibilityMatrix.load(path)
    _assert_same(original, loaded)
    assert loaded.stats is None
    # derived quantities survive too
    np.testing.assert_array_equal(loaded.times_seen(), original.times_seen())
    assert loaded.summary()["unseen_targets"] == original.summary()["unseen_targets"]
    # and a second round trip gives the same content again
    again = VisibilityMatrix.load(loaded.save(tmp_path / "again.npz"))
    _assert_same(loaded, again)


def test_npz_holds_the_documented_keys(tmp_path, room10):
    path = room10.save(tmp_path / "m.npz")
    with np.load(path, allow_pickle=False) as f:
        keys = set(f.files)
        assert REQUIRED_KEYS <= keys
        m, n = room10.shape
        np.testing.assert_array_equal(f["shape"], [m, n])
        assert f["indptr"].shape == (m + 1,)
        assert f["data"].shape == f["indices"].shape == (room10.matrix.nnz,)
        assert f["candidate_position"].shape == (n, 3)
        for key in ("candidate_yaw", "candidate_pitch", "candidate_type",
                    "candidate_location"):
            assert f[key].shape == (n,), key
        assert f["target_position"].shape == (m, 3)
        for key in ("target_theta", "target_beta_start", "target_weight"):
            assert f[key].shape == (m,), key
        # units: radians and metres
        assert np.all((f["candidate_yaw"] >= 0) & (f["candidate_yaw"] < 2 * np.pi))
        np.testing.assert_allclose(f["target_position"][:, 2], 1.5)
        assert np.issubdtype(f["candidate_type"].dtype, np.integer)
        assert np.issubdtype(f["candidate_location"].dtype, np.integer)


def test_npz_is_readable_without_camplan(tmp_path, lab):
    """The CSR arrays alone rebuild the matrix with plain scipy."""
    import scipy.sparse as sp

    path = lab.save(tmp_path / "lab.npz")
    with np.load(path) as f:
        rebuilt = sp.csr_matrix((f["data"], f["indices"], f["indptr"]),
                                shape=tuple(f["shape"]))
    assert (rebuilt != lab.matrix).nnz == 0


def test_beta_start_is_nan_without_mutual_occlusion(tmp_path, room10, lab):
    with np.load(room10.save(tmp_path / "room10.npz")) as f:
        assert np.isnan(f["target_beta_start"]).all()
    with np.load(lab.save(tmp_path / "lab.npz")) as f:
        starts = f["target_beta_start"]
        assert np.isfinite(starts).all()
        np.testing.assert_allclose(np.degrees(np.unique(starts)),
                                   [0, 20, 40, 60, 80, 100, 115])


def test_save_is_atomic_and_leaves_no_temporary_file(tmp_path, room10):
    folder = tmp_path / "out"
    path = room10.save(folder / "matrix.npz")  # the folder is created
    assert sorted(p.name for p in folder.iterdir()) == ["matrix.npz"]
    # overwriting replaces the file in one step, still no stray file
    lab_like = VisibilityMatrix(room10.matrix[:10], room10.candidates,
                                _first_targets(room10.targets, 10))
    lab_like.save(path)
    assert sorted(p.name for p in folder.iterdir()) == ["matrix.npz"]
    assert VisibilityMatrix.load(path).shape == (10, room10.shape[1])


def test_failed_save_leaves_no_temporary_file_and_keeps_the_target(tmp_path, room10):
    # The destination is a non-empty directory: the final rename fails; the temporary file
    # written beside it must be cleaned up and the directory left alone.
    blocker = tmp_path / "matrix.npz"
    blocker.mkdir()
    (blocker / "keep.txt").write_text("x")
    with pytest.raises(OSError):
        room10.save(blocker)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["matrix.npz"]
    assert (blocker / "keep.txt").read_text() == "x"


def test_failed_overwrite_keeps_the_previous_file(tmp_path, room10):
    path = room10.save(tmp_path / "m.npz")
    before = path.read_bytes()
    # a column numpy can only pickle, holding something pickle refuses: the write fails midway
    targets = _first_targets(room10.targets, len(room10.targets))
    targets.weight = np.array([lambda: 1.0] * len(targets), dtype=object)
    broken = VisibilityMatrix(room10.matrix, room10.candidates, targets)
    with pytest.raises(Exception, match="pickle"):
        broken.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]


def _first_targets(targets, count):
    from camplan import TargetSamples

    rows = np.arange(count)
    return TargetSamples(targets.position[rows], targets.theta[rows], targets.beta_start[rows],
                         targets.weight[rows], targets.position_index[rows],
                         targets.half_width, targets.angle_of_view, targets.min_pixels,
                         targets.occluder_width, targets.guaranteed_occluder,
                         targets.region[rows])


@pytest.mark.parametrize("fmt", ["csr", "csc", "coo", "bsr"])
@pytest.mark.parametrize("bad", [-1, 10_000])
def test_problem_refuses_raw_sparse_arrays_with_bad_indices(fmt, bad):
    """scipy accepts such arrays unchecked and a compiled kernel then crashes (SIGABRT,
    SIGSEGV); Problem.from_coverage refuses them first."""
    import scipy.sparse as sp

    from camplan.problems import Problem

    matrix = sp.coo_matrix((np.ones(3), (np.arange(3), np.arange(3))), shape=(3, 3))
    matrix = matrix.asformat(fmt)
    if fmt == "coo":
        matrix.col[1] = bad
    else:
        matrix.indices[1] = bad
    with pytest.raises(ValueError, match="outside"):
        Problem.from_coverage(matrix, sense="fix", k=1, cameras=1)


def test_a_corrupt_matrix_file_is_one_line_naming_the_file(tmp_path, room10):
    from camplan.errors import MatrixFileError

    path = room10.save(tmp_path / "m.npz")
    with np.load(path) as archive:
        arrays = {key: archive[key] for key in archive.files}
    arrays["indices"][5] = -1
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(MatrixFileError) as caught:
        VisibilityMatrix.load(tmp_path / "bad.npz")
    assert str(caught.value) == (f"{tmp_path / 'bad.npz'}: indices/indptr: column index -1 "
                                 f"is outside 0…{room10.shape[1] - 1}")
