"""Fig. 3.6: MIN_CAM with target-grid refinement (Algorithm 1) on room10, η_t = 0.90.

The dissertation's run (k = 2, cameras at target height, no mutual occlusion) needed four
cameras on the single central point (η 0.4743), eight on the first refinement (η 0.7776),
and — after the next refinement was infeasible and half of its new points were dropped —
eleven (η 0.9107). This script runs `min_cameras_by_refinement` on room10 with cameras of a 60° (the
text's literal field of view), 90°, 110° and 120° (room10_wide, the half-angle reading)
horizontal field of view, each with Algorithm 1's own grid rule (``layout="interior"``: a
lattice through the centre, at least one interval from the walls) and with the earlier
cell-centre reading (``layout="cells"``), and lists every iteration. Writes
``results/fig_3_6.md``.

    python benchmarks/fig_3_6.py [--samples N] [--time-limit S]
"""

from __future__ import annotations

import argparse
import os

from _report import markdown_table, timed, write_result
from fov_reading import room10_with_fov

from camplan.evaluation import min_cameras_by_refinement

#: Fig. 3.6 and its text: per iteration (target positions are not stated, cameras, η).
DISSERTATION = [(4, 0.4743), (8, 0.7776), (11, 0.9107)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=50_000)
    parser.add_argument("--time-limit", type=float, default=60.0)
    args = parser.parse_args()
    rows, counts = [], {}
    for fov in (60.0, 90.0, 110.0, 120.0):
        study = room10_with_fov(fov)
        name = f"{fov:g}°"
        for layout in ("interior", "cells"):
            result, seconds = timed(min_cameras_by_refinement, study, 0.90, solver="bip",
                                    time_limit=args.time_limit, samples=args.samples,
                                    layout=layout)
            counts[name, layout] = [step.cameras for step in result.steps]
            for step in result.steps:
                rows.append([name, layout, step.iteration + 1,
                             "—" if step.spacing is None else f"{step.spacing:g}",
                             step.positions, step.dropped_positions,
                             "—" if step.cameras is None else step.cameras, step.status,
                             "—" if step.eta is None else f"{step.eta:.4f}"])
            rows.append([name, layout, "result", "", "", "",
                         "—" if result.cameras is None else result.cameras,
                         "reached" if result.reached else "not reached",
                         f"{seconds:.1f} s"])
    diss = " → ".join(f"{cameras} (η {eta})" for cameras, eta in DISSERTATION)
    body = "\n\n".join([
        f"η_t = 0.90, k = 2, bip ({args.time_limit:g} s limit per solve), η by "
        f"{args.samples:,} Monte-Carlo samples (seed 0). Load average at the start: "
        f"{os.getloadavg()[0]:.1f}.",
        f"Dissertation (Fig. 3.6 and §3.5.1): {diss} cameras; its third grid was infeasible "
        "at first and half of the new points were dropped.",
        markdown_table(["room10, hfov", "grid rule", "iteration", "spacing (m)", "target positions",
                        "dropped", "cameras", "status", "η"], rows),
        "Camera counts per iteration: " + "; ".join(
            f"{name}, {layout}: {' → '.join(map(str, sequence))}"
            + (" (the dissertation's)" if sequence == [c for c, _ in DISSERTATION] else "")
            for (name, layout), sequence in counts.items()) + ".",
    ])
    write_result("fig_3_6.md", "Fig. 3.6 — Algorithm 1 (MIN_CAM with grid refinement)", body,
                 __file__)


if __name__ == "__main__":
    main()
