"""core.studies.figure_imports: the figures' import begins once a worker has no task left, not before."""

from __future__ import annotations

import subprocess
import sys

from core.studies.figure_imports import FIGURE_MODULES, FigureImports
from core.studies.runner import make_chunks


def test_begins_once_fewer_chunks_are_unfinished_than_workers():
    keys = list(range(6))
    assert make_chunks(keys, 2, 2) == [[0, 1], [2, 3], [4, 5]]  # the chunks the runner makes of them
    early = FigureImports(keys, 2, 2)
    for key in (4, 0, 1):  # a chunk and half of another: every worker still has a chunk to step
        early.finished(key)
        assert not early.begun
    early.finished(5)  # two chunks done, one left for two workers: one idles
    assert early.begun
    early.wait()


def test_one_run_a_task_begins_with_the_last_run_in_flight_on_one_worker():
    early = FigureImports(["a", "b", "c"], 1, 2)
    early.finished("b")
    assert not early.begun  # "a" and "c" in flight on the two workers
    early.finished("a")
    assert early.begun
    early.wait()


def test_at_once_and_fewer_runs_than_workers_begin_at_once():
    assert FigureImports(list(range(10)), 5, 2, at_once=True).begun  # the runs step elsewhere (Dask)
    assert FigureImports([0], 1, 2).begun  # one run on two workers: one idles from the start
    assert not FigureImports(list(range(4)), 2, 2).begun


def test_the_modules_are_imported_when_it_has_waited():
    code = (
        "import sys\n"
        "from core.studies.figure_imports import FIGURE_MODULES, FigureImports\n"
        "assert not any(m in sys.modules for m in FIGURE_MODULES)\n"
        "early = FigureImports([0, 1], 1, 2)\n"
        "early.finished(0)\n"
        "early.wait()\n"
        "print(all(m in sys.modules for m in FIGURE_MODULES))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "True", done.stderr
    assert FIGURE_MODULES == ("matplotlib.figure", "matplotlib.backends.backend_agg")
