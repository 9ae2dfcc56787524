"""File input and output: atomic writes, and bounded readers for hostile input files.

Writes are atomic (temp file in the destination folder + rename), so a file is
either absent or complete.

Reads trust nothing in the file (``docs/threat_model.md``):

- only **regular files** are read (a FIFO, a device such as ``/dev/zero``, a
  socket or a folder is refused before a byte is read; FIFOs are opened
  non-blocking so that they cannot hang the reader);
- a file may hold at most ``max_bytes`` bytes and an array at most
  ``max_frames`` rows (first axis);
- ``.npy`` headers are parsed with :mod:`numpy.lib.format` and checked
  (numeric dtype, claimed size == bytes present, limits) **before** any array
  data is allocated; object, structured and other non-numeric dtypes are
  refused;
- ``.npz`` archives are opened member by member with the same header checks
  (a zip bomb is refused from its header, not after decompressing it); a
  short text member (AMASS's ``gender``) is read with :meth:`CheckedNpz.text`;
- text (CSV, split lists, captions, JSON) is read with :func:`read_text_file`
  / :func:`read_json_file`: a regular file of at most ``max_bytes`` bytes
  (:data:`DEFAULT_MAX_TEXT_BYTES`), decoded as UTF-8 (a leading byte-order
  mark dropped) with an error that names the file;
- decoders that need a file name (ffmpeg, librosa) get it only after
  :func:`check_regular_file`, and decode at most :func:`max_audio_seconds`;
  ``torch.load`` gets a handle from :func:`open_regular_file`.

Limits
------
``max_bytes`` defaults to :data:`DEFAULT_MAX_INPUT_BYTES` (1 GiB) and
``max_frames`` to :data:`DEFAULT_MAX_FRAMES` (360 000 frames: 100 min at
60 FPS).  Raise them per call with the keyword arguments, or for a whole run
(the converters' worker processes included) with the environment variables
``MOTIONKIT_MAX_INPUT_BYTES`` and ``MOTIONKIT_MAX_FRAMES``; text files have their
own, smaller limit (``MOTIONKIT_MAX_TEXT_BYTES``, default 64 MiB: a text file is
decoded and split in memory, several times its size).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import stat
import tempfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .exceptions import MotionkitError, ParameterError

__all__ = [
    "DEFAULT_MAX_INPUT_BYTES",
    "DEFAULT_MAX_FRAMES",
    "InputFileError",
    "OutputFileError",
    "atomic_write",
    "atomic_output",
    "NpyHeader",
    "CheckedNpz",
    "check_numeric_dtype",
    "check_frames",
    "max_input_bytes",
    "max_input_frames",
    "max_text_bytes",
    "max_audio_seconds",
    "DEFAULT_MAX_TEXT_BYTES",
    "DEFAULT_MAX_AUDIO_SECONDS",
    "open_regular_file",
    "check_regular_file",
    "read_regular_file",
    "read_text_bytes",
    "read_text_file",
    "read_json_file",
    "read_npy_header",
    "load_npy",
    "load_npz",
    "save_npy",
    "save_text",
    "save_json",
]

#: Largest input file read by default (bytes); env ``MOTIONKIT_MAX_INPUT_BYTES``.
DEFAULT_MAX_INPUT_BYTES = 1 << 30
#: Largest number of frames (rows of an array's first axis) accepted by default;
#: env ``MOTIONKIT_MAX_FRAMES``.
DEFAULT_MAX_FRAMES = 360_000
#: Largest text file (CSV, split list, caption, JSON) read by default (bytes);
#: env ``MOTIONKIT_MAX_TEXT_BYTES``.  HumanML3D's index.csv is 2 MB, a manifest
#: of 30 000 clips about 5 MB.
DEFAULT_MAX_TEXT_BYTES = 64 << 20
#: Longest audio track decoded whole (seconds); env ``MOTIONKIT_MAX_AUDIO_SECONDS``.  A
#: compressed file holds hours of silence in kilobytes (2 h of 8-kHz FLAC: 737 kB; 2.5 GB peak when
#: ``render --music`` decoded it whole at 44.1 kHz before issue 21).
DEFAULT_MAX_AUDIO_SECONDS = 1800
_NUMERIC_KINDS = "biufc"
_BYTES_ENV = "MOTIONKIT_MAX_INPUT_BYTES"
_TEXT_ENV = "MOTIONKIT_MAX_TEXT_BYTES"


class InputFileError(ParameterError):
    """An input file is not a regular file, exceeds a size limit, or is malformed (the message names it)."""


class OutputFileError(MotionkitError, OSError):
    """An output file cannot be written (read-only file system, no space, ...); the message names it.

    An :class:`OSError` too, so callers that handle I/O errors keep working,
    and a :class:`~motionkit.MotionkitError`, so the command line prints one line.
    """

    def __str__(self) -> str:  # the message, without OSError's "[Errno N]" prefix
        return str(self.strerror)


def _output_error(path, error: OSError) -> OutputFileError:
    return OutputFileError(error.errno, f"cannot write {path}: {error.strerror or error}")


# --------------------------------------------------------------------------- limits


def _limit(value, env: str, default: int, what: str) -> int:
    source = f"environment variable {env}"
    if value is None:
        value = os.environ.get(env)
        if value in (None, ""):
            return default
    else:
        source = what
    try:
        number = int(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{source} must be a positive integer, got {value!r}") from None
    if isinstance(value, bool) or number < 1:
        raise ParameterError(f"{source} must be a positive integer, got {value!r}")
    return number


def max_input_bytes(value=None) -> int:
    """The byte limit in force: ``value``, else ``$MOTIONKIT_MAX_INPUT_BYTES``, else the default."""
    return _limit(value, "MOTIONKIT_MAX_INPUT_BYTES", DEFAULT_MAX_INPUT_BYTES, "max_bytes")


def max_input_frames(value=None) -> int:
    """The frame limit in force: ``value``, else ``$MOTIONKIT_MAX_FRAMES``, else the default."""
    return _limit(value, "MOTIONKIT_MAX_FRAMES", DEFAULT_MAX_FRAMES, "max_frames")


def max_audio_seconds(value=None) -> int:
    """The audio-duration limit in force: ``value``, else ``$MOTIONKIT_MAX_AUDIO_SECONDS``, else the default."""
    return _limit(value, "MOTIONKIT_MAX_AUDIO_SECONDS", DEFAULT_MAX_AUDIO_SECONDS, "max_seconds")


def max_text_bytes(value=None) -> int:
    """The text-file limit in force: ``value``, else ``$MOTIONKIT_MAX_TEXT_BYTES``, else the default."""
    return _limit(value, _TEXT_ENV, DEFAULT_MAX_TEXT_BYTES, "max_bytes")


def check_frames(num_frames: int, source, max_frames=None) -> None:
    """Raise :class:`InputFileError` if ``num_frames`` exceeds the frame limit."""
    limit = max_input_frames(max_frames)
    if num_frames > limit:
        raise InputFileError(
            f"{source}: claims {num_frames} frames, more than the limit of {limit} "
            "(raise it with max_frames= or MOTIONKIT_MAX_FRAMES)"
        )


def check_numeric_dtype(dtype, source) -> np.dtype:
    """Return ``dtype`` if it is plain bool / int / uint / float / complex, else raise.

    Object dtypes, structured (void) dtypes, sub-array dtypes, strings, dates
    and zero-size items are refused: only plain numbers are ever read.
    """
    if not isinstance(dtype, np.dtype):
        raise InputFileError(f"{source}: expected a numeric array, got {type(dtype).__name__}")
    if (
        dtype.kind not in _NUMERIC_KINDS
        or dtype.hasobject
        or dtype.fields is not None
        or dtype.subdtype is not None
        or dtype.itemsize == 0
    ):
        raise InputFileError(
            f"{source}: holds dtype {dtype.str!r}; expected a numeric array "
            "(bool, int, float or complex; object and structured arrays are refused)"
        )
    return dtype


# --------------------------------------------------------------------------- regular files


def open_regular_file(path, max_bytes=None, *, _env: str = _BYTES_ENV):
    """Open ``path`` for binary reading if it is a regular file of at most ``max_bytes`` bytes.

    Symbolic links are followed (datasets are often linked in), but what they
    point to must be a regular file.  FIFOs are opened non-blocking, so a FIFO
    without a writer is refused instead of hanging the reader.

    Returns
    -------
    file object
        Opened ``"rb"``; close it (use ``with``).

    Raises
    ------
    OSError
        The file cannot be opened (missing, permission denied).
    InputFileError
        It is not a regular file or is larger than the limit.
    """
    limit = max_input_bytes(max_bytes) if _env == _BYTES_ENV else max_text_bytes(max_bytes)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_BINARY", 0)
    fd = os.open(path, flags)
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputFileError(f"{path}: not a regular file ({_file_kind(info.st_mode)}); refused")
        if info.st_size > limit:
            raise InputFileError(
                f"{path}: {info.st_size} bytes, more than the limit of {limit} "
                f"(raise it with max_bytes= or {_env})"
            )
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def check_regular_file(path, max_bytes=None) -> int:
    """Size in bytes of ``path`` if :func:`open_regular_file` accepts it (else its error).

    For decoders that open the file themselves by name (ffmpeg, librosa):
    they would block on a FIFO or read ``/dev/zero`` forever.
    """
    with open_regular_file(path, max_bytes) as handle:
        return os.fstat(handle.fileno()).st_size


def _file_kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a plain file"


def read_regular_file(path, max_bytes=None, *, _env: str = _BYTES_ENV) -> bytes:
    """All bytes of a regular file of at most ``max_bytes`` bytes (see :func:`open_regular_file`)."""
    limit = max_input_bytes(max_bytes) if _env == _BYTES_ENV else max_text_bytes(max_bytes)
    with open_regular_file(path, limit, _env=_env) as handle:
        data = handle.read(limit + 1)
    if len(data) > limit:  # it grew after the size check
        raise InputFileError(f"{path}: more than the limit of {limit} bytes")
    return data


def read_text_bytes(path, *, max_bytes=None) -> bytes:
    """The bytes of a text file, with the checks and the limit of :func:`read_text_file` but not decoded
    (for readers that decode themselves: UTF-16 TextGrids, lenient list readers)."""
    return read_regular_file(path, max_bytes, _env=_TEXT_ENV)


def read_text_file(path, *, max_bytes=None) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` bytes (default 64 MiB).

    A leading UTF-8 byte-order mark (what spreadsheet programs put in front of
    a CSV) is dropped; line endings are kept as stored.

    Raises
    ------
    OSError
        The file cannot be opened (missing, permission denied).
    InputFileError
        Not a regular file, larger than the limit (``MOTIONKIT_MAX_TEXT_BYTES``),
        or not UTF-8 (the message gives the offset of the first bad byte).
    """
    data = read_text_bytes(path, max_bytes=max_bytes)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise InputFileError(f"{path}: not UTF-8 text (byte {error.start}: {error.reason})") from None


def read_json_file(path, *, max_bytes=None):
    """The JSON value of a UTF-8 text file (:func:`read_text_file`'s checks and limit).

    Raises
    ------
    OSError
        The file cannot be opened.
    InputFileError
        As :func:`read_text_file`, or not valid JSON, or nested too deeply
        for the parser.
    """
    text = read_text_file(path, max_bytes=max_bytes)
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise InputFileError(f"{path}: not valid JSON ({error})") from None
    except RecursionError:
        raise InputFileError(f"{path}: JSON nested too deeply to read") from None


# --------------------------------------------------------------------------- .npy


@dataclass(frozen=True)
class NpyHeader:
    """What a ``.npy`` header claims, checked against the limits.

    Attributes
    ----------
    shape : tuple of int
    dtype : numpy.dtype
        Always a plain numeric dtype.
    fortran_order : bool
    data_offset : int
        Bytes before the array data.
    nbytes : int
        Bytes of array data the header claims.
    """

    shape: tuple
    dtype: np.dtype
    fortran_order: bool
    data_offset: int
    nbytes: int


def _parse_npy_header(
    handle, source, *, data_bytes=None, max_bytes=None, max_frames=None, allow_object=False, text_bytes=0
) -> NpyHeader:
    """Header of the ``.npy`` stream ``handle`` (positioned at its start), checked.

    ``allow_object`` lets a plain object dtype through unchecked (its payload
    is a pickle that the caller reads with the restricted unpickler);
    ``text_bytes > 0`` lets a plain string dtype (``U`` / ``S``) of at most
    that many bytes through (reading one needs no pickle).
    """
    from numpy.lib import format as npy_format

    start = handle.tell() if handle.seekable() else 0
    try:
        version = npy_format.read_magic(handle)
        if version == (1, 0):
            shape, fortran_order, dtype = npy_format.read_array_header_1_0(handle)
        elif version == (2, 0):
            shape, fortran_order, dtype = npy_format.read_array_header_2_0(handle)
        else:  # 3.0 only exists for structured dtypes with non-latin-1 names
            raise ValueError(f"unsupported .npy format version {version}")
    except (ValueError, SyntaxError, EOFError, UnicodeDecodeError) as error:
        raise InputFileError(f"{source}: not a valid .npy file ({error})") from None
    # numpy's header reader accepts negative dimensions; an even number of them gives a positive
    # byte count that the size checks below would let through.
    if any(dimension < 0 for dimension in shape):
        raise InputFileError(f"{source}: not a valid .npy file (header claims shape {tuple(shape)})")
    offset = (handle.tell() - start) if handle.seekable() else None
    if allow_object and dtype == np.dtype(object):
        return NpyHeader(tuple(shape), dtype, bool(fortran_order), offset or 0, 0)
    nbytes = math.prod(shape) * dtype.itemsize
    if text_bytes and dtype.kind in "US" and dtype.fields is None and dtype.subdtype is None:
        if nbytes > text_bytes:
            raise InputFileError(f"{source}: a text member of {nbytes} bytes, more than the {text_bytes} expected")
        limit = text_bytes
    else:
        check_numeric_dtype(dtype, source)
        limit = max_input_bytes(max_bytes)
    if nbytes > limit:
        raise InputFileError(
            f"{source}: header claims shape {shape} ({nbytes} bytes), more than the limit of {limit} "
            "(raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)"
        )
    if shape:
        check_frames(shape[0], source, max_frames)
    if data_bytes is not None and offset is not None and data_bytes - offset != nbytes:
        raise InputFileError(
            f"{source}: header claims shape {shape} of {dtype.str} ({nbytes} bytes) "
            f"but the file holds {data_bytes - offset} bytes of data (truncated or corrupt)"
        )
    return NpyHeader(tuple(shape), dtype, bool(fortran_order), offset or 0, nbytes)


def read_npy_header(path, *, max_bytes=None, max_frames=None) -> NpyHeader:
    """Read and check the header of the ``.npy`` file ``path`` without reading its data.

    Raises
    ------
    InputFileError
        Not a regular file, not a ``.npy`` file, a non-numeric dtype, a claimed
        size over a limit, or a claimed size that the file does not hold.
    OSError
        The file cannot be opened.
    """
    with open_regular_file(path, max_bytes) as handle:
        size = os.fstat(handle.fileno()).st_size
        return _parse_npy_header(handle, path, data_bytes=size, max_bytes=max_bytes, max_frames=max_frames)


def load_npy(path, *, max_bytes=None, max_frames=None) -> np.ndarray:
    """Load a numeric ``.npy`` array from a regular file, header checked first.

    Parameters
    ----------
    path : str or os.PathLike
    max_bytes : int, optional
        Largest file accepted (default :data:`DEFAULT_MAX_INPUT_BYTES` or
        ``$MOTIONKIT_MAX_INPUT_BYTES``).
    max_frames : int, optional
        Largest first axis accepted (default :data:`DEFAULT_MAX_FRAMES` or
        ``$MOTIONKIT_MAX_FRAMES``).

    Returns
    -------
    np.ndarray
        Never an object array (pickles are never loaded).

    Raises
    ------
    InputFileError, OSError
        As :func:`read_npy_header`.
    """
    from numpy.lib import format as npy_format

    with open_regular_file(path, max_bytes) as handle:
        size = os.fstat(handle.fileno()).st_size
        _parse_npy_header(handle, path, data_bytes=size, max_bytes=max_bytes, max_frames=max_frames)
        handle.seek(0)
        try:
            return npy_format.read_array(handle, allow_pickle=False)
        except ValueError as error:
            raise InputFileError(f"{path}: not a valid .npy file ({error})") from None


# --------------------------------------------------------------------------- .npz


class CheckedNpz:
    """A ``.npz`` archive whose members are checked from their headers before their data is read.

    Use :func:`load_npz`.  Behaves like the read-only part of
    :class:`numpy.lib.npyio.NpzFile`: ``files``, ``in``, ``archive[key]`` and
    ``with``.  The bytes read from all members together are bounded by
    ``max_bytes``.
    """

    def __init__(self, source, *, name: str, max_bytes=None, max_frames=None):
        self._name = name
        self._max_bytes = max_input_bytes(max_bytes)
        self._max_frames = max_input_frames(max_frames)
        self._budget = self._max_bytes
        try:
            self._zip = zipfile.ZipFile(source)
        except (zipfile.BadZipFile, ValueError, EOFError, NotImplementedError) as error:
            raise InputFileError(f"{name}: not a valid .npz archive ({error})") from None
        names = self._zip.namelist()
        if len(names) != len(set(names)):
            self._zip.close()
            raise InputFileError(f"{name}: the archive lists a member name twice; refused")
        self.files = [member[: -len(".npy")] for member in names if member.endswith(".npy")]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        self._zip.close()

    def __contains__(self, key) -> bool:
        return key in self.files

    def _member(self, key: str):
        if key not in self.files:
            raise KeyError(f"{key} is not a member of {self._name}")
        info = self._zip.getinfo(key + ".npy")
        source = f"{self._name}[{key}]"
        if info.file_size > self._budget:
            raise InputFileError(
                f"{source}: {info.file_size} uncompressed bytes, more than the {self._max_bytes}-byte limit "
                "(raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)"
            )
        return info, source

    def header(self, key: str, *, allow_object: bool = False):
        """The checked :class:`NpyHeader` of member ``key``.

        ``allow_object`` lets a plain object dtype through (``header.dtype``
        is then ``object``; read it with :meth:`pickled_payload`).
        """
        info, source = self._member(key)
        try:
            with self._zip.open(info) as member:
                return _parse_npy_header(
                    member,
                    source,
                    data_bytes=info.file_size,
                    max_bytes=self._budget,
                    max_frames=self._max_frames,
                    allow_object=allow_object,
                )
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, NotImplementedError) as error:
            raise InputFileError(f"{source}: unreadable member ({error})") from None

    def __getitem__(self, key: str) -> np.ndarray:
        return self._read(key, self.header(key))

    def _read(self, key: str, header: NpyHeader) -> np.ndarray:
        from numpy.lib import format as npy_format

        info, source = self._member(key)
        try:
            with self._zip.open(info) as member:
                array = npy_format.read_array(member, allow_pickle=False)
        except (ValueError, zipfile.BadZipFile, zlib.error, EOFError, OSError) as error:
            raise InputFileError(f"{source}: unreadable member ({error})") from None
        self._budget -= header.nbytes
        return array

    def text(self, key: str, *, max_bytes: int = 1024):
        """The one string of a short text member (a ``str`` or ``bytes`` array of size 1).

        AMASS stores ``gender`` so (``'female'`` as ``<U6``, or ``b'female'``
        as ``|S6`` in older files).  Only plain string dtypes of at most
        ``max_bytes`` bytes are read; anything else is an :class:`InputFileError`.

        Returns
        -------
        str or bytes
            As stored.
        """
        info, source = self._member(key)
        try:
            with self._zip.open(info) as member:
                header = _parse_npy_header(member, source, data_bytes=info.file_size, text_bytes=max_bytes)
        except (zipfile.BadZipFile, EOFError, OSError, NotImplementedError) as error:
            raise InputFileError(f"{source}: unreadable member ({error})") from None
        if header.dtype.kind not in "US" or math.prod(header.shape) != 1:
            raise InputFileError(
                f"{source}: expected one string, got dtype {header.dtype.str!r} of shape {header.shape}")
        return self._read(key, header).reshape(()).item()

    def pickled_payload(self, key: str) -> bytes:
        """The raw bytes after the header of an object member (to unpickle with a restricted unpickler)."""
        from numpy.lib import format as npy_format

        info, source = self._member(key)
        with self._zip.open(info) as member:
            try:
                version = npy_format.read_magic(member)
                reader = npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0
                reader(member)
                payload = member.read(self._budget + 1)
            except (ValueError, SyntaxError, zipfile.BadZipFile, zlib.error, EOFError, OSError) as error:
                raise InputFileError(f"{source}: unreadable member ({error})") from None
        if len(payload) > self._budget:
            raise InputFileError(f"{source}: more than the {self._max_bytes}-byte limit")
        self._budget -= len(payload)
        return payload


def load_npz(source, *, name=None, max_bytes=None, max_frames=None) -> CheckedNpz:
    """Open a ``.npz`` archive (a path to a regular file, bytes or a binary file) for checked reading.

    Parameters
    ----------
    source : str, os.PathLike, bytes or binary file
    name : str, optional
        What error messages call the archive (default: the path).
    max_bytes, max_frames : int, optional
        As :func:`load_npy`; ``max_bytes`` bounds the file and the bytes of all
        members read together.

    Returns
    -------
    CheckedNpz
    """
    import io

    if isinstance(source, (bytes, bytearray, memoryview)):
        return CheckedNpz(io.BytesIO(bytes(source)), name=name or "<bytes>", max_bytes=max_bytes,
                          max_frames=max_frames)
    if hasattr(source, "read"):
        return CheckedNpz(source, name=name or "<stream>", max_bytes=max_bytes, max_frames=max_frames)
    handle = open_regular_file(source, max_bytes)
    try:
        return CheckedNpz(handle, name=name or str(source), max_bytes=max_bytes, max_frames=max_frames)
    except BaseException:
        handle.close()
        raise


# --------------------------------------------------------------------------- writes


def _temporary_beside(path: Path, *, prefix: str, suffix: str) -> tuple:
    """``(fd, name)`` of a new temporary file in ``path``'s folder (created if needed).

    Beside the destination, so that the final rename never crosses a file-system
    boundary (rename is atomic only then).
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
    except OSError as error:
        raise _output_error(path, error) from None


def atomic_write(path, write) -> None:
    """Write ``path`` atomically: ``write(binary_handle)`` into a temporary file beside it, fsync, rename.

    Raises
    ------
    OutputFileError
        The folder or the file cannot be written.
    """
    path = Path(path)
    fd, tmp = _temporary_beside(path, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as error:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(error, OSError) and not isinstance(error, MotionkitError):
            raise _output_error(path, error) from None
        raise


@contextlib.contextmanager
def atomic_output(path):
    """Yield a temporary path with ``path``'s suffix in its folder; rename it to ``path`` on success.

    For writers that need a file name (ffmpeg, matplotlib).  Refuses to write
    through a symbolic link or over something that is not a regular file.

    Raises
    ------
    OutputFileError
        The folder or the file cannot be written.
    """
    path = Path(path)
    if path.is_symlink():
        raise ParameterError(f"{path} is a symbolic link; refusing to write through it")
    if path.exists() and not path.is_file():
        raise ParameterError(f"{path} exists and is not a regular file")
    fd, tmp = _temporary_beside(path, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would hide a report from its readers
        os.replace(tmp, path)
    except OSError as error:
        if isinstance(error, MotionkitError):
            raise
        raise _output_error(path, error) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def save_npy(path, array: np.ndarray) -> None:
    """Save ``array`` to ``path`` (``.npy``) atomically."""
    array = np.asarray(array)
    atomic_write(Path(path), lambda handle: np.save(handle, array, allow_pickle=False))


def save_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write(Path(path), lambda handle: handle.write(text.encode("utf-8")))


def save_json(path, obj) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    save_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")
