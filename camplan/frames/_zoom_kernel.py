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
    scale = np.max(np.abs(c))
    if scale == 0.0:
        return 0
    top = degree
    while top > 0 and abs(c[top]) <= 1e-13 * scale:
        top -= 1
    if top == 0:
        return 0
    highest_first = c[top::-1].astype(np.complex128)
    roots = np.roots(highest_first)
    count = 0
    for r in roots:
        if abs(r.imag) <= 1e-9 * max(1.0, abs(r.real)) and zl < r.real < zr:
            out[count] = r.real
            count += 1
    return count


@njit(cache=True, nogil=True)
def _piece(e, s0, s1, r0, r1, zm):
    """Overlap length on one axis as p + q·z on the segment containing zm."""
    if e + s1 * zm < r1:
        hc, hs = e, s1
    else:
        hc, hs = r1, 0.0
    if e + s0 * zm > r0:
        lc, ls = e, s0
    else:
        lc, ls = r0, 0.0
    if (hc + hs * zm) - (lc + ls * zm) <= 0.0:
        return 0.0, 0.0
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
    """Crossings z = (edge − e)/slope in (zlo, zhi), ascending, read off sorted edges."""
    if slope > 0:
        start = np.searchsorted(edges, e + slope * zlo, side="right")
        stop = np.searchsorted(edges, e + slope * zhi, side="left")
        idx = np.arange(start, stop)
    else:
        start = np.searchsorted(edges, e + slope * zhi, side="right")
        stop = np.searchsorted(edges, e + slope * zlo, side="left")
        idx = np.arange(stop - 1, start - 1, -1)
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
    """Sorted critical z values in (zlo, zhi) of one family and the request of each."""
    if mode == 2:
        z, o = _stream(zs, zo, 0.0, 1.0, zlo, zhi)
        for e, s, edges, owner in ((ex, sx0, xe, xo), (ex, sx1, xe, xo),
                                   (ey, sy0, ye, yo), (ey, sy1, ye, yo)):
            if s != 0.0:
                za, oa = _stream(edges, owner, e, s, zlo, zhi)
                z, o = _merge(z, o, za, oa)
        return z, o
    n = rx0.size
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
def sweep_families(mode, xa, xs0, xs1, ya, ys0, ys1, rx0, rx1, ry0, ry1, k, ze, b, b_inf,
                   pan, tilt, zmin, zmax, xe, xo, ye, yo, zs, zo, best):
    """Best (value, x, y, z, evaluations) over all families (x anchor × y anchor)."""
    n = k.size
    zeb = ze ** b if not b_inf else np.zeros(n)
    part = np.zeros((n, 3))
    full = np.zeros(n, dtype=np.bool_)
    g = np.zeros(6)
    roots = np.empty(8)
    best_x = best_y = best_z = np.nan
    evaluations = 0
    for ax in range(xa.size):
        ex, sx0, sx1 = xa[ax], xs0[ax], xs1[ax]
        cx = 0.5 * (sx0 + sx1)
        xlo, xhi = zmin, zmax
        if cx != 0.0:
            z1, z2 = (pan[0] - ex) / cx, (pan[1] - ex) / cx
            xlo, xhi = max(zmin, min(z1, z2)), min(zmax, max(z1, z2))
        if xlo > xhi:
            continue
        for ay in range(ya.size):
            ey, sy0, sy1 = ya[ay], ys0[ay], ys1[ay]
            cy = 0.5 * (sy0 + sy1)
            zlo, zhi = xlo, xhi
            if cy != 0.0:
                z1, z2 = (tilt[0] - ey) / cy, (tilt[1] - ey) / cy
                zlo, zhi = max(zlo, min(z1, z2)), min(zhi, max(z1, z2))
            if zlo > zhi:
                continue
            ez, eo = _events(mode, ex, sx0, sx1, ey, sy0, sy1, rx0, rx1, ry0, ry1, ze,
                             zlo, zhi, xe, xo, ye, yo, zs, zo)
            p = 0
            z_cur = zlo
            z_next = min(ez[0], zhi) if ez.size > 0 else zhi
            start = 0
            recompute_all = True
            while True:
                zm = 0.5 * (z_cur + z_next)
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
                    px, qx = _piece(ex, sx0, sx1, rx0[i], rx1[i], zm)
                    py, qy = _piece(ey, sy0, sy1, ry0[i], ry1[i], zm)
                    full[i] = zm <= ze[i]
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
                if z_next >= zhi:
                    break
                z_cur = z_next
                start = p
                while p < ez.size and ez[p] <= z_cur:
                    p += 1
                z_next = min(ez[p], zhi) if p < ez.size else zhi
    return best, best_x, best_y, best_z, evaluations
