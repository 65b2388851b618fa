"""The public entry point of camplan.frames: `select` one frame for a set of requests.

Every algorithm module of the package exposes ``METHODS: dict[str, Callable]`` with the
shared signature ``f(requests, camera, *, metric, b, weights, **options) -> Solution``; `select`
finds them there, so a new module is one entry in `ALGORITHM_MODULES`. Method ``"auto"`` picks
the exact algorithm for zoom levels, and for a zoom range the exact one while n is small,
otherwise the lattice approximation with its guarantee (see `choose_method`).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from camplan.errors import StudyError
from camplan.frames.metrics import check_metric, check_weights, satisfaction
from camplan.frames.model import Camera, Frame, Requests

__all__ = ["DEFAULT_EPSILON", "FrameResult", "choose_method", "exact_method", "methods", "select"]

#: modules that define frame-selection algorithms (one ``METHODS`` dict each)
ALGORITHM_MODULES = ("brute", "grid", "corners", "zoom", "fixed_size", "lattice", "sweep")
#: ε used by "auto" when it falls back to an approximation and no ε was asked for
DEFAULT_EPSILON = 0.1
#: "auto" runs the exact continuous-zoom algorithm (O(n³)) while n stays below this
EXACT_CONTINUOUS_N = 40
#: from this many requests "auto" runs 002 §4's "fixed-size" sweep on zoom levels instead of
#: "corners" (results/frames.md: the pruned sweep was 1.1× faster at n = 1,000 and 3.6× at
#: n = 3,000 for m = 10 on the seeds' generator; on the service's uniform requests at n = 1,000
#: it was the slower one, results/serve_load.md)
FIXED_SIZE_N = 3000


@dataclass
class FrameResult:
    """The chosen frame and what it gives each user.

    frame: reachable (x, y, z); value: Σ_i w_i s_i at the frame (exact, not the approximation's
    estimate); satisfaction: (n,) unweighted s_i; guarantee: ε with value ≥ (1 − ε)·optimum
    (0 for exact methods); seconds: wall time of the algorithm; evaluations: candidate frames
    the algorithm evaluated.
    """

    frame: Frame
    value: float
    satisfaction: np.ndarray
    method: str
    guarantee: float
    seconds: float
    evaluations: int


@cache
def methods() -> dict[str, Callable]:
    """Every available method name → its function, gathered from each module's METHODS."""
    found: dict[str, Callable] = {}
    for name in ALGORITHM_MODULES:
        module_name = f"camplan.frames.{name}"
        if importlib.util.find_spec(module_name) is None:
            continue
        found.update(importlib.import_module(module_name).METHODS)
    return found


def takes_epsilon(function: Callable) -> bool:
    """Whether an algorithm is an approximation (it takes an ``epsilon`` option)."""
    return "epsilon" in inspect.signature(function).parameters


def exact_method(camera: Camera, metric: str, b: float) -> str | None:
    """The fastest exact single-frame method for this zoom kind, metric and b, if there is one
    (the rule `select` and `select_frames` both follow)."""
    if camera.discrete:
        return "brute-corners" if metric == "iou" else "corners"
    if metric != "iou" and (math.isinf(b) or float(b).is_integer()):
        return "vc-ic-ds"  # exact for iom, giom and crr with an integer b (or inf)
    return None


def choose_method(camera: Camera, n: int, epsilon: float | None, metric: str = "giom",
                  b: float = 1.0) -> str:
    """What "auto" runs.

    Zoom levels: always an exact method, whatever n and ε — an exact answer meets every ε,
    and the exact methods were faster than the "sweep" ε-approximation at every n measured
    (results/frames.md), so the sweep only runs when asked for by name: "corners" (O(n² m)
    worst case, pruned) below FIXED_SIZE_N requests, 002 §4's "fixed-size" sweep from there
    ("brute-corners" for IoU, which neither handles).
    Zoom range: ε = 0 the exact "vc-ic-ds" (integer b only); ε = None "vc-ic-ds" while
    n ≤ EXACT_CONTINUOUS_N, else "lattice" (FBS evaluation) at DEFAULT_EPSILON; ε > 0 the
    lattice with that guarantee.
    """
    exact = exact_method(camera, metric, b)
    if camera.discrete:
        return "fixed-size" if exact == "corners" and n >= FIXED_SIZE_N else exact
    if epsilon == 0:
        if exact is None:
            raise StudyError(f"no exact method for metric {metric} with b = {b} on a zoom "
                             "range; give epsilon > 0", field="epsilon")
        return exact
    if epsilon is None and exact is not None and n <= EXACT_CONTINUOUS_N:
        return exact
    return "lattice"


def select(requests: Requests, camera: Camera, metric: str = "giom", method: str = "auto",
           epsilon: float | None = None, b: float = 1.0,
           weights: np.ndarray | None = None) -> FrameResult:
    """The frame that maximises Σ_i w_i s_i(r_i, c) over the camera's reachable frames.

    method: a name from `methods()` or "auto" (`choose_method`); epsilon: the approximation
    bound asked of an approximate method (value ≥ (1 − ε)·optimum; default DEFAULT_EPSILON),
    ignored by exact ones; b: the resolution
    exponent of GIOM and CRR; weights: (n,) w_i ≥ 0, default ones.
    """
    b = check_metric(metric, b)
    if epsilon is not None and not 0.0 <= epsilon < 1.0:
        raise StudyError(f"must be in [0, 1), got {epsilon}", field="epsilon")
    weights = None if weights is None else check_weights(weights, len(requests))
    name = (choose_method(camera, len(requests), epsilon, metric, b) if method == "auto"
            else method)
    available = methods()
    if name not in available:
        raise StudyError(f"unknown method {name!r}; choose auto or one of "
                         f"{', '.join(sorted(available))}", field="method")
    function = available[name]
    options = {}
    if takes_epsilon(function):
        options["epsilon"] = DEFAULT_EPSILON if epsilon is None else epsilon
    start = time.perf_counter()
    solution = function(requests, camera, metric=metric, b=b, weights=weights, **options)
    seconds = time.perf_counter() - start
    frame = Frame(*map(float, solution.frame))
    per_request = satisfaction(requests, np.array([frame]), metric=metric, b=b,
                               aspect=camera.aspect)[0]
    return FrameResult(frame=frame, value=float(solution.value), satisfaction=per_request,
                       method=name, guarantee=float(solution.guarantee), seconds=seconds,
                       evaluations=int(solution.evaluations))
