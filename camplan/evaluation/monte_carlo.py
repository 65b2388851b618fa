"""Monte-Carlo estimate of the mean visibility η (eq. 3.2) in the continuous target space.

Target samples are drawn afresh — position uniformly over the free floor (or from a traffic
prior), orientation uniformly, occluder start uniformly within the angle of view, height from a
height model — and judged by the exact visibility model of :mod:`camplan.visibility` for the
placed cameras only, never by the grid the placement was optimized on.

Draws come in batches of ``batch_size``, each with its own random stream: batch 0 draws from
``SeedSequence(seed)`` itself, batch i ≥ 1 from its child ``SeedSequence(seed,
spawn_key=(i − 1,))`` (what ``SeedSequence.spawn`` hands out). A batch's counts depend only on
its stream, and counts add exactly, so η is the same for a serial run, any number of threads
and any Dask cluster; a run of one batch draws what a single ``default_rng(seed)`` would.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from camplan import interrupt
from camplan.cameras import CandidateTable
from camplan.progress import progress_bar
from camplan.study import Study
from camplan.targets import TargetSamples, TrafficPrior
from camplan.visibility import visibility_matrix

#: Two-component mixture of adult heights (metres, mean and standard deviation), U.S. adults
#: in the spirit of Table 3.3's "bi-normal distribution based on U.S. census data": men
#: 1.754 ± 0.076, women 1.617 ± 0.071, equally likely.
CENSUS_HEIGHTS = ((1.754, 0.076), (1.617, 0.071))


@dataclass(frozen=True)
class HeightModel:
    """How far a sampled target sits above (+) or below (−) the study's target plane, metres.

    Use :meth:`fixed`, :meth:`offset`, :meth:`normal` or :meth:`census`.
    """

    kind: str = "fixed"
    offset_m: float = 0.0
    sd_m: float = 0.0

    @classmethod
    def fixed(cls) -> HeightModel:
        """Every target exactly on the plane."""
        return cls()

    @classmethod
    def offset(cls, metres: float) -> HeightModel:
        """Every target ``metres`` above the plane (Table 3.3's ±10 / ±20 cm)."""
        return cls("offset", float(metres))

    @classmethod
    def normal(cls, sd_m: float, mean_m: float = 0.0) -> HeightModel:
        """Offsets drawn from N(mean_m, sd_m²)."""
        if sd_m < 0:
            raise ValueError("sd_m must be >= 0")
        return cls("normal", float(mean_m), float(sd_m))

    @classmethod
    def census(cls) -> HeightModel:
        """Offsets of a person's height from the population mean, drawn from the two-component
        mixture :data:`CENSUS_HEIGHTS` (Table 3.3's "Random")."""
        return cls("census")

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n,) offsets in metres."""
        if self.kind == "fixed":
            return np.zeros(n)
        if self.kind == "offset":
            return np.full(n, self.offset_m)
        if self.kind == "normal":
            return rng.normal(self.offset_m, self.sd_m, size=n)
        if self.kind == "census":
            (m1, s1), (m2, s2) = CENSUS_HEIGHTS
            men = rng.random(n) < 0.5
            heights = np.where(men, rng.normal(m1, s1, n), rng.normal(m2, s2, n))
            return heights - (m1 + m2) / 2
        raise ValueError(f"unknown height model {self.kind!r}")


@dataclass(frozen=True)
class VisibilityMap:
    """Mean visibility per floor cell: ``eta[i, j]`` over x in ``x_edges[i:i+2]`` and y in
    ``y_edges[j:j+2]`` (metres); NaN where no sample fell; ``counts`` the samples per cell."""

    x_edges: np.ndarray
    y_edges: np.ndarray
    eta: np.ndarray
    counts: np.ndarray


@dataclass(frozen=True)
class MonteCarloEstimate:
    """η with its 95 % confidence interval (Wilson score), from ``samples`` draws.

    Attributes:
        eta: fraction of sampled targets seen by at least ``k`` placed cameras.
        ci: (low, high) 95 % confidence interval of η.
        samples: number of draws; ``k``: the multiplicity required.
        map: per-cell visibility for plots.
        per_camera: (m,) fraction of draws each placed camera sees (its contribution).
        seed: the seed used.
    """

    eta: float
    ci: tuple[float, float]
    samples: int
    k: int
    map: VisibilityMap
    per_camera: np.ndarray
    seed: int

    def __str__(self) -> str:
        low, high = self.ci
        return f"η = {self.eta:.4f} (95 % CI {low:.4f}–{high:.4f}, {self.samples:,} samples)"


@dataclass(frozen=True)
class FinitePrior:
    """A prior over a finite set of targets: draws (xy, theta) exactly from ``xy`` (n, 2)
    metres and ``theta`` (n,) radians with probability ∝ ``weight`` (n,). With it,
    :func:`monte_carlo` estimates the discrete covered fraction of that set."""

    xy: np.ndarray
    theta: np.ndarray
    weight: np.ndarray

    @classmethod
    def of_targets(cls, targets: TargetSamples) -> FinitePrior:
        """The study's own target samples, weighted by ρ_j."""
        return cls(targets.position[:, :2], targets.theta, targets.weight)

    def sample(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        rows = rng.choice(len(self.weight), size=n, p=self.weight / self.weight.sum())
        return self.xy[rows].copy(), self.theta[rows].copy()


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (well behaved near 0 and 1)."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (float(max(0.0, centre - half)), float(min(1.0, centre + half)))


def placement_indices(placement: Any, n_candidates: int) -> np.ndarray:
    """Candidate indices of a placement: a solver result (``.chosen``) or a sequence of ints.

    Raises ``ValueError`` naming the first index out of range.
    """
    chosen = getattr(placement, "chosen", placement)
    chosen = np.asarray(chosen)
    if chosen.dtype == bool:
        if chosen.size != n_candidates:
            raise ValueError(f"a boolean placement needs {n_candidates} entries, "
                             f"got {chosen.size}")
        chosen = np.flatnonzero(chosen)
    if chosen.size and not np.issubdtype(chosen.dtype, np.integer):
        raise ValueError("a placement is a sequence of candidate indices")
    chosen = chosen.astype(np.int64).ravel()
    bad = chosen[(chosen < 0) | (chosen >= n_candidates)]
    if bad.size:
        raise ValueError(f"placement names candidate {int(bad[0])}, but the study has "
                         f"{n_candidates} candidates (0–{n_candidates - 1})")
    return chosen


def _free_positions(study: Study, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 2) points uniform over the free floor, by rejection from the bounding box."""
    environment = study.environment
    height = float(study.spec.targets.height)
    xmin, ymin, xmax, ymax = environment.bounds
    acceptance = max(environment.floor_area / ((xmax - xmin) * (ymax - ymin)), 0.05)
    chunks, have = [], 0
    while have < n:
        batch = rng.uniform([xmin, ymin], [xmax, ymax],
                            size=(int((n - have) / acceptance * 1.1) + 16, 2))
        batch = batch[environment.floor_free(batch, height)]
        chunks.append(batch)
        have += len(batch)
    return np.concatenate(chunks)[:n]


def _prior_positions(study: Study, prior, rng: np.random.Generator, n: int):
    """(xy, theta) from a prior, redrawing points that land outside the free floor."""
    height = float(study.spec.targets.height)
    xy, theta = prior.sample(rng, n)
    for _ in range(100):
        bad = np.flatnonzero(~study.environment.floor_free(xy, height))
        if bad.size == 0:
            break
        xy[bad], theta[bad] = prior.sample(rng, bad.size)
    return xy, theta


def _draw_batch(study: Study, rng: np.random.Generator, n: int, prior,
                height_model: HeightModel) -> TargetSamples:
    """``n`` fresh target samples: position and orientation (uniform or from ``prior``),
    height from ``height_model``, occluder start uniform inside the angle of view. The
    occluder has the true width β the study guards against, not the discretization's β_m."""
    reference = study.targets
    if prior is None:
        xy = _free_positions(study, rng, n)
        theta = rng.uniform(0, 2 * np.pi, size=n)
    else:
        xy, theta = _prior_positions(study, prior, rng, n)
    z = float(study.spec.targets.height) + height_model.draw(rng, n)
    occluder, angle_of_view = reference.guaranteed_occluder, reference.angle_of_view
    if occluder > 0:
        span = 2 * np.pi if angle_of_view >= 2 * np.pi else angle_of_view - occluder
        beta_start = rng.uniform(0, span, size=n)
    else:
        beta_start = np.full(n, np.nan)
    return TargetSamples(np.column_stack([xy, z]), theta, beta_start, np.ones(n),
                         np.arange(n), reference.half_width, angle_of_view,
                         reference.min_pixels, occluder, occluder)


def batch_rng(seed: int | None, batch: int) -> np.random.Generator:
    """The random stream of batch ``batch`` (see the module docstring)."""
    root = np.random.SeedSequence(seed)
    if batch == 0:
        return np.random.default_rng(root)
    return np.random.default_rng(np.random.SeedSequence(root.entropy, spawn_key=(batch - 1,)))


@dataclass
class _Tally:
    """Integer counts of some batches; adding tallies is exact, so order does not matter."""

    visible: int
    seen_sum: np.ndarray
    counts: np.ndarray
    per_camera: np.ndarray

    def __add__(self, other: _Tally) -> _Tally:
        return _Tally(self.visible + other.visible, self.seen_sum + other.seen_sum,
                      self.counts + other.counts, self.per_camera + other.per_camera)


def _run_batch(study: Study, cameras: CandidateTable, seed: int | None, batch: int, n: int,
               prior, height_model: HeightModel, k: int, edges, backend: str,
               threads: int | None) -> _Tally:
    """Draw batch ``batch`` (``n`` targets) and count what ``cameras`` see of it."""
    x_edges, y_edges = edges
    sample = _draw_batch(study, batch_rng(seed, batch), n, prior, height_model)
    xy = sample.position[:, :2]
    if len(cameras):
        vm = visibility_matrix(study.environment, cameras, sample, backend=backend,
                               progress=False, workers=threads)
        counts_seen = vm.times_seen()
        per_camera = np.asarray(vm.binary().sum(axis=0), dtype=np.int64).ravel()
    else:
        counts_seen = np.zeros(n, dtype=np.int64)
        per_camera = np.zeros(0, dtype=np.int64)
    visible = counts_seen >= k
    seen_sum = np.zeros((len(x_edges) - 1, len(y_edges) - 1), dtype=np.int64)
    counts = np.zeros_like(seen_sum)
    ix = np.clip(np.searchsorted(x_edges, xy[:, 0], side="right") - 1, 0, len(x_edges) - 2)
    iy = np.clip(np.searchsorted(y_edges, xy[:, 1], side="right") - 1, 0, len(y_edges) - 2)
    np.add.at(seen_sum, (ix, iy), visible)
    np.add.at(counts, (ix, iy), 1)
    return _Tally(int(visible.sum()), seen_sum, counts, per_camera)


def monte_carlo(
    study: Study,
    placement: Any | Sequence[int],
    samples: int = 100_000,
    seed: int = 0,
    k: int | None = None,
    height_model: HeightModel | None = None,
    prior: TrafficPrior | FinitePrior | None = None,
    batch_size: int = 250_000,
    map_cell: float | None = None,
    backend: str = "auto",
    progress: bool | None = None,
    workers: int | None = None,
    client: Any | None = None,
) -> MonteCarloEstimate:
    """Estimate η of ``placement`` on ``study`` by ``samples`` fresh draws (vectorized batches).

    Args:
        placement: a solver result (anything with ``.chosen``), candidate indices, a boolean
            mask over the candidates, or a :class:`~camplan.cameras.CandidateTable` of cameras
            of its own (e.g. :func:`~camplan.evaluation.uniform_placement`).
        k: multiplicity required (default: the study's requirement).
        height_model: target height about the plane (default :meth:`HeightModel.fixed`).
        prior: where to draw positions and orientations from: a :class:`TrafficPrior`
            (e.g. ``study.prior``), a :class:`FinitePrior`, or anything with
            ``sample(rng, n) -> (xy, theta)``; default uniform position over the free floor
            and uniform orientation.
        batch_size: draws per batch (each batch has its own random stream, so changing it
            changes the draws; ``workers`` and ``client`` do not).
        map_cell: cell size of the visibility map in metres (default: the target grid spacing,
            or 1/20 of the floor's larger side).
        workers: threads for each batch's visibility build (default: all cores).
        client: a ``dask.distributed.Client``: batches become tasks on its cluster (the study
            is scattered to every worker once).
    """
    if int(samples) != samples or samples <= 0:
        raise ValueError(f"samples must be a positive integer, got {samples!r}")
    if int(batch_size) != batch_size or batch_size <= 0:
        raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
    if isinstance(placement, CandidateTable):  # cameras of their own, e.g. a baseline
        cameras = placement
        chosen = np.arange(len(cameras))
    else:
        chosen = placement_indices(placement, len(study.candidates))
        cameras = study.candidates.subset(chosen)
    k = study.requirement.k if k is None else int(k)
    if k < 1:
        raise ValueError("k must be at least 1")
    height_model = height_model or HeightModel.fixed()

    xmin, ymin, xmax, ymax = study.environment.bounds
    cell = map_cell or study.spec.targets.sampling.spacing or max(xmax - xmin, ymax - ymin) / 20
    edges = (np.arange(xmin, xmax + cell, cell), np.arange(ymin, ymax + cell, cell))
    sizes = [min(batch_size, samples - first) for first in range(0, samples, batch_size)]
    options = dict(prior=prior, height_model=height_model, k=k, edges=edges, backend=backend)
    total = _Tally(0, 0, 0, np.zeros(len(chosen), dtype=np.int64))
    with progress_bar(samples, "monte carlo", progress) as advance:
        if client is None:
            for batch, n in enumerate(sizes):
                interrupt.check()
                total = total + _run_batch(study, cameras, seed, batch, n, threads=workers,
                                           **options)
                advance(n)
        else:
            from dask.distributed import as_completed

            shared = client.scatter(study, broadcast=True, hash=False)
            futures = client.map(_run_batch, [shared] * len(sizes), [cameras] * len(sizes),
                                 [seed] * len(sizes), range(len(sizes)), sizes, threads=1,
                                 pure=False, **options)
            size_of = {future.key: n for future, n in zip(futures, sizes, strict=True)}
            try:
                for future in as_completed(futures):
                    interrupt.check()
                    total = total + future.result()
                    advance(size_of[future.key])
            finally:
                client.cancel(futures)
    with np.errstate(invalid="ignore", divide="ignore"):
        eta_map = np.where(total.counts > 0, total.seen_sum / total.counts, np.nan)
    return MonteCarloEstimate(
        eta=total.visible / samples, ci=wilson_interval(total.visible, samples),
        samples=int(samples), k=k,
        map=VisibilityMap(edges[0], edges[1], eta_map, total.counts.astype(float)),
        per_camera=total.per_camera / samples, seed=seed)
