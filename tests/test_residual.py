"""Tests of analysis.residual: effect identification on synthetic curves of the
three experiments' shapes, noise-only selection, diagnostics and the CLI contract.

The synthetic measured curves are built here from the analytic shapes with the
effect written out directly (not through analysis.residual.apply_effect), then
noise is added to the measured curve only; the simulated curve is the clean
shape on its own, different grid.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from analysis import cli, residual
from analysis import synthetic as synth

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# --------------------------------------------------------------------------
# Shapes (x units, y units as in the column names): one home, analysis.synthetic
# --------------------------------------------------------------------------
specimen_stress, resistance_kN, track_velocity = synth.specimen_stress, synth.resistance_kN, synth.track_velocity
T_END = synth.T_END

# curve, measured grid (lo, hi, n), simulated grid (lo, hi, n), noise std (y units)
SHAPES = {name: (*synth.SHAPES[name], noise)
          for name, noise in (("specimen", 0.04), ("resistance", 0.3), ("track", 0.01))}

# Injected effects per shape (analysis.synthetic.EFFECTS says why these sizes).
EFFECTS = {name: synth.EFFECTS[name] for name in SHAPES}


def inject(effect, f, x, p):
    """Measured curve without noise: the analytic shape f with the effect applied."""
    if effect == "none":
        return f(x)
    return synth.apply_chain([effect], f, x, {effect: p})


uneven_grid = synth.uneven_grid


def synthetic(shape, effect, params, seed):
    f, mgrid, sgrid, noise = SHAPES[shape]
    rng = np.random.default_rng(seed)
    xm = uneven_grid(*mgrid, rng)
    ym = inject(effect, f, xm, params) + rng.normal(0, noise, len(xm))
    xs = np.linspace(*sgrid)
    return xm, ym, xs, f(xs), noise


def phase_error(a, b):
    return abs(np.angle(np.exp(1j * (a - b))))


# --------------------------------------------------------------------------
# Data level
# --------------------------------------------------------------------------
CASES = [(shape, effect) for shape in SHAPES for effect in EFFECTS[shape]]


@pytest.mark.parametrize("shape,effect", CASES)
def test_effect_identified(shape, effect):
    params = EFFECTS[shape][effect]
    xm, ym, xs, ys, noise = synthetic(shape, effect, params, seed=CASES.index((shape, effect)))
    result = residual.diagnose(xm, ym, xs, ys)
    assert result["effect"] == effect, {k: c["delta_bic_vs_none"] for k, c in result["candidates"].items()}
    for name, true in params.items():
        got = result["parameters"][name]
        if name == "phase":
            assert phase_error(got, true) <= 0.1 * abs(true), (name, got, true)
        else:
            assert abs(got - true) <= 0.1 * abs(true), (name, got, true)
    assert result["rmse_after"] <= 1.3 * noise
    assert result["rmse_before"] > 1.3 * noise  # the effect was there to find
    assert result["r2_after"] > result["r2_before"]


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("seed", range(6))
def test_noise_alone_gives_none(shape, seed):
    xm, ym, xs, ys, noise = synthetic(shape, "none", {}, seed=1000 + seed)
    result = residual.diagnose(xm, ym, xs, ys)
    assert result["effect"] == "none"
    assert result["parameters"] == {}
    assert result["rmse_after"] == result["rmse_before"]
    assert 0.8 * noise < result["rmse_before"] < 1.2 * noise
    assert result["selection"]["warnings"] == []


@pytest.mark.parametrize("size_kN, effect", [(1e-9, "none"), (1e-4, "drift")])
def test_a_residual_at_the_data_precision_is_no_effect(size_kN, effect):
    # a noiseless drift of size_kN per mm on a curve of 5-29 kN: at 1e-9 kN (CSV rounding, an RMSE below
    # 1e-6 of the curve's size) it is no effect and no warning, though the BIC finds the same drift
    # 1e5 times larger (RMSE 3.5e-4 kN, above the floor of 2.9e-5 kN)
    xm = np.linspace(0.05, 6.0, 120)
    xs = np.linspace(0.0, 6.5, 651)
    ym = resistance_kN(xm) + size_kN * xm
    result = residual.diagnose(xm, ym, xs, resistance_kN(xs), experiment="resistance")
    assert result["effect"] == effect
    assert result["selection"]["at_precision"] is (effect == "none")
    if effect == "none":
        assert result["selection"]["warnings"] == [] and result["selection"]["ambiguous_with"] == []
    else:
        assert result["parameters"]["a"] == pytest.approx(size_kN, rel=1e-3)


def test_at_precision_scales_with_the_curve():
    # the floor follows the larger of the range and the magnitude (9-digit CSVs round in proportion)
    assert residual.at_precision(0.9e-6, [0.0, 1.0])
    assert not residual.at_precision(1.1e-6, [0.0, 1.0])
    assert residual.at_precision(0.9e-2, [1e4, 1e4 + 1.0]), "offset curve: its magnitude sets the floor"
    assert not residual.at_precision(1e-12, [0.0, 0.0]) and residual.at_precision(0.0, [0.0, 0.0])


def test_messy_records_are_cleaned_and_counted():
    # rows with NaN/inf dropped and counted, x unsorted, a repeated x averaged: the same answer as the clean record
    xm, ym, xs, ys, noise = synthetic("resistance", "offset", EFFECTS["resistance"]["offset"], seed=61)
    clean = residual.diagnose(xm, ym, xs, ys)
    order = np.random.default_rng(0).permutation(len(xm))
    xm2, ym2 = xm[order].copy(), ym[order].copy()
    ym2[3], xm2[8] = np.nan, np.inf
    # a repeated x: the two readings average to the original one
    xm2 = np.append(xm2, [xm[10], xm[10]])
    ym2 = np.append(ym2, [ym[10] + 0.05, ym[10] - 0.05])
    keep = np.ones(len(xm), bool)
    keep[order[[3, 8]]] = False
    messy = residual.diagnose(xm2, ym2, np.append(xs, np.nan), np.append(ys, 1.0))
    rec = messy["records"]
    assert rec["n_dropped_measured"] == 2 and rec["n_dropped_simulated"] == 1
    assert rec["n_merged_measured"] == 2  # three rows of x[10] (the original and two repeats) folded into one
    assert messy["n_points"] == keep.sum()
    assert messy["effects"][0]["effect"] == clean["effects"][0]["effect"] == "offset"
    assert messy["parameters"]["c"] == pytest.approx(clean["parameters"]["c"], abs=3 * noise / np.sqrt(len(xm)))


def test_mismatched_lengths_are_named():
    with pytest.raises(residual.AnalysisInputError, match="measured: 5 x values but 4 y values"):
        residual.diagnose(np.arange(5.0), np.arange(4.0), np.arange(5.0), np.arange(5.0))


def test_structure_outside_catalogue_is_flagged():
    # the paper's measured resistance fit against its simulated one: the difference
    # 5.96 - 4.54 y + 2.75 y^0.75 kN is no catalogue effect, nor a chain of two
    rng = np.random.default_rng(41)
    xm = uneven_grid(0.05, 6.0, 120, rng)
    ym = 8.59 - 17.55 * xm + 30.01 * xm ** 0.75 + rng.normal(0, 0.3, len(xm))
    xs = np.linspace(0.0, 6.5, 66)
    result = residual.diagnose(xm, ym, xs, resistance_kN(xs), experiment="resistance")
    assert result["explained"] is False
    assert len(result["selection"]["warnings"]) == 1 and "outside the catalogue" in result["selection"]["warnings"][0]
    assert result["mechanism"]["name"] == "unexplained" and result["mechanism"]["switch"] is None
    assert all(e["mechanism"]["name"] == "unexplained" for e in result["effects"])
    assert result["rmse_after"] > 1.3 * 0.3


def test_overlap_counts_only_measured_points_inside_simulated_range():
    xm, ym, xs, ys, _ = synthetic("track", "none", {}, seed=3)
    result = residual.diagnose(xm, ym, xs, ys)
    inside = np.sum((xm >= xs.min()) & (xm <= xs.max()))
    assert inside < len(xm)  # the simulated grid falls short on purpose
    assert result["n_points"] == inside
    assert result["x_range"][0] == pytest.approx(xm[xm >= xs.min()].min())
    assert result["x_range"][1] == pytest.approx(xm[xm <= xs.max()].max())


def test_every_candidate_reported_with_its_parameters():
    xm, ym, xs, ys, _ = synthetic("specimen", "offset", EFFECTS["specimen"]["offset"], seed=5)
    result = residual.diagnose(xm, ym, xs, ys)
    assert set(result["candidates"]) == set(residual.EFFECTS)
    for name, cand in result["candidates"].items():
        assert set(cand["parameters"]) == set(residual.EFFECTS[name].parameters)
        assert cand["k"] == len(residual.EFFECTS[name].parameters)
        n = result["n_points"]
        assert cand["rmse"] == pytest.approx(np.sqrt(cand["rss"] / n))
        # the BIC of the whitened residual: recompute it from the candidate's own fit
        x = np.sort(xm)
        e = ym[np.argsort(xm)] - residual.apply_effect(name, x, residual.simulated_interpolant(xs, ys),
                                                       cand["parameters"], x0=result["x_range"][0])
        phi = cand["noise_lag1_autocorrelation"]
        u = np.concatenate([[np.sqrt(1 - phi ** 2) * e[0]], e[1:] - phi * e[:-1]])
        expected = n * np.log(np.dot(u, u) / n) - np.log(1 - phi ** 2) + cand["k"] * np.log(n)
        assert cand["bic"] == pytest.approx(expected, abs=1e-6)
        if name == "offset":  # the right fit leaves white noise: little correlation
            assert abs(phi) < 0.3, (name, phi)
        elif name == "none":  # an offset left in reads as strongly correlated noise
            assert phi > 0.5, (name, phi)


def test_diagnostics_reflect_the_residual():
    p = EFFECTS["specimen"]["offset"]
    xm, ym, xs, ys, noise = synthetic("specimen", "offset", p, seed=11)
    diag = residual.diagnose(xm, ym, xs, ys)["diagnostics"]
    assert abs(diag["bias"] - p["c"]) < 4 * noise / np.sqrt(len(xm))

    p = EFFECTS["track"]["harmonic"]
    xm, ym, xs, ys, _ = synthetic("track", "harmonic", p, seed=12)
    peak = residual.diagnose(xm, ym, xs, ys)["diagnostics"]["spectral_peak"]
    assert abs(peak["frequency"] - p["frequency"]) < 0.05 * p["frequency"]
    assert peak["false_alarm_probability"] < 1e-6

    p = EFFECTS["resistance"]["drift"]
    xm, ym, xs, ys, _ = synthetic("resistance", "drift", p, seed=13)
    diag = residual.diagnose(xm, ym, xs, ys)["diagnostics"]
    assert abs(diag["trend"]["slope"] - p["a"]) < 0.1 * p["a"]
    # expected ~0.96: std(a x) = 0.6 * 5.95 / sqrt(12) = 1.03 kN against 0.3 kN noise
    assert diag["corr_r_x"] > 0.85
    assert diag["durbin_watson"] < 1.0  # a smooth residual is serially correlated

    xm, ym, xs, ys, _ = synthetic("resistance", "none", {}, seed=14)
    diag = residual.diagnose(xm, ym, xs, ys)["diagnostics"]
    assert 1.4 < diag["durbin_watson"] < 2.6
    assert diag["spectral_peak"]["false_alarm_probability"] > 1e-3


def test_apply_effect_reproduces_the_corrected_curve():
    p = EFFECTS["track"]["damping"]
    xm, ym, xs, ys, _ = synthetic("track", "damping", p, seed=21)
    result = residual.diagnose(xm, ym, xs, ys)
    s_fn = residual.simulated_interpolant(xs, ys)
    lo, hi = result["x_range"]
    keep = (xm >= lo) & (xm <= hi)
    corrected = residual.apply_effect(result["effect"], xm[keep], s_fn, result["parameters"],
                                      x0=lo)
    rmse = np.sqrt(np.mean((ym[keep] - corrected) ** 2))
    assert rmse == pytest.approx(result["rmse_after"])
    # and the correction is the written-out damping law
    expected = s_fn(xm[keep]) * np.exp(-result["parameters"]["zeta"] * (xm[keep] - lo))
    np.testing.assert_allclose(corrected, expected)


def test_apply_effect_rejects_unknown_effect():
    with pytest.raises(residual.AnalysisInputError, match="wobble"):
        residual.apply_effect("wobble", np.arange(3.0), lambda x: x, {})


def test_mechanism_table():
    assert residual.mechanism("specimen", "drift")["switch"] == "bond_viscosity"
    assert residual.mechanism("specimen", "scale")["switch"] == "bond_viscosity"
    assert residual.mechanism("specimen", "delay")["switch"] is None  # named, no switch implemented
    assert residual.mechanism("track", "damping")["switch"] == "ballast_viscous_damping"
    assert residual.mechanism("track", "delay")["switch"] is None
    assert residual.mechanism("resistance", "scale")["switch"] == "rail_panel_load_kN"
    assert residual.mechanism("resistance", "offset")["switch"] == "shoulder_pressure_coefficient"
    other = residual.mechanism("resistance", "harmonic")
    assert other["name"] == "unexplained" and "harmonic" in other["description"]
    assert other["switch"] is None


# --------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------
CONTRACT_KEYS = {"effect", "parameters", "rmse_before", "rmse_after", "r2_before", "r2_after",
                 "candidates", "diagnostics", "n_points", "x_range"}


def write_csv(path, x, y, xname="displacement_mm", yname="resistance_kN"):
    with open(path, "w") as stream:
        stream.write(f"{xname},{yname}\n")
        for a, b in zip(x, y):
            stream.write(f"{a:.10g},{b:.10g}\n")
    return str(path)


@pytest.fixture
def resistance_files(tmp_path):
    xm, ym, xs, ys, _ = synthetic("resistance", "offset", EFFECTS["resistance"]["offset"], seed=31)
    return (write_csv(tmp_path / "measured.csv", xm, ym),
            write_csv(tmp_path / "simulated.csv", xs, ys), tmp_path)


def cli_args(measured, simulated, out, *extra, x="displacement_mm", y="resistance_kN"):
    return ["residual", "--measured", measured, "--simulated", simulated,
            "--x", x, "--y", y, "--out", str(out), *extra]


def test_cli_round_trip_with_mechanism(resistance_files, capsys):
    measured, simulated, tmp = resistance_files
    out = tmp / "out.json"
    status = cli.main(cli_args(measured, simulated, out, "--experiment", "resistance"))
    assert status == 0
    with open(out) as stream:
        result = json.load(stream, parse_constant=pytest.fail)  # strict JSON: no NaN
    assert CONTRACT_KEYS <= set(result)
    assert result["n_points"] == SHAPES["resistance"][1][2]  # simulated grid covers all
    assert len(result["x_range"]) == 2
    assert result["effect"] == "offset"
    assert result["mechanism"]["switch"] == "shoulder_pressure_coefficient"
    assert set(result["mechanism"]) == {"name", "description", "switch"}
    assert abs(result["parameters"]["c"] - EFFECTS["resistance"]["offset"]["c"]) < 0.15
    printed = capsys.readouterr().out
    assert "offset" in printed and "shoulder_pressure_coefficient" in printed


def test_cli_as_module_subprocess(resistance_files):
    measured, simulated, tmp = resistance_files
    out = tmp / "sub.json"
    proc = subprocess.run([sys.executable, "-m", "analysis", *cli_args(measured, simulated, out)],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    with open(out) as stream:
        assert CONTRACT_KEYS <= set(json.load(stream))


def test_cli_missing_column(resistance_files, capsys):
    measured, simulated, tmp = resistance_files
    out = tmp / "never.json"
    status = cli.main(cli_args(measured, simulated, out, y="force_kN"))
    assert status == 2
    err = capsys.readouterr().err
    assert "force_kN" in err and "measured.csv" in err
    assert not out.exists()


def test_cli_missing_file(resistance_files, capsys):
    measured, simulated, tmp = resistance_files
    out = tmp / "never.json"
    status = cli.main(cli_args(str(tmp / "absent.csv"), simulated, out))
    assert status == 2
    assert "absent.csv" in capsys.readouterr().err
    assert not out.exists()


def test_cli_too_few_overlapping_points(tmp_path, capsys):
    xm = np.linspace(0.0, 6.0, 100)
    xs = np.linspace(5.8, 8.0, 30)  # overlaps only the last few measured points
    measured = write_csv(tmp_path / "measured.csv", xm, resistance_kN(xm))
    simulated = write_csv(tmp_path / "simulated.csv", xs, resistance_kN(xs))
    out = tmp_path / "never.json"
    status = cli.main(cli_args(measured, simulated, out))
    assert status == 2
    err = capsys.readouterr().err
    assert "overlap" in err and "measured.csv" in err and "simulated.csv" in err
    assert not out.exists()


def test_catalogue_entries_are_complete():
    for name, effect in residual.EFFECTS.items():
        assert effect.name == name
        assert len(effect.units) == len(effect.parameters)
        assert effect.solver is not None or effect.initial_guess is not None


def test_new_effect_is_one_registry_entry(monkeypatch):
    # a quadratic bow m = s + b (x - x0)^2, fitted by the generic least-squares path
    bow = residual.Effect(
        "bow", ("b",), lambda x, s_fn, th, x0: s_fn(x) + th[0] * (np.asarray(x) - x0) ** 2,
        lambda d: [np.zeros(1)], "m = s + b (x - x0)^2", units=("y/x^2",))
    monkeypatch.setitem(residual.EFFECTS, "bow", bow)
    rng = np.random.default_rng(51)
    xm = uneven_grid(0.0, T_END, 300, rng)
    ym = track_velocity(xm) + 2.0 * (xm - xm[0]) ** 2 + rng.normal(0, 0.01, len(xm))
    xs = np.linspace(0.0, T_END, 200)
    result = residual.diagnose(xm, ym, xs, track_velocity(xs))
    assert result["effect"] == "bow"
    assert abs(result["parameters"]["b"] - 2.0) < 0.2
    assert "bow" in result["candidates"]
