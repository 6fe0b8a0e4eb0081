"""The life of a node's process: start, spin, stop (every executable's ``main``).

:func:`run_node` initialises rclpy, builds the node, spins it and stops it cleanly on
SIGINT/SIGTERM, also while it starts; :data:`STACKS_SIGNAL` writes every thread's stack to
the node's log; the middleware's teardown runs under a watchdog (:data:`TEARDOWN_TIMEOUT_S`).
"""

from __future__ import annotations

import argparse
import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

from hga_pointing.ros_env import (
    EXECUTORS,
    PARENT_PID_VAR,
    ensure_loopback_dds,
    exit_with_parent,
    native_stacks,
    stop_on_sigint,
)


def make_executor(kind: str, node: Any = None) -> Any:
    """auto | single | multi | events.

    ``auto`` (the default) gives rclpy's EventsExecutor to a node that says it can run on it
    (``events_executor_ok``: the lockstep participants and the lockstep clock) and the
    SingleThreadedExecutor to the others.  The EventsExecutor takes in several times more
    messages per second, and a lockstep step is a few messages per node; but in rclpy 9.1.2
    it does not fire sim-time (/clock) timers, which the free-running nodes step on, and it
    fails ("null argument to internal routine") on a subscription whose callback takes the
    message info, which the recorder's does (it keeps each message's publisher and sequence
    number).
    """
    if kind == "auto":
        kind = "events" if getattr(node, "events_executor_ok", False) else "single"
    if kind == "single":
        return SingleThreadedExecutor()
    if kind == "multi":
        return MultiThreadedExecutor(num_threads=2)
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    raise ValueError(f"--executor must be single, multi or events, got {kind!r}")


STACKS_SIGNAL = signal.SIGUSR1
"""Every node writes the stack of each of its threads to its log on this signal: a launcher
sends it to a node that does not stop in time, before it kills it, so the log says where it hung."""


SPIN_WAKE_S = 0.5
"""The longest an idle node waits before it looks again whether it was asked to stop."""

TEARDOWN_TIMEOUT_S = 8.0
"""Wall time the middleware's share of a stop (``destroy_node``, the context's shutdown) may
take once the node has closed everything it owns.  Past it the node says so in its log, with
its Python and native stacks, and exits without waiting longer: nothing of its own is open."""

TEARDOWN_GDB_TIMEOUT_S = 8.0
"""The most the native-stack dump of a hung teardown may take (gdb attaching to the node)."""


class _TeardownWatchdog:
    """Bounds the middleware's teardown of a node that has already closed its own work.

    The teardown below rclpy (rcl, the rmw, Fast DDS) has been seen to block for ever, rarely,
    when every node of the graph stops at once: the Python stack then ends in
    ``destroy_node``'s call into rcl.  A stop must not hang on it: the node's files and
    state were closed before, and the stacks in the log say where it waited."""

    def __init__(self, name: str, timeout_s: float = TEARDOWN_TIMEOUT_S) -> None:
        self._name = name
        self._timeout_s = timeout_s
        self._timer = threading.Timer(timeout_s, self._expired)
        self._timer.daemon = True

    def __enter__(self) -> _TeardownWatchdog:
        self._timer.start()
        return self

    def __exit__(self, *_: object) -> None:
        self._timer.cancel()

    def _expired(self) -> None:
        print(f"[{self._name}] the middleware's teardown (destroy_node, rcl shutdown) has not returned "
              f"within {self._timeout_s:g} s of the node closing its own work; its stacks follow, "
              "then it exits without waiting longer (nothing it wrote is left open)", file=sys.stderr, flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        native = native_stacks(os.getpid(), timeout_s=TEARDOWN_GDB_TIMEOUT_S)
        if native:
            print(f"[{self._name}] native stacks:\n{native}", file=sys.stderr, flush=True)
        os._exit(0)


def run_node(factory: Callable[[], Node], argv: list[str] | None = None) -> int:
    """``main`` of every executable: init, spin, and stop cleanly on SIGINT/SIGTERM.

    Returns 0 on a clean stop, 2 when the node refused its configuration
    (the reason is logged, naming the parameter or file).  :data:`STACKS_SIGNAL`
    writes every thread's stack to stderr (the node's log) at any time.
    """
    stop_on_sigint()
    faulthandler.register(STACKS_SIGNAL, all_threads=True, chain=False)
    faulthandler.enable(all_threads=True)  # a crash (SIGSEGV, SIGABRT, ...) writes every thread's stack to the log
    ensure_loopback_dds()
    args = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--executor", default="auto", choices=EXECUTORS)
    known, rest = parser.parse_known_args(args[1:])
    terms: list[float] = []
    interrupts: list[float] = []
    initialised: list[bool] = []

    # Both handlers are installed before rclpy.init, whose own handlers (they shut the context
    # down, from rclpy's signal thread) call them after theirs.  Once rclpy runs they only
    # remember the signal: the executor then leaves spin() at a point of its own choosing.  A
    # KeyboardInterrupt raised at whatever bytecode the main thread is at could land inside the
    # executor's wait, between entering an entity's handle and registering its exit, and leave
    # the handle marked in use: rclpy then defers its destruction past destroy_node, for ever.
    def _on_sigint(*_: object) -> None:
        interrupts.append(time.monotonic())
        if not initialised or len(interrupts) > 1:
            # Before rclpy (nothing to clean up yet), or a second Ctrl-C: interrupt a stuck stop.
            raise KeyboardInterrupt

    def _on_sigterm(*_: object) -> None:
        # Like Ctrl-C, except that a second SIGTERM must not break the shutdown: the
        # parent-death signal (exit_with_parent) comes once per thread of a SIGKILLed launcher.
        terms.append(time.monotonic())
        if not initialised and len(terms) == 1:
            raise KeyboardInterrupt

    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
    signal.signal(signal.SIGTERM, _on_sigterm)
    rclpy.init(args=[args[0], *rest])
    initialised.append(True)
    name = getattr(factory, "__name__", "node")
    node = None
    executor = None
    try:
        try:
            if not exit_with_parent():
                print(f"[{name}] its launcher (pid {os.environ[PARENT_PID_VAR]}) has exited; not starting",
                      file=sys.stderr, flush=True)
                return 0
            node = factory()
        except KeyboardInterrupt:
            return 0  # SIGINT/SIGTERM while starting: nothing to stop yet
        except Exception as exc:  # noqa: BLE001 - any refusal at start is reported, not a traceback
            if not rclpy.ok():
                # A stop signal shut the context down while the node was being built
                # (its endpoints then fail with "context is invalid"): a clean stop.
                print(f"[{name}] stopped while starting", file=sys.stderr, flush=True)
                return 0
            print(f"[{name}] refused to start: {exc}", file=sys.stderr, flush=True)
            return 2
        # A stop signal that came while the node was being built has shut the context down
        # (rclpy's handler): nothing ran yet, and an executor cannot be made on that context.
        if not rclpy.ok():
            return 0
        try:
            executor = make_executor(known.executor, node)
            executor.add_node(node)
        except RuntimeError:
            if rclpy.ok():
                raise
            return 0  # the same, a moment later
        try:
            # Not executor.spin(), which leaves its wait only when something wakes it: on a
            # signal, rclpy's signal thread triggers a guard condition and shuts the context
            # down, two steps.  A wait woken between them finds the context still up and waits
            # again, and a node with no wall-time timer (its sim-time timers stop with the
            # clock) then never stops: dss14_agc was seen running 30 s after its SIGTERM, its
            # log silent.  A bounded wait and the handlers' own record of the signal end the
            # spin whatever the order.
            while rclpy.ok() and not terms and not interrupts:
                executor.spin_once(timeout_sec=SPIN_WAKE_S)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except RuntimeError:
            # A take or a publish that the stop's context shutdown cut off is a clean stop;
            # anything else is not.  (The KeyboardInterrupt of a second Ctrl-C, raised inside
            # pybind11's message conversion, comes out as "Unable to convert call argument".)
            if rclpy.ok() and not terms and not interrupts:
                raise
        return 0
    finally:
        if executor is not None:
            # Before the node goes: a spin stopped by a signal inside a callback leaves the
            # executor's wait generator suspended with the node's entity handles held, and
            # destroy_node then waits on them.  shutdown() drops that generator.
            try:
                if executor.shutdown(timeout_sec=5.0) is False:
                    print(f"[{name}] the executor was still spinning 5 s into its shutdown", file=sys.stderr,
                          flush=True)
            except Exception as exc:  # noqa: BLE001 - reported, and the stop goes on
                # Named in the log: rclpy's EventsExecutor aborts the process when it is destroyed
                # with entity callbacks still registered, which a shutdown cut short leaves.
                print(f"[{name}] executor shutdown: {exc!r}", file=sys.stderr, flush=True)
        if node is not None:
            leave = getattr(node, "leave_lockstep", None)
            if callable(leave):
                try:
                    leave()
                except Exception:  # noqa: BLE001 - a context already shut down: the clock sees the node go
                    pass
            close = getattr(node, "close", None)
            if callable(close):
                close()
        with _TeardownWatchdog(name):
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()


def wait_until(predicate: Callable[[], bool], node: Node, timeout_s: float) -> bool:
    """Spin ``node`` until ``predicate`` holds or ``timeout_s`` of wall time passes."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        rclpy.spin_once(node, timeout_sec=0.05)
    return predicate()
