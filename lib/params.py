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
        overrides[name] = value
    return overrides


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


def run_name(explicit, tags, fallback):
    """The run's folder name: explicit, else the yade-batch job description, else ``fallback``."""
    if explicit:
        return str(explicit)
    if "description" in tags.keys() and tags["description"]:
        return str(tags["description"])
    return fallback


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

    full = path if os.path.isabs(path) else os.path.join(root, path)
    require(os.path.exists(full), name, f"no such file {full}")
    with open(full) as stream:
        values = {k: v for k, v in json.load(stream).items() if not k.startswith("_")}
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
