"""Where runs execute: in this process, a local process pool, or a Dask cluster.

Every executor maps a :data:`~hilbench.experiments.tasks.RunFunction` over tasks and yields
records as they complete; :func:`run_tasks` puts them back in task-index order. Each task
carries its own seed (in its scenario), so the records are the same whatever the executor and
the number of workers; only wall-clock values (``solver_ms``) differ between runs.

* :class:`InProcessExecutor` (``--workers 1``): a plain loop, easiest to debug and profile.
* :class:`LocalExecutor`: :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn``
  start method (no fork of a process that has threads, e.g. rich's progress refresher);
  the pool is created once and reused by every :func:`run_tasks` call (a PSO iteration).
* :class:`DaskExecutor` (``--executor dask://HOST:PORT``): a ``dask.distributed.Client``; the
  workers must have hilbench installed and see the scenario files at the same paths.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from types import TracebackType
from typing import Any, Protocol, Self

from hilbench.errors import ConfigError
from hilbench.experiments.tasks import RunFunction, RunRecord, RunTask

__all__ = [
    "DaskExecutor",
    "Executor",
    "InProcessExecutor",
    "LocalExecutor",
    "make_executor",
    "run_tasks",
]


class Executor(Protocol):
    """Runs tasks somewhere; yields records in completion order."""

    name: str

    def map_unordered(self, fn: RunFunction, tasks: Sequence[RunTask]) -> Iterator[RunRecord]:
        """Run ``fn`` on every task and yield each record as soon as it is done."""
        ...

    def close(self) -> None:
        """Release workers (idempotent)."""
        ...


class _Closing:
    def close(self) -> None:  # pragma: no cover - overridden
        pass

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


class InProcessExecutor(_Closing):
    """Runs every task in this process, one after the other."""

    name = "in-process"

    def map_unordered(self, fn: RunFunction, tasks: Sequence[RunTask]) -> Iterator[RunRecord]:
        for task in tasks:
            yield fn(task)


class LocalExecutor(_Closing):
    """A pool of ``workers`` local processes (default: every core)."""

    def __init__(self, workers: int | None = None) -> None:
        n = (os.cpu_count() or 1) if workers is None else workers
        if n < 1:
            raise ConfigError(f"--workers: expected an integer >= 1, got {n}")
        self.workers = n
        self.name = f"local pool, {n} workers"
        self._pool: ProcessPoolExecutor | None = None

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            ctx = multiprocessing.get_context("spawn")
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx)
        return self._pool

    def map_unordered(self, fn: RunFunction, tasks: Sequence[RunTask]) -> Iterator[RunRecord]:
        pool = self._get_pool()
        pending: set[Future[RunRecord]] = {pool.submit(fn, t) for t in tasks}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
        finally:
            for fut in pending:
                fut.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor(_Closing):
    """Tasks on a dask.distributed cluster: an address (``tcp://host:port``) or a Client.

    A client this class created is closed by :meth:`close`; one passed in is left open.
    """

    def __init__(self, address: str | None = None, *, client: Any = None) -> None:
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise ConfigError(
                "--executor dask://...: dask.distributed is not installed "
                "(pip install 'hilbench[experiments]')"
            ) from exc
        if client is None and address is None:
            raise ConfigError("DaskExecutor: give a scheduler address or a Client")
        self._own = client is None
        if client is None:
            try:
                client = Client(address, timeout="10s")  # type: ignore[no-untyped-call]
            except OSError as exc:
                raise ConfigError(
                    f"--executor: cannot reach the Dask scheduler at {address}: {exc}"
                ) from None
        self._client: Any = client
        self.name = f"dask {address or client.scheduler.address}"

    def map_unordered(self, fn: RunFunction, tasks: Sequence[RunTask]) -> Iterator[RunRecord]:
        from distributed import as_completed

        futures = self._client.map(fn, list(tasks), pure=False)
        try:
            for fut in as_completed(futures):  # type: ignore[no-untyped-call]
                yield fut.result()
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        if self._own and self._client is not None:
            self._client.close()
        self._client = None


def make_executor(
    spec: str, workers: int | None
) -> InProcessExecutor | LocalExecutor | DaskExecutor:
    """``local`` (with ``workers``; 1 = in-process) or ``dask://HOST:PORT``."""
    if spec == "local":
        if workers is not None and workers < 1:
            raise ConfigError(f"--workers: expected an integer >= 1, got {workers}")
        return InProcessExecutor() if workers == 1 else LocalExecutor(workers)
    if spec.startswith("dask://"):
        hostport = spec.removeprefix("dask://")
        host, sep, port = hostport.rpartition(":")
        if not (sep and host and port.isdigit()):
            raise ConfigError(f"--executor: expected dask://HOST:PORT, got {spec!r}")
        return DaskExecutor(f"tcp://{hostport}")
    raise ConfigError(f"--executor: expected 'local' or 'dask://HOST:PORT', got {spec!r}")


def run_tasks(
    fn: RunFunction,
    tasks: Sequence[RunTask],
    executor: Executor,
    *,
    on_record: Callable[[RunRecord], None] | None = None,
) -> list[RunRecord]:
    """Run every task; return the records ordered by task index (``on_record`` per record)."""
    indices = [t.index for t in tasks]
    if len(set(indices)) != len(indices):
        raise ConfigError("run_tasks: task indices must be unique")
    out: dict[int, RunRecord] = {}
    for rec in executor.map_unordered(fn, tasks):
        out[rec.index] = rec
        if on_record is not None:
            on_record(rec)
    return [out[i] for i in sorted(out)]


class _Labelled(Protocol):
    """A planned run: its task and the labels of its row (compare's and sweep's runs)."""

    @property
    def task(self) -> RunTask: ...

    def labels(self) -> dict[str, object]: ...


def run_rows(
    fn: RunFunction,
    runs: Sequence[_Labelled],
    executor: Executor,
    out_dir: Path,
    *,
    on_record: Callable[[RunRecord], None] | None = None,
) -> list[dict[str, object]]:
    """Run every planned run; one row per run: its labels, ``steps``, ``run_dir`` (relative
    to ``out_dir``, None when not kept) and ``metrics``, in plan order."""
    records = run_tasks(fn, [r.task for r in runs], executor, on_record=on_record)
    rows: list[dict[str, object]] = []
    for run, rec in zip(runs, records, strict=True):
        row = run.labels()
        rel = None if rec.out_dir is None else os.path.relpath(rec.out_dir, out_dir)
        row.update(steps=rec.steps, run_dir=rel, metrics=rec.metrics)
        rows.append(row)
    return rows
