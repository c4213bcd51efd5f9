"""The command line: a tiny run writes its folder; bad input exits with a clear message."""

import json

import numpy as np
import pytest

from skfric import Result
from skfric.cli import main


def test_run_writes_summary_series_and_plot(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "--L", "0.2", "--W", "0.2", "--p-ext", "0.01", "--u-end", "2e-5",
               "--record-du", "2e-6", "--out", str(out), "--quiet", "--snapshot-u", "1e-5"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("mu_m", "mu_m_first", "params", "versions", "steps", "dt", "wall_s"):
        assert key in summary
    assert summary["params"]["geometry"]["L"] == 0.2
    assert summary["params"]["loading"]["p_ext"] == 0.01
    assert summary["versions"]["scikit-fem"] != "not installed"
    result = Result.load(out)
    assert result.series["U"][-1] >= 2e-5
    assert np.all(np.diff(result.series["U"]) > 0)
    assert result.interface["p"].shape == (1, result.interface["x"].size)
    assert (out / "ratio_vs_U.png").stat().st_size > 5000
    assert "mu_M per cycle" in capsys.readouterr().out


@pytest.mark.parametrize("flag, value, name", [("--p-ext", "-0.1", "p_ext"),
                                               ("--dx", "0.3", "dx"),
                                               ("--preset", "nope", "preset"),
                                               ("--integrator", "implicit", "dt_factor")])
def test_bad_input_exits_with_the_parameter_name(flag, value, name, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", flag, value, "--u-end", "1e-5", "--quiet"])
    assert exc.value.code == 2
    assert name in capsys.readouterr().err


def test_thread_tuner_keeps_the_fastest_count_and_retries_less_when_it_loses():
    import numba

    from skfric.threads import ThreadTuner
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    tuner = ThreadTuner("auto", retry_every=2)
    assert tuner.current == 2
    tuner.measured(10.0, 10)  # 2 threads: 1 s/step
    assert tuner.current == 1  # try the other count once
    tuner.measured(1.0, 10)  # 1 thread: 0.1 s/step
    assert tuner.current == 1
    tuner.measured(1.0, 10)
    assert tuner.current == 1 and not tuner.trial
    tuner.measured(1.0, 10)  # retry_every = 2 chunks after the exploration
    assert tuner.current == 2 and tuner.trial  # a trial of the loser
    tuner.measured(10.0, 10)
    assert tuner.current == 1 and tuner.retry_every == 4  # it lost: retry half as often
    tuner.restore()
    assert numba.get_num_threads() == 2
    numba.set_num_threads(before)
    with pytest.raises(ValueError, match="threads"):
        ThreadTuner(0)


def test_run_vtk_every_writes_pvd_collections(tmp_path):
    import pyvista as pv
    out = tmp_path / "run"
    assert main(["run", "--L", "0.2", "--W", "0.2", "--u-end", "2e-5", "--record-du", "2e-6",
                 "--vtk-every", "5", "--out", str(out), "--quiet"]) == 0
    for name in ("block.pvd", "interface.pvd"):
        reader = pv.get_reader(str(out / "vtk" / name))
        assert len(reader.time_values) >= 2
    frame = pv.read(str(out / "vtk" / "interface_00000.vtu"))
    assert {"p", "sigma_fric", "slip"} <= set(frame.array_names)
