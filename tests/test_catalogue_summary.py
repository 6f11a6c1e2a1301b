"""The catalogue's readings on a made-up catalogue whose answers are known by construction
(analysis/catalogue.py), and the aggregation of repeated runs with its command in-process (analysis/summary.py)."""
import json
import math
import statistics
import warnings

import pytest

from analysis import catalogue, cli, summary
from analysis.catalogue import Mechanism, Switch
from analysis.io import AnalysisInputError


# ---- analysis/catalogue.py ------------------------------------------------------------------------------

def _switch(parameter, signatures, bounds=(0.5, 2.0), unit="-"):
    return Switch(parameter, f"label of {parameter}", unit, bounds, f"source of {parameter}", 1.0, signatures,
                  description=f"what {parameter} does")


# Two experiments. In "alpha" the first mechanism lists delay itself and has two switches, both producing drift
# (the first one wins) and only the second offset; the second mechanism lists scale (already the first's) and
# harmonic. "beta" comes second and has a mechanism without a switch only.
FAKE = (
    Mechanism("alpha", "first", "the first mechanism", signatures=("delay",),
              switches=(_switch("s_one", ("scale", "drift")), _switch("s_two", ("drift", "offset"), (0.0, 12345.6)))),
    Mechanism("beta", "lone", "beta's only mechanism", signatures=("damping", "delay")),
    Mechanism("alpha", "second", "the second mechanism", signatures=("scale", "harmonic")),
)
FAKE_AXES = {"alpha": ("a_x", "a_y"), "beta": ("b_x", "b_y")}


@pytest.fixture
def fake(monkeypatch):
    monkeypatch.setattr(catalogue, "MECHANISMS", FAKE)
    monkeypatch.setattr(catalogue, "AXES", FAKE_AXES)


def test_a_mechanisms_effects_are_its_own_then_its_switches_each_once():
    assert FAKE[0].effects == ("delay", "scale", "drift", "offset")
    assert FAKE[1].effects == ("damping", "delay")
    only_switches = Mechanism("x", "n", "d", switches=(_switch("a", ("drift",)), _switch("b", ("scale", "drift"))))
    assert only_switches.effects == ("drift", "scale")


def test_the_experiments_in_order_of_declaration_each_once(fake):
    assert catalogue.experiments() == ("alpha", "beta")


def test_the_switches_of_one_experiment_or_all(fake):
    assert list(catalogue.switches("alpha")) == ["s_one", "s_two"]
    assert catalogue.switches("alpha")["s_two"] is FAKE[0].switches[1]
    assert catalogue.switches("beta") == {}
    assert list(catalogue.switches()) == ["s_one", "s_two"]


def test_a_switch_names_its_experiment_whichever_of_its_mechanisms_switches_it_is(fake):
    assert catalogue.experiment_of("s_one") == "alpha"
    assert catalogue.experiment_of("s_two") == "alpha"
    with pytest.raises(KeyError, match="lone"):
        catalogue.experiment_of("lone")  # a mechanism's name is not a switch


def test_every_shipped_switch_names_the_experiment_that_declares_it():
    for m in catalogue.MECHANISMS:
        for s in m.switches:
            assert catalogue.experiment_of(s.parameter) == m.experiment


def test_an_effect_points_to_the_first_mechanism_listing_it_and_its_first_switch_producing_it(fake):
    view = catalogue.residual_view()
    assert list(view) == ["alpha", "beta"]
    assert [(view[e]["x"], view[e]["y"]) for e in ("alpha", "beta")] == [("a_x", "a_y"), ("b_x", "b_y")]
    first = {"name": "first", "description": "the first mechanism"}
    second = {"name": "second", "description": "the second mechanism"}
    assert view["alpha"]["effects"] == {
        "delay": {**first, "switch": None},  # the mechanism's own signature: no switch produces it
        "scale": {**first, "switch": "s_one"},  # the first mechanism wins over the second
        "drift": {**first, "switch": "s_one"},  # both switches produce it: the first
        "offset": {**first, "switch": "s_two"},
        "harmonic": {**second, "switch": None},
    }
    assert list(view["alpha"]["effects"]) == ["delay", "scale", "drift", "offset", "harmonic"]
    # another experiment's mechanism does not answer for alpha, nor alpha's for beta
    lone = {"name": "lone", "description": "beta's only mechanism", "switch": None}
    assert view["beta"]["effects"] == {"damping": lone, "delay": lone}


def test_the_shipped_catalogues_readings_of_a_few_effects():
    view = catalogue.residual_view()
    assert (view["resistance"]["x"], view["resistance"]["y"]) == catalogue.AXES["resistance"]
    resistance = view["resistance"]["effects"]
    # the shoulder's switch is declared first and produces offset and drift; scale only from the panel's load on
    assert [resistance[e]["switch"] for e in ("offset", "drift", "scale")] == [
        "shoulder_pressure_coefficient", "shoulder_pressure_coefficient", "rail_panel_load_kN"]
    assert view["track"]["effects"]["delay"]["switch"] is None
    assert view["track"]["effects"]["harmonic"]["name"] == "unmodelled resonance"


def test_the_markdown_table_lists_every_switch_then_the_mechanisms_without_one(fake):
    assert catalogue.markdown_table() == "\n".join([
        "| experiment | switch | mechanism | range | range from | residual effects |",
        "|---|---|---|---|---|---|",
        "| alpha | `s_one` (-) | what s_one does | 0.5 – 2 | source of s_one | scale, drift |",
        "| alpha | `s_two` (-) | what s_two does | 0 – 1.23e+04 | source of s_two | drift, offset |",
        "",
        "Mechanisms without a switch (named, never faked):",
        "",
        "- beta, damping, delay: lone",
        "- alpha, scale, harmonic: second",
    ]) + "\n"


def test_the_module_prints_the_table(capsys, fake):
    assert catalogue.main([]) == 0
    assert capsys.readouterr().out == catalogue.markdown_table()


# ---- analysis/summary.py --------------------------------------------------------------------------------

def test_aggregate_leaves_out_missing_and_non_finite_values_and_counts_the_rest():
    runs = [{"peak": 4, "r2": None, "e": 1.0}, {"peak": 6.5, "r2": 0.25, "e": float("inf")},
            {"peak": 5.0, "r2": 0.75, "e": 3.0}, {"peak": 4.5, "r2": float("nan"), "e": 2.0}]
    out = summary.aggregate(runs, ["peak", "r2", "e"])
    assert out["peak"] == pytest.approx(statistics.mean([4, 6.5, 5.0, 4.5]))
    assert out["peak_sd"] == pytest.approx(statistics.stdev([4, 6.5, 5.0, 4.5]))  # the sample SD (n - 1)
    assert out["peak_n"] == 4 and out["peak_runs"] == [4.0, 6.5, 5.0, 4.5]
    assert out["r2"] == pytest.approx(0.5) and out["r2_sd"] == pytest.approx(statistics.stdev([0.25, 0.75]))
    assert out["r2_n"] == 2
    assert math.isnan(out["r2_runs"][0]) and math.isnan(out["r2_runs"][3]) and out["r2_runs"][1:3] == [0.25, 0.75]
    assert out["e"] == pytest.approx(2.0) and out["e_n"] == 3 and out["e_runs"][1] == math.inf
    assert set(out) == {f"{k}{s}" for k in ("peak", "r2", "e") for s in ("", "_sd", "_n", "_runs")}
    assert all(isinstance(out[f"{k}_n"], int) and isinstance(out[k], float) for k in ("peak", "r2", "e"))


def test_aggregate_of_one_finite_value_has_no_sd_and_of_none_no_mean():
    out = summary.aggregate([{"a": 2.0, "b": None}, {"a": None, "b": None}], ["a", "b"])
    assert out["a"] == 2.0 and math.isnan(out["a_sd"]) and out["a_n"] == 1
    assert math.isnan(out["b"]) and math.isnan(out["b_sd"]) and out["b_n"] == 0
    two = summary.aggregate([{"a": 1.0}, {"a": 3.0}], ["a"])
    assert two["a_sd"] == pytest.approx(math.sqrt(2.0)) and two["a_n"] == 2


def test_aggregate_of_keys_with_one_value_or_none_warns_nothing():
    # a key no run reached (an R^2 of a stage never reached) is an ordinary case, not a numpy warning in the log
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = summary.aggregate([{"a": 1.0, "b": None}], ["a", "b"])
    assert math.isnan(out["a_sd"]) and math.isnan(out["b"]) and math.isnan(out["b_sd"])


def _runs(folder, summaries):
    for run, s in summaries.items():
        (folder / run).mkdir()
        (folder / run / "summary.json").write_text(json.dumps(s))


def test_read_run_summaries_reads_each_run_in_the_order_asked_and_names_a_missing_one(tmp_path):
    _runs(tmp_path, {"seed1": {"peak": 1.0}, "seed2": {"peak": 2.0}})
    got = summary.read_run_summaries(str(tmp_path), ["seed2", "seed1"])
    assert list(got) == ["seed2", "seed1"] and got["seed1"] == {"peak": 1.0}
    with pytest.raises(AnalysisInputError, match=r"seed3.summary\.json: missing \(did run 'seed3' fail\?\)"):
        summary.read_run_summaries(str(tmp_path), ["seed1", "seed3"])


def test_the_aggregate_command_writes_and_prints_the_runs_mean_and_spread(tmp_path, capsys):
    _runs(tmp_path, {"seed1": {"peak": 4.0, "r2": 0.5, "other": 1}, "seed2": {"peak": 6.0, "r2": 0.7}})
    out = tmp_path / "summary.json"
    assert cli.main(["aggregate", str(tmp_path), "--runs", "seed1", "seed2", "--keys", "peak", "r2",
                     "--out", str(out), "--json"]) == 0
    written = json.loads(out.read_text())
    assert written["runs"] == ["seed1", "seed2"]
    assert written["peak"] == pytest.approx(5.0) and written["peak_sd"] == pytest.approx(math.sqrt(2.0))
    assert written["r2"] == pytest.approx(0.6) and written["r2_n"] == 2 and "other" not in written
    assert json.loads(capsys.readouterr().out) == written
    # without --json: one aligned line a key
    assert cli.main(["aggregate", str(tmp_path), "--runs", "seed1", "--keys", "peak", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"{'runs':>24}: [\"seed1\"]" and lines[1] == f"{'peak':>24}: 4"
    assert json.loads(out.read_text())["peak_n"] == 1


def test_the_aggregate_command_names_every_missing_key_and_its_file_and_writes_nothing(tmp_path, capsys):
    _runs(tmp_path, {"seed1": {"peak": 4.0, "r2": 0.5}, "seed2": {"peak": 6.0}})
    out = tmp_path / "summary.json"
    assert cli.main(["aggregate", str(tmp_path), "--runs", "seed1", "seed2", "--keys", "peak", "r2", "sd",
                     "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"no key sd in {tmp_path / 'seed1' / 'summary.json'}" in err
    assert not out.exists()
    assert cli.main(["aggregate", str(tmp_path), "--runs", "seed2", "--keys", "peak", "r2", "sd",
                     "--out", str(out)]) == 2
    assert f"no key r2, sd in {tmp_path / 'seed2' / 'summary.json'}" in capsys.readouterr().err
    assert cli.main(["aggregate", str(tmp_path), "--runs", "seed9", "--keys", "peak", "--out", str(out)]) == 2
    assert "did run 'seed9' fail?" in capsys.readouterr().err and not out.exists()


def test_the_aggregate_command_needs_its_keys(tmp_path, capsys):
    _runs(tmp_path, {"seed1": {"peak": 4.0}})
    with pytest.raises(SystemExit) as stop:
        cli.main(["aggregate", str(tmp_path), "--runs", "seed1", "--out", str(tmp_path / "s.json")])
    assert stop.value.code == 2
    assert "the following arguments are required: --keys" in capsys.readouterr().err
