"""The closed loop's record (calibration/loop.close_loop), every field checked against numbers computed here.

The stand-in resistance model of tests/test_loop_stages.py is run with one hidden mechanism, the
shoulder's end faces at K = 3 (found without a rerun, exactly), so the baseline's and the chosen run's
curves are known in closed form at the measured points; the record's errors, BICs, counts, paths and
names are recomputed from them, not read back from the loop's own helpers.
"""
import dataclasses
import json
import os

import numpy as np
import pandas as pd
import pytest

from analysis import residual
from analysis.stress_strain import r_squared
from calibration import loop
from tests.test_loop_stages import StandIn, _total

HIDDEN_K = 3.0
Y_MM = np.linspace(0.0, 6.0, 61)


@pytest.fixture
def ran(tmp_path, monkeypatch):
    measured = tmp_path / "measured.csv"
    pd.DataFrame({"displacement_mm": Y_MM, "resistance_kN": _total(Y_MM, k=HIDDEN_K)}).to_csv(measured, index=False)
    monkeypatch.setattr(loop, "Model", StandIn)
    StandIn.calls = []
    results = tmp_path / "results"
    out = results / "loop"
    record = loop.close_loop(loop.EXPERIMENTS["resistance"], str(results), "smoke", str(measured), max_runs=2,
                             jobs=1, out_dir=str(out), max_stages=2)
    return record, results, out, str(measured)


def _errors(measured, simulated):
    r = measured - simulated
    return float(np.sqrt(np.mean(r ** 2))), r_squared(measured, simulated), float(np.sum(r ** 2))


def test_the_record_names_its_experiment_inputs_and_choice(ran):
    record, results, out, measured = ran
    exp = loop.EXPERIMENTS["resistance"]
    assert record["experiment"] == "resistance" and record["resolution"] == "smoke"
    assert record["measured"] == measured, "outside the repository: the path as given"
    assert (record["x_column"], record["y_column"]) == (exp.x, exp.y) == ("displacement_mm", "resistance_kN")
    baseline = os.path.join(results, record["baseline"])
    assert os.path.samefile(baseline, os.path.join(results, "resistance", exp.baseline[1], "series.csv"))
    switch = loop.SWITCHES["shoulder_pressure_coefficient"]
    assert record["switch"] == "shoulder_pressure_coefficient"
    assert record["switches"] == ["shoulder_pressure_coefficient"]
    assert record["mechanism"] == switch.mechanism
    assert record["parameters"] == {"shoulder_pressure_coefficient": pytest.approx(HIDDEN_K, rel=1e-6)}
    assert set(record["parameter_uncertainty"]) == {"shoulder_pressure_coefficient"}
    lo, hi = switch.bounds
    assert lo < HIDDEN_K < hi
    assert record["at_bound"] is False and record["at_bound_switches"] == []
    assert "precision" in record["stopped_because"]
    assert record["figure"] == "resistance.png" and os.path.getsize(out / "resistance.png") > 0
    with open(out / "resistance.json") as stream:
        assert json.load(stream) == json.loads(json.dumps(record)), "the file holds the record returned"


def test_the_errors_before_and_after_are_those_of_the_curves(ran):
    record, _, _, _ = ran
    measured = _total(Y_MM, k=HIDDEN_K)
    rmse0, r20, rss0 = _errors(measured, _total(Y_MM))  # the baseline: no mechanism on
    assert record["rmse_before"] == pytest.approx(rmse0, rel=1e-9)
    assert record["r2_before"] == pytest.approx(r20, rel=1e-9)
    assert record["n_points"] == record["n_points_after"] == Y_MM.size
    assert record["rmse_after"] < 1e-6 * rmse0 and record["r2_after"] == pytest.approx(1.0, abs=1e-9)
    scale = float(np.std(measured))
    assert record["bic_baseline"] == pytest.approx(residual.bic(rss0, Y_MM.size, 0, scale), rel=1e-9)
    assert record["bic_margin"] == residual.BIC_MARGIN
    assert record["bic_after"] == record["stages"][0]["chosen"]["bic"]
    assert record["bic_after"] < record["bic_baseline"] - residual.BIC_MARGIN


def test_the_first_stage_is_the_baselines_diagnosis_and_its_candidates(ran):
    record, results, _, measured_csv = ran
    exp = loop.EXPERIMENTS["resistance"]
    base = pd.read_csv(os.path.join(results, record["baseline"]))
    measured = pd.read_csv(measured_csv)  # as the loop reads it (the CSV's digits)
    diagnosis = residual.diagnose(measured["displacement_mm"].to_numpy(), measured["resistance_kN"].to_numpy(),
                                  base["displacement_mm"].to_numpy(),
                                  base["resistance_kN"].to_numpy(), experiment="resistance")
    assert record["effect"] == diagnosis["effect"]
    assert record["effect_parameters"] == pytest.approx(diagnosis["parameters"])
    assert record["diagnosed_mechanism"] == diagnosis.get("mechanism")
    (stage,) = record["stages"]
    assert stage["stage"] == 1 and stage["base"] == record["baseline"]
    assert stage["effect"] == record["effect"] and stage["effects"] == json.loads(json.dumps(diagnosis["effects"]))
    assert stage["rmse_before"] == record["rmse_before"] and stage["r2_before"] == record["r2_before"]
    assert stage["bic_before"] == record["bic_baseline"]
    chosen = stage["chosen"]
    assert chosen["switch"] == record["switch"] and chosen["value"] == record["parameters"][record["switch"]]
    assert chosen["rmse_after"] == record["rmse_after"] and chosen["r2_after"] == record["r2_after"]
    assert chosen["at_bound"] is False
    assert chosen["uncertainty"] == record["parameter_uncertainty"][record["switch"]]
    assert stage["candidates"] == record["candidates"]
    assert {c["switch"] for c in record["candidates"]} == set(exp.switches), "every switch of the experiment tried"
    for c in record["candidates"]:
        assert "best" not in c, "curves stay out of the record"
        assert c["bounds"] == list(loop.SWITCHES[c["switch"]].bounds)
        assert c["mechanism"] == loop.SWITCHES[c["switch"]].mechanism
        assert c["runs"][0]["series"] == "baseline" and c["runs"][0]["value"] == 0.0
        for run in c["runs"]:
            assert run["n"] == Y_MM.size
            if run["series"] == "baseline":
                continue
            frame = pd.read_csv(os.path.join(results, run["series"]))
            rmse, r2, rss = _errors(_total(Y_MM, k=HIDDEN_K), np.interp(Y_MM, frame["displacement_mm"],
                                                                         frame["resistance_kN"]))
            assert run["rmse"] == pytest.approx(rmse, rel=1e-6, abs=1e-9)
            assert run["rss"] == pytest.approx(rss, rel=1e-6, abs=1e-12)
            assert run["r2"] == pytest.approx(r2, rel=1e-6)
        if c["switch"] != record["switch"]:
            assert c["bic"] > record["bic_after"], "the chosen one has the lowest BIC"


def test_an_experiment_without_switches_is_refused():
    bare = dataclasses.replace(loop.EXPERIMENTS["specimen"], name="bare", switches=())
    with pytest.raises(SystemExit, match="'bare' has no model switch"):
        loop.close_loop(bare, "/nonexistent", "smoke", "/nonexistent.csv", max_runs=1, jobs=1, out_dir="/nonexistent")
