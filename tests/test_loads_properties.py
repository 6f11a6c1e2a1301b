"""Property-based tests of the load files and Eq. 2 (Debian's python3-hypothesis; make deps installs it).

The reader gives back what the writer wrote, bit for bit, for any finite record; Eq. 2 has its peak of
-2 F0 at half its period and returns to 0 at the period, for any F0 and frequency.
"""
import os
import sys

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings, strategies as st  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from loads.eq2 import eq2_force_kN, eq2_history  # noqa: E402
from loads.fileformat import LoadHistory, read_load_history, write_load_history  # noqa: E402

finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e12, max_value=1e12)
steps = st.floats(min_value=1e-6, max_value=10.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(t0=st.floats(min_value=-1e3, max_value=1e3), dts=st.lists(steps, min_size=1, max_size=30),
       forces=st.lists(finite, min_size=31, max_size=31),
       note=st.text(st.characters(blacklist_categories=("Cs", "Cc", "Zl", "Zp")), max_size=20).map(str.strip))
def test_any_finite_record_reads_back_bit_for_bit(tmp_path_factory, t0, dts, forces, note):
    t = t0 + np.concatenate([[0.0], np.cumsum(dts)])
    if np.any(np.diff(t) <= 0):            # steps lost to rounding at a large t0
        return
    h = LoadHistory(t, np.array(forces[:len(t)]), {"data_kind": "measured", "source": "hypothesis",
                                                    **({"note": note} if note else {})})
    path = tmp_path_factory.mktemp("rt") / "load.txt"
    write_load_history(path, h)
    back = read_load_history(path)
    np.testing.assert_array_equal(back.time_s, h.time_s)
    np.testing.assert_array_equal(back.force_kN, h.force_kN)
    assert back.metadata == h.metadata


@settings(max_examples=60, deadline=None)
@given(f0=st.floats(min_value=1e-3, max_value=1e4), freq=st.floats(min_value=1e-2, max_value=1e3))
def test_eq2_peaks_at_minus_twice_f0_at_half_its_period_and_is_zero_at_its_ends(f0, freq):
    assert eq2_force_kN(0.0, f0, freq) == pytest.approx(0.0, abs=1e-12 * f0)
    assert eq2_force_kN(0.5 / freq, f0, freq) == pytest.approx(-2 * f0, rel=1e-12)
    assert eq2_force_kN(1.0 / freq, f0, freq) == pytest.approx(0.0, abs=1e-9 * f0)
    t = np.linspace(0, 1 / freq, 101)
    f = eq2_force_kN(t, f0, freq)
    assert np.all(f <= 1e-12 * f0) and np.all(f >= -2 * f0 * (1 + 1e-12))


@settings(max_examples=30, deadline=None)
@given(duration=st.floats(min_value=0.01, max_value=2.0), rate=st.floats(min_value=100.0, max_value=5000.0))
def test_eq2_history_samples_from_0_to_its_duration_at_its_rate(duration, rate):
    h = eq2_history(duration_s=duration, sample_rate_Hz=rate)
    n = int(round(duration * rate)) + 1
    assert len(h.time_s) == n and h.time_s[0] == 0.0
    np.testing.assert_allclose(np.diff(h.time_s), 1 / rate, rtol=1e-9)
    np.testing.assert_array_equal(h.force_kN, eq2_force_kN(h.time_s))
