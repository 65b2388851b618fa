"""`camplan.io.read_orlib_scp`: Beasley's set-covering files into weighted MIN problems."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from camplan import solvers
from camplan.io import OrlibFormatError, read_orlib_scp

ROOT = Path(__file__).resolve().parents[1]
ORLIB = ROOT.parent / "shared" / "orlib"

#: A 3-row, 4-column instance with numbers wrapped over lines at odd places.
TINY = """ 3 4
 2 3 1
 5
 2 1 2
 3 2 3
 4 1
 4
"""


def write(tmp_path: Path, text: str, name: str = "scp_tiny.txt") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_tiny_file_is_read_whatever_the_line_breaks(tmp_path):
    problem = read_orlib_scp(write(tmp_path, TINY))
    assert problem.sense == "min" and problem.k == 1
    np.testing.assert_array_equal(problem.costs, [2, 3, 1, 5])
    np.testing.assert_array_equal(problem.matrix.toarray(),
                                  [[1, 1, 0, 0], [0, 1, 1, 1], [0, 0, 0, 1]])
    # One line per number, or everything on one line: the same problem.
    one_line = read_orlib_scp(write(tmp_path, " ".join(TINY.split()), "one.txt"))
    assert (one_line.matrix != problem.matrix).nnz == 0
    result = solvers.solve(problem, solver="bip")
    # Row 3 needs column 4 (cost 5), which also covers row 2; row 1 then takes column 1.
    assert result.status == "optimal" and result.objective == 7.0
    np.testing.assert_array_equal(result.chosen, [0, 3])


def test_a_column_listed_twice_covers_its_row_once(tmp_path):
    problem = read_orlib_scp(write(tmp_path, "1 2\n1 1\n3 2 2 1\n"))
    np.testing.assert_array_equal(problem.matrix.toarray(), [[1, 1]])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("3", "truncated: the first line"),
        ("3 4\n2 3 1", "truncated: the header announces 4 column costs"),
        ("3 4\n2 3 1 5\n2 1 2\n3 2 3", "truncated: row 2 of 3 announces 3 columns"),
        ("3 4\n2 3 1 5\n2 1 2", "truncated: the header announces 3 rows but the file ends "
                                "after 1"),
        ("3 4\n2 3 1 5\n2 1 2\n2 2 3\n1 4\n7", "1 number left over after the last of the 3 rows"),
        ("3 4\n2 x 1 5\n2 1 2\n2 2 3\n1 4", r"not a number: 'x' \(number 4, line 2\)"),
        ("3 4\n2 3 1 5\n2 1 9\n2 2 3\n1 4", "row 1: column 9 is out of range 1…4"),
        ("3 4\n2 3 1 5\n2 1 2\n2 0 3\n1 4", "row 2: column 0 is out of range"),
        ("3 4\n2 3 1 5\n2 1 2\n-1 2 3\n1 4", "row 2: the number of covering columns"),
        ("3 4.5\n", "whole numbers"),
        ("0 4\n", "at least one row"),
        ("1 2\n1 -3\n1 1\n", "costs must be finite numbers >= 0"),
        ("1 2\n1 1\n2 1 1.5\n", "column indices must be whole numbers"),
    ],
)
def test_bad_files_give_one_line_errors_naming_the_file(tmp_path, text, message):
    path = write(tmp_path, text, "broken.txt")
    with pytest.raises(OrlibFormatError, match=message) as caught:
        read_orlib_scp(path)
    text = str(caught.value)
    assert text.startswith(f"{path}: ") and "\n" not in text
    assert isinstance(caught.value, ValueError)


def test_a_missing_or_binary_file(tmp_path):
    with pytest.raises(OrlibFormatError, match="cannot read the file"):
        read_orlib_scp(tmp_path / "nope.txt")
    binary = tmp_path / "scp.bin"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    with pytest.raises(OrlibFormatError, match="not a number"):
        read_orlib_scp(binary)


SHARED = {"scp41": (200, 1000, 429), "scp51": (200, 2000, 253),
          "scpa1": (300, 3000, 253), "scpb1": (300, 3000, 69)}


@pytest.mark.skipif(not ORLIB.is_dir(), reason=f"no OR-Library instances in {ORLIB}")
@pytest.mark.parametrize("name", sorted(SHARED))
def test_shared_instances_are_read(name):
    path = ORLIB / f"{name}.txt"
    if not path.is_file():
        pytest.skip(f"{path} is missing")
    rows, columns, _ = SHARED[name]
    problem = read_orlib_scp(path)
    assert (problem.n_targets, problem.n_candidates) == (rows, columns)
    assert problem.matrix.nnz > rows and np.all(problem.matrix.data == 1)
    assert np.all(problem.costs >= 1) and np.all(problem.costs == np.round(problem.costs))
    # Every row is coverable, and choosing every column covers it.
    assert problem.unreachable().size == 0
    assert problem.is_feasible(np.arange(columns))


@pytest.mark.skipif(not (ORLIB / "scp41.txt").is_file(), reason=f"no scp41.txt in {ORLIB}")
def test_bip_solves_scp41_to_its_known_optimum():
    result = solvers.solve(read_orlib_scp(ORLIB / "scp41.txt"), solver="bip", time_limit=60)
    assert result.status == "optimal"
    assert result.objective == SHARED["scp41"][2] == result.bound
