"""The synthesized sleeper load's own record of how it was made (loads/synth.py synthesize_sleeper_load, no yade):
every train and track constant in its metadata read from the objects it was built from, the Eisenmann factors
recomputed from the speed, a train long enough to fill the record, a custom consist, and each refused input
named. A SYNTHESIZED file is only as good as its provenance: these are the lines a user reads to rebuild it.
"""
import dataclasses

import numpy as np
import pytest

from loads import synth
from loads.irregularity import LOW_DISTURBANCE
from loads.track import TrackSpec

SHORT = dict(duration_s=0.4, sample_rate_Hz=1000.0)


def test_the_metadata_hold_the_trains_and_the_tracks_constants():
    spec, track = synth.TRAINS["freight"], TrackSpec()
    h = synth.synthesize_sleeper_load(120.0, train="freight", seed=7, lead_in_m=3.0, **SHORT)
    m = h.metadata
    assert m["data_kind"] == "synthesized" and m["seed"] == "7" and m["speed_kmh"] == "120.0"
    assert m["source"].startswith("loads.synth (this package): model stand-in for the paper's unpublished measured ")
    assert "'vertical load data.txt' (Sec. 3.4); see loads/README.md" in m["source"]
    assert m["model"].startswith("sleeper force = -sum over wheels and both rails of a*Q_i*beta/2*exp(-beta|x|)")
    assert m["model"].endswith("(Zimmermann); Q_i = P + sleeper-passing + irregularity force through a "
                               "wheel/Hertz/lumped-track receptance")
    assert (m["train"], m["train_notes"]) == (spec.name, spec.notes)
    for key in ("axle_load_t", "car_length_m", "bogie_centre_distance_m", "wheelbase_m", "wheel_diameter_m",
                "unsprung_mass_per_wheel_kg"):
        assert m[key] == repr(getattr(spec, key)), key
    # the static wheel load: half the axle's weight, in kN
    assert m["static_wheel_load_kN"] == f"{spec.axle_load_t * 9.81 / 2:.4f}"
    assert m["lead_in_m"] == "3.0" and m["sleeper_spacing_m"] == repr(track.sleeper_spacing_m)
    assert m["beta_per_m"] == f"{track.beta_per_m:.6g}"
    assert m["characteristic_length_m"] == f"{1 / track.beta_per_m:.6g}"
    assert m["track_modulus_Pa"] == f"{track.track_modulus_Pa:.4g}"
    assert m["rail"] == f"CHN60, E = {track.E_Pa:.4g} Pa, I = {track.I_m4:.4g} m^4, {track.rail_mass_kg_per_m:g} kg/m"
    assert m["sleeper_passing"] == "on" and m["irregularity"] == "on" and m["independent_wheel_sections"] == "True"
    assert m["irregularity_force_scaling"] == "eisenmann"
    assert f"A_v={LOW_DISTURBANCE.A_v:.4g} m rad" in m["irregularity_spectrum"]


@pytest.mark.parametrize("speed", [60.0, 80.0, 160.0])
def test_the_eisenmann_factors_in_the_metadata_follow_the_speed(speed):
    m = synth.synthesize_sleeper_load(speed, delta=0.2, **SHORT).metadata
    eta = 1.0 if speed <= 60.0 else 1.0 + (speed - 60.0) / 140.0
    assert m["eisenmann_delta"] == "0.2"
    assert m["eisenmann_eta"] == f"{eta:.6g}" and m["eisenmann_phi_t3"] == f"{1 + 3 * 0.2 * eta:.6g}"


def test_the_physical_scaling_records_no_eisenmann_factor():
    m = synth.synthesize_sleeper_load(120.0, scaling="physical", **SHORT).metadata
    assert m["irregularity_force_scaling"] == "physical"
    assert not {"dynamic_factor", "eisenmann_delta", "eisenmann_eta", "eisenmann_phi_t3"} & set(m)


@pytest.mark.parametrize("speed, duration", [(80.0, 0.4), (160.0, 2.0), (200.0, 1.0)])
def test_the_default_train_fills_the_record(speed, duration):
    # enough cars that the last axle is still more than the cut-off distance (10 / beta) before the sleeper
    # when the record ends: the train does not end inside the record. The count is recorded.
    spec, track = synth.TRAINS["passenger"], TrackSpec()
    h = synth.synthesize_sleeper_load(speed, duration_s=duration, sample_rate_Hz=500.0, include_irregularity=False)
    n_cars = int(h.metadata["n_cars"])
    offsets = spec.axle_offsets_m(n_cars)
    assert h.metadata["n_axles"] == str(offsets.size) == str(4 * n_cars)
    x_cut = 10.0 / track.beta_per_m
    last_axle_at_end = speed / 3.6 * duration - 5.0 - offsets[-1]
    assert last_axle_at_end < -x_cut


def test_a_train_given_as_a_spec_is_used_as_given():
    light = dataclasses.replace(synth.TRAINS["passenger"], name="light", axle_load_t=5.0)
    quasi = dict(include_irregularity=False, include_sleeper_passing=False, **SHORT)
    h_light = synth.synthesize_sleeper_load(80.0, train=light, **quasi)
    h_std = synth.synthesize_sleeper_load(80.0, train="passenger", **quasi)
    assert h_light.metadata["train"] == "light" and h_light.metadata["axle_load_t"] == "5.0"
    # the quasi-static load scales with the axle load
    ratio = 5.0 / synth.TRAINS["passenger"].axle_load_t
    np.testing.assert_allclose(h_light.force_kN, ratio * h_std.force_kN, atol=2e-4)


def test_a_custom_consist_is_recorded_as_custom_and_sorted():
    h = synth.synthesize_sleeper_load(80.0, axle_offsets_m=[[2.5], [0.0]], include_irregularity=False, **SHORT)
    assert h.metadata["n_cars"] == "custom" and h.metadata["n_axles"] == "2"


@pytest.mark.parametrize("offsets", [[], [1.0, 3.0], [0.0, float("nan")], [0.0, float("inf")]])
def test_a_custom_consist_that_does_not_start_at_zero_or_is_not_finite_is_refused(offsets):
    with pytest.raises(ValueError) as error:
        synth.synthesize_sleeper_load(80.0, axle_offsets_m=offsets, **SHORT)
    assert str(error.value) == "axle_offsets_m must be finite, non-empty and start at 0"


@pytest.mark.parametrize("name", ["speed_kmh", "duration_s", "sample_rate_Hz"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_a_speed_duration_or_rate_that_is_not_a_positive_number_is_refused_by_name(name, bad):
    args = {"speed_kmh": 80.0, **SHORT, name: bad}
    with pytest.raises(ValueError) as error:
        synth.synthesize_sleeper_load(**args)
    assert str(error.value) == f"{name} must be a positive number, got {bad!r}"


def test_wheels_reading_one_stretch_of_profile_are_recorded_so():
    # every wheel on the same stretch of the irregularity profile (no random shift per wheel)
    h = synth.synthesize_sleeper_load(80.0, independent_wheel_sections=False, **SHORT)
    assert h.metadata["independent_wheel_sections"] == "False"
    assert np.all(np.isfinite(h.force_kN)) and h.force_kN.min() < 0
