"""Worker processes for work spread over the cores (Monte Carlo runs, pass reduction).

The pools start their workers from a fork server, never by forking the
caller.  The caller may be a process with threads that are not Python's:
a test or monitoring tool with an rclpy node spinning, whose Fast DDS
threads hold locks.  A plain ``fork`` copies the memory with those locks
held and without the threads that would release them, so a worker can
hang or die at random (``BrokenProcessPool``); Python's documentation of
``multiprocessing`` calls fork with threads unsafe.  The fork server is a
fresh single-threaded process that imports ``preload`` once and forks the
workers from there, so workers start quickly and safely.
"""

from __future__ import annotations

import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor


def process_pool(workers: int, preload: list[str]) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes whose fork server has imported ``preload``.

    Work items and results are pickled both ways, as with any process pool.
    Where there is no fork server (not POSIX), the platform's safe default.
    """
    if sys.platform == "win32" or "forkserver" not in multiprocessing.get_all_start_methods():
        return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(preload)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context)
