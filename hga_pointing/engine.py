"""Many independent runs of one function, on Dask: this machine's cores or a cluster.

Monte Carlo campaigns are independent of one another, and a design study needs
thousands of them.  :func:`run_all` sends them to a ``dask.distributed``
scheduler and brings the outcomes back in the order of the items, whatever order
the workers finish in:

- by default a ``LocalCluster`` of one single-threaded worker process per usable
  core, every port of it (scheduler, workers, the scheduler's HTTP endpoint, on a
  free port) on the loopback interface: nothing listens beyond this machine;
- with a scheduler address (``tcp://host:8786``), or the ``DASK_SCHEDULER_ADDRESS``
  environment variable, the workers of that cluster;
- with one worker and no scheduler, in this process: no cluster at all.

The engine decides only *where* a run goes, never what it computes.  A run's
inputs are its item (for a Monte Carlo run, its number: the seed derives from the
campaign seed and that number alone), so a cluster gives the outcomes of a
single-process run.  Before any run is sent to a cluster, every worker's copy of
``hga_pointing`` is compared with this process's (:func:`code_fingerprint`), and
a worker with other code is refused by name.

A run that raises is kept as a :class:`RunOutcome` with its error and traceback,
never dropped; so is a run whose worker died (Dask's ``KilledWorker``).  A tqdm
bar on standard error follows the runs as they finish.
"""

from __future__ import annotations

import hashlib
import logging
import os
import sys
import traceback
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hga_pointing.errors import HgaError

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
"""Environment variable naming the scheduler when no address is passed (Dask's own name)."""
CONNECT_TIMEOUT_S = 30.0
"""Wall seconds to reach a scheduler before giving up."""


class EngineError(HgaError):
    """The runs could not be placed: no scheduler at the address, or workers with other code."""


@dataclass(frozen=True)
class Engine:
    """Where the runs go.

    Attributes:
        scheduler: address of a running scheduler, or None for this machine.
        workers: worker processes of the LocalCluster (no scheduler); 1 runs in
            this process.  With a scheduler, the cluster's own workers are used.
        from_env: the scheduler address came from :data:`SCHEDULER_ENV`.
    """

    scheduler: str | None
    workers: int
    from_env: bool = False

    @property
    def in_process(self) -> bool:
        """The runs go through a plain loop in this process."""
        return self.scheduler is None and self.workers == 1

    def describe(self) -> dict[str, Any]:
        """The engine as a JSON object (kept apart from the results: it does not change them)."""
        kind = "in-process" if self.in_process else ("scheduler" if self.scheduler else "local-cluster")
        return {"kind": kind, "scheduler": self.scheduler, "workers": None if self.scheduler else self.workers}


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def resolve_engine(scheduler: str | None = None, workers: int | None = None) -> Engine:
    """The engine for an explicit address, else :data:`SCHEDULER_ENV`, else this machine.

    Raises:
        EngineError: for a worker count below 1 or an empty address.
    """
    from_env = False
    if scheduler is None and os.environ.get(SCHEDULER_ENV):
        scheduler, from_env = os.environ[SCHEDULER_ENV], True
    if scheduler is not None:
        scheduler = scheduler.strip()
        if not scheduler:
            raise EngineError("scheduler address is empty (expected tcp://host:8786)")
        if "://" not in scheduler:
            scheduler = "tcp://" + scheduler
    if workers is not None and workers < 1:
        raise EngineError(f"workers must be at least 1, got {workers}")
    return Engine(scheduler, workers or usable_cores(), from_env)


@dataclass(frozen=True)
class RunOutcome:
    """One run: its value, or why it has none.

    Attributes:
        index: position of the item in the list given to :func:`run_all`.
        value: what the function returned (None when it failed).
        error: ``"ExceptionType: message"`` when it failed, else None.
        traceback: the formatted traceback of the failure (the worker's, where it ran there).
    """

    index: int
    value: Any = None
    error: str | None = None
    traceback: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _guarded(fn: Callable[[Any, Any], Any], shared: Any, item: Any, index: int) -> RunOutcome:
    """Call ``fn(shared, item)`` and keep an exception as the outcome, with its traceback."""
    try:
        return RunOutcome(index, fn(shared, item))
    except Exception as exc:  # noqa: BLE001 - a failed run is kept, whatever it raised
        return RunOutcome(index, None, f"{type(exc).__name__}: {exc}", traceback.format_exc())


def code_fingerprint() -> str:
    """SHA-256 over the source of the ``hga_pointing`` package this process imports.

    Two processes with the same fingerprint run the same code, so a run gives the
    same outcome on either.
    """
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def _progress_bar(total: int, label: str, progress: bool | None) -> Any:
    from tqdm import tqdm

    # disable=None: a bar on a terminal, none in a log; True/False force it.
    return tqdm(total=total, desc=label, unit="run", file=sys.stderr, disable=None if progress is None
                else not progress, dynamic_ncols=True)


class Session:
    """An engine held open for several batches of runs (a planner's rounds of candidates).

    ``with Session(engine) as session: session.run_all(...)``: the LocalCluster (or
    the connection to the scheduler) is made once, its workers checked once, and
    closed at the end.  In process, nothing is started.
    """

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self._cluster: Any = None
        self._client: Any = None
        self.address: str | None = None

    def __enter__(self) -> Session:
        if self.engine.in_process:
            return self
        from distributed import Client, LocalCluster

        if self.engine.scheduler is None:
            self._cluster = LocalCluster(n_workers=self.engine.workers, threads_per_worker=1, processes=True,
                                         host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                         silence_logs=logging.WARNING)
            self.address = self._cluster.scheduler_address
        else:
            self.address = self.engine.scheduler
        try:
            try:
                self._client = Client(self.address, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                where = f"{self.address} (from {SCHEDULER_ENV})" if self.engine.from_env else self.address
                raise EngineError(f"no Dask scheduler answered at {where} within {CONNECT_TIMEOUT_S:.0f} s: "
                                  f"{exc}") from None
            _check_workers(self._client, self.address)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc_info: object) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def run_all(self, fn: Callable[[Any, Any], Any], items: Sequence[Any], *, shared: Any = None,
                label: str = "runs", progress: bool | None = None) -> list[RunOutcome]:
        """``fn(shared, item)`` for every item; outcomes in the items' order (see :func:`run_all`)."""
        bar = _progress_bar(len(items), label, progress)
        try:
            if self._client is None:
                outcomes = []
                for index, item in enumerate(items):
                    outcomes.append(_guarded(fn, shared, item, index))
                    bar.update(1)
                return outcomes
            return self._run_on_dask(fn, items, shared, label, bar)
        finally:
            bar.close()

    def _run_on_dask(self, fn: Callable[[Any, Any], Any], items: Sequence[Any], shared: Any, label: str,
                     bar: Any) -> list[RunOutcome]:
        from distributed import as_completed

        client = self._client
        token = uuid.uuid4().hex[:8]
        # One object under a key of its own: scattering the tuple itself would send its items
        # apart under content-hash keys, which a second batch re-uses while the first one's are
        # being released ("failed to acquire keys").
        shared_future = client.scatter([shared], broadcast=True, hash=False)[0] if shared is not None else None
        futures = {client.submit(_guarded, fn, shared_future, item, index, key=f"{label}-{token}-{index}",
                                 pure=False): index for index, item in enumerate(items)}
        outcomes: dict[int, RunOutcome] = {}
        for future in as_completed(futures):
            index = futures[future]
            if future.status == "finished":
                outcomes[index] = future.result()
            elif future.status == "error":  # the task never returned: its worker died
                failure = future.exception()
                outcomes[index] = RunOutcome(index, None, f"{type(failure).__name__}: {failure}",
                                             "".join(traceback.format_tb(future.traceback())))
            else:  # cancelled (the scheduler went away, or a client cancelled it)
                outcomes[index] = RunOutcome(index, None, f"{future.status}: the task ended without a result "
                                             f"(key {future.key})", None)
            bar.update(1)
        return [outcomes[index] for index in range(len(items))]


def run_all(fn: Callable[[Any, Any], Any], items: Sequence[Any], engine: Engine, *, shared: Any = None,
            label: str = "runs", progress: bool | None = None) -> list[RunOutcome]:
    """``fn(shared, item)`` for every item, on ``engine``; outcomes in the items' order.

    ``fn`` must be importable by the workers (a module-level function of
    ``hga_pointing``) and its arguments and value picklable.  ``shared`` is sent
    to each worker once.  One batch: :class:`Session` keeps the engine open for several.

    Raises:
        EngineError: the scheduler cannot be reached, or a worker runs other code.
    """
    with Session(engine) as session:
        return session.run_all(fn, items, shared=shared, label=label, progress=progress)


def _check_workers(client: Any, address: str) -> None:
    """Refuse a cluster with no worker, or with a worker whose hga_pointing differs from ours."""
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except TimeoutError:
        raise EngineError(f"the Dask scheduler at {address} has no worker after {CONNECT_TIMEOUT_S:.0f} s: "
                          f"start some with 'dask worker {address}'") from None
    mine = code_fingerprint()
    try:
        theirs = client.run(code_fingerprint)
    except ImportError as exc:
        raise EngineError(f"workers of {address} cannot import hga_pointing ({exc}): install it there") from None
    other = sorted(worker for worker, fingerprint in theirs.items() if fingerprint != mine)
    if other:
        raise EngineError(f"workers of {address} run other hga_pointing code than this process "
                          f"(source SHA-256 {mine[:12]}): {', '.join(other)}; install the same commit there")
