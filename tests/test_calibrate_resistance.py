"""The ballast-friction calibration driver (calibration/resistance/calibrate.py), without yade.

The model is replaced by a stand-in whose resistance grows with the friction
along a known law; the driver must recover the friction that made the
"measured" curve, keep the baseline when nothing beats it, and say when the
best value sits at a bound. The YADE model itself is calibrated by
``make calibrate-resistance`` (its record lives in calibration/bed/parameters.json).
"""
import json
import os
import re

import numpy as np
import pandas as pd
import pytest

from calibration import loop
from calibration.resistance import calibrate
from conftest import ROOT
from lib import bed_ranges


def _law(y_mm, friction):
    """Stand-in resistance (kN): base friction plus a crib term, both growing with the friction."""
    return 3.0 * friction + 12.0 * friction ** 1.5 * (1 - np.exp(-y_mm / 0.8))


class StandIn(loop.Model):
    """loop.Model whose runs evaluate :func:`_law` instead of running yade."""

    def run(self, run_name, *extra, tolerate_failure=False):
        friction = 0.7
        for arg in extra:
            found = re.search(r"'ballast_friction': ([0-9.eE+-]+)", arg)
            if found:
                friction = float(found.group(1))
        y = np.linspace(0.0, 6.0, 121)
        folder = os.path.join(self.results, "resistance", run_name)
        os.makedirs(folder, exist_ok=True)
        pd.DataFrame({"displacement_mm": y, "resistance_kN": _law(y, friction)}).to_csv(
            os.path.join(folder, "series.csv"), index=False)
        self.calls.append(friction)
        return os.path.join(folder, "series.csv")


def _stand_in(tmp_path, true_friction):
    y = np.linspace(0.0, 6.0, 61)
    measured = tmp_path / "measured.csv"
    pd.DataFrame({"displacement_mm": y, "resistance_kN": _law(y, true_friction)}).to_csv(measured, index=False)
    model = StandIn(loop.EXPERIMENTS["resistance"], str(tmp_path / "results"), "smoke", str(measured))
    model.calls = []
    return model, model.run("seed1")


def test_recovers_the_friction_that_made_the_curve(tmp_path):
    model, base = _stand_in(tmp_path, 0.83)
    record = calibrate.calibrate_friction(model, base, 0.7, max_runs=3, jobs=1)
    assert record["value"] == pytest.approx(0.83, rel=0.02)
    assert not record["at_bound"]
    assert record["after"]["rmse_vs_measured_kN"] < 0.05 * record["before"]["rmse_vs_measured_kN"]
    assert record["runs"][0]["ballast_friction"] == 0.7, "the baseline is the first run"
    assert min(model.calls[1:]) >= calibrate.BOUNDS[0] and max(model.calls[1:]) <= calibrate.BOUNDS[1]


def test_a_curve_beyond_the_range_gives_the_bound_and_says_so(tmp_path):
    model, base = _stand_in(tmp_path, 1.6)
    record = calibrate.calibrate_friction(model, base, 0.7, max_runs=2, jobs=1)
    assert record["value"] == pytest.approx(calibrate.BOUNDS[1])
    assert record["at_bound"]
    assert record["after"]["r2_vs_measured"] < 0.99, "the bound cannot reach the curve"


def test_the_baseline_is_kept_when_nothing_beats_it(tmp_path):
    model, base = _stand_in(tmp_path, 0.7)
    record = calibrate.calibrate_friction(model, base, 0.7, max_runs=2, jobs=1)
    assert record["value"] == pytest.approx(0.7)
    assert record["after"]["rmse_vs_measured_kN"] == pytest.approx(0.0, abs=1e-9)


def test_bounds_agree_with_the_bed_library():
    # a value the driver may write must be one the scripts accept (lib/bed checks bed_ranges')
    assert calibrate.SWITCH.bounds == bed_ranges.BALLAST_FRICTION_BOUNDS
    bed_source = open(os.path.join(ROOT, "lib", "bed.py")).read()
    assert "BALLAST_FRICTION_BOUNDS = (" not in bed_source, "one range, in lib/bed_ranges.py"


def test_the_record_names_every_run_and_how_it_was_made(tmp_path, monkeypatch):
    import datetime
    import time

    model, base = _stand_in(tmp_path, 0.83)
    monkeypatch.setenv("TZ", "Asia/Shanghai")  # the paper's clock, 8 h off UTC: the stamp must still be UTC
    time.tzset()
    try:
        record = calibrate.calibrate_friction(model, base, 0.7, max_runs=2, jobs=1)
    finally:
        monkeypatch.undo()
        time.tzset()
    assert set(record) == {"date_utc", "parameter", "bounds", "resolution", "seed", "push_speed_m_s", "value",
                           "at_bound", "before", "after", "runs", "failed_runs"}
    stamp = datetime.datetime.strptime(record["date_utc"], "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=datetime.timezone.utc)
    assert abs((datetime.datetime.now(datetime.timezone.utc) - stamp).total_seconds()) < 120, "now, in UTC"
    assert (record["parameter"], record["bounds"], record["resolution"], record["seed"]) == \
        ("ballast_friction", list(calibrate.BOUNDS), "smoke", 1)
    assert record["push_speed_m_s"] == loop.SCREENING_PUSH_SPEED_M_S and record["failed_runs"] == []
    # every run the model made is in the record, in order, each scored from its own series
    runs = record["runs"]
    assert [r["ballast_friction"] for r in runs] == model.calls
    assert runs[0] is record["before"] and runs[0]["series"] == os.path.join("resistance", "seed1", "series.csv")
    for r in runs[1:]:
        assert re.fullmatch(r"resistance/loop-calibrate-ballast_friction-\d+/series\.csv", r["series"]), r["series"]
        path = os.path.join(model.results, r["series"])
        assert r == {"ballast_friction": r["ballast_friction"], **calibrate._scores(model, path), "series": r["series"]}
        assert set(r) == {"ballast_friction", "series", "rmse_vs_measured_kN", "r2_vs_measured",
                          "correlation_vs_measured", "n"}
    assert record["after"] == min(runs, key=lambda r: r["rmse_vs_measured_kN"])
    # the default budget is two runs after the scan, as the command's --max-runs
    (tmp_path / "again").mkdir()
    again, base2 = _stand_in(tmp_path / "again", 0.83)
    calibrate.calibrate_friction(again, base2, 0.7, jobs=1)
    assert again.calls == model.calls


def test_a_curve_below_the_range_gives_the_lower_bound_and_says_so(tmp_path):
    model, base = _stand_in(tmp_path, 0.2)
    record = calibrate.calibrate_friction(model, base, 0.7, max_runs=2, jobs=1)
    assert record["value"] == pytest.approx(calibrate.BOUNDS[0])
    assert record["at_bound"]



class FileStandIn(StandIn):
    """StandIn whose runs without an override take the friction of the bed calibration file they are given
    (the command's ``bed_calibration`` setting), and write the run's summary as the script does."""

    def run(self, run_name, *extra, tolerate_failure=False):
        if not any("'ballast_friction'" in arg for arg in extra):
            path = next(s.split("=", 1)[1].strip("'") for s in self.settings if s.startswith("bed_calibration="))
            with open(path) as stream:
                extra = (*extra, f"{{'ballast_friction': {json.load(stream)['ballast_friction']}}}")
        series = super().run(run_name, *extra)
        with open(os.path.join(os.path.dirname(series), "summary.json"), "w") as stream:
            json.dump({"ballast_friction": self.calls[-1]}, stream)
        return series


def _command(tmp_path, monkeypatch, true_friction, start_friction, *argv):
    """calibrate.main on FileStandIn runs against a curve made at ``true_friction``; returns (record, models,
    the parameter file, stdout)."""
    y = np.linspace(0.0, 6.0, 61)
    measured = tmp_path / "measured.csv"
    pd.DataFrame({"displacement_mm": y, "resistance_kN": _law(y, true_friction)}).to_csv(measured, index=False)
    parameters = tmp_path / "parameters.json"
    cal = json.load(open(os.path.join(ROOT, "calibration", "bed", "parameters.json")))
    cal["ballast_friction"] = start_friction
    parameters.write_text(json.dumps(cal))
    models = []

    def make(exp, results, resolution, measured_csv, settings=()):
        models.append(FileStandIn(exp, results, resolution, str(measured), settings))
        models[-1].calls, models[-1].measured_given = [], measured_csv
        return models[-1]

    monkeypatch.setattr(calibrate.loop, "Model", make)
    monkeypatch.setattr(loop, "RUN_SLOTS", loop.RUN_SLOTS)  # the command sets its own: put it back after
    record = calibrate.main(["--results", str(tmp_path / "results"), "--resolution", "smoke", "--parameters",
                             str(parameters), *argv])
    return record, models, parameters, cal


def test_the_command_calibrates_the_file_it_is_given_and_records_how(tmp_path, monkeypatch, capsys):
    record, models, parameters, cal = _command(tmp_path, monkeypatch, 0.83, 0.7, "--max-runs", "3", "--jobs", "1")
    (model,) = models
    # every run reads the file being calibrated, at the resolution asked, against the experiment's measured curve
    assert model.settings == (f"bed_calibration='{os.path.abspath(parameters)}'",)
    assert model.resolution == "smoke" and model.results == str(tmp_path / "results")
    assert model.measured_given == os.path.join(ROOT, loop.EXPERIMENTS["resistance"].measured)
    assert loop.RUN_SLOTS._initial_value == 1
    assert record["value"] == pytest.approx(0.83, rel=0.02) and record["target"] == loop.EXPERIMENTS["resistance"].measured
    written = json.loads(parameters.read_text())
    assert written["ballast_friction"] == record["value"] and written["_calibrated"] == json.loads(json.dumps(record))
    kept = ("ballast_friction", "_calibrated")
    assert {k: v for k, v in written.items() if k not in kept} == {k: v for k, v in cal.items() if k not in kept}
    lines = capsys.readouterr().out.splitlines()
    for line, run in zip(lines, record["runs"]):
        assert line == (f"calibrate-resistance: ballast_friction {run['ballast_friction']:.4g}: RMSE "
                        f"{run['rmse_vs_measured_kN']:.2f} kN, R2 {run['r2_vs_measured']:.2f}, "
                        f"r {run['correlation_vs_measured']:.3f}")
    assert lines[-1] == (f"calibrate-resistance: chosen {record['value']:.4g}; RMSE "
                         f"{record['before']['rmse_vs_measured_kN']:.2f} -> {record['after']['rmse_vs_measured_kN']:.2f} kN")
    assert len(lines) == len(record["runs"]) + 1, "the baseline was made with the file's friction: not run again"


def test_a_dry_run_reports_and_leaves_the_file_alone(tmp_path, monkeypatch):
    _, _, parameters, cal = _command(tmp_path, monkeypatch, 0.83, 0.7, "--dry-run", "--max-runs", "1", "--jobs", "2")
    assert json.loads(parameters.read_text()) == cal
    assert loop.RUN_SLOTS._initial_value == 2


def test_a_baseline_made_with_another_friction_is_run_again(tmp_path, monkeypatch, capsys):
    # a baseline left by an earlier run at friction 0.5, the file now at 0.7: the baseline is made again
    folder = tmp_path / "results" / "resistance" / loop.EXPERIMENTS["resistance"].baseline[1]
    folder.mkdir(parents=True)
    y = np.linspace(0.0, 6.0, 121)
    pd.DataFrame({"displacement_mm": y, "resistance_kN": _law(y, 0.5)}).to_csv(folder / "series.csv", index=False)
    (folder / "summary.json").write_text(json.dumps({"ballast_friction": 0.5}))
    record, (model,), _, _ = _command(tmp_path, monkeypatch, 0.83, 0.7, "--max-runs", "1", "--jobs", "1")
    assert model.calls[0] == 0.7 and record["before"]["ballast_friction"] == 0.7
    assert f"was made with ballast_friction 0.5, not 0.7: running it again" in capsys.readouterr().out


def test_the_chosen_line_says_when_the_value_sits_at_a_bound(tmp_path, monkeypatch, capsys):
    record, _, _, _ = _command(tmp_path, monkeypatch, 0.2, 0.7, "--max-runs", "1", "--jobs", "1")
    assert record["at_bound"] and record["value"] == calibrate.BOUNDS[0]
    assert f"chosen {record['value']:.4g} (at a bound);" in capsys.readouterr().out


@pytest.mark.parametrize("argv, friction, message", [
    (["--max-runs", "-1"], 0.7, "error: --max-runs must be >= 0 and --jobs >= 1"),
    (["--jobs", "0"], 0.7, "error: --max-runs must be >= 0 and --jobs >= 1"),
    ([], 0.05, "ballast_friction 0.05 outside"),
    ([], 5.0, "ballast_friction 5.0 outside"),
    (["--resolution", "huge"], 0.7, "argument --resolution"),
])
def test_a_bad_argument_or_file_is_refused_before_any_run(tmp_path, monkeypatch, capsys, argv, friction, message):
    with pytest.raises(SystemExit) as stop:
        _command(tmp_path, monkeypatch, 0.83, friction, *argv)
    assert stop.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "results").exists()


def test_the_bounds_edges_are_accepted(tmp_path, monkeypatch):
    for edge in calibrate.BOUNDS:
        folder = tmp_path / f"at{edge}"
        folder.mkdir()
        record, _, _, _ = _command(folder, monkeypatch, 0.83, edge, "--max-runs", "0", "--jobs", "1", "--dry-run")
        assert record["before"]["ballast_friction"] == edge


def test_the_commands_defaults_reach_the_runs(tmp_path, monkeypatch):
    # no options but --dry-run (the shipped file is read, not written): the repository's results folder,
    # default resolution, the shipped bed calibration, two runs at once and two Gauss-Newton runs
    given, calls = [], []
    y = np.linspace(0.0, 6.0, 61)
    measured = tmp_path / "measured.csv"
    pd.DataFrame({"displacement_mm": y, "resistance_kN": _law(y, 0.83)}).to_csv(measured, index=False)

    def make(exp, results, resolution, measured_csv, settings=()):
        given.append((results, resolution, settings))
        model = FileStandIn(exp, str(tmp_path / "results"), resolution, str(measured), settings)
        model.calls = []
        return model

    real = calibrate.calibrate_friction
    monkeypatch.setattr(calibrate.loop, "Model", make)
    monkeypatch.setattr(calibrate, "calibrate_friction", lambda *a, **k: (calls.append(a[3:]), real(*a, **k))[1])
    monkeypatch.setattr(loop, "RUN_SLOTS", loop.RUN_SLOTS)
    before = open(calibrate.PARAMETERS).read()
    calibrate.main(["--dry-run"])
    assert open(calibrate.PARAMETERS).read() == before
    assert given == [(os.path.join(ROOT, "results"), "default",
                      (f"bed_calibration='{os.path.join(ROOT, 'calibration', 'bed', 'parameters.json')}'",))]
    assert calls == [(2, 2)] and loop.RUN_SLOTS._initial_value == 2


@pytest.mark.parametrize("resolution", ["smoke", "default", "paper"])
def test_each_resolution_named_reaches_the_runs(tmp_path, monkeypatch, resolution):
    _, (model,), _, _ = _command(tmp_path, monkeypatch, 0.83, 0.7, "--max-runs", "0", "--jobs", "1", "--dry-run",
                                 "--resolution", resolution)
    assert model.resolution == resolution

