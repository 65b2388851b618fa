"""Stopping rules as objects, and the `Clock` that a solve consults (pymoo ``termination/`` style).

Every solver loop asks ``clock.expired()`` between chunks of work; the clock holds the rules
(`TimeLimit`, `Interrupt` — the process-wide Ctrl-C flag of `camplan.interrupt` — and any the
caller adds) and remembers which one fired first (``clock.reason``: "time_limit" or
"interrupted"), so `Solver.finish` reports the right status without each solver parsing its
limits. `MaxIterations` is the one check of a ``max_iterations`` option (a count of the
solver's own unit of work: additions, moves, proposals, draws).

The clock also carries the optional ``progress`` callable ``(seconds, objective, bound)`` of
`camplan.solvers.solve`: `Clock.report` calls it when the incumbent or the bound changes, and
`Clock.expired` calls it at least about once a second with the last known values (a
heartbeat), so a long solve is never silent.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any

from camplan import interrupt

__all__ = ["Clock", "Interrupt", "MaxIterations", "Progress", "TimeLimit", "Trace",
           "best_so_far"]

#: ``progress(seconds, objective, bound)``; objective/bound None while unknown.
Progress = Callable[[float, "float | None", "float | None"], None]

#: Seconds between heartbeat calls of ``progress`` during a long solve.
HEARTBEAT = 1.0


class TimeLimit:
    """Stop once ``seconds`` of wall time have passed since the clock started."""

    reason = "time_limit"

    def __init__(self, seconds: float) -> None:
        self.seconds = float(seconds)

    def done(self, clock: Clock) -> bool:
        return clock.elapsed() >= self.seconds


class Interrupt:
    """Stop once `camplan.interrupt.requested()` (Ctrl-C, or `interrupt.request()`)."""

    reason = "interrupted"

    def done(self, clock: Clock) -> bool:
        return interrupt.requested()


class MaxIterations:
    """A cap on a solver's own unit of work; ``None`` means no cap.

    ``MaxIterations.parse(value)`` is the one validation of every ``max_iterations`` option.
    """

    reason = "max_iterations"

    def __init__(self, limit: int | None) -> None:
        self.limit = limit

    @classmethod
    def parse(cls, value: Any, label: str = "max_iterations") -> int | None:
        """``value`` checked: None or an integer ≥ 0 (ValueError otherwise)."""
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < 0):
            raise ValueError(f"{label} must be None or an integer >= 0, got {value!r}")
        return value

    def reached(self, count: int) -> bool:
        return self.limit is not None and count >= self.limit

    def left(self, count: int) -> int | None:
        return None if self.limit is None else max(self.limit - count, 0)


class Clock:
    """Wall time since the solve started, the stopping rules, and the progress reports.

    ``time_limit``: seconds or None; ``progress``: see the module docstring; ``rules``:
    extra rule objects with ``reason`` and ``done(clock)``. ``reason`` is None until a rule
    fires, then the first rule's reason ("interrupted" before "time_limit").
    """

    def __init__(self, time_limit: float | None = None, progress: Progress | None = None,
                 rules: Iterable[Any] = ()) -> None:
        self.start = time.perf_counter()
        self.time_limit = time_limit
        self.progress = progress
        self.rules: list[Any] = [Interrupt()]
        if time_limit is not None:
            self.rules.append(TimeLimit(time_limit))
        self.rules.extend(rules)
        self.reason: str | None = None
        self._last = (None, None)
        self._last_call = -HEARTBEAT

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def remaining(self, floor: float = 0.01) -> float | None:
        """Seconds left (at least ``floor``), or None without a limit."""
        if self.time_limit is None:
            return None
        return max(self.time_limit - self.elapsed(), floor)

    def expired(self) -> bool:
        """Whether a rule says stop (remembered in ``reason``); also the progress heartbeat."""
        if self.progress is not None and self.elapsed() - self._last_call >= HEARTBEAT:
            self._call(*self._last)
        if self.reason is None:
            for rule in self.rules:
                if rule.done(self):
                    self.reason = rule.reason
                    break
        return self.reason is not None

    @property
    def interrupted(self) -> bool:
        """Whether the solve was stopped by `camplan.interrupt` (seen by `expired`)."""
        return self.reason == "interrupted"

    def stop_status(self) -> str:
        """The status of a solve cut short: "interrupted" or "time_limit"."""
        return "interrupted" if self.interrupted or interrupt.requested() else "time_limit"

    def report(self, objective: float | None, bound: float | None = None) -> None:
        """A new incumbent value and/or bound: call ``progress`` if either changed."""
        if (objective, bound) != self._last:
            self._last = (objective, bound)
            self._call(objective, bound)

    def _call(self, objective: float | None, bound: float | None) -> None:
        if self.progress is not None:
            self._last_call = self.elapsed()
            self.progress(self._last_call, objective, bound)


class Trace(list):
    """A solver's trace [(seconds, objective, bound)] that reports every row to its clock."""

    def __init__(self, clock: Clock, rows: Iterable[tuple] = ()) -> None:
        super().__init__(rows)
        self.clock = clock

    def append(self, row: tuple) -> None:  # type: ignore[override]
        super().append(row)
        self.clock.report(row[1], row[2])


def best_so_far(trace: list, sense: str) -> list:
    """The best-so-far envelope of a trace (e.g. across restarts): rows without an objective
    dropped, then only the rows that improve on every earlier one."""
    result = []
    best = None
    for seconds, value, bound in trace:
        if value is None:
            continue
        if best is None or (value < best if sense == "min" else value > best):
            best = value
            result.append((seconds, value, bound))
    return result
