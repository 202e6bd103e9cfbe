"""Where the bench's many independent jobs run: one place for campaigns and calibration sweeps.

Two executors behind one interface (:class:`Executor`):

- :class:`LocalPool` (the default): ``concurrent.futures.ProcessPoolExecutor`` on this machine; one
  worker runs the jobs in this process, one after the other.
- :class:`DaskExecutor` (optional extra ``cluster``: ``pip install .[cluster]``): Dask distributed.
  ``local:N`` starts a ``LocalCluster`` of N single-threaded worker processes, every server bound to
  127.0.0.1 and the dashboard off; ``tcp://HOST:8786`` (or ``tls://``) connects to an existing scheduler,
  whose workers must have this package installed (jobs are module-level functions, pickled by
  reference).

A job is ``fn(arg)`` with ``fn`` a module-level function; jobs must not rely on a shared file
system (a Dask worker may be another machine): they take their inputs in ``arg`` and return their
results. :meth:`Executor.run` yields an :class:`Outcome` per job as jobs finish (in any order), with
the job's value or its one-line error (an exception of ``fn``, a worker that died); a failed job
never stops the others. Ctrl-C (or SIGTERM under ``hil``) cancels the jobs not started yet and ends
the local workers at once (their jobs' results are lost; jobs write nothing themselves).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from common.failure import one_line

__all__ = ["DaskExecutor", "Executor", "ExecutorError", "LocalPool", "Outcome", "make_executor"]

#: The most workers a local pool or a ``local:N`` cluster may have.
MAX_WORKERS = 256
_DASK_LOCAL = re.compile(r"local:(\d+)")
_DASK_ADDRESS = re.compile(r"(tcp|tls)://[^\s:/]+:\d{1,5}")
DASK_FORMS = "local:N (N workers on this machine) or tcp://HOST:PORT (an existing scheduler)"


class ExecutorError(ValueError):
    """A bad executor choice (``--workers``, ``--dask``) or a missing extra; one line for the user."""


@dataclass(frozen=True)
class Outcome:
    """One finished job: its ``key``, and its ``value`` or its one-line ``error``."""

    key: Any
    value: Any = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {one_line(exc)}"


class Executor:
    """Runs ``fn(arg)`` for each ``(key, arg)`` of ``jobs``; see the module docstring."""

    #: how many jobs run at once
    workers: int = 1

    def run(self, fn: Callable[[Any], Any], jobs: Sequence[tuple[Any, Any]]) -> Iterator[Outcome]:
        raise NotImplementedError

    def describe(self) -> str:
        raise NotImplementedError

    def close(self) -> None:
        """Release the workers (a ``local:N`` cluster is stopped; a remote scheduler is left running)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class LocalPool(Executor):
    """A process pool of ``workers`` on this machine (default ``os.cpu_count()``); 1: in this process."""

    def __init__(self, workers: int | None = None) -> None:
        n = workers if workers is not None else (os.cpu_count() or 1)
        if not 1 <= n <= MAX_WORKERS:
            raise ExecutorError(f"--workers: expected 1..{MAX_WORKERS}, got {n}")
        self.workers = n

    def describe(self) -> str:
        return "this process" if self.workers == 1 else f"a local process pool of {self.workers} workers"

    def run(self, fn: Callable[[Any], Any], jobs: Sequence[tuple[Any, Any]]) -> Iterator[Outcome]:
        if self.workers == 1 or len(jobs) <= 1:
            for key, arg in jobs:
                try:
                    value = fn(arg)
                except Exception as exc:
                    yield Outcome(key, error=_error_text(exc))
                else:
                    yield Outcome(key, value)
            return
        with cf.ProcessPoolExecutor(max_workers=min(self.workers, len(jobs))) as pool:
            futures = {pool.submit(fn, arg): key for key, arg in jobs}
            try:
                for fut in cf.as_completed(futures):
                    exc = fut.exception()
                    yield Outcome(futures[fut], error=_error_text(exc)) if exc else Outcome(
                        futures[fut], fut.result()
                    )
            except KeyboardInterrupt:  # Ctrl-C or SIGTERM: stop now; what runs is lost, not half-written
                _stop_workers(pool)
                raise
            except BaseException:  # the caller stopped iterating: nothing new starts, running jobs finish
                pool.shutdown(wait=False, cancel_futures=True)
                raise


def _stop_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the worker processes (a job's result is returned, never
    written by the worker, so nothing is left half-done)."""
    processes = list(getattr(pool, "_processes", {}).values())  # no public API before Python 3.14
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.kill()  # SIGKILL: a pool worker inherits the signal handlers and would go on


class DaskExecutor(Executor):
    """Dask distributed: ``local:N`` (a LocalCluster on 127.0.0.1, no dashboard) or a scheduler address."""

    def __init__(self, spec: str) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ExecutorError(
                f"--dask {spec}: needs Dask distributed, the optional extra 'cluster' "
                "(pip install '.[cluster]')"
            ) from None
        self.spec = spec
        self._cluster = None
        local = _DASK_LOCAL.fullmatch(spec)
        if local:
            n = int(local.group(1))
            if not 1 <= n <= MAX_WORKERS:
                raise ExecutorError(f"--dask {spec}: expected local:1..local:{MAX_WORKERS} workers")
            self._cluster = LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=None, worker_dashboard_address=None,
            )  # fmt: skip
            self._client = Client(self._cluster)
        elif _DASK_ADDRESS.fullmatch(spec):
            try:
                self._client = Client(spec, timeout="10s")
            except OSError as exc:
                problem = f"no Dask scheduler answers there: {one_line(exc)}"
                raise ExecutorError(f"--dask {spec}: {problem}") from None
        else:
            raise ExecutorError(f"--dask: expected {DASK_FORMS}, got {spec!r}")
        workers = self._client.scheduler_info().get("workers", {})
        self.workers = sum(int(w.get("nthreads", 1)) for w in workers.values()) or 1

    def describe(self) -> str:
        where = "a Dask LocalCluster on 127.0.0.1" if self._cluster is not None else f"Dask at {self.spec}"
        return f"{where} ({self.workers} worker threads)"

    def run(self, fn: Callable[[Any], Any], jobs: Sequence[tuple[Any, Any]]) -> Iterator[Outcome]:
        from distributed import as_completed

        futures = {self._client.submit(fn, arg, pure=False): key for key, arg in jobs}
        try:
            for fut in as_completed(list(futures)):
                key = futures[fut]
                if fut.status == "finished":
                    yield Outcome(key, fut.result())
                else:
                    exc = fut.exception()
                    yield Outcome(key, error=_error_text(exc) if exc else f"dask job {fut.status}")
                fut.release()
        except BaseException:
            self._client.cancel(list(futures))
            raise

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(*, workers: int | None = None, dask: str | None = None) -> Executor:
    """The executor the options name: ``dask`` (see :class:`DaskExecutor`) or a local pool of ``workers``.

    :raises ExecutorError: both given, a bad value, or Dask not installed.
    """
    if dask is not None:
        if workers is not None:
            raise ExecutorError("--workers and --dask: give one (a Dask cluster has its own workers)")
        return DaskExecutor(dask)
    return LocalPool(workers)
