"""Draw the bundled panorama of `camplan serve` (environments/panorama.jpg): a synthetic
1600 × 600 px scene — sky, two mountain ranges, a lake, a village, trees, a lighthouse and
numbered signs, so frames chosen on it are easy to tell apart. Seeded, no downloads.

    python environments/make_panorama.py [OUT.jpg]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Polygon, Rectangle

WIDTH, HEIGHT, DPI = 1600, 600, 100


def ridge(rng, x, base, amplitude, roughness):
    """A mountain profile: height above the bottom (px) at each x."""
    y = np.full_like(x, base, dtype=float)
    for k in range(1, 7):
        y += amplitude / k ** roughness * np.sin(x / WIDTH * np.pi * (k + rng.random())
                                                  + rng.random() * 6)
    return y


def draw(out: Path, seed: int = 7) -> None:
    rng = np.random.default_rng(seed)
    fig = plt.figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, WIDTH)
    ax.set_ylim(0, HEIGHT)
    ax.axis("off")
    sky = np.linspace(0, 1, 256)[:, None] * np.ones((1, 4))
    ax.imshow(sky, extent=(0, WIDTH, 0, HEIGHT), cmap="Blues", vmin=-0.6, vmax=1.4,
              aspect="auto", origin="lower")
    ax.add_patch(Circle((1320, 500), 45, color="#ffe28a"))
    x = np.linspace(0, WIDTH, 400)
    for base, amp, colour in ((330, 90, "#6d7b8d"), (250, 60, "#4e6b4a")):
        y = ridge(rng, x, base, amp, 1.3)
        ax.add_patch(Polygon(np.c_[np.r_[0, x, WIDTH], np.r_[0, y, 0]], color=colour))
    ax.add_patch(Rectangle((0, 0), WIDTH, 170, color="#3f7f3a"))
    ax.add_patch(Polygon([(250, 60), (900, 40), (1050, 120), (420, 150)], color="#3b6ea5"))
    for i, hx in enumerate(np.linspace(1080, 1500, 6)):
        h = 40 + 15 * (i % 3)
        ax.add_patch(Rectangle((hx, 120), 50, h, color=["#c0504d", "#f2dcdb", "#eeece1"][i % 3],
                               ec="black"))
        ax.add_patch(Polygon([(hx - 5, 120 + h), (hx + 25, 150 + h), (hx + 55, 120 + h)],
                             color="#7f3f3f"))
    for tx in rng.uniform(20, 1580, 40):
        if 250 < tx < 1050:
            continue
        ty = rng.uniform(60, 150)
        ax.add_patch(Rectangle((tx - 3, ty), 6, 18, color="#5a3d1e"))
        ax.add_patch(Polygon([(tx - 16, ty + 15), (tx, ty + 60), (tx + 16, ty + 15)],
                             color="#1e5a2a"))
    ax.add_patch(Rectangle((160, 60), 30, 160, color="#f4f4f4", ec="#c0392b", lw=4))
    ax.add_patch(Polygon([(150, 220), (175, 260), (200, 220)], color="#c0392b"))
    for k, sx in enumerate(np.linspace(100, 1500, 8), start=1):
        ax.add_patch(Rectangle((sx - 18, 20), 36, 26, color="#ffd54f", ec="black"))
        ax.text(sx, 33, str(k), ha="center", va="center", fontsize=12, weight="bold")
    fig.savefig(out, dpi=DPI, pil_kwargs={"quality": 85})
    plt.close(fig)


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("panorama.jpg")
    draw(target)
    print(target)
