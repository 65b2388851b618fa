"""The bad-input corpus (tests/bad_inputs/cases.yaml, written by make_corpus.py) through the
CLI: no traceback, no crash, the expected exit status, one line naming the expected field
(or, for defensible input, a warning naming it), and nothing written on failure."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from camplan.cli import app

HERE = Path(__file__).resolve().parent / "bad_inputs"
CASES = yaml.safe_load((HERE / "cases.yaml").read_text())
ROOT = HERE.parents[1]
runner = CliRunner()


def _args(case: dict, tmp: Path) -> list[str]:
    return [arg.replace("{here}", str(HERE)).replace("{tmp}", str(tmp)) for arg in case["args"]]


def _check(case: dict, code: int, stdout: str, stderr: str, tmp: Path) -> None:
    text = stdout + stderr
    assert "Traceback" not in text, text
    assert code == case["exit"], f"exit {code}, expected {case['exit']}: {stderr}"
    lines = [line for line in stderr.splitlines() if line.strip()]
    warnings = [line for line in lines if line.startswith("camplan: warning: ")]
    if case.get("warn"):
        assert any(case["field"] in line for line in warnings), stderr
        return
    progress = [line for line in lines if line.startswith("  ")]
    errors = [line for line in lines if line not in warnings and line not in progress]
    assert len(errors) == 1, stderr
    assert errors[0].startswith("camplan: "), errors[0]
    assert case["field"] in errors[0], f"{case['field']!r} not in {errors[0]!r}"
    assert not any(tmp.iterdir()), f"written on failure: {list(tmp.iterdir())}"


def test_the_corpus_is_large_and_covers_every_kind() -> None:
    kinds = {case["kind"] for case in CASES}
    assert len(CASES) >= 150
    assert kinds == {"study", "placement", "option", "path", "matrix"}
    assert len({case["id"] for case in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[case["id"] for case in CASES])
def test_bad_input(case: dict, tmp_path: Path) -> None:
    result = runner.invoke(app, _args(case, tmp_path))
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    _check(case, result.exit_code, result.stdout, result.stderr, tmp_path)


SUBPROCESS = ["placement_candidate_true", "path_out_under_a_file", "matrix_negative_index"]


@pytest.mark.parametrize("name", SUBPROCESS)
def test_bad_input_in_a_real_process(name: str, tmp_path: Path) -> None:
    case = next(case for case in CASES if case["id"] == name)
    process = subprocess.run([sys.executable, "-m", "camplan.cli", *_args(case, tmp_path)],
                             capture_output=True, text=True, cwd=ROOT, timeout=120,
                             env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    _check(case, process.returncode, process.stdout, process.stderr, tmp_path)


def test_debug_shows_the_traceback_of_an_internal_error(tmp_path: Path, monkeypatch) -> None:
    """An error that is not bad input (here: a stage that breaks) is one line with exit 3;
    with --debug the exception itself comes through."""
    import camplan.commands._common as common

    def broken_stage(*args, **kwargs) -> None:
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(common, "run_stage", broken_stage)
    args = ["optimize", str(HERE / "tiny.yaml"), "--out", str(tmp_path / "o")]
    plain = runner.invoke(app, args)
    assert plain.exit_code == 3
    assert plain.stderr.strip() == ("camplan: internal error: RuntimeError: boom (rerun with "
                                    "--debug for the traceback)")
    debug = runner.invoke(app, ["--debug", *args])
    assert isinstance(debug.exception, RuntimeError)
    assert not (tmp_path / "o").exists()


def test_version_and_help_without_type_tags() -> None:
    version = runner.invoke(app, ["--version"])
    assert version.exit_code == 0 and version.stdout.startswith("camplan ")
    for command in ([], ["optimize"], ["evaluate"], ["compare"], ["render"], ["visibility"],
                    ["validate"], ["solvers"]):
        shown = runner.invoke(app, [*command, "--help"])
        assert shown.exit_code == 0, shown.output
        for tag in ("<path>", "<bool>", "<int>", "<float>", "<str>", "x>=", "INTEGER",
                    "FLOAT", "TEXT"):
            assert tag not in shown.stdout, (command, tag)
