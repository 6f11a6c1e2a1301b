"""The study summaries of the track sweeps (analysis/sweeps.py: thickness, speed, speed over packings, and
their commands run in-process) and the results layout's command (analysis/layout.py's main), on inputs whose
answers follow from how they were made."""
import json
import os

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis import cli, layout, sweeps
from analysis.io import AnalysisInputError
from conftest import only_figure

G0 = 9.80665


# --------------------------------------------------------------------------- layout: its command
@pytest.fixture
def toy_table(tmp_path, monkeypatch):
    """A sweep table of the experiment "toy" (table toy.table) with comments, blank and indented lines."""
    folder = tmp_path / "tables"
    folder.mkdir()
    (folder / "toy.table").write_text("# a toy sweep\ndescription seed load\n\n   \nseed1 1 'a.csv'\n"
                                      "   # an indented comment\nseed2 2 'b.csv'\n")
    monkeypatch.setattr(layout, "TABLES_DIR", str(folder))
    monkeypatch.setitem(layout.TABLE_OF_EXPERIMENT, "toy", "toy")
    return folder


def test_a_table_leaves_out_comments_and_blank_lines(toy_table):
    assert layout.table_rows("toy") == [{"description": "seed1", "seed": "1", "load": "'a.csv'"},
                                        {"description": "seed2", "seed": "2", "load": "'b.csv'"}]
    assert layout.table_path("toy") == os.path.join(str(toy_table), "toy.table")


def test_the_layout_command_lists_an_experiments_runs(toy_table, capsys):
    assert layout.main(["runs", "toy"]) == 0
    assert capsys.readouterr().out == "seed1 seed2\n"


def test_the_layout_command_gives_a_rows_yade_arguments(toy_table, capsys):
    assert layout.main(["row-args", "toy", "seed2"]) == 0
    assert capsys.readouterr().out == "seed=2 load='b.csv'\n"


def test_the_layout_command_names_a_push_run():
    import io
    from contextlib import redirect_stdout

    out = io.StringIO()
    with redirect_stdout(out):
        assert layout.main(["push-run", "seed3", "0.0200"]) == 0
    assert out.getvalue() == "seed3-push0.02\n"


@pytest.mark.parametrize("argv, path", [
    (["summary", "thickness"], os.path.join("results", "thickness", "summary.json")),
    (["summary", "thickness", "t16cm"], os.path.join("results", "thickness", "t16cm", "summary.json")),
    (["summary", "bed", "t16cm", "--results", "/r"], os.path.join("/r", "bed", "t16cm", "bed.json")),
])
def test_the_layout_command_gives_a_summarys_path(capsys, argv, path):
    assert layout.main(argv) == 0
    assert capsys.readouterr().out == path + "\n"


@pytest.mark.parametrize("argv, named", [(["runs", "nothing"], "'nothing'"), (["row-args", "toy", "seed9"], "'seed9'")])
def test_the_layout_command_refuses_an_unknown_experiment_or_row_by_name(toy_table, capsys, argv, named):
    assert layout.main(argv) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.startswith("error: ") and named in out.err and out.err.endswith("\n")


def test_the_layout_command_needs_a_command(capsys):
    with pytest.raises(SystemExit) as exit_:
        layout.main([])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "python3 -m analysis.layout" in err and "command" in err


# --------------------------------------------------------------------------- sweeps: thickness
def _layers(scale, peak_v=(1.3, 1.15, 0.89, 0.65)):
    return {layer: {"peak_displacement_mm": scale * d, "peak_stress_MPa": 0.05 + scale * s, "dynamic_stress_MPa": scale * s,
                    "peak_velocity_m_s": v, "velocity_amplitude_m_s": v / 2, "velocity_frequency_hz": 10.0,
                    "velocity_r2": 0.95, "an_extra_figure": 1.0}
            for layer, d, s, v in zip(sweeps.LAYERS, (5.0, 4.5, 2.6, 1.7), (0.4, 0.32, 1.26, 1.64), peak_v)}


def _thickness_runs(order=(24, 8, 16)):
    scale = {8: 1.0, 16: 0.9, 24: 0.8}
    return {f"t{cm}cm": {"run": f"t{cm}cm", "asphalt_thickness_cm": float(cm), "resolution": f"res{cm}",
                         "layers": _layers(scale[cm])} for cm in order}


def test_the_thickness_summary_orders_the_thicknesses_and_keeps_each_layers_figures():
    out = sweeps.thickness_summary(_thickness_runs())
    assert list(out["by_thickness_cm"]) == ["8", "16", "24"]
    row = out["by_thickness_cm"]["16"]
    assert row["run"] == "t16cm" and set(row) == {"run", *sweeps.LAYERS}
    assert row["ballast"] == {k: _layers(0.9)["ballast"][k] for k in sweeps.THICKNESS_KEYS}
    assert out["resolution"] == "res8", "the thinnest run's"
    # each step 10 % of 8 cm's figure: 0.1 / 1.0, then 0.1 / 0.9
    for layer in sweeps.LAYERS:
        for key in ("peak_displacement_mm", "dynamic_stress_MPa"):
            assert out["reduction_ratios"][layer][key] == pytest.approx({"8->16": 0.1, "16->24": 0.1 / 0.9})
    assert out["attenuation_ratios"]["24"] == pytest.approx({"ballast->asphalt": 1 - 0.89 / 1.15,
                                                             "asphalt->subgrade": 1 - 0.65 / 0.89})


def test_the_thickness_summary_records_a_ratio_it_cannot_take_instead_of_failing():
    runs = _thickness_runs()
    runs["t8cm"]["layers"]["subgrade"]["peak_displacement_mm"] = 0.0
    runs["t16cm"]["layers"]["asphalt"]["peak_velocity_m_s"] = 0.0
    out = sweeps.thickness_summary(runs)
    assert out["reduction_ratios"]["subgrade"]["peak_displacement_mm"] == {
        "error": "reduction ratio: reference value is zero"}
    assert out["reduction_ratios"]["ballast"]["peak_displacement_mm"] == pytest.approx({"8->16": 0.1, "16->24": 0.1 / 0.9})
    assert out["attenuation_ratios"]["16"] == {"error": "attenuation ratios: peaks must be positive (use max |v|)"}
    assert set(out["attenuation_ratios"]["8"]) == {"ballast->asphalt", "asphalt->subgrade"}


def test_the_thickness_summary_of_no_runs_says_why_it_has_no_ratios():
    out = sweeps.thickness_summary({})
    assert out["by_thickness_cm"] == {} and out["attenuation_ratios"] == {} and out["resolution"] is None
    assert out["reduction_ratios"]["ballast"]["peak_stress_MPa"] == {
        "error": "reduction ratios: need at least two values, got 0"}


def _track_series(settle_mm, rebound_mm, rest=True):
    """Two 10 Hz Eq. 2 cycles (0.2 s) and, with ``rest``, 0.1 s unloaded: the sleeper goes down with the load,
    keeps ``settle_mm`` at the load's end and comes back ``rebound_mm`` in the rest."""
    t = np.linspace(0.0, 0.3 if rest else 0.2, 601 if rest else 401)
    loaded = t <= 0.2 + 1e-12
    load = np.where(loaded, -60.0 * (1 - np.cos(2 * np.pi * 10.0 * t)), 0.0)
    d = np.where(loaded, 2.0 * load / 120.0 - settle_mm * t / 0.2, -settle_mm + rebound_mm * (t - 0.2) / 0.1)
    frame = {"time_s": t, "load_kN": load}
    for k, layer in enumerate(sweeps.LAYERS):
        frame[f"{layer}_displacement_mm"] = d / (k + 1)
        frame[f"{layer}_velocity_m_s"] = np.gradient(d / (k + 1), t) * 1e-3
        frame[f"{layer}_stress_MPa"] = 0.05 - 0.001 * load / (k + 1)
    return pd.DataFrame(frame)


def test_the_thickness_summary_adds_each_sleepers_settlement_from_its_series():
    runs = _thickness_runs()
    runs["t8cm"]["load_end_s"] = 0.2
    runs["t16cm"]["load_end_s"] = 0.2
    series = {"t8cm": _track_series(1.0, 0.3), "t16cm": _track_series(0.8, 0.2), "t24cm": _track_series(0.5, 0.0, False)}
    out = sweeps.thickness_summary(runs, series)
    for cm, settle, rebound in (("8", 1.0, 0.3), ("16", 0.8, 0.2), ("24", 0.5, 0.0)):
        sleeper = out["by_thickness_cm"][cm]["sleeper"]
        frame = series[f"t{cm}cm"]
        under = frame[frame["time_s"] <= 0.2 + 1e-9]["sleeper_displacement_mm"]
        assert sleeper["permanent_settlement_mm"] == pytest.approx(settle - rebound)
        assert sleeper["settlement_at_load_end_mm"] == pytest.approx(settle)
        assert sleeper["dynamic_deflection_mm"] == pytest.approx(-under.min() - settle)
        assert sleeper["end_velocity_m_s"] == pytest.approx(frame["sleeper_velocity_m_s"].iloc[-1])
        assert sleeper["peak_displacement_mm"] == runs[f"t{cm}cm"]["layers"]["sleeper"]["peak_displacement_mm"]
    assert out["by_thickness_cm"]["8"]["sleeper"]["rest_s"] == pytest.approx(0.1)
    assert "rest_s" not in out["by_thickness_cm"]["24"]["sleeper"], "no load_end_s: the series' end is the load's"
    assert "permanent_settlement_mm" not in out["by_thickness_cm"]["8"]["ballast"]


# --------------------------------------------------------------------------- sweeps: speed
def test_the_speed_summary_orders_the_speeds_and_keeps_each_runs_spectrum_figures():
    def run(kmh, peak, centroid=None):
        spec = {"peak_frequency_hz": peak, "peak_acceleration_g": peak / 100.0}
        if centroid is not None:
            spec["centroid_frequency_hz"] = centroid
        return {"run": f"v{kmh:g}kmh", "speed_kmh": kmh, "load_data_kind": "synthesized", "ballast_spectrum": spec}

    out = sweeps.speed_summary({"a": run(160.0, 3188.0, 2000.0), "b": run(80, 1089.0, 900.0), "c": run(120, 2669.0)})
    assert list(out) == ["by_speed_kmh"] and list(out["by_speed_kmh"]) == ["80", "120", "160"]
    assert out["by_speed_kmh"]["160"] == {"peak_frequency_hz": 3188.0, "peak_acceleration_g": 31.88,
                                          "centroid_frequency_hz": 2000.0, "load_data_kind": "synthesized",
                                          "run": "v160kmh"}
    assert out["by_speed_kmh"]["120"]["centroid_frequency_hz"] is None, "summarised before the centroid"
    with pytest.raises(AnalysisInputError) as error:
        sweeps.speed_summary({"a": run(80, 1089.0), "b": dict(run(120, 2669.0), speed_kmh=None, run="v_unknown")})
    assert str(error.value) == "run v_unknown: its load file names no speed_kmh"


def _ensemble_run(kmh, seed, peak_hz, centroid_hz, peak_g, run=None):
    return {"run": run or f"v{kmh}kmh-seed{seed}", "speed_kmh": kmh, "seed": seed,
            "ballast_spectrum": {"peak_frequency_hz": peak_hz, "peak_acceleration_g": peak_g,
                                 "centroid_frequency_hz": centroid_hz}}


def _p_value_of_slope(x, y):
    """Two-sided p-value of a zero least-squares slope, from the slope's t statistic on n - 2 degrees of freedom."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    sxx = np.sum((x - x.mean()) ** 2)
    slope = np.sum((x - x.mean()) * (y - y.mean())) / sxx
    resid = y - y.mean() - slope * (x - x.mean())
    se = np.sqrt(np.sum(resid ** 2) / (x.size - 2) / sxx)
    return slope, se, 2 * stats.t.sf(abs(slope / se), x.size - 2)


def test_the_speed_trend_is_read_at_its_significance_level_on_both_sides():
    speeds = [80, 80, 120, 120, 160, 160]
    centroid = [900.0, 960.0, 1000.0, 930.0, 1010.0, 1060.0]
    acceleration = [0.60, 0.55, 0.50, 0.58, 0.45, 0.50]
    runs = [_ensemble_run(kmh, i, 300.0 + 10 * i, c, g) for i, (kmh, c, g) in enumerate(zip(speeds, centroid, acceleration))]
    slope, se, p = _p_value_of_slope(speeds, centroid)
    slope_g, _, p_g = _p_value_of_slope(speeds, acceleration)
    assert 0.001 < p < 0.2 and slope > 0 and slope_g < 0
    inside = sweeps.speed_ensemble(runs, trend_p=1.001 * p)
    trend = inside["trend_with_speed"]["centroid_frequency_hz"]
    assert trend["rises"] and not trend["falls"]
    assert trend["slope_per_kmh"] == pytest.approx(slope) and trend["slope_stderr_per_kmh"] == pytest.approx(se)
    assert trend["p_value"] == pytest.approx(p)
    assert inside["trend_p"] == 1.001 * p and inside["n_runs"] == 6
    outside = sweeps.speed_ensemble(runs, trend_p=0.999 * p)["trend_with_speed"]["centroid_frequency_hz"]
    assert not outside["rises"] and not outside["falls"]
    falling = sweeps.speed_ensemble(runs, trend_p=1.001 * p_g)["trend_with_speed"]["peak_acceleration_g"]
    assert falling["falls"] and not falling["rises"] and falling["p_value"] == pytest.approx(p_g)
    assert not sweeps.speed_ensemble(runs, trend_p=0.999 * p_g)["trend_with_speed"]["peak_acceleration_g"]["falls"]


def test_the_default_trend_level_is_five_percent():
    from scipy import optimize

    speeds = np.array([80, 80, 120, 120, 160, 160], float)
    scatter = np.array([30.0, -30.0, -35.0, 35.0, 20.0, -20.0])   # the same scatter about any slope

    def runs_with(slope):
        return [_ensemble_run(kmh, i, 300.0, 900.0 + slope * kmh + r, 0.5) for i, (kmh, r) in enumerate(zip(speeds, scatter))]

    # the slope whose p-value is 0.05 exactly, then a little more and a little less
    edge = optimize.brentq(lambda slope: _p_value_of_slope(speeds, 900.0 + slope * speeds + scatter)[2] - 0.05, 0.01, 10.0)
    assert sweeps.speed_ensemble(runs_with(1.01 * edge))["trend_with_speed"]["centroid_frequency_hz"]["rises"]
    assert not sweeps.speed_ensemble(runs_with(0.99 * edge))["trend_with_speed"]["centroid_frequency_hz"]["rises"]
    assert sweeps.speed_ensemble(runs_with(edge))["trend_p"] == 0.05


def test_the_speed_ensemble_groups_by_speed_and_orders_seeds_with_none_last():
    runs = [_ensemble_run(80, None, 100.0, 900.0, 0.5, run="v80kmh"), _ensemble_run(80.0, 2, 110.0, 910.0, 0.6, run="v80kmh-seed2"),
            _ensemble_run(80, 1, 120.0, 920.0, 0.7), _ensemble_run("120", 1, 200.0, 1000.0, 0.8),
            _ensemble_run(160, 1, 300.0, 1100.0, 0.9)]
    out = sweeps.speed_ensemble(runs)
    assert list(out["by_speed_kmh"]) == ["80", "120", "160"]
    entry = out["by_speed_kmh"]["80"]
    assert entry["n"] == 3 and entry["seeds"] == [1, 2, None] and entry["runs"] == ["v80kmh-seed1", "v80kmh-seed2", "v80kmh"]
    assert entry["peak_acceleration_g"] == {"values": [0.7, 0.6, 0.5], "mean": pytest.approx(0.6),
                                            "median": pytest.approx(0.6), "sd": pytest.approx(0.1)}
    single = out["by_speed_kmh"]["120"]["centroid_frequency_hz"]
    assert single == {"values": [1000.0], "mean": 1000.0, "median": 1000.0, "sd": None}
    assert out["n_runs"] == 5


def test_the_speed_ensemble_names_the_run_it_cannot_read():
    good = [_ensemble_run(kmh, 1, 300.0, 900.0, 0.5) for kmh in (80, 120, 160)]
    with pytest.raises(AnalysisInputError) as error:
        sweeps.speed_ensemble(good + [dict(_ensemble_run(80, 2, 1, 1, 1), ballast_spectrum=None)])
    assert str(error.value) == ("run v80kmh-seed2: its ballast_spectrum lacks peak_frequency_hz, peak_acceleration_g, "
                                "centroid_frequency_hz")
    partial = _ensemble_run(120, 2, 300.0, 900.0, 0.5)
    partial["ballast_spectrum"]["peak_acceleration_g"] = None
    with pytest.raises(AnalysisInputError) as error:
        sweeps.speed_ensemble(good + [partial])
    assert str(error.value) == "run v120kmh-seed2: its ballast_spectrum lacks peak_acceleration_g"
    with pytest.raises(AnalysisInputError) as error:
        sweeps.speed_ensemble(good + [dict(_ensemble_run(80, 2, 1, 1, 1), speed_kmh=None)])
    assert str(error.value) == "run v80kmh-seed2: its load file names no speed_kmh"
    with pytest.raises(AnalysisInputError) as error:
        sweeps.speed_ensemble(good[:2] + [_ensemble_run(80.0, 2, 1, 1, 1)])
    assert str(error.value) == "speed ensemble: runs at 2 speed(s); a trend needs at least 3"
    with pytest.raises(AnalysisInputError) as error:
        sweeps.speed_ensemble(good + [_ensemble_run(120, None, 1, 1, 1), _ensemble_run(120, None, 2, 2, 2)])
    assert str(error.value) == "speed ensemble: 120 km/h has the same seed twice ([1, None, None])"


# --------------------------------------------------------------------------- sweeps: the commands, in-process
def _write_run(folder, summary, series):
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps(summary))
    series.to_csv(folder / "series.csv", index=False)


def test_summarize_thickness_writes_the_summary_and_draws_every_thickness(tmp_path, capsys, saved_figures):
    folder = tmp_path / "thickness"
    runs = _thickness_runs()
    frames = {"t8cm": _track_series(1.0, 0.3), "t16cm": _track_series(0.8, 0.2), "t24cm": _track_series(0.5, 0.1)}
    for name, summary in runs.items():
        _write_run(folder / name, dict(summary, load_end_s=0.2), frames[name])
    out = tmp_path / "study" / "summary.json"
    assert cli.main(["summarize-thickness", str(folder), "--runs", "t16cm", "t8cm", "t24cm", "--out", str(out),
                     "--json"]) == 0
    written = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == written
    for cm, settle, rebound in (("8", 1.0, 0.3), ("16", 0.8, 0.2), ("24", 0.5, 0.1)):
        assert written["by_thickness_cm"][cm]["sleeper"]["permanent_settlement_mm"] == pytest.approx(settle - rebound)
    assert written["reduction_ratios"]["asphalt"]["dynamic_stress_MPa"] == pytest.approx({"8->16": 0.1, "16->24": 0.1 / 0.9})
    fig = only_figure(saved_figures, str(tmp_path / "study" / "thickness.png"), (16, 9))
    axes = np.array(fig.axes).reshape(3, 4)
    for j, layer in enumerate(sweeps.LAYERS):
        for i, quantity in enumerate(("velocity_m_s", "displacement_mm", "stress_MPa")):
            lines = axes[i, j].get_lines()
            assert [line.get_label() for line in lines] == ["8 cm", "16 cm", "24 cm"]
            for line, name in zip(lines, ("t8cm", "t16cm", "t24cm")):
                np.testing.assert_allclose(line.get_ydata(), frames[name][f"{layer}_{quantity}"])


def _speed_series(f_hz, amp_g, fs=1.0e4, n=2500):
    t = np.arange(n) / fs
    return pd.DataFrame({"time_s": t, "ballast_velocity_m_s": -amp_g * G0 / (2 * np.pi * f_hz) * np.cos(2 * np.pi * f_hz * t)})


def test_summarize_speed_reads_each_spectrum_from_its_series_and_draws_them(tmp_path, capsys, saved_figures):
    folder = tmp_path / "speed"
    tones = {80: (400.0, 2.0), 120: (800.0, 3.0), 160: (1200.0, 4.0)}
    for kmh, (f, g) in tones.items():
        _write_run(folder / f"v{kmh}kmh", {"run": f"v{kmh}kmh", "speed_kmh": kmh, "load_data_kind": "synthesized",
                                           "ballast_spectrum": {"peak_frequency_hz": 1.0, "peak_acceleration_g": 1.0}},
                   _speed_series(f, g))
    out = tmp_path / "study" / "summary.json"
    assert cli.main(["summarize-speed", str(folder), "--runs", "v160kmh", "v80kmh", "v120kmh", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith(f"{'by_speed_kmh':>24}: ")
    by = json.loads(out.read_text())["by_speed_kmh"]
    assert list(by) == ["80", "120", "160"]
    for kmh, (f, g) in tones.items():
        assert by[str(kmh)]["peak_frequency_hz"] == pytest.approx(f, rel=0.002)
        assert by[str(kmh)]["peak_acceleration_g"] == pytest.approx(g, rel=0.01)
        assert by[str(kmh)]["centroid_frequency_hz"] == pytest.approx(f, rel=0.01)
    fig = only_figure(saved_figures, str(tmp_path / "study" / "speed_spectra.png"), (8, 4.5))
    lines = fig.axes[0].get_lines()
    assert [line.get_label() for line in lines] == ["80 km/h", "120 km/h", "160 km/h"]
    for line, (f, g) in zip(lines, tones.values()):
        x, y = line.get_xdata(), line.get_ydata()
        assert x.max() <= 5000.0 and x[np.argmax(y)] == pytest.approx(f, rel=0.005)
        assert y.max() == pytest.approx(g, rel=0.02)


def test_summarize_speed_seeds_names_each_run_from_the_results_folder(tmp_path, capsys, saved_figures):
    results = tmp_path / "results"
    folders = []
    for kmh, f in ((80, 400.0), (120, 800.0), (160, 1200.0)):
        for seed, where in ((1, "speed"), (2, "speed_seeds")):
            run = results / where / (f"v{kmh}kmh" + ("" if seed == 1 else f"-seed{seed}"))
            _write_run(run, {"run": run.name, "speed_kmh": kmh, "seed": seed}, _speed_series(f * (1 + 0.01 * seed), 2.0))
            folders.append(str(run))
    out = results / "speed_seeds" / "summary.json"
    assert cli.main(["summarize-speed-seeds", "--runs", *folders, "--out", str(out), "--json"]) == 0
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    assert result["by_speed_kmh"]["160"]["runs"] == ["speed/v160kmh", "speed_seeds/v160kmh-seed2"]
    assert result["by_speed_kmh"]["80"]["peak_frequency_hz"]["values"] == pytest.approx([404.0, 408.0], rel=0.002)
    assert result["trend_with_speed"]["peak_frequency_hz"]["rises"]
    fig = only_figure(saved_figures, str(results / "speed_seeds" / "speed_seeds.png"), (10, 4.2))
    assert fig.axes[0].get_xlabel() == "train speed (km/h)"


def test_summarize_speed_seeds_names_a_run_folder_without_a_summary(tmp_path, capsys):
    out = tmp_path / "results" / "speed_seeds" / "summary.json"
    assert cli.main(["summarize-speed-seeds", "--runs", str(tmp_path / "nowhere"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "nowhere" in err and "missing" in err and not out.exists()


# --------------------------------------------------------------------------- more edges
def test_the_speed_ensembles_refusal_of_no_runs_and_the_sd_of_two():
    with pytest.raises(AnalysisInputError) as error:
        sweeps.speed_ensemble([])
    assert str(error.value) == "speed ensemble: no runs"
    runs = [_ensemble_run(kmh, seed, 300.0, 900.0 + 10.0 * seed, 0.5) for kmh in (80, 120, 160) for seed in (1, 3)]
    assert sweeps.speed_ensemble(runs)["by_speed_kmh"]["120"]["centroid_frequency_hz"]["sd"] == pytest.approx(
        np.std([910.0, 930.0], ddof=1))


@pytest.mark.parametrize("slope", [0.5, -0.5])
def test_a_shallow_significant_slope_is_a_rise_or_a_fall_by_its_sign(slope):
    speeds = np.array([80, 80, 120, 120, 160, 160], float)
    scatter = np.array([1.0, -1.0, -1.5, 1.5, 0.5, -0.5])
    runs = [_ensemble_run(kmh, i, 300.0, 900.0 + slope * kmh + r, 0.5) for i, (kmh, r) in enumerate(zip(speeds, scatter))]
    _, _, p = _p_value_of_slope(speeds, 900.0 + slope * speeds + scatter)
    assert p < 1e-4
    trend = sweeps.speed_ensemble(runs)["trend_with_speed"]["centroid_frequency_hz"]
    assert (trend["rises"], trend["falls"]) == ((True, False) if slope > 0 else (False, True))
    assert trend["slope_per_kmh"] == pytest.approx(slope, abs=0.05)


def test_summarize_speed_draws_each_spectrum_up_to_5_khz(tmp_path, capsys, saved_figures):
    folder = tmp_path / "speed"
    for kmh, f in ((80, 400.0), (160, 1200.0)):
        _write_run(folder / f"v{kmh}kmh", {"run": f"v{kmh}kmh", "speed_kmh": kmh, "load_data_kind": "synthesized",
                                           "ballast_spectrum": {}}, _speed_series(f, 2.0, fs=16384.0, n=4096))
    out = tmp_path / "summary.json"
    assert cli.main(["summarize-speed", str(folder), "--runs", "v80kmh", "v160kmh", "--out", str(out)]) == 0
    fig = only_figure(saved_figures, str(tmp_path / "speed_spectra.png"), (8, 4.5))
    for line in fig.axes[0].get_lines():   # 0.25 s padded 4x: 1 Hz bins exactly, Nyquist 8192 Hz
        assert line.get_xdata()[-1] == 5000.0 and np.diff(line.get_xdata())[0] == pytest.approx(1.0)


def test_a_thickness_run_is_named_in_whole_centimetres():
    assert [layout.thickness_run(m) for m in (0.6, 1.0, 0.155)] == ["t60cm", "t100cm", "t16cm"]


def test_the_layout_commands_usage_names_it():
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit):
        layout.main(["runs"])
    assert err.getvalue().startswith("usage: python3 -m analysis.layout runs ")


def test_the_layout_command_refuses_a_push_speed_that_is_not_a_number(capsys):
    with pytest.raises(SystemExit) as exit_:
        layout.main(["push-run", "seed1", "fast"])
    assert exit_.value.code == 2 and "invalid float value: 'fast'" in capsys.readouterr().err
