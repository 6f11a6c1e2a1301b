"""The paper's Table 4 (Sec. 3.1): fitted velocity time histories of each layer.

The paper monitors the vertical velocity of the middle sleeper, the ballast
layer, the asphalt graded gravel layer and the subgrade over three cycles of
its Eq. 2 load (10 Hz, F0 = 60 kN) and fits each with the load's shape,

    v(t) = A * (-1 - sin(2*pi*f*t - pi/2))     (Table 4; A in m/s, f in Hz)

Table 4 writes the fits as "F(t) = ..." and gives no unit; its caption says
"velocity time history", so A is read in m/s. The raw velocity records
(Figure 12) are not published: this module holds the published fit
coefficients, and samples the fitted curves as reference curves. They are fits,
not measured or simulated data.

The text beside Table 4 quotes velocity peaks of 1.15 (ballast), 0.89 (asphalt)
and 0.65 m/s (subgrade); the fitted curves peak at 2A (0.88, 0.52, 0.32 m/s):
both are kept, see README.md.

Run: /usr/bin/python3 -m calibration.track.table4  (writes table4_velocity.csv beside this file)
"""
import os

import numpy as np
import pandas as pd

from analysis import io
from analysis.paper import LAYERS, value
from analysis.track import sinusoid_model

# Paper, Table 4 (analysis/paper.py): location -> (A m/s, f Hz, R^2 of the paper's fit).
TABLE4 = {loc: (value(f"table4.A_{loc}"), value(f"table4.f_{loc}"), value(f"table4.r2_{loc}")) for loc in LAYERS}
# Paper, Sec. 3.1 text: velocity peaks (m/s); none is given for the sleeper.
REPORTED_PEAKS_M_S = {loc: value(f"velocity.peak_{loc}") for loc in LAYERS[1:]}
LOAD_FREQUENCY_HZ = value("setup.eq2_f")       # Eq. 2
N_CYCLES = int(value("setup.eq2_cycles"))      # "three train loading cycles"
DURATION_S = N_CYCLES / LOAD_FREQUENCY_HZ
SAMPLE_RATE_HZ = 1000.0
HERE = os.path.dirname(os.path.abspath(__file__))


def table4():
    """Table 4 as a DataFrame.

    Columns: location, amplitude_m_s (A), frequency_hz (f), r2 (the paper's),
    fitted_peak_m_s (2A, the fitted curve's largest |v|), reported_peak_m_s (the
    text's velocity peak; empty for the sleeper).
    """
    rows = []
    for location, (a, f, r2) in TABLE4.items():
        rows.append({"location": location, "amplitude_m_s": a, "frequency_hz": f, "r2": r2,
                     "fitted_peak_m_s": 2.0 * a, "reported_peak_m_s": REPORTED_PEAKS_M_S.get(location, np.nan)})
    return pd.DataFrame(rows)


def time_grid(duration_s=DURATION_S, sample_rate_hz=SAMPLE_RATE_HZ):
    """0, 1/fs, ..., duration (s): by default three 10 Hz load cycles at 1 kHz (301 points)."""
    return np.arange(int(round(duration_s * sample_rate_hz)) + 1) / sample_rate_hz


def reference_curve(location, time_s=None):
    """One location's fitted velocity (m/s) sampled at ``time_s`` (default :func:`time_grid`)."""
    if location not in TABLE4:
        raise KeyError(f"unknown location {location!r}; Table 4 has {', '.join(TABLE4)}")
    t = time_grid() if time_s is None else np.asarray(time_s, float)
    a, f, _ = TABLE4[location]
    return sinusoid_model(t, a, f)


# Share of a column's peak below which a reference point is left out of a calibration tool's grid
# (lib/observations.reference_rows): the fitted velocities touch 0 once per cycle.
CALIBRATION_FLOOR_FRACTION = 0.05


def reference_columns():
    """The velocity columns of :func:`reference_curves`, one per Table 4 location."""
    return [f"velocity_{loc}_m_s" for loc in TABLE4]


def reference_curves(time_s=None):
    """All four fitted curves as a DataFrame: time_s, velocity_<location>_m_s."""
    t = time_grid() if time_s is None else np.asarray(time_s, float)
    data = {"time_s": t}
    data.update({column: reference_curve(loc, t) for loc, column in zip(TABLE4, reference_columns())})
    return pd.DataFrame(data)


def displacement(amplitude_m_s, frequency_hz, time_s):
    """Integral of the Table 4 velocity from 0 to t (m): -A*t + A*sin(2*pi*f*t)/(2*pi*f).

    The velocity -A(1 - cos 2*pi*f*t) never changes sign and has mean -A, so the
    point moves one way only: A/f per cycle (net drift), with an oscillation
    of peak-to-peak A/(pi*f) about the drift line.
    """
    t = np.asarray(time_s, float)
    w = 2.0 * np.pi * frequency_hz
    return -amplitude_m_s * t + amplitude_m_s * np.sin(w * t) / w


def drift_per_cycle_m(amplitude_m_s, frequency_hz):
    """Displacement over one period of the Table 4 velocity, A/f (m)."""
    return amplitude_m_s / frequency_hz


def main():
    path = os.path.join(HERE, "table4_velocity.csv")
    io.write_csv(path, table4())
    print(f"wrote {path}")
    for location, (a, f, _) in TABLE4.items():
        print(f"  {location:9s} 2A = {2 * a:.2f} m/s, drift A/f = {100 * drift_per_cycle_m(a, f):.2f} cm per cycle, "
              f"{100 * -displacement(a, f, DURATION_S):.2f} cm over {DURATION_S:g} s")


if __name__ == "__main__":
    main()
