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
- ``multi_lattice``: p frames on the ε-lattice of the single-frame algorithm, after Xu, Song,
  Yi and van der Stappen (ICRA 2008), with a certified bound against every reachable frame
  (its docstring says what was derived: the paper's text was not available, only its
  abstract).

`select_frames` is the p-frame surface: a method of `P_METHODS` by name, or "auto".
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from camplan import interrupt
from camplan.errors import StudyError
from camplan.frames._plateau import candidate_axes
from camplan.frames.grid import grid_levels
from camplan.frames.lattice import build_lattice, stacked_layer_values, value_exponent
from camplan.frames.metrics import (
    check_metric,
    check_weights,
    discount,
    resolution_form,
    satisfaction,
)
from camplan.frames.model import Camera, Frame, Requests

__all__ = ["P_METHODS", "MultiResult", "MultiSolution", "candidates", "coverage", "multi_exact",
           "multi_greedy", "multi_lattice", "select_frames"]

#: enumeration visits every subset of requests; beyond this n use `multi_greedy`
MAX_EXACT_N = 10
#: candidate rows of the satisfaction matrix held at once (F·n floats)
_BLOCK = 1 << 21
#: lattice frames whose exact marginal gain `multi_lattice` computes at once
_BATCH = 64
#: batches `multi_lattice` spends tightening its upper bound after the greedy
_BOUND_BATCHES = 8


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
    """The optimal p frames by enumerating request partitions (n ≤ MAX_EXACT_N).

    The guarantee is 0 (exact) whenever it returns: the optimum's assignment of requests to
    their best frames is one of the partitions enumerated, and each group is solved by an exact
    single-frame method. On a zoom range that is vc-ic-ds, exact for iom (its resolution
    exponent is 2, whatever ``b`` says) and for giom/crr with an integer b or inf (000 Lemma 8:
    then z^(b+1)·s'(z) is a polynomial); for any other b it raises (field ``b``) — neither seed
    gives an exact method there, nor anything on p-frame exactness (000 §7.2 and 001 §6 leave
    p frames to future work).
    """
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


def _gains(requests: Requests, frames: np.ndarray, served: np.ndarray, scale: np.ndarray,
           weights: np.ndarray, metric: str, b: float, aspect) -> np.ndarray:
    """Σ_i w_i (scale_f · s_i(c_f) − served_i)₊ for frames (F, 3), scale (F,) → (F,)."""
    s = satisfaction(requests, frames, metric, b, aspect) * scale[:, None]
    return np.maximum(s - served, 0.0) @ weights


def _top(values: np.ndarray, k: int) -> np.ndarray:
    """Indices of the k largest values (any order)."""
    k = min(k, values.size)
    return np.argpartition(-values, k - 1)[:k]


def multi_lattice(requests: Requests, camera: Camera, p: int, *, metric: str = "giom",
                  b: float = 1.0, weights: np.ndarray | None = None, epsilon: float = 0.1
                  ) -> MultiSolution:
    """p frames on the ε-lattice, F ≥ (1 − guarantee)·optimum over all reachable frames.

    After Xu, Song, Yi, van der Stappen, "An approximation algorithm for the least overlapping
    p-frame problem with non-partial coverage" (ICRA 2008). Only its abstract was available:
    candidate frames on the single-frame lattice, an induction from the (p − 1)-frame solution
    to the p-frame one, O(n/ε³ + p²/ε⁶). Their model differs from camplan's: frames almost
    disjoint and a request counted only when one frame covers it whole (their RRNPC metric).
    What is implemented here is derived for camplan's F (a request is served by the best of
    the p frames, partial coverage counts, any metric) on the lattice of 000 §3.3.1
    (`camplan.frames.lattice.build_lattice`, per-request loss ε_L at most):

    1. s(c) for every lattice frame c, the virtual layer z_max + d_z included, by FBS
       (`stacked_layer_values`): O(n/ε + 1/ε³) (the paper's O(n/ε³) term). From the second
       frame on, one more FBS pass per frame bounds every marginal gain at once (requests
       reweighted by what S_{k−1} already gives them, `residual_bound`).
    2. The induction S_k = S_{k−1} + argmax_c [F(S_{k−1} + c) − F(S_{k−1})] over the feasible
       lattice frames, lazily: s(c) bounds every marginal gain of c, and a gain once computed
       bounds the later ones (F is submodular), so a gain is computed, in O(n), only for
       frames whose bound could still win; the chosen frame has the largest exact gain. The
       result is the greedy one: F(S_p) ≥ (1 − 1/e)·max over p lattice frames
       (Nemhauser–Wolsey–Fisher), hence ≥ (1 − 1/e)(1 − ε_L)·optimum whenever every optimal
       frame has z ≤ z_max − d_z.
    3. The certificate, valid without that condition: each optimal frame c* lies inside a
       lattice frame c' with s_i(c*) ≤ κ(c')·s_i(c') for every request (000 Lemmas 1–2),
       κ = 1/(1 − ε_L) on the feasible layers and ((z_max + d_z)/max(z_max − d_z, z_min))^β
       on the virtual one. So optimum ≤ max_{|T| ≤ p} G(T), G(T) = Σ_i w_i max_{c∈T}
       κ(c)s_i(c), a submodular function, and max G ≤ G(S_p) + the p largest marginal gains
       of G at S_p, each bounded by κ(c)s(c) or computed exactly for the frames with the
       largest bounds. Also optimum ≤ the sum of the p largest κ(c)s(c). The smaller bound U
       gives ``guarantee`` = 1 − F(S_p)/U (≥ ε_L; for p = 1 never looser than `lattice`'s
       bound before its exact top-layer step, which is not repeated here).

    Work: O(p·(n/ε + 1/ε³) + k·n) for k exact gains (k adapts to the instance; all of them
    in the worst case); the paper's p²/ε⁶ term, pairs of lattice frames, does not arise.
    ε sets the lattice; the returned guarantee is the proven one, which for p ≥ 2 is usually
    larger than ε (U counts a request served by two frames twice). Continuous zoom only,
    finite b; every returned frame is a reachable lattice frame.
    """
    p = _check_p(p)
    b = check_metric(metric, b)
    weights = check_weights(weights, len(requests))
    beta = value_exponent(metric, b)
    grid = build_lattice(camera, epsilon, beta)  # continuous zoom, 0 < ε < 1, finite b
    z_min, z_max = camera.zoom
    zs = np.array([*grid.levels, grid.virtual])
    single = stacked_layer_values(requests, camera, grid.xs, grid.ys, zs, metric=metric, b=b,
                                  weights=weights).ravel()  # layers ascending, virtual last
    layer = grid.xs.size * grid.ys.size
    feasible = single.size - layer
    kappa = np.repeat(np.full(zs.size, 1.0 / (1.0 - grid.epsilon)), layer)
    kappa[feasible:] = (grid.virtual / max(z_max - grid.dz, z_min)) ** beta

    def frames_at(index: np.ndarray) -> np.ndarray:
        level, rest = np.divmod(index, layer)
        i, j = np.divmod(rest, grid.ys.size)
        return np.column_stack([grid.xs[i], grid.ys[j], zs[level]])

    def gains(index: np.ndarray, served: np.ndarray, scale: np.ndarray) -> np.ndarray:
        return _gains(requests, frames_at(index), served, scale[index], weights, metric, b,
                      camera.aspect)

    reweigh = metric != "iou"  # IoU has no FBS; its bounds stay the single-frame values
    if reweigh:  # s_i ≤ cap[l, i] on layer l: min(1, A(c)/A(r_i)) · min((z_i/z)^b, 1) (· u_i)
        _, z_eff, b_eff = resolution_form(requests, metric, b, None, camera.aspect)
        area = camera.aspect[0] * camera.aspect[1] * zs[:, None] ** 2
        cap = np.minimum(area / requests.area, 1.0) * discount(z_eff, zs[:, None], b_eff)
        cap = cap * requests.u if metric == "crr" else cap

    def residual_bound(served: np.ndarray, layers: slice) -> np.ndarray:
        """≥ Σ_i w_i (s_i(c) − served_i)₊ for the frames of those layers, in one FBS pass:
        s_i ≤ cap_i makes (s_i − a_i)₊ ≤ s_i·(1 − a_i/cap_i)₊."""
        part = cap[layers]
        kept = 1.0 - np.divide(served, part, out=np.ones_like(part), where=part > 0)
        return grid_levels(requests, camera, grid.xs, grid.ys, zs[layers], metric=metric,
                           b=b, weights=weights, level_weights=np.clip(kept, 0.0, 1.0)).ravel()

    unit = np.ones(single.size)
    served = np.zeros(len(requests))  # max_{c ∈ S} s_i
    bound = single[:feasible].copy()  # ≥ the marginal gain of each feasible frame
    chosen: list[int] = []
    evaluations = single.size
    for k in range(p):
        if k and reweigh:
            bound = np.minimum(bound, residual_bound(served, slice(0, -1)))
            evaluations += feasible
        fresh = np.zeros(feasible, bool)  # bound[c] is c's exact gain at the current S
        size = _BATCH
        while True:
            interrupt.check()
            stale = np.where(fresh, -np.inf, bound)
            if fresh.any():
                best = int(np.argmax(np.where(fresh, bound, -np.inf)))
                if bound[best] >= stale.max():
                    break
            batch = _top(stale, size)
            bound[batch] = gains(batch, served, unit)
            fresh[batch] = True
            evaluations += batch.size
            size *= 2  # few rounds of argpartition when many bounds are loose
        chosen.append(best)
        served = np.maximum(served, satisfaction(requests, frames_at(np.array([best])), metric,
                                                 b, camera.aspect)[0])
    value = float(served @ weights)
    # the certificate: G's marginal gains at S_p, bounded by FBS and exact for the largest
    served_g = served * kappa[0]  # G's service by S_p (κ is uniform on the feasible layers)
    scaled = kappa * single
    g_bound = scaled.copy()
    if reweigh:
        g_bound[:feasible] = np.minimum(g_bound[:feasible],
                                        kappa[0] * residual_bound(served, slice(0, -1)))
        g_bound[feasible:] = np.minimum(g_bound[feasible:], kappa[-1] * residual_bound(
            served_g / kappa[-1], slice(-1, None)))
        evaluations += single.size
    fresh = np.zeros(single.size, bool)
    for _ in range(_BOUND_BATCHES):
        interrupt.check()
        if fresh[_top(g_bound, p)].all():
            break
        batch = _top(np.where(fresh, -np.inf, g_bound), max(_BATCH, p))
        g_bound[batch] = gains(batch, served_g, kappa)
        fresh[batch] = True
        evaluations += batch.size
    upper = min(float(served_g @ weights + g_bound[_top(g_bound, p)].sum()),
                float(scaled[_top(scaled, p)].sum()))
    # U ≥ G(S_p) = F(S_p)/(1 − ε_L) holds exactly, so ε_L is a floor that rounding cannot break
    # (nothing to gain: exact; a value above an underflowed bound, e.g. a subnormal weight: ε_L)
    if value <= 0 and upper <= 0:
        guarantee = 0.0
    elif upper <= value:
        guarantee = grid.epsilon
    else:
        guarantee = min(1.0, max(grid.epsilon, 1.0 - value / upper))
    frames = tuple(camera.clip(f) for f in frames_at(np.array(chosen)))
    return MultiSolution(frames, value, guarantee, "frames", evaluations)


#: the p-frame methods by name (`select_frames`)
P_METHODS = {"exact": multi_exact, "greedy": multi_greedy, "lattice": multi_lattice}


@dataclass
class MultiResult:
    """p frames and what they give each user (the p-frame `camplan.frames.api.FrameResult`).

    frames: p reachable (x, y, z); value: F at them; satisfaction: (n,) unweighted
    max_c s_i(r_i, c); guarantee: value ≥ (1 − guarantee)·optimum, the optimum over all
    reachable frames (relative_to "frames") or over the method's candidates ("candidates");
    seconds: wall time of the method; evaluations: its work count.
    """

    frames: tuple[Frame, ...]
    value: float
    satisfaction: np.ndarray
    method: str
    guarantee: float
    relative_to: str
    seconds: float
    evaluations: int


def select_frames(requests: Requests, camera: Camera, p: int, metric: str = "giom",
                  method: str = "auto", epsilon: float | None = None, b: float = 1.0,
                  weights: np.ndarray | None = None) -> MultiResult:
    """The p frames that maximise F over the camera's reachable frames.

    method: "exact" (n ≤ MAX_EXACT_N), "greedy", "lattice" (zoom range only) or "auto" (exact
    up to MAX_EXACT_N requests where the single-frame solver is exact — zoom levels, or a zoom
    range with an integer b or inf and not IoU, `api.exact_method` — else lattice for a range,
    greedy for levels);
    epsilon: the candidate lattice's ε (default 0.1), ignored by "exact".
    """
    from camplan.frames.api import exact_method

    b = check_metric(metric, b)
    if method == "auto":  # the enumeration is exact where its single-frame solver is
        exact = exact_method(camera, metric, b) is not None
        method = ("exact" if exact and len(requests) <= MAX_EXACT_N
                  else "greedy" if camera.discrete else "lattice")
    if method not in P_METHODS:
        raise StudyError(f"unknown method {method!r}; choose auto or one of "
                         f"{', '.join(sorted(P_METHODS))}", field="method")
    options = {} if method == "exact" else {"epsilon": 0.1 if epsilon is None else epsilon}
    start = time.perf_counter()
    solution = P_METHODS[method](requests, camera, p, metric=metric, b=b, weights=weights,
                                 **options)
    seconds = time.perf_counter() - start
    per_request = satisfaction(requests, np.array(solution.frames), metric, b,
                               camera.aspect).max(axis=0)
    return MultiResult(solution.frames, float(solution.value), per_request, method,
                       float(solution.guarantee), solution.relative_to, seconds,
                       int(solution.evaluations))
