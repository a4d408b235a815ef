"""One interface to run independent tasks: in this process, a local process pool, or Dask.

An :class:`Executor` offers ``submit(fn, arg)`` returning a future (``result()``, ``cancel()``),
``wait_first(futures)`` returning ``(done, not_done)`` as soon as one is done, and ``close()``;
the line runner (:mod:`track_twin.scenario.line_run`) uses nothing else, so the same run goes
on one core, on ``N`` local processes or on a Dask cluster.  ``fn`` must be a module-level
function and ``arg`` picklable (they travel to other processes).

* :class:`SerialExecutor`: runs each task when submitted (a failure is kept in its future).
* :class:`PoolExecutor`: N worker processes started from a ``forkserver`` (or ``spawn``)
  context — no fork of a parent that may hold threads or a ROS context; a worker that dies
  fails only its own task and is replaced.
* :class:`DaskExecutor`: ``dask.distributed`` — a ``LocalCluster`` of N one-thread worker
  processes, or an existing scheduler by address, reached within a connect timeout.  Dask is
  the optional extra ``track_twin[cluster]``; without it, one line says so.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
from typing import Any, Callable, Iterable

from ..core.errors import InputError

__all__ = ["DaskExecutor", "Executor", "PoolExecutor", "SerialExecutor", "WorkerLost", "make_executor"]

#: seconds to reach an existing Dask scheduler before giving up
CONNECT_TIMEOUT_S = 5.0

#: one BLAS/OpenMP thread per worker process: a section is single-threaded work, and N workers
#: each starting a thread per core would oversubscribe the cores (Dask's nannies set the same)
ONE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _start_forkserver_one_thread() -> None:
    """Start the forkserver, if not running yet, with one BLAS thread in its environment.

    The forkserver imports the parent's ``__main__`` (and so numpy) before it forks any
    worker, so the variables must be in its environment when it starts; the parent's own
    environment is put back at once (its numpy has read it already).
    """
    from multiprocessing import forkserver

    saved = {k: os.environ.get(k) for k in ONE_THREAD_ENV}
    os.environ.update({k: v for k, v in ONE_THREAD_ENV.items() if saved[k] is None})
    try:
        forkserver.ensure_running()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)


class Executor:
    """The interface: ``submit``, ``wait_first``, ``close`` (and a context manager)."""

    name = "executor"
    workers = 1

    def submit(self, fn: Callable[[Any], Any], arg: Any):  # pragma: no cover - interface
        raise NotImplementedError

    def wait_first(self, futures: Iterable) -> tuple[set, set]:
        """Block until at least one of ``futures`` is done: ``(done, not_done)``."""
        done, not_done = cf.wait(set(futures), return_when=cf.FIRST_COMPLETED)
        return set(done), set(not_done)

    def close(self) -> None:
        pass

    def describe(self) -> str:
        return f"{self.name}, {self.workers} worker{'s' if self.workers != 1 else ''}"

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SerialExecutor(Executor):
    """Every task in this process, when it is submitted."""

    name = "serial"

    def submit(self, fn, arg):
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(arg))
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 - kept in the future, reported by the runner
            fut.set_exception(exc)
        return fut


class WorkerLost(RuntimeError):
    """The process running a task died (killed, out of memory, crashed) before it answered."""


def _worker_main(conn) -> None:
    """A pool worker: run ``(fn, arg)`` messages one at a time, answer ``(ok, value)``; ``None``
    ends it.  Ctrl-C is the parent's to handle (it ends the workers), not each worker's."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.update(ONE_THREAD_ENV)
    while True:
        try:
            msg = conn.recv()
        except EOFError:  # the parent is gone
            return
        if msg is None:
            return
        fn, arg = msg
        try:
            answer = (True, fn(arg))
        except BaseException as exc:  # noqa: BLE001 - sent to the parent, which reports it
            answer = (False, exc)
        try:
            conn.send(answer)
        except Exception as exc:  # noqa: BLE001 - an answer that does not pickle
            conn.send((False, RuntimeError(f"the task's answer could not be sent back: {exc!r}")))


class _Worker:
    def __init__(self, ctx):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.future: cf.Future | None = None


class PoolExecutor(Executor):
    """``workers`` local processes (``forkserver``, or ``spawn`` where there is none), one task
    at a time each.

    Unlike ``concurrent.futures.ProcessPoolExecutor``, whose every pending future fails when one
    worker dies, a worker that dies (``kill -9``, out of memory) fails only the task it was
    running, with :class:`WorkerLost`, and is replaced by a new process: the line runner
    retries that one section, as on Dask.
    """

    name = "process pool"

    def __init__(self, workers: int, context: str = "forkserver"):
        import collections
        import threading

        if context not in ("forkserver", "spawn"):
            raise InputError(f"process context must be forkserver or spawn, got {context!r}")
        if context not in multiprocessing.get_all_start_methods():
            context = "spawn"
        self.workers = int(workers)
        if context == "forkserver":
            _start_forkserver_one_thread()
        self._ctx = multiprocessing.get_context(context)
        self._queue: collections.deque = collections.deque()
        self._lock = threading.Lock()
        self._wake_r, self._wake_w = os.pipe()
        self._closing = False
        self.replaced = 0  # workers that died and were replaced
        self._workers = [_Worker(self._ctx) for _ in range(self.workers)]
        self._thread = threading.Thread(target=self._manage, name="track-twin pool", daemon=True)
        self._thread.start()

    @property
    def pids(self) -> list[int]:
        """Process ids of the current workers."""
        return [w.proc.pid for w in self._workers]

    def busy_pids(self) -> list[int]:
        """Process ids of the workers running a task now."""
        return [w.proc.pid for w in self._workers if w.future is not None]

    def submit(self, fn, arg):
        fut: cf.Future = cf.Future()
        with self._lock:
            if self._closing:
                raise RuntimeError("the pool is closed")
            self._queue.append((fut, fn, arg))
        os.write(self._wake_w, b"x")
        return fut

    def _dispatch(self) -> None:
        for w in self._workers:
            while w.future is None:
                with self._lock:
                    if not self._queue:
                        return
                    fut, fn, arg = self._queue.popleft()
                if not fut.set_running_or_notify_cancel():
                    continue  # cancelled while queued
                try:
                    w.conn.send((fn, arg))
                except Exception as exc:  # noqa: BLE001 - an argument that does not pickle, a dead pipe
                    fut.set_exception(exc)
                    continue
                w.future = fut

    def _manage(self) -> None:
        from multiprocessing.connection import wait

        while True:
            with self._lock:
                if self._closing:
                    return
            self._dispatch()
            ready = set(wait([self._wake_r] + [w.conn for w in self._workers]
                             + [w.proc.sentinel for w in self._workers]))
            if self._wake_r in ready:
                os.read(self._wake_r, 4096)
            for i, w in enumerate(list(self._workers)):
                answered = False
                if w.conn in ready or w.proc.sentinel in ready:
                    try:
                        if w.conn.poll():
                            ok, value = w.conn.recv()
                            answered = True
                            fut, w.future = w.future, None
                            if fut is not None:
                                fut.set_result(value) if ok else fut.set_exception(value)
                    except (EOFError, OSError):
                        pass
                if w.proc.sentinel in ready and not answered and not w.proc.is_alive():
                    fut, w.future = w.future, None
                    if fut is not None:
                        fut.set_exception(WorkerLost(
                            f"worker process {w.proc.pid} died (exit code {w.proc.exitcode}) while running it"))
                    w.conn.close()
                    with self._lock:
                        if self._closing:
                            return
                    self._workers[i] = _Worker(self._ctx)
                    self.replaced += 1

    def close(self) -> None:
        with self._lock:
            self._closing = True
            queued = list(self._queue)
            self._queue.clear()
        for fut, _, _ in queued:
            fut.cancel()
        os.write(self._wake_w, b"x")
        self._thread.join(10.0)
        for w in self._workers:
            if w.future is None and w.proc.is_alive():
                try:
                    w.conn.send(None)  # idle: let it end
                except OSError:
                    pass
            else:
                w.proc.terminate()  # still running a task (an interrupted run): stop it
        for w in self._workers:
            w.proc.join(5.0)
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join(1.0)
            w.conn.close()
            if w.future is not None:
                w.future.cancel() or w.future.set_exception(WorkerLost("the pool was closed while it ran"))
        os.close(self._wake_r)
        os.close(self._wake_w)


def _import_dask():
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise InputError("Dask is not installed: pip install 'track_twin[cluster]' "
                         "(dask and distributed) to run on a cluster") from None
    return distributed


class DaskExecutor(Executor):
    """Tasks on Dask: a new ``LocalCluster`` of ``workers`` processes, or ``scheduler``'s cluster.

    Parameters
    ----------
    workers : int
        LocalCluster: worker processes (one thread each: a section is single-threaded).
    scheduler : str, optional
        Address of an existing scheduler (``tcp://host:8786``); refused in one line when it
        cannot be reached within :data:`CONNECT_TIMEOUT_S`.
    """

    name = "dask"

    def __init__(self, workers: int = 1, scheduler: str | None = None,
                 connect_timeout_s: float = CONNECT_TIMEOUT_S):
        distributed = _import_dask()
        self._cluster = None
        self.scheduler = scheduler
        if scheduler is not None:
            try:
                self._client = distributed.Client(scheduler, timeout=connect_timeout_s,
                                                  set_as_default=False)
            except (OSError, TimeoutError, ValueError) as exc:
                reason = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
                raise InputError(f"cannot reach the Dask scheduler at {scheduler} within "
                                 f"{connect_timeout_s:g} s: {reason}") from None
            self.workers = len(self._client.scheduler_info().get("workers", {}))
            self.name = f"dask scheduler {scheduler}"
        else:
            self.workers = int(workers)
            self._cluster = distributed.LocalCluster(
                n_workers=self.workers, threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.ERROR,
            )
            self._client = distributed.Client(self._cluster, set_as_default=False)
            self.name = "dask LocalCluster"
        self._wait = distributed.wait

    @property
    def client(self):
        return self._client

    def submit(self, fn, arg):
        # pure=False: a retry of the same section is a new task, not the failed one's result
        return self._client.submit(fn, arg, pure=False)

    def wait_first(self, futures):
        with self._client.as_current():  # the client is not the process default
            res = self._wait(list(futures), return_when="FIRST_COMPLETED")
        return set(res.done), set(res.not_done)

    def close(self) -> None:
        try:
            self._client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()


def make_executor(workers: int = 1, *, dask: bool = False, scheduler: str | None = None) -> Executor:
    """The executor of the command line's ``--workers N [--dask | --scheduler ADDRESS]``."""
    if scheduler is not None or dask:
        return DaskExecutor(workers, scheduler)
    if workers <= 1:
        return SerialExecutor()
    return PoolExecutor(workers)
