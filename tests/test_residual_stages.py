"""The residual analysis on records as they come (analysis/residual/): effects in stages, noise that is
not white, an honest verdict, messy records, and the CLI convention.

The records are made by analysis.synthetic (effects written out there, not through analysis.residual);
fixed seeds. The rates over many random draws are measured by ``python3 -m analysis residual-survey``
(docs/loop.md), not here.
"""
import json

import numpy as np
import pytest

from analysis import cli, residual, residual_survey
from analysis import synthetic as synth


def diagnose(rec, **kw):
    return residual.diagnose(rec["x_measured"], rec["y_measured"], rec["x_simulated"], rec["y_simulated"], **kw)


def found(result):
    return {e["effect"] for e in result["effects"]}


# --------------------------------------------------------------------------
# Stages
# --------------------------------------------------------------------------
@pytest.mark.parametrize("shape,pair,noise_kind", [
    ("specimen", ("scale", "drift"), "white"), ("track", ("scale", "drift"), "ar1"),
    ("load", ("scale", "drift"), "white"), ("load", ("delay", "damping"), "ar1"),
    ("specimen", ("delay", "damping"), "white"), ("track", ("offset", "harmonic"), "hetero"),
])
def test_two_effects_are_found_in_stages(shape, pair, noise_kind):
    rec = synth.record(shape, pair, noise_kind=noise_kind, seed=7)
    result = diagnose(rec)
    assert found(result) == set(pair), result["stages"]
    assert result["explained"] is True
    assert result["rmse_after"] <= 1.3 * rec["sigma"]
    assert result["effect"] == result["effects"][0]["effect"]  # the first stage's, for existing callers
    # the joint fit recovers what was put in (the effects' order may differ, e.g. (1 + k)(s + a x) for
    # (1 + k) s + a x, hence 20 %; AR(1) noise at 0.8 triples a slow effect's standard error, hence 35 %)
    tolerance = 0.35 if noise_kind == "ar1" else 0.2
    for entry in result["effects"]:
        for name, true in synth.EFFECTS[shape][entry["effect"]].items():
            if name != "phase":
                assert entry["parameters"][name] == pytest.approx(true, rel=tolerance), (entry["effect"], name)
    # the RMSE after each stage falls, the last one is the result's
    rmses = [e["rmse_after"] for e in result["effects"]]
    assert rmses[0] > rmses[1] == pytest.approx(result["rmse_after"])


def test_apply_effects_reproduces_a_staged_answer():
    rec = synth.record("load", ("scale", "drift"), seed=3)
    result = diagnose(rec)
    s_fn = residual.simulated_interpolant(rec["x_simulated"], rec["y_simulated"])
    corrected = residual.apply_effects(result["effects"], rec["x_measured"], s_fn, x0=result["x_range"][0])
    assert np.sqrt(np.mean((rec["y_measured"] - corrected) ** 2)) == pytest.approx(result["rmse_after"], rel=1e-9)
    with pytest.raises(residual.AnalysisInputError, match="wobble"):
        residual.apply_effects([{"effect": "wobble", "parameters": {}}], rec["x_measured"], s_fn)


@pytest.mark.parametrize("draw, first_pick", [(("two", "white", 54), "offset"), (("two", "ar1", 55), "harmonic")])
def test_a_wrong_first_pick_is_swapped_out(draw, first_pick):
    # forward selection takes the effect that best mimics the pair first; once the second is in, the first is
    # replaced by the one put in because that lowers the BIC (lower k: no margin needed)
    shape, effects, _, rec = residual_survey.draw(*draw)
    result = diagnose(rec)
    assert result["stages"][0]["effect"] == first_pick
    assert first_pick not in effects
    assert result["swapped"] and result["swapped"][0]["out"] == first_pick
    assert found(result) == set(effects) and result["explained"]


def test_max_stages_one_is_the_old_single_effect_answer():
    rec = synth.record("load", ("scale", "drift"), seed=3)
    result = diagnose(rec, max_stages=1)
    assert len(result["effects"]) == 1 and result["selection"]["max_stages"] == 1


# --------------------------------------------------------------------------
# Noise alone: white, AR(1), heteroscedastic, with outliers
# --------------------------------------------------------------------------
@pytest.mark.parametrize("shape", synth.SHAPES)
@pytest.mark.parametrize("seed", range(3))
def test_correlated_noise_alone_is_no_effect(shape, seed):
    rec = synth.record(shape, (), noise_kind="ar1", seed=100 + seed, phi=0.8)
    result = diagnose(rec)
    assert result["effects"] == [] and result["effect"] == "none" and result["explained"] is True
    assert result["noise_lag1_autocorrelation"] == pytest.approx(0.8, abs=0.15)
    assert result["noise_sigma"] == pytest.approx(rec["sigma"], rel=0.35)


@pytest.mark.parametrize("shape", synth.SHAPES)
def test_white_and_heteroscedastic_noise_alone_is_no_effect(shape):
    for kind in ("white", "hetero"):
        rec = synth.record(shape, (), noise_kind=kind, seed=200)
        result = diagnose(rec)
        assert result["effects"] == [] and result["explained"] is True, kind
        assert abs(result["noise_lag1_autocorrelation"]) < 0.25
        assert result["noise_sigma"] == pytest.approx(rec["sigma"], rel=0.25)


def test_gross_outliers_are_set_aside_and_counted():
    rec = synth.record("resistance", ("offset",), noise_kind="outliers", seed=5)
    clean = synth.record("resistance", ("offset",), noise_kind="white", seed=5)
    displaced = np.flatnonzero(np.abs(rec["y_measured"] - clean["y_measured"]) > 1e-12)
    assert len(displaced) == synth.N_OUTLIERS  # the same draw but for the displaced points
    result = diagnose(rec)
    assert result["records"]["n_outliers"] == synth.N_OUTLIERS
    np.testing.assert_allclose(sorted(result["records"]["outliers_x"]), rec["x_measured"][displaced])
    assert found(result) == {"offset"} and result["explained"]
    assert result["rmse_after"] <= 1.3 * rec["sigma"]


def test_the_outlier_threshold_at_its_edge():
    # alternating +-1: every point is 2 from its running median, so the robust SD is 1.4826 * 2 everywhere;
    # a spike h at one point moves it to 2 + h, set aside above OUTLIER_Z robust SDs
    r = np.where(np.arange(200) % 2 == 0, 1.0, -1.0)
    edge = residual.OUTLIER_Z * 1.4826 * 2 - 2
    for h, expected in ((0.98 * edge, False), (1.02 * edge, True)):
        spiked = r.copy()
        spiked[100] += h
        flags = residual.find_outliers(spiked)
        assert bool(flags[100]) is expected and flags.sum() == int(expected), h


def test_the_noise_profile_follows_the_signal_only_when_it_must():
    rng = np.random.default_rng(1)
    level = np.linspace(0.0, 10.0, 300)
    assert np.all(residual.noise_profile(rng.normal(0, 1, 300), level) == 1.0)  # homoscedastic: ones
    g = residual.noise_profile(rng.normal(0, 1, 300) * (0.5 + level), level)
    assert np.sqrt(np.mean(g ** 2)) == pytest.approx(1.0)
    assert g[-1] / g[0] == pytest.approx(5.0)  # the true ratio is 10.5 / 0.5 = 21: floored at 0.2 of the largest
    assert np.all(np.diff(g) >= 0)


# --------------------------------------------------------------------------
# Verdict
# --------------------------------------------------------------------------
@pytest.mark.parametrize("shape", synth.SHAPES)
@pytest.mark.parametrize("outside", synth.OUTSIDE)
def test_an_effect_outside_the_catalogue_is_not_explained(shape, outside):
    rec = synth.record(shape, (outside,), noise_kind="white", seed=11)
    result = diagnose(rec, experiment="track")
    assert result["explained"] is False, result["verdict"]
    assert result["mechanism"]["name"] == "unexplained"
    assert "outside the catalogue" in result["selection"]["warnings"][0]


def test_the_change_point_finds_a_step():
    rng = np.random.default_rng(2)
    x = np.linspace(0.0, 1.0, 200)
    e = rng.normal(0, 1.0, 200) + 1.5 * (x >= 0.4)
    kind, xc, gain = residual.change_point_scan(x, e, 0.0, np.ones(200))[0]
    assert kind == "step" and abs(xc - 0.4) <= 0.02 and gain > 50
    # in a diagnosis: the step is refitted with the chosen effects and found to be outside the catalogue
    rec = synth.record("load", ("step",), seed=4)
    result = diagnose(rec)
    change = result["verdict"]["change_point"]
    assert change["structured"] and change["kind"] == "step"
    assert abs(change["x"] - 0.55) <= 0.01  # the step is put at 55 % of the range
    clean = diagnose(synth.record("load", (), seed=4))
    assert not clean["verdict"]["change_point"]["structured"]


def test_the_noise_model_at_its_bound_is_not_noise():
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, 150)
    e = rng.normal(0, 1.0, 150)
    for phi, at_bound in ((residual.PHI_MAX - 0.5e-3, True), (residual.PHI_MAX - 2e-3, False)):
        v = residual.verdict(x, e, np.sin(5 * x), phi, 0, 1.0)
        assert v["phi_at_bound"] is at_bound
        assert v["explained"] is (not at_bound and not v["ljung_box"]["structured"]
                                  and not v["lack_of_fit"]["structured"] and not v["change_point"]["structured"])


def test_ljung_box_and_ar1_fit():
    rng = np.random.default_rng(4)
    white = rng.normal(0, 1, 400)
    assert residual.ljung_box(white, 20)["p_value"] > 0.01
    t = np.arange(400)
    assert residual.ljung_box(white + 1.0 * np.sin(2 * np.pi * t / 25), 20)["p_value"] < 1e-6
    e = np.empty(5000)
    e[0] = 0.0
    innovations = rng.normal(0, 1, 5000)
    for i in range(1, 5000):
        e[i] = 0.6 * e[i - 1] + innovations[i]
    phi, _, urss = residual.ar1_fit(e)
    assert phi == pytest.approx(0.6, abs=0.03)
    assert urss / 5000 == pytest.approx(1.0, rel=0.05)  # the innovations' variance
    assert residual.ar1_fit(np.cumsum(innovations))[0] == pytest.approx(residual.PHI_MAX, abs=1e-3)  # a random walk
    # whitening is the AR(1) filter: undone by the recursion
    u = residual.whiten(e, 0.6)
    back = np.empty_like(u)
    back[0] = u[0] / np.sqrt(1 - 0.36)
    for i in range(1, len(u)):
        back[i] = u[i] + 0.6 * back[i - 1]
    np.testing.assert_allclose(back, e, atol=1e-9)


# --------------------------------------------------------------------------
# Overlap
# --------------------------------------------------------------------------
def test_the_overlap_fraction_at_its_edge():
    xm = np.linspace(0.0, 10.0, 1001)
    ym = synth.resistance_kN(xm / 10 * 6)
    edge = residual.MIN_OVERLAP_FRACTION * 10.0
    for top, ok in ((0.98 * edge, False), (1.02 * edge, True)):
        xs = np.linspace(0.0, top, 50)
        if ok:
            result = residual.diagnose(xm, ym, xs, synth.resistance_kN(xs / 10 * 6))
            assert result["records"]["overlap"]["fraction_of_measured_range"] == pytest.approx(
                np.ptp(xm[xm <= top]) / 10.0)
            assert result["records"]["overlap"]["n_points"] == np.sum(xm <= top)
        else:
            with pytest.raises(residual.AnalysisInputError, match="of the measured x range"):
                residual.diagnose(xm, ym, xs, synth.resistance_kN(xs / 10 * 6))


# --------------------------------------------------------------------------
# CLI: --json prints, --out writes, the old --json FILE still works (deprecated)
# --------------------------------------------------------------------------
def _files(tmp_path, rec, extra_column=False):
    def write(path, x, y):
        with open(path, "w") as stream:
            stream.write("time_s,velocity_m_s" + (",note" if extra_column else "") + "\n")
            for a, b in zip(x, y):
                stream.write(f"{a:.10g},{b:.10g}" + (",text" if extra_column else "") + "\n")
            stream.write("0.05,\n" if not extra_column else "0.05,,text\n")  # an empty cell: dropped, counted
        return str(path)
    return (write(tmp_path / "m.csv", rec["x_measured"], rec["y_measured"]),
            write(tmp_path / "s.csv", rec["x_simulated"], rec["y_simulated"]))


def _args(measured, simulated, *extra):
    return ["residual", "--measured", measured, "--simulated", simulated, "--x", "time_s", "--y", "velocity_m_s",
            *extra]


def test_cli_json_prints_and_out_writes(tmp_path, capsys):
    rec = synth.record("track", ("scale", "drift"), seed=9)
    measured, simulated = _files(tmp_path, rec, extra_column=True)
    out = tmp_path / "out.json"
    assert cli.main(_args(measured, simulated, "--json", "--out", str(out), "--experiment", "track")) == 0
    printed = json.loads(capsys.readouterr().out)
    with open(out) as stream:
        written = json.load(stream)
    assert printed == written
    assert {e["effect"] for e in written["effects"]} == {"scale", "drift"}
    assert written["records"]["n_dropped_measured"] == 1 and written["records"]["n_dropped_simulated"] == 1
    assert all("mechanism" in e for e in written["effects"])
    assert {"noise_sigma", "noise_lag1_autocorrelation", "explained", "verdict", "stages"} <= set(written)


def test_cli_old_json_file_form_warns_and_writes(tmp_path, capsys):
    rec = synth.record("track", (), seed=9)
    measured, simulated = _files(tmp_path, rec)
    out = tmp_path / "old.json"
    assert cli.main(_args(measured, simulated, "--json", str(out))) == 0
    captured = capsys.readouterr()
    assert "deprecated" in captured.err and "--out" in captured.err
    with open(out) as stream:
        assert json.load(stream)["effects"] == []
    assert "verdict" in captured.out and "explained" in captured.out  # the text summary, not JSON


def test_cli_text_says_outside_the_catalogue(tmp_path, capsys):
    rec = synth.record("track", ("step",), seed=9)
    measured, simulated = _files(tmp_path, rec)
    assert cli.main(_args(measured, simulated, "--experiment", "track")) == 0
    text = capsys.readouterr().out
    assert "outside the catalogue" in text and "no mechanism named" in text
    assert "stage 1" in text and "AR(1)" in text


# --------------------------------------------------------------------------
# The survey (its full run is make residual-survey; here a few fixed draws)
# --------------------------------------------------------------------------
def test_survey_on_a_few_fixed_draws(tmp_path, capsys):
    out = tmp_path / "survey.json"
    assert cli.main(["residual-survey", "--draws", "6", "--classes", "noise,one", "--out", str(out)]) == 0
    with open(out) as stream:
        result = json.load(stream)
    assert set(result["cells"]) == {f"{c}/{k}" for c in ("noise", "one") for k in synth.NOISE_KINDS}
    assert all(rate == 0.0 for rate in result["false_effect_rate"].values())
    assert all(cell["right_fraction"] >= 5 / 6 for cell in result["cells"].values()), result["wrong"]
    # the pairs no test can tell apart on a shape are left out of the two-effect class, from the shapes alone
    assert ["drift", "damping"] in result["pairs_left_out"]["resistance"] and result["pairs_left_out"]["track"] == []
    assert "noise/white" in capsys.readouterr().out


def test_survey_judges_each_class():
    noise = {"effects": [], "explained": True, "rmse_after": 1.0}
    assert residual_survey.judge("noise", (), 1.0, noise)
    assert not residual_survey.judge("noise", (), 1.0, dict(noise, explained=False))
    one = {"effects": [{"effect": "scale"}], "explained": True, "rmse_after": 1.29}
    assert residual_survey.judge("one", ("scale",), 1.0, one)
    assert not residual_survey.judge("one", ("scale",), 1.0, dict(one, rmse_after=1.31))  # the 1.3 sigma edge
    assert not residual_survey.judge("one", ("drift",), 1.0, one)
    assert residual_survey.judge("outside", ("step",), 1.0, dict(one, explained=False))
    assert not residual_survey.judge("outside", ("step",), 1.0, one)
    with pytest.raises(residual.AnalysisInputError, match="--draws"):
        residual_survey.survey(0)
