"""Shared test fixtures: expensive instances built once per session, and a guard that no test
leaves the process-wide stop flag (`camplan.interrupt`) set for the next one."""

from __future__ import annotations

import pytest
from solver_instances import hard_instance

from camplan import interrupt


@pytest.fixture(scope="session")
def hard_problem():
    """`solver_instances.hard_instance()`, built once (FIX k = 2, 1500 × 120)."""
    return hard_instance()


@pytest.fixture(autouse=True)
def _no_stop_request_leaks():
    yield
    interrupt.clear()
