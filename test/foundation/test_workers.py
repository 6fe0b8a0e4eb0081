"""Worker pools never fork the caller (which may have Fast DDS threads holding locks)."""

from __future__ import annotations

import os
import threading

from hga_pointing.workers import process_pool


def _parent_and_threads(_: int) -> tuple[int, int]:
    return os.getppid(), threading.active_count()


def test_workers_come_from_a_fork_server_not_from_the_threaded_caller() -> None:
    stop = threading.Event()
    busy = threading.Thread(target=stop.wait, daemon=True)  # the caller has another thread, like a spinning node
    busy.start()
    try:
        with process_pool(2, ["hga_pointing.workers"]) as pool:
            results = list(pool.map(_parent_and_threads, range(4)))
    finally:
        stop.set()
    parents = {parent for parent, _ in results}
    assert os.getpid() not in parents, "a worker was forked from the calling process"
    assert len(parents) == 1, parents  # one fork server started them all
    assert all(threads == 1 for _, threads in results), results
