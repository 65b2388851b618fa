"""p frames at once: p cameras sharing the requests, or p consecutive views of one camera.

Objective (the seeds' future work, 001 §6; Xu, Song et al. 2008): every user is served by the
best of the p frames,

    F(S) = Σ_i w_i max_{c ∈ S} s_i(r_i, c),   |S| = p.

For p consecutive views this is the same objective with no travel-time term (the views are
not ordered). F is monotone submodular (a weighted facility-location function), so:

- ``multi_exact``: for small n, the optimum by enumeration. Assigning every request to its
  best frame partitions the requests into ≤ p groups, and the optimum is the best partition's
  Σ_groups (single-frame optimum of the group): every group is solved by an exact single-frame
  method ("corners"/"brute-corners" for discrete zoom, "vc-ic-ds" for a zoom range), each of
  the 2^n subsets once. Exact whenever that single-frame method is.
- ``multi_greedy``: the greedy algorithm over a finite candidate set C, which gets
  F ≥ (1 − 1/e)·max_{S ⊆ C} F(S) (Nemhauser–Wolsey–Fisher 1978). C is the lattice of 000
  §3.3.1 for a zoom range (000 Lemma 1 holds request by request, so every optimal frame with
  z* ≤ z_max − d_z has a candidate keeping (1 − ε) of each user's satisfaction: then
  F ≥ (1 − 1/e)(1 − ε)·optimum); for discrete zoom C is the virtual-corner candidates of every
  level, and the bound is relative to C only (with p ≥ 2 the optimum need not lie on them).
  This is not Xu and Song's O(n/ε³ + p²/ε⁶) algorithm, which was not implemented.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from camplan import interrupt
from camplan.errors import StudyError
from camplan.frames._plateau import candidate_axes
from camplan.frames.lattice import build_lattice, value_exponent
from camplan.frames.metrics import check_weights, satisfaction
from camplan.frames.model import Camera, Frame, Requests

__all__ = ["MultiSolution", "candidates", "coverage", "multi_exact", "multi_greedy"]

#: enumeration visits every subset of requests; beyond this n use `multi_greedy`
MAX_EXACT_N = 10
#: candidate rows of the satisfaction matrix held at once (F·n floats)
_BLOCK = 1 << 21


class MultiSolution(NamedTuple):
    """p frames, F at them, and the bound: F ≥ (1 − guarantee)·optimum, where the optimum is
    over all reachable frames (``relative_to="frames"``) or over the candidate set
    (``relative_to="candidates"``)."""

    frames: tuple[Frame, ...]
    value: float
    guarantee: float
    relative_to: str
    evaluations: int


def coverage(requests: Requests, frames, metric: str = "giom", b: float = 1.0,
             weights=None, aspect=(4.0, 3.0)) -> float:
    """F(S) = Σ_i w_i max_{c ∈ S} s_i(r_i, c) for frames (p, 3)."""
    weights = check_weights(weights, len(requests))
    per_frame = satisfaction(requests, np.asarray(frames, float), metric, b, aspect)
    return float(per_frame.max(axis=0) @ weights)


def _check_p(p: int) -> int:
    if int(p) != p or p < 1:
        raise StudyError(f"must be an integer >= 1, got {p}", field="p")
    return int(p)


def _exact_single(camera: Camera) -> str:
    from camplan.frames.api import methods

    available = methods()
    names = ("corners", "brute-corners") if camera.discrete else ("vc-ic-ds", "vc-ic", "bvc")
    for name in names:
        if name in available:
            return name
    raise StudyError("no exact single-frame method for this camera's zoom is available",
                     field="method")


def multi_exact(requests: Requests, camera: Camera, p: int, *, metric: str = "giom",
                b: float = 1.0, weights: np.ndarray | None = None) -> MultiSolution:
    """The optimal p frames by enumerating request partitions (n ≤ MAX_EXACT_N)."""
    from camplan.frames.api import methods

    p = _check_p(p)
    n = len(requests)
    if n > MAX_EXACT_N:
        raise StudyError(f"enumeration needs n <= {MAX_EXACT_N}, got {n}; use greedy",
                         field="requests")
    weights = check_weights(weights, n)
    solve = methods()[_exact_single(camera)]
    best_of_subset: dict[int, tuple[float, Frame]] = {0: (0.0, camera.clip(
        (camera.pan[0], camera.tilt[0], camera.zoom_bounds[0])))}
    for mask in range(1, 1 << n):
        interrupt.check()
        members = np.array([(mask >> i) & 1 for i in range(n)], dtype=float)
        single = solve(requests, camera, metric=metric, b=b, weights=weights * members)
        best_of_subset[mask] = (float(single.value), single.frame)
    # best[k][mask]: the best split of `mask` into ≤ k groups (subset DP over partitions)
    full = (1 << n) - 1
    best = {mask: (best_of_subset[mask][0], (mask,)) for mask in range(full + 1)}
    for _ in range(1, min(p, n)):
        nxt = dict(best)
        for mask in range(1, full + 1):
            low = mask & -mask  # the group holding the lowest member: no double counting
            sub = mask
            while sub:
                if sub & low:
                    value = best_of_subset[sub][0] + best[mask ^ sub][0]
                    if value > nxt[mask][0] + 1e-15:
                        nxt[mask] = (value, (sub, *best[mask ^ sub][1]))
                sub = (sub - 1) & mask
        best = nxt
    groups = [g for g in best[full][1] if g]
    frames = [best_of_subset[g][1] for g in groups]
    while len(frames) < p:  # fewer groups than frames: the spare frames repeat the first
        frames.append(frames[0])
    value = coverage(requests, frames, metric, b, weights, camera.aspect)
    return MultiSolution(tuple(frames), value, 0.0, "frames", (1 << n) - 1)


def candidates(requests: Requests, camera: Camera, metric: str, b: float, epsilon: float
                ) -> tuple[np.ndarray, float]:
    """The greedy's candidate frames (F, 3) and the per-request loss bound ε of the set (the
    lattice's; NaN for discrete zoom, where no such bound holds for p ≥ 2)."""
    if camera.discrete:
        blocks = []
        for z in camera.zoom_levels:
            xs, ys = candidate_axes(requests, camera, z)
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            blocks.append(np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)]))
        return np.concatenate(blocks), math.nan
    grid = build_lattice(camera, epsilon, value_exponent(metric, b))
    gx, gy, gz = np.meshgrid(grid.xs, grid.ys, grid.levels, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()]), grid.epsilon


def multi_greedy(requests: Requests, camera: Camera, p: int, *, metric: str = "giom",
                 b: float = 1.0, weights: np.ndarray | None = None, epsilon: float = 0.2
                 ) -> MultiSolution:
    """p frames chosen greedily from the candidate set: F ≥ (1 − 1/e)·best over candidates."""
    p = _check_p(p)
    weights = check_weights(weights, len(requests))
    frames, _ = candidates(requests, camera, metric, b, epsilon)
    served = np.zeros(len(requests))  # max_{c ∈ S} s_i so far
    chosen: list[Frame] = []
    rows = max(1, _BLOCK // len(requests))
    for _ in range(p):
        best_gain, best_index = -1.0, 0
        for start in range(0, len(frames), rows):
            interrupt.check()
            s = satisfaction(requests, frames[start:start + rows], metric, b, camera.aspect)
            gain = np.maximum(s - served, 0.0) @ weights
            j = int(np.argmax(gain))
            if gain[j] > best_gain:
                best_gain, best_index = float(gain[j]), start + j
        frame = Frame(*map(float, frames[best_index]))
        chosen.append(frame)
        served = np.maximum(served, satisfaction(requests, np.array([frame]), metric, b,
                                                 camera.aspect)[0])
    value = float(served @ weights)
    guarantee = 1.0 / math.e if p > 1 else 0.0  # p = 1: greedy is the best candidate
    return MultiSolution(tuple(chosen), value, guarantee, "candidates", p * len(frames))
