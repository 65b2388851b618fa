"""Which field of view fits the dissertation's Table 3.2? room10 cameras of 60°–120° compared.

The dissertation's camera ("field of view of 60 degrees", 5.6 µm pixels, 8 mm lens) does not
add up, and ``room10_wide.yaml`` reads the 60° as a half-angle (120° across). This script
measures how well each horizontal field of view in ``--fovs`` fits Table 3.2: on Fig. 3.6c's
grid (Algorithm 1's third grid, by its own rule and by the cell-centre reading), FIX_CAM with
k = 2 for m = 11, 10, 9, 8, solved by bip; the covered fraction and the Monte-Carlo η of the
placement against the dissertation's lp_solve column, and the mean absolute deviation of each.
A fit, not a proof: whichever field of view deviates least is the one the numbers prefer.
Writes ``results/fov_reading.md``.

    python benchmarks/fov_reading.py [--fovs 60,90,110,120] [--time-limit S] [--samples N]
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import yaml
from _report import ENVIRONMENTS, markdown_table, write_result

from camplan.evaluation import monte_carlo, refinement_grid
from camplan.solvers import solve
from camplan.study import Study, parse_study
from camplan.targets import samples_at
from camplan.visibility import visibility_matrix

#: Table 3.2 (lp_solve): m → (covered fraction, Monte-Carlo η).
DISSERTATION = {11: (0.99, 0.9205), 10: (0.98, 0.9170), 9: (0.97, 0.9029), 8: (0.96, 0.8981)}


def room10_with_fov(hfov: float) -> Study:
    """room10_wide.yaml with its cameras' horizontal field of view set to ``hfov`` degrees."""
    path = ENVIRONMENTS / "room10_wide.yaml"
    document = yaml.safe_load(path.read_text())
    document["camera_types"][0]["hfov_deg"] = hfov
    spec = parse_study(yaml.safe_dump(document), str(path))
    return Study.from_spec(spec, ENVIRONMENTS, name=f"room10, {hfov:g}° cameras")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fovs", default="60,90,110,120")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--samples", type=int, default=20_000)
    args = parser.parse_args()
    fovs = [float(v) for v in args.fovs.split(",")]
    rows, summary = [], []
    for layout in ("interior", "cells"):
        for fov in fovs:
            study = room10_with_fov(fov)
            targets = samples_at(study.spec.targets, refinement_grid(study, 3, layout=layout))
            matrix = visibility_matrix(study.environment, study.candidates, targets,
                                       progress=False)
            base = study.problem(matrix)
            total = float(base.weights.sum())
            deviation = {"fraction": [], "η": []}
            for m, (paper_fraction, paper_eta) in DISSERTATION.items():
                result = solve(base.replace(cameras=m), "bip", time_limit=args.time_limit)
                fraction = result.objective / total
                eta = monte_carlo(study, result, samples=args.samples, seed=0,
                                  progress=False).eta
                deviation["fraction"].append(abs(fraction - paper_fraction))
                deviation["η"].append(abs(eta - paper_eta))
                rows.append([layout, f"{fov:g}", m, f"{fraction:.4f} ({paper_fraction:.2f})",
                             f"{eta:.4f} ({paper_eta:.4f})", result.status])
                print(" | ".join(map(str, rows[-1])), flush=True)
            summary.append([layout, f"{fov:g}", f"{100 * np.mean(deviation['fraction']):.2f}",
                            f"{100 * np.mean(deviation['η']):.2f}"])
    best = {}
    for layout in ("interior", "cells"):
        mine = [row for row in summary if row[0] == layout]
        best[layout] = (min(mine, key=lambda row: float(row[2]))[1],
                        min(mine, key=lambda row: float(row[3]))[1])
    body = "\n\n".join([
        f"FIX_CAM, k = 2, bip ({args.time_limit:g} s limit), η by {args.samples:,} "
        f"Monte-Carlo samples (seed 0). Load average at the start: {os.getloadavg()[0]:.1f}. "
        "In brackets: the dissertation's Table 3.2 (lp_solve).",
        markdown_table(["grid rule", "hfov (°)", "m", "fraction (dissertation)",
                        "η (dissertation)", "bip status"], rows),
        "### Mean absolute deviation from the dissertation (points of 100)",
        markdown_table(["grid rule", "hfov (°)", "fraction", "η"], summary),
        "Closest fit: " + "; ".join(
            f"{layout} grid — fraction {fraction}°, η {eta}°"
            for layout, (fraction, eta) in best.items()) + ". Table 3.2 alone does not single "
        "out one field of view. The other evidence: `results/fig_3_6.md` (Algorithm 1's "
        "camera counts for each of these fields of view) and `results/fig_3_9.md` (run with "
        "60° and 120° only).",
    ])
    write_result("fov_reading.md", "Table 3.2 under different fields of view", body, __file__)


if __name__ == "__main__":
    main()
