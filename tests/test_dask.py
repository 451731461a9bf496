"""Campaigns on a real Dask cluster: a `dask scheduler` and two `dask worker` processes.

The cluster runs on 127.0.0.1 for this module (started and shut down by the fixture, every wait
bounded by a timeout). Checked: the records are those of the local runner for the same seed; a
campaign interrupted and restarted resumes from its store; a worker killed mid-campaign loses
no run and duplicates none (its chunk is rescheduled on the other worker).
"""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from campaign_scenarios import haar_campaign
from distributed import Client

from drake_consensus import cli
from drake_consensus.montecarlo import CampaignInterrupted, load_campaign, run_campaign

STARTUP_TIMEOUT = 120.0
"""Seconds for the scheduler file and both workers to appear (pydrake imports are slow)."""

SCENARIO = haar_campaign(name="dask_test", seed=11, horizon=30.0)

CHUNK = 20


def _cluster_campaign(store, cluster, runs: int = 80):
    """The test campaign on the cluster, in chunks of CHUNK runs, streamed into ``store``."""
    return run_campaign(
        SCENARIO,
        runs=runs,
        store=store,
        progress=False,
        chunk_size=CHUNK,
        scheduler=cluster["address"],
    )


def _dask(args, log: Path) -> subprocess.Popen:
    handle = open(log, "ab")  # closed with the process
    process = subprocess.Popen(
        [sys.executable, "-m", "dask", *args],
        stdout=handle,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    process.log_handle = handle
    return process


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=20)
    process.log_handle.close()


def _wait_for(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise TimeoutError(f"{what} did not happen within {timeout:g} s")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dask")
    scheduler_file = folder / "scheduler.json"
    processes = []
    try:
        processes.append(
            _dask(
                [
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--no-dashboard",
                    "--scheduler-file",
                    str(scheduler_file),
                ],
                folder / "scheduler.log",
            )
        )
        _wait_for(scheduler_file.is_file, STARTUP_TIMEOUT, "the scheduler file")
        address = _wait_for(
            lambda: json.loads(scheduler_file.read_text() or "{}").get("address"),
            STARTUP_TIMEOUT,
            "the scheduler address",
        )
        workers = {}
        for name in ("w0", "w1"):
            workers[name] = _dask(
                [
                    "worker",
                    address,
                    "--name",
                    name,
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
                folder / f"{name}.log",
            )
            processes.append(workers[name])
        with Client(address, timeout=STARTUP_TIMEOUT) as client:
            client.wait_for_workers(2, timeout=STARTUP_TIMEOUT)
        yield {"address": address, "workers": workers, "folder": folder}
    finally:
        for process in reversed(processes):
            _stop(process)


@pytest.fixture(scope="module")
def local_records(tmp_path_factory):
    """The reference: 80 runs on the local runner (one process), by run index."""
    store = tmp_path_factory.mktemp("local") / "local.jsonl"
    summary = run_campaign(SCENARIO, runs=80, store=store, progress=False, chunk_size=CHUNK)
    return {r.run_index: r for r in summary.records}


def _without_wall_time(records):
    return {r.run_index: dataclasses.replace(r, wall_time=0.0) for r in records}


def _run_lines(store: Path) -> list[dict]:
    lines = [json.loads(line) for line in store.read_text().splitlines() if line.strip()]
    return [line for line in lines if line.get("type") == "run"]


@pytest.mark.slow
def test_cluster_gives_the_local_records(cluster, local_records, tmp_path):
    store = tmp_path / "dask.jsonl"
    summary = run_campaign(
        SCENARIO,
        runs=40,
        store=store,
        progress=False,
        chunk_size=CHUNK,
        scheduler=cluster["address"],
    )
    assert [r.run_index for r in summary.records] == list(range(40))
    expected = _without_wall_time(local_records[k] for k in range(40))
    assert _without_wall_time(summary.records) == expected
    session = [json.loads(line) for line in store.read_text().splitlines()][1]
    assert session["type"] == "session" and session["scheduler"] == cluster["address"]
    assert session["path"] == "ensemble"
    # The single path on the cluster too (groups of runs, one simulation each).
    single = run_campaign(
        SCENARIO, runs=3, progress=False, path="single", scheduler=cluster["address"]
    )
    alone = run_campaign(SCENARIO, runs=3, progress=False, path="single")
    assert _without_wall_time(single.records) == _without_wall_time(alone.records)


@pytest.mark.slow
def test_cli_scheduler_option(cluster, local_records, tmp_path, capsys):
    path = tmp_path / "scenario.yaml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    code = cli.main(
        [
            "montecarlo",
            str(path),
            "--runs",
            "20",
            "--chunk-size",
            str(CHUNK),
            "--output",
            str(out),
            "--no-progress",
            "--scheduler",
            cluster["address"],
        ]
    )
    assert code == 0
    records = load_campaign(out / "campaign.jsonl").records
    expected = _without_wall_time(local_records[k] for k in range(20))
    assert _without_wall_time(records) == expected
    assert "20" in capsys.readouterr().out


@pytest.mark.slow
def test_unreachable_scheduler_is_a_clear_error():
    with pytest.raises(ValueError, match="cannot reach the Dask scheduler"):
        run_campaign(SCENARIO, runs=2, progress=False, scheduler="tcp://127.0.0.1:9")
    with pytest.raises(ValueError, match="scheduler must be None"):
        run_campaign(SCENARIO, runs=2, progress=False, scheduler=8786)


@pytest.mark.slow
def test_interrupted_campaign_resumes_from_its_store(cluster, local_records, tmp_path):
    store = tmp_path / "resume.jsonl"
    main_thread = threading.main_thread().ident

    def interrupt_after_first_chunk():
        _wait_for(
            lambda: store.is_file() and len(_run_lines(store)) >= CHUNK, 120.0, "a first chunk"
        )
        signal.pthread_kill(main_thread, signal.SIGINT)  # Ctrl-C in the campaign's thread

    watcher = threading.Thread(target=interrupt_after_first_chunk, daemon=True)
    watcher.start()
    with pytest.raises(CampaignInterrupted) as interrupted:
        _cluster_campaign(store, cluster)
    watcher.join(timeout=5)
    partial = interrupted.value.summary.num_runs
    assert CHUNK <= partial < 80
    resumed = _cluster_campaign(store, cluster)
    indices = [line["run_index"] for line in _run_lines(store)]
    assert sorted(indices) == list(range(80))  # every run once
    sessions = [json.loads(line) for line in store.read_text().splitlines() if '"session"' in line]
    assert len(sessions) == 2
    assert _without_wall_time(resumed.records) == _without_wall_time(local_records.values())


@pytest.mark.slow
def test_killed_worker_loses_and_duplicates_no_run(cluster, local_records, tmp_path):
    # Last in this module: it leaves the cluster with one worker.
    store = tmp_path / "killed.jsonl"
    victim = cluster["workers"]["w1"]
    killed = {}

    def kill_w1_mid_chunk():
        with Client(cluster["address"], timeout=30) as client:

            def w1_busy():
                workers = client.scheduler_info()["workers"]
                address = next(a for a, w in workers.items() if w.get("name") == "w1")
                return client.processing().get(address) and store.is_file()

            _wait_for(w1_busy, 120.0, "w1 processing a chunk")
            time.sleep(0.3)  # into the chunk's integration
            killed["tasks"] = len(
                client.processing().get(
                    next(
                        a
                        for a, w in client.scheduler_info()["workers"].items()
                        if w.get("name") == "w1"
                    ),
                    (),
                )
            )
            os.kill(victim.pid, signal.SIGKILL)
            killed["at_runs"] = len(_run_lines(store))

    watcher = threading.Thread(target=kill_w1_mid_chunk, daemon=True)
    watcher.start()
    summary = _cluster_campaign(store, cluster)
    watcher.join(timeout=30)
    assert victim.wait(timeout=20) == -signal.SIGKILL
    assert killed["tasks"] >= 1 and killed["at_runs"] < 80  # it died holding work
    indices = [line["run_index"] for line in _run_lines(store)]
    assert sorted(indices) == list(range(80))  # none lost, none twice
    assert _without_wall_time(summary.records) == _without_wall_time(local_records.values())
