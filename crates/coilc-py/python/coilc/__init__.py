"""coilc: iterative learning control (standard ILC, BEA, COILC) for
constrained robot arms, with a fast rigid-body dynamics core.

The compiled core is :mod:`coilc._coilc`; this package re-exports it and
adds the pure-Python conveniences (``Result.trials_frame``, atomic saves).
"""

from ._coilc import *  # noqa: F401,F403
from ._coilc import __version__, CoilcError, Data, Experiment, ExperimentError, Learner, Model, Plant, Result, merge, sweep  # noqa: F401

__all__ = ["__version__", "CoilcError", "ExperimentError", "Model", "Data", "Experiment", "Result", "Learner", "Plant", "sweep", "merge"]
