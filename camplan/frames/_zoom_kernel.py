"""The compiled sweep behind `camplan.frames.zoom`: one 1-D problem in z per anchored family.

A family fixes how the frame is held while z grows (see `zoom`): on the x axis its left edge
on a request's left edge (``X0 = e``, ``X1 = e + a·z``), its right edge on a request's right
edge (``X0 = e − a·z``, ``X1 = e``) or its centre on a pan bound (``X = p ∓ a·z/2``); likewise
on y. So both frame edges are affine in z, every overlap length is piecewise linear in z and
on each segment between critical z values the total is (000 Lemma 8, eq. 4.6)

    s(z) = z^(−b) (g0 + g1 z + g2 z²) + g3 + g4 z + g5 z².

``mode`` 0 (BVC) recomputes g from all requests on every segment; 1 (VC-IC) sorts the
critical z values and updates g by the one request an event belongs to; 2 (VC-IC-DS) also
skips the per-family sort: along a family the crossings of a moving frame edge with the
requests' edges come in the order of the edges themselves, so they are read off edge lists
sorted once and merged in O(n).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Pieces a surviving family's z range is cut into for bounding (pruning only; exact anyway).
_PIECES = 8


@njit(cache=True, nogil=True)
def _value(g, b, b_inf, z):
    v = g[3] + z * (g[4] + z * g[5])
    if not b_inf:
        v += z ** (-b) * (g[0] + z * (g[1] + z * g[2]))
    return v


@njit(cache=True, nogil=True)
def _segment_bound(g, b, b_inf, zl, zr):
    """Upper bound of s on [zl, zr]: each term g_j z^e_j is monotone, take its larger end."""
    total = g[3] + max(g[4] * zl, g[4] * zr) + max(g[5] * zl * zl, g[5] * zr * zr)
    if not b_inf:
        for j in range(3):
            total += max(g[j] * zl ** (j - b), g[j] * zr ** (j - b))
    return total


@njit(cache=True, nogil=True)
def _stationary(g, b, b_inf, zl, zr, out):
    """Real roots in (zl, zr) of z^(b+1)·s'(z) (a polynomial for integer b); count in out."""
    if b_inf:
        degree = 1
        c = np.zeros(2)
        c[0], c[1] = g[4], 2.0 * g[5]
    else:
        ib = int(b)
        degree = ib + 2
        c = np.zeros(degree + 1)
        c[0] += -b * g[0]
        c[1] += (1.0 - b) * g[1]
        c[2] += (2.0 - b) * g[2]
        c[ib + 1] += g[4]
        c[ib + 2] += 2.0 * g[5]
    return _real_roots(c, degree, zl, zr, out)


@njit(cache=True, nogil=True)
def _horner(c, level, z):
    """The level-th derivative of Σ_j c[j] z^j at z."""
    v = 0.0
    for j in range(c.size - 1, level - 1, -1):
        factor = 1.0
        for t in range(j - level + 1, j + 1):
            factor *= t
        v = v * z + c[j] * factor
    return v


@njit(cache=True, nogil=True)
def _real_roots(c, degree, zl, zr, out):
    """All real roots in (zl, zr) of Σ_j c[j] z^j, by bisection on monotone pieces.

    The (level + 1)-th derivative's roots cut [zl, zr] into pieces on which the level-th is
    monotone, so each sign change brackets exactly one root; from the linear derivative down
    to the polynomial itself. Returns the count written to ``out``.
    """
    points = np.empty(degree + 2)
    points[0], points[1] = zl, zr
    count = 2
    found = np.empty(degree + 2)
    for level in range(degree - 1, -1, -1):
        roots = 0
        for piece in range(count - 1):
            a, b = points[piece], points[piece + 1]
            fa, fb = _horner(c, level, a), _horner(c, level, b)
            if fa == 0.0 or fb == 0.0 or (fa < 0.0) == (fb < 0.0):
                continue
            for _ in range(200):
                m = 0.5 * (a + b)
                if m <= a or m >= b:
                    break
                fm = _horner(c, level, m)
                if (fm < 0.0) == (fa < 0.0):
                    a, fa = m, fm
                else:
                    b = m
            found[roots] = 0.5 * (a + b)
            roots += 1
        points[0] = zl
        for r in range(roots):
            points[1 + r] = found[r]
        points[1 + roots] = zr
        count = roots + 2
    for r in range(count - 2):
        out[r] = points[1 + r]
    return count - 2


@njit(cache=True, nogil=True)
def _crossings(e, s0, s1, r0, r1, out):
    """Where one axis's frame edges cross each request's edges, per request: out (n, 4).

    The frame's edges are X0 = e + s0·z (s0 ≤ 0) and X1 = e + s1·z (s1 ≥ 0); row i holds
    the z from which X1 > r0, X1 ≥ r1, X0 < r1 and X0 ≤ r0, each (edge − e)/s — the very
    numbers the events are — or −inf / +inf (always / never) for an edge that does not move.
    Deciding a request's piece by these numbers, not by comparing positions (which rounding
    can put on the other side of an event), changes it exactly at its own events, which the
    incremental sweeps rely on.
    """
    for i in range(r0.size):
        if s1 > 0.0:
            out[i, 0], out[i, 1] = (r0[i] - e) / s1, (r1[i] - e) / s1
        else:
            out[i, 0] = -np.inf if e > r0[i] else np.inf
            out[i, 1] = -np.inf if e >= r1[i] else np.inf
        if s0 < 0.0:
            out[i, 2], out[i, 3] = (r1[i] - e) / s0, (r0[i] - e) / s0
        else:
            out[i, 2] = -np.inf if e < r1[i] else np.inf
            out[i, 3] = -np.inf if e <= r0[i] else np.inf


@njit(cache=True, nogil=True)
def _piece(e, s0, s1, r0, r1, cross, zm):
    """Overlap length on one axis as p + q·z on the segment containing zm; ``cross`` is the
    request's row of `_crossings` (a crossing at z ≤ zm counts as passed: the length is
    continuous there)."""
    if zm < cross[0] or zm < cross[2]:
        return 0.0, 0.0
    hc, hs = (r1, 0.0) if cross[1] <= zm else (e, s1)
    lc, ls = (r0, 0.0) if cross[3] <= zm else (e, s0)
    return hc - lc, hs - ls


@njit(cache=True, nogil=True)
def _merge(za, oa, zb, ob):
    z = np.empty(za.size + zb.size)
    o = np.empty(za.size + zb.size, dtype=np.int64)
    i = j = t = 0
    while i < za.size or j < zb.size:
        if j >= zb.size or (i < za.size and za[i] <= zb[j]):
            z[t], o[t] = za[i], oa[i]
            i += 1
        else:
            z[t], o[t] = zb[j], ob[j]
            j += 1
        t += 1
    return z, o


@njit(cache=True, nogil=True)
def _stream(edges, owner, e, slope, zlo, zhi):
    """Crossings z = (edge − e)/slope in (zlo, zhi), ascending, read off sorted edges.

    The search runs in edge space, where rounding can put an edge on the other side of
    zlo or zhi than its z; so it is widened and trimmed by z itself (z is monotone in the
    edge), giving exactly the `_crossings` values in (zlo, zhi).
    """
    near, far = e + slope * zlo, e + slope * zhi
    pad = 1e-9 * (abs(e) + abs(slope) * zhi)
    lo = np.searchsorted(edges, min(near, far) - pad, side="left")
    hi = np.searchsorted(edges, max(near, far) + pad, side="right")
    if slope > 0:  # z ascends with the edge: trim z ≤ zlo off the front, z ≥ zhi off the back
        while lo < hi and (edges[lo] - e) / slope <= zlo:
            lo += 1
        while hi > lo and (edges[hi - 1] - e) / slope >= zhi:
            hi -= 1
        idx = np.arange(lo, hi)
    else:
        while lo < hi and (edges[lo] - e) / slope >= zhi:
            lo += 1
        while hi > lo and (edges[hi - 1] - e) / slope <= zlo:
            hi -= 1
        idx = np.arange(hi - 1, lo - 1, -1)
    return (edges[idx] - e) / slope, owner[idx]


@njit(cache=True, nogil=True)
def _push(z, o, t, value, owner, zlo, zhi):
    if zlo < value < zhi:
        z[t], o[t] = value, owner
        t += 1
    return t


@njit(cache=True, nogil=True)
def _events(mode, ex, sx0, sx1, ey, sy0, sy1, rx0, rx1, ry0, ry1, ze, zlo, zhi,
            xe, xo, ye, yo, zs, zo):
    """Sorted critical z values in (zlo, zhi) of one family and the request of each: the z_i
    and every crossing (edge − e)/s, computed as `_crossings` computes it (bit for bit, which
    the sweeps rely on; reading them from its table was measured slower); mode 2 merges the
    same numbers from sorted edge lists."""
    if mode == 2:
        z, o = _stream(zs, zo, 0.0, 1.0, zlo, zhi)
        for e, s, edges, owner in ((ex, sx0, xe, xo), (ex, sx1, xe, xo),
                                   (ey, sy0, ye, yo), (ey, sy1, ye, yo)):
            if s != 0.0:
                za, oa = _stream(edges, owner, e, s, zlo, zhi)
                z, o = _merge(z, o, za, oa)
        return z, o
    n = ze.size
    z = np.empty(9 * n)
    o = np.empty(9 * n, dtype=np.int64)
    t = 0
    for i in range(n):
        t = _push(z, o, t, ze[i], i, zlo, zhi)
        for e, s0, r0, r1 in ((ex, sx0, rx0[i], rx1[i]), (ex, sx1, rx0[i], rx1[i]),
                              (ey, sy0, ry0[i], ry1[i]), (ey, sy1, ry0[i], ry1[i])):
            if s0 != 0.0:
                t = _push(z, o, t, (r0 - e) / s0, i, zlo, zhi)
                t = _push(z, o, t, (r1 - e) / s0, i, zlo, zhi)
    order = np.argsort(z[:t], kind="mergesort")
    return z[:t][order], o[:t][order]


@njit(cache=True, nogil=True)
def _domain(e, s0, s1, bounds, zlo, zhi):
    """The z's of [zlo, zhi] for which the family's centre e + (s0 + s1)/2·z is in bounds."""
    c = 0.5 * (s0 + s1)
    if c != 0.0:
        z1, z2 = (bounds[0] - e) / c, (bounds[1] - e) / c
        zlo, zhi = max(zlo, min(z1, z2)), min(zhi, max(z1, z2))
    return zlo, zhi


@njit(cache=True, nogil=True)
def _family_bound(ex, sx0, sx1, ey, sy0, sy1, rx0, rx1, ry0, ry1, k, ze, b, b_inf, zlo, zhi):
    """Upper bound of a family: its frames are nested and grow with z, and every discount
    falls with z, so Σ_i k_i · A(r_i ∩ frame(zhi)) · min((z_i / zlo)^b, 1) bounds s(z)."""
    total = 0.0
    x0, x1 = ex + sx0 * zhi, ex + sx1 * zhi
    y0, y1 = ey + sy0 * zhi, ey + sy1 * zhi
    for i in range(k.size):
        wx = min(x1, rx1[i]) - max(x0, rx0[i])
        wy = min(y1, ry1[i]) - max(y0, ry0[i])
        if wx > 0.0 and wy > 0.0:
            if zlo <= ze[i]:
                d = 1.0
            else:
                d = 0.0 if b_inf else (ze[i] / zlo) ** b
            total += k[i] * wx * wy * d
    return total


@njit(cache=True, nogil=True)
def _live_range(ex, sx0, sx1, ey, sy0, sy1, rx0, rx1, ry0, ry1, k, ze, b, b_inf, zlo, zhi,
                best):
    """The hull of the pieces of [zlo, zhi] (geometric, `_PIECES`) whose `_family_bound`
    beats ``best``; empty (zlo > zhi) when none does."""
    ratio = (zhi / zlo) ** (1.0 / _PIECES)
    first, last = zhi, zlo
    a = zlo
    for j in range(_PIECES):
        c = zhi if j == _PIECES - 1 else a * ratio
        if _family_bound(ex, sx0, sx1, ey, sy0, sy1, rx0, rx1, ry0, ry1, k, ze, b, b_inf,
                         a, c) > best:
            first, last = min(first, a), max(last, c)
        a = c
    return first, last


@njit(cache=True, nogil=True)
def family_bounds(prune, xa, xs0, xs1, ya, ys0, ys1, rx0, rx1, ry0, ry1, k, ze, b, b_inf,
                  pan, tilt, zmin, zmax):
    """Per family f = ax·len(ya) + ay: its feasible z range and upper bound, shape (F,) each.

    Empty ranges get bound −inf; without ``prune`` every other family gets +inf.
    """
    families = xa.size * ya.size
    lows, highs, bounds = np.empty(families), np.empty(families), np.empty(families)
    for f in range(families):
        ax, ay = f // ya.size, f % ya.size
        zlo, zhi = _domain(xa[ax], xs0[ax], xs1[ax], pan, zmin, zmax)
        zlo, zhi = _domain(ya[ay], ys0[ay], ys1[ay], tilt, zlo, zhi)
        lows[f], highs[f] = zlo, zhi
        if zlo > zhi:
            bounds[f] = -np.inf
        elif prune:
            bounds[f] = _family_bound(xa[ax], xs0[ax], xs1[ax], ya[ay], ys0[ay], ys1[ay],
                                      rx0, rx1, ry0, ry1, k, ze, b, b_inf, zlo, zhi)
        else:
            bounds[f] = np.inf
    return lows, highs, bounds


@njit(cache=True, nogil=True)
def sweep_families(mode, prune, order, lows, highs, bounds, xa, xs0, xs1, ya, ys0, ys1,
                   rx0, rx1, ry0, ry1, k, ze, b, b_inf, xe, xo, ye, yo, zs, zo, best):
    """Best (value, x, y, z, evaluations) over the families ``order`` (by decreasing bound).

    The visit stops once a family's bound cannot beat ``best``; with ``prune`` a visited
    family is swept only over the part of its z range whose piecewise bounds can
    (`_live_range`). Exact either way. x, y, z are NaN when nothing beat ``best``.
    """
    n = k.size
    zeb = ze ** b if not b_inf else np.zeros(n)
    part = np.zeros((n, 3))
    full = np.zeros(n, dtype=np.bool_)
    cross_x, cross_y = np.empty((n, 4)), np.empty((n, 4))
    g = np.zeros(6)
    roots = np.empty(3 if b_inf else int(b) + 3)
    best_x = best_y = best_z = np.nan
    evaluations = 0
    for f in order:
        if bounds[f] == -np.inf or bounds[f] <= best:
            break
        ax, ay = f // ya.size, f % ya.size
        ex, sx0, sx1 = xa[ax], xs0[ax], xs1[ax]
        ey, sy0, sy1 = ya[ay], ys0[ay], ys1[ay]
        cx, cy = 0.5 * (sx0 + sx1), 0.5 * (sy0 + sy1)
        zlo, zhi = lows[f], highs[f]
        if prune and zhi > zlo:
            zlo, zhi = _live_range(ex, sx0, sx1, ey, sy0, sy1, rx0, rx1, ry0, ry1, k, ze, b,
                                   b_inf, zlo, zhi, best)
            if zlo > zhi:
                continue
        _crossings(ex, sx0, sx1, rx0, rx1, cross_x)
        _crossings(ey, sy0, sy1, ry0, ry1, cross_y)
        ez, eo = _events(mode, ex, sx0, sx1, ey, sy0, sy1, rx0, rx1, ry0, ry1, ze,
                         zlo, zhi, xe, xo, ye, yo, zs, zo)
        p = 0
        z_cur = zlo
        z_first = min(ez[0], zhi) if ez.size > 0 else zhi
        # b = inf: s jumps down just after z = z_i, so z = zlo is a point of its own
        point_first = b_inf
        z_next = zlo if point_first else z_first
        start = 0
        recompute_all = True
        while True:
            # zm in [z_cur, z_next): the state there is the segment's (events ≤ z_cur passed)
            # even when z_next is one ulp above z_cur and the midpoint rounds onto z_next
            zm = 0.5 * (z_cur + z_next)
            if zm >= z_next:
                zm = z_cur
            if recompute_all or mode == 0:
                g[:] = 0.0
                first, last = 0, n
            else:
                first, last = start, p
            for t in range(first, last):
                i = t if (recompute_all or mode == 0) else eo[t]
                if not (recompute_all or mode == 0):
                    w = 3 if full[i] else 0
                    g[w], g[w + 1], g[w + 2] = (g[w] - part[i, 0], g[w + 1] - part[i, 1],
                                                g[w + 2] - part[i, 2])
                px, qx = _piece(ex, sx0, sx1, rx0[i], rx1[i], cross_x[i], zm)
                py, qy = _piece(ey, sy0, sy1, ry0[i], ry1[i], cross_y[i], zm)
                # past z_i from z_i on, as for the geometric events; only the point z = zlo
                # of b = inf is evaluated at z_i itself, where the discount is still 1
                full[i] = zm < ze[i] or (zm == ze[i] and z_next == z_cur)
                scale = k[i] if full[i] else (0.0 if b_inf else k[i] * zeb[i])
                part[i, 0] = scale * px * py
                part[i, 1] = scale * (px * qy + qx * py)
                part[i, 2] = scale * qx * qy
                w = 3 if full[i] else 0
                g[w] += part[i, 0]
                g[w + 1] += part[i, 1]
                g[w + 2] += part[i, 2]
            recompute_all = False
            for z in (z_cur, z_next):
                value = _value(g, b, b_inf, z)
                evaluations += 1
                if value > best:
                    best, best_z = value, z
                    best_x, best_y = ex + cx * z, ey + cy * z
            if z_next > z_cur and _segment_bound(g, b, b_inf, z_cur, z_next) > best:
                for r in range(_stationary(g, b, b_inf, z_cur, z_next, roots)):
                    z = roots[r]
                    value = _value(g, b, b_inf, z)
                    evaluations += 1
                    if value > best:
                        best, best_z = value, z
                        best_x, best_y = ex + cx * z, ey + cy * z
            if point_first:
                point_first, recompute_all, z_next = False, True, z_first
                continue
            if z_next >= zhi:
                break
            z_cur = z_next
            start = p
            while p < ez.size and ez[p] <= z_cur:
                p += 1
            z_next = min(ez[p], zhi) if p < ez.size else zhi
    return best, best_x, best_y, best_z, evaluations
