"""Track-dynamics analyses (Sec. 3, Table 4, Figs. 12-16) on synthetic signals with known answers."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from analysis import sweeps
from analysis import track as tr
from analysis.io import AnalysisInputError
from conftest import ROOT

G0 = 9.80665


def velocity_record(a, f, noise=0.01, t0=0.0, fs=1000.0, duration=0.3, seed=0):
    """Three 10 Hz load cycles of the Table 4 shape plus white noise (m/s)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration * fs)) + 1) / fs
    return t, tr.sinusoid_model(t, a, f, t0) + noise * rng.standard_normal(t.size)


def tone_record(tones, fs=20000.0, duration=0.3):
    """Sum of sines ((amplitude m/s^2, frequency Hz, phase rad), ...) sampled at fs."""
    t = np.arange(int(round(duration * fs))) / fs
    return t, sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in tones)


def test_sinusoid_model_is_minus_a_one_minus_cos():
    t = np.linspace(0, 0.3, 1001)
    v = tr.sinusoid_model(t, 0.49, 9.95)
    np.testing.assert_allclose(v, -0.49 * (1 - np.cos(2 * np.pi * 9.95 * t)), atol=1e-12)
    assert v.max() == pytest.approx(0.0, abs=1e-12) and v.min() == pytest.approx(-0.98, rel=1e-3)


@pytest.mark.parametrize("a, f", [(0.49, 9.95), (0.44, 9.55), (0.16, 8.89), (-0.3, 10.4)])
def test_fit_velocity_recovers_amplitude_and_frequency(a, f):
    t, v = velocity_record(a, f, noise=0.02 * abs(a))
    fit = tr.fit_velocity(t, v)
    assert fit["amplitude_m_s"] == pytest.approx(a, rel=0.01)
    assert fit["frequency_hz"] == pytest.approx(f, rel=0.01)
    assert fit["time_shift_s"] == 0.0 and fit["r2"] > 0.99
    assert fit["rmse_m_s"] == pytest.approx(0.02 * abs(a), rel=0.2)
    assert fit["fitted_peak_m_s"] == pytest.approx(2 * abs(a), rel=0.01)


def test_fit_velocity_with_phase_recovers_a_time_shift():
    t, v = velocity_record(0.3, 10.0, t0=0.012, noise=0.005, seed=1)
    fit = tr.fit_velocity(t, v, with_phase=True)
    assert fit["amplitude_m_s"] == pytest.approx(0.3, rel=0.01)
    assert fit["frequency_hz"] == pytest.approx(10.0, rel=0.01)
    assert fit["time_shift_s"] == pytest.approx(0.012, abs=3e-4)
    # without the shift the same record fits worse
    assert tr.fit_velocity(t, v)["r2"] < fit["r2"]


def test_fit_velocity_works_on_uneven_sampling():
    t, v = velocity_record(0.44, 9.55, noise=0.005, seed=2)
    keep = np.r_[True, np.random.default_rng(3).random(t.size - 2) > 0.3, True]
    fit = tr.fit_velocity(t[keep], v[keep])
    assert fit["frequency_hz"] == pytest.approx(9.55, rel=0.01) and fit["n_points"] == keep.sum()


def test_peak_velocity_is_max_abs():
    assert tr.peak_velocity([0.1, -1.15, 0.9]) == 1.15
    with pytest.raises(AnalysisInputError, match="NaN"):
        tr.peak_velocity([0.1, np.nan])


def test_attenuation_ratios_use_the_successive_definition():
    ratios = tr.attenuation_ratios({"ballast": 1.15, "asphalt": 0.89, "subgrade": 0.65})
    assert list(ratios) == ["ballast->asphalt", "asphalt->subgrade"]
    assert ratios["ballast->asphalt"] == pytest.approx(1 - 0.89 / 1.15)
    assert round(100 * ratios["ballast->asphalt"], 1) == 22.6            # paper: 22.6 %
    assert round(100 * ratios["asphalt->subgrade"], 1) == 27.0           # paper prints 26.6 % ...
    # ... which the same definition gives for peaks that round to the printed 1.15, 0.89, 0.65:
    peaks = [1.1454, 0.8865, 0.6507]
    assert [round(p, 2) for p in peaks] == [1.15, 0.89, 0.65]
    assert [round(100 * r, 1) for r in tr.attenuation_ratios(peaks).values()] == [22.6, 26.6]


def test_attenuation_rejects_bad_peaks():
    with pytest.raises(AnalysisInputError, match="positive"):
        tr.attenuation_ratios([1.0, -0.5])
    with pytest.raises(AnalysisInputError, match="at least two"):
        tr.attenuation_ratios([1.0])


def test_reduction_ratios_are_successive_as_in_the_paper():
    disp = tr.successive_reduction_ratios({8: 4.53, 16: 4.23, 24: 4.02})   # ballast, cm (Sec. 3.2)
    assert round(100 * disp["8->16"], 1) == 6.6                           # paper: 6.6 %
    assert disp["16->24"] == pytest.approx(1 - 4.02 / 4.23)               # 4.96 %; paper prints 4.9 %
    assert [round(100 * r, 1) for r in tr.successive_reduction_ratios([4.530, 4.231, 4.024]).values()] == [6.6, 4.9]
    # relative to 8 cm the second step would be 11.3 %, not the paper's number
    assert round(100 * tr.reduction_ratio(4.02, 4.53), 1) == 11.3
    stress = tr.successive_reduction_ratios([0.32, 0.24, 0.12])           # ballast, MPa (Sec. 3.3)
    assert list(stress.values()) == pytest.approx([0.25, 0.50])           # paper: 25 % and 50 %
    with pytest.raises(AnalysisInputError, match="zero"):
        tr.reduction_ratio(1.0, 0.0)


@pytest.mark.parametrize("amp_g, freq", [(15.21, 1089.3), (24.57, 3188.0), (3.0, 1000.0)])
def test_spectrum_peak_of_a_sine(amp_g, freq):
    t, a = tone_record([(amp_g * G0, freq, 0.4)])
    freqs, amps = tr.acceleration_spectrum(t, a)
    peak = tr.spectral_peak(freqs, amps)
    assert peak["peak_amplitude_g"] == pytest.approx(amp_g, rel=0.01)
    assert peak["peak_frequency_hz"] == pytest.approx(freq, rel=0.01)
    assert abs(peak["peak_frequency_hz"] - freq) < 0.1 / 0.3   # a tenth of the 1/T resolution


@pytest.mark.parametrize("window", ["hann", "boxcar", "hamming"])
def test_spectrum_scaling_corrects_the_window_gain(window):
    t, a = tone_record([(2.0 * G0, 1000.0, 0.0)])   # exactly on a bin of the 0.3 s record
    freqs, amps = tr.acceleration_spectrum(t, a, window=window, pad_factor=1)
    k = int(np.argmin(np.abs(freqs - 1000.0)))
    assert amps[k] == pytest.approx(2.0, rel=1e-3)


def test_spectrum_of_two_tones_finds_the_larger():
    t, a = tone_record([(5.0 * G0, 1089.3, 0.0), (8.0 * G0, 2669.7, 1.0)])
    peak = tr.spectral_peak(*tr.acceleration_spectrum(t, a))
    assert peak["peak_frequency_hz"] == pytest.approx(2669.7, rel=0.01)
    assert peak["peak_amplitude_g"] == pytest.approx(8.0, rel=0.01)
    low = tr.spectral_peak(*tr.acceleration_spectrum(t, a), fmax_hz=2000.0)
    assert low["peak_frequency_hz"] == pytest.approx(1089.3, rel=0.01)


@pytest.mark.parametrize("amp_g, freq", [(15.21, 1089.3), (17.71, 2669.0), (24.57, 3188.0), (5.0, 4500.0)])
def test_spectrum_from_a_sampled_velocity_is_exact_where_a_finite_difference_is_not(amp_g, freq):
    # the track monitors' sampling: 1e-4 s (Nyquist 5 kHz), a 0.25 s record
    fs, duration = 1.0e4, 0.25
    t = np.arange(int(round(duration * fs))) / fs
    a0 = amp_g * G0
    v = -a0 / (2 * np.pi * freq) * np.cos(2 * np.pi * freq * t + 0.3)   # dv/dt = a0 sin(2 pi f t + 0.3)
    peak = tr.spectral_peak(*tr.acceleration_spectrum_from_velocity(t, v), fmin_hz=20.0)
    assert peak["peak_amplitude_g"] == pytest.approx(amp_g, rel=0.01)
    assert peak["peak_frequency_hz"] == pytest.approx(freq, rel=0.002)
    # the central difference of the same samples reports sin(w dt) / (w dt) of the amplitude
    gain = np.sin(2 * np.pi * freq / fs) / (2 * np.pi * freq / fs)
    differenced = tr.spectral_peak(*tr.acceleration_spectrum(t, np.gradient(v, t)), fmin_hz=20.0)
    assert differenced["peak_amplitude_g"] == pytest.approx(gain * amp_g, rel=0.02)


def test_a_tone_lost_to_the_finite_difference_is_found_from_the_velocity():
    # 10 g at 1089 Hz and 12 g at 3188 Hz: the difference halves the higher tone and picks the lower one
    fs = 1.0e4
    t = np.arange(2500) / fs
    v = sum(-a * G0 / (2 * np.pi * f) * np.cos(2 * np.pi * f * t) for a, f in ((10.0, 1089.0), (12.0, 3188.0)))
    series = pd.DataFrame({"time_s": t, "ballast_velocity_m_s": v, "ballast_acceleration_m_s2": np.gradient(v, t)})
    peak = tr.ballast_spectrum_peak(series)
    assert peak["peak_frequency_hz"] == pytest.approx(3188.0, rel=0.002)
    assert peak["peak_acceleration_g"] == pytest.approx(12.0, rel=0.01)
    differenced = tr.spectral_peak(*tr.acceleration_spectrum(t, series["ballast_acceleration_m_s2"]), fmin_hz=20.0)
    assert differenced["peak_frequency_hz"] == pytest.approx(1089.0, rel=0.002)


def test_spectral_centroid_is_the_power_weighted_mean_frequency_of_two_tones():
    # 10 g at 300 Hz and 5 g at 1800 Hz: (100 * 300 + 25 * 1800) / 125 = 600 Hz; the peak is the 300 Hz tone
    fs = 1.0e4
    t = np.arange(2500) / fs
    v = sum(-a * G0 / (2 * np.pi * f) * np.cos(2 * np.pi * f * t) for a, f in ((10.0, 300.0), (5.0, 1800.0)))
    series = pd.DataFrame({"time_s": t, "ballast_velocity_m_s": v})
    spectrum = tr.ballast_spectrum_peak(series)
    assert spectrum["centroid_frequency_hz"] == pytest.approx(600.0, rel=0.01)
    assert spectrum["peak_frequency_hz"] == pytest.approx(300.0, rel=0.002)
    # a band that holds one tone gives that tone; the amplitude's unit does not matter
    freqs, amps = tr.ballast_acceleration_spectrum(series)
    assert tr.spectral_centroid(freqs, amps, fmin_hz=1000.0) == pytest.approx(1800.0, rel=0.005)
    assert tr.spectral_centroid(freqs, 7.0 * amps) == pytest.approx(tr.spectral_centroid(freqs, amps))
    with pytest.raises(AnalysisInputError, match="no energy"):
        tr.spectral_centroid(freqs, np.zeros_like(amps))
    with pytest.raises(AnalysisInputError, match="negative"):
        tr.spectral_centroid(freqs, -amps)


def test_cli_spectrum_from_a_velocity_column(tmp_path):
    fs = 1.0e4
    t = np.arange(2500) / fs
    path = tmp_path / "v.csv"
    pd.DataFrame({"time_s": t, "ballast_velocity_m_s": -3.0 * G0 / (2 * np.pi * 2669.0) * np.cos(2 * np.pi * 2669.0 * t)}
                 ).to_csv(path, index=False)
    out = _run("spectrum", str(path), "--velocity-column", "ballast_velocity_m_s", "--fmin", "20", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["peak_amplitude_g"] == pytest.approx(3.0, rel=0.01)
    assert result["peak_frequency_hz"] == pytest.approx(2669.0, rel=0.002)
    assert result["centroid_frequency_hz"] == pytest.approx(2669.0, rel=0.005)
    assert "velocity" in result["from"]
    out = _run("spectrum", str(path), "--velocity-column", "v_ballast")
    assert out.returncode == 2 and "v_ballast" in out.stderr


def test_spectrum_rejects_uneven_or_nan_input():
    t, a = tone_record([(1.0, 1000.0, 0.0)])
    t_uneven = t.copy()
    t_uneven[100:] += 0.3 / 20000.0
    with pytest.raises(AnalysisInputError, match="not evenly sampled"):
        tr.acceleration_spectrum(t_uneven, a)
    a_nan = a.copy()
    a_nan[10] = np.nan
    with pytest.raises(AnalysisInputError, match="acceleration contains NaN"):
        tr.acceleration_spectrum(t, a_nan)
    with pytest.raises(AnalysisInputError, match="too few samples"):
        tr.acceleration_spectrum(t[:5], a[:5])


def _run(*args):
    return subprocess.run([sys.executable, "-m", "analysis", *args], capture_output=True, text=True, cwd=ROOT)


def test_cli_fit_velocity_json(tmp_path):
    t, v = velocity_record(0.26, 9.37, noise=0.005, seed=5)
    path = tmp_path / "velocity.csv"
    pd.DataFrame({"time_s": t, "velocity_m_s": v}).to_csv(path, index=False)
    out = _run("fit-velocity", str(path), "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["amplitude_m_s"] == pytest.approx(0.26, rel=0.01)
    assert result["frequency_hz"] == pytest.approx(9.37, rel=0.01)
    bad = _run("fit-velocity", str(path), "--velocity-column", "v_ballast")
    assert bad.returncode == 2 and "v_ballast" in bad.stderr


def test_cli_spectrum_json_plot_and_csv(tmp_path):
    t, a = tone_record([(17.71 * G0, 2669.0, 0.2)])
    path = tmp_path / "acc.csv"
    pd.DataFrame({"time_s": t, "acceleration_m_s2": a}).to_csv(path, index=False)
    png, csv = tmp_path / "spec.png", tmp_path / "spec.csv"
    out = _run("spectrum", str(path), "--json", "--plot", str(png), "--out", str(csv))
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["peak_frequency_hz"] == pytest.approx(2669.0, rel=0.01)
    assert result["peak_amplitude_g"] == pytest.approx(17.71, rel=0.01)
    assert result["sample_rate_hz"] == pytest.approx(20000.0)
    assert png.stat().st_size > 0
    spectrum = pd.read_csv(csv)
    assert spectrum["frequency_hz"].max() <= 5000.0 and spectrum["amplitude_g"].max() == pytest.approx(17.71, rel=0.02)


def test_cli_spectrum_bad_inputs_exit_2(tmp_path):
    t, a = tone_record([(1.0, 1000.0, 0.0)])
    t[50:] += 1e-5   # a jump in the time base
    path = tmp_path / "uneven.csv"
    pd.DataFrame({"time_s": t, "acceleration_m_s2": a}).to_csv(path, index=False)
    out = _run("spectrum", str(path))
    assert out.returncode == 2 and "not evenly sampled" in out.stderr and "uneven.csv" in out.stderr
    out = _run("spectrum", str(path), "--acceleration-column", "acc_g")
    assert out.returncode == 2 and "acc_g" in out.stderr
    short = tmp_path / "short.csv"
    pd.DataFrame({"time_s": t[:4], "acceleration_m_s2": a[:4]}).to_csv(short, index=False)
    out = _run("spectrum", str(short))
    assert out.returncode == 2 and "too few samples" in out.stderr


def test_table4_reference_matches_the_paper_and_fits_back():
    from calibration.track import table4

    shipped = pd.read_csv(f"{ROOT}/calibration/track/table4_velocity.csv")
    pd.testing.assert_frame_equal(shipped, table4.table4(), check_dtype=False)
    assert list(shipped["amplitude_m_s"]) == [0.49, 0.44, 0.26, 0.16]
    assert list(shipped["frequency_hz"]) == [9.95, 9.55, 9.37, 8.89]
    curves = table4.reference_curves()
    assert curves["time_s"].iloc[-1] == pytest.approx(0.3) and len(curves) == 301
    for _, row in shipped.iterrows():
        fit = tr.fit_velocity(curves["time_s"], curves[f"velocity_{row['location']}_m_s"])
        assert fit["amplitude_m_s"] == pytest.approx(row["amplitude_m_s"], rel=1e-6)
        assert fit["frequency_hz"] == pytest.approx(row["frequency_hz"], rel=1e-6)


def test_table4_velocity_drifts_a_over_f_per_cycle():
    from calibration.track import table4

    a, f, _ = table4.TABLE4["sleeper"]
    t = np.linspace(0.0, 1.0 / f, 20001)
    v = tr.sinusoid_model(t, a, f)
    integral = np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t))    # trapezoid
    assert integral == pytest.approx(-table4.drift_per_cycle_m(a, f), rel=1e-6)
    assert table4.displacement(a, f, 1.0 / f) == pytest.approx(integral, rel=1e-6)


def test_uniform_resample_keeps_a_tone_on_an_uneven_grid():
    # a 700 Hz tone sampled at jittered times (the sampler's period follows dt) comes back on an even grid
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.9e-4, 1.1e-4, 3000))
    grid, v = tr.uniform_resample(t, 2.0 * np.sin(2 * np.pi * 700.0 * t))
    assert np.allclose(np.diff(grid), np.diff(grid)[0])
    freqs, amps = tr.acceleration_spectrum(grid, v)
    peak = tr.spectral_peak(freqs, amps)
    assert peak["peak_frequency_hz"] == pytest.approx(700.0, rel=0.01)
    assert peak["peak_amplitude_g"] == pytest.approx(2.0 / 9.80665, rel=0.02)


def test_thickness_summary_reduces_the_dynamic_stress_apart_from_the_stress_at_rest():
    from analysis import sweeps

    # the paper's ballast dynamic stresses 0.32 / 0.24 / 0.12 MPa (25 % and 50 % reductions) read by circles
    # that start at 0.05 MPa at rest: the peak stress mixes the rest in, the dynamic stress does not
    dynamic = {8: 0.32, 16: 0.24, 24: 0.12}
    summaries = {}
    for cm, d in dynamic.items():
        layers = {layer: {"peak_displacement_mm": 1.0, "peak_stress_MPa": 0.05 + d, "dynamic_stress_MPa": d,
                          "peak_velocity_m_s": v, "velocity_amplitude_m_s": v / 2, "velocity_frequency_hz": 10.0,
                          "velocity_r2": 0.9}
                  for layer, v in zip(sweeps.LAYERS, (1.3, 1.15, 0.89, 0.65))}
        summaries[f"t{cm}cm"] = {"run": f"t{cm}cm", "asphalt_thickness_cm": cm, "resolution": "default", "layers": layers}
    out = sweeps.thickness_summary(summaries)
    dyn = out["reduction_ratios"]["ballast"]["dynamic_stress_MPa"]
    assert dyn == pytest.approx({"8->16": 0.25, "16->24": 0.50})
    peak = out["reduction_ratios"]["ballast"]["peak_stress_MPa"]
    assert peak == pytest.approx({"8->16": 0.08 / 0.37, "16->24": 0.12 / 0.29})
    assert out["attenuation_ratios"]["16"] == pytest.approx({"ballast->asphalt": 1 - 0.89 / 1.15,
                                                             "asphalt->subgrade": 1 - 0.65 / 0.89})
    assert list(out["by_thickness_cm"]) == ["8", "16", "24"]
    assert all("ballast_column" not in row for row in out["by_thickness_cm"].values()), "older runs have none"
    summaries["t16cm"]["ballast_column"] = {"compaction_mm": 1.5, "flow_mm": 4.0}
    assert sweeps.thickness_summary(summaries)["by_thickness_cm"]["16"]["ballast_column"] == {"compaction_mm": 1.5,
                                                                                               "flow_mm": 4.0}


def test_summarize_speed_takes_the_spectrum_from_each_runs_series(tmp_path):
    # two speed runs whose summaries were written before the centroid (and carry a stale peak): the study
    # summary recomputes both from series.csv
    fs = 1.0e4
    t = np.arange(2500) / fs
    folder = tmp_path / "speed"
    for run, kmh, f in (("v80kmh", 80, 400.0), ("v160kmh", 160, 1200.0)):
        (folder / run).mkdir(parents=True)
        v = -2.0 * G0 / (2 * np.pi * f) * np.cos(2 * np.pi * f * t)
        pd.DataFrame({"time_s": t, "ballast_velocity_m_s": v}).to_csv(folder / run / "series.csv", index=False)
        (folder / run / "summary.json").write_text(json.dumps({
            "run": run, "speed_kmh": kmh, "load_data_kind": "synthesized",
            "ballast_spectrum": {"peak_frequency_hz": 1.0, "peak_acceleration_g": 1.0}}))
    out = _run("summarize-speed", str(folder), "--runs", "v80kmh", "v160kmh", "--out", str(folder / "summary.json"),
               "--json")
    assert out.returncode == 0, out.stderr
    by = json.loads((folder / "summary.json").read_text())["by_speed_kmh"]
    for kmh, f in (("80", 400.0), ("160", 1200.0)):
        assert by[kmh]["peak_frequency_hz"] == pytest.approx(f, rel=0.002)
        assert by[kmh]["peak_acceleration_g"] == pytest.approx(2.0, rel=0.01)
        assert by[kmh]["centroid_frequency_hz"] == pytest.approx(f, rel=0.01)
    assert (folder / "speed_spectra.png").exists()


# --------------------------------------------------------------------------- speed study over packings
def _ensemble_run(kmh, seed, peak_hz, centroid_hz, peak_g):
    return {"run": f"v{kmh}kmh-seed{seed}", "speed_kmh": kmh, "seed": seed,
            "ballast_spectrum": {"peak_frequency_hz": peak_hz, "peak_acceleration_g": peak_g,
                                 "centroid_frequency_hz": centroid_hz}}


def test_speed_ensemble_gives_each_speeds_mean_and_spread():
    runs = [_ensemble_run(kmh, seed, 100.0 * seed, 900.0 + seed, 0.5)
            for kmh in (80, 120, 160) for seed in (3, 1, 2)]
    out = sweeps.speed_ensemble(runs)
    entry = out["by_speed_kmh"]["120"]
    assert entry["n"] == 3 and entry["seeds"] == [1, 2, 3]
    assert entry["peak_frequency_hz"]["values"] == [100.0, 200.0, 300.0]
    assert entry["peak_frequency_hz"]["mean"] == pytest.approx(200.0)
    assert entry["peak_frequency_hz"]["sd"] == pytest.approx(100.0)  # sample SD
    assert entry["peak_frequency_hz"]["median"] == pytest.approx(200.0)
    jumpy = sweeps.speed_ensemble([_ensemble_run(kmh, seed, 490.0 if seed == 1 else 40.0 + seed, 900.0, 0.5)
                                   for kmh in (80, 120, 160) for seed in (1, 2, 3)])
    assert jumpy["by_speed_kmh"]["80"]["peak_frequency_hz"]["median"] == pytest.approx(43.0)  # 490, 42, 43 Hz: one jump, the median holds
    assert entry["centroid_frequency_hz"]["mean"] == pytest.approx(902.0)
    assert list(out["by_speed_kmh"]) == ["80", "120", "160"] and out["n_runs"] == 9


def test_speed_ensemble_reads_a_trend_only_beyond_the_scatter():
    rng = np.random.default_rng(4)
    speeds = (80, 120, 160)
    # centroid rising 5 Hz per km/h with 20 Hz scatter; peak frequency jumping with no trend (sd 150 Hz)
    runs = [_ensemble_run(kmh, seed, 300.0 + rng.normal(0, 150.0), 500.0 + 5.0 * kmh + rng.normal(0, 20.0),
                          0.6 - 0.001 * kmh + rng.normal(0, 0.002))
            for kmh in speeds for seed in (1, 2, 3, 4)]
    trend = sweeps.speed_ensemble(runs)["trend_with_speed"]
    assert trend["centroid_frequency_hz"]["rises"] and not trend["centroid_frequency_hz"]["falls"]
    assert trend["centroid_frequency_hz"]["slope_per_kmh"] == pytest.approx(5.0, abs=4 * trend[
        "centroid_frequency_hz"]["slope_stderr_per_kmh"])
    assert not trend["peak_frequency_hz"]["rises"] and not trend["peak_frequency_hz"]["falls"]
    assert trend["peak_acceleration_g"]["falls"] and not trend["peak_acceleration_g"]["rises"]
    # one run per speed and a rising but noisy figure: three points read no trend at 5 %
    noisy = [_ensemble_run(80, 1, 1, 1000.0, 1), _ensemble_run(120, 1, 1, 900.0, 1), _ensemble_run(160, 1, 1, 1150.0, 1)]
    assert not sweeps.speed_ensemble(noisy)["trend_with_speed"]["centroid_frequency_hz"]["rises"]


def test_speed_ensemble_refuses_what_it_cannot_read():
    good = [_ensemble_run(kmh, 1, 300.0, 900.0, 0.5) for kmh in (80, 120, 160)]
    with pytest.raises(AnalysisInputError, match="at least 3"):
        sweeps.speed_ensemble(good[:2])
    with pytest.raises(AnalysisInputError, match="same seed twice"):
        sweeps.speed_ensemble(good + [_ensemble_run(80, 1, 310.0, 905.0, 0.5)])
    stale = dict(good[0], ballast_spectrum={"peak_frequency_hz": 300.0, "peak_acceleration_g": 0.5})
    with pytest.raises(AnalysisInputError, match="centroid_frequency_hz"):
        sweeps.speed_ensemble([stale] + good[1:])
    with pytest.raises(AnalysisInputError, match="speed_kmh"):
        sweeps.speed_ensemble([dict(good[0], speed_kmh=None)] + good[1:])
    with pytest.raises(AnalysisInputError, match="no runs"):
        sweeps.speed_ensemble([])


def test_summarize_speed_seeds_cli_from_run_folders_anywhere(tmp_path):
    fs = 1.0e4
    t = np.arange(2500) / fs
    folders = []
    for kmh, f in ((80, 400.0), (120, 800.0), (160, 1200.0)):
        for seed, where in ((1, "speed"), (2, "speed_seeds")):
            run = tmp_path / "results" / where / (f"v{kmh}kmh" + ("" if seed == 1 else f"-seed{seed}"))
            run.mkdir(parents=True)
            fk = f * (1.0 + 0.01 * seed)
            v = -2.0 * G0 / (2 * np.pi * fk) * np.cos(2 * np.pi * fk * t)
            pd.DataFrame({"time_s": t, "ballast_velocity_m_s": v}).to_csv(run / "series.csv", index=False)
            # a stale spectrum in the summary: the CLI takes it from series.csv
            (run / "summary.json").write_text(json.dumps({"run": run.name, "speed_kmh": kmh, "seed": seed,
                                                          "ballast_spectrum": {"peak_frequency_hz": 1.0}}))
            folders.append(str(run))
    out_path = tmp_path / "results" / "speed_seeds" / "summary.json"
    out = _run("summarize-speed-seeds", "--runs", *folders, "--out", str(out_path), "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out_path.read_text())
    entry = result["by_speed_kmh"]["120"]
    assert entry["runs"] == ["speed/v120kmh", "speed_seeds/v120kmh-seed2"]
    assert entry["peak_frequency_hz"]["values"] == pytest.approx([808.0, 816.0], rel=0.002)
    assert entry["peak_acceleration_g"]["mean"] == pytest.approx(2.0, rel=0.01)
    assert result["trend_with_speed"]["centroid_frequency_hz"]["rises"]
    assert (out_path.parent / "speed_seeds.png").exists()
    bad = _run("summarize-speed-seeds", "--runs", str(tmp_path / "nowhere"), "--out", str(out_path))
    assert bad.returncode != 0 and "nowhere" in bad.stderr


def test_layer_summary_reads_peaks_from_a_synthetic_run_with_known_answers():
    from analysis.track import layer_summary

    t = np.linspace(0.0, 0.3, 3001)
    f = 10.0
    shape = -1 - np.sin(2 * np.pi * f * t - np.pi / 2)  # Table 4's form: 0 at t = 0, -2 at its trough
    series = pd.DataFrame({
        "time_s": t,
        "ballast_velocity_m_s": 0.2 * shape,
        "ballast_displacement_mm": 3.0 * shape / 2,  # down to -3 mm
        "ballast_stress_MPa": 0.05 + 0.1 * (-shape / 2),  # 0.05 MPa at rest, up to 0.15
        "asphalt_velocity_m_s": np.zeros_like(t),  # no motion: the fit fails, its figures are NaN
        "asphalt_displacement_mm": np.full_like(t, 0.5),  # only up: no downward peak
        "asphalt_stress_MPa": np.full_like(t, 0.2),
    })
    out = layer_summary(series, ["ballast", "asphalt"], frequency_hz=f)
    b = out["ballast"]
    assert b["peak_displacement_mm"] == pytest.approx(3.0, rel=1e-6)
    assert b["peak_stress_MPa"] == pytest.approx(0.15, rel=1e-6)
    assert b["dynamic_stress_MPa"] == pytest.approx(0.10, rel=1e-6), "peak minus the stress at the start"
    assert b["peak_velocity_m_s"] == pytest.approx(0.4, rel=1e-6)
    assert b["velocity_amplitude_m_s"] == pytest.approx(0.2, rel=1e-3)
    assert b["velocity_frequency_hz"] == pytest.approx(f, rel=1e-3) and b["velocity_r2"] > 0.999
    a = out["asphalt"]
    assert a["peak_displacement_mm"] == 0.0 and a["dynamic_stress_MPa"] == pytest.approx(0.0)
    assert a["peak_velocity_m_s"] == 0.0


def test_sleeper_settlement_reads_the_end_of_the_last_cycle():
    # Eq. 2 over two cycles: the sleeper follows the load down 2 mm and keeps 0.5 mm more per cycle
    t = np.linspace(0.0, 0.2, 401)
    load = -60.0 * (1 - np.cos(2 * np.pi * 10.0 * t))
    d = 2.0 * load / 120.0 - 0.5 * t / 0.1
    out = tr.sleeper_settlement(d, load)
    assert out["permanent_settlement_mm"] == pytest.approx(1.0)
    assert out["dynamic_deflection_mm"] == pytest.approx(-d.min() - 1.0)
    # a heave at the end is a negative settlement
    assert tr.sleeper_settlement(-d, load)["permanent_settlement_mm"] == pytest.approx(-1.0)
    # the velocity at the end says whether the bed was still coming back
    v = np.gradient(d, t) * 1e-3
    assert tr.sleeper_settlement(d, load, v)["end_velocity_m_s"] == pytest.approx(v[-1])
    assert "end_velocity_m_s" not in out
    for bad in (v[:-1], np.append(v[:-1], np.nan)):
        with pytest.raises(AnalysisInputError, match="velocity"):
            tr.sleeper_settlement(d, load, bad)


def test_sleeper_settlement_refuses_a_run_that_does_not_end_unloaded():
    load = np.array([0.0, -120.0, 0.0])
    d = np.array([0.0, -3.0, -1.0])
    edge = tr.UNLOADED_SHARE * 120.0
    assert tr.sleeper_settlement(d, load[:-1].tolist() + [-edge])["permanent_settlement_mm"] == 1.0  # just inside
    with pytest.raises(AnalysisInputError, match="not unloaded"):
        tr.sleeper_settlement(d, load[:-1].tolist() + [-edge * 1.001])  # just outside
    with pytest.raises(AnalysisInputError, match="not unloaded"):
        tr.sleeper_settlement(d, np.zeros(3))
    for bad in ((d[:2], load), (np.array([0.0, np.nan, 1.0]), load), (d[:1], load[:1])):
        with pytest.raises(AnalysisInputError, match="finite series"):
            tr.sleeper_settlement(*bad)


def test_sleeper_settlement_after_a_rest_reads_the_permanent_part_at_its_end():
    # two cycles, then 0.1 s unloaded in which the bed comes back from 1.0 to 0.4 mm
    t = np.linspace(0.0, 0.3, 601)
    load = np.where(t <= 0.2, -60.0 * (1 - np.cos(2 * np.pi * 10.0 * t)), 0.0)
    d = np.where(t <= 0.2, 2.0 * load / 120.0 - 0.5 * t / 0.1, -0.4 - 0.6 * np.exp(-(t - 0.2) / 0.01))
    out = tr.sleeper_settlement(d, load, None, t, 0.2)
    assert out["settlement_at_load_end_mm"] == pytest.approx(1.0)
    assert out["permanent_settlement_mm"] == pytest.approx(0.4, abs=1e-3)
    assert out["dynamic_deflection_mm"] == pytest.approx(-d[t <= 0.2].min() - 1.0)
    assert out["rest_s"] == pytest.approx(0.1)
    # without the load's end the series' end is read as the load's
    assert tr.sleeper_settlement(d, load)["settlement_at_load_end_mm"] == pytest.approx(0.4, abs=1e-3)
    with pytest.raises(AnalysisInputError, match="before the load's end"):
        tr.sleeper_settlement(d, load, None, t, 0.35)
    with pytest.raises(AnalysisInputError, match="time_s"):
        tr.sleeper_settlement(d, load, None, None, 0.2)
    loaded_end = load.copy()
    loaded_end[np.flatnonzero(t <= 0.2)[-1]] = -10.0  # the load not back to zero at the cycle's end
    with pytest.raises(AnalysisInputError, match="at the load's end"):
        tr.sleeper_settlement(d, loaded_end, None, t, 0.2)


def _column(bottom, top, porosity, stones, followed=None, x0=0.0, x1=0.3):
    reading = {"x0_m": x0, "x1_m": x1, "bottom_m": bottom, "top_m": top, "porosity": porosity, "stones": stones}
    if followed is not None:
        reading["followed"] = followed
    return reading


def test_a_column_that_only_compacts_has_no_flow():
    # h0 0.30 m at n 0.20; the same solid at n 0.15 stands (0.8 / 0.85) x 0.30 m high
    h1 = 0.30 * 0.8 / 0.85
    stones = {1: [0.1, 0.1], 2: [0.2, 0.2]}
    split = tr.column_settlement(_column(0.0, 0.30, 0.20, stones), _column(0.0, h1, 0.15, {}, followed=stones))
    assert split["shortening_mm"] == pytest.approx(1e3 * (0.30 - h1))
    assert split["compaction_mm"] == pytest.approx(split["shortening_mm"], rel=1e-12)
    assert split["flow_mm"] == pytest.approx(0.0, abs=1e-9)
    assert split["stones_out_fraction"] == 0 and split["outward_mm"] == 0 and split["down_mm"] == 0


def test_a_column_that_loses_stones_at_its_porosity_is_all_flow():
    # 5 mm shorter at the same porosity: the solid of 5 mm of column has left it
    split = tr.column_settlement(_column(0.01, 0.31, 0.2, {1: [0.1, 0.1]}),
                                 _column(0.008, 0.303, 0.2, {}, followed={1: [0.1, 0.1]}))
    assert split["shortening_mm"] == pytest.approx(5.0)
    assert split["flow_mm"] == pytest.approx(5.0, rel=1e-12) and split["compaction_mm"] == pytest.approx(0.0, abs=1e-9)
    assert split["bottom_down_mm"] == pytest.approx(2.0) and split["top_down_mm"] == pytest.approx(7.0)
    assert split["height_before_mm"] == pytest.approx(300.0) and split["height_after_mm"] == pytest.approx(295.0)


def test_compaction_and_flow_add_up_and_a_dilating_column_has_negative_compaction():
    split = tr.column_settlement(_column(0.0, 0.30, 0.18, {1: [0.1, 0.1]}),
                                 _column(0.0, 0.295, 0.19, {}, followed={1: [0.1, 0.1]}))
    assert split["compaction_mm"] < 0 < split["flow_mm"]
    assert split["compaction_mm"] + split["flow_mm"] == pytest.approx(split["shortening_mm"], rel=1e-12)
    # by the solid's balance: the solid lost over the column's solid fraction after
    lost = 0.82 * 0.30 - 0.81 * 0.295
    assert split["flow_mm"] == pytest.approx(1e3 * lost / 0.81, rel=1e-12)


def test_the_stones_that_left_are_counted_and_their_movement_is_read_outward_and_down():
    # the column spans 0-0.3 m (middle 0.15): the left stone moves 4 mm left and 1 mm down, the right one 2 mm
    # right and out of the span, the middle-right one 1 mm left (inward) and 3 mm up
    before = {1: [0.05, 0.1], 2: [0.299, 0.1], 3: [0.2, 0.2]}
    followed = {"1": [0.046, 0.099], "2": [0.301, 0.1], "3": [0.199, 0.203]}
    split = tr.column_settlement(_column(0.0, 0.3, 0.2, before), _column(0.0, 0.3, 0.2, {}, followed=followed))
    assert split["stones_before"] == 3 and split["stones_out_fraction"] == pytest.approx(1 / 3)
    assert split["outward_mm"] == pytest.approx((4 + 2 - 1) / 3)
    assert split["down_mm"] == pytest.approx((1 + 0 - 3) / 3)


@pytest.mark.parametrize("change, message", [
    (lambda b, a: b.pop("porosity"), "lacks porosity"),
    (lambda b, a: a.pop("top_m"), "after lacks top_m"),
    (lambda b, a: b.update(top_m=b["bottom_m"]), "top at or below its bottom"),
    (lambda b, a: a.update(porosity=1.0), "porosity of 1.0"),
    (lambda b, a: b.update(porosity=-1e-9), "porosity of -1e-09"),
    (lambda b, a: b.update(stones={}), "no stone"),
    (lambda b, a: a.update(followed={}), "stone 1 of the column before has no position"),
    (lambda b, a: a.pop("followed"), "stone 1 of the column before has no position"),
])
def test_a_malformed_column_reading_is_refused_by_name(change, message):
    before, after = _column(0.0, 0.3, 0.2, {1: [0.1, 0.1]}), _column(0.0, 0.3, 0.2, {}, followed={1: [0.1, 0.1]})
    change(before, after)
    with pytest.raises(AnalysisInputError, match=message):
        tr.column_settlement(before, after)


def test_the_porosity_edges_zero_and_just_below_one_are_accepted():
    for n in (0.0, 0.999):
        split = tr.column_settlement(_column(0.0, 0.3, n, {1: [0.1, 0.1]}), _column(0.0, 0.3, n, {}, followed={1: [0.1, 0.1]}))
        assert split["compaction_mm"] == pytest.approx(0.0, abs=1e-9)
