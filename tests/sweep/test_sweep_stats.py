"""The success rate's Wilson score interval against published values."""

from __future__ import annotations

import pytest

from ropewind.sweep import success_rates, wilson_interval

#: Wilson 95 % intervals as tabulated by Newcombe (1998), Statistics in Medicine 17:857, Table I
#: (method 3): 81/263, 15/148, 0/20, 1/29.
NEWCOMBE = [((81, 263), (0.2553, 0.3662)), ((15, 148), (0.0624, 0.1605)),
            ((0, 20), (0.0, 0.1611)), ((1, 29), (0.0061, 0.1718))]  # fmt: skip
TABLE_TOL = 5e-5  # the table's 4 decimals


@pytest.mark.parametrize(("kn", "expected"), NEWCOMBE)
def test_wilson_interval_matches_newcombes_table(kn, expected):
    lo, hi = wilson_interval(*kn)
    assert lo == pytest.approx(expected[0], abs=TABLE_TOL)
    assert hi == pytest.approx(expected[1], abs=TABLE_TOL)


def test_no_runs_is_the_whole_interval_and_rates_count_per_frame():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    rows = [
        {"frame": "fs", "status": "completed", "wound_all": "true"},
        {"frame": "fs", "status": "completed", "wound_all": "false"},
        {"frame": "fs", "status": "error", "wound_all": ""},
        {"frame": "pt", "status": "aborted", "wound_all": "true"},
    ]
    fs, pt = success_rates(rows, ("fs", "pt"))
    assert (fs.runs, fs.successes, fs.errors) == (3, 1, 1)
    assert (pt.runs, pt.successes, pt.errors) == (1, 0, 0)  # aborted: not a success
    assert fs.rate == pytest.approx(1 / 3)
