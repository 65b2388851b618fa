"""Maps with a legend (issue 17, item 1): every camera named with its type, mount height,
yaw and tilt; the reasons for missed areas; the DORI legend with the floor's shares."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from camplan import load_study
from camplan.report.dori import dori_map
from camplan.report.plots import (
    camera_label,
    occlusion_reasons,
    plot_dori,
    plot_placement,
)

ROOT = Path(__file__).resolve().parents[1]


def test_legends_name_cameras_reasons_and_levels() -> None:
    study = load_study(ROOT / "environments" / "room10.yaml")
    cameras = study.candidates.subset(np.array([3, 130, 290]))
    dori = dori_map(study.environment, cameras, study.targets, k=1, cell=0.5)
    reasons = occlusion_reasons(study.environment, cameras, dori, 25.0)
    figure, ax = plt.subplots()
    plot_placement(study.environment, cameras, study.targets, ax=ax, footprints=False,
                   legend=True, reasons=reasons)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts[:3] == [camera_label(cameras, i) for i in range(3)]
    assert texts[0] == (f"1: fire-i, h 1.50 m, yaw {np.degrees(cameras.yaw[0]):.0f}°, "
                        "tilt 0°")
    assert any(t.startswith("missed (< 1×): ") for t in texts[3:])
    assert "missed (< 1×): obstacle (pillar)" in texts
    plt.close(figure)
    figure, ax = plt.subplots()
    plot_dori(dori, study.environment, cameras, ax=ax)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts[0].startswith("identify ≥ 250 px/m: ") and texts[-1].startswith("below detect")
    shares = [float(t.rsplit(": ", 1)[1].split("%")[0]) for t in texts]
    assert abs(sum(shares) - 100) <= 3  # rounded percentages
    plt.close(figure)
