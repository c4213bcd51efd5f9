"""The benchmarks' bookkeeping: references, pairings and perturbations.

``benchmarks/adaptive_vs_explicit.py`` compares runs with an explicit record of the same
case, dx and U; since explicit runs at other steps (``--explicit-safety``) are stored in
the same files, a wrong choice would silently measure a table against the wrong run.
``benchmarks/adaptive_continuation.py`` perturbs a common state as a run's name says; a
perturbation of the wrong size or components would measure the wrong sensitivity.
``benchmarks/keep_campaign.py`` keeps the campaign's cases and writes their tables into
``docs/reproducing.md``; a page that lags behind the kept cases would report other runs.
"""

import importlib.util
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "adaptive"


def _benchmark(name):
    """The script ``benchmarks/<name>.py`` as a module."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def bench():
    return _benchmark("adaptive_vs_explicit")


def _record(integrator, safety, mu, tol=None):
    return {"case": "c", "dx": 0.1, "u_end": 0.06, "integrator": integrator, "tol": tol,
            "safety": safety, "bulk": [{"mu_m": mu}]}


def test_the_reference_is_the_explicit_run_at_the_asked_step(bench):
    records = [_record("explicit", 0.9, 1.0), _record("explicit", 0.45, 2.0),
               _record("adaptive", 0.9, 3.0, tol=1e-3), _record("explicit", 0.225, 4.0)]
    assert bench._reference(records, "c", 0.1, 0.06)["bulk"][0]["mu_m"] == 1.0
    assert bench._reference(records, "c", 0.1, 0.06, 0.45)["bulk"][0]["mu_m"] == 2.0
    assert bench._reference(records, "c", 0.1, 0.06, 0.9)["bulk"][0]["mu_m"] == 1.0
    assert bench._reference(records, "c", 0.1, 0.06, 0.1) is None
    assert bench._reference(records, "c", 0.1, 0.07) is None


def test_records_without_a_safety_are_at_the_default_step(bench):
    """The records stored before ``--explicit-safety`` carry no ``safety``."""
    old = _record("explicit", None, 1.0)
    del old["safety"]
    assert bench._safety_label(old) == ""
    assert bench._reference([old], "c", 0.1, 0.06)["bulk"][0]["mu_m"] == 1.0
    assert bench._safety_label(_record("explicit", 0.45, 1.0)) == "s0.45"
    assert bench._safety_label(_record("adaptive", 0.45, 1.0, tol=1e-3)) == ""


def test_the_reference_has_the_same_record_spacing(bench):
    """A_c/A_0 depends on the records' spacing: a run with records ``1e-6`` apart is
    compared with the explicit run of the same spacing, a default one with a default one
    (records stored before ``--record-du`` carry none: the default)."""
    dense = dict(_record("explicit", 0.9, 2.0), record_du=1e-6)
    records = [_record("explicit", 0.9, 1.0), dense]
    assert bench._reference(records, "c", 0.1, 0.06)["bulk"][0]["mu_m"] == 1.0
    assert bench._reference(records, "c", 0.1, 0.06, record_du=1e-6)["bulk"][0]["mu_m"] == 2.0
    assert bench._reference(records, "c", 0.1, 0.06, record_du=2e-6) is None


def test_the_stored_dense_records_are_pairs_at_the_same_spacing(bench):
    """Every case of ``dense_records.jsonl`` has an explicit and an adaptive run with the
    same records, each bulk slip with both A_c/A_0 (the docs' table)."""
    records = [json.loads(line) for line in open(RESULTS / "dense_records.jsonl")]
    for r in records:
        if r["integrator"] == "adaptive":
            ref = bench._reference(records, r["case"], r["dx"], r["u_end"],
                                   record_du=r["record_du"])
            assert ref is not None and r["record_du"] <= r["dx"] / 50000  # 10x the default
            assert len(ref["bulk"]) == len(r["bulk"])
            assert all(e["area_c_crossing"] is not None for e in r["bulk"] + ref["bulk"])
    assert {r["case"] for r in records} == {"small", "L0.5_W0.5_P0.006", "L1_W1_P0.012",
                                            "L1_W1_P0.004", "L4_W1_P0.006", "default"}


def test_the_stored_half_step_records_are_at_half_the_step():
    """Every record of the half-step file ran at 0.45 of the stable step, so that the docs'
    table of the reference's own step is what its title says."""
    records = [json.loads(line) for line in open(RESULTS / "explicit_half_step.jsonl")]
    assert {r["case"] for r in records} == {"small", "L0.5_W0.5_P0.006", "L1_W1_P0.012",
                                            "L1_W1_P0.004", "default"}
    assert all(r["integrator"] == "explicit" and r["safety"] == 0.45 for r in records)


def test_the_halving_table_pairs_each_tolerance_with_its_half(bench):
    """``--halving`` compares a run with the run at half its tolerance, slip by slip, and
    with no other: 1e-3 with 5e-4 and 5e-4 with 2.5e-4, never 1e-3 with 2.5e-4 or an
    explicit run."""
    runs = [_record("adaptive", None, 0.2704, tol=1e-3),
            _record("adaptive", None, 0.2717, tol=5e-4),
            _record("adaptive", None, 0.2715, tol=2.5e-4), _record("explicit", 0.9, 0.3)]
    for r, steps in zip(runs, (15357, 24315, 38279, 1)):
        r.update(steps=steps, bulk=[{"mu_m": r["bulk"][0]["mu_m"], "area_c": 0.4}])
    lines = bench.halvings(runs)
    assert len(lines) == 2
    assert "tol 0.001 -> 0.0005: d mu_M +0.48 %" in lines[0]
    assert "tol 0.0005 -> 0.00025: d mu_M -0.07 %" in lines[1]


def test_a_continuation_perturbs_the_state_as_its_name_says():
    """``nudgeE@S`` adds ``E`` times the displacement scale to every x and y DOF (none to
    z), ``kickE@S`` ``E v_rod`` to every velocity, each with its own seed; ``floorF``
    belongs to adaptive runs only."""
    cont = _benchmark("adaptive_continuation")
    assert cont.split_name("tol2.5e-4/floor0.25") == ("tol2.5e-4", {"floor": 0.25})
    assert cont.split_name("explicit/nudge2.5e-4@3") == ("explicit", {"nudge": (2.5e-4, 3)})
    assert cont.split_name("explicit0.45/kick1e-6") == ("explicit0.45", {"kick": (1e-6, 0)})
    with pytest.raises(SystemExit, match="floorF"):
        cont.split_name("explicit/floor0.5")

    def perturbed(name):  # a loop's state after set_state of zero velocities, unit u
        loop = SimpleNamespace(u=np.zeros(3000), v=np.zeros(3000), v_rod=2e-5, t=0.0)
        cont.set_state(loop, name, 5.0, {"u": np.ones(3000), "v": np.zeros(3000)},
                       length=0.006)
        assert loop.t == 5.0
        return loop.u - 1.0, loop.v

    du, dv = perturbed("tol1e-3/nudge1e-3@1")
    assert np.all(du[2::3] == 0.0) and np.all(dv == 0.0)
    assert np.std(np.concatenate([du[0::3], du[1::3]])) == pytest.approx(6e-6, rel=0.1)
    du, dv = perturbed("tol1e-3/kick1e-2@1")
    assert np.all(du == 0.0) and np.std(dv) == pytest.approx(2e-7, rel=0.1)
    assert not np.array_equal(perturbed("tol1e-3/nudge1e-3@2")[0],
                              perturbed("tol1e-3/nudge1e-3@1")[0])


def test_keep_campaign_keeps_only_completed_cases_and_a_rerun_skips_them(tmp_path):
    """Catches a kept campaign folder that a rerun of its sweep would recompute (a kept case
    must count as finished with its two files alone), a kept unfinished case, and a table
    row whose numbers are not the summary's."""
    keep = _benchmark("keep_campaign")
    from skfric.sweep import Case, case_state
    stored = json.loads((ROOT / "benchmarks/results/campaign/relax-W2-P0.006-h10/"
                         "relax-static.json").read_text())
    settings = {"relax": "static", "until_stationary": 5, "u_end": 0.2}
    case = Case("relax-static", settings)
    runs = tmp_path / "runs"
    done = runs / "cases" / case.name
    done.mkdir(parents=True)
    from skfric.sweep import write_case_record
    write_case_record(done, case, case.params())
    (done / "summary.json").write_text(json.dumps(stored))
    (done / "timeseries.npz").write_bytes(b"not kept")
    pending = runs / "cases" / "pending"
    pending.mkdir()
    (pending / "summary.json").write_text(json.dumps({**stored, "status": "interrupted"}))
    kept = tmp_path / "kept"
    assert keep.keep(runs, kept) == ["relax-static"]
    assert sorted(p.name for p in (kept / "cases" / case.name).iterdir()) == list(keep.KEPT)
    assert case_state(case, kept).status == "completed"
    cells = keep.table([kept]).splitlines()[2].split(" | ")
    assert cells[7] == "0.2923 (0.0340)"  # the first bulk event, at its U
    assert cells[8] == "0.2960 ± 0.0022 (period 2)"
    assert cells[9] == "0.590, 0.588" and cells[11] == "5 / 5" and cells[12] == "bulk_cap"


def test_keep_campaign_keeps_an_interrupted_case_apart_until_it_completes(tmp_path):
    """Catches an interrupted case kept where a sweep would take it as finished (it must not
    be in ``cases/``), one that is not kept at all (its events would be lost with the
    machine), a completed case's record replaced by a later interrupted run, and an
    interrupted record that outlives the case's completion."""
    keep = _benchmark("keep_campaign")
    from skfric.sweep import Case, case_state, write_case_record
    stored = json.loads((ROOT / "benchmarks/results/campaign/relax-W2-P0.006-h10/"
                         "relax-static.json").read_text())
    case = Case("relax-static", {"relax": "static", "until_stationary": 5, "u_end": 0.2})
    runs, kept = tmp_path / "runs", tmp_path / "kept"
    folder = runs / "cases" / case.name
    write_case_record(folder, case, case.params())
    interrupted = {**stored, "status": "interrupted", "stopped_by": None, "U_end": 0.0512}
    (folder / "summary.json").write_text(json.dumps(interrupted))
    assert keep.keep(runs, kept) == ["relax-static (interrupted)"]
    assert not (kept / "cases").exists()
    assert case_state(case, kept).status != "completed"
    assert [f.name for f, _ in keep.interrupted_cases(kept)] == ["relax-static"]
    cells = keep.interrupted_table([kept]).splitlines()[2].split(" | ")
    assert cells[7] == "0.2923 (0.0340)"  # the first bulk event so far, at its U
    assert cells[12] == "interrupted at U = 0.0512"
    assert keep.interrupted_table([tmp_path / "none"]) == "No interrupted case is kept."

    (folder / "summary.json").write_text(json.dumps(stored))  # the case completed
    assert keep.keep(runs, kept) == ["relax-static"]
    assert keep.interrupted_cases(kept) == []
    assert case_state(case, kept).status == "completed"
    (folder / "summary.json").write_text(json.dumps(interrupted))  # an extension, stopped
    assert keep.keep(runs, kept) == []
    assert json.loads((kept / "cases" / case.name / "summary.json").read_text()) == stored


def test_keep_campaign_compares_each_case_with_eq6_at_its_own_critical_area():
    """Catches the comparison using the wrong A_c (eq. 6 takes the area just before bulk
    sliding, at the crossing of v_quasi), the wrong value of a case that is not stationary
    (its last bulk slip) or theory lines from other parameters than the case's (the large-W
    model at the default case is 0.3102 with the corrected values, 0.3000 with the printed
    ones: `skfric theory`)."""
    keep = _benchmark("keep_campaign")
    kept = ROOT / "benchmarks/results/campaign/h10-rod/cases"
    stationary = json.loads((kept / "W2_rod_side0.1/summary.json").read_text())
    c = keep.comparison(stationary)
    law = stationary["params"]["law"]
    assert c["which"] == "stationary" and c["mu_m"] == stationary["mu_m_stationary"]
    assert c["area"] == stationary["A_c_crossing_stationary"]
    assert c["eq6"] == pytest.approx(law["mu_k"] + (law["mu_s"] - law["mu_k"]) * c["area"],
                                     rel=1e-12)
    assert c["large_w"] == pytest.approx(0.3102, abs=5e-5)
    assert c["large_l"] == pytest.approx(law["mu_s"])  # L/H = 1: the whole interface slips
    irregular = json.loads((kept / "W4_rod_side0.2/summary.json").read_text())
    assert not irregular["stationary"]
    bulk = [e["mu_m"] for e in irregular["events"] if e["bulk"]]
    c = keep.comparison(irregular)
    assert c["mu_m"] == bulk[-1] and c["area"] == irregular["A_c_crossing_over_A0"][-1]
    later = np.array(bulk[1:])
    assert c["which"] == f"last; later {later.mean():.4f} ± {later.std():.4f}"
    table = keep.compare([ROOT / "benchmarks/results/campaign/h10-rod"])
    assert f"| W4_rod_side0.2 | 1 | 4 | 0.006 | {bulk[-1]:.4f} ({c['which']}) |" in table


def test_keep_campaign_writes_its_tables_between_their_markers_only(tmp_path):
    """Catches a docs update that drops the text around the tables or leaves a stale row."""
    keep = _benchmark("keep_campaign")
    kept = [ROOT / "benchmarks/results/campaign/h10-rod"]
    page = tmp_path / "page.md"
    page.write_text("intro\n<!-- campaign table: cmd -->\n| stale |\n<!-- end of the campaign "
                    "table -->\nmiddle\n<!-- comparison table: x -->\n<!-- end of the "
                    "comparison table -->\nthen\n<!-- interrupted table: y -->\n| old |\n"
                    "<!-- end of the interrupted table -->\nend\n")
    keep.write_docs(page, kept)
    text = page.read_text()
    assert "| stale |" not in text and "| old |" not in text
    assert text.startswith("intro\n<!-- campaign table: cmd -->\n" + keep.table(kept) + "\n")
    assert ("middle\n<!-- comparison table: x -->\n" + keep.compare(kept)
            + "\n<!-- end of the comparison table -->\nthen\n") in text
    assert text.endswith("then\n<!-- interrupted table: y -->\n" + keep.interrupted_table(kept)
                         + "\n<!-- end of the interrupted table -->\nend\n")


def test_the_reproducing_page_shows_every_kept_campaign_case():
    """Catches a case kept in the repository whose tables were not rewritten into the page
    (``keep_campaign.py docs``), a kept family that the page's tables leave out, or a kept
    case that the page's prose never names (the trends, point by point, are written by
    hand: the mu_M the figures plot for each case must be among their numbers)."""
    import re
    keep = _benchmark("keep_campaign")
    page = (ROOT / "docs" / "reproducing.md").read_text()
    command = re.search(r"<!-- campaign table: python benchmarks/keep_campaign.py docs "
                        r"docs/reproducing.md (.+?) -->", page).group(1)
    folders = [ROOT / f for f in command.split()]
    kept = sorted(d.name for d in (ROOT / "benchmarks/results/campaign").iterdir()
                  if (d / "cases").is_dir() or (d / keep.INTERRUPTED).is_dir())
    assert sorted(f.name for f in folders) == kept
    for name, make in keep.MARKED.items():
        start = page.index("-->", page.index(f"<!-- {name}: ")) + len("-->")
        shown = page[start:page.index(f"<!-- end of the {name} -->")]
        assert shown.strip() == make(folders).strip(), f"the {name} is stale"
    prose = "\n".join(line for line in page.splitlines() if not line.startswith("|"))
    missing = [f"{sweep.name}/{folder.name} ({c['mu_m']:.4f})"
               for sweep in folders for folder, summary in keep.completed_cases(sweep)
               if (c := keep.comparison(summary)) is not None
               and f"{c['mu_m']:.4f}" not in prose]
    assert not missing, f"not in the prose of docs/reproducing.md: {', '.join(missing)}"
