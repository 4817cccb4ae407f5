"""
The Dask engine of ``bench`` (``--engine dask``): every trial one task of a cluster.

The grids are those of ``test_bench_budget.py``: an iteration budget, so that the rows of two
engines can be compared without their timing columns. Every process a test starts (a local
cluster, a driver) is ended by the test; a killed driver's cluster must end by itself.
"""

from __future__ import annotations

from dataclasses import replace
import io
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
import threading
import time
from typing import Any

import psutil
import pytest

from rcerrt_ros.evaluation import engine
from rcerrt_ros.evaluation.engine import ENGINE_CONFIG, run_trials_dask
from rcerrt_ros.evaluation.harness import run_benchmark, trial_specs
from rcerrt_ros.evaluation.results import read_results, trial_key
from rcerrt_ros.evaluation.trial import TrialSpec
from rcerrt_ros.exceptions import ProblemError
from test_bench_budget import comparable, GRID, quiet

#: Seconds a test waits for a run or a process at most.
PATIENCE = 120.0


def kill_driver(process: psutil.Process) -> list[psutil.Process]:
    """
    Kill a process as a crash would (SIGKILL); return the processes it left behind.

    The processes it started get a while to end by themselves; those still running then are
    killed, and returned.
    """
    try:
        children = process.children(recursive=True)
        process.kill()
        process.wait(PATIENCE)
    except psutil.NoSuchProcess:
        return []
    _, alive = psutil.wait_procs(children, timeout=20)
    for child in alive:
        try:
            child.kill()
        except psutil.NoSuchProcess:
            pass
    psutil.wait_procs(alive, timeout=PATIENCE)
    return alive


@pytest.mark.slow  # two runs of six trials: 20 to 40 s on two shared cores
def test_a_dask_cluster_gives_the_rows_of_the_local_engine(tmp_path: Path) -> None:
    quiet(GRID, tmp_path / 'local.csv')
    progress = io.StringIO()
    run = run_benchmark(replace(GRID, engine='dask'), tmp_path / 'dask.csv',
                        progress_stream=progress)
    assert len(run.new_rows) == 6 and progress.getvalue().count('/6 ') == 6
    assert comparable(read_results(tmp_path / 'dask.csv', strict=True).rows) == \
        comparable(read_results(tmp_path / 'local.csv', strict=True).rows)


@pytest.mark.parametrize('changes, option', [
    ({'engine': 'ray'}, '--engine'),
    ({'address': 'tcp://127.0.0.1:8786'}, '--address'),
])
def test_bad_engine_options_name_the_option(changes: dict[str, Any], option: str) -> None:
    with pytest.raises(ProblemError, match=option):
        trial_specs(replace(GRID, **changes))


def test_an_unreachable_scheduler_is_bad_input(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    from rcerrt_ros.cli import main
    monkeypatch.setattr(engine, 'CONNECT_TIMEOUT', 2.0)
    with socket.socket() as probe:  # a port nobody listens on
        probe.bind(('127.0.0.1', 0))
        port = probe.getsockname()[1]
    out = tmp_path / 'results.csv'
    assert main(['bench', '--engine', 'dask', '--address', f'tcp://127.0.0.1:{port}',
                 '--budget-kind', 'iterations', '--iterations', '5', '--seeds', '1',
                 '--deltas', '0.01', '--out', str(out)]) == 2


def _kill_the_first_busy_worker(address: str, killed: list[str], stop: threading.Event) -> None:
    """Kill the process of the first worker seen running a task; note the task's key."""
    from distributed import Client
    with Client(address, timeout=30) as client:
        while not stop.is_set() and not killed:
            for worker, keys in client.processing().items():
                if keys:
                    pids = client.run(os.getpid, workers=[worker])
                    os.kill(pids[worker], signal.SIGKILL)
                    killed.append(str(keys[0]))
                    return
            time.sleep(0.05)


def test_a_killed_worker_s_trial_is_run_again_and_recorded_once(tmp_path: Path) -> None:
    import dask
    from distributed import LocalCluster
    config = replace(GRID, seeds=2)
    rows: list[dict[str, Any]] = []
    killed: list[str] = []
    stop = threading.Event()
    with dask.config.set(ENGINE_CONFIG), LocalCluster(
            n_workers=2, threads_per_worker=1, host='127.0.0.1',
            dashboard_address=None) as cluster:
        killer = threading.Thread(target=_kill_the_first_busy_worker,
                                  args=(cluster.scheduler_address, killed, stop))
        killer.start()
        try:
            run = quiet(replace(config, engine='dask', address=cluster.scheduler_address),
                        tmp_path / 'results.csv', on_trial=lambda spec, row: rows.append(row))
        finally:
            stop.set()
            killer.join()
    assert killed, 'no worker was seen running a trial'
    assert len(run.new_rows) == 4 and all(row['status'] != 'error' for row in rows)
    written = read_results(tmp_path / 'results.csv', strict=True).rows
    assert len(written) == 4 and len({trial_key(row) for row in written}) == 4


def die(spec: TrialSpec) -> dict[str, Any]:
    """Kill the worker, after noting the attempt beside the spec's scenario."""
    with open(Path(spec.scenario_path).with_suffix('.attempts'), 'a', encoding='utf-8') as notes:
        notes.write('attempt\n')
    os._exit(1)


def test_a_trial_whose_worker_dies_twice_is_recorded_with_the_error(tmp_path: Path) -> None:
    spec = TrialSpec(scenario_path=str(tmp_path / 'deadly.yaml'), scenario_name='deadly',
                     planner='rcerrt', delta=0.01, seed=0, time_budget=1.0, executions=0,
                     particles=5)
    rows: list[dict[str, Any]] = []
    run_trials_dask([spec], 1, lambda _, row: rows.append(row), task=die)
    assert len(rows) == 1 and rows[0]['status'] == 'error'
    assert 'KilledWorker' in rows[0]['error']
    assert (tmp_path / 'deadly.attempts').read_text(encoding='utf-8').count('attempt') == 2


def test_resume_after_the_driver_was_killed_runs_no_trial_twice(tmp_path: Path) -> None:
    out = tmp_path / 'results.csv'
    command = [sys.executable, '-m', 'rcerrt_ros', 'bench', '--engine', 'dask', '--jobs', '2',
               '--planners', 'cerrt,rcerrt', '--deltas', '0.01', '--seeds', '4',
               '--budget-kind', 'iterations', '--iterations', '40', '--executions', '1',
               '--particles', '20', '--out', str(out)]
    driver = psutil.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + PATIENCE
        while time.monotonic() < deadline and driver.poll() is None:
            if out.exists() and out.read_text(encoding='utf-8').count('\n') >= 3:
                break
            time.sleep(0.05)
        assert driver.poll() is None, 'the driver ended before it could be killed'
    finally:
        left_behind = kill_driver(driver)
    assert left_behind == [], 'the cluster outlived its killed driver'
    before = read_results(out, strict=True).rows
    assert 2 <= len(before) < 8
    started: list[TrialSpec] = []
    config = replace(GRID, seeds=4, engine='dask')
    run = quiet(config, out, resume=True, on_trial=lambda spec, row: started.append(spec))
    finished = {trial_key(row) for row in before}
    assert run.skipped == len(before) and len(started) == 8 - len(before)
    assert not finished & {trial_key(spec.key_fields()) for spec in started}
    after = read_results(out, strict=True).rows
    assert len(after) == 8 and len({trial_key(row) for row in after}) == 8
