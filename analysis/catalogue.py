"""The closed loop's catalogue: every mechanism the model may lack, declared once (plain data, no yade).

A :class:`Mechanism` is a physical effect a model of one experiment may miss, with the residual
signatures (``analysis.residual``'s effects: scale, offset, drift, delay, damping, harmonic) that
point to it. Where the model can add it, it carries one or more :class:`Switch` — a script
parameter, 0 (off) in the paper's baseline, with its physical range and where that range comes
from. Everything else derives from this list:

- ``analysis residual --experiment``: which mechanism an effect points to (:func:`residual_view`);
- ``calibration/loop.py``: the candidates of each experiment, their ranges, probes and scans;
- the scripts' parameter checks (``lib/params.switch_in_range``): 0 or within the range;
- the table in docs/loop.md (:func:`markdown_table`; tests/test_catalogue.py keeps it in step).
"""
import math
from dataclasses import dataclass

# The residual analysis' axes of each experiment's curve (x, y): its measured columns.
AXES = {
    "specimen": ("strain", "stress_MPa"),
    "resistance": ("displacement_mm", "resistance_kN"),
    "track": ("time_s", "velocity_m_s"),
}

# Rankine's passive earth pressure coefficient for a ballast friction angle of 45 deg, tan^2(45 + phi/2).
RANKINE_PASSIVE_45 = math.tan(math.radians(45 + 45 / 2)) ** 2


@dataclass(frozen=True)
class Switch:
    """A script parameter that adds a mechanism (0 = off, the paper's baseline)."""
    parameter: str
    label: str  # the mechanism it adds, in a few words
    unit: str
    bounds: tuple  # physical range when on (parameter units)
    source: str  # where the range comes from
    probe: float  # the loop's first guess
    signatures: tuple  # residual effects it produces
    inverse: bool = False  # the loop steps in 1/value (a viscosity: relaxation rate ~ 1/eta)
    grid: tuple = ()  # values the loop scans first when the response is not monotonic
    description: str = ""  # what the script does when it is on


@dataclass(frozen=True)
class Mechanism:
    """A physical effect a model may lack; ``switches`` empty when no model parameter adds it."""
    experiment: str
    name: str
    description: str
    signatures: tuple = ()  # residual effects that point to it (besides its switches')
    switches: tuple = ()

    @property
    def effects(self):
        """Every residual effect that points to this mechanism, its own then its switches', in order."""
        out = list(self.signatures)
        for switch in self.switches:
            out += [e for e in switch.signatures if e not in out]
        return tuple(out)


_OUT_OF_PLANE = (
    "what a plane (2-D) model lacks of a real sleeper's resistance: the shoulder ballast's friction on the "
    "sleeper's two end faces (switch shoulder_pressure_coefficient, lib/shoulder.py) and the rail panel's dead "
    "load on the sleepers, which raises the base friction (switch rail_panel_load_kN), and the rails' "
    "restraint of the pushed sleeper's uplift, which keeps the dilating ballast pressing on its base (switch "
    "sleeper_uplift_stiffness_kN_mm); calibration/loop.py calibrates each and keeps the best")

MECHANISMS = (
    Mechanism("specimen", "loading-rate dependence of the asphalt mortar",
              "the asphalt-mortar bond is rate dependent; the elastic bond lacks a viscous element, so "
              "stiffness/strength scale with loading rate",
              switches=(Switch(
                  "bond_viscosity", "loading-rate dependence of the asphalt mortar", "N*s/m", (1e2, 1e7),
                  "1e2: strong relaxation at the test's strain rate; 1e7: none (lib/bonds.py)", 1e3,
                  ("scale", "drift", "damping"), inverse=True, grid=(2e2, 1e3, 5e3, 1e5),
                  description="a Maxwell element in the bonds' shear (YADE's shear creep, lib/bonds.py); "
                              "its effect is not monotonic, so the loop scans a log grid first"),)),
    Mechanism("specimen", "platen seating / initial gap closure",
              "the measured curve starts after the platens close an initial gap, shifting it along the "
              "strain axis (no model switch yet: a seating_strain parameter of yade_scripts/specimen.py "
              "would add it)", signatures=("delay",)),
    Mechanism("resistance", "out-of-plane resistance", _OUT_OF_PLANE, switches=(
        Switch("shoulder_pressure_coefficient", "shoulder ballast on the sleeper's out-of-plane end faces", "-",
               (0.0, RANKINE_PASSIVE_45),
               "0 = off (at rest, 1 - sin 45 deg ~ 0.3, is the lower physical value) to Rankine's passive "
               "tan^2(45 deg + phi/2) for phi = 45 deg", 1.0, ("offset", "drift"),
               description="friction of the shoulder ballast on the sleeper's two end faces, out of the plane "
                           "(lib/shoulder.py: earth pressure K gamma depth under a 0.15 m heap, mu = 0.7, "
                           "mobilised over ~1 mm)"),
        Switch("rail_panel_load_kN", "rail panel dead load on the sleepers", "kN", (0.0, 3.0),
               "rails (2 x 60 kg/m over 0.67 m) and fastenings ~0.9 kN per sleeper; up to 3 kN for a "
               "heavier rail or an extra panel share", 0.9, ("scale", "offset"),
               description="the rail panel's dead load on every sleeper (raises the base friction)"),
        Switch("sleeper_uplift_stiffness_kN_mm", "the rails' restraint of the pushed sleeper's uplift", "kN/mm",
               (0.0, 300.0),
               "0 = free to rise (the baseline); two 60 kg/m rails (EI 6.76 MN m^2 each) bending between the "
               "neighbouring sleepers, 2 x 48 EI / (2 x 0.67 m)^3 = 270 kN/mm", 30.0,
               ("scale", "offset", "drift"), grid=(3.0, 30.0, 300.0),
               description="a spring on the pushed sleeper's vertical motion, capped at the ~20 kN of panel "
                           "the rails would lift (lib/bed_switches.restrain_sleeper_uplift); a free sleeper "
                           "rides up on the ballast it dilates; the response saturates once the spring is "
                           "stiffer than the ballast under the sleeper, so the loop scans a log grid first"),
    )),
    Mechanism("track", "viscous contact damping in the ballast",
              "the measured response decays faster than the simulated one; contacts dissipate energy "
              "viscously (switch ballast_viscous_damping in yade_scripts/track.py: FrictViscoPM dashpots on "
              "the ballast contacts)",
              switches=(Switch(
                  "ballast_viscous_damping", "viscous contact damping in the ballast", "-", (0.0, 1.0),
                  "a fraction of critical damping: 0 = none to 1 = critical (the paper's PFC model: 0.5, "
                  "Table 3)", 0.2, ("damping", "scale"),
                  description="viscous normal dashpots on the ballast contacts at a fraction of critical "
                              "(YADE's FrictViscoPM law, contacts re-formed on the settled bed)"),)),
    Mechanism("track", "wave travel time / layer stiffness",
              "the response arrives later/earlier than simulated: the wave speed, i.e. the layer stiffness, "
              "differs (no model switch: the layer moduli are calibration values, "
              "calibration/bed/parameters.json)", signatures=("delay",)),
    Mechanism("track", "steady sinking in the reference (ratcheting settlement)",
              "the reference velocity has a non-zero mean: the paper's Table 4 fit -A(1 - cos 2 pi f t) has "
              "mean -A, a settlement of A/f per load cycle (calibration/track/README.md), where the model's bed "
              "moves down and back; no model switch adds a settlement rate of centimetres per cycle",
              signatures=("offset",)),
    Mechanism("track", "unmodelled resonance",
              "a periodic component at a frequency the model does not reproduce (a resonance of the track or "
              "measuring system)", signatures=("harmonic",)),
)


def experiments():
    """The experiments the catalogue covers, in declaration order."""
    return tuple(dict.fromkeys(m.experiment for m in MECHANISMS))


def switches(experiment=None):
    """{parameter: Switch} of ``experiment`` (all experiments when None), in declaration order."""
    return {s.parameter: s for m in MECHANISMS if experiment in (None, m.experiment) for s in m.switches}


def experiment_of(parameter):
    """The experiment whose switch ``parameter`` is; KeyError if no switch has that name."""
    for m in MECHANISMS:
        if any(s.parameter == parameter for s in m.switches):
            return m.experiment
    raise KeyError(parameter)


def residual_view():
    """``{experiment: {"x", "y", "effects": {effect: {name, description, switch}}}}``.

    An effect points to the first mechanism of its experiment that lists it, and to the first of that
    mechanism's switches that produces it (None when none does): the residual analysis' reading.
    """
    view = {}
    for experiment in experiments():
        x, y = AXES[experiment]
        effects = {}
        for m in (m for m in MECHANISMS if m.experiment == experiment):
            for effect in m.effects:
                if effect not in effects:
                    switch = next((s.parameter for s in m.switches if effect in s.signatures), None)
                    effects[effect] = {"name": m.name, "description": m.description, "switch": switch}
        view[experiment] = {"x": x, "y": y, "effects": effects}
    return view


def _range_text(bounds):
    lo, hi = bounds
    return f"{lo:g} – {hi:.3g}"


def markdown_table():
    """The docs' table of the switches (Markdown): experiment, switch and unit, mechanism, range and its source,
    the residual effects that point to it."""
    lines = ["| experiment | switch | mechanism | range | range from | residual effects |",
             "|---|---|---|---|---|---|"]
    for m in MECHANISMS:
        for s in m.switches:
            lines.append(f"| {m.experiment} | `{s.parameter}` ({s.unit}) | {s.description} | {_range_text(s.bounds)} "
                         f"| {s.source} | {', '.join(s.signatures)} |")
    lines += ["", "Mechanisms without a switch (named, never faked):", ""]
    for m in MECHANISMS:
        if not m.switches:
            lines.append(f"- {m.experiment}, {', '.join(m.signatures)}: {m.name}")
    return "\n".join(lines) + "\n"


def main(argv=None):
    """``python3 -m analysis.catalogue`` prints the docs' table."""
    print(markdown_table(), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
