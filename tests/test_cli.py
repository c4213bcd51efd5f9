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


def test_the_run_reports_the_critical_areas_and_whether_the_records_resolve_them():
    """Every bulk slip's A_c/A_0 at the crossing of v_quasi; at the default records the
    line says that they resolve it only to a few nodes, with records dx/100000 apart not."""
    from skfric.cli.run import critical_areas
    events = [{"bulk": True, "area_c_crossing": 0.5234}, {"bulk": False, "area_c_crossing": 0.1},
              {"bulk": True, "area_c_crossing": None}]
    summary = {"events": events, "params": {"geometry": {"dx": 0.1},
                                            "numerics": {"record_du": None}}}
    line = critical_areas(summary)
    assert line.startswith("A_c/A_0 per bulk slip (at the crossing of v_quasi): 0.523, none")
    assert "records 2e-05 apart resolve it to a few nodes; --record-du 1e-06" in line
    summary["params"]["numerics"]["record_du"] = 1e-6
    assert critical_areas(summary) == ("A_c/A_0 per bulk slip (at the crossing of v_quasi): "
                                       "0.523, none")
    assert critical_areas({"events": events[1:2]}) is None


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


def test_run_vtk_every_writes_a_frame_every_n_records(tmp_path):
    """Catches a VTK cadence off by one record, frames missing from the .pvd, or frame times
    that are not the recorded times."""
    import pyvista as pv
    from skfric.vtk import read_index
    out = tmp_path / "run"
    assert main(["run", "--L", "0.2", "--W", "0.2", "--u-end", "2e-5", "--record-du", "2e-6",
                 "--vtk-every", "5", "--out", str(out), "--quiet"]) == 0
    t = Result.load(out).series["t"]
    expected = t[1::5]  # record 0 ends the relaxation; frames at records 1, 6, 11, ...
    index = read_index(out / "vtk")
    assert index["frame"].tolist() == list(range(expected.size))
    assert np.array_equal(index["t"], expected)
    for name in ("block.pvd", "interface.pvd"):
        reader = pv.get_reader(str(out / "vtk" / name))
        assert np.array_equal(reader.time_values, expected)
    frame = pv.read(str(out / "vtk" / "interface_00000.vtu"))
    assert {"p", "sigma_fric", "slip"} <= set(frame.array_names)


def _parsed_params(argv):
    """The parameters ``skfric run ARGV`` would run with (parsed, not run)."""
    import argparse
    from skfric import presets
    from skfric.cli import run, settings
    parser = argparse.ArgumentParser()
    run.add_parser(parser.add_subparsers(dest="command"))
    return presets.from_settings(settings.given(parser.parse_args(["run", *argv])))


@pytest.mark.parametrize("argv, path, value", [
    (["--preset", "iwashita2023-corrected"], ("material", "eta1"), 1.41),
    (["--L", "2"], ("geometry", "L"), 2.0),
    (["--W", "3"], ("geometry", "W"), 3.0),
    (["--H", "2"], ("geometry", "H"), 2.0),
    (["--dx", "0.05"], ("geometry", "dx"), 0.05),
    (["--p-ext", "0.004"], ("loading", "p_ext"), 0.004),
    (["--v-rod", "4e-5"], ("loading", "v_rod"), 4e-5),
    (["--v-rod", "4e-5"], ("law", "v_e"), 0.025 * 4e-5),
    (["--law", "coulomb:mu_s=0.3,mu_k=0.2"], ("law", "mu_k"), 0.2),
    (["--law", "coulomb"], ("law", "name"), "coulomb"),
    # a velocity-weakening spec changes what it names and keeps the preset's v_c (it once
    # fell back to the law class's 3.4e-4, the 2023 text's value, under the corrected preset)
    (["--law", "velocity-weakening:mu_k=0.12"], ("law", "mu_k"), 0.12),
    (["--law", "velocity-weakening:mu_k=0.12"], ("law", "v_c"), 4.81e-4),
    (["--preset", "iwashita2023", "--law", "velocity-weakening:mu_k=0.12"], ("law", "v_c"),
     3.4e-4),
    (["--law", "velocity-weakening"], ("law", "v_c"), 4.81e-4),
    (["--u-end", "0.05"], ("u_end",), 0.05),
    (["--stop-after-events", "2"], ("stop_after_events",), 2),
    (["--until-stationary", "6"], ("until_stationary",), 6),
    (["--snapshot-u", "0.01,0.02"], ("snapshot_u",), [0.01, 0.02]),
    (["--snapshot-du", "0.01", "--u-end", "0.03"], ("snapshot_u",), [0.01, 0.02, 0.03]),
    (["--record-du", "1e-5"], ("numerics", "record_du"), 1e-5),
    (["--dt", "1e-4"], ("numerics", "dt"), 1e-4),
    (["--integrator", "implicit", "--dt-factor", "50"], ("numerics", "dt_factor"), 50.0),
])
def test_each_run_flag_reaches_its_parameter(argv, path, value):
    """Catches a flag that is parsed but never reaches the parameters (or reaches the wrong
    one)."""
    d = _parsed_params(argv).to_dict()
    for key in path:
        d = d[key]
    assert d == pytest.approx(value, rel=1e-12) if not isinstance(value, str) else d == value


def test_no_flags_is_the_library_default_case():
    """Catches a command line whose defaults drift from the library's default case."""
    from skfric import default_params
    assert _parsed_params([]) == default_params()


def test_skfric_run_gives_the_series_of_skfric_run_with_the_same_parameters(tmp_path):
    """Catches a command line that runs something other than what its parameters say (a
    flag applied twice, a different time step or recording)."""
    import skfric
    out = tmp_path / "run"
    argv = [*_TINY, "--u-end", "2e-5", "--snapshot-u", "1e-5"]
    assert main(["run", *argv, "--out", str(out)]) == 0
    cli_result = Result.load(out)
    api_result = skfric.run(_parsed_params(argv), threads=1)
    assert cli_result.summary["params"] == api_result.summary["params"]
    for name, column in api_result.series.items():
        assert np.array_equal(cli_result.series[name], column), name
    for name, field in api_result.interface.items():
        assert np.array_equal(cli_result.interface[name], field), name


# ------------------------------------------------------------------ restarts and folders
_TINY = ["--L", "0.2", "--W", "0.2", "--p-ext", "0.01", "--record-du", "2e-6", "--quiet",
         "--threads", "1"]


def _exit_code(argv, capsys) -> tuple[int, str]:
    """Exit status of ``skfric argv`` and what it wrote to stderr."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def test_resume_extends_the_run_by_u_end_and_snapshot_u(tmp_path):
    """Catches a resume that ignores --u-end/--snapshot-u (it once took every parameter from
    the checkpoint and silently ran nothing further)."""
    out = tmp_path / "run"
    assert main(["run", *_TINY, "--u-end", "2e-5", "--out", str(out)]) == 0
    steps = json.loads((out / "summary.json").read_text())["steps"]
    assert main(["run", "--resume", str(out), "--u-end", "4e-5", "--snapshot-u", "3e-5",
                 "--until-stationary", "5", "--quiet", "--threads", "1"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["u_end"] == 4e-5
    assert summary["params"]["snapshot_u"] == [3e-5]
    assert summary["params"]["until_stationary"] == 5 and summary["stopped_by"] == "u_end"
    assert summary["steps"] > 1.8 * steps
    result = Result.load(out)
    assert result.series["U"][-1] >= 4e-5
    assert result.interface["U"].tolist() == [pytest.approx(3e-5, abs=2e-6)]


def test_resume_refuses_a_changed_parameter_flag_and_names_it(tmp_path, capsys):
    """Catches a resume that ignores a flag it cannot honour (a different P_ext, law or dx
    would silently continue the checkpoint's run)."""
    out = tmp_path / "run"
    assert main(["run", *_TINY, "--u-end", "1e-5", "--out", str(out)]) == 0
    for flag, value in (("--p-ext", "0.02"), ("--law", "coulomb"), ("--dx", "0.05"),
                        ("--integrator", "implicit")):
        code, err = _exit_code(["run", "--resume", str(out), flag, value, "--quiet"], capsys)
        assert code == 2 and flag in err and "checkpoint" in err, (flag, err)
    # the same values as the checkpoint's are accepted, the law as a fresh run reads it
    # and the rod's side as the 0.1 H that the checkpoint's None stands for
    assert main(["run", "--resume", str(out), "--p-ext", "0.01", "--L", "0.2", "--quiet",
                 "--rod-side", "0.1",
                 "--law", "velocity-weakening:mu_s=0.38", "--threads", "1",
                 "--u-end", "1.2e-5"]) == 0


def _vtk_files(folder):
    return {p.name: p.stat().st_mtime_ns for p in sorted(folder.glob("*.vtu"))}


def test_resumed_vtk_series_continues_without_lost_or_overwritten_frames(tmp_path):
    """Catches a resumed run that numbers its VTK frames from 0 again: it overwrote the
    earlier frames, left orphans and a .pvd listing only its own frames."""
    whole, part = tmp_path / "whole", tmp_path / "part"
    vtk = ["--vtk-every", "3", "--checkpoint-every", "600"]
    assert main(["run", *_TINY, *vtk, "--u-end", "4e-5", "--out", str(whole)]) == 0
    assert main(["run", *_TINY, *vtk, "--u-end", "3e-5", "--out", str(part)]) == 0
    # as if killed: drop the newest checkpoint, so frames exist past the one resumed from
    newest = sorted((part / "checkpoints").glob("ckpt-*.npz"))[-1]
    newest.unlink()
    before = _vtk_files(part / "vtk")
    assert main(["run", "--resume", str(part), "--u-end", "4e-5", "--quiet", "--threads",
                 "1", *vtk]) == 0
    after = _vtk_files(part / "vtk")
    assert list(after) == list(_vtk_files(whole / "vtk"))  # same frames, no orphans
    assert all(after[name] == mtime for name, mtime in before.items())  # none rewritten
    for name in ("frames.csv", "block.pvd", "interface.pvd"):
        assert (part / "vtk" / name).read_text() == (whole / "vtk" / name).read_text()


def test_default_folder_names_the_law_and_integrator_and_is_never_overwritten(
        tmp_path, monkeypatch, capsys):
    """Catches a default --out that leaves the law out (``--law coulomb`` wrote into the
    default run's folder) and a second run that overwrote a finished one."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", *_TINY, "--u-end", "1e-5", "--checkpoint-every", "100"]) == 0
    assert main(["run", *_TINY, "--u-end", "1e-5", "--law", "coulomb"]) == 0
    folders = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(folders) == 2 and any("law-coulomb" in f for f in folders)
    first = tmp_path / "runs" / min(folders, key=len)
    stamp = (first / "summary.json").stat().st_mtime_ns
    code, err = _exit_code(["run", *_TINY, "--u-end", "1e-5"], capsys)
    assert code == 2 and "--force" in err and "--resume" in err
    assert (first / "summary.json").stat().st_mtime_ns == stamp
    assert main(["run", *_TINY, "--u-end", "1e-5", "--force"]) == 0
    # only the new run's final checkpoint: none of the old run's is left for a --resume
    steps = json.loads((first / "summary.json").read_text())["steps"]
    assert [p.name for p in (first / "checkpoints").iterdir()] == [f"ckpt-{steps:012d}.npz"]
    from skfric.presets import from_settings
    from skfric.cli.run_folder import default_out
    given = {"integrator": "implicit", "dt_factor": 50.0}
    assert "implicit50" in default_out(from_settings(given), given).name
    given = {"relax": "static"}
    assert default_out(from_settings(given), given).name.endswith("_relax-static")
    given = {"rod_side": 0.2}
    assert default_out(from_settings(given), given).name.endswith("_rod0.2")


def test_rod_side_flag_sets_a_rod_of_whole_cells(capsys):
    """Catches a ``--rod-side`` that is parsed but not passed on to the mesh: a rod of side
    0.2 at dx = 0.1 holds the 3 x 3 nodes of the face y = 0 centred at (W/2, H/2), the
    default rod (0.1 H) the single node there; a side of 1.5 dx is refused by name."""
    from skfric.mesh import build_mesh
    from skfric.presets import from_settings
    for side, count in ((None, 1), (0.2, 9)):
        p = from_settings({} if side is None else {"rod_side": side})
        block = build_mesh(p.geometry, p.loading)
        xyz = block.mesh.p[:, block.rod_nodes]
        assert block.rod_nodes.size == count
        assert np.allclose(xyz[1], 0.0)
        assert np.allclose(xyz[[0, 2]].mean(axis=1), [1.0, 0.5])
    code, err = _exit_code(["run", "--rod-side", "0.15", "--u-end", "1e-5"], capsys)
    assert code == 2 and "rod_side" in err


# ------------------------------------------------------------------ conventions
def test_list_flags_take_spaces_and_commas_alike(capsys):
    """Catches list flags that parse only one of the two forms (``--p-ext 0.004,0.012`` was
    a usage error for ``skfric theory``)."""
    from skfric.cli import theory
    outputs = []
    for argv in (["0.004", "0.012"], ["0.004,0.012"], ["0.004,", "0.012"]):
        assert main(["theory", "--p-ext", *argv, "--json"]) == 0
        outputs.append([r["p_ext"] for r in json.loads(capsys.readouterr().out)])
    assert outputs == [[0.004, 0.012]] * 3
    assert theory  # the subcommand's module
    code, err = _exit_code(["theory", "--p-ext", "0.004,x"], capsys)
    assert code == 2 and "--p-ext" in err


def _subcommands():
    from skfric.cli import build_parser
    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    return sub.choices


def test_every_flag_has_help_and_no_development_wording():
    """Catches flags without help text, and help that talks about the project's own history
    ("issue 7", "later issues") instead of the physics."""
    import re
    for name, parser in _subcommands().items():
        for action in parser._actions:
            if action.option_strings and action.dest != "help":
                assert action.help, f"skfric {name} {action.option_strings[0]} has no help"
        text = parser.format_help()
        assert not re.search(r"\bissues?\b|prototype|\bTODO\b", text), (name, text)


def test_same_thing_same_flag_across_subcommands():
    """Catches one setting spelt two ways (``--n-events`` in ``theory`` for what ``run``
    calls ``--stop-after-events``; ``--alpha`` beside ``--alpha-a/--alpha-b``)."""
    flags = {name: {s for a in p._actions for s in a.option_strings}
             for name, p in _subcommands().items()}
    assert "--stop-after-events" in flags["theory"] and "--n-events" not in flags["theory"]
    assert {"--alpha-a", "--alpha-b"} <= flags["theory"] & flags["figures"]
    assert "--alpha" not in flags["theory"]
    for name in ("run", "sweep"):
        assert {"--snapshot-du", "--stop-after-events", "--u-end"} <= flags[name]


def _setting_actions(parser) -> dict:
    from skfric import presets
    actions = [a for a in parser._actions if a.dest in presets.SETTINGS]
    assert len(actions) == len({a.dest for a in actions}), "a setting with two flags"
    return {a.dest: a for a in actions}


def test_run_and_sweep_share_one_flag_per_setting():
    """Catches the settings' flags written twice (``run`` and ``sweep`` described them
    separately and their help and defaults drifted), a setting without a flag or with two,
    and a flag the sweep offers that the sweep's cases refuse."""
    from skfric import presets, sweep
    from skfric.cli import settings
    assert sorted(e.setting for e in settings.table()) == sorted(presets.SETTINGS)
    commands = _subcommands()
    run, swept = _setting_actions(commands["run"]), _setting_actions(commands["sweep"])
    assert set(run) == set(presets.SETTINGS)
    assert set(swept) == set(sweep.SETTINGS)
    for name, action in swept.items():
        assert action.option_strings == run[name].option_strings == ["--" + name.replace(
            "_", "-")]
        assert action.help == run[name].help
        # a yes/no setting is a bare flag in run (no value, so no metavar)
        assert action.metavar == run[name].metavar or run[name].nargs == 0
        assert action.default is None and run[name].default is None  # the preset decides
        assert action.nargs == "+"
    from skfric.cli.sweep import NAME_ORDER
    assert sorted(NAME_ORDER) == sorted(sweep.SETTINGS)  # every swept setting, once


def test_sweep_case_names_keep_their_order():
    """Catches case folders renamed by a new order of the flags (a rerun of an earlier
    sweep would no longer find its cases)."""
    from skfric.cli import build_parser
    from skfric.cli.sweep import cases_from_args
    args = build_parser().parse_args(["sweep", "--out", "unused", "--dx", "0.1", "0.05",
                                      "--p-ext", "0.004", "0.012"])
    assert cases_from_args(args)[0].name == "P0.004_dx0.1"


def test_setting_help_shows_the_library_defaults():
    """Catches a default number copied into the help text instead of read from
    :func:`skfric.presets.preset` and :class:`skfric.params.Numerics`."""
    import inspect

    from skfric import presets
    from skfric.params import Numerics
    keywords = inspect.signature(presets.preset).parameters
    helps = {a.dest: a.help for a in _subcommands()["run"]._actions}
    for name in ("L", "W", "H", "dx", "p_ext"):
        assert f"(default {keywords[name].default:g})" in helps[name], name
    assert f"(default {presets.DEFAULT_U_END:g})" in helps["u_end"]
    assert f"(default {keywords['name'].default})" in helps["preset"]
    assert f"(default {Numerics().integrator})" in helps["integrator"]
    assert f"{Numerics().safety:g} x the stable step" in helps["dt"]
    assert f"v_e = {presets.VE_OVER_VROD:g} V_rod" in helps["law"]


def test_theory_and_figures_alpha_defaults_are_the_models():
    """Catches thickness parameters copied into the command line instead of taken from the
    model modules."""
    from skfric.analysis import large_l, large_w, otsuki2013
    defaults = {name: {a.dest: a.default for a in p._actions}
                for name, p in _subcommands().items()}
    for name in ("theory", "figures"):
        assert defaults[name]["alpha_a"] == large_l.ALPHA_A
        assert defaults[name]["alpha_b"] == large_w.ALPHA_B
    assert defaults["theory"]["alpha_2013"] == otsuki2013.ALPHA


def test_version_flag(capsys):
    """Catches a missing ``skfric --version``."""
    import skfric
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"skfric {skfric.__version__}"


def test_progress_off_a_terminal_is_a_few_lines_for_relaxation_and_loading(capsys):
    """Catches a progress bar that writes carriage-return updates into a log (megabytes for
    the default run) and a relaxation that shows no progress at all."""
    from skfric import Simulation, preset
    sim = Simulation(preset(L=0.2, W=0.2, p_ext=0.01, u_end=4e-5))
    sim.run(progress=True, threads=1)
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.splitlines()
    assert any(line.startswith("relaxation t") for line in lines)
    assert any(line.startswith("U: ") for line in lines)
    assert len(lines) <= 6  # a second or two of run: a first and a last line per stage


def test_no_development_wording_in_the_library():
    """Catches docstrings and comments that refer to the project's own history ("issue 7",
    "the prototype") instead of saying what the code does."""
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    pattern = re.compile(r"\bissues?\b|\bprototype\b|later sessions?", re.IGNORECASE)
    found = [f"{path.relative_to(root)}:{k}: {line.strip()}"
             for folder in ("skfric", "laws", "examples", "benchmarks")
             for path in sorted((root / folder).rglob("*.py"))
             for k, line in enumerate(path.read_text().splitlines(), 1)
             if pattern.search(line)]
    assert not found, "\n".join(found)
