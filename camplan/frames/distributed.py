"""Frame selection split between a server and its clients, through any executor.

Two splits from the seeds, both run through a `concurrent.futures.Executor` (a
`dask.distributed.Client` is one; ``executor=None`` runs the same client tasks in-process, the
serial reference). The server picks the best report with a fixed tie-break, so the frame is
bit-identical to the serial one on any number of workers.

- Discrete zoom, exact — 001 §4.3: client i owns request i. For every zoom level it takes the
  vertical lines through the virtual corners of its own request (the frame's left edge on the
  request's left edge, x = x0_i + W/2, or right on right, x1_i − W/2, and the pan-range ends:
  `camplan.frames._plateau.centre_candidates`) and maximises s exactly along each line:
  s(x, ·, z) is piecewise linear in y, so its maximum is at a kink, and a sort plus prefix
  sums evaluates all of them in O(n log n). By the virtual-corner lemma (001 Lemma 1) the best
  line is optimal.
- Continuous zoom, ε-approximate — 000 §3.3.4: client i searches the sub-lattice of zoom
  layers r ≡ i (mod clients) of the `lattice` lattice; the server searches the virtual layer.

Graceful degradation (000 Fig. 3.10, Theorem 5): a client whose task raises or misses
``timeout`` is dropped, and the answer is the best over the survivors, with what was lost:
exact split — the fraction of requests whose lines were not searched and the bound
optimum ≤ value + Σ_lost w_i·max s_i (the surviving lines contain the optimum of the surviving
requests); lattice split — the guarantee recomputed for the layers that remain (a frame is
then enclosed by the next surviving layer, 000 Theorem 5 for any number of failures).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from camplan.errors import StudyError
from camplan.frames._plateau import centre_candidates
from camplan.frames.lattice import build_lattice, layer_values, value_exponent
from camplan.frames.metrics import check_weights, discount, resolution_form, total
from camplan.frames.model import Camera, Frame, Requests, Solution

__all__ = ["DistributedSolution", "DroppingExecutor", "distributed", "line_maximum"]


class DistributedSolution(NamedTuple):
    """The server's answer: ``solution`` over the surviving clients; ``failed`` client ids;
    ``lost_fraction`` of the work not done (requests for the exact split, lattice layers for
    the lattice split); ``value_bound`` an upper bound on the optimum given what was lost."""

    solution: Solution
    clients: int
    failed: tuple[int, ...]
    lost_fraction: float
    value_bound: float


class DroppingExecutor(cf.ThreadPoolExecutor):
    """A real thread pool in which the clients numbered in ``dead`` (in submission order)
    raise ConnectionError instead of reporting: client dropouts for studying degradation
    (000 Fig. 3.10)."""

    def __init__(self, dead, max_workers: int = 2) -> None:
        super().__init__(max_workers)
        self.dead, self.submitted = {int(i) for i in dead}, 0

    def submit(self, function, /, *args, **kwargs):
        index, self.submitted = self.submitted, self.submitted + 1
        return super().submit(_dropped if index in self.dead else function, *args, **kwargs)


def _dropped(*args, **kwargs):
    raise ConnectionError("client dropped out")


def line_maximum(requests: Requests, k: np.ndarray, x: float, z: float, tilt, aspect
                 ) -> tuple[float, float]:
    """max over y in the tilt range of Σ_i k_i A(r_i ∩ c(x, y, z)) → (value, y), exactly:
    the function is piecewise linear in y, so its maximum is at a concave kink or a range end
    (`camplan.frames._plateau.centre_candidates`); prefix sums over the 4n ramp starts
    y0_i ± H/2, y1_i ± H/2 evaluate it at all of them in O(n log n)."""
    half_w, half_h = 0.5 * aspect[0] * z, 0.5 * aspect[1] * z
    ox = np.clip(np.minimum(x + half_w, requests.x1) - np.maximum(x - half_w, requests.x0),
                 0.0, None)
    c = k * ox
    live = c > 0
    if not np.any(live):
        return 0.0, float(tilt[0])
    c, y0, y1 = c[live], requests.y0[live], requests.y1[live]
    points = np.concatenate([y0 - half_h, y1 - half_h, y0 + half_h, y1 + half_h])
    coef = np.concatenate([c, -c, -c, c])
    order = np.argsort(points, kind="stable")
    points, coef = points[order], coef[order]
    slope, offset = np.cumsum(coef), np.cumsum(coef * points)
    candidates = centre_candidates(y0, y1, half_h, tilt)
    index = np.searchsorted(points, candidates, side="right") - 1
    values = np.where(index >= 0, candidates * slope[index] - offset[index], 0.0)
    best = int(np.argmax(values))
    return float(values[best]), float(candidates[best])


def _lines_task(requests, k_levels, levels, xs_per_level, tilt, aspect):
    """One client's work (exact split): the best (value, x, y, z) over its lines."""
    best = (-math.inf, 0.0, 0.0, 0.0)
    for k, z, xs in zip(k_levels, levels, xs_per_level, strict=True):
        for x in xs:
            value, y = line_maximum(requests, k, float(x), float(z), tilt, aspect)
            if value > best[0]:
                best = (value, float(x), y, float(z))
    return best


def _layers_task(requests, camera, xs, ys, layers, metric, b, weights):
    """One client's work (lattice split): (value, flat index) of the best node per layer."""
    out = []
    for z in layers:
        values = layer_values(requests, camera, xs, ys, float(z), metric=metric, b=b,
                              weights=weights)
        flat = int(np.argmax(values))
        out.append((float(values.flat[flat]), flat))
    return out


def _gather(tasks: list[tuple[Callable, tuple]], executor, timeout):
    """Run every task (in-process when executor is None); failures and timeouts → None."""
    if executor is None:
        return [function(*args) for function, args in tasks]
    futures = [executor.submit(function, *args) for function, args in tasks]
    done, _ = cf.wait(futures, timeout=timeout)
    results = []
    for future in futures:
        if future not in done or future.exception() is not None:
            future.cancel()
            results.append(None)
        else:
            results.append(future.result())
    return results


def distributed(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
                weights: np.ndarray | None = None, executor: cf.Executor | None = None,
                clients: int | None = None, epsilon: float = 0.1,
                timeout: float | None = None) -> DistributedSolution:
    """The client/server split: exact for discrete zoom (001 §4.3, one client per request),
    the ε-lattice for continuous zoom (000 §3.3.4, ``clients`` sub-lattices, default 16)."""
    weights = check_weights(weights, len(requests))
    if camera.discrete:
        return _exact_split(requests, camera, metric, b, weights, executor, timeout)
    return _lattice_split(requests, camera, metric, b, weights, executor,
                          clients or 16, epsilon, timeout)


def _exact_split(requests, camera, metric, b, weights, executor, timeout):
    if metric == "iou":
        raise StudyError("the exact split needs iom, giom or crr", field="metric")
    k, z_eff, b_eff = resolution_form(requests, metric, b, weights, camera.aspect)
    levels = np.asarray(camera.zoom_levels)
    k_levels = k * discount(z_eff[None, :], levels[:, None], b_eff)  # (m, n)
    half_w = 0.5 * camera.aspect[0] * levels
    n = len(requests)
    tasks = []
    for i in range(n):
        lines = [centre_candidates(requests.x0[i:i + 1], requests.x1[i:i + 1], h, camera.pan)
                 for h in half_w]
        tasks.append((_lines_task, (requests, k_levels, levels, lines, camera.tilt,
                                    camera.aspect)))
    reports = _gather(tasks, executor, timeout)
    best = (-math.inf, *camera.clip((camera.pan[0], camera.tilt[0], levels[0])))
    for report in reports:  # client order: a fixed tie-break
        if report is not None and report[0] > best[0]:
            best = report
    failed = tuple(i for i, report in enumerate(reports) if report is None)
    frame = camera.clip(Frame(best[1], best[2], best[3]))
    value = float(total(requests, np.array([frame]), metric, b, weights, camera.aspect)[0])
    peak = weights * (requests.u if metric == "crr" else 1.0)
    bound = value + float(peak[list(failed)].sum()) if failed else value
    guarantee = 0.0 if bound <= 0 else 1.0 - value / bound
    solution = Solution(frame, value, guarantee, int(len(levels) * 4 * n))
    return DistributedSolution(solution, n, failed, len(failed) / n, bound)


def _lattice_split(requests, camera, metric, b, weights, executor, clients, epsilon, timeout):
    beta = value_exponent(metric, b)
    grid = build_lattice(camera, epsilon, beta)
    layers = grid.levels[::-1]  # the serial lattice's order: descending z
    owners = [list(range(i, len(layers), clients)) for i in range(clients)]
    tasks = [(_layers_task, (requests, camera, grid.xs, grid.ys, layers[idx], metric, b,
                             weights)) for idx in owners]
    reports = _gather(tasks, executor, timeout)
    virtual = _layers_task(requests, camera, grid.xs, grid.ys, [grid.virtual], metric, b,
                           weights)[0][0]
    per_layer: dict[int, tuple[float, int]] = {}
    for idx, report in zip(owners, reports, strict=True):
        if report is not None:
            per_layer.update(zip(idx, report, strict=True))
    failed = tuple(i for i, report in enumerate(reports) if report is None)
    if not per_layer:
        raise StudyError("every client failed; nothing to choose from", field="clients")
    best_layer = min(per_layer, key=lambda i: (-per_layer[i][0], i))
    flat = per_layer[best_layer][1]
    q = len(grid.ys)
    frame = Frame(float(grid.xs[flat // q]), float(grid.ys[flat % q]),
                  float(layers[best_layer]))
    value = float(total(requests, np.array([frame]), metric, b, weights, camera.aspect)[0])
    bound = float(_layer_bound(grid, {len(layers) - 1 - i: v for i, (v, _) in per_layer.items()},
                               virtual, camera.zoom))
    guarantee = 0.0 if bound <= 0 else max(0.0, 1.0 - value / bound)
    lost = 1.0 - len(per_layer) / len(layers)
    evaluations = (len(per_layer) + 1) * len(grid.xs) * q
    solution = Solution(camera.clip(frame), value, min(guarantee, 1.0), evaluations)
    return DistributedSolution(solution, clients, failed, lost, bound)


def _layer_bound(grid, values: dict[int, float], virtual: float, zoom) -> float:
    """An upper bound on the optimum from the layers searched (ascending level index →
    best value): a frame with enclosing size ẑ in (L_{l−1}, L_l] has z* ≥ L_{l−1} − d_z and
    lies in a frame of the next searched layer e ≥ l, which keeps (z*/L_e)^β of its value."""
    levels, z_min = grid.levels, zoom[0]
    searched = sorted(values)
    bound = 0.0
    for band in range(len(levels) + 1):
        low = z_min if band == 0 else max(levels[band - 1] - grid.dz, z_min)
        above = [e for e in searched if e >= band]
        size, best = (levels[above[0]], values[above[0]]) if above else (grid.virtual, virtual)
        bound = max(bound, best * (size / low) ** grid.beta)
    return bound
