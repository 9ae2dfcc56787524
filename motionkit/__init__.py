"""motionkit: human-motion datasets to the HumanML3D representation, and motion metrics.

The package is a set of plain functions on numpy arrays:

- :mod:`motionkit.features` -- the HumanML3D 263-dim representation both ways,
  resampling, kinetic / geometric features, kinematic beats.
- :mod:`motionkit.metrics` -- dance and text-to-motion metrics (FID, diversity,
  BAS, PFC, R-precision, ...).
- :mod:`motionkit.convert` -- AIST++ and BEAT2 converters to the HumanML3D layout.
- :mod:`motionkit.data` -- a reader of converted folders for model repositories.

Importing :mod:`motionkit` is cheap: torch and librosa are only imported by the
functions that need them.
"""

__version__ = "0.1.0"

from .exceptions import MotionkitError, ParameterError, MissingDependencyError  # noqa: E402

__all__ = ["__version__", "MotionkitError", "ParameterError", "MissingDependencyError"]
