"""Stage 4 — visibility: the four conditions, occlusion backends and the sparse matrix."""

from camplan.visibility.backends import (
    DEFAULT_TOLERANCE,
    EmbreeBackend,
    FclBackend,
    available_backends,
    make_backend,
)
from camplan.visibility.build import visibility_matrix
from camplan.visibility.conditions import PairReport, explain_pairs
from camplan.visibility.matrix import BuildStats, VisibilityMatrix
from camplan.visibility.shards import ShardedMatrix

__all__ = [
    "DEFAULT_TOLERANCE", "BuildStats", "EmbreeBackend", "FclBackend", "PairReport",
    "ShardedMatrix", "VisibilityMatrix", "available_backends", "explain_pairs", "make_backend",
    "visibility_matrix",
]
