"""Visibility-matrix benchmark: the fused kernels vs the numpy builder they replace, Embree vs FCL.

For room10 and office_mesh, at the bundled (coarse) discretization and at a dense one of at
least 10^8 camera–target pairs, each builder runs in a fresh process: the fused kernels on one
thread and on two, the previous numpy builder (``camplan.visibility.reference``) and the fused
kernels with FCL. Reported: pairs, survivors of the cheap tests, segments cast, wall and CPU
seconds, the occlusion queries' CPU seconds, pairs per wall second and per CPU second, the
whole build's CPU time over the occlusion queries' CPU time, peak memory, and whether every
matrix equals the numpy builder's bit for bit. Then dense room10 on a 0.07 m target grid
(≥ 10^9 pairs), the fused kernels only, on one thread and on two. The load average is
printed with each case (the machine is shared). Writes ``results/visibility_benchmark.md``.

    python benchmarks/visibility.py            # everything (the dense FCL runs take minutes)
    python benchmarks/visibility.py --quick    # coarse cases only
"""

from __future__ import annotations

import argparse
import hashlib
import multiprocessing
import os
import platform
import resource
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from camplan.atomic import write_text
from camplan.study import Study, StudySpec, load_study
from camplan.visibility import visibility_matrix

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


def with_target_spacing(spec: StudySpec, spacing: float) -> StudySpec:
    """``spec`` with its target grid at ``spacing`` metres (everything else kept)."""
    sampling = spec.targets.sampling.model_copy(update={"spacing": spacing})
    return spec.model_copy(update={"targets": spec.targets.model_copy(
        update={"sampling": sampling})})


def dense_room10_billion(spec: StudySpec) -> StudySpec:
    """:func:`dense_room10` with a 0.07 m target grid: 8× the targets, ≥ 10^9 pairs."""
    return with_target_spacing(dense_room10(spec), BILLION_SPACING)


def dense_room10_study(spacing: float) -> Study:
    """The bundled room10 with :func:`dense_room10`'s cameras and a ``spacing`` m target grid
    (the scale benchmarks' matrices larger than memory)."""
    environments = ROOT / "environments"
    spec = with_target_spacing(dense_room10(load_study(environments / "room10.yaml").spec),
                               spacing)
    return Study.from_spec(spec, environments, name=f"room10-dense-{spacing:g}")


#: target grid (m) of the ≥ 10^9-pair case
BILLION_SPACING = 0.07
#: the Embree queries' CPU seconds of the dense room10 build when issue 16 was written (the
#: issue's text: "Embree queries 0.63 s of an 18.2 s build"), the goal's original yardstick
ISSUE_OCCLUSION_SECONDS = 0.63


def _build_in_this_process(spec: StudySpec, base_dir: Path, builder: str) -> dict:
    from camplan.visibility.reference import reference_matrix

    study = Study.from_spec(spec, base_dir)
    # load the compiled kernels (the numpy builder's segment shortening is one) before timing
    visibility_matrix(study.environment, study.candidates.subset(np.arange(1)), study.targets,
                      progress=False)
    started, cpu = time.perf_counter(), time.process_time()
    system = resource.getrusage(resource.RUSAGE_SELF).ru_stime
    if builder == "reference":
        matrix, counts = reference_matrix(study.environment, study.candidates, study.targets,
                                          backend="embree")
        survived, segments = counts["survived"], counts["segments"]
        occlusion_cpu = kernel_cpu = caller_cpu = float("nan")
    else:
        backend, workers = {"fused-1": ("embree", 1), "fused-2": ("embree", 2),
                            "fused-1-fcl": ("fcl", 1)}[builder]
        vm = study.visibility(backend=backend, progress=False, workers=workers)
        matrix, stats = vm.matrix, vm.stats
        survived, segments = stats.survived_cheap_tests, stats.segments_cast
        occlusion_cpu = stats.occlusion_cpu_seconds
        kernel_cpu, caller_cpu = stats.kernel_cpu_seconds, stats.caller_cpu_seconds
    seconds, cpu_seconds = time.perf_counter() - started, time.process_time() - cpu
    system = resource.getrusage(resource.RUSAGE_SELF).ru_stime - system
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    pairs = len(study.candidates) * len(study.targets)
    digest = hashlib.sha256(matrix.indptr.tobytes() + matrix.indices.tobytes()
                            + matrix.data.tobytes())
    return {"pairs": pairs, "survived": survived, "segments": segments, "nonzeros": matrix.nnz,
            "seconds": seconds, "cpu_seconds": cpu_seconds, "occlusion_cpu": occlusion_cpu,
            "kernel_cpu": kernel_cpu, "caller_cpu": caller_cpu, "system_cpu": system,
            "peak_mb": peak_kb / 1024, "digest": digest.hexdigest()}


def measure(study: Study, builder: str) -> dict:
    """Build in a fresh process, so its peak resident memory belongs to this case alone."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        return pool.submit(_build_in_this_process, study.spec, ROOT / "environments",
                           builder).result()


BUILDERS = {"fused-1": "fused kernels, 1 thread, Embree",
            "fused-2": "fused kernels, 2 threads, Embree",
            "reference": "previous numpy builder, Embree (baseline)",
            "fused-1-fcl": "fused kernels, 1 thread, FCL"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse cases only")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "visibility_benchmark.md")
    args = parser.parse_args()

    cases = []
    every = tuple(BUILDERS)
    for name, densify in (("room10", dense_room10), ("office_mesh", dense_office)):
        path = ROOT / "environments" / f"{name}.yaml"
        coarse = load_study(path)
        cases.append((f"{name} coarse", coarse, every))
        if not args.quick:
            cases.append((f"{name} dense", Study.from_spec(densify(coarse.spec), path.parent,
                                                           name=f"{name}-dense"), every))
    if not args.quick:  # the fused kernels only: the numpy builder and FCL take minutes here
        path = ROOT / "environments" / "room10.yaml"
        cases.append(("room10 dense, 0.07 m grid", Study.from_spec(
            dense_room10_billion(load_study(path).spec), path.parent,
            name="room10-billion"), ("fused-1", "fused-2")))
    header = ("| case | builder | load avg | pairs | survived cheap tests | segments cast "
              "| nonzeros | wall s | CPU s | of which system s | occlusion CPU s | kernel CPU s "
              "| outside tiles CPU s "
              "| pairs/s (wall) | pairs/CPU-s "
              "| CPU / occlusion CPU | speed-up vs numpy (CPU) | peak MB | same matrix |")
    lines = [header, "|" + "---|" * 19]
    summary = {}
    for label, study, builders in cases:
        results = {}
        for builder in builders:
            load = os.getloadavg()[0]
            results[builder] = r = measure(study, builder)
            r["load"] = load
        summary[label] = results
        baseline = results.get("reference", results["fused-1"])
        for builder, r in results.items():
            timed_queries = r["occlusion_cpu"] > 0  # the numpy builder does not split them
            occlusion = f"{r['occlusion_cpu']:.3f}" if timed_queries else "—"
            kernel = f"{r['kernel_cpu']:.3f}" if timed_queries else "—"
            caller = f"{r['caller_cpu']:.3f}" if timed_queries else "—"
            ratio = f"{r['cpu_seconds'] / r['occlusion_cpu']:.1f}×" if timed_queries else "—"
            lines.append(
                f"| {label} | {BUILDERS[builder]} | {r['load']:.1f} | {r['pairs']:.3g} "
                f"| {r['survived']:.3g} | {r['segments']:.3g} | {r['nonzeros']:.3g} "
                f"| {r['seconds']:.2f} | {r['cpu_seconds']:.2f} | {r['system_cpu']:.2f} "
                f"| {occlusion} | {kernel} | {caller} "
                f"| {r['pairs'] / r['seconds']:.3g} | {r['pairs'] / r['cpu_seconds']:.3g} "
                f"| {ratio} "
                + (f"| {baseline['cpu_seconds'] / r['cpu_seconds']:.1f}× " if "reference"
                   in results else "| — ")
                + f"| {r['peak_mb']:.0f} "
                f"| {r['digest'] == baseline['digest']} |")
        print("\n".join(lines[-len(results):]), flush=True)
    text = "\n".join([
        "# Visibility-matrix benchmark", "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()}, numpy "
        f"{np.__version__}. Produced by `python benchmarks/visibility.py`. The machine is "
        "shared with other developers' work: the load average (1 min) before each run is in "
        "the table, and CPU seconds are the steadier measure (a 1-thread build's CPU time is "
        "the work one core does).", "",
        "Pairs are candidate × target-sample combinations. The cheap tests (depth of field, "
        "field of view, angle of view, mutual occlusion, pixel threshold) run before any "
        "segment is cast, and one segment serves every orientation and occluder start at a "
        "position. *CPU / occlusion CPU* is the whole build's CPU time over the CPU time of "
        "the segment queries alone (shortening, nudging and the Embree/FCL calls); *kernel CPU "
        "s* is the fused cheap-test kernel's, *outside tiles CPU s* the calling thread's "
        "outside the tiles (preparation, work estimate, CSR assembly); *of which system s* the "
        "operating system's share of the CPU time (mostly page faults of fresh memory: numpy asks "
        "for huge pages on large arrays, and on this shared machine their first touch can "
        "stall on memory compaction). Peak MB is "
        "the peak resident memory of a fresh process that loads the study and builds the "
        "matrix (Python and libraries included). *Same matrix* compares indptr, indices and "
        "data with the previous numpy builder's CSR (the 0.07 m case, which only the fused "
        "kernels run: with the 1-thread build's).", "",
        *lines, "", _summary(summary), ""])
    write_text(args.out, text)
    print(f"wrote {args.out}")


def _summary(summary: dict) -> str:
    """The issue's goals, computed from the runs: pairs per CPU second, the whole build over
    the occlusion queries (today's and the issue's), and the ≥ 10^9-pair build."""
    if "room10 dense" not in summary:
        return ""
    dense = summary["room10 dense"]["fused-1"]
    text = (f"Dense room10 on one thread: {dense['pairs'] / dense['cpu_seconds']:.3g} pairs per "
            f"CPU second (goal ≥ 5×10^7); the whole build's {dense['cpu_seconds']:.2f} CPU s "
            f"are {dense['cpu_seconds'] / dense['occlusion_cpu']:.1f}× this run's "
            f"{dense['occlusion_cpu']:.3f} s of occlusion queries (goal ≤ 3×), and "
            f"{dense['cpu_seconds'] / ISSUE_OCCLUSION_SECONDS:.2f}× the "
            f"{ISSUE_OCCLUSION_SECONDS} s the Embree queries took in the issue's measurement "
            f"(≤ 3× there is ≤ {3 * ISSUE_OCCLUSION_SECONDS:.2f} s; the queries have since "
            "become faster, so the ratio's denominator moved): the "
            f"kernel takes {dense['kernel_cpu']:.3f} s and the calling thread (context, plan, "
            f"CSR assembly) {dense['caller_cpu']:.3f} s; {dense['system_cpu']:.2f} s of the "
            "whole were system time.")
    billion = summary.get("room10 dense, 0.07 m grid")
    if billion:
        two, one = billion["fused-2"], billion["fused-1"]
        text += (f" The ≥ 10^9-pair build ({two['pairs']:.3g} pairs, {two['nonzeros']:.3g} "
                 f"nonzeros) took {two['seconds']:.1f} s on 2 threads and {one['seconds']:.1f} s "
                 f"on 1 (goal < 60 s; load {two['load']:.1f} / {one['load']:.1f}), the same "
                 f"matrix on both: {two['digest'] == one['digest']}.")
    return text


if __name__ == "__main__":
    main()
