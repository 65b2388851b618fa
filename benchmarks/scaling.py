"""Scaling of the approximate solvers on synthetic coverage matrices (issue 4).

Cases from 10^3 candidates × 10^4 targets to 10^4 × 10^6 (realistic densities, 2 % down to
0.5 %): targets uniform in the unit square (numbered along a Z-order curve, as a study numbers
its grid row by row), every candidate a camera at a random position and
yaw with a 90° field of view whose range makes its wedge cover the requested fraction of the
square (wedges near the border see fewer targets, so the measured density is reported). FIX,
k = 2, m = 1 % of the candidates.

For every case, in the same run: lazy and plain greedy (seconds, gain evaluations, speed-up,
same placement?), swap from the greedy start (seconds, applied exchanges), and Metropolis/
annealing moves per second at a calibrated temperature. The numba kernels are compiled and
the column-wise copy of the matrix (`CoverageModel`) is built before any timing; its build
time is reported separately. Writes ``results/scaling.md``.

    python benchmarks/scaling.py            # all cases (the largest needs ~3 GB and minutes)
    python benchmarks/scaling.py --quick    # the two smallest cases
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from _report import machine_and_load, run_seconds
from scipy.spatial import cKDTree

from camplan.atomic import write_text
from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers import solve
from camplan.solvers.base import Clock
from camplan.solvers.metropolis import Chain, calibrated_temperature, warm_up_kernels
from camplan.solvers.warm_start import initial_placement

ROOT = Path(__file__).resolve().parents[1]

#: (candidates, targets, density, cameras m)
CASES = [
    (1_000, 10_000, 0.02, 10),
    (1_000, 100_000, 0.01, 10),
    (10_000, 100_000, 0.01, 100),
    (10_000, 1_000_000, 0.005, 100),
]
FIELD_OF_VIEW = np.pi / 2


def z_order(points: np.ndarray, bits: int = 10) -> np.ndarray:
    """(n,) Morton codes of points in [0, 1)² on a 2^bits grid."""
    cells = np.minimum((points * (1 << bits)).astype(np.uint64), (1 << bits) - 1)
    code = np.zeros(len(points), np.uint64)
    for bit in range(bits):
        for axis in range(2):
            code |= ((cells[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(2 * bit + axis)
    return code


def synthetic_coverage(n_candidates: int, n_targets: int, density: float,
                       seed: int = 0) -> sp.csc_matrix:
    """(n_targets, n_candidates) 0/1 CSC: wedge-shaped camera views over uniform targets.

    The wedge of range r and angle θ covers r² θ / 2 of the unit square, so r = √(2d/θ).
    """
    rng = np.random.default_rng(seed)
    targets = rng.random((n_targets, 2))
    # Number the targets along a Z-order curve, as a study numbers its grid samples row by
    # row: a camera's samples then lie close together in memory, as they do in real studies.
    targets = targets[np.argsort(z_order(targets), kind="stable")]
    cameras = rng.random((n_candidates, 2))
    yaws = rng.random(n_candidates) * 2 * np.pi
    radius = np.sqrt(2 * density / FIELD_OF_VIEW)
    tree = cKDTree(targets)
    columns = []
    for start in range(0, n_candidates, 256):
        block = slice(start, min(start + 256, n_candidates))
        for camera, yaw, near in zip(cameras[block], yaws[block],
                                     tree.query_ball_point(cameras[block], radius),
                                     strict=True):
            near = np.asarray(near, dtype=np.int64)
            offset = targets[near] - camera
            angle = np.angle(np.exp(1j * (np.arctan2(offset[:, 1], offset[:, 0]) - yaw)))
            columns.append(np.sort(near[np.abs(angle) <= FIELD_OF_VIEW / 2]).astype(np.int32))
    indptr = np.zeros(n_candidates + 1, np.int64)
    indptr[1:] = np.cumsum([c.size for c in columns])
    indices = np.concatenate(columns)
    return sp.csc_matrix((np.ones(indices.size), indices, indptr),
                         shape=(n_targets, n_candidates))


def moves_per_second(problem: Problem, seconds: float, seed: int = 0) -> tuple[float, float]:
    """Metropolis moves per second from a random start at the calibrated temperature (the
    rate an annealing stage runs at): (moves/s, accepted fraction)."""
    chain = Chain(problem, initial_placement(problem, "random", seed, 0), cov.new_rng(seed, 1))
    temperature = calibrated_temperature(chain.sample_deltas(500), 0.1)
    clock = Clock(seconds)
    started = time.perf_counter()
    chain.run(10**9, temperature, clock, [])
    elapsed = time.perf_counter() - started
    return chain.moves / elapsed, chain.accepted / max(chain.moves, 1)


def run_case(n_candidates: int, n_targets: int, density: float, cameras: int,
             swap_limit: float, anneal_seconds: float) -> dict:
    started = time.perf_counter()
    matrix = synthetic_coverage(n_candidates, n_targets, density)
    generated = time.perf_counter() - started
    problem = Problem.from_coverage(matrix.tocsr(), "fix", k=2, cameras=cameras)
    del matrix
    started = time.perf_counter()
    cov.CoverageModel.of(problem)
    model_seconds = time.perf_counter() - started
    lazy = solve(problem, "greedy", lazy=True)
    plain = solve(problem, "greedy", lazy=False)
    swap = solve(problem, "swap", start=lazy.chosen, time_limit=swap_limit)
    rate, accepted = moves_per_second(problem, anneal_seconds)
    row = {
        "candidates": n_candidates, "targets": n_targets, "nnz": problem.matrix.nnz,
        "density": problem.matrix.nnz / (n_candidates * n_targets), "m": cameras,
        "generate_s": generated, "model_s": model_seconds,
        "lazy_s": lazy.seconds, "lazy_evals": lazy.info["evaluations"],
        "plain_s": plain.seconds, "plain_evals": plain.info["evaluations"],
        "speedup": plain.seconds / lazy.seconds,
        "same": bool(np.array_equal(lazy.chosen, plain.chosen)),
        "greedy_obj": lazy.objective, "swap_obj": swap.objective, "swap_s": swap.seconds,
        "swap_moves": swap.info["moves"], "swap_status": swap.status,
        "moves_per_s": rate, "accepted": accepted,
    }
    print("  ".join(f"{key}={value:.4g}" if isinstance(value, float) else f"{key}={value}"
                    for key, value in row.items()), flush=True)
    return row


def report(rows: list[dict]) -> str:
    lines = [
        "# Scaling of the approximate solvers (synthetic coverage)",
        "",
        "Generated by `python benchmarks/scaling.py`. Synthetic FIX problems, k = 2: targets",
        "uniform in the unit square, candidates are cameras at random positions and yaws with a",
        "90° wedge sized to the nominal density (border wedges see less, so the measured density",
        "is a little lower). Every number below comes from the same run on the same machine;",
        "numba kernels compiled and the column-wise matrix copy built before timing (build",
        "time in its own column).",
        "",
        f"Machine: {platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}, numpy {np.__version__}.",
        "",
        "## Greedy: lazy vs plain",
        "",
        "| candidates × targets | nnz | density | m | model build s | plain s | lazy s | "
        "speed-up | plain evals | lazy evals | same placement |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['candidates']:,} × {r['targets']:,} | {r['nnz']:,} | {r['density']:.2%} | "
            f"{r['m']} | {r['model_s']:.2f} | {r['plain_s']:.3f} | {r['lazy_s']:.3f} | "
            f"**{r['speedup']:.1f}×** | {r['plain_evals']:,} | {r['lazy_evals']:,} | "
            f"{'yes' if r['same'] else '**NO**'} |")
    lines += [
        "",
        "## Swap and annealing",
        "",
        "Swap: best-improvement exchanges from the greedy placement (time limit per case in",
        "the status column). Annealing rate: Metropolis moves per second (exchange proposals",
        "incl. rejected ones) from a random start at the calibrated temperature — the rate",
        "every annealing stage runs at.",
        "",
        "| candidates × targets | greedy objective | swap objective | swap s | exchanges | "
        "swap status | annealing moves/s | accepted |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['candidates']:,} × {r['targets']:,} | {r['greedy_obj']:.0f} | "
            f"{r['swap_obj']:.0f} | {r['swap_s']:.2f} | {r['swap_moves']} | "
            f"{r['swap_status']} | {r['moves_per_s']:,.0f} | {r['accepted']:.1%} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the two smallest cases only")
    parser.add_argument("--swap-limit", type=float, default=60.0,
                        help="time limit of each swap run (s)")
    parser.add_argument("--anneal-seconds", type=float, default=3.0,
                        help="seconds of Metropolis moves per case for the rate")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "scaling.md")
    args = parser.parse_args()
    cov.warm_up()
    warm_up_kernels()  # the Metropolis chain below is timed by its own clock
    rows = [run_case(*case, args.swap_limit, args.anneal_seconds)
            for case in (CASES[:2] if args.quick else CASES)]
    text = report(rows)
    title, rest = text.split("\n\n", 1)
    text = f"{title}\n\n{machine_and_load()}; run time {run_seconds():.0f} s.\n\n{rest}"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_text(args.out, text)


if __name__ == "__main__":
    main()
