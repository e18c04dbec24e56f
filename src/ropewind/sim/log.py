"""Run logs: an append-only binary file that survives crashes.

Format (version 1), documented in ``docs/log_format.md``::

    b"ROPEWIND-LOG 1\\n"
    <header: one line of UTF-8 JSON, then b"\\n">   signals, widths, scenario, version, seed
    <records: fixed-size little-endian float64 rows, in chunks>
    [trailer: b"RWTRAILER" + JSON + 8-byte little-endian length + b"RWEND\\n"]   only when closed

Rows are written in chunks and flushed, so a crash, an abort or Ctrl-C keeps every complete row
up to that moment. A reader that finds no trailer (the writer died) returns the complete rows and
marks the log ``complete = False``; a corrupted header raises :class:`LogFormatError`.
"""

from __future__ import annotations

import json
import os
import struct
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.exceptions import LogFormatError

__all__ = ["LogWriter", "RunLog", "read_log", "temp_log_path", "MAGIC"]

MAGIC = b"ROPEWIND-LOG 1\n"
_TRAILER_START = b"RWTRAILER"
_TRAILER_END = b"RWEND\n"


def temp_log_path(prefix: str = "ropewind-") -> str:
    """A new, empty temporary ``.rwlog`` file for a run whose caller named no log path."""
    fd, path = tempfile.mkstemp(suffix=".rwlog", prefix=prefix)
    os.close(fd)
    return path


class LogWriter:
    """Writes rows of named signals incrementally.

    Args:
        path: file to create (overwritten).
        signals: ordered mapping signal name -> width (number of float64 columns).
        meta: JSON-serialisable metadata stored in the header (scenario, version, seed, ...).
        chunk_rows: rows buffered before each write + flush.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        signals: dict[str, int],
        meta: dict[str, Any],
        chunk_rows: int = 1000,
    ) -> None:
        self.path = Path(path)
        self.signals = dict(signals)
        self.width = int(sum(self.signals.values()))
        header = {"signals": [[k, int(w)] for k, w in self.signals.items()], "meta": meta}
        self._f = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._f.write(MAGIC)
        self._f.write(json.dumps(header, default=_json_default).encode() + b"\n")
        self._f.flush()
        self._buf = np.zeros((chunk_rows, self.width))
        self._n = 0
        self.rows_written = 0
        self._closed = False

    @property
    def row(self) -> np.ndarray:
        """The next row to fill, shape (width,); commit it with :meth:`commit`."""
        return self._buf[self._n]

    def commit(self) -> None:
        """Append the filled row; writes a chunk when the buffer is full."""
        self._n += 1
        if self._n == self._buf.shape[0]:
            self.flush()

    @property
    def free_rows(self) -> np.ndarray:
        """The rows that can be filled before the buffer is full, (k, width), k ≥ 1, for a
        writer of many rows at once; commit them with :meth:`commit_rows`."""
        return self._buf[self._n :]

    def commit_rows(self, k: int) -> None:
        """Append the first ``k`` rows of :attr:`free_rows`, filled."""
        if not 0 <= k <= self._buf.shape[0] - self._n:
            raise ValueError(f"commit_rows: {k} rows, {self._buf.shape[0] - self._n} free")
        self._n += k
        if self._n == self._buf.shape[0]:
            self.flush()

    def flush(self) -> None:
        """Write buffered rows to disk now."""
        if self._n:
            self._f.write(self._buf[: self._n].astype("<f8", copy=False).tobytes())
            self.rows_written += self._n
            self._n = 0
        self._f.flush()

    def close(self, trailer: dict[str, Any] | None = None) -> None:
        """Flush, append the trailer (status, summary) and close. Idempotent."""
        if self._closed:
            return
        self.flush()
        data = json.dumps(trailer or {}, default=_json_default).encode()
        self._f.write(_TRAILER_START + data + struct.pack("<Q", len(data)) + _TRAILER_END)
        self._f.close()
        self._closed = True

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class RunLog:
    """A log read back from disk.

    Attributes:
        signals: name -> array (rows,) for width 1 or (rows, width).
        meta: header metadata.
        trailer: trailer metadata ({} if the writer did not close the file).
        complete: whether the file had a trailer (the run ended in an orderly way).
    """

    signals: dict[str, np.ndarray]
    meta: dict[str, Any]
    trailer: dict[str, Any]
    complete: bool

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


def read_log(path: str | os.PathLike) -> RunLog:
    """Read a log; a truncated file yields its complete rows (``complete=False``).

    Raises:
        LogFormatError: the file is missing, not a ropewind log, or its header is corrupted.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise LogFormatError(f"cannot read log {p}: {e.strerror or e}") from e
    if not raw.startswith(MAGIC):
        raise LogFormatError(f"{p} is not a ropewind log (expected it to start with {MAGIC!r})")
    nl = raw.find(b"\n", len(MAGIC))
    if nl < 0:
        raise LogFormatError(f"{p}: header line is truncated")
    try:
        header = json.loads(raw[len(MAGIC) : nl])
        signals = [(str(k), int(w)) for k, w in header["signals"]]
        meta = dict(header.get("meta", {}))
    except (ValueError, KeyError, TypeError) as e:
        raise LogFormatError(f"{p}: header is corrupted ({e})") from e
    width = sum(w for _, w in signals)
    if width <= 0:
        raise LogFormatError(f"{p}: header declares no signals")
    body = raw[nl + 1 :]
    trailer: dict[str, Any] = {}
    complete = False
    if body.endswith(_TRAILER_END) and len(body) >= 8 + len(_TRAILER_END):
        (n,) = struct.unpack("<Q", body[-len(_TRAILER_END) - 8 : -len(_TRAILER_END)])
        start = len(body) - len(_TRAILER_END) - 8 - n - len(_TRAILER_START)
        if start >= 0 and body[start : start + len(_TRAILER_START)] == _TRAILER_START:
            j0 = start + len(_TRAILER_START)
            try:
                trailer = json.loads(body[j0 : j0 + n])
                complete = True
                body = body[:start]
            except ValueError:
                trailer = {}
    rowbytes = 8 * width
    nrows = len(body) // rowbytes
    data = np.frombuffer(body[: nrows * rowbytes], dtype="<f8").reshape(nrows, width)
    out: dict[str, np.ndarray] = {}
    c = 0
    for name, w in signals:
        block = data[:, c : c + w]
        out[name] = block[:, 0].copy() if w == 1 else block.copy()
        c += w
    return RunLog(signals=out, meta=meta, trailer=trailer, complete=complete)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
