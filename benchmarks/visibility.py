"""Visibility-matrix benchmark: Embree vs FCL on a coarse and a dense discretization.

For room10 and office_mesh, at the bundled (coarse) discretization and at a dense one of at
least 10^8 camera–target pairs, report pairs, pairs surviving the cheap tests, segments cast,
seconds, pairs per second and peak traced memory for each backend, plus the Embree/FCL speed
ratio measured in the same run. Writes ``results/visibility_benchmark.md``.

    python benchmarks/visibility.py            # everything (the dense FCL runs take minutes)
    python benchmarks/visibility.py --quick    # coarse cases only
"""

from __future__ import annotations

import argparse
import hashlib
import multiprocessing
import platform
import resource
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from camplan.atomic import write_text
from camplan.study import Study, StudySpec, load_study

ROOT = Path(__file__).resolve().parents[1]


def dense_room10(spec: StudySpec) -> StudySpec:
    """room10 with 0.2 m wall spacing × 16 yaws and a 0.2 m target grid × 16 orientations."""
    mounts = [spec.mounts[0].model_copy(update={"spacing": 0.2, "yaw": 16})]
    sampling = spec.targets.sampling.model_copy(update={"spacing": 0.2})
    targets = spec.targets.model_copy(update={"sampling": sampling, "orientations": 16})
    return spec.model_copy(update={"mounts": mounts, "targets": targets})


def dense_office(spec: StudySpec) -> StudySpec:
    """office_mesh with 1 m ceiling and wall spacing × 8 / 4 yaws and a 0.25 m grid × 24."""
    ceiling, wall = spec.mounts
    mounts = [ceiling.model_copy(update={"spacing": 1.0, "yaw": 8}),
              wall.model_copy(update={"spacing": 1.0, "yaw": 4})]
    sampling = spec.targets.sampling.model_copy(update={"spacing": 0.25})
    targets = spec.targets.model_copy(update={"sampling": sampling, "orientations": 24})
    return spec.model_copy(update={"mounts": mounts, "targets": targets})


def _build_in_this_process(spec: StudySpec, base_dir: Path, backend: str) -> dict:
    study = Study.from_spec(spec, base_dir)
    started = time.perf_counter()
    vm = study.visibility(backend=backend, progress=False)
    seconds = time.perf_counter() - started
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    stats = vm.stats
    pattern = hashlib.sha256(vm.matrix.indptr.tobytes() + vm.matrix.indices.tobytes())
    return {"pairs": stats.pairs, "survived": stats.survived_cheap_tests,
            "segments": stats.segments_cast, "nonzeros": stats.visible, "seconds": seconds,
            "occlusion_seconds": stats.occlusion_seconds,
            "pairs_per_second": stats.pairs / seconds, "peak_mb": peak_kb / 1024,
            "pattern": pattern.hexdigest()}


def measure(study: Study, backend: str) -> dict:
    """Build in a fresh process, so its peak resident memory belongs to this case alone."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        return pool.submit(_build_in_this_process, study.spec, ROOT / "environments",
                           backend).result()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse cases only")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "visibility_benchmark.md")
    args = parser.parse_args()

    cases = []
    for name, densify in (("room10", dense_room10), ("office_mesh", dense_office)):
        path = ROOT / "environments" / f"{name}.yaml"
        coarse = load_study(path)
        cases.append((f"{name} coarse", coarse))
        if not args.quick:
            cases.append((f"{name} dense", Study.from_spec(densify(coarse.spec), path.parent,
                                                           name=f"{name}-dense")))
    header = ("| case | backend | pairs | survived cheap tests | segments cast | nonzeros "
              "| seconds | occlusion s | pairs/s | peak MB | speed-up total | speed-up occlusion |")
    lines = [header, "|" + "---|" * 12]
    for label, study in cases:
        results = {backend: measure(study, backend) for backend in ("embree", "fcl")}
        identical = results["embree"]["pattern"] == results["fcl"]["pattern"]
        total = results["fcl"]["seconds"] / results["embree"]["seconds"]
        occlusion = results["fcl"]["occlusion_seconds"] / results["embree"]["occlusion_seconds"]
        for backend, r in results.items():
            speeds = (f"{total:.1f}× | {occlusion:.1f}×" if backend == "embree"
                      else "1 (baseline) | 1 (baseline)")
            lines.append(
                f"| {label} | {backend} | {r['pairs']:.3g} | {r['survived']:.3g} "
                f"| {r['segments']:.3g} | {r['nonzeros']:.3g} | {r['seconds']:.2f} "
                f"| {r['occlusion_seconds']:.2f} | {r['pairs_per_second']:.3g} "
                f"| {r['peak_mb']:.0f} | {speeds} |")
        lines.append(f"| {label} | matrices identical: {identical} |" + " |" * 10)
        print("\n".join(lines[-3:]), flush=True)
    text = "\n".join([
        "# Visibility-matrix benchmark", "",
        f"Machine: {platform.processor() or platform.machine()}, "
        f"{platform.python_implementation()} {platform.python_version()}, numpy "
        f"{np.__version__}. Produced by `python benchmarks/visibility.py`.", "",
        "Pairs are candidate × target-sample combinations; the cheap tests (depth of field, "
        "field of view, angle of view, mutual occlusion, pixel threshold) run before any "
        "segment is cast, and one segment serves every orientation and occluder start at a "
        "position. Peak MB is the peak resident memory of a fresh process that loads the study "
        "and builds the matrix (Python and libraries included). Speed-ups are FCL seconds / "
        "Embree seconds in the same run, for the whole build and for the segment queries "
        "alone (the cheap tests are shared code).", "",
        *lines, ""])
    write_text(args.out, text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
