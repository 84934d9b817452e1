"""Sweep execution: atomic chunks, resume, refusals, Dask = local with a worker killed, bounded in-flight tasks."""

from __future__ import annotations

import operator
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from biped_balance.studies.sweep import evaluate, runner
from biped_balance.studies.sweep.executor import Executor
from biped_balance.studies.sweep.parse import load_spec
from biped_balance.studies.sweep.sampling import points
from biped_balance.studies.sweep.spec import SpecError

SPEC = """
name = "tiny"
preset = "nao"
strategy = "combined"
metrics = ["return_time", "event", "peak_torque", "push_forward", "push_backward"]
chunk_size = {chunk}
[trial]
duration = 1.0
dt = 0.005
push_grid = 4
push_refine = 3
[axes.r]
logspace = [0.01, 10.0, 4]
[axes.lc_ratio]
values = [0.3, 0.5, 0.7]
"""


def write_spec(folder: Path, chunk: int = 2) -> Path:
    path = folder / "tiny.toml"
    path.write_text(SPEC.format(chunk=chunk))
    return path


def test_local_run_writes_every_point_once_and_resumes(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    run = runner.run_sweep(spec, tmp_path / "out", progress=False)
    assert (run.skipped, run.computed, run.failed) == (0, 6, {})
    frame = run.frame
    assert list(frame["point"]) == list(range(12))
    assert len(list((tmp_path / "out" / "chunks").glob("chunk-*.parquet"))) == 6
    assert (frame["error"] == "").all() and frame["push_forward"].max() > 0
    again = runner.run_sweep(spec, tmp_path / "out", resume=True, progress=False)
    assert (again.skipped, again.computed) == (6, 0)
    pd.testing.assert_frame_equal(again.frame, frame)
    # the same values as evaluating the points directly, in one batch
    direct = pd.DataFrame(evaluate.evaluate_points(spec, list(enumerate(points(spec)))))
    pd.testing.assert_frame_equal(frame, direct, check_dtype=False)


def test_a_changed_spec_is_refused(tmp_path):
    path = write_spec(tmp_path)
    runner.run_sweep(load_spec(path), tmp_path / "out", progress=False)
    path.write_text(SPEC.format(chunk=2).replace("0.7]", "0.8]"))
    with pytest.raises(SpecError, match="different spec"):
        runner.run_sweep(load_spec(path), tmp_path / "out", progress=False)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(SpecError, match="not a sweep folder"):
        runner.run_sweep(load_spec(path), tmp_path / "other", progress=False)
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


def test_an_existing_sweep_folder_needs_resume(tmp_path):
    spec = load_spec(write_spec(tmp_path, chunk=4))
    first = runner.run_sweep(spec, tmp_path / "out", progress=False)
    with pytest.raises(SpecError, match=r"already holds this sweep \(3 of 3 chunks finished\); pass --resume") as info:
        runner.run_sweep(spec, tmp_path / "out", progress=False)
    assert "\n" not in str(info.value)
    (tmp_path / "out" / "chunks" / "chunk-000001.parquet").unlink()
    resumed = runner.run_sweep(spec, tmp_path / "out", resume=True, progress=False)
    assert (resumed.skipped, resumed.computed) == (2, 1)
    pd.testing.assert_frame_equal(resumed.frame, first.frame)
    # resume on a folder that does not exist yet simply starts it
    fresh = runner.run_sweep(spec, tmp_path / "new", resume=True, progress=False)
    assert (fresh.skipped, fresh.computed) == (0, 3)


def test_a_dask_worker_killed_mid_sweep_loses_no_row_and_duplicates_none(tmp_path):
    distributed = pytest.importorskip("distributed", reason="the [dask] extra is part of the test extra")
    spec = load_spec(write_spec(tmp_path, chunk=1))
    reference = runner.run_sweep(spec, tmp_path / "local", progress=False).frame
    killed: dict[str, int] = {}
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):

        def kill_a_busy_worker(chunk: int) -> None:
            # after the second chunk file: kill (SIGKILL) a worker process that holds unfinished tasks
            written = len(list((tmp_path / "dask" / "chunks").glob("chunk-*.parquet")))
            if killed or written < 2:
                return
            busy = [w for w, tasks in client.processing().items() if tasks]
            assert busy, "no task in flight after two chunks: the sweep is too short to kill mid-way"
            pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.update(address=busy[0], pid=pid, written=written)

        run = runner.run_sweep(
            spec,
            tmp_path / "dask",
            executor="dask",
            scheduler=cluster.scheduler_address,
            progress=False,
            on_chunk=kill_a_busy_worker,
        )
    assert killed and killed["written"] < spec.n_chunks
    assert run.failed == {} and (run.skipped, run.computed) == (0, spec.n_chunks)
    assert list(run.frame["point"]) == list(range(spec.n_points))
    pd.testing.assert_frame_equal(run.frame, reference)


def test_dask_tasks_in_flight_stay_within_the_bound_and_the_shared_argument_is_scattered_once(monkeypatch):
    distributed = pytest.importorskip("distributed", reason="the [dask] extra is part of the test extra")
    counts = {"submitted": 0, "scattered": 0}
    submit, scatter = distributed.Client.submit, distributed.Client.scatter

    def counted_submit(self, *args, **kwargs):
        counts["submitted"] += 1
        return submit(self, *args, **kwargs)

    def counted_scatter(self, *args, **kwargs):
        counts["scattered"] += 1
        return scatter(self, *args, **kwargs)

    monkeypatch.setattr(distributed.Client, "submit", counted_submit)
    monkeypatch.setattr(distributed.Client, "scatter", counted_scatter)
    received: dict[int, int] = {}
    peak = 0
    with Executor("dask", workers=1, in_flight=3) as ex:
        assert ex.max_in_flight == 3
        for i, value in ex.stream(operator.add, 1000, ((k,) for k in range(40))):
            peak = max(peak, counts["submitted"] - len(received) - 1)  # submitted, not yet returned (this one has)
            assert i not in received
            received[i] = value
    assert received == {k: 1000 + k for k in range(40)}
    assert counts == {"submitted": 40, "scattered": 1}
    assert peak == 3  # reached, never exceeded


def test_kill_minus_nine_then_resume_gives_every_point_exactly_once(tmp_path):
    path = write_spec(tmp_path, chunk=1)
    spec = load_spec(path)
    reference = runner.run_sweep(spec, tmp_path / "reference", progress=False).frame
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "biped_balance", "sweep", str(path), "--out", str(out), "--quiet", "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    chunks = out / "chunks"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(chunks.glob("chunk-*.parquet"))) < 3:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = len(list(chunks.glob("chunk-*.parquet")))
    assert 3 <= finished < spec.n_chunks, "the run was not killed mid-way; make the spec longer"
    resumed = runner.run_sweep(spec, out, resume=True, progress=False)
    assert resumed.skipped == finished and resumed.computed == spec.n_chunks - finished
    assert list(resumed.frame["point"]) == list(range(spec.n_points))
    pd.testing.assert_frame_equal(resumed.frame, reference)


def test_unknown_executor_and_stray_scheduler(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    with pytest.raises(SpecError, match="executor must be one of"):
        runner.run_sweep(spec, tmp_path / "a", executor="slurm", progress=False)
    with pytest.raises(SpecError, match="needs --executor dask"):
        runner.run_sweep(spec, tmp_path / "a", scheduler="tcp://localhost:1", progress=False)


def test_corrupt_or_short_chunks_are_recomputed_and_a_bare_chunks_folder_is_accepted(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    reference = runner.run_sweep(spec, tmp_path / "ref", progress=False).frame
    out = tmp_path / "out"
    (out / "chunks").mkdir(parents=True)  # as left by a run killed before spec.json existed
    runner.run_sweep(spec, out, progress=False)
    (out / "chunks" / "chunk-000001.parquet").write_bytes(b"not parquet")
    (out / "chunks" / ".chunk-000002.parquet.x.tmp").write_bytes(b"half")
    with pytest.raises(SpecError, match="unreadable"):
        runner.read_sweep(out)
    again = runner.run_sweep(spec, out, resume=True, progress=False)
    assert (again.skipped, again.computed) == (5, 1)
    assert not list((out / "chunks").glob(".chunk-*.tmp"))
    pd.testing.assert_frame_equal(again.frame, reference)


def test_a_folder_from_another_toolkit_version_is_refused(tmp_path):
    import json

    spec = load_spec(write_spec(tmp_path))
    runner.run_sweep(spec, tmp_path / "out", progress=False)
    meta = tmp_path / "out" / "spec.json"
    data = json.loads(meta.read_text())
    meta.write_text(json.dumps({**data, "toolkit": "0.0.1"}))
    with pytest.raises(SpecError, match=r"written by biped-balance 0\.0\.1"):
        runner.run_sweep(spec, tmp_path / "out", progress=False)


def test_a_transient_failure_fails_the_chunk_and_a_rerun_retries_it(tmp_path, monkeypatch):
    spec = load_spec(write_spec(tmp_path))
    real = evaluate.run_closed_loop
    calls = {"n": 0}

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] <= 3:  # the nominal trials of the batch and of both one-at-a-time retries of the first chunk
            raise MemoryError("transient")
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluate, "run_closed_loop", flaky)
    first = runner.run_sweep(spec, tmp_path / "out", progress=False)
    assert list(first.failed) == [0] and "MemoryError" in first.failed[0]
    monkeypatch.setattr(evaluate, "run_closed_loop", real)
    second = runner.run_sweep(spec, tmp_path / "out", resume=True, progress=False)
    assert (second.skipped, second.computed, second.failed) == (5, 1, {})
    assert (second.frame["error"] == "").all()


def test_workers_need_the_dask_executor(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    with pytest.raises(SpecError, match="needs --executor dask"):
        runner.run_sweep(spec, tmp_path / "a", workers=2, progress=False)
