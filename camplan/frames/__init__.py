"""Collaborative frame selection for one shared pan-tilt-zoom camera (seeds 000–002).

Minimal interface of the model and the metrics; the other frames modules add their names.
"""

from camplan.frames.metrics import METRICS, satisfaction, total
from camplan.frames.model import Camera, Frame, Requests, Solution

__all__ = ["METRICS", "Camera", "Frame", "Requests", "Solution", "satisfaction", "total"]
