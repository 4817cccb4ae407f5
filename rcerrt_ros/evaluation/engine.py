"""
Trials as tasks of a Dask cluster (``bench --engine dask``).

Every trial is one task (:func:`trial_task`) submitted to a
``dask.distributed`` scheduler: a local cluster of ``workers`` processes with one thread each by
default, or an existing scheduler (``address``) whose workers run the same package and scenario
files. The scheduler places, queues and retries the tasks; this module only submits them and
hands each finished row to the caller, in order of finishing, so the CSV, its resume and the
progress bar are those of the local engine. A worker runs its trials one after another in its
process (the local engine starts a fresh process per trial); a trial's row does not depend on
that (the planner and the executions are seeded by the trial alone).

Failures: a trial that raises becomes an ``error`` row on its worker (as with the local engine).
A task whose worker died while running it is run once more on another worker (the scheduler's
``allowed-failures`` is 1), and a task that failed for any other reason is retried once
(``retries=1``); after that its row is an ``error`` row with the engine's message, never a
missing one. A scheduler started elsewhere applies its own ``allowed-failures`` setting
(``benchmarks/results/README.md`` shows how to start one with 1).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
import logging
import math
from typing import Any
import uuid

from rcerrt_ros.evaluation import BenchmarkError
from rcerrt_ros.evaluation.trial import error_row, guarded_trial, TrialSpec

_LOG = logging.getLogger(__name__)

#: Scheduler settings of the local cluster (and of the client): a task whose worker dies is run
#: once more, then fails with ``KilledWorker``; every worker thread holds one task at a time, so
#: that a lost worker loses only the trial it ran and queued trials wait on the scheduler.
ENGINE_CONFIG: dict[str, Any] = {
    'distributed.scheduler.allowed-failures': 1,
    'distributed.scheduler.worker-saturation': 1.0,
}
#: Seconds to wait for the scheduler at ``address``.
CONNECT_TIMEOUT = 30.0


@contextmanager
def dask_client(workers: int, address: str | None = None) -> Iterator[Any]:
    """
    Yield a ``distributed.Client`` of a local cluster of ``workers`` processes or ``address``.

    Raises:
        BenchmarkError: when ``dask.distributed`` is missing or the scheduler cannot be reached.
    """
    try:
        import dask
        from distributed import Client, LocalCluster
    except ModuleNotFoundError as error:
        raise BenchmarkError(f'--engine dask needs {error.name} (pip install -r '
                             'requirements.txt)') from None
    engine_logger = logging.getLogger('distributed')
    level = engine_logger.level
    # The engine's own INFO lines (workers starting, clients connecting) would drown the progress.
    engine_logger.setLevel(max(level, logging.WARNING))
    try:
        with dask.config.set(ENGINE_CONFIG):
            yield from _connect(Client, LocalCluster, workers, address)
    finally:
        engine_logger.setLevel(level)


def _connect(client_class: Any, cluster_class: Any, workers: int,
             address: str | None) -> Iterator[Any]:
    """Yield a client of ``address`` or of a new local cluster; close both after."""
    if address is not None:
        try:
            client = client_class(address, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as error:
            raise BenchmarkError(f'--address {address}: cannot reach the scheduler: '
                                 f'{error}') from None
        with client:
            yield client
        return
    with cluster_class(n_workers=workers, threads_per_worker=1, processes=True, host='127.0.0.1',
                       dashboard_address=None, silence_logs=logging.WARNING) as cluster:
        with client_class(cluster) as client:
            yield client


def trial_task(spec: TrialSpec) -> dict[str, Any]:
    """
    Run one trial on a worker and return its row.

    The package logs at the trial's level (``-v``), as in a trial process of the local engine.
    """
    logging.basicConfig(format='%(levelname)s %(name)s: %(message)s')
    logging.getLogger('rcerrt_ros').setLevel(spec.log_level)
    return guarded_trial(spec)


def running_tasks(client: Any) -> int:
    """Count the tasks the cluster's workers run now (0 when the scheduler does not answer)."""
    try:
        return sum(len(keys) for keys in client.processing().values())
    except (OSError, TimeoutError):
        return 0


def run_trials_dask(specs: Sequence[TrialSpec], workers: int,
                    on_row: Callable[[TrialSpec, dict[str, Any]], None],
                    address: str | None = None, tick: Callable[[int], None] | None = None,
                    tick_interval: float = 1.0,
                    task: Callable[[TrialSpec], dict[str, Any]] = trial_task) -> None:
    """
    Run every trial as one task of a Dask cluster.

    Args:
        specs: The trials, in order of submission.
        workers: Worker processes of the local cluster (unused with ``address``).
        on_row: Called in this process with each finished trial and its row, in order of
            finishing.
        address: The scheduler to join (e.g. ``tcp://10.0.0.5:8786``); None starts a local
            cluster, closed at the end.
        tick: Called about every ``tick_interval`` seconds with the trials running now.
        tick_interval: Seconds between ticks.
        task: The function a worker runs for one trial (it must be importable there).

    On any exception here (e.g. KeyboardInterrupt) the trials not yet finished are cancelled
    and the exception propagates.
    """
    from distributed import wait

    with dask_client(workers, address) as client:
        run = uuid.uuid4().hex[:8]
        futures = {client.submit(task, spec, key=f'trial-{run}-{index}', retries=1,
                                 pure=False): spec
                   for index, spec in enumerate(specs)}
        order = {future: index for index, future in enumerate(futures)}
        pending = set(futures)
        try:
            while pending:
                try:
                    done, pending = wait(pending, timeout=tick_interval,
                                         return_when='FIRST_COMPLETED')
                except TimeoutError:
                    done = set()
                for future in sorted(done, key=order.__getitem__):
                    spec = futures.pop(future)
                    on_row(spec, _row_of(future, spec))
                    future.release()
                if tick is not None:
                    tick(running_tasks(client))
        except BaseException:
            client.cancel(list(pending))
            raise


def _row_of(future: Any, spec: TrialSpec) -> dict[str, Any]:
    """Return the row of a finished task, or an ``error`` row with the engine's reason."""
    if future.status == 'finished':
        return future.result()
    if future.status == 'error':
        error = future.exception()
        message = f'engine: {type(error).__name__}: {error}'
    else:
        message = f'engine: the task ended as {future.status}'
    _LOG.error('%s: %s', spec.label, message)
    return error_row(spec, message, math.nan)
