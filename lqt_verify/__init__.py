"""lqt_verify — numerical verification of Bauer, Kulcsár & Bokor,
*An Exact Solution for the Infinite Horizon LQ Optimal Output Tracking Problem*.

Data flows one way: model (:class:`TrackingProblem`) → design (:func:`design`,
:func:`finite_horizon`) → simulation (:func:`simulate`) → solvers (:mod:`lqt_verify.solvers`,
:mod:`lqt_verify.solvers.ocp`) → checks (:mod:`lqt_verify.checks`) → report / CLI.
"""

from importlib.metadata import PackageNotFoundError, version as _version

from .design import Tracker, design, steady_state
from .errors import InputError, LQTError, NumericalError, SolverError
from .estimation import Estimator, estimator_from_gain, estimator_from_poles, kalman_estimator
from .finite_horizon import FiniteHorizonSolution, finite_horizon
from .problem import TrackingProblem
from .simulation import Trajectory, simulate

try:
    __version__ = _version("lqt_verify")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = [
    "TrackingProblem",
    "Tracker",
    "design",
    "steady_state",
    "finite_horizon",
    "FiniteHorizonSolution",
    "simulate",
    "Trajectory",
    "Estimator",
    "estimator_from_gain",
    "estimator_from_poles",
    "kalman_estimator",
    "LQTError",
    "InputError",
    "NumericalError",
    "SolverError",
    "__version__",
]
