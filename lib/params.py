"""Parameters of the experiment scripts: overrides, validation, resolutions.

A script declares every parameter with its default through YADE's
``readParamsFromTable`` (so yade-batch tables work); :func:`collect` then reads
the values as used, applies ``name=value`` overrides from the command line
(``yade -n -x script.py resolution="'smoke'" seed=3`` or ``resolution=smoke``),
and refuses unknown names. Validation happens before any body is created, so a
bad parameter never leaves a results folder behind.
"""
import ast
import math
import sys

from analysis import catalogue
from lib import bed_ranges, knobs, results


# Columns a yade-batch table may hold that are no model parameter: GrainLearning's table (grainlearning.tools.
# write_to_table) writes ``!OMP_NUM_THREADS description key`` before its parameters. YADE itself takes
# ``description`` and ``!``-columns; ``key`` (GrainLearning's sample index) is declared here so that a table
# holding it passes YADE's unknown-column check, which stays on for every other name. Recorded in
# params.json, used by nothing.
BOOKKEEPING = {"key": -1}


class ParameterError(ValueError):
    """A parameter has a bad value; the message names the parameter."""


def parse_overrides(argv, defaults):
    """Parse ``name=value`` command-line words against the known parameter names.

    Values are Python literals; a bare word that is not a literal is taken as a
    string (``resolution=smoke``).
    """
    overrides = {}
    for word in argv:
        if "=" not in word:
            raise ParameterError(f"command-line argument {word!r} is not of the form name=value")
        name, text = word.split("=", 1)
        if name not in defaults:
            raise ParameterError(
                f"unknown parameter {name!r}; known parameters: {', '.join(sorted(defaults))}"
            )
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            value = text
        overrides[name] = conform(name, value, defaults[name])
    return overrides


def _finite_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def conform(name, value, default):
    """``value`` checked against the kind of the parameter's ``default``; returns it or raises ParameterError.

    A number's parameter takes a finite number (``1e400`` reads as inf: refused), a switch True or False,
    a sequence's a sequence of finite numbers or texts, a dict's a dict; a text's parameter is left to
    its script (some take a text or a number, e.g. the track's ``load_start_s``).
    """
    if isinstance(default, bool):
        require(isinstance(value, bool), name, f"must be True or False, got {value!r}")
    elif isinstance(default, (int, float)):
        require(_finite_number(value), name, f"must be a finite number, got {value!r}")
    elif isinstance(default, (tuple, list)):
        require(isinstance(value, (tuple, list)), name, f"must be a sequence like {tuple(default)!r}, got {value!r}")
        require(all(_finite_number(v) or isinstance(v, str) for v in value), name,
                f"must hold finite numbers, got {value!r}")
    elif isinstance(default, dict):
        require(isinstance(value, dict), name, f"must be a dict {{name: value}}, got {value!r}")
    return value


def collect(table_module, argv=()):
    """Values as used: the table's (or the defaults) with command-line overrides on top.

    Parameters
    ----------
    table_module : module
        ``yade.params.table`` after ``readParamsFromTable``: it holds every
        parameter the script declared, at its table value or its default.
    argv : sequence of str
        ``name=value`` words.
    """
    values = {name: getattr(table_module, name) for name in vars(table_module) if not name.startswith("_")}
    values.update(parse_overrides(argv, values))
    return values


def require(condition, name, message):
    if not condition:
        raise ParameterError(f"parameter {name!r}: {message}")


def positive(params, *names):
    for name in names:
        value = params[name]
        require(isinstance(value, (int, float)) and not isinstance(value, bool), name,
                f"must be a number, got {value!r}")
        require(math.isfinite(value) and value > 0, name, f"must be positive and finite, got {value!r}")


def non_negative(params, *names):
    for name in names:
        value = params[name]
        require(isinstance(value, (int, float)) and not isinstance(value, bool), name,
                f"must be a number, got {value!r}")
        require(math.isfinite(value) and value >= 0, name, f"must be >= 0 and finite, got {value!r}")


def switch_in_range(params, *names):
    """Each closed-loop switch in ``names`` is 0 (off, the paper's baseline) or within its physical range.

    The ranges and their sources are the catalogue's (analysis/catalogue.py), the same the loop searches.
    """
    for name in names:
        switch = catalogue.switches()[name]
        value = params[name]
        require(isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value), name,
                f"must be a finite number, got {value!r}")
        lo, hi = switch.bounds
        require(value == 0 or lo <= value <= hi, name,
                f"must be 0 (off) or lie in [{lo:g}, {hi:.3g}] {switch.unit} ({switch.source}), got {value!r}")


def fraction(params, *names, open_low=True):
    for name in names:
        value = params[name]
        require(isinstance(value, (int, float)), name, f"must be a number, got {value!r}")
        low_ok = value > 0 if open_low else value >= 0
        require(low_ok and value < 1, name, f"must lie in {'(0' if open_low else '[0'}, 1), got {value!r}")


def choice(params, name, options):
    require(params[name] in options, name, f"must be one of {', '.join(map(repr, options))}, got {params[name]!r}")


def integer(params, *names, minimum=None):
    for name in names:
        value = params[name]
        require(isinstance(value, int) and not isinstance(value, bool), name, f"must be an integer, got {value!r}")
        if minimum is not None:
            require(value >= minimum, name, f"must be >= {minimum}, got {value!r}")


# YADE's GlobalStiffnessTimeStepper estimates the critical step per body as 1.41044 sqrt(m/K), K the body's
# summed contact stiffness (lib/runner.critical_step_s writes its rule out), and multiplies it by its safety
# coefficient: YADE means the coefficient to be below 1.
STEPPER_SAFETY_MAX = 1.0


def central_difference_limit(damping_ratio=0.0):
    """Largest stable step over sqrt(m/k) for one oscillator in the central-difference scheme (-).

    2 undamped; a dashpot at ``damping_ratio`` xi of critical lowers it to 2 (sqrt(1 + xi^2) - xi).
    The resistance and track runs take it as the limit of their step over the stepper's estimate
    (``run_dt_safety``): on the default beds that limit was measured at ~2 (stable at 1.8, a particle
    escaped at 2.2; yade_scripts/track.py), the one-oscillator factor, though the estimate already holds
    a factor sqrt 2 (lib/runner.critical_step_s).
    """
    xi = float(damping_ratio)
    return 2.0 * (math.sqrt(1.0 + xi * xi) - xi)


def damped_step_factor(stiffness, damping, inertia):
    """A degree of freedom's stable step over its undamped one: ``central_difference_limit(xi) / 2`` (-).

    ``stiffness`` k (N/m or N m/rad), ``damping`` c (N s/m or N m s/rad) and ``inertia`` m (kg or kg m^2)
    of one body's degree of freedom, xi = c / (2 sqrt(k m)); 1 without a dashpot or a spring.
    """
    if damping <= 0 or stiffness <= 0:
        return 1.0
    return 0.5 * central_difference_limit(damping / (2.0 * math.sqrt(stiffness * inertia)))


def stable_step(params, name, limit, why):
    """Refuse ``params[name]`` (a timestep over the stepper's critical estimate) at or above ``limit``.

    Skipped when ``params['check_stable_dt']`` is False: the tests drive a run past its limit that way,
    to see the blow-up guards stop it.
    """
    switch = params.get("check_stable_dt", True)
    require(isinstance(switch, bool), "check_stable_dt", f"must be True or False, got {switch!r}")
    if switch is False:
        return
    require(params[name] < limit, name,
            f"must be < {limit:.3g} ({why}), got {params[name]}; above it the run is unstable and its "
            f"numbers are wrong (check_stable_dt=False lets it run, to test the blow-up guards)")


def run_name(explicit, tags, fallback):
    """The run's folder name: explicit, else the yade-batch job description, else ``fallback``."""
    if explicit:
        return str(explicit)
    if "description" in tags.keys() and tags["description"]:
        return str(tags["description"])
    return fallback


def output_or_exit(who, results_dir, experiment, name):
    """lib.results.check_output before any simulation: a bad run_name or an unwritable results_dir
    stops the script with one line naming it and exit code 2 (as a bad parameter)."""
    try:
        return results.check_output(results_dir, experiment, name)
    except results.OutputError as exc:
        print(f"{who}: bad parameter: {exc}", file=sys.stderr)
        sys.exit(2)


STRICTLY_POSITIVE_CALIBRATION_WORDS = ("modulus", "young", "density", "thickness", "mass")


def load_calibration(path, name, root, overrides=None):
    """Calibrated values from a JSON file (keys starting with ``_`` are records, not values).

    Parameters
    ----------
    path : str
        File, absolute or relative to ``root``.
    name : str
        The script parameter that named the file (for messages).
    root : str
        Repository root.
    overrides : dict or None
        ``{key: value}`` replacing values of the file; unknown keys are refused.
    """
    import json
    import os

    require(isinstance(path, str) and path, name, f"must be a file name, got {path!r}")
    full = path if os.path.isabs(path) else os.path.join(root, path)
    require(os.path.exists(full), name, f"no such file {full}")
    require(os.path.isfile(full), name, f"{full} is not a file")
    try:
        with open(full) as stream:
            data = json.load(stream)
    except (OSError, UnicodeDecodeError, ValueError) as exc:  # JSONDecodeError is a ValueError
        raise ParameterError(f"parameter {name!r}: cannot read {full} as JSON: {exc}") from None
    require(isinstance(data, dict), name, f"{full} must hold a JSON object {{name: value}}, got a {type(data).__name__}")
    values = {k: v for k, v in data.items() if not k.startswith("_")}
    if overrides is not None:
        require(isinstance(overrides, dict), "calibration_overrides", "must be a dict {name: value}")
        for key, value in overrides.items():
            require(key in values, "calibration_overrides", f"unknown calibration value {key!r}; known: {', '.join(values)}")
            values[key] = value
    for key, value in values.items():
        require(isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= 0,
                f"{name}:{key}", f"must be a finite number >= 0, got {value!r}")
        # a modulus, density, thickness or mass of zero is no material (and divides by zero further on)
        if any(word in key for word in STRICTLY_POSITIVE_CALIBRATION_WORDS):
            require(value > 0, f"{name}:{key}", f"must be > 0, got {value!r}")
    return values


def bed_knob(p, bed_cal):
    """The bed calibration with the ``ballast_friction`` knob applied (``lib/knobs.apply_bed``), checked by name:
    0 (the calibration's) or within ``lib/bed_ranges.BALLAST_FRICTION_BOUNDS``, and not also in
    ``calibration_overrides``."""
    value = p["ballast_friction"]
    lo, hi = bed_ranges.BALLAST_FRICTION_BOUNDS
    require(value == 0 or lo <= value <= hi, "ballast_friction",
            f"must be 0 (the bed calibration's) or lie in [{lo}, {hi}], got {value}")
    require(not (value and "ballast_friction" in p["calibration_overrides"]), "ballast_friction",
            "is given twice, as the knob and in calibration_overrides: give one")
    return knobs.apply_bed(bed_cal, value)
