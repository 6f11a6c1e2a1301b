"""`python3 -m loads plot` drawn as a user reads it (loads/cli.py cmd_plot, no yade): a one-column record at the
sample rate the user gives, its time axis built from that rate, the spectrum's axis ending at the record's
Nyquist frequency when that is below 200 Hz, and the figure's size, line widths and resolution.
tests/test_loads_contracts.py has the plot of a two-column record and the refused image types.
"""
import numpy as np

from loads import cli
from loads.spectrum import welch_psd
from loads.fileformat import read_load_history

RATE_HZ = 250.0   # Nyquist 125 Hz: below the spectrum axis's 200 Hz cap


def _one_column_record(path, n=1000):
    """A force-only record (no time column, no rate in its header): -50 kN plus a 20 Hz sine at RATE_HZ."""
    t = np.arange(n) / RATE_HZ
    path.write_text("force_kN\n" + "\n".join(repr(-50.0 + 5.0 * np.sin(2 * np.pi * 20.0 * a)) for a in t) + "\n")
    return t


def test_a_one_column_record_is_plotted_on_the_time_axis_of_the_rate_given(tmp_path, saved_figures, capsys):
    path = tmp_path / "force_only.txt"
    t = _one_column_record(path)
    out = str(tmp_path / "force_only.png")
    assert cli.main(["plot", str(path), "--sample-rate", str(RATE_HZ), "--out", out]) == 0
    # saved once, through the atomic writer's temporary file (so its path is not the one given)
    (saved,) = saved_figures
    assert saved["format"] == "png" and saved["dpi"] == 120
    fig = saved["figure"]
    assert tuple(fig.get_size_inches()) == (8.0, 6.5)
    ax_t, ax_f = fig.axes
    [line_t] = ax_t.get_lines()
    np.testing.assert_allclose(line_t.get_xdata(), t, rtol=0, atol=1e-12)
    assert line_t.get_linewidth() == 0.6
    # the spectrum: Welch's estimate of the same record, its axis ending at the record's Nyquist frequency
    f, p = welch_psd(read_load_history(path, sample_rate_Hz=RATE_HZ))
    assert f[-1] == RATE_HZ / 2 < 200.0
    [line_f] = ax_f.get_lines()
    np.testing.assert_array_equal(line_f.get_xdata(), f[1:])
    np.testing.assert_array_equal(line_f.get_ydata(), p[1:])
    assert line_f.get_linewidth() == 0.7
    assert ax_f.get_xlim() == (0.0, RATE_HZ / 2)
    assert capsys.readouterr().out == f"wrote {out}\n"


def test_a_one_column_record_without_a_rate_is_refused_and_nothing_is_drawn(tmp_path, capsys):
    path = tmp_path / "force_only.txt"
    _one_column_record(path)
    png = tmp_path / "x.png"
    assert cli.main(["plot", str(path), "--out", str(png)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "sample rate" in err.lower() and str(path) in err
    assert not png.exists()


def test_a_record_without_spectral_peaks_is_checked_as_none(tmp_path, capsys):
    # a slow ramp from -50 to -60 kN: its spectrum falls monotonically, so no frequency stands out
    path = tmp_path / "ramp.txt"
    t = np.arange(2000) / 1000.0
    path.write_text("time_s force_kN\n" + "\n".join(f"{a!r} {-50.0 - 5.0 * a!r}" for a in t) + "\n")
    assert cli.main(["check", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert f"  {'spectral peaks':>16}: none" in lines


def test_regenerated_data_outside_the_repository_name_their_path_as_given(tmp_path, capsys):
    # loads data writes three records; each one's header says how to make it again, with --out naming the
    # file relative to the repository when inside it, and as given when outside it (here: tmp_path)
    out_dir = tmp_path / "elsewhere"
    out_dir.mkdir()
    assert cli.main(["data", "--out-dir", str(out_dir), "--duration", "0.2", "--sample-rate", "1000"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == len(cli.DATA_SPEEDS_KMH)
    for speed, line in zip(cli.DATA_SPEEDS_KMH, printed):
        path = out_dir / f"vertical_load_{speed}kmh.txt"
        history = read_load_history(path)
        assert f"--speed {speed} --out {path} --seed" in history.metadata["generated_by"]
        # the size printed is the file's, in MB (1e6 bytes)
        assert line.startswith(f"wrote {path}: ") and line.endswith(f", {path.stat().st_size / 1e6:.2f} MB")
