"""The analysis library's plumbing: its file reading and writing (analysis/io.py), its one command line
(analysis/cli.py: the result printer, the runs command, the fit-a-file helper, the parser, main's error
exits) and the paper's numbers (analysis/paper.py: its rows, trends and Eq. 1)."""
import glob
import json
import math
import os
import stat
import sys

import numpy as np
import pandas as pd
import pytest

from analysis import cli, io, paper
from analysis.io import AnalysisInputError


# --------------------------------------------------------------------------- io.checked_pair
def test_checked_pair_returns_float_arrays_of_its_inputs():
    x, y = io.checked_pair([0, 1, 2], (3, 4, 5), "time", "stress", 3)
    assert x.dtype == float and y.dtype == float
    assert x.tolist() == [0.0, 1.0, 2.0] and y.tolist() == [3.0, 4.0, 5.0]


@pytest.mark.parametrize("x, y, shapes", [
    ([0.0, 1.0, 2.0], [0.0, 1.0], "(3,) and (2,)"),
    ([[0.0, 1.0], [2.0, 3.0]], [[0.0, 1.0], [2.0, 3.0]], "(2, 2) and (2, 2)"),
])
def test_checked_pair_refuses_unequal_or_two_dimensional_arrays_by_name(x, y, shapes):
    with pytest.raises(AnalysisInputError) as error:
        io.checked_pair(x, y, "time", "stress", 1)
    assert str(error.value) == f"time and stress must be 1-D arrays of equal length (got shapes {shapes})"


def test_checked_pair_refuses_empty_arrays_in_its_unit():
    with pytest.raises(AnalysisInputError) as error:
        io.checked_pair([], [], "time", "velocity", 1, unit="samples")
    assert str(error.value) == "time and velocity: empty (no samples)"


@pytest.mark.parametrize("which", ["x", "y"])
def test_checked_pair_counts_the_non_finite_values_of_the_column_that_has_them(which):
    good, bad = [0.0, 1.0, 2.0, 3.0, 4.0], [0.0, np.nan, 2.0, np.inf, 4.0]
    x, y = (bad, good) if which == "x" else (good, bad)
    with pytest.raises(AnalysisInputError) as error:
        io.checked_pair(x, y, "strain", "stress", 2, what="curve", unit="rows")
    name = "strain" if which == "x" else "stress"
    assert str(error.value) == f"curve: {name} contains NaN or infinite values (2 of 5 rows)"


def test_checked_pair_accepts_the_range_limit_and_refuses_just_beyond_it():
    edge = io.FIT_RANGE_MAX
    x, y = io.checked_pair([0.0, 1.0], [-edge, edge], "x", "y", 2)
    assert y.tolist() == [-edge, edge]
    beyond = np.nextafter(edge, np.inf)
    for x, y, name in (([0.0, -beyond], [0.0, 1.0], "x"), ([0.0, 1.0], [beyond, 0.0], "y")):
        with pytest.raises(AnalysisInputError) as error:
            io.checked_pair(x, y, "x", "y", 2)
        message = str(error.value)
        assert message.startswith(f"{name} holds values beyond +-{edge:g} (largest {beyond:g})")
        assert "check the file's units" in message


def test_checked_pair_needs_its_fewest_points_exactly():
    io.checked_pair(range(4), range(4), "x", "y", 4)          # just enough
    with pytest.raises(AnalysisInputError) as error:
        io.checked_pair(range(3), range(3), "x", "y", 4, what="fit")
    assert str(error.value) == "fit: too few points (3); need at least 4"


# --------------------------------------------------------------------------- io.read_columns
def _csv(path, text):
    path.write_text(text)
    return str(path)


def test_read_columns_returns_the_columns_asked_in_their_order_without_bad_rows(tmp_path):
    path = _csv(tmp_path / "t.csv", "# a comment line\na,b,c\n1,10,x\n2,,y\n3,30,z\n4,abc,w\n5,inf,v\n")
    b, a = io.read_columns(path, ["b", "a"])
    assert b.tolist() == [10.0, 30.0] and a.tolist() == [1.0, 3.0]
    kept_b, kept_a = io.read_columns(path, ["b", "a"], keep_non_finite=True)
    assert kept_a.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert kept_b[[0, 2]].tolist() == [10.0, 30.0] and np.isnan(kept_b[[1, 3]]).all() and kept_b[4] == np.inf


def test_read_columns_needs_its_fewest_finite_rows_exactly(tmp_path):
    path = _csv(tmp_path / "t.csv", "a,b\n1,2\n3,\n5,6\n")
    assert [c.tolist() for c in io.read_columns(path, ["a", "b"], min_rows=2)] == [[1.0, 5.0], [2.0, 6.0]]
    with pytest.raises(AnalysisInputError) as error:
        io.read_columns(path, ["a", "b"], min_rows=3)
    assert str(error.value) == f"{path}: 2 finite rows in ['a', 'b'], need 3"


def test_read_columns_names_the_missing_columns_and_those_there_are(tmp_path):
    path = _csv(tmp_path / "t.csv", "time_s,load_kN\n0,1\n")
    with pytest.raises(AnalysisInputError) as error:
        io.read_columns(path, ["time_s", "stress_MPa", "strain"])
    assert str(error.value) == f"{path}: no column 'stress_MPa', 'strain'; columns are time_s, load_kN"


def test_read_columns_refuses_what_is_not_a_readable_table_by_its_path(tmp_path):
    with pytest.raises(AnalysisInputError, match="no such file") as error:
        io.read_columns(str(tmp_path / "missing.csv"), ["a"])
    assert str(tmp_path / "missing.csv") in str(error.value)
    with pytest.raises(AnalysisInputError) as error:
        io.read_columns(str(tmp_path), ["a"])
    assert str(error.value) == f"{tmp_path}: not a file"
    empty = _csv(tmp_path / "empty.csv", "")
    with pytest.raises(AnalysisInputError) as error:
        io.read_columns(empty, ["a"])
    assert str(error.value).startswith(f"{empty}: not a readable CSV table (")
    ragged = _csv(tmp_path / "ragged.csv", "a,b\n1,2\n1,2,3,4\n")
    with pytest.raises(AnalysisInputError, match="not a readable CSV table") as error:
        io.read_columns(ragged, ["a"])
    assert ragged in str(error.value)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"a,b\n\xff\xfe\x00\x81,\x9f\n")
    with pytest.raises(AnalysisInputError, match="not a readable CSV table") as error:
        io.read_columns(str(binary), ["a"])
    assert str(binary) in str(error.value)


def test_read_columns_says_why_a_file_cannot_be_read(tmp_path, monkeypatch):
    path = _csv(tmp_path / "t.csv", "a\n1\n")

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", path)

    monkeypatch.setattr(pd, "read_csv", refuse)
    with pytest.raises(AnalysisInputError) as error:
        io.read_columns(path, ["a"])
    assert str(error.value) == f"{path}: cannot read (Permission denied)"


# --------------------------------------------------------------------------- io writing
def test_atomic_write_renames_a_shared_file_into_place_from_a_hidden_temporary_beside_it(tmp_path):
    target = tmp_path / "new" / "folder" / "figure.png"
    seen = {}

    def write(tmp):
        seen["tmp"] = tmp
        seen["listed"] = glob.glob(str(target.parent / "*.png"))   # what a reader globbing the folder sees
        with open(tmp, "w") as stream:
            stream.write("whole")

    io.atomic_write(target, write)          # a pathlib.Path is taken too
    assert target.read_text() == "whole"
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o644
    tmp = seen["tmp"]
    assert os.path.dirname(tmp) == str(target.parent)   # the same folder: os.replace is atomic
    name = os.path.basename(tmp)
    assert name.startswith(".figure.png.") and name.endswith(".tmp.png")   # its format still read from the suffix
    assert seen["listed"] == [] and not os.path.exists(tmp)
    assert os.listdir(target.parent) == ["figure.png"]


def test_atomic_write_leaves_the_old_file_and_no_temporary_when_the_writer_fails(tmp_path):
    target = tmp_path / "summary.json"
    target.write_text("old")

    def fail(tmp):
        with open(tmp, "w") as stream:
            stream.write("half")
        raise KeyboardInterrupt  # any exception, even one that is not an Exception

    with pytest.raises(KeyboardInterrupt):
        io.atomic_write(str(target), fail)
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["summary.json"]

    def remove_and_fail(tmp):
        os.unlink(tmp)
        raise RuntimeError("writer lost it")

    with pytest.raises(RuntimeError, match="writer lost it"):
        io.atomic_write(str(target), remove_and_fail)
    assert os.listdir(tmp_path) == ["summary.json"]


def test_write_json_writes_numpy_values_as_plain_json_with_a_final_newline(tmp_path):
    path = tmp_path / "out.json"
    data = {"a": np.float64(0.5), "n": np.int64(3), "array": np.array([1.0, 2.5]), "flag": np.bool_(True)}
    io.write_json(str(path), data)
    text = path.read_text()
    assert text == json.dumps({"a": 0.5, "n": 3, "array": [1.0, 2.5], "flag": True}, indent=2) + "\n"
    assert io.read_json(str(path)) == {"a": 0.5, "n": 3, "array": [1.0, 2.5], "flag": True}
    assert isinstance(io.read_json(str(path))["n"], int)


def test_write_json_refuses_what_json_cannot_hold_by_its_type_and_leaves_nothing(tmp_path):
    path = tmp_path / "out.json"
    with pytest.raises(TypeError) as error:
        io.write_json(str(path), {"when": object()})
    assert str(error.value) == "not JSON serialisable: object"
    assert os.listdir(tmp_path) == []


def test_write_csv_has_no_index_and_nine_significant_digits(tmp_path):
    path = tmp_path / "out.csv"
    io.write_csv(str(path), pd.DataFrame({"x": [1.0 / 3.0, 2.0], "y": [123456789012.0, -0.5]}, index=[7, 9]))
    assert path.read_text().splitlines() == ["x,y", "0.333333333,1.23456789e+11", "2,-0.5"]


# --------------------------------------------------------------------------- cli: printing
def test_json_safe_replaces_every_non_finite_float_with_none_at_any_depth():
    value = {"a": [1.0, float("nan"), (np.float32("inf"), -np.inf)], "b": {"c": np.float64(2.5), "d": 3},
             "e": "text", "f": None, "g": np.int64(4)}
    out = cli.json_safe(value)
    assert out == {"a": [1.0, None, [None, None]], "b": {"c": 2.5, "d": 3}, "e": "text", "f": None, "g": 4}
    assert type(out["b"]["c"]) is float and type(out["b"]["d"]) is int


def test_print_result_as_json_is_strict_json_in_the_results_order():
    import io as stdio

    stream = stdio.StringIO()
    cli.print_result({"z": float("nan"), "a": np.float32(0.25), "n": np.int64(2), "list": [np.inf, 1]}, True, stream)
    text = stream.getvalue()
    assert text == '{\n  "z": null,\n  "a": 0.25,\n  "n": 2.0,\n  "list": [\n    null,\n    1\n  ]\n}\n'
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))


def test_print_result_as_lines_aligns_the_keys_and_rounds_floats(capsys):
    cli.print_result({"peak_MPa": 5.371234567, "n": 3, "fits": {"a": np.float64(1.5)}, "runs": ["s1", "s2"],
                      "name": "seed1"}, False)
    assert capsys.readouterr().out.splitlines() == [
        f"{'peak_MPa':>24}: 5.37123", f"{'n':>24}: 3", f"{'fits':>24}: " + '{"a": 1.5}',
        f"{'runs':>24}: " + '["s1", "s2"]', f"{'name':>24}: seed1"]
    assert len(f"{'peak_MPa':>24}") == 24


def test_print_result_writes_to_the_stream_it_is_given(capsys):
    import io as stdio

    stream = stdio.StringIO()
    cli.print_result({"a": 1}, False, stream)
    assert stream.getvalue() == f"{'a':>24}: 1\n" and capsys.readouterr().out == ""
    cli.print_result({"a": 1}, True)
    assert json.loads(capsys.readouterr().out) == {"a": 1}


# --------------------------------------------------------------------------- cli: the runs command
def _runs_parser(**kwargs):
    import argparse

    parser = argparse.ArgumentParser(prog="t")
    sub = parser.add_subparsers(dest="command")
    marker = object()
    cmd = cli.add_runs_command(sub, "summarize-x", "help text", marker, **kwargs)
    return parser, cmd, marker


def test_a_runs_command_with_a_folder_takes_run_names_an_out_file_and_json():
    parser, cmd, marker = _runs_parser(folder_help="results/x")
    args = parser.parse_args(["summarize-x", "results/x", "--runs", "a", "b", "--out", "o.json", "--json"])
    assert (args.folder, args.runs, args.out, args.json, args.func) == ("results/x", ["a", "b"], "o.json", True, marker)
    assert parser.parse_args(["summarize-x", "f", "--runs", "a", "--out", "o"]).json is False
    assert cmd.prog.endswith("summarize-x")


def test_a_runs_command_without_a_folder_takes_paths_only():
    parser, _, _ = _runs_parser(runs_help="run folders")
    args = parser.parse_args(["summarize-x", "--runs", "results/speed/v80kmh", "--out", "o.json"])
    assert args.runs == ["results/speed/v80kmh"] and not hasattr(args, "folder")
    with pytest.raises(SystemExit):
        parser.parse_args(["summarize-x", "results/x", "--runs", "a", "--out", "o.json"])


@pytest.mark.parametrize("argv, missing", [(["summarize-x", "--out", "o.json"], "--runs"),
                                           (["summarize-x", "--runs", "a"], "--out")])
def test_a_runs_command_requires_its_runs_and_its_out_file(capsys, argv, missing):
    parser, _, _ = _runs_parser()
    with pytest.raises(SystemExit) as exit_:
        parser.parse_args(argv)
    assert exit_.value.code == 2 and missing in capsys.readouterr().err


# --------------------------------------------------------------------------- cli: fit_file
def _xy_file(path, x, y):
    pd.DataFrame({"x": x, "y": y}).to_csv(path, index=False)
    return str(path)


def _line_fit(x, y):
    if len(x) < 3:
        raise AnalysisInputError("too few points for a line")
    slope, intercept = np.polyfit(x, y, 1)
    return {"slope": float(slope), "intercept": float(intercept)}


def _compare(x_ref, y_ref, x, y):
    if len(x_ref) != len(x):
        raise AnalysisInputError("the curves have different lengths")
    return {"max_gap": float(np.max(np.abs(y - y_ref)))}


def test_fit_file_fits_the_named_columns_and_compares_with_a_reference(tmp_path):
    path = _xy_file(tmp_path / "run.csv", [0.0, 1.0, 2.0, 3.0], [1.0, 3.0, 5.0, 7.0])
    out = cli.fit_file(path, ["x", "y"], _line_fit, _compare)
    assert out == pytest.approx({"slope": 2.0, "intercept": 1.0})
    ref = _xy_file(tmp_path / "ref.csv", [0.0, 1.0, 2.0, 3.0], [1.0, 3.5, 5.0, 7.0])
    out = cli.fit_file(path, ["x", "y"], _line_fit, _compare, reference=ref)
    assert out == pytest.approx({"slope": 2.0, "intercept": 1.0, "max_gap": 0.5})


def test_fit_file_names_the_file_in_a_fits_error_and_both_files_in_a_comparisons(tmp_path):
    short = _xy_file(tmp_path / "short.csv", [0.0, 1.0], [0.0, 1.0])
    with pytest.raises(AnalysisInputError) as error:
        cli.fit_file(short, ["x", "y"], _line_fit, _compare)
    assert str(error.value) == f"{short}: too few points for a line"
    path = _xy_file(tmp_path / "run.csv", [0.0, 1.0, 2.0], [0.0, 1.0, 2.0])
    ref = _xy_file(tmp_path / "ref.csv", [0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0])
    with pytest.raises(AnalysisInputError) as error:
        cli.fit_file(path, ["x", "y"], _line_fit, _compare, reference=ref)
    assert str(error.value) == f"{path} against {ref}: the curves have different lengths"


def test_fit_file_asks_both_files_for_their_fewest_rows(tmp_path):
    path = _xy_file(tmp_path / "run.csv", [0.0, 1.0, 2.0], [0.0, 1.0, 2.0])
    ref = _xy_file(tmp_path / "ref.csv", [0.0, 1.0], [0.0, 1.0])
    assert cli.fit_file(path, ["x", "y"], _line_fit, _compare, min_rows=3) == pytest.approx(
        {"slope": 1.0, "intercept": 0.0})
    with pytest.raises(AnalysisInputError, match=r"ref.csv: 2 finite rows in \['x', 'y'\], need 3"):
        cli.fit_file(path, ["x", "y"], _line_fit, _compare, reference=ref, min_rows=3)
    with pytest.raises(AnalysisInputError, match=r"run.csv: 3 finite rows in \['x', 'y'\], need 4"):
        cli.fit_file(path, ["x", "y"], _line_fit, _compare, min_rows=4)


# --------------------------------------------------------------------------- cli: parser and main
def test_the_parser_has_every_modules_commands_and_needs_one(capsys):
    parser = cli.build_parser()
    assert parser.prog == "python3 -m analysis"
    commands = parser._subparsers._group_actions[0].choices
    for name in ("fit-velocity", "spectrum", "summarize-thickness", "summarize-speed", "summarize-speed-seeds",
                 "aggregate"):
        assert name in commands
    with pytest.raises(SystemExit) as exit_:
        parser.parse_args([])
    assert exit_.value.code == 2 and "COMMAND" in capsys.readouterr().err


def _command_module(tmp_path, monkeypatch, name, body):
    (tmp_path / f"{name}.py").write_text(body)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, name, raising=False)


BOOM = '''
import json
from analysis.io import AnalysisInputError

def register_cli(subparsers):
    cmd = subparsers.add_parser("boom")
    cmd.add_argument("kind")
    cmd.set_defaults(func=run)

def run(args):
    kind = args.kind
    if kind == "input":
        raise AnalysisInputError("bad.csv: no column 'x'")
    if kind == "missing":
        raise FileNotFoundError(2, "No such file or directory", "gone.json")
    if kind == "oserror":
        raise IsADirectoryError(21, "Is a directory", "out_dir")
    if kind == "oserror-unnamed":
        raise OSError(28, "No space left on device")
    if kind == "oserror-bare":
        raise OSError("the disk went away")
    if kind == "unicode":
        b"\\xff".decode("utf-8")
    if kind == "json":
        json.loads("{broken")
    if kind == "none":
        return None
    return int(kind)
'''


@pytest.mark.parametrize("kind, message", [
    ("input", "error: bad.csv: no column 'x'"),
    ("missing", "error: [Errno 2] No such file or directory: 'gone.json'"),
    ("oserror", "error: out_dir: Is a directory"),
    ("oserror-unnamed", "error: No space left on device"),
    ("oserror-bare", "error: the disk went away"),
])
def test_main_turns_input_and_file_errors_into_exit_2_and_one_line(tmp_path, monkeypatch, capsys, kind, message):
    _command_module(tmp_path, monkeypatch, "boom_cmd", BOOM)
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("boom_cmd",))
    assert cli.main(["boom", kind]) == 2
    out = capsys.readouterr()
    assert out.err == message + "\n" and out.out == ""


@pytest.mark.parametrize("kind, cause", [("unicode", "'utf-8' codec can't decode"), ("json", "Expecting property name")])
def test_main_says_an_input_could_not_be_read(tmp_path, monkeypatch, capsys, kind, cause):
    _command_module(tmp_path, monkeypatch, "boom_cmd", BOOM)
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("boom_cmd",))
    assert cli.main(["boom", kind]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: cannot read the input: ") and cause in err


def test_main_returns_the_commands_status_or_0(tmp_path, monkeypatch):
    _command_module(tmp_path, monkeypatch, "boom_cmd", BOOM)
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("boom_cmd",))
    assert cli.main(["boom", "none"]) == 0
    assert cli.main(["boom", "0"]) == 0
    assert cli.main(["boom", "3"]) == 3


def test_a_command_module_not_built_yet_is_left_out_but_a_broken_one_is_not(tmp_path, monkeypatch):
    _command_module(tmp_path, monkeypatch, "boom_cmd", BOOM)
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("no_such_command_module", "boom_cmd"))
    assert "boom" in cli.build_parser()._subparsers._group_actions[0].choices
    _command_module(tmp_path, monkeypatch, "broken_cmd", "import no_such_dependency_of_it\n")
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("broken_cmd", "boom_cmd"))
    with pytest.raises(ModuleNotFoundError) as error:
        cli.build_parser()
    assert error.value.name == "no_such_dependency_of_it"


def test_main_runs_a_real_command_and_names_a_missing_file(tmp_path, capsys):
    t = np.arange(200) / 1000.0
    path = tmp_path / "v.csv"
    pd.DataFrame({"time_s": t, "velocity_m_s": -0.3 * (1 - np.cos(2 * np.pi * 10.0 * t))}).to_csv(path, index=False)
    assert cli.main(["fit-velocity", str(path), "--json", "--frequency-guess", "10"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["amplitude_m_s"] == pytest.approx(0.3, rel=1e-6)
    assert cli.main(["fit-velocity", str(tmp_path / "none.csv")]) == 2
    assert capsys.readouterr().err == f"error: {tmp_path / 'none.csv'}: no such file\n"


# --------------------------------------------------------------------------- paper
def test_a_paper_row_keeps_its_number_as_a_float_and_prints_it_as_the_paper_does():
    r = paper.row("speed", "peak frequency", 1089, "Hz", "§3.4")
    assert r == {"group": "speed", "quantity": "peak frequency", "value": 1089.0, "unit": "Hz", "source": "§3.4",
                 "printed": "1089", "note": ""}
    assert type(r["value"]) is float
    third = paper.row("resistance", "N", 4.0 / 3.0, "-", "§2.2", printed="4/3", note="taken from [16]")
    assert (third["printed"], third["note"], third["value"]) == ("4/3", "taken from [16]", pytest.approx(4 / 3))
    assert paper.row("g", "q", 0.5, "-", "s", printed="")["printed"] == ""   # an empty print is kept


def test_the_tables_rows_print_their_values():
    assert paper.PAPER["specimen.peak_lab"]["printed"] == "5.37" and paper.value("specimen.peak_lab") == 5.37
    assert paper.PAPER["resistance.N"]["printed"] == "4/3"
    assert paper.PAPER["setup.n_ballast"] == paper.row("setup", "ballast particles", 8633, "-", "§2.2")
    for key, r in paper.PAPER.items():
        assert set(r) == {"group", "quantity", "value", "unit", "source", "printed", "note"}, key
        assert isinstance(r["value"], float) and math.isfinite(r["value"]), key


def test_the_trend_id_helpers_name_the_layers_and_thicknesses():
    assert paper._layers("disp", "16") == ["disp.16.ballast", "disp.16.asphalt", "disp.16.subgrade"]
    assert paper._thick("stress", "subgrade") == ["stress.8.subgrade", "stress.16.subgrade", "stress.24.subgrade"]
    t = paper._t("speed", "q", "§3.4", "rises", "increasing", [["a", "b"]], note="n")
    assert t == {"group": "speed", "quantity": "q", "source": "§3.4", "claim": "rises", "direction": "increasing",
                 "sequences": [["a", "b"]], "note": "n"}
    assert paper._t("g", "q", "s", "c", "flat", [])["note"] == ""


def test_every_trend_names_paper_numbers_and_says_its_direction_as_its_claim():
    assert paper.TRENDS["trend.disp_depth"]["sequences"] == [paper._layers("disp", cm) for cm in ("8", "16", "24")]
    assert paper.TRENDS["trend.stress_subgrade_thickness"]["note"] == "flat: spread <= 10 % of the mean"
    direction_of = {"falls": "decreasing", "rises": "increasing", "flat": "flat"}
    for key, trend in paper.TRENDS.items():
        assert trend["sequences"] and trend["direction"] == direction_of[trend["claim"]], key
        for ids in trend["sequences"]:
            assert len(ids) >= 3 and all(i in paper.PAPER for i in ids), (key, ids)


def test_eq1_gives_each_fits_coefficients_and_prints_them_as_the_paper_does():
    assert paper.eq1_fit("meas") == (8.59, 17.55, 1.0, 30.01, pytest.approx(4.0 / 3.0))
    assert paper.eq1_fit("sim") == (2.63, 13.01, 1.0, 27.26, pytest.approx(4.0 / 3.0))
    assert paper.eq1_label("meas") == "Q = 8.59 - 17.55y + 30.01y^(3/4)"
    assert paper.eq1_label("sim") == "Q = 2.63 - 13.01y + 27.26y^(3/4)"


@pytest.mark.parametrize("z, n, label", [(1.5, 4.0 / 3.0, "Q = 8.59 - 17.55y^1.5 + 30.01y^(1/1.33333)"),
                                         (1.0, 2.0, "Q = 8.59 - 17.55y^1 + 30.01y^(1/2)")])
def test_eq1_with_other_exponents_prints_them(monkeypatch, z, n, label):
    monkeypatch.setitem(paper.PAPER, "resistance.Z", dict(paper.PAPER["resistance.Z"], value=z))
    monkeypatch.setitem(paper.PAPER, "resistance.N", dict(paper.PAPER["resistance.N"], value=n))
    assert paper.eq1_label("meas") == label


# --------------------------------------------------------------------------- more edges
def test_read_columns_gives_floats_from_whole_numbers_and_takes_one_row_by_default(tmp_path):
    path = _csv(tmp_path / "ints.csv", "a,b\n1,2\n")
    a, b = io.read_columns(path, ["a", "b"])
    assert a.dtype == float and b.dtype == float and (a.tolist(), b.tolist()) == ([1.0], [2.0])


def test_fit_file_compares_both_columns_of_the_reference_and_takes_one_row_by_default(tmp_path):
    def gaps(x_ref, y_ref, x, y):
        return {"x_gap": float(np.max(np.abs(x - x_ref))), "y_gap": float(np.max(np.abs(y - y_ref)))}

    path = _xy_file(tmp_path / "run.csv", [0.0, 1.0], [5.0, 6.0])
    ref = _xy_file(tmp_path / "ref.csv", [0.0, 1.0], [5.5, 6.0])
    out = cli.fit_file(path, ["x", "y"], lambda x, y: {"n": len(x)}, gaps, reference=ref)
    assert out == {"n": 2, "x_gap": 0.0, "y_gap": 0.5}
    one = _xy_file(tmp_path / "one.csv", [0.0], [5.0])
    assert cli.fit_file(one, ["x", "y"], lambda x, y: {"n": len(x)}, gaps) == {"n": 1}


def test_print_result_as_lines_writes_numpy_numbers_inside_lists():
    import io as stdio

    stream = stdio.StringIO()
    cli.print_result({"values": [np.float32(0.5), np.int64(2)]}, False, stream)
    assert stream.getvalue() == f"{'values':>24}: [0.5, 2.0]\n"


def test_a_missing_command_is_named_by_its_metavar(capsys):
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args([])
    assert capsys.readouterr().err.rstrip().endswith("error: the following arguments are required: COMMAND")
