"""Worker pools never fork a caller that may have Fast DDS threads holding locks."""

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


def test_a_tool_may_have_its_workers_forked_from_itself_only_where_that_is_safe() -> None:
    import multiprocessing
    import subprocess
    import sys

    # In a fresh single-threaded interpreter without rclpy: workers are forks of it.
    code = ("import os\nfrom hga_pointing.workers import process_pool, fork_is_safe\nassert fork_is_safe()\n"
            "with process_pool(2, [], inherit=True) as pool:\n"
            "    parents = {pool.submit(os.getppid).result() for _ in range(4)}\n"
            "assert parents == {os.getpid()}, parents\nprint('forked')\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "forked", done.stdout + done.stderr
    # Here (pytest, with another thread running): never a fork of the caller, whatever is asked.
    stop = threading.Event()
    busy = threading.Thread(target=stop.wait, daemon=True)
    busy.start()
    try:
        assert "fork" in multiprocessing.get_all_start_methods()
        from hga_pointing.workers import fork_is_safe

        assert not fork_is_safe()
        with process_pool(2, ["hga_pointing.workers"], inherit=True) as pool:
            results = list(pool.map(_parent_and_threads, range(2)))
    finally:
        stop.set()
    assert os.getpid() not in {parent for parent, _ in results}
