"""The verdicts of the reference comparison at and around their tolerance bands."""

from __future__ import annotations

import pytest

from unicyclist.verify import values


def _verdict(published, computed, tol, **kw):
    return values.compare("x.y", "3.2", "q", published, computed, tol, **kw).verdict


def test_tolerance_is_absolute_and_inclusive_with_rounding_slack():
    assert _verdict(1.0, 1.25, 0.25) == "match"  # exactly at the band
    assert _verdict(1.0, 1.0 + 0.25 * (1 + 0.5e-9), 0.25) == "match"  # rounding slack
    assert _verdict(1.0, 1.0 + 0.25 * (1 + 5e-9), 0.25) == "differs"  # beyond it
    assert _verdict(1.0, 1.5, 0.25) == "differs"
    assert _verdict([1.0, 2.0], [1.0, 2.5], 0.25) == "differs"  # the largest difference
    assert _verdict([1.0, 2.0], [1.0], 10.0) == "differs"  # shapes differ
    assert _verdict([], [], 0.0) == "match"


def test_misprint_and_plot_verdicts():
    assert _verdict(1.0, 2.0, 0.1, misprint=True) == "misprint"
    # a misprint must not hide a second discrepancy: the corrected value must match
    assert _verdict(1.0, 2.0, 0.1, misprint=True, corrected=2.05) == "misprint"
    assert _verdict(1.0, 2.0, 0.1, misprint=True, corrected=2.5) == "differs"
    assert _verdict(1.0, 2.0, 0.1, misprint=True, corrected=2.15) == "differs"
    assert _verdict(1.0, 2.0, 0.25, misprint=True, corrected=2.25) == "misprint"  # at the band
    assert _verdict(1.0, 1.05, 0.1, misprint=True, corrected=9.0) == "match"
    # read off a plot: the plot band, else the tolerance, both inclusive
    assert _verdict(1.0, 1.5, 0.1, read_off_plot=True, plot_tolerance=0.5) == "read-off-plot"
    assert _verdict(1.0, 1.6, 0.1, read_off_plot=True, plot_tolerance=0.5) == "differs"
    assert _verdict(1.0, 1.25, 0.25, read_off_plot=True) == "read-off-plot"
    assert _verdict(1.0, 1.3, 0.25, read_off_plot=True) == "differs"


def test_complex_lists():
    assert values.as_complex_list([{"re": 1.0}, {"im": 2.0}, 3]) == [1 + 0j, 2j, 3 + 0j]
    assert values.as_complex_list([{}]) == [0j]


@pytest.mark.parametrize("tol", [0.0])
def test_zero_tolerance_needs_equality(tol):
    assert _verdict(0.1 + 0.2, 0.3, tol) == "differs"
    assert _verdict(0.5, 0.5, tol) == "match"


def test_compare_set_keeps_real_values_real_and_complex_ones_complex():
    # a pole pair of 4.4's kind beside a real pole: the published real value is written as a
    # number, the complex pair as {re, im}; a computed imaginary part below 1e-12 is rounding
    # and dropped, one of exactly 1e-12 is kept
    r = values.compare_set(
        "x.poles",
        "4.4",
        "poles",
        [-2.0, {"re": -1.0, "im": 0.5}, {"re": -1.0, "im": -0.5}],
        [complex(-1.0, -0.5), complex(-2.0, 9e-13), complex(-1.0, 0.5)],
        1e-9,
    )
    assert r.published == [-2.0, {"re": -1.0, "im": 0.5}, {"re": -1.0, "im": -0.5}]
    assert r.computed == [-2.0, {"re": -1.0, "im": 0.5}, {"re": -1.0, "im": -0.5}]
    assert r.verdict == "match"
    r = values.compare_set("x.poles", "4.4", "poles", [-2.0], [complex(-2.0, 1e-12)], 1e-9)
    assert r.computed == [{"re": -2.0, "im": 1e-12}]
    assert r.published == [-2.0] and isinstance(r.published[0], float)
