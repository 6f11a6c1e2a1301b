"""The closed loop (calibration/loop.py) and the mechanisms it switches on.

Model level (under yade): "measured" data are made by the smoke specimen with
the mortar's shear creep switched on at a viscosity the loop is not told; the
loop, started from the baseline, must name that mechanism and at least halve
the RMSE (issue 6). The shoulder end-face element is checked against its own
integral and its physics without yade.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from calibration import loop
from conftest import ROOT, _ok, requires_yade, run_yade
from lib import bed_ranges, shoulder

GAMMA = 1750 * 9.81
SECTION = dict(top_width_m=0.20, bottom_width_m=0.32, height_m=0.23, buried_depth_m=0.185)


def test_end_face_normal_force_is_the_integral_of_the_earth_pressure():
    heap = 0.15
    exposed = SECTION["height_m"] - SECTION["buried_depth_m"]
    d = np.linspace(heap - exposed, heap + SECTION["buried_depth_m"], 20001)
    width = SECTION["top_width_m"] + (SECTION["bottom_width_m"] - SECTION["top_width_m"]) * (d - d[0]) / SECTION["height_m"]
    expected = 2.0 * GAMMA * np.trapz(d * width, d)  # K = 2
    assert shoulder.end_face_normal_force_N(2.0, GAMMA, heap_m=heap, **SECTION) == pytest.approx(expected, rel=1e-6)


def test_end_face_resistance_is_mobilised_and_scales_with_K():
    y = np.array([0.0, 0.5, 1.0, 3.0, 6.0])
    f1 = shoulder.end_face_resistance_kN(y, 1.0, 0.7, GAMMA, **SECTION)
    f3 = shoulder.end_face_resistance_kN(y, 3.0, 0.7, GAMMA, **SECTION)
    assert f1[0] == 0.0 and np.all(np.diff(f1) > 0), "zero at rest, growing with slip"
    assert f3 == pytest.approx(3 * f1)
    full = 2 * 0.7 * shoulder.end_face_normal_force_N(1.0, GAMMA, **SECTION) / 1e3
    assert f1[-1] == pytest.approx(full, rel=1e-4), "fully mobilised after a few y_m"
    assert np.all(shoulder.end_face_resistance_kN(y, 0.0, 0.7, GAMMA, **SECTION) == 0), "K = 0 is the baseline"
    # a higher shoulder heap presses harder
    assert shoulder.end_face_normal_force_N(1.0, GAMMA, heap_m=0.3, **SECTION) > \
        shoulder.end_face_normal_force_N(1.0, GAMMA, heap_m=0.15, **SECTION)


@pytest.mark.parametrize("kwargs", [dict(pressure_coefficient=-1.0), dict(unit_weight_N_m3=0.0)])
def test_end_face_rejects_unphysical_input(kwargs):
    args = dict(pressure_coefficient=1.0, unit_weight_N_m3=GAMMA, **SECTION)
    args.update(kwargs)
    with pytest.raises(ValueError):
        shoulder.end_face_normal_force_N(**args)


def test_switch_catalogue_is_consistent():
    for name, exp in loop.EXPERIMENTS.items():
        for switch in exp.switches:
            s = loop.SWITCHES[switch]
            lo, hi = s.bounds
            assert lo <= s.probe <= hi and all(lo <= v <= hi for v in s.grid), switch
            assert s.from_u(s.to_u(s.probe)) == pytest.approx(s.probe)
            assert s.to_u(0) == 0.0, "0 is the switch off, in both parameterisations"


def test_bad_measured_argument_is_refused_before_any_run(tmp_path):
    out = subprocess.run([sys.executable, "-m", "calibration.loop", "--results", str(tmp_path),
                          "--measured", "specimen=/no/such.csv"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2 and "no such file" in out.stderr
    out = subprocess.run([sys.executable, "-m", "calibration.loop", "--results", str(tmp_path),
                          "--measured", "bridge=x.csv"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2 and "EXPERIMENT=CSV" in out.stderr
    assert not (tmp_path / "specimen").exists(), "nothing ran"


@requires_yade
def test_loop_finds_an_undeclared_rate_effect_in_the_specimen(tmp_path):
    # "measured": the smoke specimen with shear creep at eta = 500 N s/m (off the loop's scan grid).
    made = run_yade("yade_scripts/specimen.py", "resolution=smoke", f"results_dir={tmp_path / 'lab'}",
                    "run_name=hidden", "bond_viscosity=500.0", timeout=600)
    _ok(made)
    measured = tmp_path / "lab" / "specimen" / "hidden" / "series.csv"
    out = subprocess.run([sys.executable, "-m", "calibration.loop", "--experiments", "specimen", "--resolution",
                          "smoke", "--results", str(tmp_path / "results"), "--measured", f"specimen={measured}",
                          "--jobs", "2", "--max-runs", "2"],
                         capture_output=True, text=True, cwd=ROOT, timeout=1500)
    _ok(out)
    record = json.loads((tmp_path / "results" / "loop" / "specimen.json").read_text())
    summary = json.loads((tmp_path / "results" / "loop" / "summary.json").read_text())
    assert summary["specimen"]["switch"] == record["switch"]
    assert record["switch"] == "bond_viscosity"
    assert record["mechanism"] == "loading-rate dependence of the asphalt mortar"
    assert record["rmse_after"] <= 0.5 * record["rmse_before"], (record["rmse_before"], record["rmse_after"])
    assert record["r2_after"] > record["r2_before"]
    assert os.path.getsize(tmp_path / "results" / "loop" / "specimen.png") > 10000
    # every run is on record, the baseline first
    runs = record["candidates"][0]["runs"]
    assert runs[0]["series"] == "baseline" and len(runs) >= 3


def test_uplift_restraint_is_linear_up_to_the_panel_weight():
    cap = bed_ranges.UPLIFT_RESTRAINT_CAP_KN
    assert bed_ranges.uplift_restraint_kN(0.01, 300.0) == pytest.approx(3.0), "kN = kN/mm x mm"
    assert bed_ranges.uplift_restraint_kN(1.0, 300.0) == cap
    assert bed_ranges.uplift_restraint_kN(-1.0, 300.0) == -cap
    assert bed_ranges.uplift_restraint_kN(0.5, 0.0) == 0.0
