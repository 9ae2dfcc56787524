"""The exceptions motionkit raises at its public boundary."""


class MotionkitError(Exception):
    """Base class of every error raised on purpose by motionkit."""


class ParameterError(MotionkitError, ValueError):
    """An argument has the wrong shape, dtype, unit or value.

    Subclasses :class:`ValueError` so that callers that catch ``ValueError``
    keep working.
    """


class MissingDependencyError(MotionkitError, ImportError):
    """An optional dependency (torch, smplx, ...) is needed but not installed."""
