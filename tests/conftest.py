"""Shared test fixtures: expensive instances built once per session, a guard that no test
leaves the process-wide stop flag (`camplan.interrupt`) set for the next one, the CLI's
click command built once for every in-process `CliRunner` run, and the longest test files
collected first and grouped by file so that `make test`'s two xdist workers finish together."""

from __future__ import annotations

import functools

import pytest
import typer.testing
from solver_instances import hard_instance

from camplan import interrupt

# typer's CliRunner.invoke(app) rebuilds the whole click command tree — every command's
# signature, its type hints evaluated — on each call: about 40 % of an in-process CLI run that
# stops at bad input. The apps are complete once imported, so one build per app is the same
# command (a missing private name only makes the runs slower again).
if hasattr(typer.testing, "_get_command"):
    typer.testing._get_command = functools.cache(typer.testing._get_command)


#: Test files by how long they take (wall seconds on a loaded machine, longest first; the
#: others follow in their own order). `make test` runs ``--dist loadgroup
#: --no-loadscope-reorder``: each worker takes the next whole group (`xdist_group` below) in
#: collection order, so with the long ones first a short one — not a 30 s notebook or
#: SIGKILL file — is what finishes last. (xdist's own reordering sorts by the number of
#: tests, which put the files with two slow tests at the very end.)
LONGEST_FIRST = [
    "test_solvers_conformance.py",
    "test_sdp.py",
    "test_notebooks.py",
    "test_scale_cli.py",
    "test_cli.py",
    "test_reference_loop.py",
    "test_kill.py",
    "test_bad_inputs.py",
    "test_frames_exact.py",
    "test_problems.py",
    "test_dask.py",
    "test_browser.py",
    "test_solvers_bip.py",
    "test_service_faults.py",
    "test_solvers_approximate.py",
    "test_auto.py",
    "test_frames_approx.py",
    "test_sigint.py",
    "test_report_installation.py",
    "test_service_bad_input.py",
    "test_occlusion_discretization.py",
    "test_min_cameras.py",
    "test_service_api.py",
]

#: Files run on the worker of another file. `solver_instances.solved` caches the seed-0 runs
#: per process: test_sdp checks the conformance suite's own sdp runs (about 5 CPU s of SCS)
#: only when both files run in the same worker.
SAME_WORKER = {"test_sdp.py": "test_solvers_conformance.py"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Longest files first (a stable sort: the order inside each file is kept), and each file
    one xdist group, so that ``--dist loadgroup`` sends whole files (as ``loadfile`` would)
    and the `SAME_WORKER` ones together."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
    for item in items:
        name = item.path.name
        item.add_marker(pytest.mark.xdist_group(SAME_WORKER.get(name, name)))


@pytest.fixture(scope="session")
def hard_problem():
    """`solver_instances.hard_instance()`, built once (FIX k = 2, 1500 × 120)."""
    return hard_instance()


@pytest.fixture(autouse=True)
def _no_stop_request_leaks():
    yield
    interrupt.clear()
