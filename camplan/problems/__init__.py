"""Placement problems: the coverage matrix with its requirements, and their BIP formulation.

`Problem` is the single hand-off between geometry and optimization (docs/design.md): every solver
sees a `Problem`, never geometry.
"""

from camplan.problems.families import (
    Connectivity,
    Localization,
    Stereo,
    Tracking,
    partial_coverage,
)
from camplan.problems.formulation import Formulation, formulate
from camplan.problems.problem import (
    BUDGET_TOLERANCE,
    COVERAGE_TOLERANCE,
    Feasibility,
    Problem,
    UnreachableSamplesError,
)
from camplan.problems.reductions import dominated_candidates, dominators, without_dominated

__all__ = [
    "BUDGET_TOLERANCE",
    "COVERAGE_TOLERANCE",
    "Connectivity",
    "Feasibility",
    "Formulation",
    "Localization",
    "Problem",
    "Stereo",
    "Tracking",
    "UnreachableSamplesError",
    "dominated_candidates",
    "dominators",
    "formulate",
    "partial_coverage",
    "without_dominated",
]
