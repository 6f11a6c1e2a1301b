"""Rebuild the laboratory uniaxial compression curve from the paper's published fit.

The paper (Section 2.1, Table 1, Figure 4) does not publish its raw data. It
gives the laboratory peak, 5.37 MPa, and the two-stage fit of the laboratory
curve:

    before the peak   sigma = 88195 eps - 1.32 eps^2 + 5.78 eps^3
    after the peak    y = 1 / x^1.14

Units, as we read them (the paper states none): sigma in kPa and eps a plain
ratio. It is the only reading under which the growth segment reaches the
reported 5.37 MPa at a strain that platen travel can measure and that is usual
for asphalt mixtures in unconfined compression at 15 degC (eps_p = 0.0609); with
sigma in MPa the peak strain would be 6e-5, with eps in percent 6e-4 %. The
quadratic and cubic terms are then negligible (< 0.01 % of the linear one), so
the growth segment is linear with a secant modulus of 88.2 MPa. The post-peak
law is read in peak-normalised coordinates, sigma/sigma_p = (eps/eps_p)^-1.14.

The rebuilt curve runs from eps = 0 to the strain at which the stress has
fallen to 50 % of the peak (the end criterion of our simulations), sampled every
0.001 in strain before the peak and at 40 points after it.

Run: /usr/bin/python3 -m calibration.specimen.lab_curve  (writes lab_curve.csv beside this file)
"""
import os

import numpy as np
import pandas as pd
from scipy import optimize

from analysis import io
from analysis.paper import value
from analysis.stress_strain import post_peak_model, pre_peak_model

# The paper's numbers (analysis/paper.py): Sec. 2.1 and Table 1's laboratory fits
PEAK_STRESS_MPA = value("specimen.peak_lab")
PRE_PEAK_KPA = tuple(value(f"specimen.pre_{k}_lab") for k in "ABC")  # sigma in kPa, eps a ratio
POST_PEAK_M = value("specimen.post_m_lab")
END_FRACTION = 0.5
HERE = os.path.dirname(os.path.abspath(__file__))


def peak_strain():
    """Strain at which the growth segment reaches the reported laboratory peak."""
    a, b, c = (v / 1000.0 for v in PRE_PEAK_KPA)  # to MPa
    return optimize.brentq(lambda e: pre_peak_model(e, a, b, c) - PEAK_STRESS_MPA, 1e-6, 1.0)


def lab_curve():
    """The rebuilt laboratory curve as a DataFrame (strain, stress_MPa, stage)."""
    a, b, c = (v / 1000.0 for v in PRE_PEAK_KPA)
    eps_p = peak_strain()
    pre = np.append(np.arange(0.0, eps_p, 0.001), eps_p)
    eps_end = eps_p * END_FRACTION ** (-1.0 / POST_PEAK_M)
    post = np.linspace(eps_p, eps_end, 41)[1:]
    return pd.DataFrame({
        "strain": np.concatenate([pre, post]),
        "stress_MPa": np.concatenate([pre_peak_model(pre, a, b, c),
                                      post_peak_model(post, eps_p, PEAK_STRESS_MPA, POST_PEAK_M)]),
        "stage": ["pre_peak"] * len(pre) + ["post_peak"] * len(post),
    })


def main():
    path = os.path.join(HERE, "lab_curve.csv")
    io.write_csv(path, lab_curve())
    print(f"wrote {path} (peak {PEAK_STRESS_MPA} MPa at strain {peak_strain():.5f})")


if __name__ == "__main__":
    main()
