"""Fused numba kernel of the cheap visibility tests over one candidate × position tile.

One pass per (candidate, target position): depth of field and field of view on the centre;
then, only if it passes, the orientation stage of every target sample at that position:
angle of view, mutual occlusion and the pixel threshold ‖l'‖ > T. Nothing of the size of the
tile's pairs is allocated beyond the output buffers.

The definitions of the conditions live in :mod:`.conditions`; this kernel evaluates them
in cheaper but algebraically equal forms, a few ulp from the reference's values, and decides
a test only when its value clears the threshold by a margin far above that (:data:`MARGIN`,
or a relative 10⁻⁶ for the clear-cut position test). Clear-cut positions are decided
without a square root or a division (:func:`_position_quick`). Where a position's samples
sit at its centre, the angle of view and ‖l'‖ > T of all its orientations come from closed
forms in each sample's (cos θ, sin θ) — a first-order form for the angle of view, a ratio of
quadratic forms for the length — evaluated in one vectorised loop with no division or square
root per sample (:func:`_orientation_states`); the survivors are then written without a
branch per sample. (Angular intervals found by atan2/acos per position, then emitted as index
ranges, cost more here than the 16 evaluations they replace.) Samples within the margin of a
threshold, samples off their centre and mutual occlusion go through the per-sample test
(:func:`_length_state`, a reciprocal instead of two divisions); pairs it cannot decide are
returned as *undecided* and judged by :mod:`.conditions` itself, so the matrix is identical
to the vectorised reference bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Relative margin (dimensionless) below which a kernel comparison is left to the reference.
MARGIN = 1e-9
#: Consecutive target positions sharing one bounding box for the depth-of-field cull.
BOX = 32

_FAIL, _PASS, _UNSURE, _EXACT = 0, 1, 2, 3


@njit(inline="always", error_model="numpy")
def _at_least(value, limit, scale):
    """Tri-state ``value >= limit`` with a margin of MARGIN × scale."""
    gap = value - limit
    if gap > MARGIN * scale:
        return _PASS
    if gap < -MARGIN * scale:
        return _FAIL
    return _UNSURE


@njit(inline="always", error_model="numpy")
def _both(a, b):
    if a == _FAIL or b == _FAIL:
        return _FAIL
    if a == _UNSURE or b == _UNSURE:
        return _UNSURE
    return _PASS


@njit(inline="always", error_model="numpy")
def _mod(a, b):
    """numpy's floating ``np.mod`` (the sign of the divisor)."""
    r = np.fmod(a, b)
    if r != 0.0:
        if (b < 0.0) != (r < 0.0):
            r += b
    else:
        r = math.copysign(0.0, b)
    return r


@njit(inline="always", error_model="numpy")
def _project(ox, oy, oz, f, r, u, fx, fy):
    """Image x, y (px) and depth (m) of offset o = X − C; one reciprocal instead of two
    divisions (a few ulp from the reference's values, far inside MARGIN)."""
    depth = ox * f[0] + oy * f[1] + oz * f[2]
    inverse = 1.0 / depth
    x = fx * (ox * r[0] + oy * r[1] + oz * r[2]) * inverse
    y = fy * (ox * u[0] + oy * u[1] + oz * u[2]) * inverse
    return x, y, depth


@njit(inline="always", error_model="numpy")
def _position_state(cx, cy, cz, px, py, pz, f, r, u, fx, fy, half_w, half_h, d_min, d_max):
    """Depth of field and field of view of centre P from camera C (tri-state)."""
    ox, oy, oz = px - cx, py - cy, pz - cz
    distance = math.sqrt(ox * ox + oy * oy + oz * oz)
    if distance < 1e-12:
        return _UNSURE
    state = _both(_at_least(distance, d_min, distance), _at_least(d_max, distance, distance))
    if state == _FAIL:
        return _FAIL
    x, y, depth = _project(ox, oy, oz, f, r, u, fx, fy)
    state = _both(state, _at_least(depth, 0.0, distance))
    if state == _FAIL or depth <= 0.0:
        return _FAIL if state == _FAIL else _UNSURE
    spread_x = abs(x) + fx * distance / depth
    spread_y = abs(y) + fy * distance / depth
    state = _both(state, _at_least(half_w, abs(x), spread_x))
    return _both(state, _at_least(half_h, abs(y), spread_y))


@njit(inline="always", error_model="numpy")
def _position_quick(ox, oy, oz, f, r, u, fx, fy, half_w, half_h, d_min, d_max):
    """Depth of field and field of view of the offset o = P − C, decided only where clear by
    a relative 10⁻⁶ (_UNSURE: ask :func:`_position_state`), with no square root or division:
    |o|² against d_min², d_max², and fx·|o·r| against half_w·(o·f) (likewise up), only for
    points in front of or behind the camera by more than |o| / 100, so that the reference's
    rounding of x = fx·(o·r) / (o·f) is far inside the margin."""
    d2 = ox * ox + oy * oy + oz * oz
    if d2 > d_max * d_max * (1.0 + 1e-6) or d2 < d_min * d_min * (1.0 - 1e-6):
        return _FAIL
    depth = ox * f[0] + oy * f[1] + oz * f[2]
    if depth * depth < 1e-4 * d2:
        return _UNSURE
    if depth < 0.0:
        return _FAIL
    across = fx * abs(ox * r[0] + oy * r[1] + oz * r[2])
    along = fy * abs(ox * u[0] + oy * u[1] + oz * u[2])
    if across > half_w * depth * (1.0 + 1e-6) or along > half_h * depth * (1.0 + 1e-6):
        return _FAIL
    if (across < half_w * depth * (1.0 - 1e-6) and along < half_h * depth * (1.0 - 1e-6)
            and d_min * d_min * (1.0 + 1e-6) < d2 < d_max * d_max * (1.0 - 1e-6)):
        return _PASS
    return _UNSURE


@njit(inline="always", error_model="numpy")
def _length_state(base_f, base_r, base_u, theta_cos, theta_sin, half_width, f, r, u, fx, fy,
                  min_pixels, reach):
    """‖l'‖ > T for the target segment at S with pose (cos θ, sin θ) (tri-state).

    ``base_f``/``base_r``/``base_u`` are (S − C)·f, ·r, ·u, shared by every orientation at
    S; an end point S ± a (a = w·(sin θ, −cos θ, 0)) adds ± a·f etc., so each orientation
    costs six products and two reciprocals. ``reach`` bounds both end points' distance from
    C (|C − S| + w)."""
    ax, ay = half_width * theta_sin, half_width * -theta_cos
    a_f, a_r, a_u = ax * f[0] + ay * f[1], ax * r[0] + ay * r[1], ax * u[0] + ay * u[1]
    d1, d2 = base_f + a_f, base_f - a_f
    state = _both(_at_least(d1, 0.0, reach), _at_least(d2, 0.0, reach))
    if state != _PASS:
        return state
    inverse1, inverse2 = 1.0 / d1, 1.0 / d2
    dx = fx * ((base_r + a_r) * inverse1 - (base_r - a_r) * inverse2)
    dy = fy * ((base_u + a_u) * inverse1 - (base_u - a_u) * inverse2)
    length = math.sqrt(dx * dx + dy * dy)  # hypot's care for overflow is not needed here
    # the reference's test is strict (> T); equality lies inside the undecided band anyway
    return _at_least(length, min_pixels,
                     length + (fx + fy) * reach * (inverse1 + inverse2) + min_pixels)


@njit(inline="always", error_model="numpy")
def _beyond(cx, cy, cz, lo, hi, d_max):
    """Every point of the box [lo, hi] lies certainly farther than d_max from C."""
    dx = max(lo[0] - cx, 0.0, cx - hi[0])
    dy = max(lo[1] - cy, 0.0, cy - hi[1])
    dz = max(lo[2] - cz, 0.0, cz - hi[2])
    return math.sqrt(dx * dx + dy * dy + dz * dz) > d_max * (1.0 + 4.0 * MARGIN)


@njit(inline="always", error_model="numpy")
def _plane_min(n0, n1, n2, ox, oy, oz, hx, hy, hz):
    """Smallest n · o over the box of centre offset o and half extents h."""
    return n0 * ox + n1 * oy + n2 * oz - (abs(n0) * hx + abs(n1) * hy + abs(n2) * hz)


@njit(inline="always", error_model="numpy")
def _outside_view(cx, cy, cz, lo, hi, f, r, u, fx, fy, half_w, half_h):
    """Every point of the box [lo, hi] certainly fails the field of view from camera C (by
    far more than the kernel's undecided band): all behind the image plane, or all in front
    of it and beyond one edge of the image.

    With depth d = o·f > 0 and a = o·r, x = fx·a / d exceeds half_w exactly where
    g = (fx·r − half_w·f)·o > 0, and x − half_w = g / d; the position test fails beyond its
    band when g / d > MARGIN·(|x| + fx·|o| / d), which g > 2·MARGIN·fx·|o| guarantees.
    The tests below ask twice that, with |o| bounded by R over the box (likewise for the
    left, top and bottom edges, and −MARGIN·|o| for the depth)."""
    hx, hy, hz = (hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, (hi[2] - lo[2]) / 2
    ox, oy, oz = (lo[0] + hi[0]) / 2 - cx, (lo[1] + hi[1]) / 2 - cy, (lo[2] + hi[2]) / 2 - cz
    reach = math.sqrt(ox * ox + oy * oy + oz * oz) + math.sqrt(hx * hx + hy * hy + hz * hz)
    if reach < 1e-6:
        return False  # positions at the camera itself are left to the per-position test
    band = 4.0 * MARGIN * reach
    if -_plane_min(-f[0], -f[1], -f[2], ox, oy, oz, hx, hy, hz) < -band:
        return True  # the whole box behind the camera
    if _plane_min(f[0], f[1], f[2], ox, oy, oz, hx, hy, hz) <= band:
        return False  # some point near or behind the image plane: decided per position
    for sign in (1.0, -1.0):
        if _plane_min(sign * fx * r[0] - half_w * f[0], sign * fx * r[1] - half_w * f[1],
                      sign * fx * r[2] - half_w * f[2], ox, oy, oz, hx, hy, hz) > band * fx:
            return True
        if _plane_min(sign * fy * u[0] - half_h * f[0], sign * fy * u[1] - half_h * f[1],
                      sign * fy * u[2] - half_h * f[2], ox, oy, oz, hx, hy, hz) > band * fy:
            return True
    return False


def position_boxes(centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (⌈P / BOX⌉, 3): bounding boxes of consecutive runs of BOX centres."""
    if not len(centres):
        return np.zeros((0, 3)), np.zeros((0, 3))
    starts = np.arange(0, len(centres), BOX)
    return (np.minimum.reduceat(centres, starts, axis=0),
            np.maximum.reduceat(centres, starts, axis=0))


@njit(inline="always", error_model="numpy")
def _same(a, b):
    """a and b equal, zeros of the same sign."""
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


@njit(error_model="numpy")
def _samples_at_centre(sample_position, j0, k, centre):
    """1 if the k samples from j0 all sit at ``centre`` (bit for bit), else 0."""
    for j in range(j0, j0 + k):
        if not (_same(sample_position[j, 0], centre[0]) and _same(sample_position[j, 1],
                                                                  centre[1])
                and _same(sample_position[j, 2], centre[2])):
            return 0
    return 1


@njit(inline="always", error_model="numpy")
def _orientation_states(j0, k, tx, ty, tz, f, r, u, fx, fy, cos_limit, half_width,
                        min_pixels, theta_cos, theta_sin, states):
    """Angle of view and ‖l'‖ > T of the k samples j0 … j0 + k − 1 of one position, all at
    its centre S (t = C − S, m), from closed forms in each sample's (cos θ, sin θ).

    Writes ``states[i]``: _PASS or _FAIL where both tests are decided by a margin, _EXACT
    where the per-sample test must decide; returns ``(passing, exact)`` counts.

    The angle of view is the per-sample expression itself (cos θ·t_x + sin θ·t_y against
    cos_limit·|t|, same margin). For the length, with a = w·(sin θ, −cos θ, 0) and
    b = S − C in camera axes, the end points' image difference is
    2·(fx·(a_r·b_f − b_r·a_f), fy·(a_u·b_f − b_u·a_f)) / (b_f² − a_f²), each component of the
    numerator linear in (cos θ, sin θ): ‖l'‖ > T ⇔ 4·(fx²N_x² + fy²N_y²) > T²·(b_f² − a_f²)²,
    no division nor square root per sample. Used only when both end points lie in front of
    the camera by more than |t| / 64 (else every sample is _EXACT), so that a margin of
    MARGIN × the terms' magnitude is far above both this form's and the reference's rounding.
    """
    distance = math.sqrt(tx * tx + ty * ty + tz * tz)
    base_f = -(tx * f[0] + ty * f[1] + tz * f[2])
    base_r = -(tx * r[0] + ty * r[1] + tz * r[2])
    base_u = -(tx * u[0] + ty * u[1] + tz * u[2])
    w = half_width
    if not base_f - w * (abs(f[0]) + abs(f[1])) > distance / 64:
        states[:k] = _EXACT
        return 0, k
    limit, band = cos_limit * distance, MARGIN * distance
    px, qx = w * (r[0] * base_f - base_r * f[0]), w * (r[1] * base_f - base_r * f[1])
    py, qy = w * (u[0] * base_f - base_u * f[0]), w * (u[1] * base_f - base_u * f[1])
    af0, af1 = w * f[0], w * f[1]
    gx, gy = 4.0 * fx * fx, 4.0 * fy * fy
    bf2, t2 = base_f * base_f, min_pixels * min_pixels
    reach = distance + w
    length_band = MARGIN * ((gx + gy) * 16.0 * w * w * reach * reach + t2 * (reach * reach) ** 2)
    n_pass, n_exact = 0, 0
    # unsigned indices: no negative-index wrap per load, so LLVM vectorizes the loop
    first = np.uint64(j0)
    for i in range(np.uint64(k)):
        c, s = theta_cos[first + i], theta_sin[first + i]
        gap = (c * tx + s * ty) - limit
        nx, ny, af = s * px - c * qx, s * py - c * qy, s * af0 - c * af1
        depths = bf2 - af * af
        q = gx * nx * nx + gy * ny * ny - t2 * depths * depths
        ok = (gap > band) & (q > length_band)
        no = (gap < -band) | (q < -length_band)
        n_pass += ok
        n_exact += not (ok or no)
        states[i] = _PASS if ok else (_FAIL if no else _EXACT)
    return n_pass, n_exact


@njit(nogil=True, cache=True, error_model="numpy")
def cheap_tests_tile(cam_lo, cam_hi, pos_lo, pos_hi, cam_position, forward, right, up, fx, fy,
                     half_w, half_h, d_min, d_max, centres, offsets, sample_position, theta_cos,
                     theta_sin, view_start, beta_start, cos_limit, occluder_width, mutual,
                     half_width, min_pixels, box_lo, box_hi, seg_cam, seg_pos, sample,
                     sample_seg, unsure_cam, unsure_sample):
    """The cheap tests for candidates [cam_lo, cam_hi) × positions [pos_lo, pos_hi).

    Writes survivors into the preallocated outputs and returns their counts and where it
    stopped, ``(segments, survivors, unsure, next_candidate)``: ``seg_cam``/``seg_pos`` one
    (candidate, position) per segment to cast; ``sample``/``sample_seg`` each surviving target
    sample and its segment; ``unsure_cam``/``unsure_sample`` pairs for the reference to judge.
    ``view_start`` is θ − Θ/2 per sample, ``cos_limit`` cos(Θ/2) − 1e-12, ``beta_start`` NaN
    for no occluder; ``box_lo``/``box_hi`` from :func:`position_boxes` skip runs of positions
    all beyond d_max or all outside the field of view. The outputs may be of any size: when
    one has no room for every sample of the next position (and the segments buffer for one
    more segment), the kernel returns the counts of the candidates before the current one and
    ``next_candidate`` < ``cam_hi``, to be called again from there (``next_candidate ==
    cam_lo``: the buffers must grow).
    """
    two_pi = 2.0 * np.pi
    longest = 0
    for p in range(pos_lo, pos_hi):
        longest = max(longest, offsets[p + 1] - offsets[p])
    states = np.empty(longest, np.int8)  # per sample of one position: _PASS, _FAIL, _EXACT
    at_centre = np.full(pos_hi - pos_lo, -1, np.int8)  # all samples at the centre (-1: unknown)
    n_seg = 0
    n_sample = 0
    n_unsure = 0
    for c in range(cam_lo, cam_hi):
        seg0, sample0, unsure0 = n_seg, n_sample, n_unsure  # to roll back to on overflow
        cx, cy, cz = cam_position[c, 0], cam_position[c, 1], cam_position[c, 2]
        f, r, u = forward[c], right[c], up[c]
        far_until = -1
        for p in range(pos_lo, pos_hi):
            if p < far_until:
                continue
            if p % BOX == 0 or p == pos_lo:
                box = p // BOX
                if (math.isfinite(d_max[c]) and _beyond(cx, cy, cz, box_lo[box], box_hi[box],
                                                        d_max[c])) or _outside_view(
                        cx, cy, cz, box_lo[box], box_hi[box], f, r, u, fx[c], fy[c],
                        half_w[c], half_h[c]):
                    far_until = (box + 1) * BOX
                    continue
            state = _position_quick(centres[p, 0] - cx, centres[p, 1] - cy, centres[p, 2] - cz,
                                    f, r, u, fx[c], fy[c], half_w[c], half_h[c], d_min[c],
                                    d_max[c])
            if state == _UNSURE:
                state = _position_state(cx, cy, cz, centres[p, 0], centres[p, 1],
                                        centres[p, 2], f, r, u, fx[c], fy[c], half_w[c],
                                        half_h[c], d_min[c], d_max[c])
            if state == _FAIL:
                continue
            if state == _UNSURE:
                if n_unsure + offsets[p + 1] - offsets[p] > unsure_cam.size:
                    return seg0, sample0, unsure0, c
                for j in range(offsets[p], offsets[p + 1]):
                    unsure_cam[n_unsure] = c
                    unsure_sample[n_unsure] = j
                    n_unsure += 1
                continue
            j0, k = offsets[p], offsets[p + 1] - offsets[p]
            if n_sample + k > sample.size or n_unsure + k > unsure_cam.size or (
                    n_seg == seg_cam.size):
                return seg0, sample0, unsure0, c
            slot = p - pos_lo
            if at_centre[slot] < 0:
                at_centre[slot] = _samples_at_centre(sample_position, j0, k, centres[p])
            n_pass, n_exact = 0, k
            if at_centre[slot]:
                sx, sy, sz = centres[p, 0], centres[p, 1], centres[p, 2]
                n_pass, n_exact = _orientation_states(
                    j0, k, cx - sx, cy - sy, cz - sz, f, r, u, fx[c], fy[c], cos_limit,
                    half_width, min_pixels, theta_cos, theta_sin, states)
            else:
                states[:k] = _EXACT
            if n_exact == 0 and not mutual:  # every sample decided: no branch per sample
                if n_pass:
                    seg_cam[n_seg] = c
                    seg_pos[n_seg] = p
                    # unsigned throughout (int64 + uint64 would be float64 in numba), so
                    # no negative-index wrap per store
                    at, first = np.uint64(n_sample), np.uint64(j0)
                    for i in range(np.uint64(n_pass)):
                        sample_seg[at + i] = n_seg
                    for i in range(np.uint64(k)):
                        sample[at] = first + i
                        at += np.uint64(states[i] == _PASS)
                    n_sample += n_pass
                    n_seg += 1
                continue
            opened = False
            last_x, last_y, last_z = np.nan, np.nan, np.nan
            last_cos, last_sin, last_length = np.nan, np.nan, _FAIL
            distance, sight = 0.0, 0.0
            base_f, base_r, base_u = 0.0, 0.0, 0.0
            for i in range(k):
                decided = states[i]
                if decided == _FAIL:
                    continue
                j = j0 + i
                sx, sy, sz = sample_position[j, 0], sample_position[j, 1], sample_position[j, 2]
                tx, ty, tz = cx - sx, cy - sy, cz - sz
                if sx != last_x or sy != last_y or sz != last_z:
                    distance = math.sqrt(tx * tx + ty * ty + tz * tz)
                    base_f = -(tx * f[0] + ty * f[1] + tz * f[2])
                    base_r = -(tx * r[0] + ty * r[1] + tz * r[2])
                    base_u = -(tx * u[0] + ty * u[1] + tz * u[2])
                    if mutual:
                        sight = math.atan2(ty, tx)
                    last_x, last_y, last_z = sx, sy, sz
                    last_cos = np.nan
                state = _PASS
                if decided == _EXACT:
                    # |α| ≤ Θ/2 as cos α · |t| ≥ cos_limit · |t| (no division per sample)
                    state = _at_least(theta_cos[j] * tx + theta_sin[j] * ty,
                                      cos_limit * distance, distance)
                    if state == _FAIL:
                        continue
                if mutual and not math.isnan(beta_start[j]):
                    relative = _mod(sight - view_start[j], two_pi)
                    into = _mod(relative - beta_start[j], two_pi)
                    state = _both(state, _at_least(into, occluder_width, two_pi))
                    if into < MARGIN * two_pi or into > two_pi * (1 - MARGIN):
                        state = _both(state, _UNSURE)
                    if state == _FAIL:
                        continue
                if decided == _EXACT:
                    if theta_cos[j] != last_cos or theta_sin[j] != last_sin:
                        last_length = _length_state(base_f, base_r, base_u, theta_cos[j],
                                                    theta_sin[j], half_width, f, r, u, fx[c],
                                                    fy[c], min_pixels, distance + half_width)
                        last_cos, last_sin = theta_cos[j], theta_sin[j]
                    state = _both(state, last_length)
                if state == _FAIL:
                    continue
                if state == _UNSURE:
                    unsure_cam[n_unsure] = c
                    unsure_sample[n_unsure] = j
                    n_unsure += 1
                    continue
                if not opened:
                    seg_cam[n_seg] = c
                    seg_pos[n_seg] = p
                    n_seg += 1
                    opened = True
                sample[n_sample] = j
                sample_seg[n_sample] = n_seg - 1
                n_sample += 1
    return n_seg, n_sample, n_unsure, cam_hi


@njit(nogil=True, cache=True, error_model="numpy")
def candidate_work(cam_position, d_max, group_lo, group_hi, group_samples, group_span,
                   span_overhead):
    """(N, S) estimated cheap-test work of each candidate over each of S position spans: the
    target samples of the position groups not certainly beyond d_max (``group_lo``/
    ``group_hi`` (G, 3) bounding boxes, ``group_samples`` (G,), ``group_span`` (G,) the span
    each lies in) plus ``span_overhead`` (S,), the box tests every candidate pays."""
    n_spans = span_overhead.size
    work = np.empty((cam_position.shape[0], n_spans))
    for c in range(cam_position.shape[0]):
        cx, cy, cz = cam_position[c, 0], cam_position[c, 1], cam_position[c, 2]
        for s in range(n_spans):
            work[c, s] = span_overhead[s]
        finite = math.isfinite(d_max[c])
        for g in range(group_samples.size):
            if not finite or not _beyond(cx, cy, cz, group_lo[g], group_hi[g], d_max[c]):
                work[c, group_span[g]] += group_samples[g]
    return work


@njit(nogil=True, cache=True)
def visible_pairs(sample, sample_seg, seg_cam, blocked, rows, cols):
    """Write (target sample, candidate) of every survivor whose segment is not ``blocked``
    into ``rows``/``cols`` (each of at least ``sample.size`` entries: every survivor is
    written, and the cursor advances past the visible ones only, so no branch per entry);
    return how many."""
    n = np.uint64(0)  # unsigned: no negative-index wrap per store
    for e in range(sample.size):
        segment = sample_seg[e]
        rows[n] = sample[e]
        cols[n] = seg_cam[segment]
        n += np.uint64(not blocked[segment])
    return np.int64(n)


@njit(nogil=True, cache=True)
def merge_runs(rows, cols, split, end, out_rows, out_cols):
    """Merge the runs [0, split) and [split, end) of (rows, cols), each sorted by (col, row)
    and sharing no pair, into ``out_rows``/``out_cols`` sorted the same way."""
    a, b = 0, split
    for k in range(end):
        if b == end or (a < split and (cols[a] < cols[b] or (cols[a] == cols[b]
                                                             and rows[a] < rows[b]))):
            out_rows[k], out_cols[k] = rows[a], cols[a]
            a += 1
        else:
            out_rows[k], out_cols[k] = rows[b], cols[b]
            b += 1
