"""Stage 1 — the environment: floor plan, walls, obstacles and meshes, and free-space tests."""

from camplan.environment.geometry import Environment, Obstacle, load_mesh
from camplan.environment.spec import EnvironmentSpec, MeshSpec, ObstacleSpec, OpeningSpec

__all__ = ["Environment", "EnvironmentSpec", "MeshSpec", "Obstacle", "ObstacleSpec", "OpeningSpec",
           "load_mesh"]
