"""Table 3.2: room10 FIX_CAM (k = 2, 8–11 cameras) with the exact BIP and the LP relaxation.

First the dissertation's own setting: Table 3.2 was solved "using the same environment as in
Figure 3.6c", the target grid of Algorithm 1's third iteration. Two readings of that grid:
Algorithm 1's own rule (a lattice through the centre, at least one interval from the walls:
45 free positions × 8 orientations; `refinement_grid(study, 3)`) and the earlier cell-centre
reading (20 positions; `refinement_grid(study, 3, layout="cells")`); the dissertation states
neither count. Cameras of a 120° field of view (``environments/room10_wide.yaml``; other
fields of view are compared in ``benchmarks/fov_reading.py``). For
m = 11, 10, 9, 8: ``bip`` with its defaults (proven optimum, seconds, branch-and-bound nodes),
the LP bound, ``greedy`` and ``annealing``, and the Monte-Carlo η (k = 2) of the bip and greedy
placements, next to the dissertation's lp_solve and greedy figures. The same grid follows with
room10's literal 60° field of view.

Then the study's own 1 m grid (96 positions — finer than the dissertation's grid, where it
reports that lp_solve "fails to terminate"). For m = 11, 10, 9, 8 cameras on
``environments/room10.yaml`` (every sample must be seen by k = 2 cameras, at most one camera
per wall location): the covered fraction (objective / total sample weight), the proven bound
and the seconds of

- ``bip`` as it was before the levers of issue 3 (no dominance reduction, no warm start),
- ``bip`` with them: dominated candidates forced out (default) and a warm start from
  ``annealing`` (given a fifth of the time limit), which is also HiGHS's cutoff,
- ``lp``: the LP relaxation's bound and its rounded, repaired placement,

next to the dissertation's lp_solve and greedy figures; then the same on a coarser 2.5 m target
grid (where branch and bound does finish), with the levers and with HiGHS restarts off as
well. Writes ``results/table_3_2.md``.

    python benchmarks/table_3_2.py [--time-limit 60] [--proof-limit 600]
"""

from __future__ import annotations

import argparse

import yaml
from _report import ENVIRONMENTS, markdown_table, write_result

import camplan
from camplan.evaluation import monte_carlo, refinement_grid
from camplan.solvers import registered, solve
from camplan.study import Study, parse_study
from camplan.targets import samples_at
from camplan.visibility import visibility_matrix

#: Dissertation Table 3.2 (lp_solve; greedy), m → (fraction, seconds, greedy fraction).
DISSERTATION = {11: (0.99, 1.20, 0.98), 10: (0.98, 46.36, 0.98), 9: (0.97, 113.01, 0.97),
                8: (0.96, 382.72, 0.94)}
#: Its Monte-Carlo η, m → (lp_solve placement, greedy placement).
DISSERTATION_ETA = {11: (0.9205, 0.9245), 10: (0.9170, 0.9199), 9: (0.9029, 0.8956),
                    8: (0.8981, 0.8761)}


def _span(values: list[float]) -> str:
    low, high = min(values), max(values)
    return f"{low:.1f} %" if f"{low:.1f}" == f"{high:.1f}" else f"{low:.1f}–{high:.1f} %"


def lp_bound_text(runs: list[tuple[int, bool, float, float, float]]) -> str:
    """How far the LP bound lies above the optimum, from (m, proven, LP bound, bip objective,
    bip bound) per camera count. Where bip stopped at its limit the optimum is only bracketed
    by its incumbent and its bound, so the LP's excess over the optimum is too."""
    def excess(bound: float, over: float) -> float:
        return 100 * (bound - over) / over

    proven = [excess(lp, objective) for _, ok, lp, objective, _ in runs if ok]
    open_runs = [run for run in runs if not run[1]]
    parts = []
    if proven and not open_runs and max(proven) < 0.05:
        return "The LP bound equals the optimum, so the proof is at the root."
    if proven:
        counts = ", ".join(str(m) for m, ok, *_ in runs if ok)
        parts.append(f"Where bip proved the optimum (m = {counts}) the LP bound lies "
                     f"{_span(proven)} above it.")
    if open_runs:
        counts = ", ".join(str(run[0]) for run in open_runs)
        high = [excess(lp, objective) for _, _, lp, objective, _ in open_runs]
        low = [excess(lp, bound) for _, _, lp, _, bound in open_runs]
        parts.append(f"Where bip stopped at its limit (m = {counts}) the optimum is unknown: "
                     f"the LP bound lies {_span(high)} above bip's incumbent and "
                     f"{_span(low)} above bip's bound, and its excess over the optimum is "
                     "between the two.")
    return " ".join(parts)


def dissertation_grid_section(study: Study, time_limit: float, samples: int, title: str,
                              closing: str, layout: str) -> tuple[str, bool]:
    """Table 3.2 on Algorithm 1's third target grid (the dissertation's Fig. 3.6c) laid by
    ``layout`` (see `refinement_grid`): (markdown, whether bip proved every camera count)."""
    positions = refinement_grid(study, 3, layout=layout)
    targets = samples_at(study.spec.targets, positions)
    matrix = visibility_matrix(study.environment, study.candidates, targets, progress=False)
    base = study.problem(matrix)
    total = float(base.weights.sum())
    rows, proven, slowest, lp_gaps, deviations = [], 0, 0.0, [], {"fraction": [], "η": []}

    def eta(result) -> float:
        return monte_carlo(study, result, samples=samples, seed=0, progress=False).eta

    for m in (11, 10, 9, 8):
        problem = base.replace(cameras=m)
        exact = solve(problem, "bip", time_limit=time_limit)
        relaxed = solve(problem, "lp")
        greedy = solve(problem, "greedy")
        annealing = solve(problem, "annealing", seed=0)
        proven += exact.status == "optimal"
        slowest = max(slowest, exact.seconds)
        lp_gaps.append((m, exact.status == "optimal", relaxed.bound, exact.objective,
                        exact.bound))
        paper, paper_eta = DISSERTATION[m], DISSERTATION_ETA[m]
        etas = eta(exact), eta(greedy)
        deviations["fraction"] += [abs(exact.objective / total - paper[0]),
                                   abs(greedy.objective / total - paper[2])]
        deviations["η"] += [abs(etas[0] - paper_eta[0]), abs(etas[1] - paper_eta[1])]
        rows.append([
            m, f"{exact.objective / total:.4f}", f"{exact.bound / total:.4f}",
            f"{exact.seconds:.2f} ({exact.status})", exact.info["nodes"],
            f"{etas[0]:.4f} ({paper_eta[0]:.4f})", f"{relaxed.bound / total:.4f}",
            f"{greedy.objective / total:.4f}", f"{etas[1]:.4f} ({paper_eta[1]:.4f})",
            f"{annealing.objective / total:.4f} ({annealing.seconds:.1f} s)",
            f"{paper[0]:.2f}", f"{paper[1]:.2f}", f"{paper[2]:.2f}",
        ])
        print(" | ".join(str(v) for v in rows[-1]), flush=True)
    header = ["m", "bip: fraction", "bound", "s", "nodes", "η bip (dissertation)", "LP bound",
              "greedy", "η greedy (dissertation)", "annealing", "dissertation lp_solve",
              "lp_solve s", "dissertation greedy"]
    lp_text = lp_bound_text(lp_gaps)
    agreement = (f"Against the dissertation, the covered fractions (bip and greedy) differ by "
                 f"at most {100 * max(deviations['fraction']):.1f} points and η by at most "
                 f"{100 * max(deviations['η']):.1f} points.")
    text = "\n\n".join([
        f"## {title}",
        f"`{study.name}` on the target grid of Fig. 3.6c, layout `{layout}` "
        f"({len(positions)} free positions × 8 "
        f"orientations = {base.n_targets} samples), {base.n_candidates} candidates, k = 2, one "
        f"camera per location. bip with its defaults (gap 1e-4, time limit {time_limit:g} s); "
        f"η is the Monte-Carlo mean visibility (k = 2, {samples:,} samples, seed 0) of the "
        "placement over the whole room, as in the dissertation's η column.",
        markdown_table(header, rows),
        f"bip proves the optimum for {proven} of 4 camera counts; the slowest took "
        f"{slowest:.2f} s (lp_solve: up to 382.72 s). {lp_text} {agreement} {closing}",
    ])
    return text, proven == 4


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
    parser.add_argument("--proof-limit", type=float, default=180.0,
                        help="time limit of the bip runs on the dissertation's grid")
    parser.add_argument("--samples", type=int, default=50_000,
                        help="Monte-Carlo samples per η")
    parser.add_argument("--coarse", type=float, default=2.5,
                        help="target spacing of the second table (0: skip it)")
    args = parser.parse_args()

    study = camplan.load_study(ENVIRONMENTS / "room10.yaml")
    base = study.problem()
    total = float(base.weights.sum())
    solve(base.replace(cameras=11), "lp")  # warm-up: HiGHS import and thread pool
    wide = camplan.load_study(ENVIRONMENTS / "room10_wide.yaml")
    sections, wide_proven = [], True
    for layout, grid_name in (("interior", "Algorithm 1's grid rule"),
                              ("cells", "the cell-centre reading")):
        text, proven = dissertation_grid_section(
            wide, args.proof_limit, args.samples,
            f"Fig. 3.6c's grid by {grid_name}, 120° cameras",
            "120° is a fit of the camera to the dissertation's numbers, not a reading the text "
            "proves; `results/fov_reading.md` compares other fields of view on this table.",
            layout)
        sections.append(text)
        wide_proven &= proven
        text, _ = dissertation_grid_section(
            study, args.proof_limit, args.samples,
            f"The same grid ({grid_name}) with the literal 60° field of view (room10)",
            "With half the field of view fewer samples can be seen twice, the LP bound leaves "
            "a gap, and branch and bound needs thousands of nodes to close it: the nodes "
            "column, not the model size, is what the seconds follow.", layout)
        sections.append(text)
    def cell(result) -> tuple[str, str, str]:
        bound = "–" if result.bound is None else f"{result.bound / total:.4f}"
        fraction = f"{result.objective / total:.4f}"
        return fraction, bound, f"{result.seconds:.2f} ({result.status})"

    rows, optimal, gaps, fractions = [], [], [], []
    for m in (11, 10, 9, 8):
        problem = base.replace(cameras=m)
        plain = solve(problem, "bip", time_limit=args.time_limit, reduce=False)
        levers = solve(problem, "bip", time_limit=args.time_limit, warm_start="annealing")
        relaxed = solve(problem, "lp")
        greedy = solve(problem, "greedy") if "greedy" in registered() else None
        optimal.append(levers.status == "optimal")
        gaps.append(100 * (levers.bound - levers.objective) / levers.objective)
        fractions.append(levers.objective / total)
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
    grid_note = (
        "Table 3.2 was solved \"using the same environment as in Figure 3.6c\": the target grid "
        "of Algorithm 1's third iteration, `camplan.evaluation.refinement_grid(study, 3)` — "
        "by Algorithm 1's own rule (a lattice through the centre at least one interval from "
        "the walls) and by the earlier cell-centre reading (`layout=\"cells\"`: the centre, "
        "then the 5 m and the 2.5 m cell centres, minus the one inside the pillar). The "
        "dissertation gives neither count. Fractions are samples seen at least twice / all "
        "samples.")
    body = "\n\n".join([
        "## Must show",
        f"- On the dissertation's setting bip proves the optimum for all of 8–11 cameras: "
        f"{'yes' if wide_proven else 'NO'} (seconds in the first table).",
        grid_note, *sections,
        "## The study's 1 m grid (finer than the dissertation's)",
        f"room10: {base.n_targets} target samples (96 positions × 8 orientations; "
        f"{base.collapsed()[0].n_targets} distinct rows), {base.n_candidates} candidates (40 "
        "wall locations × 8 yaws), k = 2, at most one camera per location. Fractions are "
        f"objective / total weight ({total:g}); bounds are proven upper bounds on that fraction "
        f"(time limit {args.time_limit:g} s per bip run; gap 1e-4). 'Before' is `bip` with "
        "`reduce=False` and no warm start; 'with levers' adds the dominance reduction (default) "
        "and `warm_start='annealing'` (its seconds included).",
        markdown_table(header, rows),
        f"bip with the levers proves optimality for {proven} of 4 camera counts within the "
        "limit. This grid is finer than the dissertation's (on a grid refined once more it "
        "reports that lp_solve fails to terminate), and near the walls far fewer samples are "
        f"coverable twice ({min(fractions):.2f}–{max(fractions):.2f} against 0.96–0.99), so "
        "the LP relaxation of max "
        "k-coverage is then weak — it spreads the 8–11 cameras fractionally over 20+ "
        f"locations so that every sample is seen exactly twice — leaving a {min(gaps):.0f}–"
        f"{max(gaps):.0f} % gap at the limit that branch and bound closes only slowly.",
        coarse_section(args.coarse, args.time_limit) if args.coarse else "",
    ])
    write_result("table_3_2.md", "Table 3.2 — room10 FIX_CAM, k = 2", body, __file__)


if __name__ == "__main__":
    main()
