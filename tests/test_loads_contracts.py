"""The load layer's contracts that the mutation run (make mutation, docs/testing.md) found unchecked.

Each test states a behaviour of loads/ from its docstring or its physics and builds its expectation from
the definition, not from a run: the spectrum's resampling of a non-uniform record, the check summary and
its warnings at their edges, the data command's reproducible headers, the irregularity's cosine sum.
"""
import json
import os
import sys

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from loads import cli  # noqa: E402
from loads.eq2 import eq2_history  # noqa: E402
from loads.fileformat import LoadFileError, LoadHistory, read_load_history  # noqa: E402
from loads.irregularity import LOW_DISTURBANCE, irregularity_lines, synthesize_irregularity  # noqa: E402
from loads.spectrum import spectral_peaks, uniform_samples, welch_psd  # noqa: E402
from loads.synth import eisenmann_dynamic_factor, eisenmann_speed_factor  # noqa: E402


def _jittered(t0=0.25, fs=1000.0, n=400, jitter=0.2, slope=3.0, offset=-7.0):
    """A linear force on a non-uniform grid (steps of 1/fs, each moved by up to +-jitter of a step)."""
    rng = np.random.default_rng(11)
    t = t0 + (np.arange(n) + rng.uniform(-jitter, jitter, n) * (np.arange(n) % 2)) / fs
    return LoadHistory(t, offset + slope * t, {})


# ----------------------------------------------------------------- spectrum

def test_a_uniform_record_is_its_own_samples():
    h = eq2_history(duration_s=0.2, sample_rate_Hz=2000.0)
    force, fs, resampled = uniform_samples(h)
    assert resampled is False and force is h.force_kN and fs == h.sample_rate_Hz


def test_a_non_uniform_record_is_resampled_linearly_onto_its_median_step_from_its_first_time():
    h = _jittered()
    assert not h.is_uniform()
    force, fs, resampled = uniform_samples(h)
    assert resampled is True and fs == h.sample_rate_Hz
    grid = h.time_s[0] + np.arange(int(np.floor(h.duration_s * fs)) + 1) / fs
    assert len(force) == len(grid) and grid[-1] <= h.time_s[-1] < grid[-1] + 1 / fs
    np.testing.assert_allclose(force, -7.0 + 3.0 * grid, rtol=0, atol=1e-12)   # interpolation of a line is exact


def test_a_step_off_by_a_thousandth_is_not_uniform_and_one_off_by_a_millionth_of_that_is():
    fs, n = 1000.0, 50
    steps = np.full(n - 1, 1 / fs)
    steps[7] *= 1 + 1e-3
    assert not LoadHistory(np.concatenate([[0], np.cumsum(steps)]), np.zeros(n)).is_uniform()
    steps[7] = (1 / fs) * (1 + 1e-9)
    assert LoadHistory(np.concatenate([[0], np.cumsum(steps)]), np.zeros(n)).is_uniform()
    _, _, resampled = uniform_samples(LoadHistory(np.concatenate([[0], np.cumsum(steps)]), np.zeros(n)))
    assert resampled is False


@pytest.mark.parametrize("resolution", [0.5, 2.0])
def test_welch_frequencies_are_spaced_by_the_asked_resolution(resolution):
    h = eq2_history(duration_s=4.0, sample_rate_Hz=1000.0)
    f, _ = welch_psd(h, resolution_Hz=resolution)
    assert f[1] - f[0] == pytest.approx(resolution)
    f_default, _ = welch_psd(h)
    assert f_default[1] - f_default[0] == pytest.approx(0.5)        # the documented default


def test_a_welch_segment_is_never_shorter_than_8_samples():
    h = eq2_history(duration_s=0.1, sample_rate_Hz=1000.0)          # 101 samples
    f, _ = welch_psd(h, resolution_Hz=500.0)                         # asks for 2-sample segments
    assert f[1] - f[0] == pytest.approx(1000.0 / 8)


def test_spectral_peaks_ignore_a_peak_below_fmin_and_keep_it_above():
    fs, n = 1000.0, 8000
    t = np.arange(n) / fs
    h = LoadHistory(t, -50 + 10 * np.sin(2 * np.pi * 12.0 * t) + 3 * np.sin(2 * np.pi * 40.0 * t), {})
    freqs = [p["frequency_Hz"] for p in spectral_peaks(h)]
    assert freqs[:2] == pytest.approx([12.0, 40.0], abs=0.5)
    assert [p["frequency_Hz"] for p in spectral_peaks(h, fmin_Hz=20.0)][0] == pytest.approx(40.0, abs=0.5)
    assert [p["frequency_Hz"] for p in spectral_peaks(h, resolution_Hz=2.0)][0] == pytest.approx(12.0, abs=2.0)
    f, _ = welch_psd(h, resolution_Hz=2.0)
    assert f[1] - f[0] == pytest.approx(2.0)


# ----------------------------------------------------------------- check summary

def test_the_check_summary_reports_the_records_own_extremes_and_says_what_the_data_are():
    h = eq2_history(duration_s=0.3, sample_rate_Hz=1000.0)
    h.metadata["data_kind"] = "measured"
    h.metadata["source"] = "a logger"
    s = cli.check_summary("x.txt", h)
    i = int(np.argmin(h.force_kN))
    assert s["file"] == "x.txt" and s["data_kind"] == "measured" and s["source"] == "a logger"
    assert s["samples"] == len(h.force_kN) and s["duration_s"] == h.duration_s
    assert s["sample_rate_Hz"] == h.sample_rate_Hz
    assert s["peak_force_kN"] == h.force_kN[i] and s["peak_time_s"] == h.time_s[i]
    assert s["max_force_kN"] == h.force_kN.max() and s["mean_force_kN"] == h.force_kN.mean()
    assert s["spectral_peaks"] == spectral_peaks(h)
    assert s["warnings"] == []
    json.dumps(s)                                                   # plain Python values


def test_the_check_summary_says_unknown_for_a_file_that_does_not_say():
    s = cli.check_summary("x.txt", LoadHistory([0.0, 1.0], [-1.0, -2.0], {}))
    assert s["data_kind"] == "unknown" and s["source"] == "unknown"


def _warnings(force, metadata=None, time=None):
    time = np.arange(len(force)) / 100.0 if time is None else time
    return cli.check_summary("x.txt", LoadHistory(time, np.asarray(force, float), metadata or {}))["warnings"]


def test_a_positive_mean_is_warned_about_and_a_zero_mean_is_not():
    assert _warnings([-1.0, 1.0, -1.0, 1.0]) == []
    [w] = _warnings([-1.0, 1.0, -1.0, 3.0])                        # mean 0.5 kN up
    assert w.startswith("mean force is positive (upward)") and w.endswith("'# force_sign: downward_positive'")


def test_synthesized_data_and_resampling_are_warned_about():
    [w] = _warnings([-1.0, -2.0, -1.0], {"data_kind": "synthesized", "source": "a model"})
    assert w.startswith("SYNTHESIZED data")
    assert _warnings([-1.0, -2.0, -1.0], {"data_kind": "measured"}) == []
    h = _jittered(offset=-100.0)
    [w] = cli.check_summary("x.txt", h)["warnings"]
    assert w.startswith("non-uniform sampling")


def test_check_prints_the_summary_and_eq2_writes_what_it_was_asked(tmp_path, capsys):
    out = tmp_path / "eq2.txt"
    assert cli.main(["eq2", "--out", str(out), "--f0-kN", "30", "--frequency-Hz", "5", "--duration", "0.4",
                     "--sample-rate", "1000"]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out}: 401 samples")
    h = read_load_history(out)
    assert h.force_kN.min() == pytest.approx(-60.0) and h.sample_rate_Hz == pytest.approx(1000.0)
    assert float(h.metadata["F0_kN"]) == 30.0 and float(h.metadata["frequency_Hz"]) == 5.0
    assert h.metadata["generated_by"].startswith("/usr/bin/python3 -m loads eq2 --out")
    assert cli.main(["check", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"{out}: OK") and "-60.0000 kN" in text


# ----------------------------------------------------------------- command line

def test_the_data_command_writes_each_speed_with_a_header_that_rebuilds_it(tmp_path, capsys):
    assert cli.main(["data", "--out-dir", str(tmp_path), "--duration", "0.2", "--sample-rate", "1000",
                     "--seed", "7"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"vertical_load_{v}kmh.txt" for v in cli.DATA_SPEEDS_KMH)
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == len(cli.DATA_SPEEDS_KMH) and all(line.startswith("wrote ") for line in printed)
    for speed in cli.DATA_SPEEDS_KMH:
        path = tmp_path / f"vertical_load_{speed}kmh.txt"
        h = read_load_history(path)
        assert float(h.metadata["speed_kmh"]) == speed and h.metadata["seed"] == "7"
        assert h.duration_s == pytest.approx(0.2) and h.sample_rate_Hz == pytest.approx(1000.0)
        command = h.metadata["generated_by"].split("same as: /usr/bin/python3 -m loads ")[1].rstrip(")").split()
        assert command[:3] == ["synth", "--speed", str(speed)]
        again = tmp_path / "again" / path.name
        command[command.index("--out") + 1] = str(again)
        assert cli.main(command) == 0
        np.testing.assert_array_equal(read_load_history(again).force_kN, h.force_kN)


def test_the_data_command_names_a_path_inside_the_checkout_relative_to_it(tmp_path, monkeypatch, capsys):
    inside = os.path.join(cli.REPO_DIR, "results", "loads-data-test")
    written = {}
    monkeypatch.setattr(cli, "write_load_history", lambda path, h: written.setdefault(path, h))
    monkeypatch.setattr(cli.os.path, "getsize", lambda path: 0)
    assert cli.main(["data", "--out-dir", inside, "--duration", "0.05", "--sample-rate", "1000"]) == 0
    for path, h in written.items():
        assert f"--out {os.path.join('results', 'loads-data-test', os.path.basename(path))} " in h.metadata["generated_by"]
    assert not os.path.exists(inside)


@pytest.mark.parametrize("delta, ok", [("0", True), ("0.2", True), ("-0.01", False), ("nan", False), ("inf", False)])
def test_the_eisenmann_delta_is_refused_below_zero_and_not_finite(tmp_path, delta, ok, capsys):
    out = tmp_path / "s.txt"
    argv = ["synth", "--speed", "80", "--duration", "0.05", "--sample-rate", "1000", "--delta", delta,
            "--out", str(out)]
    if ok:
        assert cli.main(argv) == 0 and out.exists()
    else:
        with pytest.raises(SystemExit) as info:
            cli.main(argv)
        assert info.value.code == 2 and "non-negative" in capsys.readouterr().err and not out.exists()


def test_a_load_file_error_names_the_file_alone_when_no_line_is_to_blame():
    assert str(LoadFileError("a.txt", None, "no such file")) == "a.txt: no such file"
    assert str(LoadFileError("a.txt", 3, "bad")) == "a.txt:3: bad"


# ----------------------------------------------------------------- irregularity, Eisenmann

def test_the_synthesized_profile_is_the_sum_of_its_cosines():
    k, omega, amplitude, phase, _ = irregularity_lines(LOW_DISTURBANCE, seed=5)
    x, r = synthesize_irregularity(LOW_DISTURBANCE, seed=5, max_step_m=0.5)
    assert np.max(np.diff(x)) <= 0.5
    for i in (0, 1234, len(x) // 2, len(x) - 3):
        assert r[i] == pytest.approx(np.sum(amplitude * np.cos(omega * x[i] + phase)), rel=1e-9, abs=1e-15)


def test_the_profiles_defaults_are_seed_0_and_a_5_cm_grid():
    x, r = synthesize_irregularity()
    x0, r0 = synthesize_irregularity(LOW_DISTURBANCE, seed=0, max_step_m=0.05)
    np.testing.assert_array_equal(r, r0)
    assert np.max(np.diff(x)) <= 0.05 < 2 * np.max(np.diff(x))


@pytest.mark.parametrize("speed", [40.0, 120.0])
def test_the_dynamic_factors_defaults_are_very_good_track_at_three_sigma(speed):
    assert eisenmann_dynamic_factor(speed) == pytest.approx(1 + 3 * 0.1 * eisenmann_speed_factor(speed))


# ----------------------------------------------------------------- Eq. 2's record and its checks

def test_eq2s_record_names_its_model_and_parameters():
    h = eq2_history(duration_s=0.1, sample_rate_Hz=1000.0, f0_kN=25.0, frequency_Hz=20.0)
    assert h.metadata["model"] == "eq2_sinusoid" and h.metadata["source"].startswith("paper Eq. 2 (Sec. 3.1)")
    assert float(h.metadata["F0_kN"]) == 25.0 and float(h.metadata["frequency_Hz"]) == 20.0
    assert h.force_kN.min() == pytest.approx(-50.0)


@pytest.mark.parametrize("name", ["duration_s", "sample_rate_Hz", "f0_kN", "frequency_Hz"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_eq2_refuses_a_parameter_that_is_not_a_positive_number_and_names_it(name, value):
    kwargs = {"duration_s": 0.1, "sample_rate_Hz": 1000.0, "f0_kN": 60.0, "frequency_Hz": 10.0, name: value}
    with pytest.raises(ValueError, match=rf"^{name} must be a positive number, got"):
        eq2_history(**kwargs)


# ----------------------------------------------------------------- peak picking on a PSD of known shape

def _peaks_of(monkeypatch, psd, df=0.5, **kwargs):
    """spectral_peaks on a PSD given bin by bin (Welch's grid: 0, df, 2 df, ...)."""
    from loads import spectrum
    f = np.arange(len(psd)) * df
    asked = []
    monkeypatch.setattr(spectrum, "welch_psd", lambda h, res: asked.append(res) or (f, np.asarray(psd, float)))
    peaks = spectrum.spectral_peaks(None, **kwargs)
    return [p["frequency_Hz"] for p in peaks], asked


def test_a_peak_a_factor_2_above_its_surroundings_is_reported_and_one_below_is_not(monkeypatch):
    base = 1e-4                                              # PSD well below 1 kN^2/Hz
    psd = np.full(60, base)
    psd[20] = base * 10 ** 0.35                              # prominence 0.35 decade > 0.3
    psd[40] = base * 10 ** 0.25                              # 0.25 decade < 0.3
    freqs, asked = _peaks_of(monkeypatch, psd, df=0.5, resolution_Hz=0.25)
    assert freqs == [10.0] and asked == [0.25]


def test_peaks_from_twice_the_resolution_up_are_kept_and_a_negligible_one_is_not(monkeypatch):
    psd = np.full(40, 1.0)
    psd[1] = psd[2] = 0.0
    psd[1], psd[3] = 100.0, 50.0                             # bin 1 (below 2 df) and bin 3
    psd[6] = 1e3
    psd[9] = 1e-10                                            # a dip, then a prominent but negligible bump:
    psd[10:13] = [1e-12, 1e-8, 1e-12]                        # 1e-11 of the highest, under min_relative_psd
    freqs, _ = _peaks_of(monkeypatch, psd, df=0.5)
    assert freqs == [3.0, 1.5]                               # 6 * 0.5 and 3 * 0.5; the bin at 0.5 Hz is below 2 df
    psd2 = np.full(40, 1.0)
    psd2[2] = 100.0                                          # exactly at 2 df: kept
    assert _peaks_of(monkeypatch, psd2, df=0.5)[0] == [1.0]


def test_at_most_n_peaks_highest_first(monkeypatch):
    psd = np.full(100, 1.0)
    heights = [10, 80, 20, 70, 30, 60, 40, 50]
    for i, height in enumerate(heights):
        psd[10 + 10 * i] = height
    freqs, _ = _peaks_of(monkeypatch, psd, df=1.0)
    assert freqs == [20.0, 40.0, 60.0, 80.0, 70.0, 50.0]   # the 6 highest (the default), highest first
    assert _peaks_of(monkeypatch, psd, df=1.0, n_peaks=2)[0] == [20.0, 40.0]


# ----------------------------------------------------------------- check's text report

def test_checks_text_report_says_what_its_json_says(tmp_path, capsys):
    path = tmp_path / "one_column.txt"
    t = np.arange(4001) / 1000.0
    h = LoadHistory(t, -50 + 10 * np.sin(2 * np.pi * 12.0 * t) + 3 * np.sin(2 * np.pi * 40.0 * t), {})
    path.write_text("force_kN\n" + "\n".join(repr(v) for v in h.force_kN) + "\n")
    assert cli.main(["check", str(path), "--sample-rate", "1000", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["file"] == str(path)
    assert cli.main(["check", str(path), "--sample-rate", "1000"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"{path}: OK"
    said = {}
    for line in lines[1:]:
        label, _, value = line.strip().partition(": ")
        said.setdefault(label, []).append(value)
    assert set(said) == {"data_kind", "source", "samples", "duration", "sample rate", "peak force", "max force",
                         "mean force", "spectral peaks"}
    assert said["data_kind"] == [summary["data_kind"]] and said["source"] == [summary["source"]]
    assert said["samples"] == [str(summary["samples"])]
    assert float(said["duration"][0].removesuffix(" s")) == pytest.approx(summary["duration_s"])
    assert float(said["sample rate"][0].removesuffix(" Hz")) == pytest.approx(summary["sample_rate_Hz"])
    force, _, at = said["peak force"][0].partition(" kN at t = ")
    assert float(force) == pytest.approx(summary["peak_force_kN"], abs=1e-4)
    assert float(at.split(" s ")[0]) == pytest.approx(summary["peak_time_s"], abs=1e-4)
    assert at.endswith("(most negative = largest downward load)")
    assert float(said["max force"][0].removesuffix(" kN")) == pytest.approx(summary["max_force_kN"], abs=1e-4)
    assert float(said["mean force"][0].removesuffix(" kN")) == pytest.approx(summary["mean_force_kN"], abs=1e-4)
    shown = said["spectral peaks"][0].split(", ")
    assert len(shown) == len(summary["spectral_peaks"]) >= 2
    for text, peak in zip(shown, summary["spectral_peaks"]):
        assert float(text.split(" Hz")[0]) == pytest.approx(peak["frequency_Hz"], abs=0.005)
    h.metadata.update({"data_kind": "synthesized", "source": "a model"})
    from loads.fileformat import write_load_history
    write_load_history(tmp_path / "s.txt", h)
    assert cli.main(["check", str(tmp_path / "s.txt")]) == 0
    assert "  " + " " * 12 + "note: SYNTHESIZED data" in capsys.readouterr().out


# ----------------------------------------------------------------- synth and plot commands

def test_synth_passes_every_option_to_the_synthesizer(tmp_path, capsys):
    from loads.synth import synthesize_sleeper_load
    out = tmp_path / "s.txt"
    assert cli.main(["synth", "--speed", "100", "--out", str(out), "--seed", "5", "--duration", "0.3",
                     "--sample-rate", "800", "--train", "freight", "--delta", "0.2", "--scaling", "physical",
                     "--no-sleeper-passing"]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out}: 241 samples, peak ")
    got = read_load_history(out)
    want = synthesize_sleeper_load(100.0, duration_s=0.3, sample_rate_Hz=800.0, train="freight", seed=5,
                                   include_sleeper_passing=False, delta=0.2, scaling="physical")
    np.testing.assert_array_equal(got.force_kN, want.force_kN)
    assert got.metadata["generated_by"].startswith("/usr/bin/python3 -m loads synth --speed 100")
    out2 = tmp_path / "s2.txt"
    out3 = tmp_path / "s3.txt"
    assert cli.main(["synth", "--speed", "100", "--out", str(out3), "--duration", "0.3", "--sample-rate", "800",
                     "--delta", "0.3"]) == 0
    want3 = synthesize_sleeper_load(100.0, duration_s=0.3, sample_rate_Hz=800.0, delta=0.3)
    np.testing.assert_array_equal(read_load_history(out3).force_kN, want3.force_kN)
    assert cli.main(["synth", "--speed", "100", "--out", str(out2), "--duration", "0.3", "--sample-rate", "800",
                     "--no-irregularity"]) == 0
    want2 = synthesize_sleeper_load(100.0, duration_s=0.3, sample_rate_Hz=800.0, include_irregularity=False)
    np.testing.assert_array_equal(read_load_history(out2).force_kN, want2.force_kN)


def test_a_speed_of_zero_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["synth", "--speed", "0", "--out", str(tmp_path / "s.txt")])
    assert info.value.code == 2 and "positive" in capsys.readouterr().err


def test_the_plot_shows_the_record_and_its_spectrum_labelled(tmp_path, monkeypatch, capsys):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure
    from loads.fileformat import write_load_history
    h = eq2_history(duration_s=0.5, sample_rate_Hz=1000.0)
    path = tmp_path / "eq2.txt"
    write_load_history(path, h)
    saved = []
    real_savefig = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda fig, fname, **kw: saved.append((fig, kw)) or real_savefig(fig, fname, **kw))
    out = tmp_path / "eq2.svg"
    assert cli.main(["plot", str(path), "--out", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}\n"
    [(fig, kw)] = saved
    assert kw["format"] == "svg" and out.read_text().lstrip().startswith("<?xml")
    ax_t, ax_f = fig.axes
    [line_t] = ax_t.get_lines()
    np.testing.assert_array_equal(line_t.get_xdata(), h.time_s)
    np.testing.assert_array_equal(line_t.get_ydata(), h.force_kN)
    assert ax_t.get_xlabel() == "time (s)" and ax_t.get_ylabel() == "force on sleeper (kN, up +)"
    assert ax_t.get_title() == "eq2.txt [SYNTHESIZED]"
    f, p = welch_psd(h)
    [line_f] = ax_f.get_lines()
    np.testing.assert_array_equal(line_f.get_xdata(), f[1:])
    np.testing.assert_array_equal(line_f.get_ydata(), p[1:])
    assert ax_f.get_yscale() == "log" and ax_f.get_xlabel() == "frequency (Hz)" and ax_f.get_ylabel() == "PSD (kN$^2$/Hz)"
    assert ax_f.get_xlim() == (0.0, min(f[-1], 200.0))
    assert plt.get_fignums() == []                                   # the command leaves no figure open


def test_the_plot_of_a_record_that_does_not_say_its_kind_is_titled_unknown_and_its_axis_stops_at_200_hz(
        tmp_path, monkeypatch):
    from matplotlib.figure import Figure
    path = tmp_path / "m.txt"
    t = np.arange(3001) / 3000.0
    path.write_text("time_s force_kN\n" + "\n".join(f"{a!r} {-50 + np.sin(30 * a)!r}" for a in t) + "\n")
    saved = []
    monkeypatch.setattr(Figure, "savefig", lambda fig, fname, **kw: saved.append(fig))
    assert cli.main(["plot", str(path), "--out", str(tmp_path / "m.png")]) == 0
    ax_t, ax_f = saved[0].axes
    assert ax_t.get_title() == "m.txt [UNKNOWN]" and ax_f.get_xlim() == (0.0, 200.0)


def test_a_plot_to_an_image_type_matplotlib_cannot_write_is_refused_naming_it(tmp_path, capsys):
    from loads.fileformat import write_load_history
    path = tmp_path / "eq2.txt"
    write_load_history(path, eq2_history(duration_s=0.1, sample_rate_Hz=1000.0))
    for name in ("plot.XPS", "plot.docx"):
        assert cli.main(["plot", str(path), "--out", str(tmp_path / name)]) == 2
        ext = name.rsplit(".", 1)[1].lower()
        assert f"unsupported image type {ext!r}" in capsys.readouterr().err
        assert not (tmp_path / name).exists()
        import matplotlib.pyplot as plt
        assert plt.get_fignums() == []                               # the refused command leaves no figure open


@pytest.mark.parametrize("argv", [[], ["synth", "--speed", "80", "--out", "x.txt", "--train", "tram"],
                                  ["synth", "--speed", "80", "--out", "x.txt", "--scaling", "loud"],
                                  ["synth", "--out", "x.txt"], ["eq2"], ["data", "--seed", "one"]])
def test_the_command_line_refuses_a_missing_command_choice_or_required_option(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2 and "usage: python3 -m loads" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("train, scaling", [("freight", "eisenmann"), ("passenger", "physical")])
def test_each_listed_train_and_scaling_is_accepted(train, scaling, tmp_path):
    out = tmp_path / "s.txt"
    assert cli.main(["synth", "--speed", "80", "--out", str(out), "--duration", "0.05", "--sample-rate", "1000",
                     "--train", train, "--scaling", scaling]) == 0
    assert read_load_history(out).metadata["irregularity_force_scaling"] == scaling


def test_eq2_computes_in_double_precision_whatever_the_times_type():
    from loads.eq2 import eq2_force_kN
    t32 = np.linspace(0, 0.1, 7, dtype=np.float32)
    f = eq2_force_kN(t32)
    assert f.dtype == np.float64
    np.testing.assert_array_equal(f, eq2_force_kN(t32.astype(np.float64)))


@pytest.mark.parametrize("stated", ["1000", "1000 Hz", "1000Hz", "1000 hz", "1e3"])
def test_a_header_sample_rate_may_carry_its_unit(tmp_path, stated):
    path = tmp_path / "m.txt"
    path.write_text(f"# force_unit: kN\n# sample_rate_Hz: {stated}\n-1\n-2\n-1.5\n")
    h = read_load_history(path)
    np.testing.assert_allclose(h.time_s, [0.0, 0.001, 0.002])


@pytest.mark.parametrize("stated", ["1000 kHz", "0 Hz", "-5", "fast"])
def test_a_header_sample_rate_that_is_not_a_positive_number_in_hz_is_refused_at_its_line(tmp_path, stated):
    path = tmp_path / "m.txt"
    path.write_text(f"# force_unit: kN\n# sample_rate_Hz: {stated}\n-1\n-2\n-1.5\n")
    with pytest.raises(LoadFileError, match=rf"m.txt:2: sample_rate_Hz '{stated}' is not a positive number"):
        read_load_history(path)


# ----------------------------------------------------------------- the file layout and the reader's column names

def _meta(**extra):
    return {"data_kind": "measured", "source": "a logger", **extra}


@pytest.mark.parametrize("metadata, message", [
    ({"source": "a logger"}, r"^metadata\['data_kind'\] must be one of \('measured', 'synthesized'\), got ''$"),
    ({"data_kind": "guessed", "source": "a logger"}, r"^metadata\['data_kind'\] must be one of .*, got 'guessed'$"),
    ({"data_kind": "measured"}, r"^metadata\['source'\] must say where the data come from$"),
    ({"data_kind": "measured", "source": ""}, r"^metadata\['source'\] must say where the data come from$"),
    (_meta(**{"bad key": "x"}), r"^metadata key 'bad key' is not a word of letters, digits and '_'$"),
    (_meta(time_unit="ms"), r"^metadata key 'time_unit' is written by the format itself$"),
    (_meta(note="two\nlines"), r"^metadata value of 'note' spans several lines$"),
    (_meta(note="two\rlines"), r"^metadata value of 'note' spans several lines$"),
])
def test_the_writer_refuses_metadata_that_would_not_read_back_saying_why(tmp_path, metadata, message):
    from loads.fileformat import write_load_history
    with pytest.raises(ValueError, match=message):
        write_load_history(tmp_path / "x.txt", LoadHistory([0.0, 0.001], [-1.0, -2.0], metadata))
    assert not (tmp_path / "x.txt").exists()


@pytest.mark.parametrize("kind, banner", [("measured", "# *** MEASURED DATA ***"),
                                          ("synthesized", "# *** SYNTHESIZED DATA - generated by a model, not measured ***")])
def test_the_writer_writes_the_layout_its_module_documents(tmp_path, kind, banner):
    from loads import fileformat
    from loads.fileformat import write_load_history
    h = LoadHistory(np.arange(3) / 5000.0, [-0.0123, -0.0125, -0.5],
                    {"data_kind": kind, "source": "loads.synth ...", "seed": np.int64(3), "v": np.float64(0.1)})
    write_load_history(tmp_path / "x.txt", h)
    lines = (tmp_path / "x.txt").read_bytes().decode("utf-8").split("\n")
    documented = [line.strip() for line in fileformat.__doc__.split("format version 1)::")[1].split("``# key")[0]
                  .strip().splitlines()]
    assert lines[0] == banner
    assert lines[1:9] == documented[1:9] if kind == "synthesized" else lines[1:9] == \
        [documented[1], "# data_kind: measured", *documented[3:9]]
    assert lines[9:11] == ["# seed: 3", "# v: 0.1"] and lines[11] == "time_s force_kN"
    assert lines[12:] == ["0.0 -0.0123", "0.0002 -0.0125", "0.0004 -0.5", ""]
    assert read_load_history(tmp_path / "x.txt").metadata == {"data_kind": kind, "source": "loads.synth ...",
                                                               "seed": "3", "v": "0.1"}


@pytest.mark.parametrize("names", ['"time_s","force_kN"', "'time_s';'force_kN'", "t,F", "T,f", "time,fz", "t,P",
                                   "t,q", "Time,Load", "t,axle LOAD", "timestamp,force"])
def test_the_reader_knows_time_and_force_columns_by_their_usual_names(tmp_path, names):
    path = tmp_path / "m.txt"
    sep = ";" if ";" in names else ","
    path.write_text(f"# time_unit: s\n# force_unit: kN\n{names}\n0{sep}-1\n0.001{sep}-2\n0.002{sep}-1.5\n")
    h = read_load_history(path)
    np.testing.assert_allclose(h.force_kN, [-1.0, -2.0, -1.5])
    np.testing.assert_allclose(h.time_s, [0.0, 0.001, 0.002])


def test_three_columns_without_names_are_refused_at_the_first_data_line(tmp_path):
    path = tmp_path / "m.txt"
    path.write_text("# a comment\n0 -1 3\n0.001 -2 3\n")
    with pytest.raises(LoadFileError) as info:
        read_load_history(path)
    assert str(info.value) == (f"{path}:2: 3 columns without a column-name line; expected 1 (force) or 2 "
                               "(time, force)")


def test_a_sample_rate_below_1_hz_is_a_positive_number_too(tmp_path):
    path = tmp_path / "m.txt"
    path.write_text("# force_unit: kN\n# sample_rate_Hz: 0.5 Hz\n-1\n-2\n-1.5\n")
    np.testing.assert_allclose(read_load_history(path).time_s, [0.0, 2.0, 4.0])


@pytest.mark.parametrize("text, line, reason", [
    ("time_s,force_kN,temp_C\n0,-1\n0.001,-2\n", 1, "3 column names but the data have 2 columns"),
    ("time_s,force_kN,force_N\n0,-1,-1000\n0.001,-2,-2000\n", 1,
     "cannot tell the time and force columns from ['time_s', 'force_kN', 'force_N']; expected names like time_s "
     "and force_kN"),
    ("time_s,time_ms,force_kN\n0,0,-1\n0.001,1,-2\n", 1,
     "cannot tell the time and force columns from ['time_s', 'time_ms', 'force_kN']; expected names like time_s "
     "and force_kN"),
    ("force_kN,temp_C\n-1,20\n-2,20\n", 1,
     "cannot tell the time and force columns from ['force_kN', 'temp_C']; expected names like time_s and force_kN"),
    ("# force_unit: lbf\n# sample_rate_Hz: 1000\n-1\n-2\n", 1, "unknown force unit 'lbf' (header); known: kN, N"),
    ("time_min,force_kN\n0,-1\n1,-2\n", 1, "unknown time unit 'min' (column name); known: s, ms"),
    ("# force_unit: N\ntime_s,force_kN\n0,-1\n0.001,-2\n", 1,
     "force unit 'N' (header) contradicts 'kN' (column name)"),
    ("# time_unit: ms\ntime_s force_kN\n0 -1\n0.001 -2\n", 1, "time unit 'ms' (header) contradicts 's' (column name)"),
])
def test_the_reader_refuses_columns_and_units_it_cannot_tell_at_their_line_saying_why(tmp_path, text, line, reason):
    path = tmp_path / "m.txt"
    path.write_text(text)
    with pytest.raises(LoadFileError) as info:
        read_load_history(path)
    assert str(info.value) == f"{path}:{line}: {reason}" and info.value.line == line
    assert info.value.reason == reason and info.value.path == str(path)


def test_main_reads_its_arguments_from_the_command_line_when_given_none(tmp_path, monkeypatch, capsys):
    out = tmp_path / "eq2.txt"
    monkeypatch.setattr(sys, "argv", ["python3 -m loads", "eq2", "--out", str(out), "--duration", "0.1"])
    assert cli.main() == 0
    assert read_load_history(out).metadata["generated_by"] == f"/usr/bin/python3 -m loads eq2 --out {out} --duration 0.1"


# every refusal of the reader, with the whole of its message: the file, the line to blame and the reason
REFUSALS = [
    # (content, read_load_history keywords, line or None, reason)
    ("# force_unit: kN\n# force_unit: N\n0 -1\n", {}, 2, "header key 'force_unit' repeated (first on line 1)"),
    ("time_s force_kN\n0 -1\n0.001 abc\n", {}, 3, "non-numeric value 'abc'"),
    ("time_s,force_kN\n0,-1\n0.001,-inf\n", {}, 3, "value '-inf' is not finite (NaN/inf)"),
    ("time_s force_kN\n0 -1\n0.001 -2 7\n", {}, 3, "3 values, but line 2 has 2"),
    ("\n\n", {}, 2, "no data rows (empty file)"),
    ("", {}, 1, "no data rows (empty file)"),
    ("\n0 -1\n0.001 -2\n", {}, 2, "cannot tell the force unit: name the column force_kN or force_N, or add a "
                                 "'# force_unit: kN' (or N) header line"),
    ("time force\n0 -1\n0.001 -2\n", {}, 1, "cannot tell the force unit: name the column force_kN or force_N, or "
                                           "add a '# force_unit: kN' (or N) header line"),
    ("# force_sign: up\ntime_s force_kN\n0 -1\n0.001 -2\n", {}, 1,
     "force_sign 'up' unknown; use one of upward_positive, downward_positive"),
    ("force_kN\n-1\n-2\n", {"sample_rate_Hz": 0.0}, None, "sample_rate_Hz argument 0.0 is not a positive number"),
    ("force_kN\n-1\n-2\n", {"sample_rate_Hz": float("nan")}, None,
     "sample_rate_Hz argument nan is not a positive number"),
    ("# sample_rate_Hz: 1000\nforce_kN\n-1\n-2\n", {"sample_rate_Hz": 500.0}, 1,
     "header sample_rate_Hz 1000 disagrees with the argument 500"),
    ("force_kN\n-1\n-2\n", {}, 2, "a single force column needs a sample rate: add '# sample_rate_Hz: 5000' or pass "
                                  "sample_rate_Hz"),
    ("# force_unit: kN\n0 -1\n0.001 -2\n", {}, 2, "cannot tell the time unit: name the column time_s, or add a "
                                                 "'# time_unit: s' header line"),
    ("t force_kN\n0 -1\n0.001 -2\n", {}, 1, "cannot tell the time unit: name the column time_s, or add a "
                                           "'# time_unit: s' header line"),
    ("time_s force_kN\n\n0 -1\n0.002 -2\n# note\n0.001 -3\n", {}, 6, "time 0.001 does not increase after 0.002 "
                                                                    "(line 4)"),
    ("# sample_rate_Hz: 1000\ntime_s force_kN\n0 -1\n0.002 -2\n", {}, 1,
     "sample rate 1000 Hz disagrees with the time column (500 Hz from its median step)"),
    ("time_s force_kN\n0 -1\n0.002 -2\n", {"sample_rate_Hz": 1000.0}, None,
     "sample rate 1000 Hz disagrees with the time column (500 Hz from its median step)"),
    ("time_s force_kN\n\n0 -1\n", {}, 3, "only one data row; a load history needs at least 2 samples"),
    ("# sample_rate_Hz: 1000\ntime_s force_kN\n0 -1\n", {}, 3,
     "only one data row; a load history needs at least 2 samples"),
    ("time_s force_kN\n0 -1\n0.001 -1e400\n", {}, 3, "force -inf is not a finite number"),
    ("time_s force_kN\n0 -1\n1e400 -1\n", {}, 3, "time inf is not a finite number"),
]


@pytest.mark.parametrize("content, kwargs, line, reason", REFUSALS)
def test_each_refusal_of_the_reader_names_the_file_the_line_and_the_reason(tmp_path, content, kwargs, line, reason):
    path = tmp_path / "m.txt"
    path.write_text(content)
    with pytest.raises(LoadFileError) as info:
        read_load_history(path, **kwargs)
    assert (info.value.path, info.value.line, info.value.reason) == (str(path), line, reason)


def test_a_downward_positive_file_in_newtons_reads_upward_positive_in_kilonewtons(tmp_path):
    path = tmp_path / "m.txt"
    path.write_text("# force_sign: downward_positive\n# time_unit: ms\ntime force_N\n0 1000\n2 2500\n4 500\n")
    h = read_load_history(path)
    np.testing.assert_array_equal(h.force_kN, [-1.0, -2.5, -0.5])
    np.testing.assert_allclose(h.time_s, [0.0, 0.002, 0.004])
    assert h.force_kN.dtype == np.float64 and h.metadata == {}


@pytest.mark.parametrize("header, argument", [("", 0.5), ("# sample_rate_Hz: 1000\n", 1000.0),
                                              ("# sample_rate_Hz: 1000\n", 1000.0 * (1 + 1e-12))])
def test_a_sample_rate_argument_is_taken_when_positive_and_agreeing_with_the_header(tmp_path, header, argument):
    path = tmp_path / "m.txt"
    path.write_text(header + "force_kN\n-1\n-2\n-1.5\n")
    np.testing.assert_allclose(read_load_history(path, sample_rate_Hz=argument).time_s,
                               np.arange(3) / argument)


def test_the_psd_is_taken_about_the_mean():
    t = np.arange(4000) / 1000.0
    still = LoadHistory(t, np.full(t.size, -80.0), {})
    _, p = welch_psd(still)
    assert np.max(np.abs(p)) < 1e-20                               # a constant load has no spectrum about its mean
    wave = LoadHistory(t, -80.0 + np.sin(2 * np.pi * 10.0 * t), {})
    f, p = welch_psd(wave)
    assert p[0] < 1e-6 * p.max() and f[np.argmax(p)] == pytest.approx(10.0)


def test_a_peak_at_exactly_the_relative_floor_is_kept(monkeypatch):
    psd = np.full(40, 1e-8)
    psd[10] = 1.0
    psd[20] = 1e-6                                                # exactly min_relative_psd of the highest
    assert _peaks_of(monkeypatch, psd, df=1.0)[0] == [10.0, 20.0]


def test_the_reader_refuses_what_is_not_a_text_file_naming_the_line(tmp_path):
    cases = [(tmp_path / "missing.txt", None, "no such file"), (tmp_path, None, "is a directory, not a load file")]
    latin = tmp_path / "latin.txt"
    latin.write_bytes(b"time_s force_kN\n0 -1\n# caf\xe9\n")
    nul = tmp_path / "nul.txt"
    nul.write_bytes(b"time_s force_kN\n0 -1\n\n0.1 -2\x00\n")
    cases += [(latin, 3, "not UTF-8 text"), (nul, 4, "binary data (NUL byte)")]
    for path, line, reason in cases:
        with pytest.raises(LoadFileError) as info:
            read_load_history(path)
        assert (info.value.path, info.value.line, info.value.reason) == (str(path), line, reason)


def test_a_byte_order_mark_and_one_trailing_separator_are_harmless_and_an_empty_value_is_not(tmp_path):
    path = tmp_path / "m.csv"
    path.write_bytes("\ufefftime_s,force_kN,\n0,-1,\n0.001,-2,\n".encode("utf-8"))
    np.testing.assert_array_equal(read_load_history(path).force_kN, [-1.0, -2.0])
    path.write_text("time_s;force_kN\n0;-1\n0.001;;-2\n")
    with pytest.raises(LoadFileError) as info:
        read_load_history(path)
    assert (info.value.path, info.value.line, info.value.reason) == (str(path), 3, "empty value between ';' separators")


def test_each_commands_defaults_are_the_ones_its_help_states():
    parse = cli.build_parser().parse_args
    synth = parse(["synth", "--speed", "80", "--out", "x.txt"])
    assert (synth.seed, synth.duration, synth.sample_rate, synth.train, synth.delta, synth.scaling) == \
        (cli.DATA_SEED, 5.0, 5000.0, "passenger", 0.1, "eisenmann")
    assert synth.no_irregularity is False and synth.no_sleeper_passing is False
    data = parse(["data"])
    assert (data.out_dir, data.seed, data.duration, data.sample_rate) == (cli.DATA_DIR, cli.DATA_SEED, 5.0, 5000.0)
    eq2 = parse(["eq2", "--out", "x.txt"])
    assert (eq2.f0_kN, eq2.frequency_Hz, eq2.duration, eq2.sample_rate) == (60.0, 10.0, 0.3, 5000.0)
    for command in (["check", "f.txt"], ["plot", "f.txt", "--out", "x.png"]):
        assert parse(command).sample_rate is None


@pytest.mark.parametrize("argv", [["synth", "--speed", "80"], ["plot", "f.txt"], ["check", "f.txt", "--sample-rate", "-5"],
                                  ["plot", "f.txt", "--out", "x.png", "--sample-rate", "0"],
                                  ["eq2", "--out", "x.txt", "--f0-kN", "0"], ["eq2", "--out", "x.txt", "--frequency-Hz", "-1"]])
def test_a_missing_output_or_a_rate_or_load_that_is_not_positive_is_a_usage_error(argv, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2 and "usage: python3 -m loads" in capsys.readouterr().err
