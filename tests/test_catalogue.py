"""The closed loop's switch catalogue (analysis/catalogue.py): one declaration, every reader agrees."""
import math
import os

import pytest

from analysis import catalogue, residual
from calibration import loop
from lib import params as lp

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_every_switch_is_off_at_zero_and_its_probe_and_scan_lie_in_its_range():
    assert catalogue.switches(), "the catalogue declares switches"
    for name, s in catalogue.switches().items():
        lo, hi = s.bounds
        assert 0 <= lo < hi and math.isfinite(hi), name
        assert lo <= s.probe <= hi and all(lo <= v <= hi for v in s.grid), name
        assert s.signatures and set(s.signatures) <= set(residual.EFFECTS), name
        assert s.source and s.description and s.label, name


def test_the_shoulder_range_ends_at_rankines_passive_value_for_45_degrees():
    phi = math.radians(45.0)
    passive = (1 + math.sin(phi)) / (1 - math.sin(phi))  # the same value written another way
    assert catalogue.switches()["shoulder_pressure_coefficient"].bounds[1] == pytest.approx(passive, rel=1e-12)


@pytest.mark.parametrize("name", sorted(catalogue.switches()))
def test_the_scripts_check_accepts_the_range_and_refuses_just_outside(name):
    s = catalogue.switches()[name]
    lo, hi = s.bounds
    for value in (0.0, lo, hi, s.probe, *s.grid):
        lp.switch_in_range({name: value}, name)
    outside = [hi * (1 + 1e-9), -1e-12] + ([lo * (1 - 1e-9)] if lo > 0 else [])
    for value in outside:
        with pytest.raises(lp.ParameterError, match=name):
            lp.switch_in_range({name: value}, name)
    for value in (float("nan"), float("inf"), "1", True):
        with pytest.raises(lp.ParameterError, match=name):
            lp.switch_in_range({name: value}, name)


def test_the_loop_takes_its_candidates_from_the_catalogue():
    assert set(loop.SWITCHES) == set(catalogue.switches())
    for name, s in catalogue.switches().items():
        ls = loop.SWITCHES[name]
        assert (ls.bounds, ls.probe, ls.unit, ls.inverse, ls.signatures, ls.grid) == \
            (s.bounds, s.probe, s.unit, s.inverse, s.signatures, s.grid)
    for experiment, exp in loop.EXPERIMENTS.items():
        assert exp.switches == tuple(catalogue.switches(experiment)), experiment


def test_the_residual_reading_of_every_effect_follows_the_catalogue():
    assert set(residual.MECHANISMS) == set(catalogue.experiments())
    for m in catalogue.MECHANISMS:
        for effect in m.effects:
            got = residual.mechanism(m.experiment, effect)
            first = next(x for x in catalogue.MECHANISMS if x.experiment == m.experiment and effect in x.effects)
            assert got["name"] == first.name
            # the switch an effect names produces that effect
            if got["switch"] is not None:
                assert effect in catalogue.switches()[got["switch"]].signatures
            else:
                assert not any(effect in s.signatures for s in first.switches)


def test_an_unknown_switch_is_a_key_error():
    with pytest.raises(KeyError):
        catalogue.experiment_of("no_such_switch")


def test_docs_loop_md_carries_the_catalogues_table():
    with open(os.path.join(ROOT, "docs", "loop.md"), encoding="utf-8") as stream:
        text = stream.read()
    assert catalogue.markdown_table() in text, "regenerate it: /usr/bin/python3 -m analysis.catalogue"
