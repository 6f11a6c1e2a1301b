"""lib/boundary.py's pure functions (no yade): the viscous-spring boundary's dashpots, springs and theory."""
import math

import pytest

from lib import boundary

D = 0.8  # the paper's wall damping


def test_shear_modulus_from_the_p_wave_modulus():
    # nu = 0.25: M = lambda + 2G with lambda = G, so G = M / 3
    assert boundary.shear_modulus_Pa(3e7, 0.25) == pytest.approx(1e7)
    assert boundary.shear_modulus_Pa(1e8, 0.0) == pytest.approx(0.5e8)  # nu = 0: M = 2G


def test_dashpot_is_damping_times_rho_vp_area():
    rho, modulus, area = 1900.0, 6e7, 0.02
    assert boundary.dashpot_N_s_m(rho, modulus, area, 1.0) == pytest.approx(math.sqrt(modulus * rho) * area)
    assert boundary.dashpot_N_s_m(rho, modulus, area, D) == pytest.approx(D * math.sqrt(modulus * rho) * area)


def test_spring_is_alpha_g_area_over_distance_and_refuses_a_boundary_at_the_load():
    g = boundary.shear_modulus_Pa(6e7)
    assert boundary.spring_N_m(6e7, 0.02, 0.5, 1.0) == pytest.approx(g * 0.02 / 0.5)
    assert boundary.spring_N_m(6e7, 0.02, 1.0, 0.5) == pytest.approx(0.5 * g * 0.02)
    for bad in (0.0, -1.0):
        with pytest.raises(ValueError, match="distance"):
            boundary.spring_N_m(6e7, 0.02, bad, 1.0)
    assert boundary.spring_N_m(6e7, 0.02, 1e-12, 1.0) > 0  # just inside the edge


def test_drag_viscosity_gives_the_sphere_its_dashpot():
    c, r = 350.0, 0.01
    assert 6 * math.pi * boundary.drag_nu_Pa_s(c, r) * r == pytest.approx(c)


def test_reflected_energy_ratio_limits():
    assert boundary.reflected_energy_ratio(1.0, 0.0) == 0.0  # the Lysmer dashpot matched to the medium
    assert boundary.reflected_energy_ratio(D, 0.0) == pytest.approx(((1 - D) / (1 + D)) ** 2)
    assert boundary.reflected_energy_ratio(0.0, 0.0) == 1.0  # a free end
    assert boundary.reflected_energy_ratio(D, 1e6) == pytest.approx(1.0, abs=1e-9)  # a rigid wall
    # the stiffer the spring (the larger q), the more it sends back
    ratios = [boundary.reflected_energy_ratio(D, q) for q in (0.0, 0.1, 0.5, 2.0)]
    assert ratios == sorted(ratios) and len(set(ratios)) == 4
    with pytest.raises(ValueError):
        boundary.reflected_energy_ratio(-0.1, 0.0)
    with pytest.raises(ValueError):
        boundary.reflected_energy_ratio(D, -0.1)


def test_pulse_theory_is_the_spectrum_weighted_reflection():
    # no spring: every frequency reflects the dashpot's share, so the pulse does
    for shape in boundary.PULSE_CYCLES:
        assert boundary.pulse_reflected_energy_ratio(D, 0.0, 30.0, 0.025, shape) == pytest.approx(((1 - D) / (1 + D)) ** 2)
    # a spring: above the dashpot's share, and rising with q; a half-sine (spectrum peaking at 0 Hz, where the
    # spring reflects all) sends back more than one whole period of the same duration
    low, high = (boundary.pulse_reflected_energy_ratio(D, q, 30.0, 0.025, "sine_cycle") for q in (0.3, 3.0))
    assert ((1 - D) / (1 + D)) ** 2 < low < high < 1
    assert boundary.pulse_reflected_energy_ratio(D, 0.3, 30.0, 0.025, "half_sine") > low
    for args in ((D, 0.3, 30.0, 0.0), (D, 0.3, 0.0, 0.025)):
        with pytest.raises(ValueError, match="> 0"):
            boundary.pulse_reflected_energy_ratio(*args)
    with pytest.raises(ValueError, match="shape"):
        boundary.pulse_reflected_energy_ratio(D, 0.3, 30.0, 0.025, "square")


def test_tributary_widths_share_the_wall_and_keep_the_order():
    x = [0.9, 0.1, 0.5]
    w = boundary.tributary_widths(x, 0.0, 1.0)
    assert sum(w) == pytest.approx(1.0)
    assert w == pytest.approx([0.1 + 0.2, 0.1 + 0.2, 0.2 + 0.2])  # half-way to the neighbours, ends to the bounds
    assert boundary.tributary_widths([], 0.0, 1.0) == []
    # a contact point just beyond the segment is clipped to it: the widths still sum to the segment
    assert sum(boundary.tributary_widths([-0.01, 0.5, 1.02], 0.0, 1.0)) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="high > low"):
        boundary.tributary_widths([0.5], 1.0, 1.0)


def test_drag_bins_hold_every_member_within_the_tolerance():
    tol = 0.01
    edge = (1 + tol) ** 2
    inside, outside = boundary.drag_bins([1.0, edge * (1 - 1e-9)], tol), boundary.drag_bins([1.0, edge * (1 + 1e-9)], tol)
    assert len(inside) == 1 and len(outside) == 2
    nus = [1.0, 1.003, 1.5, 1.52, 3.0, 0.9]
    bins = boundary.drag_bins(nus, tol)
    assert sorted(i for _, members in bins for i in members) == list(range(len(nus)))
    for nu, members in bins:
        for i in members:
            assert abs(nus[i] / nu - 1) <= tol + 1e-12


def test_the_dashpot_is_held_to_the_explicit_schemes_stable_range():
    m, dt = 0.05, 1e-5
    cap = boundary.DRAG_STABILITY * m / dt
    assert boundary.stable_dashpot_N_s_m(0.5 * cap, m, dt) == pytest.approx(0.5 * cap)  # inside: untouched
    assert boundary.stable_dashpot_N_s_m(3 * cap, m, dt) == pytest.approx(cap)  # outside: held
    assert boundary.DRAG_STABILITY < 2  # a drag alone is unstable at c dt / m >= 2
    for bad in ((1.0, 0.0, dt), (1.0, m, 0.0)):
        with pytest.raises(ValueError, match="> 0"):
            boundary.stable_dashpot_N_s_m(*bad)


# analysis/boundary.py: make pulse-reflection's summary of the pulses' results (files written here by hand)
import json  # noqa: E402

from analysis import boundary as pulses  # noqa: E402
from analysis.io import AnalysisInputError  # noqa: E402


def _pulse_files(folder, viscous_ratio=0.05, shape="sine_cycle"):
    for pulse, duration in (("long", 0.025), ("short", 0.0009)):
        for kind, ratio in (("rigid", 0.99), ("bands", 0.5), ("viscous_spring", viscous_ratio)):
            run = {"reflection_ratio": ratio, "pulse_duration_s": duration, "parameters": {"pulse_shape": shape},
                   "viscous_spring": None, "theory_reflection_ratio": None}
            if kind == "viscous_spring":
                run["viscous_spring"] = {"walls": {"bottom": {"lysmer_share": 1.0, "q_at_30Hz": 0.3}}}
                run["theory_reflection_ratio"] = 0.04
            (folder / f"{pulse}-{kind}.json").write_text(json.dumps(run))


def test_pulse_summary_sets_each_boundary_beside_the_others_and_its_bound(tmp_path):
    _pulse_files(tmp_path)
    result = pulses.pulse_summary(tmp_path)
    assert result["by_pulse"]["long"]["frequency_hz"] == pytest.approx(40.0)
    assert result["by_pulse"]["short"]["rigid"]["reflection_ratio"] == 0.99
    assert result["by_pulse"]["short"]["viscous_spring"]["theory_reflection_ratio"] == 0.04
    assert result["viscous_spring_within_bound"] is True


@pytest.mark.parametrize("ratio, within", [(pulses.REFLECTION_BOUND, True), (pulses.REFLECTION_BOUND * (1 + 1e-9), False)])
def test_pulse_summary_bound_at_its_edge(tmp_path, ratio, within):
    _pulse_files(tmp_path, viscous_ratio=ratio)
    assert pulses.pulse_summary(tmp_path)["viscous_spring_within_bound"] is within


def test_pulse_summary_refuses_what_is_not_the_checks_runs(tmp_path):
    _pulse_files(tmp_path)
    (tmp_path / "short-bands.json").unlink()
    with pytest.raises(AnalysisInputError, match="short-bands.json: missing"):
        pulses.pulse_summary(tmp_path)
    _pulse_files(tmp_path, shape="half_sine")
    with pytest.raises(AnalysisInputError, match="sine_cycle"):
        pulses.pulse_summary(tmp_path)
    _pulse_files(tmp_path)
    (tmp_path / "long-rigid.json").write_text((tmp_path / "long-viscous_spring.json").read_text())
    with pytest.raises(AnalysisInputError, match="not 'rigid'"):
        pulses.pulse_summary(tmp_path)
    (tmp_path / "long-rigid.json").write_text("{")
    with pytest.raises(AnalysisInputError, match="not JSON"):
        pulses.pulse_summary(tmp_path)
    (tmp_path / "long-rigid.json").write_text("{}")
    with pytest.raises(AnalysisInputError, match="reflection_ratio"):
        pulses.pulse_summary(tmp_path)
