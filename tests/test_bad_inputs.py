"""The bad inputs of issue 27, each tried as a user would type it: every one stops before any simulation
with exit 2 and one line naming the input, and leaves nothing under results/ (docs/checks.md)."""
import os
import subprocess
import sys

import pytest

from analysis import catalogue
from conftest import ROOT, requires_yade, run_yade

SPECIMEN, RESISTANCE, TRACK, BED = (f"yade_scripts/{n}.py" for n in ("specimen", "resistance", "track", "bed"))


def _inputs(tmp):
    """(script, words, the name the message must hold); ``{tmp}`` is a folder of prepared bad files."""
    return [
        (SPECIMEN, ["dt_safety=2.5"], "dt_safety"),
        (RESISTANCE, ["run_dt_safety=2.5"], "run_dt_safety"),
        (TRACK, ["run_dt_safety=2.5"], "run_dt_safety"),
        (SPECIMEN, [f"results_dir={tmp}/a_file"], "results_dir"),
        (SPECIMEN, [f"results_dir={tmp}/a_file/below"], "results_dir"),
        (SPECIMEN, ["run_name=a/b"], "run_name"),
        (SPECIMEN, ["run_name=../../escaped"], "run_name"),
        (BED, ["seed=abc", "dry_run=True"], "seed"),
        (BED, ["seed=-1", "dry_run=True"], "seed"),
        (BED, ["asphalt_thickness_m=5", "dry_run=True"], "asphalt_thickness_m"),
        (BED, ["local_damping=5", "dry_run=True"], "local_damping"),
        (SPECIMEN, ["density_scaling=abc"], "density_scaling"),
        (SPECIMEN, ["density_scaling=1e400"], "density_scaling"),
        (SPECIMEN, ["gradation_sieves_mm=abc"], "gradation_sieves_mm"),
        (SPECIMEN, [f"calibration={tmp}"], "calibration"),
        (SPECIMEN, [f"calibration={tmp}/bad.json"], "calibration"),
        (SPECIMEN, [f"calibration={tmp}/list.json"], "calibration"),
        (RESISTANCE, ["shoulder_pressure_coefficient=abc"], "shoulder_pressure_coefficient"),
        (RESISTANCE, ["sleeper_uplift_stiffness_kN_mm=abc"], "sleeper_uplift_stiffness_kN_mm"),
        (TRACK, ["load=5"], "load"),
        (TRACK, ["boundary='absorbing'"], "boundary"),
        (TRACK, [f"load={tmp}/huge.csv"], "huge.csv"),
        (SPECIMEN, ["no_such_parameter=1"], "no_such_parameter"),
    ] + _switches_just_outside()


def _switches_just_outside():
    """Every closed-loop switch just outside its catalogue range, in its experiment's script."""
    script = {"specimen": SPECIMEN, "resistance": RESISTANCE, "track": TRACK}
    cases = []
    for name, switch in catalogue.switches().items():
        lo, hi = switch.bounds
        outside = [hi * 1.001] + ([lo * 0.999] if lo > 0 else [-1e-9])
        cases += [(script[catalogue.experiment_of(name)], [f"{name}={v!r}"], name) for v in outside]
    return cases


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    (tmp / "a_file").write_text("not a folder\n")
    (tmp / "bad.json").write_text("{not json\n")
    (tmp / "list.json").write_text("[1, 2]\n")
    (tmp / "huge.csv").write_text("time_s,force_kN\n0,0\n0.001,1e400\n0.002,0\n")
    return tmp


@requires_yade
@pytest.mark.parametrize("case", range(len(_inputs("T"))))
def test_a_bad_input_stops_before_the_run_naming_it(bad_files, tmp_path, case):
    script, words, name = _inputs(str(bad_files))[case]
    results = tmp_path / "results"
    args = ["resolution=smoke", *words]
    if not any(w.startswith("results_dir=") for w in words):
        args.append(f"results_dir={results}")
    if script != SPECIMEN:
        args.append(f"cache_dir={tmp_path / 'cache'}")
    before = set(os.listdir(tmp_path))
    out = run_yade(script, *args, cwd=str(tmp_path), timeout=120)
    assert out.returncode == 2, (words, out.stdout[-800:] + out.stderr[-800:])
    prefix = os.path.basename(script)[:-3] + ":"
    lines = [l for l in out.stderr.splitlines() if l.startswith(prefix)]
    assert len(lines) == 1 and name in lines[0], (words, out.stderr[-800:])
    assert "Traceback" not in out.stderr, (words, out.stderr[-1500:])
    assert set(os.listdir(tmp_path)) == before and not results.exists(), (words, os.listdir(tmp_path))
    assert not os.path.exists(os.path.join(os.path.dirname(str(tmp_path)), "escaped"))


# the analysis CLI, the same rule: exit 2, one line naming the file or value, no traceback
def _cli_cases(tmp):
    return [
        (["fit-stress-strain", f"{tmp}/binary.csv"], "binary.csv"),
        (["fit-stress-strain", str(tmp)], str(tmp)),
        (["fit-stress-strain", f"{tmp}/back.csv"], "back.csv"),
        (["fit-stress-strain", f"{tmp}/huge_ss.csv"], "huge_ss.csv"),
        (["fit-resistance", f"{tmp}/huge_r.csv"], "huge_r.csv"),
        (["report", "--results", os.path.join(ROOT, "tests", "fixtures", "report_results"), "--out",
          f"{tmp}/a_file/report"], "a_file"),
    ]


@pytest.fixture(scope="module")
def cli_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    (tmp / "a_file").write_text("x\n")
    (tmp / "binary.csv").write_bytes(bytes(range(256)) * 4)
    strain = [0.001 * i for i in range(1, 41)]
    rows = "\n".join(f"{e},{80 * e * (1 - e / 0.04):.6f}" for e in strain)
    (tmp / "ss.csv").write_text("strain,stress_MPa\n" + rows + "\n")
    (tmp / "back.csv").write_text("strain,stress_MPa\n0.001,0.1\n0.003,0.3\n0.002,0.2\n0.004,0.35\n")
    (tmp / "huge_ss.csv").write_text("strain,stress_MPa\n" + "\n".join(f"{e},{1e300 * e}" for e in strain) + "\n")
    (tmp / "huge_r.csv").write_text("displacement_mm,resistance_kN\n" + "\n".join(
        f"{0.1 * i},{1e300 * i}" for i in range(1, 41)) + "\n")
    return tmp


@pytest.mark.parametrize("case", range(len(_cli_cases("T"))))
def test_the_analysis_cli_names_a_bad_input_in_one_line(cli_files, case):
    argv, name = _cli_cases(str(cli_files))[case]
    out = subprocess.run([sys.executable, "-m", "analysis", *argv], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)
    assert out.returncode == 2, (argv, out.stdout[-500:], out.stderr[-800:])
    assert "Traceback" not in out.stderr and name in out.stderr, (argv, out.stderr[-800:])
    assert len(out.stderr.strip().splitlines()) == 1, (argv, out.stderr)
