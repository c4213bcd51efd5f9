"""``skfric sweep --scheduler``: a sweep on a separately started dask scheduler and workers
(the route to a cluster), with a worker killed while its case runs."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from skfric import checkpoint, sweep
from skfric.sweep import Case

pytest.importorskip("distributed")

# 0.5 x 0.5 x 1 boxes at dx = H/10: about 80,000 steps (a few seconds), a checkpoint every
# 4,000 steps, so that a worker can be killed mid-case after its first checkpoint
SETTINGS = {"L": 0.5, "W": 0.5, "dx": 0.1, "u_end": 0.0008}
FLAGS = ["--L", "0.5", "--W", "0.5", "--dx", "0.1", "--u-end", "0.0008",
         "--checkpoint-every", "4000", "--checkpoint-every-s", "0", "--threads-per-case", "1"]


def _dask(*args, log):
    """Start ``python -m distributed.cli.<args>`` in its own process group."""
    return subprocess.Popen([sys.executable, "-m", *args], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.fixture
def dask_cluster(tmp_path):
    """A dask scheduler and two worker processes on localhost (one thread each, no nanny, so
    a killed worker stays dead); yields (address, workers) and kills all of them at the end."""
    from distributed import Client
    scheduler_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")
    procs = []
    try:
        procs.append(_dask("distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                           "--port", "0", "--no-dashboard", "--scheduler-file",
                           str(scheduler_file), log=log))
        deadline = time.monotonic() + 30
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert scheduler_file.exists(), "the scheduler did not start"
        workers = [_dask("distributed.cli.dask_worker", "--scheduler-file", str(scheduler_file),
                         "--nthreads", "1", "--no-nanny", "--no-dashboard", log=log)
                   for _ in range(2)]
        procs.extend(workers)
        address = json.loads(scheduler_file.read_text())["address"]
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=30)
        yield address, workers
    finally:
        for proc in reversed(procs):
            _stop(proc)
        log.close()


def _series(folder):
    with np.load(folder / "timeseries.npz") as f:
        return {k: f[k] for k in f.files}


def _kill_the_worker_of_a_checkpointed_case(cases_dir, proc, workers, timeout=60):
    """SIGKILL the worker of the first case with a checkpoint; return (case name, pid)."""
    pids = {w.pid for w in workers}
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        for folder in sorted(cases_dir.glob("*")):
            try:
                pid = json.loads((folder / "progress.json").read_text())["pid"]
            except (OSError, ValueError):
                continue
            if pid in pids and checkpoint.files(folder / "checkpoints") \
                    and not (folder / "summary.json").exists():
                os.kill(pid, signal.SIGKILL)
                return folder.name, pid
        time.sleep(0.02)
    pytest.fail("no case with a checkpoint to kill its worker")


def test_sweep_on_a_scheduler_survives_a_killed_worker_bit_for_bit(dask_cluster, tmp_path):
    """Catches the cluster route (``--scheduler``) untested: a sweep on an external scheduler
    whose worker is killed mid-case finishes that case on the other worker, resumed from its
    checkpoint and identical to an uninterrupted run, in the folder given relative to the
    client's working directory (the workers get its absolute path)."""
    address, workers = dask_cluster
    work = tmp_path / "client"
    work.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "skfric.cli", "sweep", "--scheduler", address,
                             "--out", "grid", "--p-ext", "0.004", "0.006", "--quiet", *FLAGS],
                            cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        name, pid = _kill_the_worker_of_a_checkpointed_case(work / "grid" / "cases", proc,
                                                            workers)
        out = proc.communicate(timeout=120)[0].decode()
    finally:
        _stop(proc)
    assert proc.returncode == 0, out
    assert "2 completed, 0 failed of 2" in out
    killed = next(w for w in workers if w.pid == pid)
    assert killed.wait(timeout=10) == -signal.SIGKILL  # the case finished on the other one

    folder = work / "grid" / "cases" / name
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["resumed_from"] is not None
    rows = {r["case"]: r for r in sweep.read_table(work / "grid" / "sweep.csv")}
    assert rows[name]["resumed"] == "True"

    # the uninterrupted run of the same case, in this process
    p_ext = summary["params"]["loading"]["p_ext"]
    reference = Case(name, {**SETTINGS, "p_ext": p_ext})
    sweep.run_case(reference, tmp_path / "reference", threads=1, checkpoint_every_steps=4000)
    ref_folder = tmp_path / "reference" / "cases" / name
    a, b = _series(ref_folder), _series(folder)
    assert a.keys() == b.keys()
    for column in a:
        np.testing.assert_array_equal(a[column], b[column], err_msg=column)
    final_a = checkpoint.latest(ref_folder / "checkpoints")
    final_b = checkpoint.latest(folder / "checkpoints")
    assert final_a["meta"]["steps"] == final_b["meta"]["steps"]
    for array in checkpoint.LOOP_ARRAYS:
        np.testing.assert_array_equal(final_a[f"loop_{array}"], final_b[f"loop_{array}"],
                                      err_msg=array)
