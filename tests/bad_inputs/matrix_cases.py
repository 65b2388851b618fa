"""The matrix-file cases of the bad-input corpus (``--matrix`` archives that are damaged,
inconsistent or of another study), written beside the other files by make_corpus.py."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np


def add_matrix_cases(case: Callable, files: Path, study: Path, study_arg: str,
                     delete: object) -> None:
    """Write one ``.npz`` per matrix case into ``files`` and register it with ``case``: each is
    the tiny study's saved matrix with one array damaged, plus unreadable archives.
    ``study_arg`` is the study as the command line names it; ``delete`` marks an array to
    drop."""

    def matrix_case(name: str, arrays: dict | bytes, field: str) -> None:
        path = files / f"{name}.npz"
        if isinstance(arrays, bytes):
            path.write_bytes(arrays)
        else:
            with open(path, "wb") as stream:
                np.savez_compressed(stream, **arrays)
        case(name, "matrix", ["optimize", study_arg, "--matrix", "{here}/files/" + path.name,
                              "--samples", "200", "--out", "{tmp}/out"], field)

    def good_arrays() -> dict:
        import camplan

        buffer = files / "good_matrix.npz"
        camplan.load_study(study).visibility(progress=False).save(buffer)
        with np.load(buffer) as archive:
            return {key: archive[key] for key in archive.files}

    def changed(**updates) -> dict:
        arrays = {key: value.copy() for key, value in good.items()}
        for key, value in updates.items():
            if value is delete:
                del arrays[key]
            else:
                arrays[key] = value
        return arrays

    good = good_arrays()
    indices = good["indices"]
    matrix_case("matrix_negative_index", changed(indices=np.where(
        np.arange(indices.size) == 3, -1, indices).astype(indices.dtype)), "indices")
    matrix_case("matrix_index_out_of_range", changed(indices=np.where(
        np.arange(indices.size) == 3, 10_000, indices).astype(indices.dtype)), "indices")
    matrix_case("matrix_indptr_decreasing", changed(indptr=good["indptr"][::-1].copy()),
                "indptr")
    matrix_case("matrix_indptr_short", changed(indptr=good["indptr"][:-2].copy()), "indptr")
    matrix_case("matrix_data_nan", changed(data=np.full_like(good["data"], np.nan)), "data")
    matrix_case("matrix_data_inf", changed(data=np.full_like(good["data"], np.inf)), "data")
    matrix_case("matrix_data_negative", changed(data=-good["data"]), "data")
    matrix_case("matrix_data_text", changed(data=np.array(["a"] * good["data"].size)), "data")
    matrix_case("matrix_data_short", changed(data=good["data"][:-1].copy()), "indices/indptr")
    matrix_case("matrix_indices_float", changed(indices=indices.astype(float)), "indices")
    matrix_case("matrix_missing_indices", changed(indices=delete), "indices")
    matrix_case("matrix_missing_target_model", changed(target_model=delete), "target_model")
    matrix_case("matrix_shape_three", changed(shape=np.array([24, 40, 1])), "shape")
    matrix_case("matrix_shape_negative", changed(shape=np.array([-24, 40])), "shape")
    matrix_case("matrix_shape_other_study", changed(
        shape=np.array([24, 50]), candidate_position=np.zeros((50, 3)),
        candidate_yaw=np.zeros(50), candidate_pitch=np.zeros(50),
        candidate_type=np.zeros(50, dtype=np.int64), candidate_location=np.arange(50),
        candidate_mount=np.zeros(50, dtype=np.int64)), "shape")
    matrix_case("matrix_candidate_type_out_of_range", changed(
        candidate_type=np.full_like(good["candidate_type"], 7)), "candidate_type")
    matrix_case("matrix_candidate_position_nan", changed(
        candidate_position=np.full_like(good["candidate_position"], np.nan)),
        "candidate_position")
    matrix_case("matrix_candidate_yaw_short", changed(candidate_yaw=good["candidate_yaw"][:3]),
                "candidate_yaw")
    matrix_case("matrix_target_position_1d", changed(target_position=np.zeros(24)),
                "target_position")
    matrix_case("matrix_target_model_short", changed(target_model=np.zeros(3)), "target_model")
    matrix_case("matrix_target_weight_nan", changed(
        target_weight=np.full_like(good["target_weight"], np.nan)), "target_weight")
    matrix_case("matrix_position_index_unsorted", changed(
        target_position_index=good["target_position_index"][::-1].copy()),
        "target_position_index")
    matrix_case("matrix_object_array", changed(camera_type_name=np.array([object()],
                                                                         dtype=object)),
                "camera_type_name")
    good_bytes = (files / "good_matrix.npz").read_bytes()
    matrix_case("matrix_truncated_zip", good_bytes[: len(good_bytes) // 2], "not a readable")
    matrix_case("matrix_random_bytes", bytes(np.random.default_rng(7).integers(
        0, 256, 4096, dtype=np.uint8)), "not a readable")
    matrix_case("matrix_empty_file", b"", "not a readable")
    npy = io.BytesIO()
    np.save(npy, np.zeros(3))
    matrix_case("matrix_single_npy", npy.getvalue(), "npz")
    zipped = io.BytesIO()
    with zipfile.ZipFile(zipped, "w") as archive:
        archive.writestr("data.npy", b"not an array")
    matrix_case("matrix_zip_with_junk", zipped.getvalue(), "missing from the file")
    case("matrix_missing_file", "matrix", ["optimize", study_arg, "--matrix",
                                           "{here}/files/no.npz", "--out", "{tmp}/out"],
         "matrix file not found")
    (files / "good_matrix.npz").unlink()
