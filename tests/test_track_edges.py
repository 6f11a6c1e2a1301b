"""The track analyses' edges (analysis/track.py): the input checks and their thresholds on both sides, the
spectra's scaling, detrending and band edges, the peak's refinement on a curve whose peak is known, the
settlement's time edges, and the two commands (fit-velocity, spectrum) run in-process. Every expected value
comes from how the input was made."""
import json

import numpy as np
import pandas as pd
import pytest

from analysis import cli
from analysis import track as tr
from analysis.io import AnalysisInputError
from conftest import only_figure
from test_track_analysis import _column

G0 = tr.G0_M_S2


# --------------------------------------------------------------------------- the series' checks
def test_a_series_needs_its_fewest_samples_exactly():
    t = np.arange(tr.MIN_POINTS) * 0.01
    freqs, _ = tr.acceleration_spectrum(t, np.sin(t), detrend=False, window="boxcar", pad_factor=1)
    assert freqs.size == tr.MIN_POINTS // 2 + 1
    with pytest.raises(AnalysisInputError) as error:
        tr.acceleration_spectrum(t[:-1], np.sin(t[:-1]))
    assert str(error.value) == f"too few samples ({tr.MIN_POINTS - 1}); need at least {tr.MIN_POINTS}"


@pytest.mark.parametrize("i, change", [(3, 0.0), (5, -0.002)])
def test_a_time_that_does_not_increase_is_named_at_its_sample(i, change):
    t = np.arange(10) * 0.01
    t[i + 1] = t[i] + change
    with pytest.raises(AnalysisInputError) as error:
        tr.fit_velocity(t, np.sin(t), frequency_guess=10.0)
    assert str(error.value) == f"time is not strictly increasing (sample {i + 1}: {t[i + 1]:.9g} s after {t[i]:.9g} s)"


def test_the_sampling_counts_as_uniform_up_to_its_tolerance():
    dt = np.full(20, 1e-4)
    for factor, uniform in ((0.999, True), (1.001, False)):
        steps = dt.copy()
        steps[7] *= 1 + factor * tr.UNIFORM_RTOL
        step, is_uniform = tr.sample_step(np.concatenate([[0.0], np.cumsum(steps)]))
        assert step == pytest.approx(1e-4, rel=1e-12) and is_uniform is uniform
        steps[7] = 1e-4 * (1 - factor * tr.UNIFORM_RTOL)
        assert tr.sample_step(np.concatenate([[0.0], np.cumsum(steps)]))[1] is uniform


def test_the_sample_step_is_the_median_step():
    step, uniform = tr.sample_step([0.0, 1.0, 2.0, 3.5, 4.5, 5.5])
    assert step == 1.0 and uniform is False
    assert isinstance(step, float)


# --------------------------------------------------------------------------- the frequency guess and the fit
def test_the_dominant_frequency_ignores_the_mean_and_refines_between_bins():
    t = np.arange(300) / 1000.0
    assert tr.dominant_frequency(t, 50.0 + np.sin(2 * np.pi * 12.3 * t)) == pytest.approx(12.3, rel=0.005)
    # resampled onto the median step where the sampling is not even
    jittered = t + np.random.default_rng(1).uniform(-2e-4, 2e-4, t.size) * (np.arange(t.size) % 3 == 1)
    assert not tr.sample_step(jittered)[1]
    assert tr.dominant_frequency(jittered, np.sin(2 * np.pi * 12.3 * jittered)) == pytest.approx(12.3, rel=0.005)


def test_the_dominant_frequency_pads_the_record_for_a_fine_grid():
    # 0.3 s of a 14 Hz tone: the unpadded bins lie 3.33 Hz apart; padding 16x puts a bin within 0.21 Hz
    t = np.arange(300) / 1000.0
    x = np.sin(2 * np.pi * 14.0 * t)
    assert tr.dominant_frequency(t, x) == pytest.approx(14.0, abs=0.1)
    coarse = tr.dominant_frequency(t, x, pad_factor=1)
    assert abs(coarse - 14.0) > abs(tr.dominant_frequency(t, x) - 14.0)


@pytest.mark.parametrize("guess", [0.0, -10.0, float("nan"), float("inf")])
def test_a_frequency_guess_that_is_not_a_positive_number_is_refused(guess):
    t = np.arange(100) / 1000.0
    with pytest.raises(AnalysisInputError) as error:
        tr.fit_velocity(t, tr.sinusoid_model(t, 0.3, 10.0), frequency_guess=guess)
    assert str(error.value) == f"frequency guess must be a positive number of Hz (got {float(guess)!r})"


def test_the_fit_reports_its_guess_its_model_and_the_datas_peak():
    t = np.arange(301) / 1000.0
    v = tr.sinusoid_model(t, 0.44, 9.55)
    fit = tr.fit_velocity(t, v, frequency_guess=9.0)
    assert fit["frequency_guess_hz"] == 9.0 and fit["n_points"] == 301 and fit["model"] == tr.VELOCITY_MODEL
    assert fit["amplitude_m_s"] == pytest.approx(0.44, rel=1e-6) and fit["frequency_hz"] == pytest.approx(9.55, rel=1e-6)
    assert fit["peak_velocity_m_s"] == pytest.approx(np.max(np.abs(v))) and fit["fitted_peak_m_s"] == pytest.approx(0.88)
    assert fit["r2"] == pytest.approx(1.0) and fit["rmse_m_s"] == pytest.approx(0.0, abs=1e-9)
    shifted = tr.fit_velocity(t, tr.sinusoid_model(t, 0.44, 9.55, 0.02), frequency_guess=9.55, with_phase=True)
    assert shifted["model"] == tr.VELOCITY_MODEL_SHIFTED
    assert shifted["time_shift_s"] == pytest.approx(0.02, abs=1e-6) and shifted["amplitude_m_s"] == pytest.approx(0.44)


def test_the_fit_finds_the_frequency_from_a_guess_a_tenth_off():
    t = np.arange(301) / 1000.0
    v = tr.sinusoid_model(t, 0.3, 10.0)
    for guess in (9.0, 11.0):
        assert tr.fit_velocity(t, v, frequency_guess=guess)["frequency_hz"] == pytest.approx(10.0, rel=1e-6)


def _first_start(monkeypatch, t, v):
    """The start (A, f) of the fit's first try."""
    real, calls = tr.optimize.curve_fit, []

    def record(*args, **kwargs):
        calls.append(kwargs["p0"])
        return real(*args, **kwargs)

    monkeypatch.setattr(tr.optimize, "curve_fit", record)
    tr.fit_velocity(t, v, frequency_guess=10.0)
    monkeypatch.setattr(tr.optimize, "curve_fit", real)
    return calls[0]


def test_the_fit_starts_from_half_the_range_when_the_records_middle_is_zero(monkeypatch):
    # a record swinging evenly about zero: its mid-range says nothing of A, its range does
    t = np.arange(301) / 1000.0
    v = 0.2 * np.cos(2 * np.pi * 10.0 * t)
    assert 0.5 * (v.max() + v.min()) == 0.0
    assert _first_start(monkeypatch, t, v)[0] == pytest.approx(0.2)
    # a mid-range over 1e-12 of the range (the range taken as at least 1) is a mid-range: A starts from it
    for mid, start in ((1.5e-12, -1.5e-12), (0.5e-12, 0.2)):
        assert _first_start(monkeypatch, t, v + mid)[0] == pytest.approx(start, rel=1e-3)
    wide = 10.0 * v                                          # a range of 4: the floor is 4e-12
    for mid, start in ((6e-12, -6e-12), (3e-12, 2.0)):
        assert _first_start(monkeypatch, t, wide + mid)[0] == pytest.approx(start, rel=1e-3)


def test_a_fit_that_never_converges_is_named(monkeypatch):
    def fail(*args, **kwargs):
        raise RuntimeError("Optimal parameters not found")

    monkeypatch.setattr(tr.optimize, "curve_fit", fail)
    t = np.arange(100) / 1000.0
    with pytest.raises(AnalysisInputError) as error:
        tr.fit_velocity(t, tr.sinusoid_model(t, 0.3, 10.0), frequency_guess=10.0)
    assert str(error.value) == "velocity fit did not converge"


def _first_start_fails(monkeypatch, error):
    """curve_fit made to raise ``error`` on the fit's first start only; returns the list of starts (p0) tried."""
    real, calls = tr.optimize.curve_fit, []

    def first_fails(*args, **kwargs):
        calls.append(kwargs["p0"])
        if len(calls) == 1:
            raise error
        return real(*args, **kwargs)

    monkeypatch.setattr(tr.optimize, "curve_fit", first_fails)
    return calls


def test_the_fit_keeps_the_best_of_the_starts_that_converged(monkeypatch):
    # the first start fails, the others converge: the fit is theirs
    calls = _first_start_fails(monkeypatch, ValueError("x0 is infeasible"))
    t = np.arange(301) / 1000.0
    fit = tr.fit_velocity(t, tr.sinusoid_model(t, 0.3, 10.0), frequency_guess=10.0)
    assert fit["frequency_hz"] == pytest.approx(10.0, rel=1e-6) and len(calls) == 3
    assert [p[1] for p in calls] == pytest.approx([10.0, 9.0, 11.0])
    assert calls[0][0] == pytest.approx(0.3)   # A from the mid-range: the shape runs from 0 to -2A


def test_the_fit_with_a_phase_starts_from_eight_shifts_across_a_period(monkeypatch):
    real, calls = tr.optimize.curve_fit, []

    def record(*args, **kwargs):
        calls.append((kwargs["p0"], kwargs["bounds"]))
        return real(*args, **kwargs)

    monkeypatch.setattr(tr.optimize, "curve_fit", record)
    t = np.arange(301) / 1000.0
    tr.fit_velocity(t, tr.sinusoid_model(t, 0.3, 10.0, 0.01), frequency_guess=10.0, with_phase=True)
    assert len(calls) == 24
    shifts = [p[2] for p, _ in calls[:8]]
    assert shifts == pytest.approx(np.arange(-0.05, 0.05, 0.0125))
    lower, upper = calls[0][1]
    assert lower == pytest.approx([-np.inf, 0.0, -0.075]) and upper == pytest.approx([np.inf, np.inf, 0.075])
    assert calls[8][1][1][2] == pytest.approx(0.75 / 9.0) and [p[1] for p, _ in calls[::8]] == pytest.approx([10, 9, 11])
    assert all(len(p) == 3 for p, _ in calls)


def test_the_fit_without_a_phase_bounds_the_frequency_only(monkeypatch):
    real, calls = tr.optimize.curve_fit, []

    def record(*args, **kwargs):
        calls.append((kwargs["p0"], kwargs["bounds"], kwargs["maxfev"]))
        return real(*args, **kwargs)

    monkeypatch.setattr(tr.optimize, "curve_fit", record)
    t = np.arange(301) / 1000.0
    tr.fit_velocity(t, tr.sinusoid_model(t, 0.3, 10.0), frequency_guess=10.0)
    assert [len(p) for p, _, _ in calls] == [2, 2, 2]
    assert calls[0][1] == ([-np.inf, 0.0], [np.inf, np.inf]) and calls[0][2] == 20000


def test_the_peak_velocity_refuses_an_empty_or_infinite_record():
    with pytest.raises(AnalysisInputError) as error:
        tr.peak_velocity([])
    assert str(error.value) == "velocity: empty (no samples)"
    with pytest.raises(AnalysisInputError) as error:
        tr.peak_velocity([1.0, np.inf])
    assert str(error.value) == "velocity contains NaN or infinite values"
    assert tr.peak_velocity([-2.0, 1.0]) == 2.0


# --------------------------------------------------------------------------- ratios
def test_the_ratios_take_a_mapping_pairs_or_plain_values():
    assert tr.successive_reduction_ratios([("8 cm", 4.0), ("16 cm", 3.0)]) == {"8 cm->16 cm": pytest.approx(0.25)}
    assert tr.successive_reduction_ratios([2.0, 1.0, 0.5]) == {"0->1": 0.5, "1->2": 0.5}
    assert tr.attenuation_ratios(iter([1.0, 0.8])) == {"0->1": pytest.approx(0.2)}
    assert tr.attenuation_ratios({"a": 2.0, "b": 1.5}) == {"a->b": pytest.approx(0.25)}


def test_the_ratios_need_two_finite_values_and_name_their_quantity():
    with pytest.raises(AnalysisInputError) as error:
        tr.successive_reduction_ratios({"8": 1.0})
    assert str(error.value) == "reduction ratios: need at least two values, got 1"
    with pytest.raises(AnalysisInputError) as error:
        tr.attenuation_ratios([])
    assert str(error.value) == "attenuation ratios: need at least two values, got 0"
    with pytest.raises(AnalysisInputError) as error:
        tr.attenuation_ratios([1.0, np.nan])
    assert str(error.value) == "attenuation ratios: contains NaN or infinite values"
    with pytest.raises(AnalysisInputError) as error:
        tr.attenuation_ratios([1.0, 0.0])
    assert str(error.value) == "attenuation ratios: peaks must be positive (use max |v|)"


def test_the_reduction_ratio_works_on_arrays_and_refuses_non_finite_values():
    out = tr.reduction_ratio([3.0, 1.0], [4.0, 2.0])
    assert isinstance(out, np.ndarray) and out.tolist() == [0.25, 0.5]
    assert type(tr.reduction_ratio(3.0, 4.0)) is float
    for value, ref in ((np.nan, 1.0), (1.0, np.inf)):
        with pytest.raises(AnalysisInputError) as error:
            tr.reduction_ratio(value, ref)
        assert str(error.value) == "reduction ratio: value or reference is NaN or infinite"
    with pytest.raises(AnalysisInputError, match="reference value is zero"):
        tr.reduction_ratio([1.0, 1.0], [2.0, 0.0])


# --------------------------------------------------------------------------- spectra
def test_a_constant_and_a_nyquist_tone_keep_their_amplitude_at_the_spectrums_ends():
    # 8 samples, no window, no padding: a mean of 3 reads 3 at 0 Hz, an alternating +-2 reads 2 at Nyquist
    t = np.arange(8) * 0.5
    freqs, amp = tr.acceleration_spectrum(t, 3.0 * G0 + 2.0 * G0 * (-1.0) ** np.arange(8), window="boxcar",
                                          detrend=False, pad_factor=1)
    assert freqs.tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert amp == pytest.approx([3.0, 0.0, 0.0, 0.0, 2.0], abs=1e-12)


def test_an_odd_length_spectrum_has_no_nyquist_bin_to_halve():
    # 9 samples of a tone on bin 4 (of 9): its amplitude is read whole
    n, k = 9, 4
    t = np.arange(n) * 0.1
    freqs, amp = tr.acceleration_spectrum(t, 2.0 * G0 * np.cos(2 * np.pi * k * np.arange(n) / n), window="boxcar",
                                          detrend=False, pad_factor=1)
    assert freqs.size == 5 and freqs[-1] == pytest.approx(k / (n * 0.1))
    assert amp[-1] == pytest.approx(2.0)


@pytest.mark.parametrize("detrend, dc", [(True, 0.0), ("linear", 0.0), ("constant", 0.0), (False, 5.0), (None, 5.0)])
def test_detrending_removes_the_line_the_mean_or_nothing(detrend, dc):
    # a mean of 5 m/s^2 and a slope of 40 m/s^3 over 0.5 s: "linear" removes both, "constant" the mean only
    n = 200
    t = np.arange(n) * 2.5e-3
    ramp = 40.0 * (t - t.mean())
    freqs, amp = tr.acceleration_spectrum(t, 5.0 * G0 + ramp * G0, window="boxcar", detrend=detrend, pad_factor=1)
    assert amp[0] == pytest.approx(dc, abs=1e-9)
    # the ramp's content at the first bin: a line has it unless "linear" took the line away
    line_left = np.abs(np.fft.rfft(ramp))[1] * 2.0 / n
    assert amp[1] == pytest.approx(0.0 if detrend in (True, "linear") else line_left, abs=1e-9)


def test_a_detrend_or_padding_or_window_it_does_not_know_is_refused_by_name():
    t = np.arange(64) * 1e-3
    a = np.sin(2 * np.pi * 100.0 * t)
    with pytest.raises(AnalysisInputError) as error:
        tr.acceleration_spectrum(t, a, detrend="quadratic")
    assert str(error.value) == "detrend must be True/'linear', 'constant' or False (got 'quadratic')"
    with pytest.raises(AnalysisInputError) as error:
        tr.acceleration_spectrum(t, a, pad_factor=0)
    assert str(error.value) == "pad_factor must be >= 1 (got 0)"
    with pytest.raises(AnalysisInputError) as error:
        tr.acceleration_spectrum(t, a, window="no-such-window")
    assert str(error.value).startswith("window 'no-such-window': ")
    freqs, _ = tr.acceleration_spectrum(t, a, pad_factor=1)        # the smallest padding is taken
    assert freqs.size == 33


def test_padding_refines_the_grid_to_the_padded_length():
    t = np.arange(100) * 1e-3
    freqs, _ = tr.acceleration_spectrum(t, np.sin(2 * np.pi * 50.0 * t), pad_factor=4)
    assert freqs[1] == pytest.approx(1.0 / (0.4 * 1.0), rel=1e-12) and freqs[-1] == pytest.approx(500.0)
    f3, _ = tr.acceleration_spectrum(t, np.sin(2 * np.pi * 50.0 * t), pad_factor=3.7)   # int(pad_factor) of it
    assert f3[1] == pytest.approx(1.0 / 0.3)


def test_the_spectrum_keeps_the_bins_up_to_its_highest_frequency_inclusive():
    t = np.arange(128) / 1024.0          # bins exactly 8 Hz apart
    freqs, amp = tr.acceleration_spectrum(t, np.sin(2 * np.pi * 50.0 * t), pad_factor=1, fmax_hz=64.0)
    assert freqs.tolist() == [8.0 * k for k in range(9)] and amp.size == freqs.size


def test_the_spectrum_from_a_velocity_is_2_pi_f_times_its_amplitude_in_g():
    t = np.arange(64) * 1e-3
    v = np.sin(2 * np.pi * 125.0 * t)
    f_v, a_v = tr.acceleration_spectrum_from_velocity(t, v, window="boxcar", pad_factor=1, detrend=False)
    f_a, a_a = tr.acceleration_spectrum(t, v, window="boxcar", pad_factor=1, detrend=False)
    assert f_v.tolist() == f_a.tolist()
    np.testing.assert_allclose(a_v, 2 * np.pi * f_a * a_a)
    k = int(np.argmin(np.abs(f_v - 125.0)))
    assert a_v[k] == pytest.approx(2 * np.pi * 125.0 / G0)      # 1 m/s at 125 Hz: 785 m/s^2, in g
    f_cut, _ = tr.acceleration_spectrum_from_velocity(t, v, fmax_hz=200.0)
    assert f_cut[-1] <= 200.0 and f_cut.size == int(200.0 / (1 / (4 * 0.064))) + 1


def test_an_uneven_record_is_refused_with_its_steps():
    t = np.arange(20) * 1e-3
    t[10:] += 5e-4
    with pytest.raises(AnalysisInputError) as error:
        tr.acceleration_spectrum_from_velocity(t, np.sin(t))
    assert str(error.value) == ("time is not evenly sampled (steps 0.001 to 0.0015 s, median 0.001 s); "
                                "resample onto a uniform grid first")


# --------------------------------------------------------------------------- peak and centroid
def _gaussian(f0=103.3, width=7.0, peak=4.0, df=2.0, n=200):
    f = np.arange(n) * df
    return f, peak * np.exp(-0.5 * ((f - f0) / width) ** 2)


def test_the_peak_of_a_gaussian_is_found_exactly_between_bins():
    f, a = _gaussian()
    peak = tr.spectral_peak(f, a)
    assert peak["peak_frequency_hz"] == pytest.approx(103.3, rel=1e-9)
    assert peak["peak_amplitude_g"] == pytest.approx(4.0, rel=1e-9)
    assert peak["peak_bin"] == 52 and isinstance(peak["peak_bin"], int)


def test_a_peak_on_the_spectrums_edge_or_next_to_a_zero_is_not_refined():
    f, a = _gaussian(f0=398.5, width=7.0)          # the highest bin is the last
    assert tr.spectral_peak(f, a) == {"peak_frequency_hz": 398.0, "peak_amplitude_g": pytest.approx(a[-1]),
                                      "peak_bin": 199}
    f, a = _gaussian(f0=1.3, width=3.0)            # its highest bin is the first above 0 Hz: refined
    assert tr.spectral_peak(f, a)["peak_frequency_hz"] == pytest.approx(1.3, rel=1e-9)
    assert tr.spectral_peak(f, a, fmin_hz=0.0)["peak_frequency_hz"] == pytest.approx(1.3, rel=1e-9)
    f, a = _gaussian(f0=0.0, width=3.0)            # from 0 Hz the highest bin is the first: not refined
    assert tr.spectral_peak(f, a, fmin_hz=0.0) == {"peak_frequency_hz": 0.0, "peak_amplitude_g": 4.0, "peak_bin": 0}
    f, a = _gaussian()
    a[53] = 0.0
    assert tr.spectral_peak(f, a)["peak_frequency_hz"] == 104.0
    a[53] = -1.0
    assert tr.spectral_peak(f, a)["peak_frequency_hz"] == 104.0
    f, a = _gaussian()
    a[51] = 0.0
    assert tr.spectral_peak(f, a)["peak_frequency_hz"] == 104.0


def test_a_flat_or_pointed_top_is_not_refined_the_wrong_way():
    f = np.arange(10.0)
    flat = np.array([1, 1, 1, 2, 2, 2, 1, 1, 1, 1], float)   # from 4 Hz on, the top's log curvature is zero
    assert tr.spectral_peak(f, flat, fmin_hz=4.0) == {"peak_frequency_hz": 4.0, "peak_amplitude_g": 2.0, "peak_bin": 4}
    convex = np.array([1, 1, 1, 1, 4, 8, 4, 1, 1, 1], float)  # log: 2 ln 2 up and down, curvature -4 ln 2
    assert tr.spectral_peak(f, convex)["peak_frequency_hz"] == pytest.approx(5.0)
    assert tr.spectral_peak(f, convex)["peak_amplitude_g"] == pytest.approx(8.0)
    # a parabola in log amplitude through 2, 8, 4 at 4, 5, 6 Hz has its top at 5 + 0.5 (ln2 - ln4)/(ln2 - 2 ln8 + ln4)
    lopsided = np.array([1, 1, 1, 1, 2, 8, 4, 1, 1, 1], float)
    lm, l0, lp = np.log([2.0, 8.0, 4.0])
    delta = 0.5 * (lm - lp) / (lm - 2 * l0 + lp)
    peak = tr.spectral_peak(f, lopsided)
    assert peak["peak_frequency_hz"] == pytest.approx(5.0 + delta)
    assert peak["peak_amplitude_g"] == pytest.approx(np.exp(l0 - 0.25 * (lm - lp) * delta))
    assert 5.0 < peak["peak_frequency_hz"] < 5.5 and peak["peak_amplitude_g"] > 8.0


def test_the_peak_search_band_is_inclusive_at_both_ends():
    f = np.arange(20.0)
    a = np.ones(20)
    a[[4, 10, 16]] = [5.0, 3.0, 7.0]
    assert tr.spectral_peak(f, a, fmin_hz=10.0, fmax_hz=10.0)["peak_bin"] == 10
    assert tr.spectral_peak(f, a, fmax_hz=15.0)["peak_bin"] == 4
    assert tr.spectral_peak(f, a, fmin_hz=5.0)["peak_bin"] == 16
    a0 = a.copy()
    a0[0] = 100.0
    assert tr.spectral_peak(f, a0)["peak_bin"] == 16, "0 Hz is left out by default"
    assert tr.spectral_peak(f, a0, fmin_hz=0.0)["peak_bin"] == 0
    with pytest.raises(AnalysisInputError) as error:
        tr.spectral_peak(f, a, fmin_hz=10.5, fmax_hz=10.9)
    assert str(error.value) == "spectrum: no bins in the search range (10.5, 10.9) Hz"


def test_a_spectrum_must_be_three_finite_bins_evenly_spaced():
    f, a = np.arange(3.0), np.array([1.0, 2.0, 1.0])
    assert tr.spectral_peak(f, a)["peak_bin"] == 1
    for freqs, amps in ((f[:2], a[:2]), (f, a[:2]), (np.array([f, f]), np.array([a, a]))):
        with pytest.raises(AnalysisInputError) as error:
            tr.spectral_peak(freqs, amps)
        assert str(error.value) == "spectrum: frequencies and amplitudes must be 1-D, equal length, >= 3 bins"
    for freqs, amps in ((np.array([0.0, np.nan, 2.0]), a), (f, np.array([1.0, np.inf, 1.0]))):
        with pytest.raises(AnalysisInputError) as error:
            tr.spectral_centroid(freqs, amps)
        assert str(error.value) == "spectrum contains NaN or infinite values"
    for freqs in (np.array([0.0, 1.0, 2.1]), np.array([2.0, 1.0, 0.0]), np.array([0.0, 1.0, 1.0])):
        with pytest.raises(AnalysisInputError) as error:
            tr.spectral_peak(freqs, a)
        assert str(error.value) == "spectrum: frequencies must be uniformly spaced and increasing"
    # within a millionth of the mean spacing is even
    assert tr.spectral_peak(np.array([0.0, 1.0, 2.0 + 1e-7, 3.0]), np.array([1.0, 2.0, 1.0, 0.5]))["peak_bin"] == 1


def test_the_centroid_is_taken_over_its_band_inclusive():
    f = np.arange(10.0)
    a = np.zeros(10)
    a[[0, 2, 5, 8]] = [10.0, 1.0, 2.0, 1.0]
    # above 0 Hz: (2*1 + 5*4 + 8*1) / 6 = 5; 0 Hz's power is left out
    assert tr.spectral_centroid(f, a) == pytest.approx(5.0)
    assert tr.spectral_centroid(f, a, fmin_hz=0.0) == pytest.approx(30.0 / 106.0)
    assert tr.spectral_centroid(f, a, fmin_hz=5.0) == pytest.approx((5 * 4 + 8) / 5.0)
    assert tr.spectral_centroid(f, a, fmax_hz=5.0) == pytest.approx((2 + 20) / 5.0)
    with pytest.raises(AnalysisInputError) as error:
        tr.spectral_centroid(f, a, fmin_hz=6.0, fmax_hz=7.0)
    assert str(error.value) == "spectrum: no energy in the band (6.0, 7.0) Hz"
    with pytest.raises(AnalysisInputError, match=r"no energy in the band \(10.5, None\)"):
        tr.spectral_centroid(f, a, fmin_hz=10.5)
    with pytest.raises(AnalysisInputError) as error:
        tr.spectral_centroid(f, np.where(f == 3, -1e-12, a))
    assert str(error.value) == "spectrum contains negative amplitudes"


def test_the_spectrum_figures_are_the_peak_and_centroid_over_one_band():
    f = np.arange(0.0, 6000.0, 1.0)
    a = 3.0 * np.exp(-0.5 * ((f - 10.0) / 2.0) ** 2) + 2.0 * np.exp(-0.5 * ((f - 1500.3) / 5.0) ** 2) \
        + 5.0 * np.exp(-0.5 * ((f - 5500.0) / 5.0) ** 2)
    out = tr.spectrum_figures(f, a)
    # the 10 Hz hump lies under the 20 Hz floor and the 5500 Hz one above the 5000 Hz ceiling
    assert out["peak_frequency_hz"] == pytest.approx(1500.3, rel=1e-6)
    assert out["peak_acceleration_g"] == pytest.approx(2.0, rel=1e-6)
    assert out["centroid_frequency_hz"] == pytest.approx(1500.3, rel=1e-4) and out["band_hz"] == [20.0, 5000.0]
    wide = tr.spectrum_figures(f, a, fmin_hz=0.0, fmax_hz=6000.0)
    assert wide["peak_frequency_hz"] == pytest.approx(5500.0, rel=1e-6) and wide["band_hz"] == [0.0, 6000.0]


def test_the_ballast_spectrum_is_read_from_the_velocity_up_to_5_khz():
    fs = 2.0e4
    t = np.arange(5000) / fs
    v = sum(-g * G0 / (2 * np.pi * f) * np.cos(2 * np.pi * f * t) for g, f in ((3.0, 1200.0), (6.0, 7000.0)))
    series = pd.DataFrame({"time_s": t, "ballast_velocity_m_s": v})
    freqs, amps = tr.ballast_acceleration_spectrum(series)
    assert freqs[-1] <= 5000.0 < freqs[-1] + 2 * (freqs[1] - freqs[0])
    assert tr.ballast_spectrum_peak(series)["peak_frequency_hz"] == pytest.approx(1200.0, rel=0.002)
    high = tr.ballast_spectrum_peak(series, fmax_hz=8000.0)
    assert high["peak_frequency_hz"] == pytest.approx(7000.0, rel=0.002)
    assert high["peak_acceleration_g"] == pytest.approx(6.0, rel=0.01) and high["band_hz"] == [20.0, 8000.0]
    # a slow 5 Hz swing of 50 g is left out below the 20 Hz floor, and read above a lower one
    slow = series.assign(ballast_velocity_m_s=v - 50.0 * G0 / (2 * np.pi * 5.0) * np.cos(2 * np.pi * 5.0 * t))
    assert tr.ballast_spectrum_peak(slow)["peak_frequency_hz"] == pytest.approx(1200.0, rel=0.002)
    assert tr.ballast_spectrum_peak(slow, fmin_hz=1.0)["peak_frequency_hz"] < 20.0


def test_the_uniform_resample_keeps_the_span_at_the_median_step():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.5, 5.5, 6.5])
    grid, v = tr.uniform_resample(t, 2.0 * t + 1.0)
    assert grid.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert v == pytest.approx(2.0 * grid + 1.0)
    grid, _ = tr.uniform_resample([1.0, 1.5, 2.0, 2.5], [0.0, 0.0, 0.0, 0.0])
    assert grid.tolist() == [1.0, 1.5, 2.0, 2.5]


# --------------------------------------------------------------------------- a run's layers
def test_the_layer_summary_reads_a_run_that_does_not_start_at_zero_and_has_gaps():
    t = 5.0 + np.arange(3001) * 1e-4
    shape = tr.sinusoid_model(t - 5.0, 0.25, 10.0)
    d = 4.0 * shape
    d[100] = np.nan
    s = 0.1 - shape
    s[200] = np.nan
    series = pd.DataFrame({"time_s": t, "sleeper_velocity_m_s": shape, "sleeper_displacement_mm": d,
                           "sleeper_stress_MPa": s})
    out = tr.layer_summary(series, ["sleeper"])["sleeper"]
    assert out["peak_displacement_mm"] == pytest.approx(2.0) and out["peak_stress_MPa"] == pytest.approx(0.6)
    assert out["dynamic_stress_MPa"] == pytest.approx(0.5) and out["peak_velocity_m_s"] == pytest.approx(0.5)
    assert out["velocity_amplitude_m_s"] == pytest.approx(0.25, rel=1e-6)
    assert out["velocity_frequency_hz"] == pytest.approx(10.0, rel=1e-6) and out["velocity_r2"] == pytest.approx(1.0)


def test_the_layer_summary_starts_its_fit_from_the_load_frequency(monkeypatch):
    seen = []
    real = tr.fit_velocity

    def record(t, v, frequency_guess=None, **kwargs):
        seen.append((t[0], frequency_guess))
        return real(t, v, frequency_guess=frequency_guess, **kwargs)

    monkeypatch.setattr(tr, "fit_velocity", record)
    t = 2.0 + np.arange(301) * 1e-3
    v = tr.sinusoid_model(t - 2.0, 0.3, 10.0)
    series = pd.DataFrame({"time_s": t, "x_velocity_m_s": v, "x_displacement_mm": v, "x_stress_MPa": v})
    tr.layer_summary(series, ["x"], frequency_hz=9.0)
    tr.layer_summary(series, ["x"])
    assert seen == [(0.0, 9.0), (0.0, None)]


# --------------------------------------------------------------------------- settlement edges
def _loaded(t_end=0.2, n=401):
    t = np.linspace(0.0, t_end, n)
    load = -60.0 * (1 - np.cos(2 * np.pi * 10.0 * t))
    return t, load, 2.0 * load / 120.0 - 0.5 * t / 0.1


def test_the_settlement_reads_the_load_end_up_to_a_nanosecond_either_side():
    t, load, d = _loaded()
    t_rest = np.concatenate([t, 0.2 + np.arange(1, 51) * 2e-3])
    load_rest = np.concatenate([load, np.zeros(50)])
    d_rest = np.concatenate([d, np.full(50, -0.6)])
    for load_end in (0.2 - 0.5e-9, 0.2 + 0.5e-9):
        out = tr.sleeper_settlement(d_rest, load_rest, None, t_rest, load_end)
        assert out["settlement_at_load_end_mm"] == pytest.approx(-d[-1]) and out["rest_s"] == pytest.approx(0.1)
        assert out["permanent_settlement_mm"] == pytest.approx(0.6)
    # a series that ends within a nanosecond of the load's end reaches it; one that ends earlier does not
    assert tr.sleeper_settlement(d, load, None, t, 0.2 + 0.5e-9)["rest_s"] == 0.0
    with pytest.raises(AnalysisInputError) as error:
        tr.sleeper_settlement(d, load, None, t, 0.2 + 2e-9)
    assert str(error.value) == "the series ends at 0.2 s, before the load's end 0.2 s"
    # the last sample at or before the load's end is the load's end: not the one after it
    out = tr.sleeper_settlement(d_rest, load_rest, None, t_rest, 0.2 + 1.5e-3)
    assert out["settlement_at_load_end_mm"] == pytest.approx(-d[-1]) and out["rest_s"] == pytest.approx(0.1)


def test_the_settlement_needs_a_time_of_the_series_length_for_the_load_end():
    t, load, d = _loaded()
    for bad in (t[:-1], np.where(t == t[5], np.nan, t)):
        with pytest.raises(AnalysisInputError) as error:
            tr.sleeper_settlement(d, load, None, bad, 0.2)
        assert str(error.value) == "the load's end needs the series' time_s, finite and of its length"


def test_the_settlement_names_where_the_run_is_still_loaded():
    t, load, d = _loaded()
    loaded_end = load.copy()
    loaded_end[-1] = -0.03 * 120.0
    with pytest.raises(AnalysisInputError) as error:
        tr.sleeper_settlement(d, loaded_end)
    assert str(error.value) == ("the run is not unloaded at the load's end: -3.6 kN against a peak of 120 kN "
                                "(over 2%): no permanent settlement to read")
    rest_t = np.concatenate([t, [0.25, 0.3]])
    with pytest.raises(AnalysisInputError) as error:
        tr.sleeper_settlement(np.concatenate([d, [-1.0, -1.0]]), np.concatenate([load, [0.0, 30.0]]), None, rest_t, 0.2)
    assert str(error.value).startswith("the run is not unloaded at its end: 30 kN against a peak of 120 kN")
    # an upward load counts by its size
    up = tr.sleeper_settlement(d, -load)
    assert up["permanent_settlement_mm"] == pytest.approx(1.0)


def test_the_settlement_refuses_a_velocity_of_another_length_or_not_finite_at_its_end_only():
    t, load, d = _loaded()
    v = np.gradient(d, t)
    v[3] = np.nan                      # a gap inside is not the end
    assert tr.sleeper_settlement(d, load, v)["end_velocity_m_s"] == pytest.approx(v[-1])
    with pytest.raises(AnalysisInputError) as error:
        tr.sleeper_settlement(d, load, v[:, None])
    assert str(error.value) == "the velocity must be a series of the displacement's length, finite at its end"
    with pytest.raises(AnalysisInputError, match="finite series of one length"):
        tr.sleeper_settlement(d, np.where(t == t[4], np.inf, load))


# --------------------------------------------------------------------------- the column's edges
def test_a_stone_on_the_columns_edge_is_still_in_it_and_one_at_its_middle_moves_neither_way():
    before = {1: [0.1, 0.1], 2: [0.15, 0.2], 3: [0.2, 0.1]}
    followed = {1: [0.0, 0.1], 2: [0.16, 0.2], 3: [0.3, 0.1]}  # 1 and 3 end on the edges, 2 was at the middle
    split = tr.column_settlement(_column(0.0, 0.3, 0.2, before), _column(0.0, 0.3, 0.2, {}, followed=followed))
    assert split["stones_out_fraction"] == 0.0
    assert split["outward_mm"] == pytest.approx((100.0 + 0.0 + 100.0) / 3)


def test_a_reading_that_lacks_several_keys_names_them_all():
    after = _column(0.0, 0.3, 0.2, {}, followed={1: [0.1, 0.1]})
    for key in ("x0_m", "stones"):
        after.pop(key)
    with pytest.raises(AnalysisInputError) as error:
        tr.column_settlement(_column(0.0, 0.3, 0.2, {1: [0.1, 0.1]}), after)
    assert str(error.value) == "the column reading after lacks x0_m, stones"
    before = _column(0.0, 0.3, 0.2, {1: [0.1, 0.1]})
    before["top_m"] = -0.1
    with pytest.raises(AnalysisInputError) as error:
        tr.column_settlement(before, _column(0.0, 0.3, 0.2, {}, followed={1: [0.1, 0.1]}))
    assert str(error.value) == "the column reading before has its top at or below its bottom"


def test_the_columns_porosity_and_stone_count_are_reported():
    stones = {i: [0.1, 0.1 + 0.01 * i] for i in range(4)}
    split = tr.column_settlement(_column(0.0, 0.3, 0.25, stones), _column(0.0, 0.3, 0.2, {}, followed=stones))
    assert (split["porosity_before"], split["porosity_after"], split["stones_before"]) == (0.25, 0.2, 4)
    # the same height at a lower porosity: more solid than before, which flowed in
    assert split["compaction_mm"] == pytest.approx(1e3 * 0.3 * (1 - 0.75 / 0.8))
    assert split["flow_mm"] == pytest.approx(-split["compaction_mm"])


# --------------------------------------------------------------------------- the commands, in-process
def _velocity_csv(path, a=0.3, f=10.0, t0=0.0, columns=("time_s", "velocity_m_s")):
    t = np.arange(301) / 1000.0
    pd.DataFrame({columns[0]: t, columns[1]: tr.sinusoid_model(t, a, f, t0)}).to_csv(path, index=False)
    return str(path)


def test_fit_velocity_command_fits_the_columns_it_is_told(tmp_path, capsys):
    path = _velocity_csv(tmp_path / "v.csv", 0.26, 9.37, columns=("t", "ballast_v"))
    assert cli.main(["fit-velocity", path, "--time-column", "t", "--velocity-column", "ballast_v",
                     "--frequency-guess", "9", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["amplitude_m_s"] == pytest.approx(0.26, rel=1e-6) and result["frequency_guess_hz"] == 9.0
    assert result["model"] == tr.VELOCITY_MODEL and result["time_shift_s"] == 0.0


def test_fit_velocity_command_fits_a_shift_when_asked(tmp_path, capsys):
    path = _velocity_csv(tmp_path / "v.csv", 0.3, 10.0, t0=0.015)
    assert cli.main(["fit-velocity", path, "--with-phase"]) == 0
    lines = dict(line.strip().split(": ", 1) for line in capsys.readouterr().out.splitlines())
    assert float(lines["time_shift_s"]) == pytest.approx(0.015, abs=1e-6)
    assert lines["model"] == tr.VELOCITY_MODEL_SHIFTED


def test_fit_velocity_command_names_the_file_in_a_fits_error(tmp_path, capsys):
    t = np.arange(5) / 1000.0
    path = tmp_path / "short.csv"
    pd.DataFrame({"time_s": t, "velocity_m_s": t}).to_csv(path, index=False)
    assert cli.main(["fit-velocity", str(path)]) == 2
    assert capsys.readouterr().err == f"error: {path}: too few samples (5); need at least {tr.MIN_POINTS}\n"


def _acceleration_csv(path, g=2.0, f=1000.0, fs=2.0e4, n=6000, columns=("time_s", "acceleration_m_s2")):
    t = np.arange(n) / fs
    pd.DataFrame({columns[0]: t, columns[1]: g * G0 * np.sin(2 * np.pi * f * t)}).to_csv(path, index=False)
    return str(path)


def test_spectrum_command_reports_the_peak_and_the_records_sampling(tmp_path, capsys):
    path = _acceleration_csv(tmp_path / "a.csv", 2.0, 1000.0, fs=2.0e4, n=6000)
    assert cli.main(["spectrum", path, "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["peak_frequency_hz"] == pytest.approx(1000.0, rel=1e-3) and r["peak_amplitude_g"] == pytest.approx(2.0, rel=0.01)
    assert r["centroid_frequency_hz"] == pytest.approx(1000.0, rel=0.01)
    assert r["n_samples"] == 6000 and r["sample_rate_hz"] == pytest.approx(2.0e4)
    assert r["duration_s"] == pytest.approx(0.3) and r["resolution_hz"] == pytest.approx(1 / 0.3)
    assert (r["window"], r["fmax_hz"], r["from"]) == ("hann", 5000.0, "acceleration column acceleration_m_s2")
    assert "spectrum_csv" not in r and "plot" not in r


def test_spectrum_command_takes_its_columns_window_and_band(tmp_path, capsys):
    t = np.arange(4000) / 1.0e4
    path = tmp_path / "a.csv"
    a = 3.0 * G0 * np.sin(2 * np.pi * 10.0 * t) + 1.0 * G0 * np.sin(2 * np.pi * 2500.0 * t) \
        + 4.0 * G0 * np.sin(2 * np.pi * 4000.0 * t)
    pd.DataFrame({"t": t, "acc": a}).to_csv(path, index=False)
    out_csv = tmp_path / "spectrum.csv"
    assert cli.main(["spectrum", str(path), "--time-column", "t", "--acceleration-column", "acc", "--window", "boxcar",
                     "--fmin", "20", "--fmax", "3000", "--out", str(out_csv), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    # the 10 Hz tone is under --fmin, the 4 kHz one above --fmax: the 2.5 kHz tone is the peak
    assert r["peak_frequency_hz"] == pytest.approx(2500.0, rel=1e-3) and r["peak_amplitude_g"] == pytest.approx(1.0, rel=0.01)
    assert r["window"] == "boxcar" and r["fmax_hz"] == 3000.0 and r["spectrum_csv"] == str(out_csv)
    assert r["from"] == "acceleration column acc"
    written = pd.read_csv(out_csv)
    assert list(written) == ["frequency_hz", "amplitude_g"] and written["frequency_hz"].iloc[-1] <= 3000.0
    band = written[written["frequency_hz"] >= 20.0]          # the centroid over the same band as the peak
    power = band["amplitude_g"] ** 2
    assert r["centroid_frequency_hz"] == pytest.approx((band["frequency_hz"] * power).sum() / power.sum(), rel=1e-6)
    k = int(np.argmin(np.abs(written["frequency_hz"] - 10.0)))
    assert written["amplitude_g"].iloc[k] == pytest.approx(3.0, rel=0.05)   # below --fmin, kept in the file (detrended)


def test_spectrum_command_from_a_velocity_column_draws_the_spectrum_and_its_peak(tmp_path, capsys, saved_figures):
    fs, f = 1.0e4, 2669.0
    t = np.arange(2500) / fs
    path = tmp_path / "v.csv"
    pd.DataFrame({"time_s": t, "ballast_velocity_m_s": -3.0 * G0 / (2 * np.pi * f) * np.cos(2 * np.pi * f * t)}
                 ).to_csv(path, index=False)
    png = str(tmp_path / "spectrum.png")
    assert cli.main(["spectrum", str(path), "--velocity-column", "ballast_velocity_m_s", "--plot", png, "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["from"] == "velocity column ballast_velocity_m_s (2*pi*f*|V|)" and r["plot"] == png
    assert r["peak_amplitude_g"] == pytest.approx(3.0, rel=0.01)
    fig = only_figure(saved_figures, png, (6.4, 4.0))
    (ax,) = fig.axes
    spectrum, marker = ax.get_lines()
    assert spectrum.get_ydata().max() == pytest.approx(3.0, rel=0.02) and spectrum.get_xdata().max() <= 5000.0
    assert marker.get_xdata()[0] == pytest.approx(r["peak_frequency_hz"])
    assert ax.get_title() == "acceleration spectrum from ballast_velocity_m_s"


def test_spectrum_command_names_the_file_in_a_spectrums_error(tmp_path, capsys):
    path = _acceleration_csv(tmp_path / "a.csv", n=600)
    assert cli.main(["spectrum", path, "--fmin", "6000"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: spectrum: no bins in the search range (6000.0, None) Hz")


# --------------------------------------------------------------------------- more edges
def test_the_shifted_shape_is_the_paper_shape_delayed():
    t = np.linspace(0.0, 0.3, 301)
    np.testing.assert_allclose(tr.sinusoid_model(t, 0.4, 10.0, 0.02), -0.4 * (1 - np.cos(2 * np.pi * 10.0 * (t - 0.02))),
                               atol=1e-12)
    assert tr.sinusoid_model([0.02, 0.07], 0.4, 10.0, 0.02) == pytest.approx([0.0, -0.8])


@pytest.mark.parametrize("where, name", [("time", "time"), ("values", "velocity")])
def test_a_fits_non_finite_input_is_named(where, name):
    t = np.arange(20) / 1000.0
    v = tr.sinusoid_model(t, 0.3, 10.0)
    (t if where == "time" else v)[4] = np.nan
    with pytest.raises(AnalysisInputError) as error:
        tr.fit_velocity(t, v, frequency_guess=10.0)
    assert str(error.value) == f"{name} contains NaN or infinite values (1 of 20 samples)"


def test_the_frequency_guess_and_the_spectrum_from_a_velocity_name_their_non_finite_input():
    t = np.arange(20) / 1000.0
    x = np.sin(2 * np.pi * 50.0 * t)
    x[3] = np.inf
    with pytest.raises(AnalysisInputError) as error:
        tr.dominant_frequency(t, x)
    assert str(error.value) == "signal contains NaN or infinite values (1 of 20 samples)"
    with pytest.raises(AnalysisInputError) as error:
        tr.acceleration_spectrum_from_velocity(t, x)
    assert str(error.value) == "velocity contains NaN or infinite values (1 of 20 samples)"


def test_a_fit_below_one_hertz_is_taken():
    t = np.arange(401) / 100.0                     # 4 s of a 0.5 Hz shape
    fit = tr.fit_velocity(t, tr.sinusoid_model(t, 0.2, 0.5), frequency_guess=0.5)
    assert fit["frequency_hz"] == pytest.approx(0.5, rel=1e-6) and fit["amplitude_m_s"] == pytest.approx(0.2, rel=1e-6)


def test_a_start_that_fails_does_not_stop_the_others(monkeypatch):
    calls = _first_start_fails(monkeypatch, RuntimeError("Optimal parameters not found"))
    t = np.arange(301) / 1000.0
    fit = tr.fit_velocity(t, tr.sinusoid_model(t, 0.3, 10.0, 0.01), frequency_guess=10.0, with_phase=True)
    assert len(calls) == 24 and fit["time_shift_s"] == pytest.approx(0.01, abs=1e-6)


def test_an_uneven_record_is_read_as_its_resampling_onto_the_median_step():
    # 1 ms steps for 0.2 s, then 2 ms steps to 0.5 s: the median step is 1 ms
    t = np.concatenate([np.arange(201) * 1e-3, 0.2 + np.arange(1, 151) * 2e-3]) + 5.0
    x = np.sin(2 * np.pi * 12.3 * t)
    step = float(np.median(np.diff(t)))
    assert step == pytest.approx(1e-3)
    grid = t[0] + step * np.arange(int(np.floor((t[-1] - t[0]) / step)) + 1)
    assert t[-1] - 1.01 * step < grid[-1] <= t[-1]
    by_hand = tr.dominant_frequency(grid, np.interp(grid, t, x))
    assert tr.dominant_frequency(t, x) == pytest.approx(by_hand, rel=1e-12)
    assert by_hand == pytest.approx(12.3, rel=0.005)


def test_the_frequency_guess_pads_sixteen_times_by_default():
    t = np.arange(300) / 1000.0
    x = np.sin(2 * np.pi * 14.0 * t)
    assert tr.dominant_frequency(t, x) == tr.dominant_frequency(t, x, pad_factor=16)


def test_a_step_off_by_exactly_the_tolerance_is_still_uniform():
    # steps of 1000 s, one of 1001 s: off by 1e-3 of the median step exactly (integers are exact)
    t = np.cumsum([0.0] + [1000.0] * 10 + [1000.0 * (1 + tr.UNIFORM_RTOL)] + [1000.0] * 10)
    assert tr.sample_step(t) == (1000.0, True)


def test_the_spectrums_defaults_detrend_and_pad_four_times():
    n = 200
    t = np.arange(n) * 2.5e-3
    a = (5.0 + 40.0 * (t - t.mean())) * G0
    freqs, amp = tr.acceleration_spectrum(t, a, window="boxcar")
    assert freqs[1] == pytest.approx(1.0 / (4 * n * 2.5e-3)) and np.max(amp) == pytest.approx(0.0, abs=1e-9)
    f_v, amp_v = tr.acceleration_spectrum_from_velocity(t, a, window="boxcar")
    assert f_v[1] == pytest.approx(freqs[1]) and np.max(amp_v) == pytest.approx(0.0, abs=1e-6)
    # and the velocity's detrending is the one asked for: a line left in shows at the first bins
    _, kept = tr.acceleration_spectrum_from_velocity(t, a, window="boxcar", detrend=False)
    _, constant = tr.acceleration_spectrum_from_velocity(t, a, window="boxcar", detrend="constant")
    _, demeaned = tr.acceleration_spectrum_from_velocity(t, a - a.mean(), window="boxcar", detrend=False)
    assert kept[1] > 1.0 and constant == pytest.approx(demeaned) and constant[1] != pytest.approx(kept[1])


def test_the_window_is_the_periodic_one_that_reads_an_on_bin_tone_whole():
    # 16 samples, a tone on bin 3: the periodic Hann window's gain correction gives its amplitude exactly
    t = np.arange(16) / 16.0
    freqs, amp = tr.acceleration_spectrum(t, 2.0 * G0 * np.cos(2 * np.pi * 3.0 * t), pad_factor=1, detrend=False)
    assert freqs[3] == 3.0 and amp[3] == pytest.approx(2.0, rel=1e-12)
    assert amp[2] == pytest.approx(1.0, rel=1e-12) and amp[5] == pytest.approx(0.0, abs=1e-12)


def test_the_peak_is_refined_at_the_second_to_last_bin_and_for_small_amplitudes():
    f, a = _gaussian(f0=396.6, width=3.0, peak=0.01)   # the highest bin 198 of 0..199, amplitudes below 1
    peak = tr.spectral_peak(f, a)
    assert peak["peak_bin"] == 198
    assert peak["peak_frequency_hz"] == pytest.approx(396.6, rel=1e-9) and peak["peak_amplitude_g"] == pytest.approx(0.01)


def test_only_the_peaks_two_neighbours_must_be_positive():
    f, a = _gaussian(width=3.0)
    a[[50, 54]] = 0.0           # two bins away from the peak (52): the refinement still holds
    assert tr.spectral_peak(f, a)["peak_frequency_hz"] == pytest.approx(103.3, rel=1e-9)


def test_equal_frequencies_or_spacing_off_by_more_than_a_millionth_are_refused():
    with pytest.raises(AnalysisInputError, match="uniformly spaced and increasing"):
        tr.spectral_peak([5.0, 5.0, 5.0], [1.0, 2.0, 1.0])
    a = np.array([1.0, 2.0, 1.0, 0.5])
    assert tr.spectral_peak([0.0, 1000.0, 2000.0 + 1e-4, 3000.0], a)["peak_bin"] == 1     # within 1e-6 of 1000 Hz
    with pytest.raises(AnalysisInputError, match="uniformly spaced"):
        tr.spectral_peak([0.0, 1000.0, 2000.0 + 3e-3, 3000.0], a)


def test_the_centroid_of_a_weak_spectrum_is_read():
    f = np.arange(10.0)
    a = np.zeros(10)
    a[[2, 4]] = [1e-3, 1e-3]
    assert tr.spectral_centroid(f, a) == pytest.approx(3.0)


def test_a_layer_whose_velocity_cannot_be_fitted_gets_nan_fit_figures():
    t = np.arange(301) / 1000.0
    v = tr.sinusoid_model(t, 0.3, 10.0)
    v[10] = np.nan
    series = pd.DataFrame({"time_s": t, "x_velocity_m_s": v, "x_displacement_mm": 2.0 * v, "x_stress_MPa": -v})
    out = tr.layer_summary(series, ["x"], frequency_hz=10.0)["x"]
    assert out["peak_velocity_m_s"] == pytest.approx(0.6) and out["peak_displacement_mm"] == pytest.approx(1.2)
    for key in ("velocity_amplitude_m_s", "velocity_frequency_hz", "velocity_r2"):
        assert isinstance(out[key], float) and np.isnan(out[key]), key


def test_the_settlement_takes_two_samples_and_names_a_bad_series_exactly():
    out = tr.sleeper_settlement([0.0, -1.0], [-120.0, 0.0])
    assert out == {"permanent_settlement_mm": 1.0, "dynamic_deflection_mm": 0.0, "settlement_at_load_end_mm": 1.0}
    with pytest.raises(AnalysisInputError) as error:
        tr.sleeper_settlement([0.0], [0.0])
    assert str(error.value) == "displacement and load must be finite series of one length >= 2"


def test_the_dynamic_deflection_is_read_under_the_load_only():
    # the sleeper goes down 2 mm under the load, is at its lowest at the load's end, and sinks on in the rest
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    load = np.array([0.0, -120.0, -60.0, 0.0, 0.0])
    d = np.array([0.0, -2.0, -2.5, -3.0, -3.5])
    out = tr.sleeper_settlement(d, load, None, t, 0.3)
    assert out["dynamic_deflection_mm"] == pytest.approx(0.0) and out["settlement_at_load_end_mm"] == 3.0
    assert out["permanent_settlement_mm"] == 3.5
    up = tr.sleeper_settlement(np.array([0.0, -2.0, -2.5, -1.0, -3.5]), load, None, t, 0.3)
    assert up["dynamic_deflection_mm"] == pytest.approx(1.5)


def test_a_column_without_stones_or_a_followed_stone_is_named_exactly():
    before, after = _column(0.0, 0.3, 0.2, {}), _column(0.0, 0.3, 0.2, {}, followed={})
    with pytest.raises(AnalysisInputError) as error:
        tr.column_settlement(before, after)
    assert str(error.value) == "no stone in the column before: nothing to follow"
    with pytest.raises(AnalysisInputError) as error:
        tr.column_settlement(_column(0.0, 0.3, 0.2, {7: [0.1, 0.1]}), after)
    assert str(error.value) == "stone 7 of the column before has no position in the reading after (its 'followed')"


def test_the_ballast_spectrum_peaks_default_band_ends_at_5_khz():
    fs = 2.0e4
    t = np.arange(5000) / fs
    v = -3.0 * G0 / (2 * np.pi * 1200.0) * np.cos(2 * np.pi * 1200.0 * t)
    out = tr.ballast_spectrum_peak(pd.DataFrame({"time_s": t, "ballast_velocity_m_s": v}))
    assert out["band_hz"] == [20.0, 5000.0] and out["peak_frequency_hz"] == pytest.approx(1200.0, rel=0.002)


def test_spectrum_command_reads_a_record_that_starts_late_with_its_window(tmp_path, capsys):
    # a tone on a bin of the 0.25 s record: with no window it is zero one resolution (4 Hz) away
    fs, n, f = 1.0e4, 2500, 1000.0
    t = 3.0 + np.arange(n) / fs
    path = tmp_path / "a.csv"
    pd.DataFrame({"time_s": t, "acceleration_m_s2": 2.0 * G0 * np.sin(2 * np.pi * f * (t - 3.0))}).to_csv(path, index=False)
    out_csv = tmp_path / "s.csv"
    assert cli.main(["spectrum", str(path), "--window", "boxcar", "--out", str(out_csv), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["duration_s"] == pytest.approx(0.25) and r["resolution_hz"] == pytest.approx(4.0)
    written = pd.read_csv(out_csv)
    k = int(np.argmin(np.abs(written["frequency_hz"] - f)))
    assert written["amplitude_g"].iloc[k] == pytest.approx(2.0, rel=1e-4)
    assert written["amplitude_g"].iloc[k + 4] == pytest.approx(0.0, abs=1e-3)   # a Hann window would read 1 g
    assert written["amplitude_g"].iloc[k - 4] == pytest.approx(0.0, abs=1e-3)


@pytest.mark.parametrize("command", ["fit-velocity", "spectrum"])
def test_the_commands_read_a_one_row_file_and_say_it_is_too_short(tmp_path, capsys, command):
    path = tmp_path / "one.csv"
    pd.DataFrame({"time_s": [0.0], "velocity_m_s": [0.1], "acceleration_m_s2": [0.1]}).to_csv(path, index=False)
    assert cli.main([command, str(path)]) == 2
    assert capsys.readouterr().err == f"error: {path}: too few samples (1); need at least {tr.MIN_POINTS}\n"


def test_fit_velocity_command_refuses_a_frequency_guess_that_is_not_a_number(tmp_path, capsys):
    path = _velocity_csv(tmp_path / "v.csv")
    with pytest.raises(SystemExit) as exit_:
        cli.main(["fit-velocity", path, "--frequency-guess", "ten"])
    assert exit_.value.code == 2 and "invalid float value: 'ten'" in capsys.readouterr().err


def test_a_tone_just_above_the_band_reads_its_peak_on_the_bands_edge_not_beyond():
    # 1 Hz bins exactly (0.25 s at 16384 Hz, padded 4x); a tone at 5003 Hz: its lobe's top in the band is the
    # 5000 Hz bin, the band's last, which has no neighbour above to refine with
    fs = 16384.0
    t = np.arange(4096) / fs
    v = -3.0 * G0 / (2 * np.pi * 5003.0) * np.cos(2 * np.pi * 5003.0 * t)
    out = tr.ballast_spectrum_peak(pd.DataFrame({"time_s": t, "ballast_velocity_m_s": v}))
    assert out["peak_frequency_hz"] == 5000.0
