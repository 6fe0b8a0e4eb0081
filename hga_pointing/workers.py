"""Worker processes for work spread over the cores (Monte Carlo runs, pass reduction).

By default the pools start their workers from a fork server, never by
forking the caller.  The caller may be a process with threads that are not
Python's: a test or monitoring tool with an rclpy node spinning, whose Fast
DDS threads hold locks.  A plain ``fork`` copies the memory with those
locks held and without the threads that would release them, so a worker
can hang or die at random (``BrokenProcessPool``); Python's documentation
of ``multiprocessing`` calls fork with threads unsafe.  The fork server is
a fresh single-threaded process that imports ``preload`` once and forks the
workers from there, so workers start quickly and safely.

A command-line tool that has imported what its workers need can ask for
workers forked from itself (``inherit=True``): they start with its imports
and its state at no cost, instead of after the fork server's own imports
(about a second for the estimator's, most of ``hga-reduce``'s start-up).
It gets them only where forking is safe: no Python thread but the main one
and no rclpy loaded in the process (so no DDS threads); else a fork server.
"""

from __future__ import annotations

import multiprocessing
import sys
import threading
from concurrent.futures import ProcessPoolExecutor


def fork_is_safe() -> bool:
    """True when this process may fork its workers: POSIX, only the main thread, and no rclpy
    (whose DDS participants run threads Python does not list)."""
    return ("fork" in multiprocessing.get_all_start_methods() and sys.platform != "win32"
            and threading.active_count() == 1 and "rclpy" not in sys.modules)


def process_pool(workers: int, preload: list[str], inherit: bool = False) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes whose fork server has imported ``preload``.

    With ``inherit`` and where :func:`fork_is_safe`, the workers are forks
    of this process instead.  Work items and results are pickled both ways,
    as with any process pool.  Where there is no fork server (not POSIX),
    the platform's safe default.
    """
    if inherit and fork_is_safe():
        return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork"))
    if sys.platform == "win32" or "forkserver" not in multiprocessing.get_all_start_methods():
        return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(preload)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context)
