"""The bed's absorbing band (lib.bed.lysmer_drag_nu) against a rigid wall: a pulse in a bonded column, under yade.

yade_scripts/pulse_reflection.py sends a half-sine compression pulse down a plane
column of bonded spheres on a square lattice and measures the kinetic energy of
the pulse in a window before and after it meets the bottom boundary. The bounds
below come from physics (energy conservation, the impedance-mismatch reflection
of a dashpot), not from a run.
"""
import json

import pytest

from analysis import layout
from conftest import requires_yade, run_yade
from lib import boundary

pytestmark = requires_yade
SCRIPT = "yade_scripts/pulse_reflection.py"
PAPER_DAMPING = 0.8


def pulse(folder, name, *extra):
    out_json = folder / f"{name}.json"
    out = run_yade(SCRIPT, f"out_json={out_json}", *extra)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "pulse_reflection:" in out.stdout
    return json.loads(out_json.read_text())


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pulse")
    return {d: pulse(folder, f"wall-{d}", f"boundary_damping={d}") for d in (0.0, 0.4, PAPER_DAMPING)}


def test_rigid_wall_sends_the_pulse_back_whole(runs):
    rigid = runs[0.0]
    assert rigid["band_spheres"] == 0 and rigid["nu_Pa_s"] == 0
    # Nothing dissipates (damping=0, elastic bonds, leapfrog conserves energy to O(dt^2)): the
    # returning pulse carries the incident energy; only the lattice's dispersion spreads it a
    # little, so a sliver is outside the window when its energy peaks.
    assert rigid["reflection_ratio"] > 0.9
    assert rigid["reflection_ratio_integral"] == pytest.approx(1.0, abs=0.05)


def test_measured_wave_speed_is_the_columns_p_wave_speed(runs):
    for run in runs.values():
        # A square lattice is a bundle of 1D chains: long-wave speed sqrt(M/rho) = a sqrt(kn/m). The
        # chain's group velocity at the pulse's main wavelength (~20 spacings) is cos(pi a / lambda)
        # ~ 0.99 of it, so a few per cent covers the dispersion.
        assert run["wave_speed_m_s"] == pytest.approx(run["vp_theory_m_s"], rel=0.03)


def test_band_spheres_get_the_lysmer_drag_of_their_share_of_the_wall(runs):
    run = runs[PAPER_DAMPING]
    assert run["band_spheres"] > 0 and run["band_spheres"] % run["parameters"]["nx"] == 0, "whole rows"
    # 6 pi nu R = damping x rho Vp (2R t): the dashpot of one sphere's share of the boundary
    assert run["band_drag_per_sphere_N_s_m"] == pytest.approx(PAPER_DAMPING * run["lysmer_dashpot_per_sphere_N_s_m"])


def test_absorbing_band_reflects_measurably_less_than_the_rigid_wall(runs):
    rigid, band = runs[0.0]["reflection_ratio"], runs[PAPER_DAMPING]["reflection_ratio"]
    # The claim under test: the band takes more than half of the pulse's energy out of the
    # column (a boundary that sends back more than half of it is no absorber).
    assert band < 0.5 * rigid, f"band {band:.3f} vs rigid {rigid:.3f}"
    assert runs[PAPER_DAMPING]["incident_J"] == pytest.approx(runs[0.0]["incident_J"], rel=1e-6), \
        "the band is far below the window: the incident pulse is the same"


def test_reflection_falls_as_the_band_damping_rises(runs):
    ratios = [runs[d]["reflection_ratio"] for d in sorted(runs)]
    assert ratios[0] > ratios[1] > ratios[2], ratios


@pytest.mark.xfail(strict=True, reason=(
    "the band (every sphere within 3 diameters of a rigid wall, each with a full Lysmer share) is not "
    "a Lysmer boundary: the wall keeps a velocity node behind it, so it sends back ~40 % of the "
    "energy of a pulse 10 spacings long, and more of longer ones (see the report on lib/bed.py)"))
def test_absorbing_band_reflects_less_than_a_fifth_of_the_rigid_wall(runs):
    # A Lysmer dashpot at damping d reflects ((1 - d) / (1 + d))^2 of the energy: 1.2 % at 0.8.
    assert runs[PAPER_DAMPING]["reflection_ratio"] < 0.2 * runs[0.0]["reflection_ratio"]


def test_the_drag_is_a_lysmer_dashpot_where_it_replaces_the_wall(tmp_path):
    # No wall, one row of band spheres at the free bottom end: a dashpot c = d rho Vp A at the end of
    # a medium of impedance rho Vp A reflects the velocity by (1 - d) / (1 + d), the energy by its
    # square; the discrete chain's frequency-dependent impedance shifts that by a per cent or so.
    run = pulse(tmp_path, "free", "bottom_wall=False", "band_width_m=0.015", f"boundary_damping={PAPER_DAMPING}")
    assert run["band_rows"] == 1
    expected = ((1 - PAPER_DAMPING) / (1 + PAPER_DAMPING)) ** 2
    assert run["reflection_ratio"] == pytest.approx(expected, abs=0.02)


@pytest.mark.parametrize("args, name", [
    (["boundary_damping=-1"], "boundary_damping"),
    (["band_width_m=0"], "band_width_m"),
    (["window_fraction=(0.9, 0.95)"], "window_fraction"),
    (["pulse_length_m=0.6"], "window_fraction"),
    (["bottom_wall=1"], "bottom_wall"),
    (["stiffness=3"], "stiffness"),
])
def test_bad_parameters_exit_2_naming_them(tmp_path, args, name):
    out_json = tmp_path / "bad.json"
    out = run_yade(SCRIPT, f"out_json={out_json}", *args)
    assert out.returncode == 2, out.stdout[-1000:] + out.stderr[-1000:]
    assert "bad parameter" in out.stderr and name in out.stderr
    assert not out_json.exists()


# The track runs' boundary (lib/boundary.py): dashpots d rho Vp A and springs alpha G A / R on the outer
# row. Its reflection at frequency f is ((1 - d)^2 + q^2) / ((1 + d)^2 + q^2), q = K / (2 pi f rho Vp A);
# over a whole pulse, the same weighted by the pulse's energy spectrum (boundary.pulse_reflected_energy_ratio).
# Whole-period pulses (no mean velocity, so the window holds all of the reflection): make pulse-reflection's
# long (40 Hz in a column of the bed's subgrade) and short (~1.1 kHz) pulses, from its table.
PULSES = {run: layout.row_words("pulse_reflection", run) for run in layout.runs("pulse_reflection")}
# The lattice is not a continuum: a pulse 10 spacings long meets a boundary impedance off the chain's own
# by a few per cent at its main frequency (the free-end dashpot above: +-0.02 on 0.012), so the measured
# share is the theory's within this allowance.
DISCRETE = 0.02


def viscous_spring(folder, name, *extra):
    run = pulse(folder, name, f"boundary_damping={PAPER_DAMPING}", "viscous_spring=True", 'pulse_shape="sine_cycle"', *extra)
    wall = run["viscous_spring"]["walls"]["bottom"]
    theory = boundary.pulse_reflected_energy_ratio(PAPER_DAMPING, wall["q_at_30Hz"], boundary.Q_REFERENCE_HZ, run["pulse_duration_s"],
                                                   "sine_cycle")
    return run, wall, theory


@pytest.fixture(scope="module")
def springs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("viscous_spring")
    return {name: viscous_spring(folder, name, *extra) for name, extra in (
        ("long", PULSES["long"]), ("short", PULSES["short"]),
        ("stiff", PULSES["short"] + ["spring_distance_m=0.01"]))} | {
        f"rigid_{name}": pulse(folder, f"rigid_{name}", *PULSES[name], 'pulse_shape="sine_cycle"') for name in ("long", "short")}


@pytest.mark.parametrize("name", ["long", "short"])
def test_the_viscous_spring_boundary_reflects_what_its_impedance_says(springs, name):
    run, wall, theory = springs[name]
    rigid = springs[f"rigid_{name}"]["reflection_ratio"]
    # the dashpots are the whole wall's Lysmer dashpot d rho Vp A, the springs alpha G A / R of it
    rho, modulus = run["parameters"]["bulk_density_kg_m3"], run["parameters"]["modulus_Pa"]
    area = run["parameters"]["nx"] * 2 * run["parameters"]["radius_m"] * run["parameters"]["thickness_m"]
    assert wall["lysmer_share"] == pytest.approx(1.0)
    assert wall["dashpots_N_s_m"] == pytest.approx(boundary.dashpot_N_s_m(rho, modulus, area, PAPER_DAMPING))
    assert wall["springs_N_m"] == pytest.approx(boundary.spring_N_m(modulus, area, 1.0, boundary.ALPHA_NORMAL))
    assert run["reflection_ratio"] == pytest.approx(theory, abs=DISCRETE)
    # the bound, and the factor on the bare wall from physics: theory + the lattice's allowance
    assert run["reflection_ratio"] <= 0.2
    assert run["reflection_ratio"] <= (theory + DISCRETE) * rigid, (run["reflection_ratio"], theory, rigid)


def test_a_stiffer_spring_sends_more_back_as_the_theory_says(springs):
    soft, _, soft_theory = springs["short"]
    stiff, wall, stiff_theory = springs["stiff"]
    # R 1 m -> 1 cm: the springs 100 x stiffer, q ~ 0.4 at the pulse's 1.1 kHz: about a third comes back
    assert wall["q_at_30Hz"] == pytest.approx(100 * springs["short"][1]["q_at_30Hz"])
    assert stiff["reflection_ratio"] > soft["reflection_ratio"] + 0.1
    # the lattice's own impedance is further off the continuum's where the spring carries more: 4 x the allowance
    assert stiff["reflection_ratio"] == pytest.approx(stiff_theory, abs=4 * DISCRETE)
