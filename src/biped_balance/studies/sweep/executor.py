"""Where a study's tasks run: this process, or a Dask distributed cluster with a bounded number in flight.

``local`` runs the tasks one after another in this process; each already uses
every core through the compiled kernel's threads.  ``dask`` sends them to a
Dask cluster (the address of a running scheduler, or a
``distributed.LocalCluster`` started here): the argument every task shares
(a sweep's spec) is scattered to the workers once, and at most
:attr:`Executor.max_in_flight` tasks are submitted at a time, topped up as
results arrive, so that a sweep of 10^5+ chunks holds a bounded number of
futures and results in memory.  A task whose worker dies is rescheduled by
Dask on another worker (up to ``distributed.scheduler.allowed-failures``);
its result still arrives once.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Literal, TypeVar

from biped_balance.studies.sweep.spec import SpecError

__all__ = ["EXECUTORS", "Executor", "ExecutorError", "ExecutorKind", "ExtraMissing"]

ExecutorKind = Literal["local", "dask"]
EXECUTORS: tuple[ExecutorKind, ...] = ("local", "dask")
IN_FLIGHT_PER_WORKER = 3
"""Tasks kept in flight per worker thread: enough to hide the round trip, few enough to bound memory."""

S = TypeVar("S")
R = TypeVar("R")


class ExtraMissing(ImportError):
    """An optional dependency is not installed (the message names the extra)."""


class ExecutorError(RuntimeError):
    """The executor cannot start (e.g. no Dask scheduler at the address)."""


class Executor:
    """Where tasks run: this process (``local``) or a Dask cluster (``dask``), open across calls.

    Use as a context manager; a LocalCluster started here is closed on exit.

    Parameters
    ----------
    kind : {"local", "dask"}
    scheduler : str, optional
        ``tcp://host:port`` of a running Dask scheduler (``dask`` only); default: start a LocalCluster.
    workers : int, optional
        LocalCluster worker processes (``dask`` only); default min(4, cores).
    in_flight : int, optional
        Most tasks submitted and not yet returned (``dask`` only); default
        :data:`IN_FLIGHT_PER_WORKER` x the cluster's worker threads.
    """

    def __init__(
        self,
        kind: str = "local",
        *,
        scheduler: str | None = None,
        workers: int | None = None,
        in_flight: int | None = None,
    ) -> None:
        if kind not in EXECUTORS:
            raise SpecError(f"executor must be one of {', '.join(EXECUTORS)} (got {kind!r})")
        if scheduler is not None and kind != "dask":
            raise SpecError("a scheduler address needs --executor dask")
        if workers is not None and workers < 1:
            raise SpecError(f"workers must be >= 1 (got {workers})")
        if workers is not None and kind != "dask":
            raise SpecError("a number of workers needs --executor dask (local runs use every core)")
        if in_flight is not None and in_flight < 1:
            raise SpecError(f"in_flight must be >= 1 (got {in_flight})")
        self.kind = kind
        self.scheduler = scheduler
        self.workers = workers
        self.in_flight = in_flight
        self._client: Any = None
        self._cluster: Any = None

    def __enter__(self) -> Executor:
        if self.kind == "dask":
            self._connect()
        return self

    def _connect(self) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ExtraMissing("the dask executor needs the [dask] extra: pip install 'biped-balance[dask]'") from None
        if self.scheduler is None:
            self._cluster = LocalCluster(
                n_workers=self.workers or max(1, min(4, os.cpu_count() or 1)),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
        try:
            self._client = Client(self._cluster if self._cluster is not None else self.scheduler, timeout="30s")
        except (OSError, ValueError, TimeoutError) as exc:
            if self._cluster is not None:
                self._cluster.close()
            raise ExecutorError(f"cannot connect to the Dask scheduler {self.scheduler!r}: {exc}") from None

    def __exit__(self, *exc: object) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    @property
    def max_in_flight(self) -> int:
        """Most tasks in flight at once (1 for ``local``)."""
        if self._client is None:
            return 1
        if self.in_flight is not None:
            return self.in_flight
        threads = sum(self._client.nthreads().values())
        return IN_FLIGHT_PER_WORKER * max(1, threads)

    def stream(
        self, fn: Callable[..., R], shared: S, args: Iterable[tuple[Any, ...]]
    ) -> Iterator[tuple[int, R | Exception]]:
        """``(index, fn(shared, *args[index]))`` as tasks finish; a task that raised yields its exception.

        ``args`` is consumed lazily (at most :attr:`max_in_flight` ahead of the
        results), and ``shared`` is sent to each worker once.

        Parameters
        ----------
        fn : callable
            The task: ``fn(shared, *a)`` (picklable for ``dask``).
        shared : object
            The first argument of every task.
        args : iterable of tuple
            The other arguments of each task.

        Yields
        ------
        index : int
            The task's position in ``args``.
        result : object or Exception
            What the task returned, or the exception it raised.
        """
        if self._client is None:
            for i, a in enumerate(args):
                try:
                    yield i, fn(shared, *a)
                except Exception as exc:  # the caller decides; the other tasks go on
                    yield i, exc
            return
        yield from self._stream_dask(fn, shared, args)

    def _stream_dask(
        self, fn: Callable[..., R], shared: S, args: Iterable[tuple[Any, ...]]
    ) -> Iterator[tuple[int, R | Exception]]:
        from distributed import as_completed

        client = self._client
        bound = self.max_in_flight
        # hash=False: a fresh key per call, so a finished stream's release cannot drop another's copy
        # in a list: scatter would take a dict for several named values
        [data] = client.scatter([shared], broadcast=True, hash=False)
        todo = enumerate(args)
        index: dict[str, int] = {}
        running = as_completed(loop=client.loop)

        def submit_next() -> None:
            for i, a in todo:
                future = client.submit(fn, data, *a, pure=False)
                index[future.key] = i
                running.add(future)
                return

        for _ in range(bound):
            submit_next()
        try:
            for future in running:
                i = index.pop(future.key)
                try:
                    result: R | Exception = future.result()
                except Exception as exc:
                    result = exc
                future.release()
                submit_next()  # before handing the result over: the workers stay busy meanwhile
                yield i, result
        finally:
            for future in list(running.futures):
                future.cancel()
            data.release()

    def map(self, fn: Callable[..., R], shared: S, args: Iterable[tuple[Any, ...]]) -> list[R]:
        """``[fn(shared, *a) for a in args]`` on the executor, in order; re-raises the first failure.

        Parameters
        ----------
        fn : callable
            The task: ``fn(shared, *a)`` (picklable for ``dask``).
        shared : object
            The first argument of every task.
        args : iterable of tuple
            The other arguments of each task.

        Returns
        -------
        list
            The tasks' results in the order of ``args``.
        """
        out: dict[int, R] = {}
        for i, result in self.stream(fn, shared, args):
            if isinstance(result, Exception):
                raise result
            out[i] = result
        return [out[i] for i in range(len(out))]
