"""The track model's ballast dashpot switch on the shared smoke bed, against the baseline track run ``t``."""
import json

import numpy as np
import pandas as pd

from conftest import _ok, requires_yade, run_yade

pytestmark = requires_yade


def test_ballast_dashpots_switch_reforms_the_contacts_and_changes_the_response(smoke_track):
    _ok(run_yade("yade_scripts/track.py", *smoke_track["common"], f"results_dir={smoke_track['root']}", "run_name=tv", "cycles=1", "ballast_viscous_damping=0.3",
                 timeout=900))
    base = json.loads((smoke_track["root"] / "track" / "t" / "summary.json").read_text())
    damped = json.loads((smoke_track["root"] / "track" / "tv" / "summary.json").read_text())
    v = damped["ballast_viscous_damping"]
    assert base["ballast_viscous_damping"]["ballast_contacts"] == 0, "off in the baseline"
    assert v["ballast_contacts"] > damped["n_ballast"], "every ballast contact re-formed (a few per clump)"
    assert v["shear_forces_carried"] >= 0.99 * v["ballast_contacts"], "the settled bed keeps its shear forces"
    assert damped["dt_s"] < base["dt_s"], "a dashpot lowers the stable timestep"
    a = pd.read_csv(smoke_track["root"] / "track" / "t" / "series.csv")["sleeper_displacement_mm"].to_numpy()
    b = pd.read_csv(smoke_track["root"] / "track" / "tv" / "series.csv")["sleeper_displacement_mm"].to_numpy()
    n = min(len(a), len(b))
    assert np.max(np.abs(a[:n] - b[:n])) > 0.05, "the dashpots change the sleeper's response (mm)"
