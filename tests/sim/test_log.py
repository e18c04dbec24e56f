"""The run log: round trip, truncation keeps the valid prefix, corruption is a clear error."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ropewind.exceptions import LogFormatError
from ropewind.sim.log import MAGIC, LogWriter, read_log

SIGNALS = {"t": 1, "q": 7, "xi": 4}


def _write(path, rows, close=True, chunk_rows=7):
    w = LogWriter(path, SIGNALS, {"scenario": "x", "seed": 3}, chunk_rows=chunk_rows)
    for r in rows:
        w.row[:] = r
        w.commit()
    if close:
        w.close({"summary": {"status": "completed"}})
    else:
        w.flush()
    return w


def test_round_trip(tmp_path, rng):
    rows = rng.normal(size=(50, 12))
    _write(tmp_path / "a.rwlog", rows)
    log = read_log(tmp_path / "a.rwlog")
    assert log.complete
    assert log.meta["seed"] == 3
    assert log.trailer["summary"]["status"] == "completed"
    np.testing.assert_array_equal(log["t"], rows[:, 0])
    np.testing.assert_array_equal(log["q"], rows[:, 1:8])
    np.testing.assert_array_equal(log["xi"], rows[:, 8:])


def test_unclosed_log_keeps_flushed_rows(tmp_path, rng):
    rows = rng.normal(size=(30, 12))
    w = _write(tmp_path / "b.rwlog", rows, close=False)
    log = read_log(tmp_path / "b.rwlog")
    assert not log.complete
    np.testing.assert_array_equal(log["q"], rows[:, 1:8])
    w._f.close()


@settings(max_examples=60, deadline=None)
@given(cut=st.integers(min_value=0, max_value=2000))
def test_truncated_anywhere_gives_prefix_or_clear_error(tmp_path_factory, cut):
    d = tmp_path_factory.mktemp("trunc")
    rows = np.arange(20 * 12, dtype=float).reshape(20, 12)
    p = d / "c.rwlog"
    _write(p, rows)
    raw = p.read_bytes()
    p.write_bytes(raw[: min(cut, len(raw))])
    try:
        log = read_log(p)
    except LogFormatError as e:
        assert str(e)  # a message, not a crash
        return
    n = log["t"].shape[0]
    np.testing.assert_array_equal(log["q"], rows[:n, 1:8])


def test_not_a_log(tmp_path):
    p = tmp_path / "x.rwlog"
    p.write_bytes(b"hello")
    with pytest.raises(LogFormatError, match="not a ropewind log"):
        read_log(p)
    p.write_bytes(MAGIC + b"{not json\n")
    with pytest.raises(LogFormatError, match="corrupted"):
        read_log(p)
    with pytest.raises(LogFormatError, match="cannot read"):
        read_log(tmp_path / "missing.rwlog")


def test_rows_committed_in_blocks_are_the_rows_committed_one_by_one(tmp_path, rng):
    """free_rows / commit_rows (the lockstep loop's compiled stretches) write what row /
    commit write, across chunk boundaries; more rows than are free is refused."""
    rows = rng.normal(size=(40, 12))
    _write(tmp_path / "one.rwlog", rows)
    w = LogWriter(tmp_path / "block.rwlog", SIGNALS, {"scenario": "x", "seed": 3}, chunk_rows=7)
    i = 0
    for k in (3, 4, 0, 7, 5, 2, 7, 7, 5):  # 40 rows; blocks end on and off the chunk's end
        free = w.free_rows
        assert free.shape[0] >= max(k, 1)
        free[:k] = rows[i : i + k]
        w.commit_rows(k)
        i += k
    with pytest.raises(ValueError, match="free"):
        w.commit_rows(w.free_rows.shape[0] + 1)
    w.close({"summary": {"status": "completed"}})
    a, b = read_log(tmp_path / "one.rwlog"), read_log(tmp_path / "block.rwlog")
    for name in SIGNALS:
        np.testing.assert_array_equal(b[name], a[name])
