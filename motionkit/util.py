"""Validators used at the public boundary (in the spirit of ``librosa.util``).

Each validator either returns the (possibly converted) array or raises
:class:`motionkit.ParameterError` with a message that states what was expected.
"""

from __future__ import annotations

import numpy as np

from .exceptions import ParameterError


def valid_finite(array: np.ndarray, name: str) -> None:
    """Raise if ``array`` holds NaN or infinity."""
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))
        raise ParameterError(
            f"{name} contains NaN or inf values ({len(bad)} entries, first at index "
            f"{tuple(int(i) for i in bad[0])}); expected finite numbers"
        )


def valid_joints(
    joints,
    *,
    name: str = "joints",
    min_joints: int = 1,
    min_frames: int = 1,
    batched: bool = False,
) -> np.ndarray:
    """Check a joint-position array of shape ``(T, J, 3)`` (or ``(..., T, J, 3)``).

    Parameters
    ----------
    joints : array_like
        Joint positions in metres.
    name : str
        Name used in error messages.
    min_joints, min_frames : int
        Smallest acceptable J and T.
    batched : bool
        Accept leading batch axes.

    Returns
    -------
    np.ndarray
        The input as a floating-point array (float32 input stays float32,
        anything else becomes float64).
    """
    array = np.asarray(joints)
    if array.dtype == object or not (
        np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
    ):
        raise ParameterError(f"{name} must be a numeric array, got dtype {array.dtype}")
    if not np.issubdtype(array.dtype, np.floating):
        array = array.astype(np.float64)
    expected = "(..., T, J, 3)" if batched else "(T, J, 3)"
    if (array.ndim < 3 if batched else array.ndim != 3) or array.shape[-1] != 3:
        hint = ""
        if array.ndim == 2 and array.shape[-1] % 3 == 0:
            hint = f": reshape flat joints with .reshape(T, {array.shape[-1] // 3}, 3)"
        elif array.ndim == 3 and array.shape[0] == 3:
            hint = ": did you transpose to (3, ..., ...)?"
        raise ParameterError(f"{name} must have shape {expected}, got {array.shape}{hint}")
    if array.shape[-2] < min_joints:
        raise ParameterError(
            f"{name} must have at least {min_joints} joints, got shape {array.shape}"
        )
    if array.shape[-3] < min_frames:
        raise ParameterError(
            f"{name} must have at least {min_frames} frames, got shape {array.shape}"
        )
    valid_finite(array, name)
    return array


def valid_positive(value, *, name: str) -> float:
    """Check a finite number > 0 (a frame rate, a threshold) and return it as a float."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive number, got {value!r}") from None
    if not np.isfinite(number) or number <= 0:
        raise ParameterError(f"{name} must be a positive number, got {value!r}")
    return number


def valid_fps(fps, *, name: str = "fps") -> float:
    """Check a frame rate (frames per second): a finite number > 0."""
    return valid_positive(fps, name=name)


def valid_features(features, *, dim: int = 263, name: str = "features", batched: bool = True) -> np.ndarray:
    """Check a feature array of shape ``(..., T, dim)``."""
    array = np.asarray(features)
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise ParameterError(f"{name} must be a numeric array, got dtype {array.dtype}")
    if not np.issubdtype(array.dtype, np.floating):
        array = array.astype(np.float64)
    if array.ndim < 2 or (not batched and array.ndim != 2) or array.shape[-1] != dim:
        shape = "(..., T, %d)" % dim if batched else "(T, %d)" % dim
        raise ParameterError(f"{name} must have shape {shape}, got {array.shape}")
    if array.shape[-2] < 1:
        raise ParameterError(f"{name} has no frames (shape {array.shape})")
    valid_finite(array, name)
    return array


def valid_feature_matrix(features, *, name: str = "features", min_rows: int = 1) -> np.ndarray:
    """Check a set of feature vectors of shape ``(N, D)``, one row per sample.

    Returns the input as float64 (metrics on feature sets are computed in
    double precision, as the reference implementations do).
    """
    array = np.asarray(features)
    if array.dtype == object or not (
        np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
    ):
        raise ParameterError(f"{name} must be a numeric array, got dtype {array.dtype}")
    if array.ndim != 2:
        raise ParameterError(f"{name} must have shape (N, D) (one row per sample), got {array.shape}")
    if array.shape[0] < min_rows or array.shape[1] < 1:
        raise ParameterError(
            f"{name} must have at least {min_rows} rows and 1 column, got shape {array.shape}"
        )
    valid_finite(array, name)
    return array.astype(np.float64, copy=False)


def as_random_source(rng):
    """Turn ``rng`` into a random source for the sampled metric protocols.

    Parameters
    ----------
    rng : None, int, numpy.random.Generator or numpy.random.RandomState
        ``None`` draws unseeded (not reproducible); an int seeds a new
        ``default_rng``; a ``RandomState`` reproduces the reference code's
        ``np.random`` draws exactly.
    """
    if rng is None:
        return np.random.default_rng()
    if isinstance(rng, (np.random.Generator, np.random.RandomState)):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise ParameterError(
        "rng must be None, a numpy.random.Generator, a numpy.random.RandomState or an int seed, "
        f"got {rng!r}"
    )


def valid_int(value, *, name: str, minimum: int = 1, allow_none: bool = False):
    """Check an integer option (``bool`` is refused: ``True`` is not a count).

    >>> valid_int(3, name="jobs")
    3
    >>> valid_int(True, name="jobs")
    Traceback (most recent call last):
    ...
    motionkit.exceptions.ParameterError: jobs must be an integer >= 1, got True
    """
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        none = " or None" if allow_none else ""
        raise ParameterError(f"{name} must be an integer >= {minimum}{none}, got {value!r}")
    return int(value)


def valid_choice(value, choices, *, name: str):
    """Check that ``value`` is one of ``choices`` (a ``Literal`` option's values).

    >>> valid_choice("fact", ("bailando", "fact"), name="protocol")
    'fact'
    >>> valid_choice("x", ("bailando", "fact"), name="protocol")
    Traceback (most recent call last):
    ...
    motionkit.exceptions.ParameterError: protocol must be one of ('bailando', 'fact'), got 'x'
    """
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(f"{name} must be one of {tuple(choices)}, got {value!r}")
    return value


def valid_numeric(array, *, name: str) -> np.ndarray:
    """Check that ``array`` holds real numbers (integer or floating dtype; no bool, object, complex).

    >>> valid_numeric(np.arange(3), name="beats").dtype.kind
    'i'
    """
    array = np.asarray(array)
    if array.dtype == bool or not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise ParameterError(f"{name} must be a numeric array, got dtype {array.dtype}")
    return array


def sha256_file(path) -> str:
    """Hex SHA-256 of a regular file's bytes, read in 1 MiB blocks.

    Opened with :func:`motionkit.io.open_regular_file` (no size limit: the hash
    streams), so a FIFO or ``/dev/zero`` is refused instead of hanging the scan.
    """
    import hashlib
    import sys

    from .io import open_regular_file

    digest = hashlib.sha256()
    with open_regular_file(path, sys.maxsize) as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def default_jobs() -> int:
    """Worker processes used when ``--jobs`` / ``jobs`` is not given: the CPUs this process may run on."""
    import os

    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
