"""Write a synthetic city-district study: ``python environments/make_city.py BLOCKS [--seed S]``.

The district is BLOCKS × BLOCKS city blocks of 40 m × 40 m separated by 12 m streets. Each
block holds two to four buildings — extruded rectangular footprints, 8–30 m tall, drawn from
the seed — leaving courtyards and alleys. Cameras are offered on the buildings' façades
(every 6 m at 5 m height, three yaws over the 120° facing the street, tilted 15° down)
and on street poles (at every intersection and mid-block, 6 m high, eight yaws, tilted 20°
down). Targets are faces at 1.5 m on a 2 m grid over the free street level, eight
orientations, seen from the front half and at > 10 px across (a 20 cm face); place ten cameras
per block (FIX_CAM, k = 1).

BLOCKS is the one scale parameter: about 150 candidates and 4,700 target samples per block,
so 2 → ~600 candidates, 26 → ~1e5 candidates. The same BLOCKS and seed always give the same
file. ``city_study(blocks, seed)`` returns the study as a dictionary for scripts.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml

BLOCK, STREET = 40.0, 12.0


def _buildings(rng: np.random.Generator, x0: float, y0: float) -> list[dict]:
    """Two to four rectangular buildings inside the block with corner (x0, y0)."""
    cuts = int(rng.integers(1, 3))  # 1 or 2 splits → 2 to 4 lots
    lots = [(x0, y0, x0 + BLOCK, y0 + BLOCK)]
    for _ in range(cuts):
        x_lo, y_lo, x_hi, y_hi = lots.pop(int(rng.integers(len(lots))))
        if x_hi - x_lo >= y_hi - y_lo:
            middle = x_lo + (x_hi - x_lo) * rng.uniform(0.35, 0.65)
            lots += [(x_lo, y_lo, middle, y_hi), (middle, y_lo, x_hi, y_hi)]
        else:
            middle = y_lo + (y_hi - y_lo) * rng.uniform(0.35, 0.65)
            lots += [(x_lo, y_lo, x_hi, middle), (x_lo, middle, x_hi, y_hi)]
    buildings = []
    for x_lo, y_lo, x_hi, y_hi in lots:
        inset = rng.uniform(1.5, 3.5, size=4)  # alleys and courtyards between lots
        a, b = round(float(x_lo + inset[0]), 2), round(float(y_lo + inset[1]), 2)
        c, d = round(float(x_hi - inset[2]), 2), round(float(y_hi - inset[3]), 2)
        buildings.append({"polygon": [[a, b], [c, b], [c, d], [a, d]],
                          "height": round(float(rng.uniform(8, 30)), 1)})
    return buildings


def city_study(blocks: int, seed: int = 0) -> dict:
    """The study (a dictionary in the study-file schema) of a ``blocks`` × ``blocks`` district."""
    if blocks < 1:
        raise ValueError("blocks must be at least 1")
    rng = np.random.default_rng(seed)
    pitch = BLOCK + STREET
    size = float(blocks * pitch + STREET)
    obstacles = []
    for i in range(blocks):
        for j in range(blocks):
            for number, building in enumerate(_buildings(rng, STREET + i * pitch,
                                                         STREET + j * pitch)):
                obstacles.append({"name": f"b{i}-{j}-{number}", **building})
    lines = STREET / 2 + pitch * np.arange(blocks + 1)
    middles = lines[:-1] + pitch / 2
    poles = [(float(x), float(y)) for x in lines for y in np.concatenate([lines, middles])]
    poles += [(float(x), float(y)) for x in middles for y in lines]
    return {
        "name": f"city_{blocks}",
        "description": f"synthetic district of {blocks}×{blocks} blocks (seed {seed}), "
                       "written by environments/make_city.py",
        "environment": {"boundary": [[0, 0], [size, 0], [size, size], [0, size]],
                        "wall_height": 35.0, "obstacles": obstacles},
        "camera_types": [{"name": "street-1080p", "resolution": [1920, 1080], "hfov_deg": 70,
                          "depth_of_field": [1.0, 60.0], "cost": 1}],
        "mounts": [
            {"kind": "wall", "name": "facades", "on": "obstacles", "height": 5.0,
             "spacing": 6.0, "offset": 0.1, "yaw": 3, "yaw_span_deg": 120,
             "pitch_deg": [-15.0]},
            {"kind": "points", "name": "poles", "points": [[x, y, 6.0] for x, y in poles],
             "yaw": 8, "yaw_span_deg": 360, "pitch_deg": [-20.0]},
        ],
        "targets": {"height": 1.5, "sampling": {"method": "grid", "spacing": 2.0},
                    "orientations": 8, "size": 0.2, "angle_of_view_deg": 180,
                    "min_pixels": 10},
        "requirement": {"k": 1, "cameras": 10 * blocks * blocks},
    }


def write_city(blocks: int, path: Path, seed: int = 0) -> Path:
    """Write the study file for ``blocks`` × ``blocks`` blocks to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"# {city_study.__doc__.splitlines()[0]} Regenerate with\n"
                    f"# python environments/make_city.py {blocks} --seed {seed}\n"
                    + yaml.safe_dump(city_study(blocks, seed), sort_keys=False,
                                     default_flow_style=None, width=100))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("blocks", type=int, help="blocks along each side of the district")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None,
                        help="study file (default environments/city/city_BLOCKS.yaml)")
    args = parser.parse_args()
    out = args.out or Path(__file__).with_name("city") / f"city_{args.blocks}.yaml"
    print(write_city(args.blocks, out, args.seed))


if __name__ == "__main__":
    main()
