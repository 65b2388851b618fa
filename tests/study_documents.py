"""The small study document that the study-file tests start from and change one field at a
time (a 6 m × 5 m room, one box, wall mounts, a 1 m target grid)."""

BASE = {
    "name": "base",
    "environment": {
        "boundary": [[0, 0], [6, 0], [6, 5], [0, 5]],
        "wall_height": 3.0,
        "obstacles": [{"name": "box", "polygon": [[2, 2], [3, 2], [3, 3], [2, 3]],
                       "height": 2.0}],
    },
    "camera_types": [{"name": "cam", "resolution": [1280, 720], "hfov_deg": 60}],
    "mounts": [{"kind": "wall", "height": 2.5, "spacing": 1.0, "yaw": 3,
                "yaw_span_deg": 120}],
    "targets": {"height": 1.5, "sampling": {"method": "grid", "spacing": 1.0},
                "orientations": 4, "size": 0.2},
    "requirement": {"k": 1, "cameras": 3},
}
