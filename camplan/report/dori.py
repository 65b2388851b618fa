"""DORI zones on the plan: per target position, the best image-detail level a placement reaches.

Levels (pixel density on the target, px/m) follow IEC 62676-4:2015 by default — detect 25,
observe 62.5, recognize 125, identify 250 — the levels the study files' ``dori:`` field uses.
The 2025 edition (IEC 62676-4:2025) replaced DORI by seven levels ("OODPCVS": overview 20,
outline 40, discern 80, perceive 125, characterize 250, validate 500, scrutinize 1500 px/m);
``edition="2025"`` maps with those instead.

Method: the free floor is cut into square cells (``cell`` metres); at each cell centre, on the
target plane, a target of the study's size faces each of the study's orientations. The
visibility matrix of those samples against the placed cameras (same model, same Embree scene,
no resolution threshold, values = pixel density ρ = ‖l'‖ / 2w) gives, per sample, the k-th
largest density among the cameras — the detail that k cameras deliver at once. A position's
level is the best over its orientations (a person there, facing the best way, is seen at that
level by k cameras). The fraction of the floor at each level counts cells, which have equal
area.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from camplan.cameras import CandidateTable
from camplan.environment import Environment
from camplan.targets import DORI_DENSITY, TargetSamples
from camplan.visibility import visibility_matrix

#: Pixel-density levels (px/m) per edition of IEC 62676-4, lowest first.
EDITIONS: dict[str, tuple[tuple[str, float], ...]] = {
    "2015": tuple(DORI_DENSITY.items()),  # the study files' ``dori:`` levels
    "2025": (("overview", 20.0), ("outline", 40.0), ("discern", 80.0), ("perceive", 125.0),
             ("characterize", 250.0), ("validate", 500.0), ("scrutinize", 1500.0)),
}


@dataclass(frozen=True)
class DoriScale:
    """The levels of one edition. Level 0 is "below the lowest"; level i ≥ 1 is
    ``names[i - 1]``, reached at ``densities[i - 1]`` px/m. ``colours`` (L + 1, 4) RGBA."""

    edition: str
    names: tuple[str, ...]
    densities: np.ndarray
    colours: np.ndarray

    @classmethod
    def of(cls, edition: str = "2015") -> DoriScale:
        if edition not in EDITIONS:
            raise ValueError(f"unknown IEC 62676-4 edition {edition!r} (choose from "
                             f"{', '.join(EDITIONS)})")
        import matplotlib.pyplot as plt

        names, densities = zip(*EDITIONS[edition], strict=True)
        ramp = plt.get_cmap("RdYlGn")(np.linspace(0.15, 0.95, len(names)))
        colours = np.vstack([[0.85, 0.85, 0.85, 1.0], ramp])
        return cls(edition, tuple(names), np.asarray(densities), colours)

    @property
    def labels(self) -> list[str]:
        """One label per level, level 0 first (e.g. ``"observe ≥ 62.5 px/m"``)."""
        return [f"below {self.names[0]}"] + [f"{name} ≥ {density:g} px/m" for name, density
                                             in zip(self.names, self.densities, strict=True)]

    def level_of(self, density: np.ndarray) -> np.ndarray:
        """Level index (0 … L) of pixel densities (px/m)."""
        return np.searchsorted(self.densities, np.asarray(density, dtype=float), side="right")

    @property
    def title(self) -> str:
        return f"IEC 62676-4:{self.edition}"


def required_density(study) -> float:
    """A study's resolution requirement as a pixel density in px/m: T / 2w, or the 2015
    "detect" level (25 px/m) when the study sets no threshold."""
    targets = study.targets
    density = targets.min_pixels / (2 * targets.half_width)
    return density if density > 0 else DORI_DENSITY["detect"]


@dataclass
class FloorGrid:
    """Square cells over the free floor. ``xy`` (P, 2) cell centres in metres; ``cell`` (P, 2)
    their integer (i, j) on the grid whose edges are ``x_edges``, ``y_edges``."""

    xy: np.ndarray
    cell: np.ndarray
    x_edges: np.ndarray
    y_edges: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.x_edges) - 1, len(self.y_edges) - 1

    def raster(self, values: np.ndarray, fill: float = np.nan) -> np.ndarray:
        """(nx, ny) array with ``values`` (P,) at the cells, ``fill`` off the floor."""
        out = np.full(self.shape, fill, dtype=float)
        out[self.cell[:, 0], self.cell[:, 1]] = values
        return out


def floor_grid(environment: Environment, height: float, cell: float) -> FloorGrid:
    """Cells of ``cell`` metres whose centre a person can stand on (target at ``height``)."""
    xmin, ymin, xmax, ymax = environment.bounds
    x_edges = np.arange(xmin, xmax + cell * 0.999, cell)
    y_edges = np.arange(ymin, ymax + cell * 0.999, cell)
    i, j = np.meshgrid(np.arange(len(x_edges) - 1), np.arange(len(y_edges) - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    xy = np.column_stack([x_edges[i] + cell / 2, y_edges[j] + cell / 2])
    free = environment.floor_free(xy, height)
    return FloorGrid(xy[free], np.column_stack([i, j])[free], x_edges, y_edges)


def grid_targets(grid: FloorGrid, targets: TargetSamples) -> TargetSamples:
    """The study's target model (size, orientations, angle of view) at every grid cell, with
    no resolution threshold and no mutual occluder (DORI is about detail, not crowding)."""
    height = float(targets.position[0, 2])
    thetas = np.unique(np.round(targets.theta, 9))
    positions = np.column_stack([grid.xy, np.full(len(grid.xy), height)])
    return TargetSamples.product(positions, thetas, None, targets.half_width,
                                 angle_of_view=targets.angle_of_view, min_pixels=0.0)


@dataclass
class DoriMap:
    """What :func:`dori_map` found. ``density`` (P,): per grid cell the best, over
    orientations, of the k-th largest pixel density among the cameras (px/m); ``level`` (P,)
    its level index in ``scale``; ``fractions`` (L + 1,) the share of floor cells at each
    level; ``samples``/``sample_density`` the grid targets and their (M, m) dense densities
    (0 where a camera does not see a sample)."""

    grid: FloorGrid
    scale: DoriScale
    k: int
    density: np.ndarray
    level: np.ndarray
    fractions: np.ndarray
    samples: TargetSamples
    sample_density: np.ndarray

    def fraction_at_least(self, name: str) -> float:
        """Share of the floor reaching level ``name`` or better."""
        level = self.scale.names.index(name) + 1
        return float(self.fractions[level:].sum())


def kth_largest(values: np.ndarray, k: int) -> np.ndarray:
    """(M,) the k-th largest entry of each row of ``values`` (M, m); 0 when m < k."""
    if values.shape[1] < k:
        return np.zeros(len(values))
    return np.partition(values, values.shape[1] - k, axis=1)[:, values.shape[1] - k]


def dori_map(environment: Environment, cameras: CandidateTable, targets: TargetSamples,
             k: int = 1, cell: float = 0.25, edition: str = "2015",
             backend: str = "auto") -> DoriMap:
    """DORI levels reached by ``cameras`` (the placed ones) for multiplicity ``k`` on a grid
    of ``cell`` metres over the free floor, with the target model of ``targets``."""
    scale = DoriScale.of(edition)
    grid = floor_grid(environment, float(targets.position[0, 2]), cell)
    samples = grid_targets(grid, targets)
    matrix = visibility_matrix(environment, cameras, samples, backend=backend,
                               values="density", progress=False).matrix
    dense = sp.csr_matrix(matrix).toarray().astype(float)
    per_sample = kth_largest(dense, k)
    density = np.zeros(len(grid.xy))
    np.maximum.at(density, samples.position_index, per_sample)
    level = scale.level_of(density)
    fractions = np.bincount(level, minlength=len(scale.names) + 1) / max(len(level), 1)
    return DoriMap(grid, scale, k, density, level, fractions, samples, dense)
