"""Fig. 3.8: elevated cameras — m = 10 cameras 0.4, 0.8 and 1.2 m above the target plane.

The dissertation raises room10's wall cameras above the targets, adds the pitch angle as one
more candidate dimension (so greedy must be used), and reports that "the mean visibility
reduces as we raise the cameras", with "the coverage near the boundary" dropping while "the
center remains well-covered as the algorithm adjusts the pitch angles". It gives no numbers.
This script repeats the experiment on room10 (60° cameras) and room10_wide (120°): wall mounts
at target height + e for e = 0 (pitch 0°) and e = 0.4, 0.8, 1.2 m (pitch 0°, −10°, −20°,
−30°, −40°), FIX_CAM with k = 2 and m = 10 solved by greedy, η by Monte Carlo, and on the
study's grid the fraction of samples seen twice within 1.5 m of the walls and farther in.
Writes ``results/fig_3_8.md``.

    python benchmarks/fig_3_8.py [--samples N]
"""

from __future__ import annotations

import argparse
import itertools
import os

import numpy as np
import shapely
import yaml
from _report import ENVIRONMENTS, markdown_table, write_result

from camplan.evaluation import monte_carlo
from camplan.solvers import solve
from camplan.study import Study, parse_study

ELEVATIONS = (0.0, 0.4, 0.8, 1.2)
PITCHES = [0.0, -10.0, -20.0, -30.0, -40.0]
BAND = 1.5  # metres from the walls counted as "near the boundary"


def elevated(name: str, elevation: float) -> Study:
    """The study ``name`` with its wall cameras ``elevation`` metres above the target plane."""
    path = ENVIRONMENTS / f"{name}.yaml"
    document = yaml.safe_load(path.read_text())
    document["mounts"][0]["height"] = document["targets"]["height"] + elevation
    document["mounts"][0]["pitch_deg"] = [0.0] if elevation == 0 else PITCHES
    spec = parse_study(yaml.safe_dump(document), str(path))
    return Study.from_spec(spec, ENVIRONMENTS, name=f"{name} +{elevation:g} m")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000)
    args = parser.parse_args()
    rows, trends = [], {}
    for name in ("room10", "room10_wide"):
        etas = []
        for elevation in ELEVATIONS:
            study = elevated(name, elevation)
            matrix = study.visibility(progress=False)
            problem = study.problem(matrix).replace(cameras=10)
            result = solve(problem, "greedy")
            eta = monte_carlo(study, result, samples=args.samples, seed=0, progress=False)
            seen = matrix.times_seen(result.chosen) >= 2
            xy = study.targets.position[:, :2]
            walls = shapely.distance(study.environment.boundary.exterior, shapely.points(xy))
            near = walls < BAND
            pitches = np.degrees(study.candidates.pitch[result.chosen])
            etas.append(eta.eta)
            rows.append([name, f"{elevation:g}", len(study.candidates),
                         f"{eta.eta:.4f} [{eta.ci[0]:.4f}, {eta.ci[1]:.4f}]",
                         f"{seen[near].mean():.3f}", f"{seen[~near].mean():.3f}",
                         ", ".join(f"{p:g}" for p in sorted(pitches))])
            print(" | ".join(map(str, rows[-1])), flush=True)
        trends[name] = all(b <= a for a, b in itertools.pairwise(etas))
    body = "\n\n".join([
        f"FIX_CAM, k = 2, m = 10, greedy; η by {args.samples:,} Monte-Carlo samples (seed 0, "
        f"95 % interval); 'near walls' is the grid samples within {BAND:g} m of the boundary. "
        f"Load average at the start: {os.getloadavg()[0]:.1f}.",
        markdown_table(["study", "elevation (m)", "candidates", "η", "seen twice near walls",
                        "seen twice farther in", "chosen pitches (°)"], rows),
        "η falls monotonically with the elevation (the dissertation's finding): " + "; ".join(
            f"{name}: {'yes' if falls else 'no'}" for name, falls in trends.items()) + ".",
    ])
    write_result("fig_3_8.md", "Fig. 3.8 — elevated cameras", body, __file__)


if __name__ == "__main__":
    main()
