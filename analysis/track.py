"""Track-dynamics analyses of the paper's Section 3 (Table 4, Figures 12-16).

* Velocity time histories (Sec. 3.1, Fig. 12, Table 4): the paper fits each
  layer's velocity with the shape of its load, Eq. 2,
  ``v(t) = A * (-1 - sin(2*pi*f*t - pi/2))`` (:func:`sinusoid_model`,
  :func:`fit_velocity`), and quotes peak velocities and their attenuation with
  depth (:func:`peak_velocity`, :func:`attenuation_ratios`).
* Layer-thickness study (Sec. 3.2-3.3, Figs. 13-14): reduction of displacement
  and stress as the asphalt layer thickens (:func:`reduction_ratio`,
  :func:`successive_reduction_ratios`).
* Train-speed study (Sec. 3.4, Fig. 16): single-sided amplitude spectrum of
  the ballast acceleration in g and its peak (:func:`acceleration_spectrum`,
  :func:`acceleration_spectrum_from_velocity` for a model's sampled velocity,
  :func:`spectral_peak`).

Sign convention as in ``loads``: positive = upward, so the paper's velocity
shape, which follows the downward load, is <= 0 for A > 0. Units: s, Hz, m/s,
m/s^2; spectra in g = 9.80665 m/s^2.
"""
import numpy as np
from scipy import fft, interpolate, optimize, signal

from analysis.io import AnalysisInputError, checked_pair, read_columns
from analysis.stress_strain import r_squared

G0_M_S2 = 9.80665          # standard gravity: 1 g
MIN_POINTS = 8
UNIFORM_RTOL = 1e-3        # largest accepted deviation of a time step from the median step
VELOCITY_MODEL = "v = A*(-1 - sin(2*pi*f*t - pi/2)) = -A*(1 - cos(2*pi*f*t))"
VELOCITY_MODEL_SHIFTED = "v = A*(-1 - sin(2*pi*f*(t - t0) - pi/2)) = -A*(1 - cos(2*pi*f*(t - t0)))"


# --------------------------------------------------------------------------- checks
def _checked_series(time_s, values, name):
    t, x = checked_pair(time_s, values, "time", name, MIN_POINTS, unit="samples")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise AnalysisInputError(f"time is not strictly increasing (sample {i + 1}: {t[i + 1]:.9g} s "
                                 f"after {t[i]:.9g} s)")
    return t, x


def sample_step(time_s):
    """Median time step (s) and whether the samples are uniform within ``UNIFORM_RTOL``."""
    dt = np.diff(np.asarray(time_s, float))
    step = float(np.median(dt))
    return step, bool(np.max(np.abs(dt - step)) <= UNIFORM_RTOL * step)


# --------------------------------------------------------------------------- velocity (Table 4)
def sinusoid_model(t, amplitude, frequency, time_shift=0.0):
    """The paper's Eq. 2 / Table 4 shape, A*(-1 - sin(2*pi*f*(t - t0) - pi/2)).

    Since -sin(x - pi/2) = cos(x) this equals -A*(1 - cos(2*pi*f*(t - t0))): it
    starts at 0 (t = t0), reaches -2A at half a period and returns to 0; its
    mean over a period is -A, not zero.

    Parameters
    ----------
    t : array_like
        Time, s.
    amplitude : float
        A, in the unit of the modelled quantity (m/s for a velocity).
    frequency : float
        f, Hz.
    time_shift : float
        t0, s (0 in the paper's form).

    Returns
    -------
    numpy.ndarray
    """
    t = np.asarray(t, float)
    return amplitude * (-1.0 - np.sin(2.0 * np.pi * frequency * (t - time_shift) - np.pi / 2.0))


def dominant_frequency(time_s, values, pad_factor=16):
    """Frequency (Hz) of the highest non-DC peak of the zero-padded spectrum.

    The mean is removed, the record (resampled onto its median step by linear
    interpolation if it is not uniform) is zero-padded to ``pad_factor`` times
    its length and the peak bin refined by :func:`spectral_peak`. Used as the
    starting frequency of :func:`fit_velocity`.
    """
    t, x = _checked_series(time_s, values, "signal")
    step, uniform = sample_step(t)
    if not uniform:
        grid = t[0] + step * np.arange(int(np.floor((t[-1] - t[0]) / step)) + 1)
        x, t = np.interp(grid, t, x), grid
    x = x - x.mean()
    nfft = fft.next_fast_len(pad_factor * len(x))
    amps = np.abs(fft.rfft(x, nfft))
    freqs = fft.rfftfreq(nfft, step)
    return spectral_peak(freqs, amps, fmin_hz=freqs[1] / 2)["peak_frequency_hz"]


def fit_velocity(time_s, velocity_m_s, frequency_guess=None, with_phase=False):
    """Fit the paper's Table 4 form to a velocity time history.

    Default: the paper's two-parameter form v = A*(-1 - sin(2*pi*f*t - pi/2)),
    phase fixed so that v(0) = 0 (the load of Eq. 2 starts at t = 0).
    ``with_phase=True`` adds a time shift t0 (v = model(t - t0)), for a
    response that lags the load; without it a lag can only be absorbed by a
    lower f.

    Parameters
    ----------
    time_s : array_like
        Time, s (strictly increasing; need not be uniform).
    velocity_m_s : array_like
        Velocity, m/s.
    frequency_guess : float, optional
        Starting frequency, Hz; default the peak of the zero-padded spectrum
        (:func:`dominant_frequency`).
    with_phase : bool
        Fit a time shift t0 as well: started from 8 shifts across one period of the
        starting frequency, bounded to +- 0.75 of it (the model is periodic, so
        any shift is one of these modulo a period).

    Returns
    -------
    dict
        amplitude_m_s (A), frequency_hz (f), time_shift_s (0 unless
        ``with_phase``), r2 and rmse_m_s of the fit, peak_velocity_m_s
        (max |v| of the data), fitted_peak_m_s (2|A|, the model's largest |v|),
        frequency_guess_hz, n_points, model.
    """
    t, v = _checked_series(time_s, velocity_m_s, "velocity")
    f0 = dominant_frequency(t, v) if frequency_guess is None else float(frequency_guess)
    if not (np.isfinite(f0) and f0 > 0):
        raise AnalysisInputError(f"frequency guess must be a positive number of Hz (got {f0!r})")
    mid = 0.5 * (v.max() + v.min())          # the model runs from 0 to -2A: its mid-range is -A
    a0 = -mid if abs(mid) > 1e-12 * max(1.0, np.ptp(v)) else 0.5 * np.ptp(v)
    best = None
    for fs in (f0, 0.9 * f0, 1.1 * f0):
        if with_phase:
            period = 1.0 / fs
            starts = [(a0, fs, s) for s in np.linspace(-0.5 * period, 0.5 * period, 8, endpoint=False)]
            bounds = ([-np.inf, 0.0, -0.75 * period], [np.inf, np.inf, 0.75 * period])
            model = sinusoid_model
        else:
            starts = [(a0, fs)]
            bounds = ([-np.inf, 0.0], [np.inf, np.inf])
            model = lambda tt, a, f: sinusoid_model(tt, a, f)  # noqa: E731
        for p0 in starts:
            try:
                popt, _ = optimize.curve_fit(model, t, v, p0=p0, bounds=bounds, maxfev=20000)
            except (RuntimeError, ValueError):
                continue
            rss = float(np.sum((v - model(t, *popt)) ** 2))
            if best is None or rss < best[0]:
                best = (rss, popt)
    if best is None:
        raise AnalysisInputError("velocity fit did not converge")
    popt = best[1]
    a, f = float(popt[0]), float(popt[1])
    t0 = float(popt[2]) if with_phase else 0.0
    predicted = sinusoid_model(t, a, f, t0)
    return {
        "amplitude_m_s": a,
        "frequency_hz": f,
        "time_shift_s": t0,
        "r2": r_squared(v, predicted),
        "rmse_m_s": float(np.sqrt(np.mean((v - predicted) ** 2))),
        "peak_velocity_m_s": peak_velocity(v),
        "fitted_peak_m_s": 2.0 * abs(a),
        "frequency_guess_hz": float(f0),
        "n_points": int(len(t)),
        "model": VELOCITY_MODEL_SHIFTED if with_phase else VELOCITY_MODEL,
    }


def peak_velocity(velocity_m_s):
    """Largest absolute velocity, max |v| (m/s); NaN samples are an error."""
    v = np.asarray(velocity_m_s, float)
    if v.size == 0:
        raise AnalysisInputError("velocity: empty (no samples)")
    if not np.all(np.isfinite(v)):
        raise AnalysisInputError("velocity contains NaN or infinite values")
    return float(np.max(np.abs(v)))


# --------------------------------------------------------------------------- ratios (Sec. 3.1-3.3)
def _named_values(values, what):
    if hasattr(values, "items"):
        pairs = list(values.items())
    else:
        values = list(values)
        pairs = list(values) if values and isinstance(values[0], (tuple, list)) else list(enumerate(values))
    if len(pairs) < 2:
        raise AnalysisInputError(f"{what}: need at least two values, got {len(pairs)}")
    names = [str(k) for k, _ in pairs]
    vals = np.array([v for _, v in pairs], float)
    if not np.all(np.isfinite(vals)):
        raise AnalysisInputError(f"{what}: contains NaN or infinite values")
    return names, vals


def reduction_ratio(value_at_thickness, value_at_reference):
    """Relative reduction 1 - value / reference (a fraction; 0.066 = 6.6 %).

    Definition settled against the paper (Sec. 3.2-3.3): its "reduction ratios"
    for 8 -> 16 -> 24 cm of asphalt are *successive*, each step relative to the
    previous (thinner) layer, not all relative to 8 cm:

    * ballast displacement 4.53 -> 4.23 -> 4.02 cm: 1 - 4.23/4.53 = 6.6 % and
      1 - 4.02/4.23 = 4.96 %, paper "6.6% and 4.9%" (4.9 % is within the
      rounding of the printed displacements, e.g. 4.530, 4.231, 4.024 cm give
      6.60 % and 4.89 %); relative to 8 cm the second would be
      1 - 4.02/4.53 = 11.3 %.
    * ballast stress 0.32 -> 0.24 -> 0.12 MPa: 1 - 0.24/0.32 = 25 % and
      1 - 0.12/0.24 = 50 %, paper "25% and 50%" exactly; relative to 8 cm the
      second would be 62.5 %.

    So pass the previous thickness's value as ``value_at_reference`` (or use
    :func:`successive_reduction_ratios`).

    Parameters
    ----------
    value_at_thickness : float or array_like
        The quantity at the thicker layer (any unit).
    value_at_reference : float or array_like
        The same quantity at the reference (previous) thickness, same unit, non-zero.

    Returns
    -------
    float or numpy.ndarray
    """
    value, ref = np.asarray(value_at_thickness, float), np.asarray(value_at_reference, float)
    if not (np.all(np.isfinite(value)) and np.all(np.isfinite(ref))):
        raise AnalysisInputError("reduction ratio: value or reference is NaN or infinite")
    if np.any(ref == 0):
        raise AnalysisInputError("reduction ratio: reference value is zero")
    out = 1.0 - value / ref
    return float(out) if out.ndim == 0 else out


def successive_reduction_ratios(values_by_thickness):
    """Step-by-step reductions 1 - x[i+1]/x[i], as the paper quotes them (see :func:`reduction_ratio`).

    Parameters
    ----------
    values_by_thickness : mapping or sequence
        Values in order of increasing thickness: a dict (e.g. ``{8: 4.53, 16: 4.23,
        24: 4.02}``), (name, value) pairs or plain values.

    Returns
    -------
    dict
        ``"a->b"``: reduction fraction for each successive pair.
    """
    names, vals = _named_values(values_by_thickness, "reduction ratios")
    return {f"{names[i]}->{names[i + 1]}": reduction_ratio(vals[i + 1], vals[i]) for i in range(len(vals) - 1)}


def attenuation_ratios(peaks_by_layer):
    """Attenuation of a peak between successive layers, (v_upper - v_lower) / v_upper.

    Definition settled against the paper (Sec. 3.1): the velocity peaks of
    ballast, asphalt and subgrade, 1.15, 0.89 and 0.65 m/s, with "attenuation
    rates 22.6% and 26.6% in turn". Successive, relative to the upper layer:
    1 - 0.89/1.15 = 22.6 % (matches) and 1 - 0.65/0.89 = 27.0 % (paper 26.6 %).
    No other simple definition gives 26.6 % from the printed peaks either
    (relative to the top layer 0.24/1.15 = 20.9 %, relative to the lower layer
    0.24/0.65 = 36.9 %, cumulative 1 - 0.65/1.15 = 43.5 %). The successive
    definition reproduces both of the paper's numbers within the rounding of the
    printed peaks (e.g. 1.1454, 0.8865, 0.6507 m/s give 22.6 % and 26.6 %), so
    that is the one used here; from the printed peaks it gives 22.6 % and 27.0 %.

    Parameters
    ----------
    peaks_by_layer : mapping or sequence
        Peak values (> 0, e.g. max |v| in m/s) from the top layer down: a dict
        ``{"ballast": 1.15, ...}``, (name, value) pairs or plain values.

    Returns
    -------
    dict
        ``"upper->lower"``: attenuation fraction for each successive pair.
    """
    names, vals = _named_values(peaks_by_layer, "attenuation ratios")
    if np.any(vals <= 0):
        raise AnalysisInputError("attenuation ratios: peaks must be positive (use max |v|)")
    return {f"{names[i]}->{names[i + 1]}": float(1.0 - vals[i + 1] / vals[i]) for i in range(len(vals) - 1)}


# --------------------------------------------------------------------------- spectra (Sec. 3.4, Fig. 16)
def _amplitude_spectrum(time_s, values, what, window, detrend, pad_factor, fmax_hz):
    """Single-sided amplitude spectrum of a record, in the record's unit (see :func:`acceleration_spectrum`)."""
    t, a = _checked_series(time_s, values, what)
    step, uniform = sample_step(t)
    if not uniform:
        dt = np.diff(t)
        raise AnalysisInputError(f"time is not evenly sampled (steps {dt.min():.6g} to {dt.max():.6g} s, "
                                 f"median {step:.6g} s); resample onto a uniform grid first")
    if detrend is True or detrend == "linear":
        a = signal.detrend(a, type="linear")
    elif detrend == "constant":
        a = a - a.mean()
    elif detrend not in (False, None):
        raise AnalysisInputError(f"detrend must be True/'linear', 'constant' or False (got {detrend!r})")
    if int(pad_factor) < 1:
        raise AnalysisInputError(f"pad_factor must be >= 1 (got {pad_factor!r})")
    try:
        w = signal.get_window(window, len(a), fftbins=True)
    except ValueError as exc:
        raise AnalysisInputError(f"window {window!r}: {exc}") from None
    nfft = fft.next_fast_len(int(pad_factor) * len(a))
    amp = np.abs(fft.rfft(a * w, nfft)) * (2.0 / np.sum(w))
    amp[0] /= 2.0
    if nfft % 2 == 0:
        amp[-1] /= 2.0
    freqs = fft.rfftfreq(nfft, step)
    if fmax_hz is not None:
        keep = freqs <= fmax_hz
        freqs, amp = freqs[keep], amp[keep]
    return freqs, amp


def acceleration_spectrum(time_s, acceleration_m_s2, window="hann", detrend=True, pad_factor=4, fmax_hz=None):
    """Single-sided amplitude spectrum of an acceleration record, in g.

    The record is detrended (``detrend=True`` or ``"linear"``: least-squares
    line removed; ``"constant"``: mean removed; ``False``: untouched),
    multiplied by the window (:func:`scipy.signal.get_window`, DFT-periodic),
    zero-padded to ``pad_factor`` times its length (finer frequency grid, so the
    peak interpolation is accurate; the resolution is still ~1/duration) and
    transformed with :func:`scipy.fft.rfft`. Amplitudes are scaled by
    2 / sum(window) (1 / sum(window) at 0 Hz and Nyquist), which corrects for the
    window's coherent gain: a sine of amplitude a (m/s^2) at any frequency gives
    a peak of a / 9.80665 g (exactly on a bin, and within the scalloping loss of
    the padded grid elsewhere; :func:`spectral_peak` interpolates it away).
    The paper does not say how its Fig. 16 amplitudes are normalised.

    For a model's record, where the acceleration is a finite difference of a
    sampled velocity, use :func:`acceleration_spectrum_from_velocity`: the
    difference loses amplitude at high frequency.

    Parameters
    ----------
    time_s : array_like
        Time, s; uniformly sampled (within ``UNIFORM_RTOL``), else an error.
    acceleration_m_s2 : array_like
        Acceleration, m/s^2.
    window : str or tuple
        Window name for :func:`scipy.signal.get_window` (``"boxcar"`` for none).
    detrend : bool or str
    pad_factor : int
        Zero-padding factor (>= 1).
    fmax_hz : float, optional
        Drop frequencies above this.

    Returns
    -------
    frequencies_hz : numpy.ndarray
    amplitude_g : numpy.ndarray
    """
    freqs, amp = _amplitude_spectrum(time_s, acceleration_m_s2, "acceleration", window, detrend, pad_factor, fmax_hz)
    return freqs, amp / G0_M_S2


def acceleration_spectrum_from_velocity(time_s, velocity_m_s, window="hann", detrend=True, pad_factor=4,
                                        fmax_hz=None):
    """Single-sided amplitude spectrum of the acceleration, in g, from a sampled velocity: |A(f)| = 2 pi f |V(f)|.

    A central difference of velocity samples taken every dt passes a sine of
    frequency f with the gain sin(2 pi f dt) / (2 pi f dt): at dt = 1e-4 s it
    reports 0.95 of the amplitude at 800 Hz, 0.45 at 3.2 kHz and 0 at the
    Nyquist frequency, 5 kHz. Differentiating in the frequency domain is exact
    up to Nyquist. The window is applied to the velocity; that differs from
    windowing the acceleration by the window's own slope, a relative error of
    about 1 / (2 pi f T) for a record of duration T (< 0.1 % above 700 Hz for
    T = 0.25 s). Detrending, window, padding and scaling as in
    :func:`acceleration_spectrum`.

    Parameters
    ----------
    time_s : array_like
        Time, s; uniformly sampled.
    velocity_m_s : array_like
        Velocity, m/s.
    window, detrend, pad_factor, fmax_hz
        As in :func:`acceleration_spectrum`.

    Returns
    -------
    frequencies_hz : numpy.ndarray
    amplitude_g : numpy.ndarray
    """
    freqs, amp = _amplitude_spectrum(time_s, velocity_m_s, "velocity", window, detrend, pad_factor, fmax_hz)
    return freqs, 2.0 * np.pi * freqs * amp / G0_M_S2


def _spectrum_arrays(freqs, amps):
    """Frequencies and amplitudes as 1-D float arrays of equal length (>= 3 bins), finite, else an error."""
    f, a = np.asarray(freqs, float), np.asarray(amps, float)
    if f.ndim != 1 or f.shape != a.shape or f.size < 3:
        raise AnalysisInputError("spectrum: frequencies and amplitudes must be 1-D, equal length, >= 3 bins")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(a))):
        raise AnalysisInputError("spectrum contains NaN or infinite values")
    return f, a


def _band(f, fmin_hz, fmax_hz):
    """Mask of the bins in [fmin_hz, fmax_hz] (default: everything above 0 Hz)."""
    sel = f > 0 if fmin_hz is None else f >= fmin_hz
    if fmax_hz is not None:
        sel &= f <= fmax_hz
    return sel


def spectral_peak(freqs, amps, fmin_hz=None, fmax_hz=None):
    """Highest peak of an amplitude spectrum, refined between bins.

    The highest bin (above 0 Hz, or within [fmin_hz, fmax_hz]) and its two
    neighbours are fitted with a parabola in log amplitude (Gaussian
    interpolation, exact for a Gaussian-shaped peak and close for the Hann
    window's main lobe); on a zero-padded spectrum the error is far below 1 %.

    Parameters
    ----------
    freqs : array_like
        Uniformly spaced frequencies, Hz.
    amps : array_like
        Amplitudes (> 0 near the peak), any unit.
    fmin_hz, fmax_hz : float, optional
        Search range (default: everything above 0 Hz).

    Returns
    -------
    dict
        peak_frequency_hz, peak_amplitude_g (in the unit of ``amps``: g for the
        output of :func:`acceleration_spectrum`), peak_bin.
    """
    f, a = _spectrum_arrays(freqs, amps)
    df = np.diff(f)
    if np.any(df <= 0) or np.max(np.abs(df - df.mean())) > 1e-6 * df.mean():
        raise AnalysisInputError("spectrum: frequencies must be uniformly spaced and increasing")
    sel = _band(f, fmin_hz, fmax_hz)
    if not np.any(sel):
        raise AnalysisInputError(f"spectrum: no bins in the search range ({fmin_hz}, {fmax_hz}) Hz")
    idx = np.flatnonzero(sel)
    k = int(idx[np.argmax(a[idx])])
    freq, amp = f[k], a[k]
    if 0 < k < len(a) - 1 and np.all(a[k - 1:k + 2] > 0):
        lm, l0, lp = np.log(a[k - 1:k + 2])
        denom = lm - 2.0 * l0 + lp
        if denom < 0:
            delta = 0.5 * (lm - lp) / denom
            freq = f[k] + delta * df.mean()
            amp = float(np.exp(l0 - 0.25 * (lm - lp) * delta))
    return {"peak_frequency_hz": float(freq), "peak_amplitude_g": float(amp), "peak_bin": k}


def spectral_centroid(freqs, amps, fmin_hz=None, fmax_hz=None):
    """Power-weighted mean frequency (Hz) of an amplitude spectrum: sum(f |A|^2) / sum(|A|^2).

    Where a response is broadband, with several peaks of similar height, the
    highest peak (:func:`spectral_peak`) jumps between them from one run to the
    next; the centroid says where the energy lies and moves far less (six 120
    km/h track runs differing only in dt: peaks 126-366 Hz, centroids 835-1155 Hz).
    It is independent of the amplitude's unit and of a constant window gain.

    Parameters
    ----------
    freqs : array_like
        Uniformly spaced frequencies, Hz.
    amps : array_like
        Amplitudes (>= 0), any unit.
    fmin_hz, fmax_hz : float, optional
        Band (default: everything above 0 Hz).

    Returns
    -------
    float
        Centroid frequency, Hz.
    """
    f, a = _spectrum_arrays(freqs, amps)
    if np.any(a < 0):
        raise AnalysisInputError("spectrum contains negative amplitudes")
    sel = _band(f, fmin_hz, fmax_hz)
    power = a[sel] ** 2
    if not np.any(sel) or power.sum() <= 0:
        raise AnalysisInputError(f"spectrum: no energy in the band ({fmin_hz}, {fmax_hz}) Hz")
    return float(np.sum(f[sel] * power) / power.sum())


# --------------------------------------------------------------------------- a track run's series
def layer_summary(series, layers, frequency_hz=None):
    """Per-layer figures of one track run (Table 4, Figures 12-14).

    Parameters
    ----------
    series : pandas.DataFrame
        ``time_s`` and, per layer, ``<layer>_velocity_m_s``,
        ``<layer>_displacement_mm`` (from the start, up positive) and
        ``<layer>_stress_MPa`` (compressive positive).
    layers : sequence of str
    frequency_hz : float, optional
        Load frequency, Hz: the starting guess of the velocity fit (Eq. 2 runs).

    Returns
    -------
    dict
        Per layer: peak_displacement_mm (largest downward displacement, as a
        positive number), peak_stress_MPa (largest compressive stress, static
        part included), dynamic_stress_MPa (peak minus the stress at the start),
        peak_velocity_m_s (max |v|), and the Table 4 fit velocity_amplitude_m_s,
        velocity_frequency_hz, velocity_r2 (NaN if the fit fails).
    """
    t = series["time_s"].to_numpy(float)
    out = {}
    for layer in layers:
        v = series[f"{layer}_velocity_m_s"].to_numpy(float)
        d = series[f"{layer}_displacement_mm"].to_numpy(float)
        s = series[f"{layer}_stress_MPa"].to_numpy(float)
        entry = {"peak_displacement_mm": float(max(0.0, -np.nanmin(d))),
                 "peak_stress_MPa": float(np.nanmax(s)), "dynamic_stress_MPa": float(np.nanmax(s) - s[0]),
                 "peak_velocity_m_s": float(np.nanmax(np.abs(v)))}
        try:
            fit = fit_velocity(t - t[0], v, frequency_guess=frequency_hz)
            entry.update(velocity_amplitude_m_s=fit["amplitude_m_s"], velocity_frequency_hz=fit["frequency_hz"],
                         velocity_r2=fit["r2"])
        except AnalysisInputError:
            entry.update(velocity_amplitude_m_s=float("nan"), velocity_frequency_hz=float("nan"),
                         velocity_r2=float("nan"))
        out[layer] = entry
    return out


# the load at the series' end, as a share of its peak, under which the run counts as unloaded
UNLOADED_SHARE = 0.02


def sleeper_settlement(displacement_mm, load_kN, velocity_m_s=None, time_s=None, load_end_s=None):
    """Permanent settlement and dynamic deflection (mm) of a sleeper over an Eq. 2 run that ends unloaded.

    ``displacement_mm`` from the start, up positive; ``load_kN`` the applied load (any sign). With
    ``time_s`` and ``load_end_s`` (the end of the last cycle) the run may go on unloaded after it (a
    rest, yade_scripts/track.py ``eq2_rest_s``): the dynamic deflection is the largest downward
    displacement under the load minus the displacement at the load's end (the part the bed gives back
    with the load), the permanent settlement the downward displacement at the end of the rest (negative
    for a heave); without them the load's end is the series' end. With ``velocity_m_s`` (up positive)
    the sleeper's velocity at the end comes too (``end_velocity_m_s``): a bed still coming back up there
    has not shown all of its rebound, and the settlement read there is an upper bound. Raises
    AnalysisInputError when the load at the load's end or at the series' end is above
    :data:`UNLOADED_SHARE` of its peak (a run cut before its cycle ended), or the series ends before
    ``load_end_s``.
    """
    d, load = np.asarray(displacement_mm, float), np.asarray(load_kN, float)
    if d.size < 2 or d.shape != load.shape or not (np.isfinite(d).all() and np.isfinite(load).all()):
        raise AnalysisInputError("displacement and load must be finite series of one length >= 2")
    v = None if velocity_m_s is None else np.asarray(velocity_m_s, float)
    if v is not None and (v.shape != d.shape or not np.isfinite(v[-1])):
        raise AnalysisInputError("the velocity must be a series of the displacement's length, finite at its end")
    last = d.size - 1
    if load_end_s is not None:
        t = None if time_s is None else np.asarray(time_s, float)
        if t is None or t.shape != d.shape or not np.isfinite(t).all():
            raise AnalysisInputError("the load's end needs the series' time_s, finite and of its length")
        if t[-1] < load_end_s - 1e-9:
            raise AnalysisInputError(f"the series ends at {t[-1]:.4g} s, before the load's end {load_end_s:.4g} s")
        last = int(np.flatnonzero(t <= load_end_s + 1e-9)[-1])
    peak = float(np.max(np.abs(load)))
    for where, value in (("at the load's end", load[last]), ("at its end", load[-1])):
        if peak == 0 or abs(value) > UNLOADED_SHARE * peak:
            raise AnalysisInputError(f"the run is not unloaded {where}: {value:.4g} kN against a peak of "
                                     f"{peak:.4g} kN (over {UNLOADED_SHARE:.0%}): no permanent settlement to read")
    out = {"permanent_settlement_mm": -float(d[-1]),
           "dynamic_deflection_mm": float(-np.min(d[:last + 1])) + float(d[last]),
           "settlement_at_load_end_mm": -float(d[last])}
    if load_end_s is not None:
        out["rest_s"] = float(t[-1] - t[last])
    if v is not None:
        out["end_velocity_m_s"] = float(v[-1])
    return out


COLUMN_KEYS = ("x0_m", "x1_m", "bottom_m", "top_m", "porosity", "stones")


def column_settlement(before, after):
    """Split the shortening of the ballast column under a sleeper into compaction and flow (mm).

    ``before`` and ``after`` are readings of the column (lib/ballast_column.measure): its bounds (m),
    porosity n and the stones whose centres lie in it; ``after`` also holds ``followed``, the
    positions then of the stones of ``before`` wherever they are. Per unit width of the column its solid is
    (1 - n) h. Had no stone left it, the shortening would be compaction alone, h0 (1 - (1 - n0) / (1 - n1));
    the rest of the shortening h0 - h1 is the solid that left sideways, (1 - n0) h0 / (1 - n1) - h1
    (flow). The two add up to the shortening; either is negative where the column dilates or takes
    stones in. The stones of the first reading say where the flow went: the share of them whose centres
    are outside the column's span at the second reading (``stones_out_fraction``), and their mean
    movement away from the column's middle (``outward_mm``) and down (``down_mm``).

    Returns
    -------
    dict
        ``height_before_mm``, ``height_after_mm``, ``shortening_mm``, ``compaction_mm``, ``flow_mm``,
        ``porosity_before``, ``porosity_after``, ``stones_before``, ``stones_out_fraction``,
        ``outward_mm``, ``down_mm``, ``bottom_down_mm`` (the asphalt's top) and ``top_down_mm`` (the
        sleeper's base).
    """
    for name, reading in (("before", before), ("after", after)):
        missing = [k for k in COLUMN_KEYS if k not in reading]
        if missing:
            raise AnalysisInputError(f"the column reading {name} lacks {', '.join(missing)}")
        if not reading["top_m"] > reading["bottom_m"]:
            raise AnalysisInputError(f"the column reading {name} has its top at or below its bottom")
        if not 0 <= reading["porosity"] < 1:
            raise AnalysisInputError(f"the column reading {name} has a porosity of {reading['porosity']} (need 0 <= n < 1)")
    if not before["stones"]:
        raise AnalysisInputError("no stone in the column before: nothing to follow")
    h0, h1 = before["top_m"] - before["bottom_m"], after["top_m"] - after["bottom_m"]
    n0, n1 = before["porosity"], after["porosity"]
    compaction = h0 * (1 - (1 - n0) / (1 - n1))
    middle = 0.5 * (before["x0_m"] + before["x1_m"])
    out_of_span, outward, down = 0, [], []
    positions = {str(k): v for k, v in after.get("followed", {}).items()}  # ids are strings once through JSON
    for cid, (x, y) in before["stones"].items():
        if str(cid) not in positions:
            raise AnalysisInputError(f"stone {cid} of the column before has no position in the reading after "
                                     "(its 'followed')")
        x_end, y_end = positions[str(cid)]
        out_of_span += not (after["x0_m"] <= x_end <= after["x1_m"])
        outward.append(np.sign(x - middle) * (x_end - x))
        down.append(y - y_end)
    return {"height_before_mm": 1e3 * h0, "height_after_mm": 1e3 * h1, "shortening_mm": 1e3 * (h0 - h1),
            "compaction_mm": 1e3 * compaction, "flow_mm": 1e3 * (h0 - h1 - compaction),
            "porosity_before": n0, "porosity_after": n1, "stones_before": len(before["stones"]),
            "stones_out_fraction": out_of_span / len(before["stones"]),
            "outward_mm": 1e3 * float(np.mean(outward)), "down_mm": 1e3 * float(np.mean(down)),
            "bottom_down_mm": 1e3 * (before["bottom_m"] - after["bottom_m"]),
            "top_down_mm": 1e3 * (before["top_m"] - after["top_m"])}


def uniform_resample(time_s, values):
    """Linear interpolation (scipy) onto an even grid at the median sample step (s) over the same span."""
    t = np.asarray(time_s, float)
    v = np.asarray(values, float)
    step = float(np.median(np.diff(t)))
    grid = t[0] + step * np.arange(int(np.floor((t[-1] - t[0]) / step)) + 1)
    return grid, interpolate.interp1d(t, v)(grid)


def ballast_acceleration_spectrum(series, fmax_hz=5000.0):
    """The ballast acceleration spectrum of a track run (Figure 16), in g, from its sampled velocity.

    From ``ballast_velocity_m_s`` (:func:`acceleration_spectrum_from_velocity`), not from the
    finite-difference ``ballast_acceleration_m_s2`` column, which loses amplitude at high frequency.
    """
    t, v = uniform_resample(series["time_s"].to_numpy(float), series["ballast_velocity_m_s"].to_numpy(float))
    return acceleration_spectrum_from_velocity(t, v, fmax_hz=fmax_hz)


def ballast_spectrum_peak(series, fmin_hz=20.0, fmax_hz=5000.0):
    """Peak of the ballast acceleration spectrum of a track run (Figure 16): frequency (Hz) and amplitude (g),
    and the spectrum's centroid over the same band (Hz, :func:`spectral_centroid`).

    ``fmin_hz`` leaves out the quasi-static sleeper-passing content below it.
    """
    return spectrum_figures(*ballast_acceleration_spectrum(series, fmax_hz=fmax_hz), fmin_hz=fmin_hz, fmax_hz=fmax_hz)


def spectrum_figures(freqs, amps_g, fmin_hz=20.0, fmax_hz=5000.0):
    """Peak frequency (Hz) and acceleration (g), and centroid (Hz), of an acceleration spectrum over a band."""
    peak = spectral_peak(freqs, amps_g, fmin_hz=fmin_hz, fmax_hz=fmax_hz)
    return {"peak_frequency_hz": peak["peak_frequency_hz"], "peak_acceleration_g": peak["peak_amplitude_g"],
            "centroid_frequency_hz": spectral_centroid(freqs, amps_g, fmin_hz=fmin_hz, fmax_hz=fmax_hz),
            "band_hz": [fmin_hz, fmax_hz]}


# --------------------------------------------------------------------------- command line
def register_cli(subparsers):
    vel = subparsers.add_parser("fit-velocity", help="fit the Table 4 form A*(-1-sin(2*pi*f*t-pi/2)) "
                                                     "to a velocity time history (Sec. 3.1)")
    vel.add_argument("file", help="CSV with a header row")
    vel.add_argument("--time-column", default="time_s")
    vel.add_argument("--velocity-column", default="velocity_m_s")
    vel.add_argument("--frequency-guess", type=float, help="starting frequency, Hz (default: spectral peak)")
    vel.add_argument("--with-phase", action="store_true", help="fit a time shift t0 as well")
    vel.add_argument("--json", action="store_true", help="print JSON")
    vel.set_defaults(func=_cli_velocity)

    spec = subparsers.add_parser("spectrum", help="single-sided acceleration amplitude spectrum in g and "
                                                  "its peak (Sec. 3.4, Fig. 16)")
    spec.add_argument("file", help="CSV with a header row")
    spec.add_argument("--time-column", default="time_s")
    spec.add_argument("--acceleration-column", default="acceleration_m_s2")
    spec.add_argument("--velocity-column", help="take the spectrum from this velocity column (m/s), as 2*pi*f*|V(f)|, "
                                                "instead of an acceleration column: exact up to Nyquist, where a "
                                                "finite-difference acceleration loses amplitude")
    spec.add_argument("--window", default="hann", help="scipy.signal.get_window name (default hann)")
    spec.add_argument("--fmin", type=float, help="ignore peaks below this frequency, Hz (default: > 0 Hz; the "
                                                 "speed study uses 20 Hz, above the sleeper-passing content)")
    spec.add_argument("--fmax", type=float, default=5000.0, help="highest frequency kept, Hz (default 5000)")
    spec.add_argument("--out", help="write the spectrum (frequency_hz, amplitude_g) to this CSV")
    spec.add_argument("--plot", help="write a figure of the spectrum to this PNG")
    spec.add_argument("--json", action="store_true", help="print JSON")
    spec.set_defaults(func=_cli_spectrum)


def _cli_velocity(args):
    from analysis.cli import print_result

    t, v = read_columns(args.file, [args.time_column, args.velocity_column], min_rows=1)
    try:
        result = fit_velocity(t, v, frequency_guess=args.frequency_guess, with_phase=args.with_phase)
    except AnalysisInputError as exc:
        raise AnalysisInputError(f"{args.file}: {exc}") from None
    print_result(result, args.json)
    return 0


def _cli_spectrum(args):
    import pandas as pd

    from analysis import io
    from analysis.cli import print_result

    column = args.velocity_column or args.acceleration_column
    t, a = read_columns(args.file, [args.time_column, column], min_rows=1)
    spectrum = acceleration_spectrum_from_velocity if args.velocity_column else acceleration_spectrum
    try:
        freqs, amps = spectrum(t, a, window=args.window, fmax_hz=args.fmax)
        peak = spectral_peak(freqs, amps, fmin_hz=args.fmin)
        centroid = spectral_centroid(freqs, amps, fmin_hz=args.fmin)
    except AnalysisInputError as exc:
        raise AnalysisInputError(f"{args.file}: {exc}") from None
    step, _ = sample_step(t)
    result = {
        "peak_frequency_hz": peak["peak_frequency_hz"],
        "peak_amplitude_g": peak["peak_amplitude_g"],
        "centroid_frequency_hz": centroid,
        "n_samples": int(len(t)),
        "sample_rate_hz": 1.0 / step,
        "duration_s": float(t[-1] - t[0] + step),
        "resolution_hz": 1.0 / (len(t) * step),
        "window": args.window,
        "fmax_hz": args.fmax,
        "from": f"velocity column {column} (2*pi*f*|V|)" if args.velocity_column else f"acceleration column {column}",
    }
    if args.out:
        io.write_csv(args.out, pd.DataFrame({"frequency_hz": freqs, "amplitude_g": amps}))
        result["spectrum_csv"] = args.out
    if args.plot:
        from analysis.figures import spectrum_figure

        spectrum_figure(freqs, amps, peak, args.plot, title=f"acceleration spectrum from {column}")
        result["plot"] = args.plot
    print_result(result, args.json)
    return 0
