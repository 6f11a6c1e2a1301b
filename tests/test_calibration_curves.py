"""The rebuilt reference curves of calibration/ (no yade): the in-situ curve's grid and maximum for any Eq. 1
curve, the laboratory curve's stages."""
import numpy as np
import pandas as pd
import pytest

from analysis.resistance import resistance_model
from calibration.resistance import insitu_curve as ic
from calibration.specimen import lab_curve as lc


def test_the_maximum_of_a_general_eq1_curve_is_where_a_dense_grid_puts_it():
    # Z = 1.5, N = 2: dQ/dy = -B Z y^0.5 + (C / N) y^-0.5 = 0 at y* = C / (N B Z) = 0.5 mm, below 1 mm
    coefficients = (1.0, 2.0, 1.5, 3.0, 2.0)
    y_star, q_star = ic.curve_maximum(coefficients)
    assert y_star == pytest.approx(0.5, rel=1e-9)
    y = np.linspace(1e-6, 5.0, 200001)
    q = resistance_model(y, *coefficients)
    assert y_star == pytest.approx(y[np.argmax(q)], abs=1e-4)
    assert q_star == pytest.approx(q.max(), rel=1e-9)


def test_the_insitu_grid_ends_at_its_range_and_never_past_it():
    shipped = ic.insitu_curve()
    assert shipped["displacement_mm"].iloc[-1] == pytest.approx(ic.Y_MAX_MM) and len(shipped) == 61
    short = ic.insitu_curve(y_max_mm=1.0, step_mm=0.3)
    np.testing.assert_allclose(short["displacement_mm"], [0.0, 0.3, 0.6, 0.9])
    just = ic.insitu_curve(y_max_mm=0.9, step_mm=0.3)  # a whole number of steps: its end is kept
    np.testing.assert_allclose(just["displacement_mm"], [0.0, 0.3, 0.6, 0.9])
    np.testing.assert_allclose(short["resistance_kN"], resistance_model(short["displacement_mm"], *ic.MEASURED_FIT))


def test_the_laboratory_curve_names_its_stages_at_the_peak():
    curve = lc.lab_curve()
    assert list(curve.columns) == ["strain", "stress_MPa", "stage"]
    assert set(curve["stage"]) == {"pre_peak", "post_peak"}
    peak = lc.peak_strain()
    pre, post = curve[curve["stage"] == "pre_peak"], curve[curve["stage"] == "post_peak"]
    assert pre["strain"].max() == pytest.approx(peak) and (post["strain"] > peak).all()
    assert pre["stress_MPa"].max() == pytest.approx(lc.PEAK_STRESS_MPA, rel=1e-9)
    assert isinstance(curve, pd.DataFrame) and len(post) == 40
