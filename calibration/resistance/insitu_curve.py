"""Rebuild the in-situ longitudinal resistance curve from the paper's published fit.

The paper (Section 2.2, Eq. 1) measured the longitudinal resistance of a real
sleeper in the ballast bed (hydraulic jack against a reaction support, force
sensor on the jack, dial gauge for the displacement) but does not publish the
raw data. It publishes the power-function fit of the measurement,

    Q = 8.59 - 17.55 y + 30.01 y^(3/4)      (Q in kN, y in mm)

i.e. Eq. 1 with Q0 = 8.59 kN, B = 17.55, Z = 1, C = 30.01, N = 4/3. This
module samples that fit; it is NOT measured data. The paper gives no range of
validity; we assume 0-6 mm and sample every 0.1 mm (61 points).

Run: /usr/bin/python3 -m calibration.resistance.insitu_curve  (writes insitu_curve.csv beside this file)
"""
import os

import numpy as np
import pandas as pd
from scipy import optimize

from analysis import io
from analysis.paper import eq1_fit
from analysis.resistance import resistance_model

# Paper, Sec. 2.2 (analysis/paper.py): fit of the in-situ measurement, and of its PFC2D simulation for comparison.
MEASURED_FIT = eq1_fit("meas")
SIMULATED_FIT = eq1_fit("sim")
Y_MAX_MM = 6.0      # assumed validity range of the fit (the paper states none)
STEP_MM = 0.1
HERE = os.path.dirname(os.path.abspath(__file__))


def insitu_curve(y_max_mm=Y_MAX_MM, step_mm=STEP_MM):
    """The rebuilt in-situ curve as a DataFrame (displacement_mm, resistance_kN)."""
    # whole steps up to y_max_mm and not past it (the fit's range): n steps, n = floor(y_max / step)
    y = np.round(step_mm * np.arange(int(np.floor(y_max_mm / step_mm + 1e-9)) + 1), 10)
    return pd.DataFrame({"displacement_mm": y, "resistance_kN": resistance_model(y, *MEASURED_FIT)})


def curve_maximum(coefficients=MEASURED_FIT):
    """Displacement (mm) and resistance (kN) at the maximum of an Eq. 1 curve.

    For Z = 1 the maximum is where dQ/dy = -B + (C/N) y^(1/N - 1) = 0, i.e.
    y* = (C / (N B))^(N / (N - 1)); in general it is found numerically.
    """
    q0, b, z, c, n = coefficients
    slope = lambda y: -b * z * y ** (z - 1) + (c / n) * y ** (1 / n - 1)  # noqa: E731
    y_star = optimize.brentq(slope, 1e-9, 1e3)
    return float(y_star), float(resistance_model(y_star, *coefficients))


def main():
    path = os.path.join(HERE, "insitu_curve.csv")
    io.write_csv(path, insitu_curve())
    y_star, q_star = curve_maximum()
    print(f"wrote {path} (Q(0) = {MEASURED_FIT[0]} kN; maximum {q_star:.2f} kN at y = {y_star:.3f} mm)")


if __name__ == "__main__":
    main()
