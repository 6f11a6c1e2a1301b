"""The biaxial test's angles at their edges (analysis/biaxial.py, no yade): the stress and strain limits of
the formulas, the windows' ends, sparse and short records, a run's series.csv, the sweep's summary and the
two commands in-process. tests/test_biaxial.py has the formulas on ordinary curves and the yade runs.
"""
import json
import math
import re

import numpy as np
import pandas as pd
import pytest

from analysis import biaxial as ab
from analysis.cli import main
from analysis.io import AnalysisInputError


# ---- the friction and dilatancy angles at their limits ----------------------------------------------------

def test_the_friction_angle_of_a_scalar_is_a_float_and_of_an_array_an_array():
    one = ab.friction_angle_deg(90.0, 30.0)
    assert type(one) is float and one == pytest.approx(30.0)
    many = ab.friction_angle_deg([90.0, 30.0], [30.0, 30.0])
    assert isinstance(many, np.ndarray) and many.shape == (2,) and many == pytest.approx([30.0, 0.0])


def test_a_minor_stress_of_zero_or_a_sum_of_zero_is_refused_and_small_positive_ones_are_not():
    message = r"^friction angle: sigma3 and sigma1 \+ sigma3 must be positive \(compression\)$"
    for s1, s3 in ((10.0, 0.0), (-3.0, 3.0), (10.0, -1.0), ([10.0, 10.0], [30.0, 0.0])):
        with pytest.raises(AnalysisInputError, match=message):
            ab.friction_angle_deg(s1, s3)
    # below 1 in any unit: sigma3 = 0.5, and a sum of 0.5 (sigma1 below sigma3: a negative angle)
    assert ab.friction_angle_deg(1.5, 0.5) == pytest.approx(30.0)
    assert ab.friction_angle_deg(0.2, 0.3) == pytest.approx(math.degrees(math.asin(-0.1 / 0.5)))


def test_a_major_stress_in_tension_beyond_the_minor_clips_to_minus_90():
    # (s1 - s3) / (s1 + s3) = -4 / 2: beyond -1, the angle of a sample pulled apart along its axis
    assert ab.friction_angle_deg(-1.0, 3.0) == -90.0


def test_dilatancy_rates_beyond_the_plane_strain_limits_clip_to_90_degrees():
    # -r / (2 - r) is -3 at r = 1.5 and +3 at r = 3: beyond what a sine can be
    assert ab.dilatancy_angle_deg(1.5) == -90.0
    assert ab.dilatancy_angle_deg(3.0) == 90.0
    angles = ab.dilatancy_angle_deg([0.0, 1.5, 3.0])
    assert isinstance(angles, np.ndarray) and list(angles) == [0.0, -90.0, 90.0]
    assert type(ab.dilatancy_angle_deg(-1)) is float


# ---- the inertial number -----------------------------------------------------------------------------------

def test_the_inertial_number_takes_the_rates_size_and_refuses_a_zero_input_naming_them():
    assert ab.inertial_number(-0.05, 0.04, 2500.0, 1e4) == pytest.approx(0.05 * 0.04 * 0.5)
    message = r"^inertial number: d50, density and pressure must be positive$"
    for args in ((0.05, 0.0, 2500.0, 1e4), (0.05, 0.04, 0.0, 1e4), (0.05, 0.04, 2500.0, 0.0),
                 (0.05, -0.04, 2500.0, 1e4)):
        with pytest.raises(AnalysisInputError, match=message):
            ab.inertial_number(*args)
    # small positive inputs are inputs: 1 mm stones, 0.5 kg/m^3 ... in any consistent units
    assert ab.inertial_number(1.0, 0.5, 0.5, 0.5) == pytest.approx(0.5)


# ---- the records' checks -------------------------------------------------------------------------------

def test_three_samples_are_a_record_and_two_are_not():
    strain, angle = [0.0, 0.001, 0.002], [10.0, 30.0, 20.0]
    assert ab.peak_angle(strain, angle, window=0) == {"peak_friction_angle_deg": 30.0, "axial_strain_at_peak": 0.001}
    with pytest.raises(AnalysisInputError, match=r"^biaxial: too few samples \(2\); need at least 3$"):
        ab.peak_angle(strain[:2], angle[:2])


def test_a_record_names_its_columns_when_it_is_not_one():
    with pytest.raises(AnalysisInputError, match=r"^biaxial: axial_strain and friction_angle_deg must be 1-D"):
        ab.peak_angle([0.0, 0.1, 0.2], [1.0, 2.0])
    with pytest.raises(AnalysisInputError, match=r"^biaxial: volumetric_strain contains NaN"):
        ab.max_dilatancy([0.0, 0.1, 0.2], [0.0, float("nan"), 0.0], window=0.1)
    with pytest.raises(AnalysisInputError, match=r"^biaxial: friction_angle_deg contains NaN or infinite values "
                                                 r"\(1 of 3 samples\)$"):
        ab.angle_at([0.0, 0.1, 0.2], [1.0, float("inf"), 2.0])


def test_a_strain_that_stands_still_is_refused():
    with pytest.raises(AnalysisInputError, match=r"^biaxial: axial_strain must increase from sample to sample$"):
        ab.peak_angle([0.0, 0.01, 0.01, 0.02], [1.0, 2.0, 3.0, 4.0])


# ---- the running mean and the peak ----------------------------------------------------------------------

def test_the_running_mean_includes_the_samples_at_both_ends_of_its_window():
    # strains 0, 1/4, ..., 1 and a window of 1/2: each sample's mean takes the samples up to 1/4 either side
    strain = np.arange(5) / 4
    values = np.array([0.0, 4.0, 8.0, 16.0, 32.0])
    assert ab.running_mean(strain, values, 0.5) == pytest.approx([2.0, 4.0, 28 / 3, 56 / 3, 24.0])
    assert ab.running_mean([0.3], [7.0], 0.5) == pytest.approx([7.0]), "one sample is its own mean"
    with pytest.raises(AnalysisInputError, match=r"^biaxial: values contains NaN or infinite values"):
        ab.running_mean(strain, [0.0, 1.0, float("nan"), 2.0, 3.0], 0.5)


def test_the_peak_is_of_the_running_mean_at_the_default_window():
    # one spike two samples wide at a sample spacing of 1/9 of the window (9 samples in a mean): the mean
    # damps it to 2/9 of its height
    step = ab.PEAK_WINDOW / 9
    strain = np.arange(41) * step
    angle = np.full(41, 30.0)
    angle[20:22] = 39.0
    peak = ab.peak_angle(strain, angle)
    assert peak["peak_friction_angle_deg"] == pytest.approx(30.0 + 9.0 * 2 / 9)
    assert strain[16] <= peak["axial_strain_at_peak"] <= strain[25]
    assert ab.peak_angle(strain, angle, window=0)["peak_friction_angle_deg"] == 39.0


# ---- the angle at a strain --------------------------------------------------------------------------------

def test_the_angle_at_a_strain_is_the_mean_over_its_window_ends_included():
    strain = [0.0, 0.25, 0.375, 0.5, 0.625, 0.75, 1.0]
    angle = [0.0, 50.0, 1.0, 2.0, 6.0, 70.0, 100.0]
    assert ab.angle_at(strain, angle, at=0.5, window=0.25) == pytest.approx(3.0)


def test_with_no_sample_in_the_window_the_angle_is_interpolated():
    strain, angle = [0.0, 0.05, 0.2], [0.0, 10.0, 40.0]
    assert ab.angle_at(strain, angle) == pytest.approx(20.0)  # at 10 %: a third of the way from 5 % to 20 %


def test_a_record_reaching_just_the_windows_start_or_starting_at_the_strain_is_enough():
    # ends at the window's start (3/8 for 1/2 +- 1/8): that one sample is the angle
    assert ab.angle_at([0.0, 0.25, 0.375], [1.0, 2.0, 3.0], at=0.5, window=0.25) == pytest.approx(3.0)
    # starts at the strain asked
    assert ab.angle_at([0.5, 0.625, 0.75], [4.0, 5.0, 6.0], at=0.5, window=0.25) == pytest.approx(4.5)


def test_a_record_short_of_the_window_or_starting_past_the_strain_names_its_span():
    with pytest.raises(AnalysisInputError, match=r"^biaxial: the record spans axial strain 0\.0000-0\.0890, not 0\.1$"):
        ab.angle_at([0.0, 0.08, 0.089], [1.0, 2.0, 3.0])
    # a record whose next-to-last sample is short of the window is still read by its last
    assert ab.angle_at([0.0, 0.05, 0.095], [1.0, 2.0, 3.0]) == pytest.approx(3.0)
    with pytest.raises(AnalysisInputError, match=r"^biaxial: the record spans axial strain 0\.1010-0\.3000, not 0\.1$"):
        ab.angle_at([0.101, 0.2, 0.3], [1.0, 2.0, 3.0])
    # the second sample past the strain but the first before it: read
    assert ab.angle_at([0.095, 0.2, 0.3], [1.0, 2.0, 3.0]) == pytest.approx(1.0)


# ---- the largest dilation rate ----------------------------------------------------------------------------

def test_a_window_as_long_as_the_record_is_one_fit_over_all_of_it():
    # strains 1/4 to 5/4 (a span of 1), a window of 1: the middle sample is the only centre, all five in its fit
    strain = 0.25 + np.arange(5) / 4
    volumetric = np.array([0.0, -0.1, -0.3, -0.4, -0.8])
    slope = np.polyfit(strain, volumetric, 1)[0]
    assert slope == pytest.approx(-0.76) and np.polyfit(strain[1:4], volumetric[1:4], 1)[0] == pytest.approx(-0.6)
    out = ab.max_dilatancy(strain, volumetric, window=1.0)
    assert out == {"dilation_rate": pytest.approx(-slope), "dilatancy_angle_deg": pytest.approx(
        ab.dilatancy_angle_deg(slope)), "axial_strain_at_max_dilation": 0.75}
    with pytest.raises(AnalysisInputError, match=r"^biaxial: the record spans 1\.0000 of axial strain, less than "
                                                 r"the dilatancy window 1\.25$"):
        ab.max_dilatancy(strain, volumetric, window=1.25)


def test_three_samples_in_a_full_window_are_a_fit_and_fewer_are_not():
    strain = [0.0, 0.5, 1.0]
    assert ab.max_dilatancy(strain, [0.0, -0.5, -1.0], window=1.0)["dilation_rate"] == pytest.approx(1.0)
    with pytest.raises(AnalysisInputError,
                       match=r"^biaxial: fewer than 3 samples in every 0\.2 window of axial strain$"):
        ab.max_dilatancy([0.0, 0.1, 0.5, 0.9, 1.0], [0.0, 0.1, 0.2, 0.3, 0.4], window=0.2)


def test_the_steepest_window_wins_and_a_sample_is_a_centre_only_with_a_full_window():
    # constant volume, then dilating at 2 over the second half: every full window there has rate 2, those
    # across the kink less
    strain = np.arange(0, 17) / 16
    volumetric = np.where(strain <= 0.5, 0.0, -2.0 * (strain - 0.5))
    out = ab.max_dilatancy(strain, volumetric, window=0.25)
    assert out["dilation_rate"] == pytest.approx(2.0)
    assert 0.625 <= out["axial_strain_at_max_dilation"] <= 0.875
    assert out["dilatancy_angle_deg"] == pytest.approx(math.degrees(math.asin(2.0 / 4.0)))
    # contracting ever faster: the first full window, a half window past the start, is the least contracting
    contracting = ab.max_dilatancy(strain, 0.3 * strain ** 2, window=0.25)
    assert contracting["axial_strain_at_max_dilation"] == 0.125
    assert contracting["dilation_rate"] == pytest.approx(-0.3 * 2 * 0.125)


# ---- one test's angles and its series.csv ------------------------------------------------------------------

def _curve():
    # strains on a binary grid (k / 1024) that a CSV file carries exactly, none on a window's end
    strain = np.arange(155) / 1024
    angle = 32.0 + 12.0 * np.exp(-((strain - 0.03) / 0.01) ** 2)
    volumetric = 0.2 * strain - 5.0 * strain ** 2  # contracting, then dilating ever faster
    return strain, angle, volumetric


def test_a_tests_angles_are_its_peak_its_angle_at_10_percent_and_its_dilatancy():
    strain, angle, volumetric = _curve()
    out = ab.angles(strain, angle, volumetric)
    assert out == {**ab.peak_angle(strain, angle), "friction_angle_at_10pct_deg": ab.angle_at(strain, angle, 0.10),
                   **ab.max_dilatancy(strain, volumetric)}
    # the last full window dilates fastest: its slope is the curve's slope at its centre
    centre = out["axial_strain_at_max_dilation"]
    assert centre == strain[strain + ab.DILATANCY_WINDOW / 2 <= strain[-1]][-1]
    assert out["dilation_rate"] == pytest.approx(10.0 * centre - 0.2)
    at_5 = ab.angles(strain, angle, volumetric, at=0.05)
    assert at_5["friction_angle_at_0.05_deg"] == ab.angle_at(strain, angle, 0.05)
    assert "friction_angle_at_10pct_deg" not in at_5


def _series(tmp_path):
    strain, angle, volumetric = _curve()
    path = tmp_path / "series.csv"
    pd.DataFrame({"time_s": strain * 10, "axial_strain": strain, "friction_angle_deg": angle,
                  "volumetric_strain": volumetric}).to_csv(path, index=False)
    return path


def test_a_series_files_angles_and_the_command_that_prints_them(tmp_path, capsys):
    path = _series(tmp_path)
    strain, angle, volumetric = _curve()
    expected = ab.angles(strain, angle, volumetric)
    assert ab.series_angles(str(path)) == pytest.approx(expected)
    assert main(["biaxial-angles", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == pytest.approx(expected)
    assert main(["biaxial-angles", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"{'peak_friction_angle_deg':>24}: {expected['peak_friction_angle_deg']:.6g}"


def test_a_series_file_of_two_rows_or_without_a_column_is_refused_by_name(tmp_path, capsys):
    path = tmp_path / "series.csv"
    pd.DataFrame({"axial_strain": [0.0, 0.1], "friction_angle_deg": [1.0, 2.0],
                  "volumetric_strain": [0.0, 0.0]}).to_csv(path, index=False)
    with pytest.raises(AnalysisInputError, match="^" + re.escape(f"{path}: 2 finite rows in ") + ".*need 3$"):
        ab.series_angles(str(path))
    pd.DataFrame({"axial_strain": [0.0, 0.1, 0.2], "friction_angle_deg": [1.0, 2.0, 3.0]}).to_csv(path, index=False)
    assert main(["biaxial-angles", str(path)]) == 2
    assert "volumetric_strain" in capsys.readouterr().err


# ---- the sweep's summary -------------------------------------------------------------------------------

def _run(kpa, peak, resolution="default"):
    return {"confining_kPa": kpa, "peak_friction_angle_deg": peak, "friction_angle_at_10pct_deg": peak - 6.0,
            "dilatancy_angle_deg": peak / 4, "inertial_number": kpa * 1e-5, "rolling_resistance": kpa / 300,
            "resolution": resolution, "other": "not summarised"}


def test_the_sweep_summary_orders_the_runs_by_confinement_not_by_name_and_keeps_each_ones_numbers():
    # run names in the opposite order to their confinements
    out = ab.confinement_summary({"a_high": _run(90.0, 44.0), "b_mid": _run(30.0, 46.0), "c_low": _run(10.0, 48.0)})
    assert list(out["by_confinement_kPa"]) == ["10", "30", "90"]
    assert out["by_confinement_kPa"]["30"] == {"peak_friction_angle_deg": 46.0, "friction_angle_at_10pct_deg": 40.0,
                                               "dilatancy_angle_deg": 11.5, "inertial_number": 30.0 * 1e-5,
                                               "rolling_resistance": 0.1, "run": "b_mid"}
    assert out["resolution"] == "default"
    assert set(out) == {"by_confinement_kPa", "resolution"}


def test_a_sweep_of_mixed_resolutions_lists_them_and_confinements_are_keyed_as_written():
    out = ab.confinement_summary({"x": _run(12.5, 40.0, "smoke"), "y": _run(100.0, 41.0, "default")})
    assert out["resolution"] == ["default", "smoke"]
    assert list(out["by_confinement_kPa"]) == ["12.5", "100"]
    with pytest.raises(AnalysisInputError, match=r"^biaxial: runs 'x' and 'y' have the same confinement 10 kPa$"):
        ab.confinement_summary({"x": _run(10.0, 40.0), "y": _run(10, 41.0)})


def test_the_summary_command_writes_and_prints_the_sweeps_summary(tmp_path, capsys):
    for name, kpa in (("c30", 30.0), ("c10", 10.0)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "summary.json").write_text(json.dumps(_run(kpa, 40.0 + kpa / 10)))
    out = tmp_path / "summary.json"
    assert main(["summarize-biaxial", str(tmp_path), "--runs", "c30", "c10", "--out", str(out), "--json"]) == 0
    written = json.loads(out.read_text())
    assert written == ab.confinement_summary({"c30": _run(30.0, 43.0), "c10": _run(10.0, 41.0)})
    assert json.loads(capsys.readouterr().out) == written


def test_a_record_at_constant_volume_has_no_dilation_at_its_first_full_window():
    # every window's slope is exactly 0: the rate is 0, the angle 0, and the strain reported the first centre
    strain = np.arange(17) / 16
    out = ab.max_dilatancy(strain, np.zeros(17), window=0.25)
    assert out == {"dilation_rate": 0.0, "dilatancy_angle_deg": 0.0, "axial_strain_at_max_dilation": 0.125}
