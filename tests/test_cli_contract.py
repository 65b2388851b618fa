"""The CLI's contract machinery (camplan.commands._contract and atomic result folders):
stages under Ctrl-C, the solve keeping its incumbent, the progress printer, one-line option
errors, and a result folder replacing the previous one as a whole."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from camplan import interrupt
from camplan.atomic import output_lock, result_folder
from camplan.cli import app
from camplan.commands._contract import run_stage
from camplan.commands.optimize import _progress_printer
from camplan.errors import InputError

runner = CliRunner()


def _request_soon() -> None:
    threading.Timer(0.2, interrupt.request).start()


def test_a_stage_with_nothing_to_keep_is_abandoned_on_request() -> None:
    interrupt.clear()
    _request_soon()
    started = time.perf_counter()
    with pytest.raises(interrupt.Interrupted, match="during the build"):
        run_stage(lambda: time.sleep(30), stage="the build")
    assert time.perf_counter() - started < 10
    interrupt.clear()


def test_a_solve_that_watches_the_flag_keeps_its_incumbent() -> None:
    interrupt.clear()

    def solver() -> str:
        while not interrupt.requested():
            time.sleep(0.01)
        return "incumbent"

    _request_soon()
    assert run_stage(solver, keeps_result=True, stage="the solve") == "incumbent"
    assert interrupt.requested()
    interrupt.clear()


def test_a_solve_that_ignores_the_flag_is_abandoned_after_the_grace() -> None:
    interrupt.clear()
    _request_soon()
    with pytest.raises(interrupt.Interrupted, match="kept no incumbent"):
        run_stage(lambda: time.sleep(30), keeps_result=True, stage="the solve")
    interrupt.clear()


def test_errors_of_a_stage_reach_the_caller() -> None:
    def bad() -> None:
        raise InputError("broken", field="f", path="p")

    with pytest.raises(InputError, match="p: f: broken"):
        run_stage(bad)


def test_progress_lines_at_most_once_a_second_and_none_under_json(capsys) -> None:
    assert _progress_printer(True) is None
    show = _progress_printer(False)
    for seconds in (0.0, 0.5, 1.2, 1.3, 2.5):
        show(seconds, 10.0 - seconds, 12.0)
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3
    assert "incumbent 10" in lines[0] and "bound 12" in lines[0]


def test_a_result_folder_replaces_the_previous_one_as_a_whole(tmp_path: Path) -> None:
    out = tmp_path / "out"
    for run, names in enumerate((["a", "b"], ["c"])):
        with output_lock(out), result_folder(out) as staging:
            for name in names:
                (staging / name).write_text(str(run))
    assert sorted(p.name for p in out.iterdir()) == ["c"]  # nothing of the first run left
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_a_failed_block_leaves_the_previous_folder(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with output_lock(out), result_folder(out) as staging:
        (staging / "kept").write_text("old")
    with pytest.raises(RuntimeError), output_lock(out), result_folder(out) as staging:
        (staging / "new").write_text("half")
        raise RuntimeError("a failure while writing")
    assert [p.name for p in out.iterdir()] == ["kept"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_option_errors_are_one_line_naming_the_option() -> None:
    result = runner.invoke(app, ["optimize", "x.yaml", "--time-limit", "nan"])
    assert result.exit_code == 2
    assert result.stderr == "camplan: --time-limit: must be a finite number, got nan\n"
    result = runner.invoke(app, ["optimize", "x.yaml", "--cameras", "0"])
    assert result.exit_code == 2
    assert result.stderr.startswith("camplan: --cameras: ")


def test_a_temporary_file_of_a_killed_writer_is_removed_by_the_next_write(tmp_path) -> None:
    import subprocess
    import sys

    from camplan.atomic import write_text

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    orphan = tmp_path / f".m.camplan-{dead}-abc.txt"
    orphan.write_bytes(b"")  # what SIGKILL between create and rename leaves
    mine = tmp_path / f".m.camplan-{__import__('os').getpid()}-xyz.txt"  # a live writer's
    mine.write_bytes(b"")
    write_text(tmp_path / "m.txt", "done")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["m.txt", mine.name])


def test_render_and_validate_take_json(tmp_path: Path) -> None:
    import json

    here = Path(__file__).resolve().parent / "bad_inputs"
    placement = here / "files" / "warn_placement_yaw_contradicts.yaml"
    result = runner.invoke(app, ["render", str(here / "tiny.yaml"), str(placement), "--out",
                                 str(tmp_path / "scene.glb"), "--json"])
    assert result.exit_code == 0, result.output
    shown = json.loads(result.stdout)
    assert shown["cameras"] == 1 and shown["scene"] == str(tmp_path / "scene.glb")
    assert any("cameras[0].yaw_deg" in line for line in shown["warnings"])
    assert (tmp_path / "scene.glb").read_bytes()[:4] == b"glTF"
    result = runner.invoke(app, ["validate", str(here / "tiny.yaml"), "--json"])
    assert result.exit_code == 0, result.output
    shown = json.loads(result.stdout)
    assert shown["candidates"] == 40 and shown["targets"] == 24 and shown["warnings"] == []
    assert shown["estimate"]["pairs"] == 40 * 24
