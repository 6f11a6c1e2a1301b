"""The closed loop on the resistance test: an end-face friction hidden in smoke "measured" data is found.

The baseline is the push ``r`` of the session's smoke bed (conftest.py).
"""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from analysis.io import write_csv
from calibration import loop
from conftest import ROOT, SMOKE_BED_ARGS, SMOKE_PUSH_ARGS, _ok, requires_yade, run_yade

pytestmark = requires_yade
PUSH_MM = 2.0


def test_loop_names_the_end_face_friction_hidden_in_the_resistance(smoke_push, tmp_path):
    # "measured": the smoke resistance with the shoulder ballast's end-face friction on at K = 2.5,
    # which the loop is not told; it tries the three resistance mechanisms from the baseline.
    # --max-runs 0: the rerun candidates get their scan only (the rail load its probe, the uplift
    # restraint its 3-value grid), while the end faces, added without reruns, step to convergence.
    # the fixture's bed arguments without resolution=, which the loop sets itself (--resolution smoke)
    bed_args = [a for a in SMOKE_BED_ARGS if not a.startswith("resolution=")]
    # to 2 mm (the end faces mobilise over y_m = 1 mm): the loop's five pushes cost two thirds of 3 mm ones
    common = [f"cache_dir={smoke_push['root'] / 'cache'}", *bed_args, f"max_displacement_mm={PUSH_MM}"]
    # at the loop's screening rate, as its baseline and candidates (the loop adds it to its runs itself)
    assert SMOKE_PUSH_ARGS == (f"push_speed_m_s={loop.SCREENING_PUSH_SPEED_M_S}",)
    made = run_yade("yade_scripts/resistance.py", "resolution=smoke", f"results_dir={tmp_path / 'lab'}",
                    "run_name=hidden", "shoulder_pressure_coefficient=2.5", *SMOKE_PUSH_ARGS, *common, timeout=900)
    _ok(made)
    measured = tmp_path / "lab" / "resistance" / "hidden" / "series.csv"
    # the fixture's run r has exactly the loop's baseline parameters: it stands as the loop's baseline, cut
    # where the loop's pushes stop (the push is deterministic: its first 2 mm are those of a 2 mm push)
    base_dir = tmp_path / "results" / "resistance" / loop.EXPERIMENTS["resistance"].baseline[1]
    shutil.copytree(smoke_push["root"] / "resistance" / "r", base_dir)
    full = pd.read_csv(base_dir / "series.csv")
    stop = int(np.argmax(full["displacement_mm"].to_numpy() >= PUSH_MM))
    assert stop > 0, "the fixture's push reaches the loop's"
    write_csv(str(base_dir / "series.csv"), full.iloc[:stop + 1])
    out = subprocess.run([sys.executable, "-m", "calibration.loop", "--experiments", "resistance", "--resolution",
                          "smoke", "--results", str(tmp_path / "results"), "--measured", f"resistance={measured}",
                          "--jobs", "2", "--max-runs", "0", *[f"--set={c}" for c in common]],
                         capture_output=True, text=True, cwd=ROOT, timeout=1800)
    _ok(out)
    record = json.loads((tmp_path / "results" / "loop" / "resistance.json").read_text())
    assert {c["switch"] for c in record["candidates"]} == {"shoulder_pressure_coefficient", "rail_panel_load_kN",
                                                           "sleeper_uplift_stiffness_kN_mm"}
    assert record["switch"] == "shoulder_pressure_coefficient", record["candidates"]
    assert record["parameters"]["shoulder_pressure_coefficient"] == pytest.approx(2.5, rel=0.1)
    assert record["rmse_after"] <= 0.5 * record["rmse_before"]
    # The end faces change nothing in the simulation, so the loop adds them to the baseline without a
    # rerun; that must be exactly what the script gives when it runs with them on (the hidden run).
    shoulder_runs = [c for c in record["candidates"] if c["switch"] == "shoulder_pressure_coefficient"][0]["runs"]
    assert all(r["series"].startswith(os.path.join("loop", "derived")) for r in shoulder_runs[1:])
    base = pd.read_csv(base_dir / "series.csv")
    hidden = pd.read_csv(measured)
    n = min(len(base), len(hidden))
    added = loop.shoulder_end_faces_added(2.5, str(base_dir), base["displacement_mm"].to_numpy()[:n])
    assert np.allclose(base["displacement_mm"][:n], hidden["displacement_mm"][:n], atol=1e-9), "same push"
    assert np.allclose(base["resistance_kN"].to_numpy()[:n] + added, hidden["resistance_kN"][:n], rtol=0, atol=1e-6)  # CSV: 9 digits
    # what is left after the end faces is noise: no second stage
    assert len(record["stages"]) == 1, record["stopped_because"]
