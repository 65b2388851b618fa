"""camplan — camera-network placement: where cameras go, how they are aimed, how good it is.

Pipeline (one subpackage per stage, data flowing one way): environment → cameras → targets →
visibility → problems → solvers → evaluation → report.
"""

from camplan.cameras import CameraType, CandidateTable
from camplan.environment import Environment
from camplan.errors import StudyError
from camplan.evaluation import HeightModel, MonteCarloEstimate, monte_carlo
from camplan.study import Study, load_study
from camplan.targets import TargetSamples
from camplan.visibility import VisibilityMatrix, visibility_matrix

__version__ = "0.1.0"

__all__ = [
    "CameraType", "CandidateTable", "Environment", "HeightModel", "MonteCarloEstimate", "Study",
    "StudyError", "TargetSamples", "VisibilityMatrix", "__version__", "load_study",
    "monte_carlo", "visibility_matrix",
]
