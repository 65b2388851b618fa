"""Reading a visibility-matrix file (.npz) safely: every array is checked before use.

`read_matrix_arrays` opens the file without pickles and checks each array's presence, dtype,
shape, finiteness and index range, so a corrupt or hand-edited file is refused with one line
naming the file and the array (a `MatrixFileError`) instead of crashing a compiled kernel
later. `VisibilityMatrix.load` builds its objects from the checked arrays.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from camplan.csr import check_csr_structure
from camplan.errors import MatrixFileError

#: Array name → (kind, trailing shape): kind "i" integer, "f" float, "u" text; the leading
#: dimension is checked against the matrix (rows M, columns N, camera types T).
_ARRAYS = {
    "data": ("f", ()), "indices": ("i", ()), "indptr": ("i", ()), "shape": ("i", ()),
    "candidate_position": ("f", (3,)), "candidate_yaw": ("f", ()),
    "candidate_pitch": ("f", ()), "candidate_type": ("i", ()), "candidate_location": ("i", ()),
    "candidate_mount": ("i", ()), "camera_type_name": ("u", ()),
    "camera_type_intrinsics": ("f", (7,)), "target_position": ("f", (3,)),
    "target_theta": ("f", ()), "target_beta_start": ("f", ()), "target_weight": ("f", ()),
    "target_position_index": ("i", ()), "target_region": ("i", ()), "target_model": ("f", ()),
}
_ROWS = ("target_position", "target_theta", "target_beta_start", "target_weight",
         "target_position_index", "target_region")
_COLUMNS = ("candidate_position", "candidate_yaw", "candidate_pitch", "candidate_type",
            "candidate_location", "candidate_mount")
#: Arrays that may hold NaN (no mutual occlusion) or infinity (unbounded depth of field).
_NON_FINITE_ALLOWED = {"target_beta_start": "nan", "camera_type_intrinsics": "inf"}


def _kind_ok(array: np.ndarray, kind: str) -> bool:
    if kind == "i":
        return np.issubdtype(array.dtype, np.integer)
    if kind == "f":
        return np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype,
                                                                         np.integer)
    return array.dtype.kind == "U"


def read_matrix_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """The checked arrays of a matrix file written by `VisibilityMatrix.save`.

    Raises `MatrixFileError` (one line: ``FILE: ARRAY: PROBLEM``) for a missing or unreadable
    file, a file that is not an .npz archive, a missing array, a wrong dtype or shape, a
    non-finite number, or an index out of range.
    """
    path = Path(path)

    def fail(problem: str, field: str = "") -> MatrixFileError:
        return MatrixFileError(problem, field=field, path=str(path))

    if not path.is_file():
        raise fail("matrix file not found" if not path.exists() else "not a regular file")
    arrays: dict[str, np.ndarray] = {}
    try:
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise fail("not an .npz archive (a single .npy array)")
        with archive:
            for name in _ARRAYS:
                if name not in archive.files:
                    raise fail("missing from the file", name)
                try:
                    arrays[name] = archive[name]
                except (ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
                    raise fail(f"unreadable array ({_first_line(error)})", name) from None
    except MatrixFileError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError) as error:
        raise fail(f"not a readable .npz matrix file ({_first_line(error)})") from None
    _check_arrays(arrays, fail)
    return arrays


def _first_line(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return text[0][:120] if text else type(error).__name__


def _check_arrays(arrays: dict[str, np.ndarray], fail) -> None:
    for name, (kind, trailing) in _ARRAYS.items():
        array = arrays[name]
        if not _kind_ok(array, kind):
            raise fail(f"wrong dtype {array.dtype}", name)
        if array.ndim != 1 + len(trailing) or array.shape[1:] != trailing:
            expected = "(n" + "".join(f", {t}" for t in trailing) + ")"
            raise fail(f"shape {array.shape}, expected {expected}", name)
        if kind == "f" and array.size:
            allowed = _NON_FINITE_ALLOWED.get(name)
            bad = ~np.isfinite(array)
            if allowed == "nan":
                bad &= ~np.isnan(array)
            elif allowed == "inf":
                bad &= ~np.isposinf(array)
            if bad.any():
                raise fail("non-finite values (NaN or infinity)", name)
    shape = arrays["shape"]
    if shape.size != 2 or shape.min() < 0:
        raise fail(f"expected two non-negative sizes, got {shape.tolist()}", "shape")
    m, n = (int(s) for s in shape)
    for names, size, what in ((_ROWS, m, "rows (targets)"), (_COLUMNS, n,
                                                              "columns (candidates)")):
        for name in names:
            if len(arrays[name]) != size:
                raise fail(f"{len(arrays[name])} entries for {size} {what}", name)
    n_types = len(arrays["camera_type_name"])
    if len(arrays["camera_type_intrinsics"]) != n_types or n_types == 0:
        raise fail(f"{len(arrays['camera_type_intrinsics'])} rows for {n_types} camera types",
                   "camera_type_intrinsics")
    types = arrays["candidate_type"]
    if types.size and (types.min() < 0 or types.max() >= n_types):
        raise fail(f"indices outside 0…{n_types - 1}", "candidate_type")
    positions = arrays["target_position_index"]
    if positions.size and (positions.min() < 0 or np.any(np.diff(positions) < 0)):
        raise fail("must be non-negative and sorted", "target_position_index")
    if arrays["target_model"].size != 5:
        raise fail(f"{arrays['target_model'].size} numbers, expected 5", "target_model")
    half_width, angle_of_view, min_pixels, occluder, guaranteed = arrays["target_model"]
    if not (half_width > 0 and 0 < angle_of_view <= 2 * np.pi + 1e-9 and min_pixels >= 0
            and occluder >= 0 and guaranteed >= 0):
        raise fail("expected w > 0, 0 < Θ <= 2π, T >= 0, β_m >= 0, β >= 0", "target_model")
    if arrays["target_weight"].size and arrays["target_weight"].min() < 0:
        raise fail("negative weights", "target_weight")
    intrinsics = arrays["camera_type_intrinsics"]
    finite = np.isfinite(intrinsics[:, [0, 1, 2, 3, 4, 6]])  # only d_max may be infinite
    if intrinsics.size and not (np.all(finite) and np.all(intrinsics[:, :4] > 0)
                                and np.all(intrinsics[:, 4] >= 0)
                                and np.all(intrinsics[:, 4] < intrinsics[:, 5])
                                and np.all(intrinsics[:, 6] >= 0)):
        raise fail("expected finite width, height, fx, fy > 0, 0 <= d_min < d_max, cost >= 0",
                   "camera_type_intrinsics")
    try:
        matrix = sp.csr_matrix((arrays["data"], arrays["indices"], arrays["indptr"]),
                               shape=(m, n), copy=False)
        check_csr_structure(matrix)
    except ValueError as error:
        raise fail(_first_line(error), "indices/indptr") from None
    if arrays["data"].size and arrays["data"].min() < 0:
        raise fail("negative values (visibility is 0/1 or a pixel density ≥ 0)", "data")
