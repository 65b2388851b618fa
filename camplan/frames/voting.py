"""Tele-Actor spatial dynamic voting analytics (seed 000 §5.6 and ch. 6), numpy only.

Users click *votels* on a voting image. Each votel becomes a voter interest function (a
bivariate normal truncated to the image, 000 §6.3.1); their mean is the majority (ensemble)
interest function; cutting it at the height that leaves a fraction ``r`` of its volume above
the plane gives the consensus regions (connected components, §6.4); the region holding most
final votels is the ensemble (majority) consensus region (§5.6.2); the votel density ratio
measures collaboration (§5.6.3); the leadership score is a low-pass filter of how early each
voter settled in the majority region (§6.3.2).

Everything is evaluated on a regular ``cells = (rows, cols)`` lattice over the image extent
``(x0, y0, x1, y1)`` (image units, e.g. pixels; y may point down). Interest functions are
densities per unit area, so they integrate to 1 over the extent. The work is O(n + m) for n
votels and m cells: each votel contributes a separable kernel, summed with one matrix
product, and the components are found by vectorized label propagation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Consensus",
    "cell_index",
    "consensus",
    "consensus_regions",
    "cut_height",
    "density_ratios",
    "ensemble_interest",
    "leadership_terms",
    "leadership_update",
    "voter_interest",
]

Extent = tuple[float, float, float, float]


def _check(votels: np.ndarray, extent: Extent, sigma) -> tuple[np.ndarray, np.ndarray]:
    votels = np.asarray(votels, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(votels)):
        raise ValueError("votels: must be finite")
    x0, y0, x1, y1 = (float(v) for v in extent)
    if not (x1 > x0 and y1 > y0):
        raise ValueError("extent: must have x1 > x0 and y1 > y0")
    sig = np.broadcast_to(np.asarray(sigma, dtype=float), (2,)).copy()
    if not np.all(sig > 0):
        raise ValueError("sigma: must be > 0")
    return votels, sig


def _centres(extent: Extent, cells: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, float]:
    """Cell centres along x (cols,) and y (rows,), and the cell area."""
    x0, y0, x1, y1 = extent
    rows, cols = cells
    dx, dy = (x1 - x0) / cols, (y1 - y0) / rows
    xs = x0 + dx * (np.arange(cols) + 0.5)
    ys = y0 + dy * (np.arange(rows) + 0.5)
    return xs, ys, dx * dy


def _factors(votels: np.ndarray, sigma: np.ndarray, extent: Extent,
             cells: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, float]:
    """Per-votel x factors (n, cols) and y factors (n, rows) of the truncated normal.

    The covariance is diagonal, diag(σx², σy²), so the density is gx(x)·gy(y); each factor is
    renormalised on the lattice so that Σ gx·dx = Σ gy·dy = 1 (the truncation to the image).
    """
    xs, ys, area = _centres(extent, cells)
    dx = (extent[2] - extent[0]) / cells[1]
    dy = (extent[3] - extent[1]) / cells[0]
    gx = np.exp(-0.5 * ((xs[None, :] - votels[:, :1]) / sigma[0]) ** 2)
    gy = np.exp(-0.5 * ((ys[None, :] - votels[:, 1:]) / sigma[1]) ** 2)
    # a votel far outside the image would have no mass left: keep it as a point at the edge
    gx /= np.maximum(gx.sum(axis=1, keepdims=True) * dx, 1e-300)
    gy /= np.maximum(gy.sum(axis=1, keepdims=True) * dy, 1e-300)
    return gx, gy, area


def voter_interest(votel, extent: Extent, sigma=10.0,
                   cells: tuple[int, int] = (160, 160)) -> np.ndarray:
    """One voter interest function f_ik (000 §6.3.1): N(votel, diag(σ²)) truncated to the
    image, as a density (rows, cols) per unit area integrating to 1 over the extent."""
    votels, sig = _check(votel, extent, sigma)
    gx, gy, _ = _factors(votels[:1], sig, extent, cells)
    return gy[0][:, None] * gx[0][None, :]


def ensemble_interest(votels, extent: Extent, sigma=10.0,
                      cells: tuple[int, int] = (160, 160)) -> np.ndarray:
    """The majority (ensemble) interest function f_k = (1/n) Σ_i f_ik (000 §6.3.1), a density
    (rows, cols); all zeros when there is no votel."""
    votels, sig = _check(votels, extent, sigma)
    if len(votels) == 0:
        return np.zeros(cells)
    gx, gy, _ = _factors(votels, sig, extent, cells)
    return (gy.T @ gx) / len(votels)


def cut_height(density: np.ndarray, r: float = 0.10, tol: float = 1e-9) -> float:
    """Height z_k of the cutting plane: the volume of f above the plane, ∫ max(f − z, 0),
    is the fraction r of the total volume ∫ f (000 §6.3.1, r = 0.10; binary search, §6.4).

    Units are those of ``density``; the cell area cancels in the ratio."""
    if not 0.0 < r < 1.0:
        raise ValueError("r: must be in (0, 1)")
    total = float(density.sum())
    if total <= 0.0:
        return 0.0
    lo, hi = 0.0, float(density.max())
    while hi - lo > tol * max(hi, 1e-300):
        mid = 0.5 * (lo + hi)
        if np.maximum(density - mid, 0.0).sum() / total > r:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def consensus_regions(mask: np.ndarray) -> np.ndarray:
    """Labels (rows, cols) of the 4-connected components of ``mask``: 0 outside, 1..l inside,
    numbered in row-major order of each component's first cell (000 §6.4).

    Vectorized union by minimum label with pointer jumping, instead of the seed's two-pass
    raster scan; the result is the same partition."""
    mask = np.asarray(mask, dtype=bool)
    rows, cols = mask.shape
    flat = mask.ravel()
    index = np.arange(flat.size)
    right = (index % cols < cols - 1) & flat & np.roll(flat, -1)
    down = (index < flat.size - cols) & flat & np.roll(flat, -cols)
    a = np.concatenate([index[right], index[down]])
    b = np.concatenate([index[right] + 1, index[down] + cols])
    label = index.copy()
    while True:
        la, lb = label[a], label[b]
        if np.array_equal(la, lb):
            break
        low = np.minimum(la, lb)
        np.minimum.at(label, la, low)
        np.minimum.at(label, lb, low)
        while True:  # pointer jumping: every cell points straight at its root
            nxt = label[label]
            if np.array_equal(nxt, label):
                break
            label = nxt
    out = np.zeros(flat.size, dtype=np.int64)
    roots = label[flat]
    _, first, inverse = np.unique(roots, return_index=True, return_inverse=True)
    rank = np.argsort(np.argsort(first))  # number components by their first cell
    out[flat] = rank[inverse] + 1
    return out.reshape(rows, cols)


def cell_index(votels: np.ndarray, extent: Extent, cells: tuple[int, int]) -> np.ndarray:
    """Flat (row-major) lattice cell of each point (n, 2); points outside go to the edge."""
    votels = np.asarray(votels, dtype=float).reshape(-1, 2)
    x0, y0, x1, y1 = extent
    rows, cols = cells
    col = np.clip(((votels[:, 0] - x0) / (x1 - x0) * cols).astype(np.int64), 0, cols - 1)
    row = np.clip(((votels[:, 1] - y0) / (y1 - y0) * rows).astype(np.int64), 0, rows - 1)
    return row * cols + col


def density_ratios(counts: np.ndarray, areas: np.ndarray, total_votes: int,
                   image_area: float) -> tuple[np.ndarray, float]:
    """Votel density ratio D_kj = (n_kj / N_k)·(A / a_kj) per region and the overall
    collaboration D_k = (Σ n_kj / N_k)·A / Σ a_kj (000 §5.6.3).

    The seed prints D_k = A / Σ a_kj, which is the same when every votel lies in a region;
    the general form is the one its Table 5.1 "Overall" row obeys (27 votes, width 145,
    A = 320 → 2.21)."""
    counts = np.asarray(counts, dtype=float)
    areas = np.asarray(areas, dtype=float)
    if total_votes <= 0 or len(counts) == 0:
        return np.zeros(len(counts)), 0.0
    ratios = counts / total_votes * image_area / areas
    overall = counts.sum() / total_votes * image_area / areas.sum()
    return ratios, float(overall)


@dataclass(frozen=True)
class Consensus:
    """Consensus analysis of one voting image.

    labels: (rows, cols) region label per cell (0 = none); counts, areas, ratios: (l,) per
    region (votels inside, area in image units², votel density ratio); ensemble: index into
    those arrays of the ensemble consensus region (−1 when there is none); member: (n,) the
    region index of each votel (−1 outside); height: cutting height z_k; collaboration: D_k.
    """

    labels: np.ndarray
    counts: np.ndarray
    areas: np.ndarray
    ratios: np.ndarray
    ensemble: int
    member: np.ndarray
    height: float
    collaboration: float

    @property
    def in_ensemble(self) -> np.ndarray:
        """(n,) bool: the votel lies in the ensemble consensus region (I_{k}(i, *))."""
        return (self.member == self.ensemble) & (self.ensemble >= 0)


def consensus(votels, extent: Extent, sigma=10.0, r: float = 0.10,
              cells: tuple[int, int] = (160, 160)) -> Consensus:
    """Consensus regions, the ensemble consensus region (most votels; ties → the lowest
    label) and the votel density ratios for the final votels (n, 2) of one voting image."""
    votels, _ = _check(votels, extent, sigma)
    density = ensemble_interest(votels, extent, sigma, cells)
    height = cut_height(density, r) if len(votels) else 0.0
    labels = consensus_regions(density >= height) if len(votels) else np.zeros(cells, int)
    regions = int(labels.max())
    _, _, cell_area = _centres(extent, cells)
    areas = np.bincount(labels.ravel(), minlength=regions + 1)[1:] * cell_area
    member = labels.ravel()[cell_index(votels, extent, cells)] - 1 if len(votels) else \
        np.zeros(0, dtype=np.int64)
    counts = np.bincount(member[member >= 0], minlength=regions)[:regions]
    image_area = (extent[2] - extent[0]) * (extent[3] - extent[1])
    ratios, overall = density_ratios(counts, areas, len(votels), image_area)
    ensemble = int(np.argmax(counts)) if regions and counts.max() > 0 else -1
    return Consensus(labels, counts, areas, ratios, ensemble, member, height, overall)


def leadership_terms(voter: np.ndarray, times: np.ndarray, in_region: np.ndarray,
                     duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The per-image leadership term ((T − t_i)/T)·I_i of every voter (000 §6.3.2): one sort
    of the v votels by (voter, time), O(v log v), then O(v) vectorized passes.

    voter: (v,) integer voter index of each votel of the image, in any order; times: (v,)
    seconds since the image opened, in [0, T]; in_region: (v,) whether that votel lies in the
    majority consensus region C*; duration: T in seconds. I_i is whether the voter's last
    votel lies in C*; t_i is when the voter's votel entered C* for the last time and stayed,
    so (T − t_i)/T is the share of the voting time it spent there — the seed's "duration
    that the votel stays in the region" read so that early agreement scores high.

    Returns (voters, terms): the distinct voter indices (sorted) and their terms."""
    voter = np.asarray(voter, dtype=np.int64)
    times = np.clip(np.asarray(times, dtype=float), 0.0, duration)
    in_region = np.asarray(in_region, dtype=bool)
    if duration <= 0:
        raise ValueError("duration: must be > 0")
    if len(voter) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    order = np.lexsort((times, voter))
    v, t, inside = voter[order], times[order], in_region[order]
    starts = np.r_[True, v[1:] != v[:-1]]
    last = np.r_[starts[1:], True]
    # a run of in-region votels starts at a group start or after an out-of-region votel
    run_start = np.where(starts | np.r_[True, ~inside[:-1]], np.arange(len(v)), 0)
    run_start = np.maximum.accumulate(run_start)
    entry = t[run_start[last]]
    terms = np.where(inside[last], (duration - entry) / duration, 0.0)
    return v[last], terms


def leadership_update(previous: np.ndarray, terms: np.ndarray, alpha: float = 0.1) -> np.ndarray:
    """L_{k+1,i} = (1 − α) L_{k,i} + α·term_i (000 §6.3.2; L_0 = 0, α = 0.1)."""
    if not 0.0 < alpha <= 1.0:
        raise ValueError("alpha: must be in (0, 1]")
    return (1.0 - alpha) * np.asarray(previous, dtype=float) + alpha * np.asarray(terms)
