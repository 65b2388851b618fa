"""Table 3.2: room10 FIX_CAM (k = 2, 8–11 cameras) with the exact BIP and the LP relaxation.

For m = 11, 10, 9, 8 cameras on ``environments/room10.yaml`` (every sample must be seen by
k = 2 cameras, at most one camera per wall location): the covered fraction (objective / total
sample weight), the proven bound and the seconds of

- ``bip`` as it was before the levers of issue 3 (no dominance reduction, no warm start),
- ``bip`` with them: dominated candidates forced out (default) and a warm start from
  ``annealing`` (given a fifth of the time limit), which is also HiGHS's cutoff,
- ``lp``: the LP relaxation's bound and its rounded, repaired placement,

next to the dissertation's lp_solve and greedy figures; then the same on a coarser 2.5 m target
grid (where branch and bound does finish), with the levers and with HiGHS restarts off as
well. Writes ``results/table_3_2.md``.

    python benchmarks/table_3_2.py [--time-limit 60]
"""

from __future__ import annotations

import argparse

import yaml
from _report import ENVIRONMENTS, markdown_table, write_result

import camplan
from camplan.solvers import registered, solve
from camplan.study import Study, parse_study

#: Dissertation Table 3.2 (lp_solve; greedy), m → (fraction, seconds, greedy fraction).
DISSERTATION = {11: (0.99, 1.20, 0.98), 10: (0.98, 46.36, 0.98), 9: (0.97, 113.01, 0.97),
                8: (0.96, 382.72, 0.94)}


def coarse_room10(spacing: float) -> Study:
    """room10 with the target grid spacing changed (everything else as in the file)."""
    path = ENVIRONMENTS / "room10.yaml"
    document = yaml.safe_load(path.read_text())
    document["targets"]["sampling"]["spacing"] = spacing
    spec = parse_study(yaml.safe_dump(document), str(path))
    return Study.from_spec(spec, ENVIRONMENTS, name=f"room10 ({spacing:g} m grid)")


def coarse_section(spacing: float, time_limit: float) -> str:
    base = coarse_room10(spacing).problem()
    total = float(base.weights.sum())
    rows, faster = [], [0, 0]
    for m in (11, 10, 9, 8):
        problem = base.replace(cameras=m)
        runs = [solve(problem, "bip", time_limit=time_limit, reduce=False),
                solve(problem, "bip", time_limit=time_limit, warm_start="annealing"),
                solve(problem, "bip", time_limit=time_limit, warm_start="annealing",
                      highs_options={"mip_allow_restart": False})]
        faster[0] += runs[1].seconds < runs[0].seconds
        faster[1] += runs[2].seconds < runs[0].seconds
        row = [m, f"{runs[0].objective / total:.4f}"]
        for run in runs:
            row += [f"{run.seconds:.2f} ({run.status})", run.info["nodes"]]
        rows.append(row)
        print(" | ".join(str(v) for v in row), flush=True)
    header = ["m", "fraction (optimum)", "bip before s", "nodes", "bip with levers s", "nodes",
              "levers + mip_allow_restart=False s", "nodes"]
    return "\n\n".join([
        f"### The same on a {spacing:g} m target grid\n\n{base.n_targets} samples "
        f"({base.collapsed()[0].n_targets} distinct rows), same candidates, same limit.",
        markdown_table(header, rows),
        f"The levers are faster than the plain model on {faster[0]} of 4 camera counts, with "
        f"restarts off as well on {faster[1]} of 4: the annealing start is already optimal "
        "or close, but the time goes into proving it, which a better incumbent barely "
        "shortens, and HiGHS's presolve already removes most dominated columns itself.",
    ])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--coarse", type=float, default=2.5,
                        help="target spacing of the second table (0: skip it)")
    args = parser.parse_args()

    study = camplan.load_study(ENVIRONMENTS / "room10.yaml")
    base = study.problem()
    total = float(base.weights.sum())
    solve(base.replace(cameras=11), "lp")  # warm-up: HiGHS import and thread pool

    def cell(result) -> tuple[str, str, str]:
        bound = "–" if result.bound is None else f"{result.bound / total:.4f}"
        fraction = f"{result.objective / total:.4f}"
        return fraction, bound, f"{result.seconds:.2f} ({result.status})"

    rows, optimal = [], []
    for m in (11, 10, 9, 8):
        problem = base.replace(cameras=m)
        plain = solve(problem, "bip", time_limit=args.time_limit, reduce=False)
        levers = solve(problem, "bip", time_limit=args.time_limit, warm_start="annealing")
        relaxed = solve(problem, "lp")
        greedy = solve(problem, "greedy") if "greedy" in registered() else None
        optimal.append(levers.status == "optimal")
        paper = DISSERTATION[m]
        rows.append([
            m, *cell(plain), *cell(levers),
            f"{levers.info['warm_start_objective'] / total:.4f}",
            f"{relaxed.objective / total:.4f}", f"{relaxed.bound / total:.4f}",
            f"{relaxed.seconds:.2f}",
            "–" if greedy is None else f"{greedy.objective / total:.4f}",
            f"{paper[0]:.2f}", f"{paper[1]:.2f}", f"{paper[2]:.2f}",
        ])
        print(" | ".join(str(v) for v in rows[-1]), flush=True)

    header = ["m", "bip before: fraction", "bound", "s", "bip with levers: fraction", "bound",
              "s", "annealing start", "lp: rounded", "LP bound", "lp s", "greedy",
              "dissertation lp_solve", "lp_solve s", "dissertation greedy"]
    proven = sum(optimal)
    body = "\n\n".join([
        f"room10: {base.n_targets} target samples (96 positions × 8 orientations; "
        f"{base.collapsed()[0].n_targets} distinct rows), {base.n_candidates} candidates (40 "
        "wall locations × 8 yaws), k = 2, at most one camera per location. Fractions are "
        f"objective / total weight ({total:g}); bounds are proven upper bounds on that fraction "
        f"(time limit {args.time_limit:g} s per bip run; gap 1e-4). 'Before' is `bip` with "
        "`reduce=False` and no warm start; 'with levers' adds the dominance reduction (default) "
        "and `warm_start='annealing'` (its seconds included).",
        markdown_table(header, rows),
        f"bip with the levers proves optimality for {proven} of 4 camera counts within the "
        "limit. Our room10 is not the dissertation's: our visibility model (front-half "
        "orientation test, 60° field of view, 8 yaws per location) leaves far fewer samples "
        "coverable twice (≈ 0.7–0.8 against 0.96–0.99), and the LP relaxation of max "
        "k-coverage is then weak — it spreads the 8–11 cameras fractionally over 20+ "
        "locations so that every sample is seen exactly twice — leaving a 10–15 % gap that "
        "branch and bound closes only slowly.",
        coarse_section(args.coarse, args.time_limit) if args.coarse else "",
    ])
    write_result("table_3_2.md", "Table 3.2 — room10 FIX_CAM, k = 2", body, __file__)


if __name__ == "__main__":
    main()
