"""OR-Library set covering: camplan's exact solvers against the published optima.

Every ``scp*.txt`` in DIR (Beasley's format, `camplan.io.read_orlib_scp`) is solved as a
weighted MIN problem with ``bip`` (HiGHS through highspy) and ``bip-cbc`` (CBC through PuLP),
and — in the same run, on the same sparse matrix — by a bare ``scipy.optimize.milp`` call
(HiGHS bundled with SciPy, no modeling layer at all). The ratio bip / scipy is camplan's
modeling overhead (reading the problem, collapsing rows, building and passing the model,
evaluating the result). Both are warmed up once on the first instance before anything is
timed, so imports and first-call costs are not counted, and each is timed ``--repeat`` times,
interleaved, keeping the fastest run. Writes ``results/orlib.md``.

    python benchmarks/orlib.py [DIR] [--repeat 3] [--time-limit 600]

DIR defaults to ``../shared/orlib`` beside the repository.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from _report import ROOT, markdown_table, timed, write_result

from camplan.io import read_orlib_scp
from camplan.solvers import solve
from camplan.solvers._highs import new_highs

#: Published optima of Beasley's OR-Library set-covering instances (Beasley 1990; optimality
#: of the harder ones proven later, e.g. by Caprara, Fischetti & Toth 1999 and by MIP solvers).
KNOWN_OPTIMA = {
    "scp41": 429, "scp42": 512, "scp43": 516, "scp44": 494, "scp45": 512,
    "scp46": 560, "scp47": 430, "scp48": 492, "scp49": 641, "scp410": 514,
    "scp51": 253, "scp52": 302, "scp53": 226, "scp54": 242, "scp55": 211,
    "scp56": 213, "scp57": 293, "scp58": 288, "scp59": 279, "scp510": 265,
    "scp61": 138, "scp62": 146, "scp63": 145, "scp64": 131, "scp65": 161,
    "scpa1": 253, "scpa2": 252, "scpa3": 232, "scpa4": 234, "scpa5": 236,
    "scpb1": 69, "scpb2": 76, "scpb3": 80, "scpb4": 79, "scpb5": 72,
    "scpc1": 227, "scpc2": 219, "scpc3": 243, "scpc4": 219, "scpc5": 215,
    "scpd1": 60, "scpd2": 66, "scpd3": 72, "scpd4": 62, "scpd5": 61,
}


#: HiGHS ≥ 1.13 runs a feasibility-jump heuristic at the root; SciPy's bundled 1.12 does not.
NO_FEASIBILITY_JUMP = {"mip_heuristic_run_feasibility_jump": False}


def bare_scipy(path: Path, time_limit: float) -> tuple[float, float, str]:
    """(objective, seconds, status) of a bare ``scipy.optimize.milp`` on the same matrix.

    The matrix is the one camplan read (reading is not timed: it is the same for both); the
    call is scipy's own modeling (dense cost vector, bounds, one LinearConstraint)."""
    from scipy.optimize import Bounds, LinearConstraint, milp

    problem = read_orlib_scp(path)
    matrix, costs = problem.matrix, np.asarray(problem.costs)
    start = time.perf_counter()
    result = milp(costs, integrality=np.ones(costs.size),
                  bounds=Bounds(0, 1), constraints=LinearConstraint(matrix, 1, np.inf),
                  options={"time_limit": time_limit})
    seconds = time.perf_counter() - start
    status = "optimal" if result.status == 0 else result.message
    return (float(result.fun) if result.fun is not None else float("nan")), seconds, status


def bare_highspy(path: Path, time_limit: float) -> tuple[float, float]:
    """(objective, seconds) of highspy itself — the HiGHS build that ``bip`` uses — given the
    same matrix in one ``passModel`` call with default options. bip / this is the modeling
    overhead alone, free of differences between HiGHS versions."""
    import highspy

    problem = read_orlib_scp(path)
    start = time.perf_counter()
    matrix = problem.matrix.tocsc()
    n_rows, n_columns = matrix.shape
    highs = new_highs()  # a plain highspy.Highs() with output off (and no banner)
    highs.setOptionValue("time_limit", time_limit)
    highs.passModel(n_columns, n_rows, matrix.nnz, int(highspy.MatrixFormat.kColwise),
                    int(highspy.ObjSense.kMinimize), 0.0, np.asarray(problem.costs),
                    np.zeros(n_columns), np.ones(n_columns), np.ones(n_rows),
                    np.full(n_rows, np.inf), matrix.indptr.astype(np.int32),
                    matrix.indices.astype(np.int32), matrix.data,
                    np.ones(n_columns, dtype=np.int32))
    highs.run()
    seconds = time.perf_counter() - start
    return float(highs.getInfo().objective_function_value), seconds


def camplan_solve(path: Path, solver: str, time_limit: float,
                  **options) -> tuple[float, float, str]:
    """(objective, seconds, status) of camplan from the read `Problem` to the result: the
    same starting point as the bare calls, which get the matrix camplan read."""
    result, seconds = timed(solve, read_orlib_scp(path), solver=solver,
                            time_limit=time_limit, **options)
    return result.objective, seconds, result.status


def read_seconds(path: Path) -> float:
    """Seconds of `read_orlib_scp` alone (the same for every solver, so not in the ratios)."""
    return timed(read_orlib_scp, path)[1]


def shown(directory: Path) -> str:
    """The directory relative to the repository when it can be, e.g. ``../shared/orlib``."""
    return os.path.relpath(directory.resolve(), ROOT)


def scipy_version() -> str:
    import scipy

    return scipy.__version__


def scipy_highs() -> str:
    try:
        from scipy.optimize._highspy import _core

        return "HiGHS " + ".".join(str(getattr(_core, f"HIGHS_VERSION_{part}"))
                                   for part in ("MAJOR", "MINOR", "PATCH"))
    except (ImportError, AttributeError):
        return "HiGHS of unknown version"


def highspy_version() -> str:
    highs = new_highs()
    return f"HiGHS {highs.versionMajor()}.{highs.versionMinor()}.{highs.versionPatch()}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", nargs="?", type=Path,
                        default=ROOT.parent / "shared" / "orlib")
    parser.add_argument("--repeat", type=int, default=3,
                        help="timed runs of bip and of scipy per instance (fastest kept)")
    parser.add_argument("--time-limit", type=float, default=600.0)
    args = parser.parse_args()

    def order(path: Path) -> tuple:
        name = path.stem.removeprefix("scp")
        return (not name[:1].isdigit(), len(name), name)

    paths = sorted(args.directory.glob("scp*.txt"), key=order)
    if not paths:
        raise SystemExit(f"no scp*.txt files in {args.directory}")
    # Warm-up: imports, HiGHS's thread pool, CBC's first start — not counted.
    camplan_solve(paths[0], "bip", args.time_limit)
    camplan_solve(paths[0], "bip-cbc", args.time_limit)
    bare_scipy(paths[0], args.time_limit)
    bare_highspy(paths[0], args.time_limit)

    rows = []
    worst_ratio, all_optimal = 0.0, True
    total_bip = total_highspy = 0.0
    for path in paths:
        name = path.stem
        problem = read_orlib_scp(path)
        known = KNOWN_OPTIMA.get(name)
        bip_times, scipy_times, highspy_times, no_jump_times = [], [], [], []
        reading = min(read_seconds(path) for _ in range(args.repeat))
        for _ in range(args.repeat):
            objective, seconds, status = camplan_solve(path, "bip", args.time_limit)
            bip_times.append(seconds)
            reference, scipy_seconds, scipy_status = bare_scipy(path, args.time_limit)
            scipy_times.append(scipy_seconds)
            _, highspy_seconds = bare_highspy(path, args.time_limit)
            highspy_times.append(highspy_seconds)
            no_jump_times.append(camplan_solve(path, "bip", args.time_limit,
                                               highs_options=NO_FEASIBILITY_JUMP)[1])
        cbc, cbc_seconds, cbc_status = camplan_solve(path, "bip-cbc", args.time_limit)
        bip_best, scipy_best = min(bip_times), min(scipy_times)
        highspy_best = min(highspy_times)
        ratio = bip_best / scipy_best
        total_bip += bip_best
        total_highspy += highspy_best
        worst_ratio = max(worst_ratio, ratio)
        reached = known is not None and objective is not None and round(objective) == known
        all_optimal &= reached
        rows.append([
            name, f"{problem.n_targets} × {problem.n_candidates}", problem.matrix.nnz,
            f"{reading:.3f}", "?" if known is None else known,
            f"{objective:g} ({status})", f"{bip_best:.3f}",
            f"{cbc:g} ({cbc_status})", f"{cbc_seconds:.3f}",
            f"{reference:g} ({scipy_status})", f"{scipy_best:.3f}", f"{ratio:.2f}",
            f"{highspy_best:.3f}", f"{bip_best / highspy_best:.2f}",
            f"{min(no_jump_times):.3f}", f"{min(no_jump_times) / scipy_best:.2f}",
        ])
        print(" | ".join(str(v) for v in rows[-1]), flush=True)

    header = ["instance", "rows × columns", "non-zeros", "reading s", "known optimum", "bip",
              "bip s", "bip-cbc", "bip-cbc s", "bare scipy milp", "scipy s", "bip / scipy",
              "bare highspy s", "bip / highspy", "bip, no feasibility jump s",
              "that / scipy"]
    verdict = (f"bip reaches the known optimum on {'every' if all_optimal else 'not every'} "
               f"instance; its time is at most {worst_ratio:.2f}× the bare scipy call "
               f"({'within' if worst_ratio <= 1.5 else 'NOT within'} the 1.5× target).")
    total_ratio = total_bip / total_highspy
    verdict += (f" Total over the instances: bip {total_bip:.3f} s against bare highspy "
                f"{total_highspy:.3f} s, {total_ratio:.2f}× "
                f"({'within' if total_ratio <= 1.0 else 'NOT within'} the 1.0× target; the "
                "fastest of the repeats each).")
    load = " / ".join(f"{value:.1f}" for value in os.getloadavg())
    body = "\n\n".join([
        f"Instances: every `scp*.txt` in `{shown(args.directory)}` (Beasley's OR-Library set "
        "covering), read by `camplan.io.read_orlib_scp` as weighted MIN problems (k = 1, "
        "column costs). Known optima are the published ones (`KNOWN_OPTIMA` in the script).",
        "Timing: wall seconds of `camplan.solve(problem, solver)` from the `Problem` that "
        "`read_orlib_scp` returned — row collapsing, dominance, building and passing the "
        "model, solving and evaluating the placement all included — against a bare "
        "`scipy.optimize.milp` call on the same sparse matrix. Reading the file is the same "
        "for every contestant and shown on its own ('reading s'). Both were warmed up once on the "
        f"first instance before timing, so imports and first-call costs are not counted; bip "
        f"and scipy each ran {args.repeat}× interleaved, and the fastest run is shown. A bare "
        "highspy call (the HiGHS build bip uses, the same matrix passed in one `passModel`, "
        "default options) ran alongside: bip / highspy is the modeling overhead alone. "
        "bip-cbc ran once. Default gaps (HiGHS: relative 1e-4, which the integral costs turn "
        "into a proof of optimality), default threads.",
        markdown_table(header, rows),
        verdict,
        f"Caveat: SciPy {scipy_version()} bundles its own HiGHS ({scipy_highs()}), older than "
        f"highspy's ({highspy_version()}), so bip / scipy mixes camplan's modeling overhead "
        "with the difference between two HiGHS versions: the newer one runs a feasibility-jump "
        "heuristic at the root. The last two columns turn it off "
        "(`highs_options={'mip_heuristic_run_feasibility_jump': False}`): it costs about a "
        "hundredth of a second on the smallest instance and saves half a second on scp51, so "
        "bip keeps HiGHS's default. The machine was shared with other jobs, so "
        "seconds vary by ±30 % between runs.",
        f"Machine load (os.getloadavg, 1/5/15 min) at the end of the run: {load}.",
    ])
    write_result("orlib.md", "OR-Library set covering (scp)", body, __file__)


if __name__ == "__main__":
    main()
