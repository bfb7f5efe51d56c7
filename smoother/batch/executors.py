"""Run mission tasks on a local process pool or on dask.distributed.

Both engines run the same picklable job function on the same
:class:`~smoother.batch.job.MissionTask`\\ s and hand each
:class:`~smoother.batch.job.MissionOutcome` to a callback in the calling
thread as soon as it arrives (that callback writes the manifest). Worker
processes use single-threaded BLAS/OpenMP (the variables Dask's nanny sets),
so one mission uses one core and results do not depend on the engine.

Local pool (:class:`LocalPoolExecutor`): ``concurrent.futures`` with the
``spawn`` start method, at most ``workers`` tasks in flight. If a worker process
dies (segfault, out-of-memory kill) the pool breaks; the missions that were in
flight are then run again one at a time in a fresh single-process pool, and
the one that kills its worker again is reported as failed; the others go on.
Ctrl-C: pending missions are cancelled, running ones receive SIGINT (their
staging folders are removed) and the pool is shut down; a second Ctrl-C
terminates the workers.

Dask (:class:`DaskExecutor`, extra ``hydronav[dask]``): a ``LocalCluster``
(``--dask-local``) or an existing scheduler (``--scheduler``). Workers must see
the archive and the output folder at the same paths (a shared file system)
and run the same hydronav version (checked). A task whose workers keep dying
fails with Dask's ``KilledWorker`` and is reported as failed. Ctrl-C cancels the
futures; tasks already running on a remote cluster finish in the background.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from types import FrameType, ModuleType
from typing import Any, Protocol

from smoother import __version__
from smoother.batch.job import JobFunction, MissionOutcome, MissionTask, Status
from smoother.errors import ConfigError

SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
DASK_EXTRA_HINT = "pip install 'hydronav[dask]'"
_CONNECT_TIMEOUT_S = 10

OutcomeCallback = Callable[[MissionOutcome], None]


class Executor(Protocol):
    """Runs ``job`` on every task and reports each outcome in the calling thread."""

    @property
    def description(self) -> str:
        """One line naming the engine and its size, for the progress display."""
        ...

    def run(
        self, job: JobFunction, tasks: Sequence[MissionTask], on_outcome: OutcomeCallback
    ) -> None:
        """Run all tasks; KeyboardInterrupt propagates after the engine stopped cleanly."""
        ...


def crashed_outcome(task: MissionTask, detail: str) -> MissionOutcome:
    """The failed outcome of a mission whose worker process died under it."""
    return MissionOutcome(
        mission_id=task.mission_id,
        status=Status.FAILED,
        elapsed_s=None,
        error=f"the worker process died while processing this mission ({detail})",
        error_type="WorkerDied",
        metrics=None,
        worker="unknown",
    )


def escaped_outcome(task: MissionTask, err: Exception) -> MissionOutcome:
    """The failed outcome of a job function that raised instead of reporting."""
    return MissionOutcome(
        mission_id=task.mission_id,
        status=Status.FAILED,
        elapsed_s=None,
        error=f"{type(err).__name__}: {err}",
        error_type=type(err).__name__,
        metrics=None,
        worker="unknown",
    )


@contextlib.contextmanager
def single_threaded_numerics() -> Iterator[None]:
    """Set :data:`SINGLE_THREAD_ENV` for child processes started inside the block."""
    saved = {name: os.environ.get(name) for name in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _ignore_sigint() -> None:
    """Pool worker initialiser: an idle worker ignores Ctrl-C (the parent decides)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _interrupt_once(signum: int, frame: FrameType | None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def _interruptible(job: JobFunction, task: MissionTask) -> MissionOutcome:
    """Run ``job`` in a pool worker with the first SIGINT raising KeyboardInterrupt."""
    signal.signal(signal.SIGINT, _interrupt_once)
    try:
        return job(task)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalPoolExecutor:
    """``concurrent.futures.ProcessPoolExecutor`` (spawn) with ``workers`` processes."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ConfigError(f"--workers {workers}: give at least 1 worker")
        self.workers = workers

    @property
    def description(self) -> str:
        """See :class:`Executor`."""
        return f"local process pool, {self.workers} worker{'s' if self.workers > 1 else ''}"

    def run(
        self, job: JobFunction, tasks: Sequence[MissionTask], on_outcome: OutcomeCallback
    ) -> None:
        """See :class:`Executor`."""
        queue = deque(tasks)
        with single_threaded_numerics():
            while queue:
                for suspect in self._run_pool(job, queue, on_outcome, self.workers):
                    if self._run_pool(job, deque([suspect]), on_outcome, 1):
                        on_outcome(crashed_outcome(suspect, "crash or out of memory"))

    @staticmethod
    def _run_pool(
        job: JobFunction,
        queue: deque[MissionTask],
        on_outcome: OutcomeCallback,
        workers: int,
    ) -> list[MissionTask]:
        """Run tasks from ``queue`` until it is empty or the pool breaks.

        Returns the tasks that were in flight when a worker died (empty if none did).
        """
        pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=get_context("spawn"), initializer=_ignore_sigint
        )
        in_flight: dict[Future[MissionOutcome], MissionTask] = {}
        try:
            while queue or in_flight:
                while queue and len(in_flight) < workers:
                    task = queue.popleft()
                    in_flight[pool.submit(_interruptible, job, task)] = task
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                if any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                    wait(in_flight)
                    suspects = []
                    for future, task in in_flight.items():
                        if isinstance(future.exception(), BrokenProcessPool):
                            suspects.append(task)
                        else:
                            on_outcome(_outcome(future, task))
                    return suspects
                for future in done:
                    task = in_flight.pop(future)
                    on_outcome(_outcome(future, task))
            return []
        except KeyboardInterrupt:
            _stop(pool)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _outcome(future: Future[MissionOutcome], task: MissionTask) -> MissionOutcome:
    error = future.exception()
    if error is None:
        return future.result()
    if isinstance(error, Exception):
        return escaped_outcome(task, error)
    raise error


def _stop(pool: ProcessPoolExecutor) -> None:
    """Ctrl-C: interrupt running missions, wait for them; a second Ctrl-C terminates."""
    # The pool has no public list of its processes; _processes maps pid -> Process.
    processes = list(pool._processes.values())
    for process in processes:
        with contextlib.suppress(ProcessLookupError):
            if process.pid is not None:
                os.kill(process.pid, signal.SIGINT)
    try:
        pool.shutdown(wait=True, cancel_futures=True)
    except KeyboardInterrupt:
        for process in processes:
            process.terminate()
        raise


def import_distributed() -> ModuleType:
    """``dask.distributed``, or a ConfigError naming the extra to install."""
    try:
        import distributed
    except ImportError as err:
        raise ConfigError(
            f"--dask-local and --scheduler need dask.distributed, which is not installed: "
            f"{DASK_EXTRA_HINT}"
        ) from err
    return distributed


def hydronav_version() -> str:
    """The hydronav version of the process it runs in (called on Dask workers)."""
    return __version__


class DaskExecutor:
    """dask.distributed: a LocalCluster of ``workers`` processes, or the scheduler at ``address``.

    ``processes=False`` runs a LocalCluster's workers as threads of this process
    (for tests and small machines).
    """

    def __init__(self, *, address: str | None, workers: int, processes: bool = True) -> None:
        if address is None and workers < 1:
            raise ConfigError(f"--workers {workers}: give at least 1 worker")
        self.address = address
        self.workers = workers
        self.processes = processes

    @property
    def description(self) -> str:
        """See :class:`Executor`."""
        if self.address is not None:
            return f"Dask scheduler {self.address}"
        kind = "processes" if self.processes else "threads"
        return f"Dask LocalCluster, {self.workers} worker {kind}"

    @contextlib.contextmanager
    def _client(self, distributed: ModuleType) -> Iterator[Any]:
        if self.address is not None:
            try:
                client = distributed.Client(self.address, timeout=_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as err:
                raise ConfigError(
                    f"cannot reach the Dask scheduler at {self.address}: {err}: check --scheduler "
                    "(tcp://host:port) and that the scheduler is running"
                ) from err
            with client:
                yield client
            return
        with (
            single_threaded_numerics(),
            distributed.LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=self.processes,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            ) as cluster,
            distributed.Client(cluster) as client,
        ):
            yield client

    def run(
        self, job: JobFunction, tasks: Sequence[MissionTask], on_outcome: OutcomeCallback
    ) -> None:
        """See :class:`Executor`."""
        distributed = import_distributed()
        with self._client(distributed) as client:
            _check_worker_versions(client)
            futures = {client.submit(job, task, pure=False): task for task in tasks}
            try:
                for future in distributed.as_completed(list(futures)):
                    task = futures[future]
                    try:
                        outcome = future.result()
                    except distributed.KilledWorker as err:
                        outcome = crashed_outcome(task, f"Dask: {err}")
                    except Exception as err:
                        outcome = escaped_outcome(task, err)
                    future.release()
                    on_outcome(outcome)
            except KeyboardInterrupt:
                client.cancel(list(futures))
                raise


def _check_worker_versions(client: Any) -> None:
    versions: dict[str, str] = client.run(hydronav_version)
    wrong = {worker: v for worker, v in versions.items() if v != __version__}
    if wrong:
        listed = ", ".join(f"{worker} runs {v}" for worker, v in sorted(wrong.items()))
        raise ConfigError(
            f"Dask workers run another hydronav version than this client ({__version__}): "
            f"{listed}: install the same version on the cluster"
        )
