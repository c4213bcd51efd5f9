"""Checkpoint/restart: a killed run resumes bit for bit; bad checkpoints are detected."""

import json
import os
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from skfric import Simulation, SimulationParams, checkpoint
from skfric.checkpoint import CheckpointError, Checkpointer
from skfric.results import Result

from conftest import small_params

# A small box at dx = H/10 through the command line: 1,188 DOFs, 2,000 steps per record.
CLI_CASE = ["--L", "0.5", "--W", "0.5", "--dx", "0.1", "--u-end", "0.0012", "--threads", "1",
            "--quiet", "--checkpoint-every", "4000", "--checkpoint-every-s", "0"]


def _skfric(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "skfric.cli", "run", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, **kwargs)


def _series(folder):
    with np.load(folder / "timeseries.npz") as f:
        return {k: f[k] for k in f.files}


def test_a_run_killed_with_sigkill_resumes_bit_for_bit(tmp_path):
    reference = _skfric(*CLI_CASE, "--out", str(tmp_path / "reference"))
    killed = _skfric(*CLI_CASE, "--out", str(tmp_path / "killed"))
    ckpts = tmp_path / "killed" / "checkpoints"
    deadline = time.monotonic() + 120
    while not checkpoint.files(ckpts) and killed.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert killed.poll() is None, "the run ended before it could be killed"
    os.kill(killed.pid, signal.SIGKILL)
    killed.wait()
    assert killed.returncode == -signal.SIGKILL
    assert not (tmp_path / "killed" / "summary.json").exists()
    killed_at = checkpoint.latest(ckpts)["meta"]["steps"]

    resumed = _skfric("--resume", str(tmp_path / "killed"), "--quiet", "--threads", "1")
    out_resumed = resumed.communicate(timeout=300)[0].decode()
    out_reference = reference.communicate(timeout=300)[0].decode()
    assert resumed.returncode == 0, out_resumed
    assert reference.returncode == 0, out_reference
    assert "resuming" in out_resumed

    a, b = _series(tmp_path / "reference"), _series(tmp_path / "killed")
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    # the final states (the last checkpoint of each run) are identical too
    final_a = checkpoint.latest(tmp_path / "reference" / "checkpoints")
    final_b = checkpoint.latest(ckpts)
    assert 0 < killed_at < final_b["meta"]["steps"] == final_a["meta"]["steps"]
    for name in checkpoint.LOOP_ARRAYS:
        np.testing.assert_array_equal(final_a[f"loop_{name}"], final_b[f"loop_{name}"])
    summary = Result.load(tmp_path / "killed").summary
    assert summary["status"] == "completed" and summary["resumed_from"].endswith(".npz")
    assert summary["mu_m"] == Result.load(tmp_path / "reference").summary["mu_m"]


@pytest.fixture(scope="module")
def checkpointed(tmp_path_factory):
    """A small run with a checkpoint every 2 records, and its uninterrupted result."""
    folder = tmp_path_factory.mktemp("ckpt")
    params = small_params(u_end=1e-3).replace(snapshot_u=(2e-4, 5e-4, 8e-4))
    sim = Simulation(params)
    writer = Checkpointer(folder, every_steps=2 * round(sim.record_dt / sim.dt), keep=3)
    result = sim.run(checkpointer=writer)
    return folder, writer.written, result


def test_keeps_the_newest_checkpoints_and_ends_with_the_final_state(checkpointed):
    folder, written, result = checkpointed
    assert len(written) >= 4
    assert checkpoint.files(folder) == sorted(written[-3:], reverse=True)
    final = checkpoint.load(written[-1])
    assert final["meta"]["steps"] == result.summary["steps"]
    np.testing.assert_array_equal(final["rows"][:, 1], result.series["U"])


@pytest.mark.parametrize("damage", ["truncate", "flip"])
def test_a_damaged_newest_checkpoint_falls_back_to_the_previous_one(checkpointed, tmp_path,
                                                                    damage):
    folder, written, result = checkpointed
    copy = tmp_path / "ckpts"
    copy.mkdir()
    for path in checkpoint.files(folder)[:2]:
        (copy / path.name).write_bytes(path.read_bytes())
    newest, previous = checkpoint.files(copy)
    data = bytearray(newest.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    else:  # one flipped byte inside the displacement array (found by its bytes)
        with np.load(newest) as f:
            u = f["loop_u"].tobytes()
        start = bytes(data).find(u)
        assert start > 0
        data[start + len(u) // 2] ^= 0xFF
    newest.write_bytes(bytes(data))

    with pytest.raises(CheckpointError, match="truncated|checksum|unreadable"):
        checkpoint.load(newest)
    with pytest.warns(RuntimeWarning, match="trying the previous checkpoint"):
        good = checkpoint.latest(copy)
    assert good["path"] == previous

    # resuming from the previous one still ends exactly where the uninterrupted run did
    with pytest.warns(RuntimeWarning):
        sim = Simulation.resume(copy)
    again = sim.run()
    for name in result.series:
        np.testing.assert_array_equal(again.series[name], result.series[name], err_msg=name)
    for name in ("U", "p", "slip_speed"):
        np.testing.assert_array_equal(again.interface[name], result.interface[name])

    previous.write_bytes(previous.read_bytes()[:100])
    with pytest.warns(RuntimeWarning), pytest.raises(CheckpointError, match="no usable"):
        checkpoint.latest(copy)


def test_resume_refuses_other_parameters_and_empty_folders(checkpointed, tmp_path):
    folder, written, _ = checkpointed
    with pytest.raises(CheckpointError, match="no checkpoint"):
        Simulation.resume(tmp_path)
    data = checkpoint.load(written[-1])
    other = Simulation(data["params"].replace(loading__p_ext=0.005))
    with pytest.raises(CheckpointError, match="other parameters .loading."):
        checkpoint.restore(other, data)
    # the rod's centre given as the default it stands for (W/2) is the same run
    assert data["params"].loading.rod_x is None
    same = Simulation(data["params"].replace(loading__rod_x=0.5 * data["params"].geometry.W))
    checkpoint.restore(same, data)
    assert same.loop.steps == data["meta"]["steps"]


def test_a_step_that_differs_in_its_last_bits_is_the_checkpoints_own(checkpointed):
    """On another machine the stable step's eigenvalue solve may round differently: a
    checkpoint whose step differs from the new set-up's by round-off resumes with its own
    step (the run it continues), one that differs by more is refused."""
    folder, _, _ = checkpointed
    data = checkpoint.latest(folder, required=True)
    dt = data["meta"]["dt"]
    data["meta"]["dt"] = dt * (1.0 + 4e-16)
    resumed = Simulation.from_checkpoint(data)
    assert resumed.dt == data["meta"]["dt"] != dt
    assert resumed.loop.dt == data["meta"]["dt"]
    data["meta"]["dt"] = dt * (1.0 + 1e-9)
    with pytest.raises(CheckpointError, match="dt = .* differs"):
        Simulation.from_checkpoint(data)


@pytest.mark.parametrize("kwargs, name", [({"every_steps": 0}, "every_steps"),
                                          ({"every_s": -1.0}, "every_s"),
                                          ({"keep": 1}, "keep")])
def test_checkpointer_rejects_bad_settings(tmp_path, kwargs, name):
    with pytest.raises(ValueError, match=name):
        Checkpointer(tmp_path, **kwargs)


def test_stop_after_events_ends_the_run_once_the_drop_is_over():
    params = small_params(u_end=0.05)
    one = Simulation(params.replace(stop_after_events=1)).run()
    assert len(one.mu_m) == 1
    assert one.series["U"][-1] < 0.05
    # the drop is complete: the ratio has climbed back by more than `drop` from its minimum
    after = one.series["ratio"][np.argmax(one.series["ratio"]):]
    assert after[-1] > after.min() + 0.01
    with pytest.raises(ValueError, match="stop_after_events"):
        params.replace(stop_after_events=0)


def test_sigterm_keeps_the_record_and_the_run_resumes_bit_for_bit(tmp_path):
    """Catches an interrupted run that loses or repeats record rows on its way out or on
    resume: the stopped-and-resumed series must equal an uninterrupted run's, bit for bit
    (a check that the U column only grows would pass a lost stretch)."""
    out = tmp_path / "run"
    reference = _skfric(*CLI_CASE, "--out", str(tmp_path / "reference"))
    run = _skfric(*CLI_CASE, "--out", str(out))
    deadline = time.monotonic() + 120
    while not checkpoint.files(out / "checkpoints") and run.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.02)
    assert run.poll() is None, "the run ended before it could be stopped"
    run.send_signal(signal.SIGTERM)
    text = run.communicate(timeout=60)[0].decode()
    assert run.returncode == 130, text
    assert "--resume" in text
    stopped = Result.load(out).summary
    assert stopped["status"] == "interrupted" and stopped["steps"] > 0
    # it stopped at a record, with a checkpoint there: the resumed run repeats no step
    assert checkpoint.latest(out / "checkpoints")["meta"]["steps"] == stopped["steps"]
    resumed = _skfric("--resume", str(out), "--quiet", "--threads", "1")
    assert resumed.wait(timeout=300) == 0
    assert reference.wait(timeout=300) == 0
    done = Result.load(out).summary
    assert done["status"] == "completed" and done["steps"] > stopped["steps"]
    a, b = _series(tmp_path / "reference"), _series(out)
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert done["mu_m"] == Result.load(tmp_path / "reference").summary["mu_m"]


def test_a_run_asked_to_stop_ends_at_a_record_with_a_checkpoint_there(checkpointed, tmp_path):
    """``should_stop`` (what a stopped sweep's cases get): the run stops after the record at
    which it first answers True, writes its result and a checkpoint of that very step, and
    the resumed run ends as the uninterrupted one did, bit for bit."""
    folder, written, result = checkpointed
    asked = []

    def stop():
        asked.append(True)
        return len(asked) == 3
    sim = Simulation(checkpoint.load(written[-1])["params"])
    writer = Checkpointer(tmp_path / "ckpts", every_s=1e9)  # no periodic checkpoint
    with pytest.raises(KeyboardInterrupt, match="stopped"):
        sim.run(out=tmp_path / "out", checkpointer=writer, should_stop=stop)
    stopped = Result.load(tmp_path / "out")
    assert stopped.summary["status"] == "interrupted" and len(asked) == 3
    assert len(stopped.series["U"]) == 4  # the relaxed state's record and three more
    assert [checkpoint.load(w)["meta"]["steps"] for w in writer.written] == \
        [stopped.summary["steps"]]
    again = Simulation.resume(tmp_path / "ckpts").run()
    for name in result.series:
        np.testing.assert_array_equal(again.series[name], result.series[name], err_msg=name)


def test_a_resumed_run_may_go_further_than_its_u_end(checkpointed):
    folder, written, result = checkpointed
    params = checkpoint.load(written[-1])["params"]
    longer = params.replace(u_end=1.5e-3, snapshot_u=params.snapshot_u + (1.2e-3,))
    extended = Simulation.resume(folder, longer).run()
    fresh = Simulation(longer).run()
    for name in fresh.series:
        np.testing.assert_array_equal(extended.series[name], fresh.series[name], err_msg=name)
    np.testing.assert_array_equal(extended.interface["U"], fresh.interface["U"])
    assert extended.series["U"][-1] >= 1.5e-3 > result.series["U"][-1]


# ------------------------------------------------------------------ no pickles

class _Payload:
    """Unpickling this object creates a file: proof that something was unpickled."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _rewrite(path, target, edit):
    """Copy checkpoint ``path`` to ``target`` with ``edit(arrays, meta)`` applied, the
    checksum recomputed (as a valid file of that layout would have it)."""
    with np.load(path, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    arrays.pop("checksum")
    meta = json.loads(bytes(arrays["meta"]).decode())
    edit(arrays, meta)
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    arrays["checksum"] = np.frombuffer(checkpoint._checksum(arrays).encode(), dtype=np.uint8)
    with open(target, "wb") as fh:
        np.savez(fh, **arrays)
    return target


def _old_way(marker):
    def edit(arrays, meta):
        meta["format"] = 1
        arrays["params_pickle"] = np.frombuffer(pickle.dumps(_Payload(marker)),
                                                dtype=np.uint8)
    return edit


@pytest.mark.parametrize("edit", ["format-1 with pickle", "pickle only", "format 1 only"])
def test_an_old_format_checkpoint_is_refused_without_unpickling(checkpointed, tmp_path, edit):
    """Format 1 unpickled 'params_pickle': loading someone else's checkpoint could run any
    code. Such a file must give a clear CheckpointError and never be unpickled."""
    folder, written, _ = checkpointed
    marker = tmp_path / "unpickled"
    edits = {"format-1 with pickle": _old_way(marker),
             "pickle only": lambda a, m: a.update(params_pickle=np.frombuffer(
                 pickle.dumps(_Payload(marker)), dtype=np.uint8)),
             "format 1 only": lambda a, m: m.update(format=1)}
    ckpts = tmp_path / "checkpoints"
    ckpts.mkdir()
    old = _rewrite(written[-1], ckpts / written[-1].name, edits[edit])
    message = ("written by an older skfric: format 1 stored its parameters pickled, which this "
               "version refuses to load; rerun the case")
    with pytest.raises(CheckpointError, match=message):
        checkpoint.load(old)
    with pytest.warns(RuntimeWarning), pytest.raises(CheckpointError, match=message):
        Simulation.resume(tmp_path)
    assert not marker.exists()


def test_a_checkpoint_holds_no_pickle_and_its_parameters_as_json(checkpointed):
    """Checkpoints stored the parameters pickled; now every entry loads with
    allow_pickle=False and the parameters are the JSON dictionary of to_dict()."""
    folder, written, result = checkpointed
    with np.load(written[-1], allow_pickle=False) as f:
        assert "params_pickle" not in f.files
        entries = {k: f[k] for k in f.files}  # raises if any entry needed a pickle
    assert all(a.dtype != object for a in entries.values())
    meta = json.loads(bytes(entries["meta"]).decode())
    assert meta["format"] == checkpoint.FORMAT == 2
    data = checkpoint.load(written[-1])
    assert data["params"].to_dict() == meta["params"] == result.summary["params"]
    assert data["params"] == SimulationParams.from_dict(result.summary["params"])


def test_a_checkpoint_of_an_unregistered_law_gives_a_checkpoint_error(checkpointed, tmp_path):
    """Parameters that cannot be rebuilt (a law unknown in this process) must be a clear
    CheckpointError, not a crash in the middle of resuming."""
    folder, written, _ = checkpointed

    def edit(arrays, meta):
        meta["params"]["law"] = {"name": "not-installed", "mu_s": 0.3}

    bad = _rewrite(written[-1], tmp_path / written[-1].name, edit)
    with pytest.raises(CheckpointError, match="cannot be rebuilt .unknown friction law "
                                              "'not-installed'"):
        checkpoint.load(bad)
