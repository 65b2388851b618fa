"""Table 4.1 of the dissertation, re-run with camplan's solvers (issue 4).

On ``complex1`` and ``complex2`` (8 cameras, k = 2) and on ``square`` for 2–8 cameras: the
objective and seconds of the exact BIP (HiGHS, gap 0) and of greedy, swap, marginal,
metropolis and annealing (default options, several seeds), next to the dissertation's
Table 4.1; plus greedy against the optimum for k = 1 (the (1 − 1/e) guarantee). Writes
``results/table_4_1.md`` and the convergence plot ``results/table_4_1_convergence.png``
(objective vs seconds, one line per solver, seed 0).

The exact path (`BIP_OPTIONS`): ``bip`` (HiGHS, gap 0, one thread) warm-started by
annealing (its placement is HiGHS's first incumbent and cutoff) with the Schreier–Sims
symmetry-breaking rows of `camplan.problems.symmetry` (square: the dihedral group, 7 rows;
complex1/complex2: none found). Compared in short runs (one each, load 3.7–8, CPU seconds
to the proof), no path was consistently faster than plain cold-start ``bip``: square m = 4,
k = 2: 8.8 this way, 12.7 plain, 14.2 warm-started only, 12.4 rows only, 10.6 ``auto`` (two
threads); square m = 8, k = 1: 15.7 this way, 10.5 plain, 10.7 warm, 11.4 rows; complex2
m = 8, k = 1: 20.9 warm, 14.0 plain (one run each: differences under ~1.5× are not shown
to be real). The warm start is kept because most k = 2 runs end at the time limit, where the
incumbent is then at least the annealing placement (in the committed run every BIP's answer
equals its warm start's value); the k = 2 proofs stay slow either way (the LP of max
2-coverage is weak).

BIP results are cached in ``results/table_4_1_bip.json``, committed with the table and keyed
by a digest of the problem (matrix, weights, groups, k, m); an entry for a changed
environment or discretization, or made by another exact path, is solved again.
``--rerun-bip`` ignores the cache; ``--bip-time-limit`` caps each BIP run (default
`BIP_TIME_LIMIT` = 300 s, so that a first run fits in about 45 minutes on a loaded machine);
a run stopped by it reports its bound and gap. Measured (2026-12-21, 2 cores shared with
three other developers' jobs, load average 4.8–9): the first run with ``--rerun-bip`` took
2,359 s wall (39 min; 1,183 s CPU) — 7 of the 12 BIPs stopped at the 300 s limit (complex1,
complex2, square m = 3 and 5–8, all k = 2), the other 5 were proven in 113 s together; a
second run without ``--rerun-bip``, every BIP read from the cache, reproduced the table
but for the heuristics' seconds in 120 s wall (75 s CPU, load 3.8–6.1).

    python benchmarks/table_4_1.py --rerun-bip   # everything, solving every BIP again
    python benchmarks/table_4_1.py --seeds 3 --no-square
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from _report import machine_and_load, run_seconds

from camplan import load_study
from camplan.atomic import write_text
from camplan.problems import Problem
from camplan.solvers import _coverage, solve

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
HEURISTICS = ["greedy", "swap", "marginal", "metropolis", "annealing"]
#: Dissertation Table 4.1 (objective, seconds); "Heuristic" is Algorithm 3 (our swap).
PAPER = {
    "complex1": {"bip": (353, 1552.4), "greedy": (339, 0.002014), "swap": (344, 0.0297),
                 "metropolis": (352, 0.6784), "annealing": (350, 1.957046)},
    "complex2": {"bip": (2336, 101320.6), "greedy": (2164, 0.1362), "swap": (2029, 0.440203),
                 "metropolis": (2290, 1.109044), "annealing": (2336, 7.739528)},
}
PAPER_NAMES = {"complex1": "Environment 1", "complex2": "Environment 2"}
TOLERANCE = {"annealing": 0.005, "metropolis": 0.01}
#: The exact path of every BIP entry (see the module docstring for why this one).
BIP_OPTIONS = {"gap": 0.0, "threads": 1, "warm_start": "annealing", "symmetry": True}
BIP_METHOD = ("bip (HiGHS, gap 0, 1 thread) warm-started by annealing, with the "
              "symmetry-breaking rows of camplan.problems.symmetry")
#: Default cap per BIP run, seconds (the first run's budget; see the module docstring).
BIP_TIME_LIMIT = 300.0


def make_problem(environment: str, cameras: int, k: int) -> Problem:
    study = load_study(ROOT / "environments" / f"{environment}.yaml")
    return study.problem(study.visibility(), cameras=cameras, k=k)


def digest(problem: Problem) -> str:
    """Identifies a problem's data (matrix, weights, location groups, k, m, sense)."""
    h = hashlib.sha256()
    for array in (problem.matrix.indptr, problem.matrix.indices, problem.matrix.data,
                  problem.weights, problem.groups.indptr, problem.groups.indices):
        h.update(np.ascontiguousarray(array).tobytes())
    h.update(f"{problem.sense}/{problem.k}/{problem.cameras}".encode())
    return h.hexdigest()[:16]


class BipCache:
    """BIP results by problem digest, stored as JSON next to the report."""

    def __init__(self, path: Path, rerun: bool) -> None:
        self.path = path
        self.entries = {} if rerun or not path.exists() else json.loads(path.read_text())
        #: How many entries this run solved, and the keys it used (solved or read).
        self.solved = 0
        self.used: set[str] = set()

    def get(self, problem: Problem, label: str, time_limit: float) -> dict:
        """The entry of ``problem``, solved by `BIP_OPTIONS` unless the file holds one by the
        same method that is proven or had at least ``time_limit`` seconds."""
        key = digest(problem)
        self.used.add(key)
        entry = self.entries.get(key)
        if (entry is None or entry.get("method") != BIP_METHOD
                or (entry["status"] != "optimal" and entry["time_limit"] < time_limit)):
            print(f"  bip {label}: solving (time limit {time_limit:g} s) ...", flush=True)
            cpu = time.process_time()
            result = solve(problem, "bip", time_limit=time_limit, **BIP_OPTIONS)
            entry = {"label": label, "method": BIP_METHOD, "objective": result.objective,
                     "bound": result.bound, "gap": result.gap, "status": result.status,
                     "seconds": result.seconds, "cpu_seconds": time.process_time() - cpu,
                     "load": os.getloadavg()[1], "nodes": result.info.get("nodes"),
                     "warm_start_objective": result.info.get("warm_start_objective"),
                     "symmetry_pairs": result.info.get("symmetry_pairs"),
                     "chosen": result.chosen.tolist(), "time_limit": time_limit,
                     "trace": [list(row) for row in result.trace],
                     "when": time.strftime("%Y-%m-%d"), "threads": BIP_OPTIONS["threads"]}
            self.entries[key] = entry
            self.solved += 1
            write_text(self.path, json.dumps(self.entries, indent=1))
            print(f"  bip {label}: {entry['status']} {entry['objective']:g} (bound "
                  f"{entry['bound']}) in {entry['seconds']:.1f} s", flush=True)
        return entry


def run_heuristics(problem: Problem, seeds: int) -> dict[str, dict]:
    """Every heuristic with default options on seeds 0..seeds−1 (greedy: one run)."""
    rows = {}
    for name in HEURISTICS:
        runs = [solve(problem, name, seed=seed) for seed in range(1 if name == "greedy"
                                                                  else seeds)]
        for run in runs:
            assert problem.is_feasible(run.chosen), (name, run.message)
        values = np.array([r.objective for r in runs])
        rows[name] = {"values": values, "seconds": np.array([r.seconds for r in runs]),
                      "trace": runs[0].trace, "moves": [r.info.get("moves") for r in runs]}
    return rows


def fmt_values(values: np.ndarray) -> str:
    if values.size == 1 or values.min() == values.max():
        return f"{values[0]:.0f}"
    return f"{values.mean():.1f} [{values.min():.0f}–{values.max():.0f}]"


def environment_table(environment: str, bip: dict, rows: dict[str, dict]) -> list[str]:
    optimum = bip["objective"]
    proven = bip["status"] == "optimal"
    paper = PAPER[environment]
    paper_ip = paper["bip"][0]
    lines = [
        f"### {environment} (dissertation: {PAPER_NAMES[environment]})",
        "",
        "| solver | objective: mean [min–max] | worst / BIP | mean s | dissertation objective |"
        " dissertation / IP | dissertation s |",
        "|---|---|---|---|---|---|---|",
    ]
    if proven:
        gap_note = ""
    else:
        gap_note = (f" (time limit: not proven, bound {bip['bound']:.0f}, gap {bip['gap']:.1%}; "
                    "ratios below are to this incumbent)")
        lines[2] = lines[2].replace("worst / BIP", "worst / BIP incumbent")
    lines.append(f"| bip (exact path above) | {optimum:.0f}{gap_note} | 100% | "
                 f"{bip['seconds']:.1f} | {paper_ip} | 100% | {paper['bip'][1]:g} |")
    for name in HEURISTICS:
        row = rows[name]
        worst = row["values"].min() / optimum
        verdict = ""
        if name in TOLERANCE:
            verdict = " ✓" if worst >= 1 - TOLERANCE[name] else " ✗"
        theirs = paper.get(name)
        paper_cells = (f"{theirs[0]} | {theirs[0] / paper_ip:.1%} | {theirs[1]:g}" if theirs
                       else "— | — | —")
        lines.append(f"| {name} | {fmt_values(row['values'])} | {worst:.2%}{verdict} | "
                     f"{row['seconds'].mean():.3f} | {paper_cells} |")
    return lines


def bound_cell(bip: dict) -> str:
    """'proven' or the bound and gap (the solver's own) of a BIP stopped by its time limit."""
    if bip["status"] == "optimal":
        return "proven"
    return f"{bip['status']}: bound {bip['bound']:.0f}, gap {bip['gap']:.1%}"


def square_table(bips: dict[int, dict], rows: dict[int, dict[str, dict]]) -> list[str]:
    lines = [
        "| m | bip | bip proof | bip s | " + " | ".join(HEURISTICS) + " |",
        "|---|---|---|---|" + "---|" * len(HEURISTICS),
    ]
    for m in sorted(bips):
        bip = bips[m]
        cells = []
        for name in HEURISTICS:
            values = rows[m][name]["values"]
            cells.append(f"{fmt_values(values)} ({values.min() / bip['objective']:.1%})")
        star = "" if bip["status"] == "optimal" else "*"
        lines.append(f"| {m} | {bip['objective']:.0f}{star} | {bound_cell(bip)} | "
                     f"{bip['seconds']:.1f} | "
                     + " | ".join(cells) + " |")
    return lines


def convergence_plot(path: Path, panels: dict[str, tuple[dict, dict]]) -> None:
    """Objective vs seconds (log scale), one line per solver (seed 0), per environment."""
    figure, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 4.6))
    axes = np.atleast_1d(axes)
    colours = dict(zip(["bip", *HEURISTICS], plt.rcParams["axes.prop_cycle"].by_key()["color"],
                       strict=False))
    for axis, (environment, (bip, rows)) in zip(axes, panels.items(), strict=True):
        series = {name: (rows[name]["trace"], rows[name]["seconds"][0]) for name in HEURISTICS}
        if bip.get("trace"):
            series = {"bip": ([tuple(r) for r in bip["trace"]], bip["seconds"]), **series}
        for name, (trace, total) in series.items():
            points = [(max(s, 1e-5), v) for s, v, *_ in trace if v is not None]
            if not points:
                continue
            seconds, values = zip(*points, strict=True)
            # The line runs on to the end of the solve (its total wall time).
            axis.step([*seconds, max(total, seconds[-1])], [*values, values[-1]], where="post",
                      label=name, color=colours[name], marker="." if len(points) < 30 else None)
        if not bip.get("trace"):  # cached without a trace: where the proof finished
            axis.plot([bip["seconds"]], [bip["objective"]], marker="*", markersize=12,
                      linestyle="none", color=colours["bip"],
                      label=f"bip ({bip['status']} after {bip['seconds']:.0f} s)")
        axis.axhline(bip["objective"], color="grey", linestyle="--", linewidth=0.8,
                     label=f"BIP {'optimum' if bip['status'] == 'optimal' else 'incumbent'} "
                           f"{bip['objective']:.0f}")
        axis.set_xscale("log")
        axis.set_xlabel("seconds")
        axis.set_ylabel("objective (samples seen k = 2 times)")
        axis.set_title(f"{environment}, 8 cameras, k = 2")
        top = bip["objective"]
        axis.set_ylim(top * 0.6, top * 1.03)
        axis.legend(fontsize=8, loc="lower right")
        axis.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def _solved_phrase(solved: int, used: int) -> str:
    """How many of the run's ``used`` BIPs it solved and how many came from the cache."""
    if solved == used:
        return f"all {used} BIPs solved in it"
    if solved == 0:
        return f"all {used} BIPs read from the cache"
    return f"{solved} of {used} BIPs solved in it, the other {used - solved} read from the cache"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds per randomized solver")
    parser.add_argument("--bip-time-limit", type=float, default=BIP_TIME_LIMIT,
                        help="seconds per BIP run (default %(default)g)")
    parser.add_argument("--rerun-bip", action="store_true", help="ignore the BIP cache")
    parser.add_argument("--no-square", action="store_true", help="skip the 2–8 camera sweep")
    args = parser.parse_args()
    load_at_start = " / ".join(f"{value:.1f}" for value in os.getloadavg())
    cpu_at_start = time.process_time()
    _coverage.warm_up()
    cache = BipCache(RESULTS / "table_4_1_bip.json", args.rerun_bip)

    lines = [
        "# Table 4.1 re-run: approximate solvers vs the exact BIP",
        "",
        "Generated by `python benchmarks/table_4_1.py` "
        f"({time.strftime('%Y-%m-%d')}, {platform.machine()}, Python "
        f"{platform.python_version()}). FIX, 8 cameras, k = 2, one camera per mount location,"
        " as in §4.3.2. Randomized solvers: default options, "
        + ("seed 0" if args.seeds == 1 else f"seeds 0–{args.seeds - 1}")
        + "; seconds are wall time per solve (numba kernels compiled "
        "beforehand). BIP, the exact path: " + BIP_METHOD + " (`bip` with "
        "`warm_start=\"annealing\", symmetry=True`; the rows exist only where symmetries are "
        "found — square's dihedral group, none in complex1/complex2), time limit "
        f"{args.bip_time_limit:g} s per run, seconds are wall time including the warm start; "
        "cached in `results/table_4_1_bip.json` (keyed by a digest of the problem). "
        "Plain `bip` from a cold start was not run here, so its seconds are not shown.",
        "",
        "**Our environments are not the dissertation's.** `complex1`/`complex2` are "
        "re-creations of Fig. 4.2 (obstacles, a secured area sampled 4× denser) with our "
        "visibility model and discretization, so objectives are not comparable in absolute "
        "terms — compare the ratios to the optimum (\"worst / BIP\" is the worst seed). "
        "The dissertation's times are 2008 MATLAB/C on a 2.8 GHz Core 2 Duo.",
        "",
    ]
    panels = {}
    for environment in ("complex1", "complex2"):
        problem = make_problem(environment, 8, 2)
        print(f"{environment}: {problem}", flush=True)
        bip = cache.get(problem, f"{environment} m=8 k=2", args.bip_time_limit)
        rows = run_heuristics(problem, args.seeds)
        panels[environment] = (bip, rows)
        table = environment_table(environment, bip, rows)
        print("\n".join(table), flush=True)
        lines += [*table, "", f"Problem: {problem.n_targets} target samples × "
                  f"{problem.n_candidates} candidates, {problem.matrix.nnz} non-zeros.", ""]

    lines += ["### Greedy against the optimum for k = 1 (guarantee: ≥ 1 − 1/e = 63.2 %)", "",
              "| environment | greedy | BIP optimum | greedy / optimum | greedy's bound |"
              " BIP proof | BIP s |",
              "|---|---|---|---|---|---|---|"]
    for environment in ("complex1", "complex2", "square"):
        problem = make_problem(environment, 8, 1)
        bip = cache.get(problem, f"{environment} m=8 k=1", args.bip_time_limit)
        greedy = solve(problem, "greedy")
        bound = "—" if greedy.bound is None else f"{greedy.bound:.0f}"
        star = "" if bip["status"] == "optimal" else "*"
        lines.append(f"| {environment} | {greedy.objective:.0f} | {bip['objective']:.0f}{star} |"
                     f" {greedy.objective / bip['objective']:.1%} | {bound} | {bound_cell(bip)} |"
                     f" {bip['seconds']:.1f} |")
    lines += ["", "The bound is 2 × objective here (one camera per location makes the "
              "constraint a matroid, where greedy guarantees 1/2); without location groups "
              "it is objective / (1 − 1/e).", ""]

    if not args.no_square:
        bips, rows_by_m = {}, {}
        for m in range(2, 9):
            problem = make_problem("square", m, 2)
            bips[m] = cache.get(problem, f"square m={m} k=2", args.bip_time_limit)
            rows_by_m[m] = run_heuristics(problem, args.seeds)
            print(f"square m={m}: bip {bips[m]['objective']}", {
                name: fmt_values(rows_by_m[m][name]["values"]) for name in HEURISTICS},
                flush=True)
        lines += ["### square, 2–8 cameras (§4.3.1, Fig. 4.1c–f)", "",
                  "Objective (mean [min–max] over seeds) and worst seed / BIP optimum "
                  "(* : the BIP's incumbent, not proven within its time limit).", "",
                  *square_table(bips, rows_by_m), ""]
    lines += [
        "### Notes", "",
        "- **greedy** is Algorithm 2 with the k-split gain Σ ρ_j min(c_j, k): for k = 2 it "
        "prefers cameras that see many samples not yet seen twice, whether or not another "
        "camera already sees them, so it spreads cameras out and can end with few samples seen "
        "twice — the weakness §4.2.1 describes (\"no local optimum can be calculated\" "
        "for the first k − 1 cameras). For k = 1 it is the classic max-coverage greedy.",
        "- **swap** (Algorithm 3) from a random start can stop at objective 0 for k = 2 with few"
        " cameras: when no sample is seen twice, no single exchange makes one seen twice, so "
        "there is no improving move (a plateau, not a bug). `start=\"greedy\"` or "
        "`restarts=` avoid it; metropolis/annealing cross such plateaus by accepting equal "
        "and worse moves.",
        "- **metropolis** and **annealing** end with a best-improvement exchange descent "
        "(`polish=True`, default) from the best placement they sampled.", ""]

    plot = RESULTS / "table_4_1_convergence.png"
    convergence_plot(plot, panels)
    lines += ["### Convergence", "",
              f"![objective vs seconds]({plot.name})", "",
              "Best objective so far against wall time (log scale), seed 0 of every solver; "
              "the BIP line is HiGHS's incumbent when its run recorded a trace.", ""]
    lines += ["### Run", "",
              f"This run: {run_seconds():.0f} s wall, {time.process_time() - cpu_at_start:.0f} s"
              f" CPU; {_solved_phrase(cache.solved, len(cache.used))}. Load average (1 / 5 / "
              "15 min) at the start: "
              f"{load_at_start}. {machine_and_load()}.", ""]
    text = "\n".join(lines)
    write_text(RESULTS / "table_4_1.md", text)
    print(f"wrote {RESULTS / 'table_4_1.md'} and {plot}")


if __name__ == "__main__":
    main()
