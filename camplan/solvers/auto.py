"""``auto``: a portfolio of camplan's solvers within one time budget.

1. ``greedy`` — an answer at once (and, for k = 1 FIX, its (1 − 1/e) bound);
2. a heuristic (``annealing`` by default) for ``heuristic_share`` of the budget (default
   0.6 beside bip — it runs on a second thread, and annealing alone needed up to 18 s of a
   30 s budget for its best on `benchmarks/auto_portfolio.py`'s instances — and 0.2 before
   bip-benders, which waits for it), started from nothing (its own random / greedy start,
   so it explores on its own; it ends earlier when its own schedule does);
3. an exact member — ``bip-benders`` when it handles the problem and the collapsed target
   rows outnumber the candidates ``benders_ratio`` times (default 8: in
   `benchmarks/vs_chama.py` at 30 s, bip's bound was the tighter one at 4.5 rows per
   candidate and bip-benders' by far at 9.4 and beyond), else ``bip``;
4. the bound: the exact member's proven bound, or the LP relaxation's when it has none.

**Out of core** (a `ColumnSource` matrix, e.g. a sharded visibility matrix): the heuristic,
the exact member and the LP need the matrix in memory, so auto runs ``greedy`` alone (it
reads the blocks) and says so: ``info["out_of_core"]`` and the message; greedy's
``evaluations``, ``entries`` and ``blocks_read`` are in ``info`` too.

**The rule of the budget.** With a time limit and ``bip`` as the exact member, the proof
never waits for the heuristic: bip starts right after greedy (warm-started from greedy's
placement) with the *whole* remaining budget, the heuristic runs beside it in a second
thread (its numba kernels release the GIL, HiGHS's ``run`` too) for its share, and its
placement is handed to HiGHS through the user-solution callback as soon as it is ready
(a cutoff from then on). So bip's proof gets what bip alone would get — the only
difference is that its incumbent is at least as good — and auto's gap is never larger than
bip-alone's but for the CPU the second thread takes on a loaded machine. Otherwise
(no time limit, or ``bip-benders``, whose SCIP callbacks are Python and hold the GIL) the
members run one after another, each warm-started from the best placement so far.
After Ctrl-C auto waits at most `INTERRUPT_GRACE` seconds for bip's thread, then answers
with what the other members found (status "interrupted"); the abandoned HiGHS stops at its
next callback (in its root sub-MIP heuristics that can be seconds away; the interpreter's
exit waits for it).

The result is the best placement any member found (exactly re-evaluated), the tightest
proven bound of any member, and the gap between them. The trace holds every improvement of
the incumbent or the bound in time order, and ``info["improvements"]`` names the member
behind each one; ``info["found_by"]`` names the member whose placement is returned. By
construction the answer is never worse than what a member returned at its share of the
budget.

Deterministic for a seed without a time limit (the members then run one after another to
their own ends); under a time limit, like every member stopped by the clock, it is not.
"""

from __future__ import annotations

import atexit
import threading
from typing import Any

import numpy as np

from camplan import interrupt
from camplan.problems import Problem
from camplan.solvers.base import (
    Capabilities,
    Solver,
    SolveResult,
    SolverUnavailableError,
    UnsupportedProblemError,
)
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock

__all__ = ["Auto"]

#: The heuristic member draws random moves from the seed.
RANDOMIZED = True
#: Once a stop was requested, the LP bound is still computed up to this many matrix nonzeros
#: (milliseconds of HiGHS); beyond, the interrupted answer has no bound rather than a wait.
INTERRUPTED_LP_NONZEROS = 20_000
#: After a stop request, seconds auto waits for bip's thread before answering without it
#: (HiGHS sees the request only at its next callback, in some phases seconds later; the CLI
#: gives a solve half a second to return its incumbent).
INTERRUPT_GRACE = 0.1
#: Seconds between checks for a stop request while waiting for bip's thread.
POLL = 0.05
#: The one member that reads an out-of-core matrix (module docstring).
OUT_OF_CORE = "greedy"
#: What auto says (``info["out_of_core"]``, the message) when it runs it alone.
OUT_OF_CORE_NOTE = (f"out of core: auto ran {OUT_OF_CORE} alone (its other members and the "
                    "LP bound need the matrix in memory)")
#: The heuristic's default share of the budget beside bip (its own thread) and before
#: bip-benders (which waits for it).
SHARE_BESIDE = 0.6
SHARE_BEFORE = 0.2


@register
class Auto(Solver):
    """The portfolio described in the module docstring.

    Parameters
    ----------
    heuristic:
        The registered heuristic run second (default "annealing"); None skips it.
    heuristic_share:
        Fraction of the budget the heuristic may use (None: `SHARE_BESIDE` beside bip,
        `SHARE_BEFORE` before bip-benders).
    exact:
        "bip", "bip-benders", or None to choose (see the module docstring).
    benders_ratio:
        Collapsed rows per candidate above which ``bip-benders`` is chosen.
    heuristic_options, exact_options:
        Options of the members (e.g. ``{"max_iterations": 200_000}``, ``{"gap": 0}``).
    """

    name = "auto"
    capabilities = Capabilities(senses=frozenset({"min", "fix"}),
                                features=Problem.FEATURES | {"out_of_core"},
                                exact=True, has_bound=True, randomized=RANDOMIZED)

    def __init__(self, heuristic: str | None = "annealing", heuristic_share: float | None = None,
                 exact: str | None = None, benders_ratio: float = 8.0,
                 heuristic_options: dict[str, Any] | None = None,
                 exact_options: dict[str, Any] | None = None) -> None:
        if heuristic_share is not None and not 0 <= heuristic_share < 1:
            raise ValueError(f"heuristic_share must lie in [0, 1), got {heuristic_share!r}")
        if exact not in (None, "bip", "bip-benders"):
            raise ValueError(f"exact must be None, 'bip' or 'bip-benders', got {exact!r}")
        if not benders_ratio > 0:
            raise ValueError(f"benders_ratio must be > 0, got {benders_ratio!r}")
        self.heuristic = heuristic
        self.heuristic_share = None if heuristic_share is None else float(heuristic_share)
        self.exact = exact
        self.benders_ratio = float(benders_ratio)
        self.heuristic_options = dict(heuristic_options or {})
        self.exact_options = dict(exact_options or {})

    @classmethod
    def supports(cls, problem: Problem) -> tuple[bool, str]:
        """As `Solver.supports`; an out-of-core problem as its member `OUT_OF_CORE` does."""
        if problem.out_of_core:
            from camplan.solvers import get_solver

            ok, why = get_solver(OUT_OF_CORE).supports(problem)
            return ok, why and f"solver {cls.name!r} runs {OUT_OF_CORE!r} out of core: {why}"
        return super().supports(problem)

    def prepare(self) -> None:
        """The members' own preparation (compiling the heuristics' numba kernels), before
        the clock starts."""
        from camplan.solvers import get_solver

        for name in ("greedy", self.heuristic):
            if name is not None:
                get_solver(name)().prepare()

    def exact_member(self, problem: Problem) -> str:
        """The exact member this problem gets (see the module docstring)."""
        if self.exact is not None:
            return self.exact
        from camplan.solvers import get_solver

        benders = get_solver("bip-benders")
        if benders.is_available()[0] and benders.supports(problem)[0]:
            rows = problem.collapsed()[0].n_targets
            if rows >= self.benders_ratio * max(problem.n_candidates, 1):
                return "bip-benders"
        return "bip"

    def _exact_options(self, portfolio: _Portfolio) -> dict[str, Any]:
        """The exact member's options: the caller's, warm-started from the best so far."""
        options = dict(self.exact_options)
        if portfolio.best is not None:
            options.setdefault("warm_start", portfolio.best.chosen)
        return options

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        from camplan.solvers import get_solver

        portfolio = _Portfolio(problem, clock)
        if problem.out_of_core:  # the one member that reads blocks, with the whole budget
            portfolio.run(OUT_OF_CORE, get_solver(OUT_OF_CORE)(), clock.remaining(), seed)
            return self._answer(problem, clock, portfolio, None, OUT_OF_CORE_NOTE)
        greedy = get_solver("greedy")
        if greedy.supports(problem)[0]:
            portfolio.run("greedy", greedy(), None, seed)
        heuristic = None
        if self.heuristic is not None:
            member = get_solver(self.heuristic)
            if member.supports(problem)[0]:
                heuristic = member(**self.heuristic_options)
        exact_name = self.exact_member(problem)
        beside = time_limit is not None and exact_name == "bip"
        fraction = self.heuristic_share if self.heuristic_share is not None else (
            SHARE_BESIDE if beside else SHARE_BEFORE)
        share = None if time_limit is None else fraction * time_limit
        if share is not None and share <= 0:
            heuristic = None

        def stopped() -> bool:
            return interrupt.requested() or portfolio.proven_infeasible or portfolio.closed()

        if beside and heuristic is not None and not stopped():
            # Beside: bip gets the whole budget from the start, the heuristic a second thread.
            mailbox = _Mailbox()
            stop = threading.Event()
            exact = get_solver(exact_name)(incumbents=mailbox.take, stop=stop.is_set,
                                           **self._exact_options(portfolio))
            worker = _Member(portfolio, exact_name, exact, clock.remaining(), seed, stop)
            worker.start()
            portfolio.run(self.heuristic, heuristic, share, seed, handed_to=mailbox)
            worker.finish()
        else:
            if heuristic is not None and not stopped():
                portfolio.run(self.heuristic, heuristic, share, seed)
            if not stopped():
                exact = get_solver(exact_name)(**self._exact_options(portfolio))
                portfolio.run(exact_name, exact, clock.remaining(), seed)
        # After Ctrl-C the caller waits for the incumbent: the LP only where it is quick.
        quick = problem.matrix.nnz <= INTERRUPTED_LP_NONZEROS
        if portfolio.bound is None and not portfolio.proven_infeasible and (
                quick or not interrupt.requested()):
            # a quick LP runs to its end even when the budget is spent (on a loaded machine
            # the exact member may stop before its root bound): the portfolio owes a bound
            portfolio.lp_bound(None if quick else clock.remaining())
        return self._answer(problem, clock, portfolio, exact_name)

    def _answer(self, problem: Problem, clock: Clock, portfolio: _Portfolio,
                exact_name: str | None, note: str = "") -> SolveResult:
        """The portfolio's result: its best placement, tightest bound, status and who found
        what (module docstring); ``note`` goes to ``info["out_of_core"]`` and the message."""
        fix = problem.sense == "fix"
        best = portfolio.best
        exact = portfolio.results.get(exact_name) if exact_name else None
        if portfolio.proven_infeasible:
            status = "infeasible"
        elif best is None:
            status = "time_limit" if clock.expired() else "error"
        elif portfolio.closed() or (exact is not None and exact.status == "optimal"):
            status = "optimal"
        elif interrupt.requested() or (exact is not None and exact.status == "interrupted"):
            status = "interrupted"
        elif clock.expired() or (exact is not None and exact.status == "time_limit"):
            status = "time_limit"
        else:
            status = "feasible"
        if status == "optimal" and best is not None and exact is not None:
            # The exact member proved its own incumbent; a heuristic's equal placement stands.
            worse = (best.objective < exact.objective) if fix else (
                best.objective > exact.objective)
            if worse:
                best = exact
        trace, improvements = portfolio.history()
        info = {
            "members": ",".join(portfolio.results),
            "exact_member": exact_name,
            "found_by": portfolio.found_by,
            "improvements": _summary(improvements),
            "improvement_log": improvements,
        }
        if note:  # greedy ran alone: its reading of the blocks too
            info["out_of_core"] = note
            work = portfolio.results[OUT_OF_CORE].info
            info.update({key: work[key] for key in ("evaluations", "entries", "blocks_read")
                         if key in work})
        for name, result in portfolio.results.items():
            info[f"{name}_objective"] = result.objective
            info[f"{name}_status"] = result.status
            info[f"{name}_seconds"] = result.seconds
        message = "; ".join([note] * bool(note) + [
            f"{name}: {result.message}" for name, result in portfolio.results.items()
            if result.message])
        return self.finish(problem, clock, None if best is None else best.chosen, status,
                           portfolio.bound, trace, message, info)


class _Mailbox:
    """The newest placement a heuristic handed over, taken once by the exact member."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._placement: np.ndarray | None = None

    def put(self, placement: np.ndarray) -> None:
        with self._lock:
            self._placement = placement

    def take(self) -> np.ndarray | None:
        with self._lock:
            placement, self._placement = self._placement, None
        return placement


class _Member(threading.Thread):
    """A member solving in a second thread; `finish` waits and re-raises its error."""

    def __init__(self, portfolio: _Portfolio, name: str, solver: Solver,
                 time_limit: float | None, seed: int, stop: threading.Event) -> None:
        super().__init__(name=f"camplan-auto-{name}", daemon=True)
        self.portfolio, self.member = portfolio, (name, solver, time_limit, seed)
        self.stop = stop
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self.portfolio.run(*self.member)
        except BaseException as error:  # handed to the caller's thread by finish()
            self.error = error

    def finish(self) -> None:
        """Wait for the member; after a stop request only `INTERRUPT_GRACE` seconds more,
        then leave it (a daemon; HiGHS stops at its next callback) and drop its answer."""
        while self.is_alive():
            self.join(POLL)
            if interrupt.requested():
                self.join(INTERRUPT_GRACE)
                break
        if self.is_alive():
            self.stop.set()  # HiGHS stops at its next callback, whatever the flag is by then
            self.portfolio.abandon()
            _ABANDONED.append(self)
            return
        if self.error is not None:
            raise self.error


#: Members left running after a stop request; joined when the interpreter exits, because a
#: HiGHS thread still running at shutdown aborts the process ("terminate called ...").
_ABANDONED: list[_Member] = []
#: Seconds the exit waits for each of them (HiGHS stops at its next callback).
EXIT_WAIT = 30.0


@atexit.register
def _join_abandoned() -> None:
    for member in _ABANDONED:
        member.join(EXIT_WAIT)


class _Portfolio:
    """Runs members (possibly two at once) and keeps the best placement, the tightest bound
    and every member's improvements; `history` merges them into one trace in time order."""

    def __init__(self, problem: Problem, clock: Clock) -> None:
        self.problem, self.clock = problem, clock
        self.fix = problem.sense == "fix"
        self.best: SolveResult | None = None
        self.found_by = ""
        self.bound: float | None = None
        #: (seconds, member, objective or None, bound or None), in the order reported.
        self.events: list[tuple[float, str, float | None, float | None]] = []
        self.results: dict[str, SolveResult] = {}
        self.proven_infeasible = False
        #: Set once the portfolio answered without a member still running: its late
        #: reports and result are dropped.
        self.abandoned = False
        self._lock = threading.RLock()

    def abandon(self) -> None:
        with self._lock:
            self.abandoned = True

    def closed(self) -> bool:
        """Whether the best placement meets the tightest bound (nothing left to prove)."""
        if self.best is None or self.bound is None:
            return False
        from camplan.solvers.base import _tightened

        bound = _tightened(self.problem, self.bound)
        gap = bound - self.best.objective if self.fix else self.best.objective - bound
        return gap <= 1e-9 * max(1.0, abs(self.best.objective))

    def better(self, value: float, than: float | None) -> bool:
        if than is None:
            return True
        return value > than + 1e-9 if self.fix else value < than - 1e-9

    def tighter(self, value: float, than: float | None) -> bool:
        if than is None:
            return True
        return value < than - 1e-9 if self.fix else value > than + 1e-9

    def run(self, name: str, solver: Solver, time_limit: float | None, seed: int,
            handed_to: _Mailbox | None = None) -> None:
        """Solve with member ``name``; its placement also goes to ``handed_to``."""
        offset = self.clock.elapsed()
        try:
            result = solver.solve(self.problem, time_limit=time_limit, seed=seed,
                                  progress=self.forward)
        except (UnsupportedProblemError, SolverUnavailableError):
            return
        if handed_to is not None and result.has_placement:
            handed_to.put(result.chosen)
        with self._lock:
            if self.abandoned:
                return
            self.results[name] = result
            if result.status == "infeasible" and solver.capabilities.exact:
                self.proven_infeasible = True
            for seconds, objective, bound in result.trace:
                self.offer(name, offset + seconds, objective, bound, None)
            self.offer(name, self.clock.elapsed(), result.objective, result.bound,
                       result if result.has_placement else None)

    def forward(self, seconds: float, objective: float | None, bound: float | None) -> None:
        """A member's progress report, as the portfolio's: the best of it and what the
        portfolio already holds, reported on the portfolio's clock."""
        with self._lock:
            if self.abandoned:
                return
            incumbent = None if self.best is None else self.best.objective
            if objective is not None and self.better(objective, incumbent):
                incumbent = objective
            tightest = self.bound
            if bound is not None and np.isfinite(bound) and self.tighter(bound, tightest):
                tightest = float(bound)
            self.clock.report(incumbent, tightest)
            self.clock.expired()  # the portfolio's heartbeat

    def offer(self, name: str, seconds: float, objective: float | None,
              bound: float | None, result: SolveResult | None) -> None:
        """A value and/or bound member ``name`` reached at ``seconds`` (with its placement
        when ``result`` is given)."""
        with self._lock:
            current = None if self.best is None else self.best.objective
            if result is not None and self.better(result.objective, current):
                self.best, self.found_by = result, name
            if bound is not None and np.isfinite(bound):
                bound = float(bound)
                if self.tighter(bound, self.bound):
                    self.bound = bound
            else:
                bound = None
            self.events.append((seconds, name, objective, bound))

    def history(self) -> tuple[list[tuple[float, float | None, float | None]],
                               list[tuple[float, str, str]]]:
        """(trace, improvements): the running best placement value and tightest bound at
        every improvement, in time order, and which member made each one."""
        trace: list[tuple[float, float | None, float | None]] = []
        improvements: list[tuple[float, str, str]] = []
        incumbent = bound = None
        for seconds, name, objective, offered in sorted(self.events, key=lambda e: e[0]):
            improved = False
            if objective is not None and self.better(objective, incumbent):
                incumbent = objective
                improvements.append((seconds, name, f"placement {objective:g}"))
                improved = True
            if offered is not None and self.tighter(offered, bound):
                bound = offered
                improvements.append((seconds, name, f"bound {offered:g}"))
                improved = True
            if improved:
                trace.append((seconds, incumbent, bound))
        return trace, improvements

    def lp_bound(self, time_limit: float | None) -> None:
        from camplan.solvers.bounds import bound

        try:
            value = bound(self.problem, "lp", time_limit=time_limit)
        except (UnsupportedProblemError, SolverUnavailableError, ValueError, RuntimeError):
            return  # RuntimeError: the LP stopped at its limit without a bound
        self.offer("lp", self.clock.elapsed(), None, value, None)


def _summary(improvements: list[tuple[float, str, str]]) -> str:
    """The improvement log in words, runs of one member and kind merged:
    "greedy 0.00–0.02 s: placement 0 → 1242; annealing 0.52–0.94 s: placement 1250 → 1302"."""
    runs: list[list] = []
    for seconds, who, what in improvements:
        kind, value = what.split(" ", 1)
        if runs and runs[-1][0] == who and runs[-1][1] == kind:
            runs[-1][3], runs[-1][5] = seconds, value
        else:
            runs.append([who, kind, seconds, seconds, value, value])
    parts = []
    for who, kind, first, last, start, end in runs:
        when = f"{first:.2f} s" if first == last else f"{first:.2f}–{last:.2f} s"
        what = start if start == end else f"{start} → {end}"
        parts.append(f"{who} {when}: {kind} {what}")
    return "; ".join(parts)
