"""Run several ``motionkit`` / ``mcm`` command lines in one subprocess under an address-space limit.

Hostile-input tests need each command in a process whose memory is capped
(``RLIMIT_AS``: a reader that allocates what a file claims gets a
``MemoryError`` there, not the test runner an OOM kill) and under a timeout (a
reader that blocks on a FIFO is stopped).  Starting one interpreter per case
costs seconds of imports, so :func:`run_cases` starts one for a list of cases:
each runs the console entry point in-process with its own stdout / stderr,
under ``SIGALRM``.  Used as a script by :func:`run_cases`; results come back as
JSON (``status`` is the exit status, or ``"timeout"`` / ``"crash"`` with the
traceback in ``stderr``).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import signal
import subprocess
import sys
import traceback

MEMORY_LIMIT = 3 << 30


class _Timeout(BaseException):  # not an Exception: the command cannot swallow it
    pass


def _entry_point(program: str):
    if program == "motionkit":
        from motionkit_cli.main import main
    elif program == "mcm":
        from mcm.cli import main
    else:
        raise ValueError(f"unknown program {program!r}")
    return main


def _run_one(argv: list, timeout: int) -> dict:
    out, err = io.StringIO(), io.StringIO()

    def expire(*_):
        raise _Timeout()

    signal.signal(signal.SIGALRM, expire)
    signal.alarm(timeout)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                _entry_point(argv[0])(argv[1:])
                status = 0
            except SystemExit as exit_:
                status = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    except _Timeout:
        status = "timeout"
    except BaseException:  # noqa: BLE001 - what the test reports
        status = "crash"
        err.write(traceback.format_exc())
    finally:
        signal.alarm(0)
    return {"argv": argv, "status": status, "stdout": out.getvalue(), "stderr": err.getvalue(), "peak_mb": _peak_mb()}


def _peak_mb() -> float:
    """This process's peak resident memory (MiB) since it started its program.

    ``VmHWM`` of the new address space: ``ru_maxrss`` would also count the
    pages of the forked test runner before ``exec`` (Linux keeps that maximum).
    """
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # macOS: bytes there, an upper bound anyway


def _limits(memory: int, file_size):
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        if file_size is not None:  # writes past it fail with EFBIG, as on a full disk (Python ignores SIGXFSZ)
            resource.setrlimit(resource.RLIMIT_FSIZE, (file_size, file_size))

    return apply


def run_cases(cases, *, timeout: int = 60, memory_limit: int = MEMORY_LIMIT, file_size_limit=None, env=None) -> list:
    """Run ``cases`` (lists of str: ``["motionkit", "render", ...]``) in one limited subprocess.

    ``file_size_limit`` (bytes) makes every larger write fail as a full disk does.
    Returns one dict per case: ``status`` (exit status, ``"timeout"`` or
    ``"crash"``), ``stdout``, ``stderr``, ``peak_mb`` (the subprocess's peak
    resident memory so far, MiB: the largest of its cases up to this one).
    """
    environment = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                   **(env or {})}
    request = json.dumps({"cases": [[str(part) for part in case] for case in cases], "timeout": timeout})
    completed = subprocess.run(
        [sys.executable, __file__], input=request, capture_output=True, text=True, env=environment,
        timeout=timeout * len(cases) + 120, preexec_fn=_limits(memory_limit, file_size_limit),
    )
    if completed.returncode != 0:
        raise AssertionError(f"the case runner died ({completed.returncode}): {completed.stderr[-3000:]}")
    return json.loads(completed.stdout.splitlines()[-1])


def one_line_error(result: dict) -> str:
    """The only non-empty stderr line of a failed case (asserting there is exactly one, no traceback)."""
    lines = [line for line in result["stderr"].splitlines() if line.strip()]
    assert result["status"] == 1, result
    assert len(lines) == 1 and "Traceback" not in result["stderr"], result["stderr"]
    return lines[0]


if __name__ == "__main__":
    request = json.loads(sys.stdin.read())
    results = [_run_one(argv, request["timeout"]) for argv in request["cases"]]
    sys.stdout.write("\n" + json.dumps(results) + "\n")
