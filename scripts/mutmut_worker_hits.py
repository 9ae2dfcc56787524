"""pytest plugin for mutmut's stats run: credit a test with the functions it reaches in worker processes.

mutmut learns which test reaches which function in one "stats" run of the test
files: every mutated function's trampoline records its name in a set of the
pytest process, and after each test mutmut moves that set onto the test.  A
function that only runs in a worker process (``motionkit.parallel.map_jobs``
forks its pool from the test) records its name in the worker's copy of that
set, which is lost when the worker exits; mutmut then reports the function's
mutants as "no tests" and never runs them, although the workers of a mutant
run do execute the mutant (they inherit mutmut's active mutant through the
fork, or through ``MUTANT_UNDER_TEST`` when spawned).

This plugin, loaded by ``scripts/mutation.py`` (``-p mutmut_worker_hits``),
does nothing outside the stats run.  In it, a trampoline hit in any process
other than the pytest process is appended to a file, and before mutmut's own
teardown hook credits the finished test, the names in that file are added to
mutmut's set, so the test is credited with what its workers ran.
"""

from __future__ import annotations

import os
import tempfile

import pytest

#: File the worker processes append their hits to (inherited through the environment).
HITS_ENV = "MOTIONKIT_MUTMUT_WORKER_HITS"

_main_pid: int | None = None


def _stats_run() -> bool:
    try:
        from mutmut.mutation import trampoline
    except ImportError:  # pragma: no cover - only loaded under mutmut
        return False
    return trampoline.get_mutant_under_test() == "stats"


def pytest_configure(config) -> None:
    global _main_pid
    if not _stats_run():
        return
    from mutmut.mutation import trampoline

    handle, path = tempfile.mkstemp(prefix="mutmut-worker-hits-", suffix=".txt")
    os.close(handle)
    os.environ[HITS_ENV] = path
    _main_pid = os.getpid()
    record_here = trampoline.record_trampoline_hit

    def record(name: str, caller: str | None = None) -> None:
        if os.getpid() == _main_pid:
            record_here(name, caller=caller)
            return
        # A worker process: one short line per hit, appended (O_APPEND keeps lines whole).
        with open(os.environ[HITS_ENV], "a", encoding="utf-8") as hits:
            hits.write(name + "\n")

    trampoline.record_trampoline_hit = record


def _take_worker_hits() -> set[str]:
    path = os.environ.get(HITS_ENV)
    if _main_pid is None or not path or not os.path.exists(path):
        return set()
    with open(path, "r+", encoding="utf-8") as hits:
        names = {line.strip() for line in hits if line.strip()}
        hits.seek(0)
        hits.truncate()
    return names


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_teardown(item, nextitem) -> None:
    names = _take_worker_hits()
    if names:
        from mutmut.state import state

        state()._stats.update(names)


def pytest_unconfigure(config) -> None:
    path = os.environ.pop(HITS_ENV, None) if _main_pid is not None else None
    if path and os.path.exists(path):
        os.unlink(path)
