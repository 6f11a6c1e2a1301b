"""The pulse-reflection summary in full (analysis/boundary.py, no yade): every entry of it, the bound for each
pulse, the refusals naming the file, and `analysis summarize-pulses` in-process. tests/test_boundary.py has
the summary's main path and lib/boundary.py's formulas.
"""
import json
import re

import pytest

from analysis import boundary, layout
from analysis.cli import main
from analysis.io import AnalysisInputError

DURATIONS = {"long": 0.025, "short": 0.0008}
# each pulse's own numbers: reflection ratios of the three boundaries, the theory's, the bottom wall's
RATIOS = {"long": {"rigid": 0.98, "bands": 0.4, "viscous_spring": 0.05},
          "short": {"rigid": 0.97, "bands": 0.5, "viscous_spring": 0.06}}
THEORY = {"long": 0.04, "short": 0.055}
BOTTOM = {"long": {"lysmer_share": 0.9, "q_at_30Hz": 0.3}, "short": {"lysmer_share": 0.8, "q_at_30Hz": 1.3}}


def _write(folder, ratios=None, pulses=DURATIONS, **changes):
    """One result file per pulse and boundary; ratios[(pulse, kind)] overrides a reflection ratio and
    changes[(pulse, kind)] a whole record."""
    ratios = ratios or {}
    for pulse, duration in pulses.items():
        for kind, ratio in RATIOS.get(pulse, RATIOS["long"]).items():
            run = {"reflection_ratio": ratios.get((pulse, kind), ratio), "pulse_duration_s": duration,
                   "parameters": {"pulse_shape": "sine_cycle"}, "viscous_spring": None,
                   "theory_reflection_ratio": None}
            if kind == "viscous_spring":
                run["viscous_spring"] = {"walls": {"bottom": BOTTOM.get(pulse, BOTTOM["long"]),
                                                   "side": {"lysmer_share": 0.1, "q_at_30Hz": 9.0}}}
                run["theory_reflection_ratio"] = THEORY.get(pulse, THEORY["long"])
            run.update(changes.get(f"{pulse}_{kind}", {}))
            (folder / f"{pulse}-{kind}.json").write_text(json.dumps(run))


def test_the_summary_of_the_studys_two_pulses_holds_every_number_of_each_boundary(tmp_path):
    assert layout.runs("pulse_reflection") == list(DURATIONS)
    _write(tmp_path)
    result = boundary.pulse_summary(str(tmp_path))
    assert result == {
        "by_pulse": {
            pulse: {"rigid": {"reflection_ratio": RATIOS[pulse]["rigid"]},
                    "bands": {"reflection_ratio": RATIOS[pulse]["bands"]},
                    "viscous_spring": {"reflection_ratio": RATIOS[pulse]["viscous_spring"],
                                       "theory_reflection_ratio": THEORY[pulse], **BOTTOM[pulse]},
                    "duration_s": duration, "frequency_hz": 1 / duration}
            for pulse, duration in DURATIONS.items()},
        "bound": boundary.REFLECTION_BOUND,
        "viscous_spring_within_bound": True}
    assert list(result["by_pulse"]) == ["long", "short"]
    assert result["by_pulse"]["long"]["frequency_hz"] == pytest.approx(40.0), "a whole period of the pulse"


@pytest.mark.parametrize("over", ["long", "short"])
def test_either_pulse_over_the_bound_puts_the_boundary_out_of_it(tmp_path, over):
    _write(tmp_path, {(over, "viscous_spring"): boundary.REFLECTION_BOUND * 1.01})
    assert boundary.pulse_summary(str(tmp_path))["viscous_spring_within_bound"] is False


def test_only_the_viscous_spring_boundary_is_held_to_the_bound(tmp_path):
    _write(tmp_path, {("long", "rigid"): 1.0, ("short", "bands"): 0.9})
    assert boundary.pulse_summary(str(tmp_path))["viscous_spring_within_bound"] is True


def test_the_bound_and_the_pulses_can_be_given(tmp_path):
    _write(tmp_path, pulses={"mid": 0.01})
    result = boundary.pulse_summary(str(tmp_path), pulses=["mid"], bound=0.04)
    assert list(result["by_pulse"]) == ["mid"] and result["by_pulse"]["mid"]["frequency_hz"] == pytest.approx(100.0)
    assert result["bound"] == 0.04 and result["viscous_spring_within_bound"] is False
    assert boundary.pulse_summary(str(tmp_path), pulses=["mid"], bound=0.05)["viscous_spring_within_bound"] is True


def _refused(folder, message):
    with pytest.raises(AnalysisInputError, match="^" + re.escape(message) + "$"):
        boundary.pulse_summary(str(folder))


def test_a_missing_or_broken_file_is_named_with_what_writes_it(tmp_path):
    _write(tmp_path)
    (tmp_path / "long-rigid.json").unlink()
    _refused(tmp_path, f"{tmp_path / 'long-rigid.json'}: missing (make pulse-reflection writes it)")
    (tmp_path / "long-rigid.json").write_text("[1, 2")
    with pytest.raises(AnalysisInputError, match="^" + re.escape(f"{tmp_path / 'long-rigid.json'}: not JSON (")):
        boundary.pulse_summary(str(tmp_path))


@pytest.mark.parametrize("key", ["reflection_ratio", "pulse_duration_s", "parameters"])
def test_a_result_without_one_of_its_keys_is_not_a_pulse_result(tmp_path, key):
    _write(tmp_path)
    path = tmp_path / "short-bands.json"
    run = json.loads(path.read_text())
    del run[key]
    path.write_text(json.dumps(run))
    _refused(tmp_path, f"{path}: no {key!r}: not a pulse_reflection.py result")


def test_a_pulse_of_another_shape_is_named_with_its_shape(tmp_path):
    _write(tmp_path, short_bands={"parameters": {"pulse_shape": "half_sine"}})
    _refused(tmp_path, f"{tmp_path / 'short-bands.json'}: pulse_shape 'half_sine', expected 'sine_cycle' "
                       "(the check's whole-period pulses)")
    _write(tmp_path, short_bands={"parameters": {}})
    _refused(tmp_path, f"{tmp_path / 'short-bands.json'}: pulse_shape None, expected 'sine_cycle' "
                       "(the check's whole-period pulses)")


def test_a_file_of_the_wrong_boundary_is_named_either_way(tmp_path):
    _write(tmp_path, long_bands={"viscous_spring": {"walls": {}}})
    _refused(tmp_path, f"{tmp_path / 'long-bands.json'}: its boundary is not 'bands'")
    _write(tmp_path, short_viscous_spring={"viscous_spring": None})
    _refused(tmp_path, f"{tmp_path / 'short-viscous_spring.json'}: its boundary is not 'viscous_spring'")


@pytest.mark.parametrize("ratio, status", [(boundary.REFLECTION_BOUND, 0), (boundary.REFLECTION_BOUND * 1.01, 1)])
def test_the_command_writes_and_prints_the_summary_and_fails_over_the_bound(tmp_path, capsys, ratio, status):
    _write(tmp_path, {("long", "viscous_spring"): ratio})
    out = tmp_path / "summary" / "summary.json"
    assert main(["summarize-pulses", str(tmp_path), "--out", str(out), "--json"]) == status
    written = json.loads(out.read_text())
    assert written == json.loads(json.dumps(boundary.pulse_summary(str(tmp_path))))
    assert json.loads(capsys.readouterr().out) == written
    assert main(["summarize-pulses", str(tmp_path), "--out", str(out)]) == status
    assert f"{'bound':>24}: {boundary.REFLECTION_BOUND:.6g}" in capsys.readouterr().out.splitlines()


def test_the_command_names_a_missing_result(tmp_path, capsys):
    _write(tmp_path)
    (tmp_path / "short-rigid.json").unlink()
    out = tmp_path / "summary.json"
    assert main(["summarize-pulses", str(tmp_path), "--out", str(out)]) == 2
    assert "short-rigid.json: missing" in capsys.readouterr().err and not out.exists()


def test_the_command_needs_its_output_file(tmp_path, capsys):
    _write(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(["summarize-pulses", str(tmp_path)])
    assert stop.value.code == 2
    assert "the following arguments are required: --out" in capsys.readouterr().err
