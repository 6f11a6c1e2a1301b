"""GrainLearning drives the specimen (calibration/grainlearning.py, lib/knobs.py, lib/observations.py).

Without GrainLearning: the knobs, the observation files, the reference file, and the callback running a
table of GrainLearning's layout through the sweep runner (a failed row fails it and writes no
observations). With GrainLearning's venv (make gl-venv, which make test tries first): the docs' script
calibrates the specimen at smoke resolution.
"""
import json
import os
import subprocess
import types

import numpy as np
import pandas as pd
import pytest

from calibration import grainlearning as gl
from conftest import ROOT, SMOKE_BED_ARGS, requires_yade, run_yade
from lib import knobs, observations

SPECIMEN = gl.CONTRACTS["specimen"]
GL_PYTHON = os.path.join(ROOT, ".venv-gl", "bin", "python")


def test_the_cpm_knobs_scale_its_moduli_and_cohesion_and_set_its_relative_ductility():
    cal = json.load(open(os.path.join(ROOT, "calibration", "specimen", "parameters_cpm.json")))
    cal = {k: v for k, v in cal.items() if not k.startswith("_")}
    out = knobs.apply_specimen(cal, 1.25, 0.0, "cpm")
    scaled = knobs.SPECIMEN_MODULI + knobs.SPECIMEN_STRENGTHS_CPM
    for name in scaled:
        assert out[name] == pytest.approx(1.25 * cal[name], rel=1e-12)
    # Cpm's tensile strength is E x the onset strain: the moduli carry it, the strain stays
    assert {k: out[k] for k in set(cal) - set(scaled)} == {k: cal[k] for k in set(cal) - set(scaled)}
    assert out["crack_onset_strain"] == cal["crack_onset_strain"]
    ductile = knobs.apply_specimen(cal, 1.0, 7.0, "cpm")
    assert ductile["relative_ductility"] == 7.0 and "bond_ductility" not in ductile


def read_gl(path):
    """A GrainLearning text file as GrainLearning reads it: a '# ' header, space-separated numbers."""
    with open(path) as stream:
        header = stream.readline()
    assert header.startswith("# ")
    return dict(zip(header[2:].split(), np.genfromtxt(path, ndmin=2).T))


def test_the_specimen_knobs_scale_the_calibration_file():
    cal = json.load(open(os.path.join(ROOT, "calibration", "specimen", "parameters.json")))
    cal = {k: v for k, v in cal.items() if not k.startswith("_")}
    out = knobs.apply_specimen(cal, 1.25, 0.0)
    for name in knobs.SPECIMEN_MODULI + knobs.SPECIMEN_STRENGTHS:
        assert out[name] == pytest.approx(1.25 * cal[name], rel=1e-12)
    untouched = set(cal) - set(knobs.SPECIMEN_MODULI + knobs.SPECIMEN_STRENGTHS)
    assert {k: out[k] for k in untouched} == {k: cal[k] for k in untouched}  # ductility 0: the file's
    assert knobs.apply_specimen(cal, 1.0, 0.3)["bond_ductility"] == 0.3
    assert cal == {k: v for k, v in json.load(open(os.path.join(ROOT, "calibration", "specimen",
                                                                 "parameters.json"))).items() if not k.startswith("_")}


def test_observation_files_in_grainlearnings_format(tmp_path):
    grid = np.array([0.001, 0.01, 0.02])
    y = observations.on_grid([0.0, 0.015, 0.03], [0.0, 3.0, 1.5], grid)
    np.testing.assert_allclose(y, [0.2, 2.0, 2.5])  # linear between the run's samples
    sim, par = observations.write_grainlearning(str(tmp_path), "specimen_Iter0_Sample1", "strain", grid,
                                                {"stress_MPa": y}, {"stiffness_strength_factor": 1.1, "bond_ductility": 0.2})
    data = read_gl(sim)
    np.testing.assert_allclose(data["strain"], grid)
    np.testing.assert_allclose(data["stress_MPa"], y)
    params = read_gl(par)
    assert params["stiffness_strength_factor"][0] == 1.1 and params["bond_ductility"][0] == 0.2
    assert sorted(os.listdir(tmp_path)) == ["specimen_Iter0_Sample1_param.txt", "specimen_Iter0_Sample1_sim.txt"]


def test_bad_observations_write_nothing(tmp_path):
    with pytest.raises(observations.ObservationError, match="NaN"):
        observations.write_grainlearning(str(tmp_path), "s", "strain", [0.1, 0.2], {"stress_MPa": [1.0, np.nan]}, {"a": 1})
    assert os.listdir(tmp_path) == []
    with pytest.raises(observations.ObservationError, match="covers x 0 to 0.02"):
        observations.on_grid([0.0, 0.02], [0.0, 1.0], [0.01, 0.03])  # a run short of the grid
    with pytest.raises(observations.ObservationError, match="observations"):
        observations.check("grainlarning", str(tmp_path))
    with pytest.raises(observations.ObservationError, match="obs_dir"):
        observations.check("grainlearning", "")
    with pytest.raises(observations.ObservationError, match="not a writable folder"):
        observations.check("grainlearning", str(tmp_path / "absent"))
    observations.check("", "")  # none asked: nothing to check


def test_the_reference_file_is_the_lab_curve_without_its_unloaded_start(tmp_path):
    path = gl.reference_file(SPECIMEN, str(tmp_path))
    ref = read_gl(path)
    lab = pd.read_csv(os.path.join(ROOT, SPECIMEN.reference))
    loaded = lab[lab["stress_MPa"] != 0]
    assert len(loaded) == len(lab) - 1  # only the zero-stress start is left out
    np.testing.assert_allclose(ref["strain"], loaded["strain"])
    np.testing.assert_allclose(ref["stress_MPa"], loaded["stress_MPa"])
    system = SPECIMEN.system(str(tmp_path), 6)
    assert system["param_names"] == ["stiffness_strength_factor", "bond_ductility"]
    assert all(lo < hi for lo, hi in zip(system["param_min"], system["param_max"]))
    assert system["ctrl_name"] == "strain" and system["obs_names"] == ["stress_MPa"]
    with pytest.raises(SystemExit, match="unknown experiment"):
        gl.contract("triaxial")


def _gl_table(path, rows, experiment="specimen"):
    """A table as grainlearning.tools.write_to_table writes it: !OMP_NUM_THREADS description key, then the knobs."""
    names = knobs.KNOBS[experiment]
    with open(path, "w") as stream:
        stream.write("!OMP_NUM_THREADS description key " + " ".join(names) + " \n")
        for j, values in enumerate(rows):
            stream.write(f" 1 {experiment}_Iter0_Sample{j} {j:9d} " + " ".join(f"{v:20.10e}" for v in values) + " \n")
    return str(path)


def test_every_contract_has_its_scripts_knobs_bounds_from_their_homes_and_a_reference(tmp_path):
    from calibration import loop
    from lib import bed_ranges

    for name, c in gl.CONTRACTS.items():
        assert tuple(q.name for q in c.parameters) == knobs.KNOBS[name]
        script = open(os.path.join(ROOT, c.script)).read()
        for q in c.parameters:  # a flat numeric parameter of the script, with a neutral default
            assert f"\n    {q.name}=0.0," in script or f"\n    {q.name}=1.0," in script, (name, q.name)
            assert q.low < q.high
            if q.name in loop.SWITCHES:
                assert (q.low, q.high) == tuple(loop.SWITCHES[q.name].bounds)
        ref = read_gl(gl.reference_file(c, str(tmp_path)))
        assert list(ref) == [c.control, *c.observed]
        assert len(ref[c.control]) >= 50 and np.all(np.diff(ref[c.control]) > 0)
    assert (gl.CONTRACTS["resistance"].parameters[0].low, gl.CONTRACTS["resistance"].parameters[0].high) == \
        bed_ranges.BALLAST_FRICTION_BOUNDS
    # the track's reference leaves out the instants where a fitted velocity is below 5 % of its peak
    track = read_gl(gl.reference_file(gl.CONTRACTS["track"], str(tmp_path)))
    for column in gl.CONTRACTS["track"].observed:
        v = np.abs(track[column])
        assert v.min() > 0.05 * v.max()
    assert 0.28 < track["time_s"][-1] <= 0.3 and len(track["time_s"]) < 301


def test_reference_rows_keep_a_point_just_above_the_floor_and_drop_one_just_below():
    frame = pd.DataFrame({"x": [0.0, 1.0, 2.0, 3.0, 4.0, 5.0], "y": [0.7, 0.0, -0.0499, -0.0501, -1.0, 0.5]})
    assert list(observations.reference_rows(frame, "x", ["y"], 0.05)["x"]) == [3.0, 4.0, 5.0]
    # floor 0: only zeros go, and the start (x = 0, where the model is not loaded) whatever its value
    assert list(observations.reference_rows(frame, "x", ["y"])["x"]) == [2.0, 3.0, 4.0, 5.0]


@pytest.mark.parametrize("value, overrides, ok", [
    (0.0, {}, True), (0.4, {}, True), (1.0, {}, True), (0.7, {}, True),
    (0.399, {}, False), (1.001, {}, False), (-0.1, {}, False), (0.7, {"ballast_friction": 0.6}, False),
    (0.0, {"ballast_friction": 0.6}, True),
])
def test_the_ballast_friction_knob_replaces_the_calibrations_within_its_bounds(value, overrides, ok):
    from lib import params as lp

    cal = {"ballast_friction": 0.6 if overrides else 0.5, "other": 1.0}
    p = {"ballast_friction": value, "calibration_overrides": overrides}
    if not ok:
        with pytest.raises(lp.ParameterError, match="ballast_friction"):
            lp.bed_knob(p, cal)
        return
    out = lp.bed_knob(p, cal)
    assert out["ballast_friction"] == (value if value else cal["ballast_friction"]) and out["other"] == 1.0
    assert cal["ballast_friction"] in (0.5, 0.6)  # the input is left alone


@requires_yade
def test_a_grainlearning_table_runs_through_the_sweep_and_a_failed_row_fails(tmp_path):
    # GrainLearning's layout (key column included) through the callback; max_strain=0.001 makes every row fail
    # ("no softening by strain 0.001") after a few hundred steps: the callback raises and no observations are written
    obs = tmp_path / "iter0"
    obs.mkdir()
    table = _gl_table(tmp_path / "specimen_Iter0_Samples.txt", [(1.0, 0.2)])
    calib = types.SimpleNamespace(system=types.SimpleNamespace(param_data_file=table, sim_data_sub_dir=str(obs)))
    run = gl.callback(SPECIMEN, "smoke", str(tmp_path / "results"), jobs=1, extra=("max_strain=0.001",))
    with pytest.raises(RuntimeError, match="1 sample\\(s\\) failed: specimen_Iter0_Sample0"):
        run(calib)
    assert os.listdir(obs) == []


@requires_yade
@pytest.mark.parametrize("args, message", [
    (("observations='grainlarning'",), "observations"),
    (("observations='grainlearning'",), "obs_dir"),
    (("stiffness_strength_factor=0",), "stiffness_strength_factor"),
    (("bond_ductility=-0.1",), "bond_ductility"),
    (("key='a'",), "key"),
])
def test_the_specimen_refuses_bad_calibration_settings_before_the_run(tmp_path, args, message):
    out = run_yade("yade_scripts/specimen.py", "resolution='smoke'", f"results_dir={str(tmp_path)!r}", *args, timeout=120)
    assert out.returncode == 2, out.stderr[-2000:]
    assert message in out.stderr
    assert not (tmp_path / "specimen").exists()


def _venv_has_grainlearning():
    if not os.path.exists(GL_PYTHON):
        return False
    return subprocess.run([GL_PYTHON, "-c", "import grainlearning"], capture_output=True).returncode == 0


@requires_yade
@pytest.mark.skipif(not _venv_has_grainlearning(), reason="GrainLearning's venv (.venv-gl) could not be made: "
                                                          "make gl-venv needs the PyPI registry")
def test_the_docs_script_calibrates_the_specimen_with_grainlearning(tmp_path):
    script = os.path.join(ROOT, "docs", "grainlearning_specimen.py")
    assert sum(1 for _ in open(script)) <= 25
    proc = subprocess.run([GL_PYTHON, script, str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    posterior = eval(proc.stdout.strip().splitlines()[-1])  # the script prints the posterior's dict
    for name, q in zip(("stiffness_strength_factor", "bond_ductility"), SPECIMEN.parameters):
        assert q.low <= posterior[name]["mean"] <= q.high and posterior[name]["sd"] >= 0
    sims = tmp_path / "calibration" / "specimen-docs" / "sim_data" / "iter0"
    assert len(list(sims.glob("specimen_Iter0_Sample*_sim.txt"))) == 4
    # each sample's run recorded its key and knobs, and ran on the calibration scaled by them
    for j in range(4):
        params = json.loads((tmp_path / "specimen" / f"specimen_Iter0_Sample{j}" / "params.json").read_text())
        p, cal = params["parameters"], params["calibration"]
        assert p["key"] == j
        base = json.load(open(os.path.join(ROOT, "calibration", "specimen", "parameters.json")))
        assert cal["mortar_young_Pa"] == pytest.approx(p["stiffness_strength_factor"] * base["mortar_young_Pa"])
        assert cal["bond_ductility"] == pytest.approx(p["bond_ductility"])


def _bed_words(smoke):
    """The smoke bed's seed and cache as table cells (literals: the sweep refuses anything else)."""
    return (*[w for w in SMOKE_BED_ARGS if not w.startswith("resolution=")], f"cache_dir={str(smoke['root'] / 'cache')!r}")


def _series_on(run_dir, x, y, grid):
    series = pd.read_csv(run_dir / "series.csv")
    return np.interp(grid, series[x], series[y])


@requires_yade
def test_the_resistance_writes_its_observations_on_the_insitu_grid_with_its_knobs(smoke, tmp_path):
    # one GrainLearning-layout row through the callback, on the smoke bed; the push was asked for 3 mm but
    # runs on to the in-situ curve's 6 mm, so nothing is extrapolated
    c = gl.CONTRACTS["resistance"]
    obs = tmp_path / "iter0"
    obs.mkdir()
    table = _gl_table(tmp_path / "resistance_Iter0_Samples.txt", [(0.65, 0.5, 30.0)], "resistance")
    calib = types.SimpleNamespace(system=types.SimpleNamespace(param_data_file=table, sim_data_sub_dir=str(obs)))
    gl.callback(c, "smoke", str(tmp_path / "results"), jobs=1, extra=(*_bed_words(smoke), "max_displacement_mm=3"))(calib)
    run = tmp_path / "results" / "resistance" / "resistance_Iter0_Sample0"
    sim = read_gl(obs / "resistance_Iter0_Sample0_sim.txt")
    ref = read_gl(gl.reference_file(c, str(tmp_path)))
    np.testing.assert_allclose(sim["displacement_mm"], ref["displacement_mm"])
    np.testing.assert_allclose(sim["resistance_kN"], _series_on(run, "displacement_mm", "resistance_kN",
                                                                ref["displacement_mm"]), rtol=1e-6, atol=1e-6)
    assert pd.read_csv(run / "series.csv")["displacement_mm"].max() >= 6.0
    par = read_gl(obs / "resistance_Iter0_Sample0_param.txt")
    assert [par[n][0] for n in knobs.KNOBS["resistance"]] == pytest.approx([0.65, 0.5, 30.0])
    params = json.loads((run / "params.json").read_text())
    assert params["bed_calibration"]["ballast_friction"] == pytest.approx(0.65)  # the knob reached the bed
    assert json.loads((run / "summary.json").read_text())["ballast_friction"] == pytest.approx(0.65)
    assert params["parameters"]["push_speed_m_s"] == pytest.approx(0.02)  # the contract's screening rate


@requires_yade
def test_the_track_writes_its_observations_on_table4s_grid_and_refuses_a_load_too_short(smoke, tmp_path):
    c = gl.CONTRACTS["track"]
    obs = tmp_path / "iter0"
    obs.mkdir()
    # a load shorter than Table 4's 0.3 s cannot give the observations: refused before the run
    out = run_yade(c.script, *smoke["common"], f"results_dir={tmp_path / 'results'}", "observations='grainlearning'",
                   f"obs_dir={str(obs)!r}", "cycles=2", timeout=120)
    assert out.returncode == 2 and "'cycles'" in out.stderr and "0.3 s of Table 4" in out.stderr, out.stderr[-1500:]
    table = _gl_table(tmp_path / "track_Iter0_Samples.txt", [(0.7, 0.1)], "track")
    calib = types.SimpleNamespace(system=types.SimpleNamespace(param_data_file=table, sim_data_sub_dir=str(obs)))
    gl.callback(c, "smoke", str(tmp_path / "results"), jobs=1, extra=_bed_words(smoke))(calib)
    run = tmp_path / "results" / "track" / "track_Iter0_Sample0"
    sim = read_gl(obs / "track_Iter0_Sample0_sim.txt")
    ref = read_gl(gl.reference_file(c, str(tmp_path)))
    assert list(sim) == ["time_s", *c.observed]
    np.testing.assert_allclose(sim["time_s"], ref["time_s"])
    for layer in ("sleeper", "ballast", "asphalt", "subgrade"):
        np.testing.assert_allclose(sim[f"velocity_{layer}_m_s"],
                                   _series_on(run, "time_s", f"{layer}_velocity_m_s", ref["time_s"]), rtol=1e-6, atol=1e-6)
    par = read_gl(obs / "track_Iter0_Sample0_param.txt")
    assert [par[n][0] for n in knobs.KNOBS["track"]] == pytest.approx([0.7, 0.1])
    params = json.loads((run / "params.json").read_text())
    assert params["bed_calibration"]["ballast_friction"] == pytest.approx(0.7)
    assert params["parameters"]["ballast_viscous_damping"] == pytest.approx(0.1)


@pytest.mark.parametrize("weights, pinned", [
    ([0.5, 0.5, 0.0, 0.0], True),            # two effective samples: at the edge
    ([0.52, 0.48, 0.0, 0.0], False),         # 1 / (0.52^2 + 0.48^2) = 1.997: just below it
    ([0.97, 0.01, 0.01, 0.01], False),       # one sample carries it
])
def test_a_posterior_resting_on_one_sample_pins_nothing(weights, pinned):
    # the weight on two samples close together: an SD far below 20 % of the 0-1 range in every case
    data = [[0.50, 0.30], [0.51, 0.31], [0.1, 0.9], [0.9, 0.1]]
    system = types.SimpleNamespace(param_names=["a", "b"], param_min=[0.0, 0.0], param_max=[1.0, 1.0], param_data=data)
    post = gl.posterior(types.SimpleNamespace(system=system, inference=types.SimpleNamespace(posterior=weights)))
    assert post["effective_sample_size"] == pytest.approx(1.0 / sum(w * w for w in weights))
    assert all(q["sd"] < 0.2 for q in post["parameters"].values())
    assert all(q["pinned"] == pinned for q in post["parameters"].values()), post
    assert [post["parameters"][n]["mean"] for n in ("a", "b")] == pytest.approx(np.array(weights) @ np.array(data))


def _posterior(weights, data, low=(0.0, 10.0), high=(1.0, 30.0)):
    system = types.SimpleNamespace(param_names=["a", "b"], param_min=list(low), param_max=list(high), param_data=data)
    return gl.posterior(types.SimpleNamespace(system=system, inference=types.SimpleNamespace(posterior=weights)))


def test_the_posterior_is_the_weighted_samples_moments():
    data = [[0.2, 12.0], [0.4, 20.0], [0.9, 28.0]]
    weights = [2.0, 1.0, 1.0]  # unnormalised, as GrainLearning may hand them over
    post = _posterior(weights, data)
    w = np.array(weights) / 4.0
    mean = w @ np.array(data)
    sd = np.sqrt(w @ (np.array(data) - mean) ** 2)
    for i, name in enumerate(("a", "b")):
        q = post["parameters"][name]
        assert q["mean"] == pytest.approx(mean[i], rel=1e-12) and q["sd"] == pytest.approx(sd[i], rel=1e-12)
        assert (q["low"], q["high"]) == ((0.0, 10.0)[i], (1.0, 30.0)[i])
    assert post["effective_sample_size"] == pytest.approx(1.0 / np.sum(w ** 2), rel=1e-12)
    assert post["samples"] == [{"a": 0.2, "b": 12.0, "weight": 0.5}, {"a": 0.4, "b": 20.0, "weight": 0.25},
                               {"a": 0.9, "b": 28.0, "weight": 0.25}]
    assert post["most_probable"] == {"a": 0.2, "b": 12.0}, "the sample of largest weight, not the first"
    assert _posterior([1.0, 1.0, 3.0], data)["most_probable"] == {"a": 0.9, "b": 28.0}


@pytest.mark.parametrize("share, pinned", [(0.99, True), (1.01, False)])
def test_pinned_is_an_sd_below_a_fifth_of_the_range(share, pinned):
    # two equal samples at mean -+ d: SD d; d at just under and just over PINNED_FRACTION of each range
    from calibration import loop

    d_a, d_b = share * loop.PINNED_FRACTION * 1.0, share * loop.PINNED_FRACTION * 20.0
    post = _posterior([1.0, 1.0], [[0.5 - d_a, 20.0 - d_b], [0.5 + d_a, 20.0 + d_b]])
    assert post["effective_sample_size"] == pytest.approx(2.0)
    assert post["parameters"]["a"]["sd"] == pytest.approx(d_a) and post["parameters"]["b"]["sd"] == pytest.approx(d_b)
    assert [post["parameters"][n]["pinned"] for n in ("a", "b")] == [pinned, pinned]


def test_the_contracts_system_entry_names_its_knobs_reference_and_folders(tmp_path):
    c = gl.CONTRACTS["resistance"]
    system = c.system(str(tmp_path / "gl"), 12.0)
    assert system["param_names"] == [q.name for q in c.parameters] == list(knobs.KNOBS["resistance"])
    assert system["param_min"] == [q.low for q in c.parameters] and system["param_max"] == [q.high for q in c.parameters]
    assert system["num_samples"] == 12 and isinstance(system["num_samples"], int)
    assert system["obs_data_file"] == str(tmp_path / "gl" / "resistance_reference.txt")
    assert os.path.exists(system["obs_data_file"]), "the reference is written where it is named"
    assert system["obs_names"] == ["resistance_kN"] and system["ctrl_name"] == "displacement_mm"
    assert system["sim_name"] == "resistance"
    assert system["sim_data_dir"] == str(tmp_path / "gl" / "sim_data") and system["sim_data_file_ext"] == ".txt"
    assert set(system) == {"param_names", "param_min", "param_max", "num_samples", "obs_data_file", "obs_names",
                           "ctrl_name", "sim_name", "sim_data_dir", "sim_data_file_ext"}


def test_a_switch_knob_takes_the_loops_bounds_unit_and_mechanism():
    from calibration import loop

    s = loop.SWITCHES["sleeper_uplift_stiffness_kN_mm"]
    q = gl._switch("sleeper_uplift_stiffness_kN_mm")
    assert (q.name, q.unit, q.low, q.high, q.meaning) == (s.name, s.unit, s.bounds[0], s.bounds[1], s.mechanism)
    assert isinstance(q.low, float) and isinstance(q.high, float)
    assert gl._switch("sleeper_uplift_stiffness_kN_mm", "the rails").meaning == "the rails"
    assert gl.contract("track") is gl.CONTRACTS["track"]
    with pytest.raises(SystemExit, match="unknown experiment 'bed'; known: specimen, resistance, track"):
        gl.contract("bed")


def test_a_reference_without_the_contracts_columns_is_refused_by_name(tmp_path):
    import dataclasses

    frame = pd.DataFrame({"strain": [0.0, 0.01, 0.02], "stress": [0.0, 1.0, 2.0]})  # no stress_MPa
    c = dataclasses.replace(gl.CONTRACTS["specimen"], frame=lambda: frame)
    with pytest.raises(SystemExit, match=r"has no column \['stress_MPa'\]"):
        gl.reference_file(c, str(tmp_path))
    assert not os.listdir(tmp_path), "nothing written"
