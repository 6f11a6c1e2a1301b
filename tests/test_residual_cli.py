"""The ``residual`` and ``residual-survey`` subcommands in-process: the readable summary line by line (on
results made up here, so that each line's source is known), the options, the deprecated ``--json FILE``, the
errors named, and the survey's cells, its draws and its printout.
"""
import argparse
import json

import numpy as np
import pytest

from analysis import cli, residual, residual_survey, synthetic
from analysis.residual import cli as residual_cli


def result_of(**over):
    """A diagnosis result as diagnose returns it, with the fields summary reads; ``over`` replaces fields."""
    out = {
        "effects": [{"effect": "offset", "parameters": {"c": 1.23456}, "rmse_after": 0.31234,
                     "mechanism": {"name": "out-of-plane resistance", "switch": "shoulder_pressure_coefficient"}},
                    {"effect": "harmonic", "parameters": {"amplitude": 0.5, "frequency": 12.0, "phase": -1.0},
                     "rmse_after": 0.2}],
        "explained": True, "n_points": 120, "x_range": [0.05, 6.0], "rmse_before": 1.5, "rmse_after": 0.2,
        "r2_before": 0.5, "r2_after": 0.99, "noise_sigma": 0.21234, "noise_lag1_autocorrelation": 0.31234,
        "records": {"n_dropped_measured": 2, "n_dropped_simulated": 1, "n_merged_measured": 3, "n_outliers": 4,
                    "overlap": {"fraction_of_measured_range": 0.987654}},
        "verdict": {"ljung_box": {"p_value": 0.41234}, "lack_of_fit": {"delta_bic": -3.456},
                    "change_point": {"delta_bic": 2.345}, "phi_at_bound": False},
        "selection": {"at_precision": False, "precision_floor": 1e-6, "ambiguous_with": []},
        "stages": [{"stage": 1, "effect": "offset", "delta_bic": {"offset": 40.04, "scale": 12.34}},
                   {"stage": "pairs", "effect": "none", "delta_bic": {"offset+drift": 1.26}}],
    }
    out.update(over)
    return out


TESTS = "Ljung-Box p 0.412, lack-of-fit dBIC -3.5, change-point dBIC 2.3, phi at bound False"


def test_the_summary_of_an_explained_diagnosis():
    out = residual.summary(result_of())
    assert out["effect 1"] == ("offset (c=1.235) -> rmse 0.3123; mechanism: out-of-plane resistance "
                               "(switch shoulder_pressure_coefficient)")
    assert out["effect 2"] == "harmonic (amplitude=0.5, frequency=12, phase=-1) -> rmse 0.2"  # no mechanism given
    assert "effects" not in out
    assert (out["n_points"], out["x_range"], out["rmse_before"], out["rmse_after"], out["r2_before"],
            out["r2_after"]) == (120, [0.05, 6.0], 1.5, 0.2, 0.5, 0.99)
    assert out["noise"] == "AR(1): sigma 0.2123, lag-1 correlation 0.312"
    assert out["records"] == ("2 + 1 rows with NaN dropped (measured + simulated), 3 repeated x averaged, "
                              "4 outliers set aside, overlap 98.8 % of the measured range")
    assert out["verdict"] == f"explained: what is left is noise ({TESTS})"
    assert out["stage 1"] == "-> offset  (dBIC over the stage's base: offset 40.0, scale 12.3)"
    assert out["stage pairs"] == "-> none  (dBIC over the stage's base: offset+drift 1.3)"
    assert "ambiguous_with" not in out and "mechanism" not in out and "switch" not in out


def test_the_summary_names_the_mechanism_and_the_rivals():
    out = residual.summary(result_of(mechanism={"name": "out-of-plane resistance", "switch": "rail_panel_load_kN"},
                                     selection={"at_precision": False, "precision_floor": 1e-6,
                                                "ambiguous_with": ["scale", "drift"]}))
    assert out["mechanism"] == "out-of-plane resistance" and out["switch"] == "rail_panel_load_kN"
    assert out["ambiguous_with"] == ["scale", "drift"]


def test_the_summary_outside_the_catalogue_names_no_mechanism():
    verdict = {"ljung_box": {"p_value": 1e-5}, "lack_of_fit": {"delta_bic": 25.04},
               "change_point": {"delta_bic": None}, "phi_at_bound": True}
    out = residual.summary(result_of(explained=False, verdict=verdict))
    assert out["verdict"] == ("outside the catalogue: best catalogue fit offset + harmonic, no mechanism named "
                              "(Ljung-Box p 1e-05, lack-of-fit dBIC 25.0, change-point dBIC n/a, phi at bound True)")
    assert out["effect 1"] == "offset (c=1.235) -> rmse 0.3123"  # the mechanism is not said when unexplained
    out = residual.summary(result_of(explained=False, effects=[], verdict=verdict))
    assert out["verdict"].startswith("outside the catalogue: best catalogue fit none, no mechanism named (")
    assert out["effects"] == "none"


def test_the_summary_of_a_residual_at_the_data_precision():
    out = residual.summary(result_of(effects=[], rmse_before=3.2e-9, stages=[],
                                     selection={"at_precision": True, "precision_floor": 1e-6, "ambiguous_with": []}))
    assert out["verdict"] == ("explained: the residual (RMSE 3.2e-09) is below 1e-06 of the measured curve's size: "
                              "rounding, no effect")
    assert out["effects"] == "none" and not any(key.startswith("stage") for key in out)


# --------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------
def write_csv(path, x, y, header="displacement_mm,resistance_kN"):
    with open(path, "w") as stream:
        stream.write(header + "\n")
        for a, b in zip(x, y):
            stream.write(f"{a:.10g},{b:.10g}\n")
    return str(path)


@pytest.fixture(scope="module")
def offset_files(tmp_path_factory):
    # the resistance shape with an offset of 1.5 kN and 1 % noise, 40 points
    folder = tmp_path_factory.mktemp("residual_cli")
    rng = np.random.default_rng(3)
    xm = np.linspace(0.1, 6.0, 40)
    ym = synthetic.resistance_kN(xm) + 1.5 + rng.normal(0, 0.2, 40)
    xs = np.linspace(0.0, 6.5, 66)
    return write_csv(folder / "m.csv", xm, ym), write_csv(folder / "s.csv", xs, synthetic.resistance_kN(xs))


def args_for(measured, simulated, *extra):
    return ["residual", "--measured", measured, "--simulated", simulated, "--x", "displacement_mm",
            "--y", "resistance_kN", *extra]


def test_the_command_prints_its_summary_and_writes_the_result(offset_files, tmp_path, capsys):
    measured, simulated = offset_files
    out = tmp_path / "r.json"
    assert cli.main(args_for(measured, simulated, "--out", str(out), "--experiment", "resistance")) == 0
    printed = capsys.readouterr()
    with open(out) as stream:
        written = json.load(stream)
    # the file: the whole result with where it came from
    assert (written["measured"], written["simulated"], written["x_column"], written["y_column"]) == (
        measured, simulated, "displacement_mm", "resistance_kN")
    assert written["effect"] == "offset" and written["experiment"] == "resistance"
    assert written["parameters"]["c"] == pytest.approx(1.5, abs=0.15)
    # stdout: the summary's lines, key: value
    lines = dict(line.strip().split(": ", 1) for line in printed.out.splitlines())
    expected = residual.summary(written)
    assert lines["effect 1"] == expected["effect 1"] and "shoulder_pressure_coefficient" in lines["effect 1"]
    assert lines["verdict"] == expected["verdict"] and lines["switch"] == "shoulder_pressure_coefficient"
    assert printed.err == ""


def test_the_command_prints_json_alone_without_writing(offset_files, tmp_path, capsys, monkeypatch):
    measured, simulated = offset_files
    monkeypatch.chdir(tmp_path)
    assert cli.main(args_for(measured, simulated, "--json")) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["effect"] == "offset" and printed["measured"] == measured and "mechanism" not in printed
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_the_old_json_file_form_with_out_writes_out_only(offset_files, tmp_path, capsys):
    measured, simulated = offset_files
    old, new = tmp_path / "old.json", tmp_path / "new.json"
    assert cli.main(args_for(measured, simulated, "--json", str(old), "--out", str(new))) == 0
    captured = capsys.readouterr()
    assert captured.err == (f"warning: 'residual --json FILE' is deprecated and will be removed in the next release; "
                            f"use '--out {old}' (and '--json' alone to print JSON)\n")
    assert new.exists() and not old.exists()
    assert "verdict" in captured.out and not captured.out.lstrip().startswith("{")  # the summary, not JSON


def test_a_diagnosis_error_names_both_files(tmp_path, capsys):
    measured = write_csv(tmp_path / "m.csv", np.linspace(0.0, 6.0, 30), np.ones(30))
    simulated = write_csv(tmp_path / "s.csv", [0.0, 0.0, 0.0], [1.0, 2.0, 3.0])
    assert cli.main(args_for(measured, simulated)) == 2
    assert capsys.readouterr().err == (f"error: {measured} vs {simulated}: simulated curve needs at least 2 distinct "
                                       f"x values\n")


def test_a_record_of_one_row_is_refused(tmp_path, capsys):
    measured = write_csv(tmp_path / "m.csv", np.linspace(0.0, 6.0, 30), np.ones(30))
    simulated = write_csv(tmp_path / "s.csv", [1.0], [1.0])
    assert cli.main(args_for(measured, simulated)) == 2
    err = capsys.readouterr().err
    assert "s.csv" in err and "m.csv" not in err


def test_rows_with_empty_cells_reach_the_diagnosis_to_be_counted(tmp_path):
    # min two rows and the non-finite kept: a file of two good rows and two empty ones is read whole
    rng = np.random.default_rng(4)
    xm = np.linspace(0.1, 6.0, 40)
    measured = write_csv(tmp_path / "m.csv", xm, 2.0 + 0.5 * xm + rng.normal(0, 0.2, 40))
    with open(tmp_path / "s.csv", "w") as stream:
        stream.write("displacement_mm,resistance_kN\n0.0,2.0\n,\n6.5,5.25\nnan,3\n")
    out = tmp_path / "r.json"
    assert cli.main(args_for(measured, str(tmp_path / "s.csv"), "--out", str(out))) == 0
    with open(out) as stream:
        written = json.load(stream)
    assert written["records"]["n_dropped_simulated"] == 2 and written["n_simulated"] == 4


def parser():
    p = argparse.ArgumentParser()
    residual.register_cli(p.add_subparsers(dest="command"))
    return p


def test_the_options_and_their_defaults():
    a = parser().parse_args(["residual", "--measured", "m", "--simulated", "s", "--x", "t", "--y", "v"])
    assert (a.measured, a.simulated, a.x, a.y, a.experiment, a.json, a.out) == ("m", "s", "t", "v", None, False, None)
    assert a.func is residual_cli.run
    a = parser().parse_args(["residual", "--measured", "m", "--simulated", "s", "--x", "t", "--y", "v", "--json",
                             "--experiment", "track", "--out", "o.json"])
    assert (a.json, a.experiment, a.out) == (True, "track", "o.json")
    a = parser().parse_args(["residual", "--measured", "m", "--simulated", "s", "--x", "t", "--y", "v", "--json",
                             "f.json"])
    assert a.json == "f.json"


@pytest.mark.parametrize("missing", ["--measured", "--simulated", "--x", "--y"])
def test_each_required_option_is_asked_for(missing, capsys):
    argv = {"--measured": "m", "--simulated": "s", "--x": "t", "--y": "v"}
    argv.pop(missing)
    with pytest.raises(SystemExit):
        parser().parse_args(["residual", *[w for kv in argv.items() for w in kv]])
    assert missing in capsys.readouterr().err


def test_an_experiment_outside_the_mechanisms_is_refused(capsys):
    with pytest.raises(SystemExit):
        parser().parse_args(["residual", "--measured", "m", "--simulated", "s", "--x", "t", "--y", "v",
                             "--experiment", "lab"])
    assert "'lab'" in capsys.readouterr().err
    for name in residual.MECHANISMS:
        assert parser().parse_args(["residual", "--measured", "m", "--simulated", "s", "--x", "t", "--y", "v",
                                    "--experiment", name]).experiment == name


# --------------------------------------------------------------------------
# The survey
# --------------------------------------------------------------------------
def test_draws_hold_what_their_class_says():
    catalogue = [e for e in residual.EFFECTS if e != "none"]
    phis, shapes = [], set()
    seen = {cls: set() for cls in residual_survey.CLASSES}
    for index in range(40):
        for cls in residual_survey.CLASSES:
            shape, effects, phi, rec = residual_survey.draw(cls, "white", index)
            shapes.add(shape)
            seen[cls].update(effects)
            phis.append(phi)
            if cls == "noise":
                assert effects == ()
            elif cls == "one":
                assert len(effects) == 1 and effects[0] in catalogue
            elif cls == "two":
                assert effects in residual_survey.identifiable_pairs(shape)
            else:
                assert len(effects) == 1 and effects[0] in synthetic.OUTSIDE
            assert set(rec) == {"x_measured", "y_measured", "x_simulated", "y_simulated", "sigma"}
            if index < 3:  # reproducible
                np.testing.assert_array_equal(residual_survey.draw(cls, "white", index)[3]["y_measured"],
                                              rec["y_measured"])
    assert shapes == set(synthetic.SHAPES) and seen["one"] == set(catalogue)
    assert seen["outside"] == set(synthetic.OUTSIDE)
    assert min(phis) >= 0.2 and max(phis) <= 0.8 and min(phis) < 0.3 and max(phis) > 0.7
    # every draw its own record: no two noise-alone draws of one shape share their noise
    noise_alone = {}
    for index in range(40):
        shape, _, _, rec = residual_survey.draw("noise", "white", index)
        noise_alone.setdefault(shape, []).append(rec["y_measured"].tobytes())
    assert all(len(set(ys)) == len(ys) for ys in noise_alone.values())
    # different cells, different draws
    assert not np.array_equal(residual_survey.draw("noise", "white", 0)[3]["y_measured"],
                              residual_survey.draw("noise", "white", 1)[3]["y_measured"])


def test_the_sizes_of_a_draws_effects(monkeypatch):
    # the parameters a draw gives synthetic.record: 0.8-1.5 times the shape's, a random sign where the effect has
    # one, the harmonic's own frequency and a random phase
    given = []
    real = synthetic.record

    def spy(shape, effects, params, **kw):
        given.append((shape, effects, params, kw))
        return real(shape, effects, params, **kw)

    monkeypatch.setattr(synthetic, "record", spy)
    for index in range(60):
        kind = synthetic.NOISE_KINDS[index % 4]
        _, _, phi, _ = residual_survey.draw("one", kind, index)
        assert given[-1][3]["noise_kind"] == kind and given[-1][3]["phi"] == phi  # the draw's noise
    ratios, signs, phases = [], {}, []
    for shape, effects, params, _ in given:
        (name,) = effects
        assert set(params) == {name}
        for key, value in params[name].items():
            ref = synthetic.EFFECTS[shape][name][key]
            if key == "frequency":
                assert value == ref
            elif key == "phase":
                phases.append(value)
            else:
                ratios.append(abs(value / ref))
                signs.setdefault(name, set()).add(np.sign(value / ref))
    assert min(ratios) >= 0.8 and max(ratios) <= 1.5 and min(ratios) < 0.85 and max(ratios) > 1.45
    assert min(phases) >= -np.pi and max(phases) <= np.pi and min(phases) < -2 and max(phases) > 2
    for name in ("offset", "scale", "drift"):
        assert signs[name] == {-1.0, 1.0}, name
    assert signs["delay"] == signs["damping"] == {1.0}  # the unsigned keep the shape's sign


def test_the_identifiable_pairs_are_those_with_little_overlap():
    for shape in synthetic.SHAPES:
        pairs = residual_survey.identifiable_pairs(shape)
        for pair in residual_survey.PAIRS:
            alike = synthetic.signature_overlap(shape, *pair) > synthetic.IDENTIFIABLE_OVERLAP
            assert (pair in pairs) is not alike, (shape, pair)
    assert len(residual_survey.PAIRS) == 15  # every pair of the six effects


@pytest.mark.parametrize("cls, kind, index", [("two", "ar1", 2), ("outside", "white", 1)])
def test_one_draws_row_is_its_diagnosis(monkeypatch, cls, kind, index):
    shape, effects, phi, rec = residual_survey.draw(cls, kind, index)
    # a diagnosis that is right for the class: the effects put in (or none, unexplained, outside the catalogue)
    made_up = ({"effects": [{"effect": e} for e in effects], "explained": True, "rmse_after": 0.5 * rec["sigma"]}
               if cls == "two" else {"effects": [{"effect": "drift"}], "explained": False, "rmse_after": 1.0})
    calls = []

    def fake(*args, **kw):
        calls.append((args, kw))
        return made_up

    monkeypatch.setattr(residual, "diagnose", fake)
    row = residual_survey._one((cls, kind, index))
    (args, kw), = calls
    assert len(args) == 4 and kw == {}
    for got, key in zip(args, ("x_measured", "y_measured", "x_simulated", "y_simulated")):
        np.testing.assert_array_equal(got, rec[key])
    assert row == {"class": cls, "noise": kind, "index": index, "shape": shape, "effects_in": list(effects),
                   "effects_found": [e["effect"] for e in made_up["effects"]], "explained": made_up["explained"],
                   "rmse_after_over_sigma": pytest.approx(made_up["rmse_after"] / rec["sigma"]), "phi": phi,
                   "right": True}
    assert type(row["right"]) is bool


def rows_for(right):
    """Made-up rows of a survey: ``right[(cls, kind)]`` the list of verdicts of that cell's draws."""
    rows = []
    for (cls, kind), verdicts in right.items():
        for i, ok in enumerate(verdicts):
            rows.append({"class": cls, "noise": kind, "index": i, "right": ok,
                         "effects_found": [] if (cls != "noise" or ok) else ["offset"]})
    return rows


def test_the_survey_tallies_its_cells(monkeypatch):
    verdicts = {("noise", "white"): [True, True, False, True], ("noise", "ar1"): [True, True, True, True],
                ("one", "white"): [True, False, False, True], ("one", "ar1"): [True, True, True, False]}
    rows = {(r["class"], r["noise"], r["index"]): r for r in rows_for(verdicts)}
    monkeypatch.setattr(residual_survey, "_one", lambda task: rows[task])
    out = residual_survey.survey(4, classes=("noise", "one"), noise_kinds=("white", "ar1"))
    assert out["draws_per_cell"] == 4 and out["rmse_tolerance"] == residual_survey.RMSE_TOLERANCE
    assert out["cells"] == {"noise/white": {"draws": 4, "right_fraction": 0.75},
                            "noise/ar1": {"draws": 4, "right_fraction": 1.0},
                            "one/white": {"draws": 4, "right_fraction": 0.5},
                            "one/ar1": {"draws": 4, "right_fraction": 0.75}}
    assert out["worst_cell"] == "one/white"
    assert out["false_effect_rate"] == {"white": 0.25, "ar1": 0.0}
    assert out["wrong"] == [r for r in rows.values() if not r["right"]]
    assert out["pairs_left_out"]["resistance"] == [list(p) for p in residual_survey.PAIRS
                                                   if p not in residual_survey.identifiable_pairs("resistance")]
    # without the noise class there is no false-effect rate
    out = residual_survey.survey(4, classes=("one",), noise_kinds=("white", "ar1"))
    assert "false_effect_rate" not in out and set(out["cells"]) == {"one/white", "one/ar1"}
    # one draw a cell is enough
    out = residual_survey.survey(1, classes=("noise",), noise_kinds=("white",))
    assert out["cells"] == {"noise/white": {"draws": 1, "right_fraction": 1.0}} and out["wrong"] == []


def rows_by_task(task):
    cls, kind, index = task
    return {"class": cls, "noise": kind, "index": index, "right": index != 1, "effects_found": []}


def test_the_survey_on_two_processes_is_the_survey_on_one(monkeypatch):
    monkeypatch.setattr(residual_survey, "_one", rows_by_task)  # the processes are forked: they see it too
    one = residual_survey.survey(3, jobs=1, classes=("noise", "two"), noise_kinds=("white",))
    two = residual_survey.survey(3, jobs=2, classes=("noise", "two"), noise_kinds=("white",))
    assert one == two and one["cells"]["two/white"] == {"draws": 3, "right_fraction": pytest.approx(2 / 3)}
    assert [(r["class"], r["index"]) for r in two["wrong"]] == [("noise", 1), ("two", 1)]


def test_the_survey_needs_a_draw():
    with pytest.raises(residual.AnalysisInputError, match=r"--draws must be >= 1, got 0"):
        residual_survey.survey(0)
    with pytest.raises(residual.AnalysisInputError, match=r"got -3"):
        residual_survey.survey(-3)


def test_the_survey_command_prints_its_rates(monkeypatch, tmp_path, capsys):
    asked = []

    def fake(draws, jobs=1, classes=residual_survey.CLASSES):
        asked.append((draws, jobs, classes))
        return {"cells": {"noise/white": {"draws": 3, "right_fraction": 2 / 3}},
                "false_effect_rate": {"white": 1 / 3}, "wrong": [{"index": 1}]}

    monkeypatch.setattr(residual_survey, "survey", fake)
    out = tmp_path / "s.json"
    assert cli.main(["residual-survey", "--draws", "3", "--jobs", "2", "--classes", "noise,one", "--out",
                     str(out)]) == 0
    assert asked == [(3, 2, ("noise", "one"))]
    lines = dict(line.strip().split(": ", 1) for line in capsys.readouterr().out.splitlines())
    assert lines == {"noise/white": "66.7 % of 3", "false effect white": "33.3 %",
                     "wrong draws": "1"}
    with open(out) as stream:
        assert json.load(stream)["wrong"] == [{"index": 1}]
    assert cli.main(["residual-survey", "--json"]) == 0
    assert asked[-1] == (200, 1, residual_survey.CLASSES)  # the defaults
    assert json.loads(capsys.readouterr().out)["cells"]["noise/white"]["draws"] == 3
    # a survey without the noise class prints no false-effect lines
    monkeypatch.setattr(residual_survey, "survey", lambda draws, jobs, classes: {
        "cells": {"one/ar1": {"draws": 2, "right_fraction": 1.0}}, "wrong": []})
    assert cli.main(["residual-survey", "--classes", "one"]) == 0
    lines = dict(line.strip().split(": ", 1) for line in capsys.readouterr().out.splitlines())
    assert lines == {"one/ar1": "100.0 % of 2", "wrong draws": "0"}


def test_the_judges_rmse_edge_is_tolerance_times_sigma_and_noise_is_judged_without_it():
    tol = residual_survey.RMSE_TOLERANCE
    one = {"effects": [{"effect": "drift"}], "explained": True}
    for sigma in (1.0, 2.0):
        assert residual_survey.judge("one", ("drift",), sigma, dict(one, rmse_after=tol * sigma)) is True
        assert residual_survey.judge("one", ("drift",), sigma, dict(one, rmse_after=tol * sigma * (1 + 1e-12))) is False
        assert residual_survey.judge("two", ("drift", "scale"), sigma, dict(
            one, effects=[{"effect": "scale"}, {"effect": "drift"}], rmse_after=0.9 * tol * sigma)) is True
    # noise alone is right when nothing is found and all is explained, however large the noise left
    assert residual_survey.judge("noise", (), 1.0, {"effects": [], "explained": True, "rmse_after": 10 * tol})


# --------------------------------------------------------------------------
# The command's plumbing, with a stand-in diagnosis (what run reads, writes and prints)
# --------------------------------------------------------------------------
@pytest.fixture
def stand_in(monkeypatch):
    """Replace the diagnosis run calls by one that records its arguments and returns ``result_of()``."""
    calls = []

    def fake(xm, ym, xs, ys, experiment=None):
        calls.append({"xm": np.asarray(xm), "ym": np.asarray(ym), "xs": np.asarray(xs), "ys": np.asarray(ys),
                      "experiment": experiment})
        return result_of()

    monkeypatch.setattr(residual_cli, "diagnose", fake)
    return calls


def two_files(tmp_path, measured_rows, simulated_rows):
    def write(path, rows):
        with open(path, "w") as stream:
            stream.write("displacement_mm,resistance_kN\n" + "".join(f"{a},{b}\n" for a, b in rows))
        return str(path)
    return write(tmp_path / "m.csv", measured_rows), write(tmp_path / "s.csv", simulated_rows)


def test_the_old_json_file_form_alone_writes_that_file(stand_in, tmp_path, capsys):
    measured, simulated = two_files(tmp_path, [(0, 1), (1, 2)], [(0, 1), (1, 2)])
    old = tmp_path / "old.json"
    assert cli.main(args_for(measured, simulated, "--json", str(old))) == 0
    with open(old) as stream:
        written = json.load(stream)
    assert written["measured"] == measured and written["n_points"] == 120  # the stand-in's result
    captured = capsys.readouterr()
    assert "deprecated" in captured.err and not captured.out.lstrip().startswith("{")


def test_the_rows_with_gaps_are_passed_on_to_be_counted(stand_in, tmp_path):
    measured, simulated = two_files(tmp_path, [(0, 1), ("", 5), (1, 2), (2, "x")], [(0, 1), (1, ""), (2, 3)])
    assert cli.main(args_for(measured, simulated, "--experiment", "track")) == 0
    (call,) = stand_in
    np.testing.assert_array_equal(call["xm"], [0.0, np.nan, 1.0, 2.0])
    np.testing.assert_array_equal(call["ym"], [1.0, 5.0, 2.0, np.nan])
    np.testing.assert_array_equal(call["xs"], [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(call["ys"], [1.0, np.nan, 3.0])
    assert call["experiment"] == "track"


@pytest.mark.parametrize("which", ["measured", "simulated"])
def test_each_record_needs_two_finite_rows(stand_in, tmp_path, capsys, which):
    two = [(0, 1), (1, 2), ("", 3)]
    one = [(0, 1), (1, "")]
    measured, simulated = two_files(tmp_path, one if which == "measured" else two, two if which == "measured" else one)
    assert cli.main(args_for(measured, simulated)) == 2
    path = measured if which == "measured" else simulated
    assert capsys.readouterr().err == (f"error: {path}: 1 finite rows in ['displacement_mm', 'resistance_kN'], "
                                       f"need 2\n")
    assert stand_in == []
    # two finite rows are enough to be read (the diagnosis says what it makes of them)
    measured, simulated = two_files(tmp_path, two, two)
    assert cli.main(args_for(measured, simulated)) == 0 and len(stand_in) == 1
