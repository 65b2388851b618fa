"""Bandwidth and storage per camera: a documented rule-of-thumb bitrate model.

    bitrate [bit/s] = width [px] × height [px] × fps × bits_per_pixel(codec)
    storage [byte]  = bitrate / 8 × 86 400 s × retention_days × duty

``duty`` is 1 for continuous recording and ``motion_fraction`` for motion-triggered
recording. Bits per pixel per frame, for a moderately busy indoor scene at the encoder's
default quality (what the integrators' calculators assume when they give one number):

| codec | bits/pixel | e.g. 1920 × 1080 at 30 fps |
|---|---|---|
| H.264 | 0.08 | 5.0 Mbit/s |
| H.265 | 0.045 | 2.8 Mbit/s |
| MJPEG | 0.8 | 50 Mbit/s |

These are planning figures, not measurements: a real camera's bitrate moves by a factor of
2–3 with scene activity, noise at night, GOP length and quality settings, so a study can
state ``report.bits_per_pixel`` (e.g. from the camera vendor's calculator) instead. Storage
is decimal (1 TB = 10^12 bytes), bandwidth in Mbit/s (10^6 bit/s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camplan.cameras import CandidateTable
from camplan.report.spec import ReportSpec

#: Rule-of-thumb bits per pixel per frame for each codec (see the module docstring).
BITS_PER_PIXEL = {"h264": 0.08, "h265": 0.045, "mjpeg": 0.8}
SECONDS_PER_DAY = 86_400


@dataclass(frozen=True)
class StreamBudget:
    """Per camera (arrays of shape (m,)): ``mbit_s`` bandwidth in Mbit/s and ``storage_tb``
    over the retention period in TB; the options that produced them."""

    mbit_s: np.ndarray
    storage_tb: np.ndarray
    fps: float
    codec: str
    bits_per_pixel: float
    duty: float
    retention_days: float

    @property
    def total_mbit_s(self) -> float:
        return float(self.mbit_s.sum())

    @property
    def total_storage_tb(self) -> float:
        return float(self.storage_tb.sum())


def stream_budget(cameras: CandidateTable, options: ReportSpec) -> StreamBudget:
    """Bandwidth and storage of every camera of ``cameras`` under ``options``."""
    bpp = options.bits_per_pixel or BITS_PER_PIXEL[options.codec]
    duty = 1.0 if options.recording == "continuous" else options.motion_fraction
    bits = cameras.width * cameras.height * options.fps * bpp
    storage = bits / 8 * SECONDS_PER_DAY * options.retention_days * duty
    return StreamBudget(bits / 1e6, storage / 1e12, options.fps, options.codec, bpp, duty,
                        options.retention_days)
