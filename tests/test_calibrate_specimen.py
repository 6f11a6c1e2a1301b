"""calibration/specimen/calibrate.main in-process (no yade), on a stand-in specimen whose answer is known.

The stand-in's curve scales with the common factor k on the moduli, as a quasi-static bonded model does,
and its peak grows with the law's peak knob (CohFrict's ``bond_ductility``, Cpm's ``crack_onset_strain``)
as knob**beta: peak = k P0 (knob / knob0)**beta, secant modulus = k M0. Each test recomputes the steps the
driver must take from the driver's own rule (its docstring), not from its output.
"""
import json
import math
import os
import time

import pytest

from calibration.specimen import calibrate
from lib import knobs

TARGET = calibrate.lab_targets()
START = {"cohfrict": {"mortar_young_Pa": 3e8, "aggregate_young_Pa": 3e9, "platen_young_Pa": 3e9,
                      "mortar_bond_normal_Pa": 1.5e7, "mortar_bond_shear_Pa": 1.5e7, "film_bond_normal_Pa": 7.5e6,
                      "film_bond_shear_Pa": 7.5e6, "bond_ductility": 0.2, "alpha_kr": 0.5},
         "cpm": {"mortar_young_Pa": 3e8, "aggregate_young_Pa": 3e9, "platen_young_Pa": 3e9, "shear_cohesion_Pa": 1e7,
                 "crack_onset_strain": 0.04, "relative_ductility": 6.0}}


class StandIn:
    """run_batch's stand-in: every seed's summary from the closed form, recording each call."""

    def __init__(self, law, p0, m0, beta, noise=()):
        self.law, self.p0, self.m0, self.beta, self.noise = law, p0, m0, beta, list(noise)
        self.calls = []

    def __call__(self, cal, seeds, resolution, results, tag, engine, bond_law):
        self.calls.append({"cal": dict(cal), "seeds": list(seeds), "resolution": resolution, "tag": tag,
                           "bond_law": bond_law})
        knob = calibrate.PEAK_KNOB[self.law][0]
        start = START[self.law]
        k = cal["mortar_young_Pa"] / start["mortar_young_Pa"]
        scale = 1.0 + (self.noise.pop(0) if self.noise else 0.0)
        peak = k * self.p0 * (cal[knob] / start[knob]) ** self.beta * scale
        return [{"peak_stress_MPa": peak, "secant_modulus_at_half_peak_MPa": k * self.m0} for _ in seeds]


def _run(tmp_path, monkeypatch, law, stand_in, *argv):
    start = tmp_path / "start.json"
    start.write_text(json.dumps({"_about": "a stand-in", **START[law]}))
    out = tmp_path / "out.json"
    monkeypatch.setattr(calibrate, "run_batch", stand_in)
    calibrate.main(["--bond-law", law, "--start", str(start), "--output", str(out), "--results", str(tmp_path / "r"),
                    *argv])
    return json.loads(out.read_text())


@pytest.mark.parametrize("law, beta_true", [("cohfrict", 0.3), ("cpm", 1.0)])
def test_the_first_step_is_the_modulus_ratio_and_the_peak_rule_with_the_laws_first_beta(tmp_path, monkeypatch, law,
                                                                                         beta_true):
    stand_in = StandIn(law, p0=4.0, m0=100.0, beta=beta_true)
    record = _run(tmp_path, monkeypatch, law, stand_in, "--iterations", "2")
    knob, beta_first, _ = calibrate.PEAK_KNOB[law]
    first, second = stand_in.calls[0]["cal"], stand_in.calls[1]["cal"]
    k = TARGET["secant_modulus_at_half_peak_MPa"] / 100.0
    for name in knobs.SPECIMEN_MODULI + knobs.SPECIMEN_STRENGTHS_OF[law]:
        assert second[name] == pytest.approx(k * first[name], rel=1e-12), name
    assert second[knob] == pytest.approx(first[knob] * (TARGET["peak_stress_MPa"] / (4.0 * k)) ** (1 / beta_first),
                                         rel=1e-12)
    # the runs: the law, the resolution and the seeds asked for, one tag per iteration
    assert [c["tag"] for c in stand_in.calls] == ["it0", "it1"]
    assert all(c["bond_law"] == law and c["resolution"] == "default" and c["seeds"] == calibrate.study_seeds()
               for c in stand_in.calls)
    # the record: the last values run, the law, and each iteration's figures beside its values
    assert record["_calibrated"]["bond_law"] == law and record["_about"] == "a stand-in"
    assert record[knob] == second[knob] and record["mortar_young_Pa"] == second["mortar_young_Pa"]
    history = record["_calibrated"]["history"]
    assert [h["iteration"] for h in history] == [0, 1]
    assert history[0][knob] == START[law][knob] and history[1]["scale_k"] == pytest.approx(k, rel=1e-12)
    assert history[0]["peak_stress_MPa"] == pytest.approx(4.0)


@pytest.mark.parametrize("law", ["cohfrict", "cpm"])
def test_it_reaches_both_targets_and_stops_there(tmp_path, monkeypatch, law):
    stand_in = StandIn(law, p0=4.0, m0=100.0, beta=0.6)
    record = _run(tmp_path, monkeypatch, law, stand_in, "--iterations", "8")
    last = record["_calibrated"]["history"][-1]
    for key in TARGET:
        assert abs(last[key] / TARGET[key] - 1) < 0.03, key
    before = record["_calibrated"]["history"][:-1]
    assert all(max(abs(h[key] / TARGET[key] - 1) for key in TARGET) >= 0.03 for h in before), "stops at the first hit"
    assert len(stand_in.calls) == len(record["_calibrated"]["history"]) < 8


@pytest.mark.parametrize("law, beta_min", [("cohfrict", 0.1), ("cpm", 0.5)])
def test_a_flat_peak_holds_the_secant_beta_at_the_laws_floor(tmp_path, monkeypatch, law, beta_min):
    # the peak does not answer the knob (beta 0): the secant estimate is 0, and the third run's knob steps with
    # the law's floor
    stand_in = StandIn(law, p0=4.0, m0=TARGET["secant_modulus_at_half_peak_MPa"], beta=0.0)
    _run(tmp_path, monkeypatch, law, stand_in, "--iterations", "3")
    assert calibrate.PEAK_KNOB[law][2][0] == beta_min
    knob = calibrate.PEAK_KNOB[law][0]
    second, third = stand_in.calls[1]["cal"][knob], stand_in.calls[2]["cal"][knob]
    assert third == pytest.approx(second * (TARGET["peak_stress_MPa"] / 4.0) ** (1 / beta_min), rel=1e-9)


@pytest.mark.parametrize("law, beta_max", [("cohfrict", 2.0), ("cpm", 2.0)])
def test_a_steep_peak_holds_the_secant_beta_at_the_laws_ceiling(tmp_path, monkeypatch, law, beta_max):
    stand_in = StandIn(law, p0=4.0, m0=TARGET["secant_modulus_at_half_peak_MPa"], beta=6.0)
    _run(tmp_path, monkeypatch, law, stand_in, "--iterations", "3")
    knob = calibrate.PEAK_KNOB[law][0]
    calls = [c["cal"][knob] for c in stand_in.calls]
    peak1 = 4.0 * (calls[1] / calls[0]) ** 6.0
    assert calls[2] == pytest.approx(calls[1] * (TARGET["peak_stress_MPa"] / peak1) ** (1 / beta_max), rel=1e-9)


def test_the_tolerance_edge_on_both_sides(tmp_path, monkeypatch):
    # the first run misses the peak by 2.9 % (stop) or 3.1 % (go on), the modulus on target
    for miss, runs in ((0.029, 1), (0.031, 2)):
        stand_in = StandIn("cpm", p0=TARGET["peak_stress_MPa"] * (1 + miss), m0=TARGET["secant_modulus_at_half_peak_MPa"],
                           beta=1.0)
        _run(tmp_path, monkeypatch, "cpm", stand_in, "--iterations", "2")
        assert len(stand_in.calls) == runs, miss


def test_not_within_tolerance_is_said_and_the_last_values_run_are_written(tmp_path, monkeypatch, capsys):
    # a noisy stand-in (the seeds' mean moving by 10 % from run to run) never settles in two iterations
    stand_in = StandIn("cpm", p0=4.0, m0=100.0, beta=1.0, noise=(0.0, 0.1))
    record = _run(tmp_path, monkeypatch, "cpm", stand_in, "--iterations", "2")
    printed = capsys.readouterr().out
    assert ("calibrate: not within tolerance after 2 iterations; the last values run are written, see "
            "_calibrated.history") in printed
    assert record["crack_onset_strain"] == stand_in.calls[-1]["cal"]["crack_onset_strain"]
    assert len(record["_calibrated"]["history"]) == 2


def test_a_start_ductility_replaces_the_files(tmp_path, monkeypatch):
    stand_in = StandIn("cohfrict", p0=TARGET["peak_stress_MPa"], m0=TARGET["secant_modulus_at_half_peak_MPa"], beta=0.0)
    record = _run(tmp_path, monkeypatch, "cohfrict", stand_in, "--iterations", "1", "--ductility", "0.35")
    assert stand_in.calls[0]["cal"]["bond_ductility"] == 0.35 and record["bond_ductility"] == 0.35


@pytest.mark.parametrize("law", ["cohfrict", "cpm"])
def test_the_start_and_output_default_to_the_laws_file(tmp_path, monkeypatch, law):
    files = {name: tmp_path / f"{name}.json" for name in calibrate.PARAMETERS}
    for name, path in files.items():
        path.write_text(json.dumps({"_about": name, **START[name]}))
    monkeypatch.setattr(calibrate, "PARAMETERS", {name: str(path) for name, path in files.items()})
    stand_in = StandIn(law, p0=TARGET["peak_stress_MPa"], m0=TARGET["secant_modulus_at_half_peak_MPa"], beta=1.0)
    monkeypatch.setattr(calibrate, "run_batch", stand_in)
    calibrate.main(["--bond-law", law, "--iterations", "1", "--results", str(tmp_path / "r")])
    written = json.loads(files[law].read_text())
    assert written["_about"] == law and written["_calibrated"]["bond_law"] == law
    other = next(name for name in files if name != law)
    assert "_calibrated" not in json.loads(files[other].read_text())
    assert math.isclose(stand_in.calls[0]["cal"]["mortar_young_Pa"], START[law]["mortar_young_Pa"])


def test_the_defaults_the_studys_seeds_four_iterations_the_default_resolution_and_the_engine_from_the_environment(
        tmp_path, monkeypatch):

    # a stand-in whose mean jumps by 10 % every run never settles: the default number of iterations all run
    stand_in = StandIn("cpm", p0=4.0, m0=100.0, beta=1.0, noise=(0.0, 0.1, -0.1, 0.1, -0.1))
    seen = []
    monkeypatch.setattr(calibrate, "run_batch", lambda *args, **kwargs: (seen.append((args, kwargs)), stand_in(*args, **kwargs))[1])
    monkeypatch.setenv("ENGINE", "slurm")
    start = tmp_path / "start.json"
    start.write_text(json.dumps(START["cpm"]))  # no _about
    out = tmp_path / "out.json"
    monkeypatch.chdir(tmp_path)  # the default results folder is the repository's, wherever the command runs
    monkeypatch.setenv("TZ", "Asia/Tokyo")  # 9 h from UTC: the record's stamp must still be UTC
    time.tzset()
    try:
        calibrate.main(["--bond-law", "cpm", "--start", str(start), "--output", str(out)])
    finally:
        monkeypatch.delenv("TZ")
        time.tzset()
    assert len(seen) == 4
    args, kwargs = seen[0]
    cal, seeds, resolution, results, tag, engine = args[:6]
    # the study's seeds: the specimen table's seed column, read here from the file itself
    rows = [line.split() for line in open(os.path.join(calibrate.ROOT, "yade_scripts", "specimen.table"))
            if line.strip() and not line.startswith("#")]
    table_seeds = [int(row[rows[0].index("seed")]) for row in rows[1:]]
    assert len(table_seeds) >= 8 and seeds == table_seeds
    assert resolution == "default" and tag == "it0" and engine == "slurm"
    assert results == os.path.join(calibrate.ROOT, "results", "calibration")
    assert not any(k.startswith("_") for k in cal), "the file's records are not calibration values"
    record = json.loads(out.read_text())
    assert record["_about"] == ""
    stamp = record["_calibrated"]
    assert stamp["resolution"] == "default" and stamp["targets"] == TARGET
    import calendar
    assert abs(calendar.timegm(time.strptime(stamp["date_utc"], "%Y-%m-%dT%H:%M:%SZ")) - time.time()) < 120
    assert all(h["seeds"] == table_seeds for h in stamp["history"])


def test_the_secant_beta_is_the_peak_per_unit_k_over_the_knob_from_the_last_two_runs(tmp_path, monkeypatch):
    # modulus off target, so k moves between runs and must drop out of the secant; four runs, so the fourth
    # step's secant is from the second and third runs, not the first
    stand_in = StandIn("cohfrict", p0=4.0, m0=80.0, beta=0.6, noise=(0.0, 0.02, -0.03, 0.01))
    _run(tmp_path, monkeypatch, "cohfrict", stand_in, "--iterations", "4", "--tolerance", "1e-6")
    knob = "bond_ductility"
    runs = [(c["cal"][knob], c["cal"]["mortar_young_Pa"] / START["cohfrict"]["mortar_young_Pa"]) for c in stand_in.calls]
    peaks = [4.0 * k * (d / 0.2) ** 0.6 * (1 + n) for (d, k), n in zip(runs, (0.0, 0.02, -0.03, 0.01))]
    (d2, k2), (d3, k3) = runs[1], runs[2]
    beta = math.log((peaks[2] / k3) / (peaks[1] / k2)) / math.log(d3 / d2)
    k_step = TARGET["secant_modulus_at_half_peak_MPa"] / (80.0 * k3)
    expected = d3 * (TARGET["peak_stress_MPa"] / (peaks[2] * k_step)) ** (1 / min(2.0, max(0.1, beta)))
    assert 0.1 < beta < 2.0
    assert runs[3][0] == pytest.approx(expected, rel=1e-9)


def test_each_iteration_prints_its_errors_and_the_end_prints_the_file(tmp_path, monkeypatch, capsys):
    stand_in = StandIn("cpm", p0=TARGET["peak_stress_MPa"] * 1.2, m0=TARGET["secant_modulus_at_half_peak_MPa"] * 0.8,
                       beta=1.0)
    _run(tmp_path, monkeypatch, "cpm", stand_in, "--iterations", "2")
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (f"calibrate: iteration 0: peak {TARGET['peak_stress_MPa'] * 1.2:.3f} MPa (+20.0%), modulus "
                        f"{TARGET['secant_modulus_at_half_peak_MPa'] * 0.8:.1f} MPa (-20.0%), crack_onset_strain 0.04")
    assert lines[-1] == f"calibrate: wrote {tmp_path / 'out.json'}"


def test_without_a_law_it_calibrates_cohfrict_and_the_local_engine(tmp_path, monkeypatch):
    files = {name: tmp_path / f"{name}.json" for name in calibrate.PARAMETERS}
    for name, path in files.items():
        path.write_text(json.dumps({"_about": name, **START[name]}))
    monkeypatch.setattr(calibrate, "PARAMETERS", {name: str(path) for name, path in files.items()})
    monkeypatch.delenv("ENGINE", raising=False)
    stand_in = StandIn("cohfrict", p0=TARGET["peak_stress_MPa"], m0=TARGET["secant_modulus_at_half_peak_MPa"], beta=0.3)
    engines = []
    monkeypatch.setattr(calibrate, "run_batch", lambda *a, **k: (engines.append(a[5]), stand_in(*a, **k))[1])
    calibrate.main(["--iterations", "1", "--results", str(tmp_path / "r")])
    assert stand_in.calls[0]["bond_law"] == "cohfrict" and engines == ["local"]
    assert "_about" not in stand_in.calls[0]["cal"], "the file's records are not calibration values"
    assert json.loads(files["cohfrict"].read_text())["_calibrated"]["bond_law"] == "cohfrict"


@pytest.mark.parametrize("argv, name", [(["--bond-law", "glue"], "argument --bond-law"), (["--engine", "cloud"], "argument --engine"),
                                        (["--bond-law", "cpm", "--ductility", "0.2"], "--ductility is the CohFrict bonds' plastic opening")])
def test_a_bad_option_is_refused_before_any_run(tmp_path, monkeypatch, capsys, argv, name):
    stand_in = StandIn("cpm", p0=5.0, m0=88.0, beta=1.0)
    monkeypatch.setattr(calibrate, "run_batch", stand_in)
    with pytest.raises(SystemExit) as stop:
        calibrate.main([*argv, "--output", str(tmp_path / "out.json")])
    assert stop.value.code == 2 and f"error: {name}" in capsys.readouterr().err
    assert stand_in.calls == [] and not (tmp_path / "out.json").exists()


@pytest.mark.parametrize("engine", ["local", "slurm"])
def test_either_engine_named_reaches_the_runs(tmp_path, monkeypatch, engine):
    stand_in = StandIn("cpm", p0=TARGET["peak_stress_MPa"], m0=TARGET["secant_modulus_at_half_peak_MPa"], beta=1.0)
    engines = []
    monkeypatch.setattr(calibrate, "run_batch", lambda *a, **k: (engines.append(a[5]), stand_in(*a, **k))[1])
    start = tmp_path / "start.json"
    start.write_text(json.dumps(START["cpm"]))
    calibrate.main(["--bond-law", "cpm", "--engine", engine, "--iterations", "1", "--start", str(start),
                    "--output", str(tmp_path / "out.json"), "--results", str(tmp_path / "r"), "--seeds", "3", "5"])
    assert engines == [engine] and stand_in.calls[0]["seeds"] == [3, 5]
