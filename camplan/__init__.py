"""camplan — camera-network placement: where cameras go, how they are aimed, how good it is.

Pipeline (one subpackage per stage, data flowing one way): environment → cameras → targets →
visibility → problems → solvers → evaluation → report.

The names below are imported on first use, so ``import camplan`` stays cheap and, say,
``camplan.solvers`` does not pull in trimesh.
"""

from __future__ import annotations

from camplan._lazy import lazy_exports

__version__ = "0.1.0"

#: public name → module that defines it
_EXPORTS = {
    "CameraType": "camplan.cameras",
    "CandidateTable": "camplan.cameras",
    "Environment": "camplan.environment",
    "StudyError": "camplan.errors",
    "HeightModel": "camplan.evaluation",
    "MonteCarloEstimate": "camplan.evaluation",
    "monte_carlo": "camplan.evaluation",
    "Problem": "camplan.problems",
    "read_orlib_scp": "camplan.io",
    "bound": "camplan.solvers.bounds",
    "SolveResult": "camplan.solvers",
    "solve": "camplan.solvers",
    "Study": "camplan.study",
    "load_study": "camplan.study",
    "TargetSamples": "camplan.targets",
    "VisibilityMatrix": "camplan.visibility",
    "visibility_matrix": "camplan.visibility",
}

__all__ = ["__version__", *sorted(_EXPORTS)]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, ("__version__",))
