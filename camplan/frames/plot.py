"""Drawing one frame-selection cycle with matplotlib: the panorama (an image or a plain
canvas), the camera's field of view, every request coloured by its satisfaction, the frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from camplan.frames.model import Camera, Frame, Requests

__all__ = ["draw"]


def draw(requests: Requests, camera: Camera, frame: Frame | None = None,
         satisfaction: np.ndarray | None = None, *, panorama: str | Path | None = None,
         ax=None, title: str | None = None, labels: list[str] | None = None):
    """Draw on ``ax`` (a new figure when None) and return the axes.

    panorama: an image file stretched over the field of view (camera.view()), else a plain
    canvas; satisfaction (n,) colours the requests (viridis, 0 to 1) and labels them.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(9, 5))
    vx0, vy0, vx1, vy1 = camera.view()
    if panorama is not None:
        ax.imshow(plt.imread(str(panorama)), extent=(vx0, vx1, vy0, vy1), origin="upper",
                  aspect="auto")
    else:
        ax.add_patch(Rectangle((vx0, vy0), vx1 - vx0, vy1 - vy0, facecolor="0.93",
                               edgecolor="0.5", linestyle=":"))
    colours = plt.get_cmap("viridis")
    for i in range(len(requests)):
        s = None if satisfaction is None else float(satisfaction[i])
        colour = "tab:blue" if s is None else colours(min(max(s, 0.0), 1.0))
        x0, y0 = requests.x0[i], requests.y0[i]
        ax.add_patch(Rectangle((x0, y0), requests.x1[i] - x0, requests.y1[i] - y0,
                               fill=False, edgecolor=colour, linewidth=1.5))
        name = labels[i] if labels is not None else str(i)
        text = name if s is None else f"{name}: {s:.2f}"
        ax.annotate(text, (x0, requests.y1[i]), fontsize=7, color=colour,
                    va="bottom", ha="left")
    if frame is not None:
        fx0, fy0, fx1, fy1 = frame.rect(camera.aspect)
        ax.add_patch(Rectangle((fx0, fy0), fx1 - fx0, fy1 - fy0, fill=False,
                               edgecolor="tab:red", linewidth=2.5, label="camera frame"))
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlim(vx0, vx1)
    ax.set_ylim(vy0, vy1)
    ax.set_aspect("equal")
    ax.set_xlabel("pan")
    ax.set_ylabel("tilt")
    if title:
        ax.set_title(title)
    return ax
