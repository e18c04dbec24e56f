"""Teach-in: import a recorded hand-guided trajectory and select spline points (thesis §4.4).

The robot is hand-guided in gravity compensation and the TCP position is stored at a fixed rate
(e.g. 100 Hz): many samples, with hand tremor (~8-12 Hz, sub-millimetre), slow drift and pauses
where the hand rests. A quartic spline through *all* samples would reproduce every tremor, so only
a limited number of points that keep the shape are selected (§4.4). :func:`select_points` does:

1. **Smoothing** -- zero-phase Butterworth low-pass (``scipy.signal.sosfiltfilt``, default 2 Hz,
   order 4). Hand-guided winding moves at ~0.07 m/s around loops of ~0.08 m radius, i.e. the
   shape lives below ~0.5 Hz, while physiological tremor is at 8-12 Hz and is attenuated by more
   than 80 dB; zero phase means no lag, so the shape is not shifted along the path.
2. **Rest removal** -- samples where the smoothed speed is below ``rest_speed`` (default 5 mm/s)
   are dropped: the leading and trailing rests entirely, interior rests down to their first sample.
   Resting samples carry no shape but jitter, which would become back-and-forth motion.
3. **Ramer-Douglas-Peucker in 3-D** with tolerance ``tolerance`` (default 3 mm, point-to-segment
   distance so that closed loops are handled): the selected polyline stays within the tolerance of
   the smoothed recording.
4. **Maximum spacing** -- where consecutive selected points are more than ``max_spacing``
   (default 0.05 m) apart *along the recording*, points are inserted evenly in arc length, so that
   gentle bends and loops keep enough points for the spline (a quartic spline through sparse
   points may bulge).
5. **Spline refinement** -- the quartic spline through the selection is built, the distance of
   every kept recording sample to the spline (near its own segment) is measured, and the worst
   sample of each segment whose deviation exceeds the tolerance is added; repeated until the
   spline itself (not only the polyline) is within the tolerance, or ``max_refine`` rounds.

:func:`flatten` sets z equal over an index range of the selected points, as the thesis does around
the first rod to remove small up-and-down motions that would tilt the spool (§4.4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ropewind.exceptions import InvalidInputError
from ropewind.path.spline import MIN_POINT_DISTANCE_M, QuarticSpline

__all__ = [
    "TeachRecording",
    "PointSelection",
    "load_teach_csv",
    "load_points_csv",
    "save_teach_csv",
    "smooth_positions",
    "rdp",
    "select_points",
    "flatten",
    "flatten_parameter_range",
    "HEADER",
]

HEADER = "t,x,y,z"
_DT_IRREGULARITY = 0.2  # allowed relative deviation of a sampling interval from the median


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class TeachRecording:
    """A recorded teach-in trajectory.

    Attributes:
        t: sample times [s], shape (K,), strictly increasing.
        positions: TCP positions in the base frame [m], shape (K, 3).
        source: file the recording was read from, or None.
    """

    t: np.ndarray
    positions: np.ndarray
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        t = _readonly(self.t)
        p = _readonly(self.positions)
        where = f"{self.source}: " if self.source else ""
        if t.ndim != 1 or p.shape != (t.size, 3):
            raise InvalidInputError(
                f"{where}t must have shape (K,) and positions (K, 3), got {t.shape}, {p.shape}"
            )
        if t.size < 2:
            raise InvalidInputError(f"{where}a recording needs at least 2 samples, got {t.size}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise InvalidInputError(f"{where}recording contains non-finite values")
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.flatnonzero(dt <= 0)[0]) + 1
            raise InvalidInputError(
                f"{where}time must increase strictly: sample {i} has t = {t[i]!r} s after "
                f"t = {t[i - 1]!r} s"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "positions", p)

    @property
    def n_samples(self) -> int:
        """Number of samples K."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Recording duration [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def sample_rate(self) -> float:
        """Sampling rate from the median interval [Hz]."""
        return float(1.0 / np.median(np.diff(self.t)))


def _csv_data_lines(path: Path, kind: str, header: str) -> tuple[bool, list[tuple[int, str]]]:
    """Read a CSV file and check its header (the first line that is not blank or a comment).

    Args:
        path: the CSV file.
        kind: what the file holds, for the messages ("teach-in", "points").
        header: the expected header, e.g. ``"x,y,z"`` (spaces and case are ignored).

    Returns:
        (whether a header line was found, the data lines after it as (line number, stripped
        text), blank and ``#`` lines left out).

    Raises:
        InvalidInputError: missing or unreadable file, or a wrong header (with its line number).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise InvalidInputError(f"{path}: {kind} file not found") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: cannot read {kind} file: {exc}") from exc
    lines: list[tuple[int, str]] = []
    header_seen = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if not header_seen:
            if line.replace(" ", "").lower() != header:
                raise InvalidInputError(
                    f"{path}, line {lineno}: expected the header '{header}', got {line!r}"
                )
            header_seen = True
            continue
        lines.append((lineno, line))
    return header_seen, lines


def load_teach_csv(path: str | Path) -> TeachRecording:
    """Read a teach-in CSV file with header ``t,x,y,z`` (SI units: s, m).

    Blank lines and lines starting with ``#`` are ignored.

    Args:
        path: the CSV file.

    Returns:
        the :class:`TeachRecording`.

    Raises:
        InvalidInputError: missing or unreadable file, wrong header, a malformed or non-finite
            row (the message gives the line number), no data rows, or non-increasing time.
    """
    path = Path(path)
    header_seen, lines = _csv_data_lines(path, "teach-in", HEADER)
    rows: list[tuple[float, float, float, float]] = []
    for lineno, line in lines:
        fields = line.split(",")
        if len(fields) != 4:
            raise InvalidInputError(
                f"{path}, line {lineno}: expected 4 comma-separated values t,x,y,z, "
                f"got {len(fields)}: {line!r}"
            )
        try:
            vals = tuple(float(f) for f in fields)
        except ValueError as exc:
            raise InvalidInputError(f"{path}, line {lineno}: not a number: {line!r}") from exc
        if not all(math.isfinite(v) for v in vals):
            raise InvalidInputError(f"{path}, line {lineno}: non-finite value: {line!r}")
        if rows and vals[0] <= rows[-1][0]:
            raise InvalidInputError(
                f"{path}, line {lineno}: time {vals[0]!r} s does not increase "
                f"(previous {rows[-1][0]!r} s)"
            )
        rows.append(vals)  # type: ignore[arg-type]
    if not header_seen:
        raise InvalidInputError(f"{path}: empty file, expected the header '{HEADER}' and data")
    if len(rows) < 2:
        raise InvalidInputError(f"{path}: needs at least 2 data rows, got {len(rows)}")
    data = np.array(rows)
    return TeachRecording(t=data[:, 0], positions=data[:, 1:], source=str(path))


def load_points_csv(path: str | Path) -> np.ndarray:
    """Read path points from a CSV file with header ``x,y,z`` [m] (``#`` comments allowed).

    Args:
        path: the CSV file.

    Returns:
        points [m], shape (N, 3).

    Raises:
        InvalidInputError: missing file, wrong header, malformed or non-finite row (with the line
            number), or fewer than 3 points.
    """
    path = Path(path)
    _, lines = _csv_data_lines(path, "points", "x,y,z")
    rows: list[list[float]] = []
    for lineno, line in lines:
        fields = line.split(",")
        try:
            vals = [float(f) for f in fields]
        except ValueError as exc:
            raise InvalidInputError(f"{path}, line {lineno}: not a number: {line!r}") from exc
        if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
            raise InvalidInputError(
                f"{path}, line {lineno}: expected 3 finite values x,y,z, got {line!r}"
            )
        rows.append(vals)
    if len(rows) < 3:
        raise InvalidInputError(f"{path}: needs at least 3 points, got {len(rows)}")
    return np.array(rows)


def save_teach_csv(path: str | Path, recording: TeachRecording, comment: str = "") -> None:
    """Write a recording as CSV with header ``t,x,y,z`` (t to 0.1 ms, x, y, z to 1 µm).

    Args:
        path: output file.
        recording: the recording.
        comment: optional text written as ``#`` lines before the header.
    """
    lines = [f"# {c}" for c in comment.splitlines() if c.strip()]
    lines.append(HEADER)
    for ti, (x, y, z) in zip(recording.t, recording.positions, strict=True):
        lines.append(f"{ti:.4f},{x:.6f},{y:.6f},{z:.6f}")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def _check_uniform(rec: TeachRecording) -> float:
    dt = np.diff(rec.t)
    med = float(np.median(dt))
    bad = np.abs(dt - med) > _DT_IRREGULARITY * med
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0]) + 1
        raise InvalidInputError(
            f"{rec.source or 'recording'}: irregular sampling at sample {i} "
            f"(interval {dt[i - 1]:.4g} s, median {med:.4g} s); the low-pass filter needs a "
            f"uniform rate (within {_DT_IRREGULARITY:.0%})"
        )
    return med


def smooth_positions(
    recording: TeachRecording, cutoff_hz: float = 2.0, order: int = 4
) -> np.ndarray:
    """Zero-phase Butterworth low-pass of the recorded positions (removes hand tremor).

    Args:
        recording: uniformly sampled recording.
        cutoff_hz: -3 dB cut-off of one pass [Hz] (the forward-backward pass squares the
            magnitude response); must be below the Nyquist frequency.
        order: Butterworth order of one pass.

    Returns:
        smoothed positions [m], shape (K, 3).
    """
    dt = _check_uniform(recording)
    fs = 1.0 / dt
    if not 0.0 < cutoff_hz < 0.5 * fs:
        raise InvalidInputError(
            f"cutoff_hz = {cutoff_hz!r} must be in (0, {0.5 * fs:g}) Hz (Nyquist at {fs:g} Hz)"
        )
    # Imported here: scipy.signal takes ~1.5 s to import, and only a teach-in recording
    # needs it (every run and every worker process imports this module).
    from scipy.signal import butter, sosfiltfilt

    sos = butter(int(order), cutoff_hz, btype="low", fs=fs, output="sos")
    padlen = 3 * (2 * len(sos) + 1)
    if recording.n_samples <= padlen:
        raise InvalidInputError(
            f"recording too short for smoothing: {recording.n_samples} samples, need > {padlen}"
        )
    return sosfiltfilt(sos, recording.positions, axis=0)


def rdp(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker simplification of a 3-D polyline (point-to-segment distance).

    Args:
        points: polyline vertices [m], shape (K, 3).
        tolerance: maximum distance of a dropped vertex from the simplified polyline [m], > 0.

    Returns:
        indices of the kept vertices, increasing, first and last included, shape (P,).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
        raise InvalidInputError(f"points must have shape (K >= 2, 3), got {pts.shape}")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InvalidInputError(f"tolerance must be finite and > 0 [m], got {tolerance!r}")
    keep = np.zeros(pts.shape[0], dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, pts.shape[0] - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        a, b = pts[i], pts[j]
        seg = b - a
        q = pts[i + 1 : j] - a
        L2 = float(seg @ seg)
        if L2 > 0.0:
            u = np.clip(q @ seg / L2, 0.0, 1.0)
            d = np.linalg.norm(q - u[:, None] * seg, axis=1)
        else:
            d = np.linalg.norm(q, axis=1)
        k = int(np.argmax(d))
        if d[k] > tolerance:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return np.flatnonzero(keep)


@dataclass(frozen=True)
class PointSelection:
    """Points selected from a recording for the quartic spline.

    Attributes:
        indices: indices of the selected samples in the recording, shape (P,).
        points: selected (smoothed) positions [m], shape (P, 3).
        smoothed: the smoothed recording [m], shape (K, 3).
        kept: indices of the recording samples kept after rest removal, shape (K',).
        tolerance: RDP / spline tolerance used [m].
        max_spacing: maximum spacing along the recording used [m].
        max_deviation: largest distance of a kept smoothed sample from the spline through
            ``points`` [m] (measured near its own segment).
    """

    indices: np.ndarray
    points: np.ndarray
    smoothed: np.ndarray
    kept: np.ndarray
    tolerance: float
    max_spacing: float
    max_deviation: float

    def __post_init__(self) -> None:
        for name in ("indices", "kept"):
            a = np.array(getattr(self, name), dtype=int)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        for name in ("points", "smoothed"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    def spline(self) -> QuarticSpline:
        """The quartic spline through the selected points."""
        return QuarticSpline(self.points)


def _segment_deviation(
    spline: QuarticSpline, samples: np.ndarray, sel_pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per interval of selected points: max distance of the samples in it from the spline.

    Args:
        spline: spline through the selection.
        samples: kept smoothed samples [m], shape (K', 3).
        sel_pos: positions of the selected points within ``samples``, shape (P,).
    """
    knots = spline.knots
    m = knots.size - 1  # intervals between consecutive selected points
    dev = np.zeros(m)
    arg = np.full(m, -1)
    w = np.linspace(0.0, 1.0, 241)
    for s in range(m):
        a, b = sel_pos[s], sel_pos[s + 1]
        if b - a < 2:
            continue
        lo, hi = knots[max(s - 1, 0)], knots[min(s + 2, m)]
        dense = spline(lo + (hi - lo) * w)
        q = samples[a + 1 : b]
        d2 = np.min(np.sum((q[:, None, :] - dense[None, :, :]) ** 2, axis=2), axis=1)
        k = int(np.argmax(d2))
        dev[s] = math.sqrt(float(d2[k]))
        arg[s] = a + 1 + k
    return dev, arg


def select_points(
    recording: TeachRecording,
    tolerance: float = 0.003,
    max_spacing: float = 0.05,
    cutoff_hz: float = 2.0,
    rest_speed: float = 0.005,
    max_refine: int = 10,
) -> PointSelection:
    """Select a limited number of points that keep the shape of a recording (§4.4).

    Smoothing, rest removal, RDP, maximum spacing and spline refinement as described in the
    module docstring.

    Args:
        recording: the teach-in recording (uniform sampling).
        tolerance: shape tolerance [m]: the spline through the points stays within it of the
            smoothed recording (up to the refinement limit). Default 3 mm.
        max_spacing: maximum distance between consecutive points along the recording [m].
        cutoff_hz: low-pass cut-off [Hz] (see :func:`smooth_positions`).
        rest_speed: samples slower than this are resting samples [m/s].
        max_refine: maximum rounds of spline refinement (0 disables it).

    Returns:
        the :class:`PointSelection`.

    Raises:
        InvalidInputError: bad parameters, or a recording without motion.
    """
    for name, v in (("tolerance", tolerance), ("max_spacing", max_spacing)):
        if not (math.isfinite(v) and v > 0):
            raise InvalidInputError(f"{name} must be finite and > 0 [m], got {v!r}")
    if not (math.isfinite(rest_speed) and rest_speed >= 0):
        raise InvalidInputError(f"rest_speed must be finite and >= 0 [m/s], got {rest_speed!r}")
    smoothed = smooth_positions(recording, cutoff_hz)
    speed = np.linalg.norm(np.gradient(smoothed, recording.t, axis=0), axis=1)
    moving = speed >= rest_speed
    if np.count_nonzero(moving) < 3:
        raise InvalidInputError(
            f"{recording.source or 'recording'}: the hand never moves faster than "
            f"rest_speed = {rest_speed} m/s"
        )
    first, last = int(np.flatnonzero(moving)[0]), int(np.flatnonzero(moving)[-1])
    mask = moving.copy()
    rest_start = ~moving[first : last + 1] & np.concatenate(([True], moving[first:last]))
    mask[first : last + 1] |= rest_start  # keep the first sample of each interior rest
    kept = np.flatnonzero(mask)
    samples = smoothed[kept]
    # drop samples closer than the spline's repeated-point limit to their predecessor
    step = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    ok = np.concatenate(([True], step > 10 * MIN_POINT_DISTANCE_M))
    kept, samples = kept[ok], samples[ok]
    cum = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(samples, axis=0), axis=1))))

    sel = set(rdp(samples, tolerance).tolist())
    ordered = sorted(sel)
    for a, b in zip(ordered[:-1], ordered[1:], strict=True):  # maximum spacing
        gap = cum[b] - cum[a]
        if gap > max_spacing:
            n_new = int(math.ceil(gap / max_spacing)) - 1
            targets = cum[a] + gap * np.arange(1, n_new + 1) / (n_new + 1)
            sel.update(np.searchsorted(cum, targets).tolist())
    sel_pos = np.array(sorted(sel))

    spline = QuarticSpline(samples[sel_pos])
    dev, arg = _segment_deviation(spline, samples, sel_pos)
    for _ in range(max_refine):  # spline refinement
        add = arg[dev > tolerance]
        if add.size == 0:
            break
        sel_pos = np.union1d(sel_pos, add)
        spline = QuarticSpline(samples[sel_pos])
        dev, arg = _segment_deviation(spline, samples, sel_pos)
    return PointSelection(
        indices=kept[sel_pos],
        points=samples[sel_pos],
        smoothed=smoothed,
        kept=kept,
        tolerance=float(tolerance),
        max_spacing=float(max_spacing),
        max_deviation=float(dev.max(initial=0.0)),
    )


def _as_points(points: np.ndarray) -> np.ndarray:
    pts = np.array(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
        raise InvalidInputError(f"points must be finite with shape (N, 3) [m], got {pts.shape}")
    return pts


def flatten(
    points: np.ndarray, start_index: int, stop_index: int, z: float | None = None
) -> np.ndarray:
    """Set the z-coordinate equal over the points ``start_index <= i < stop_index`` (§4.4).

    Args:
        points: selected points [m], shape (N, 3).
        start_index: first point to flatten (0-based).
        stop_index: one past the last point to flatten (Python half-open range).
        z: the common height [m]; default the mean z of the range.

    Returns:
        a flattened copy [m], shape (N, 3).
    """
    pts = _as_points(points)
    n = pts.shape[0]
    if not (0 <= start_index < stop_index <= n):
        raise InvalidInputError(
            f"index range [{start_index}, {stop_index}) must satisfy 0 <= start < stop <= {n}"
        )
    zz = float(np.mean(pts[start_index:stop_index, 2])) if z is None else float(z)
    if not math.isfinite(zz):
        raise InvalidInputError(f"z must be finite [m], got {z!r}")
    pts[start_index:stop_index, 2] = zz
    return pts


def flatten_parameter_range(
    points: np.ndarray, theta_start: float, theta_stop: float, z: float | None = None
) -> np.ndarray:
    """Flatten the points whose chord-length parameter lies in [theta_start, theta_stop].

    The parameter is the one :class:`~ropewind.path.spline.QuarticSpline` gives the points
    (normalised cumulative chord length).

    Args:
        points: selected points [m], shape (N, 3).
        theta_start: start of the parameter range in [0, 1].
        theta_stop: end of the parameter range in [0, 1], > theta_start.
        z: the common height [m]; default the mean z of the points in the range.

    Returns:
        a flattened copy [m], shape (N, 3).
    """
    pts = _as_points(points)
    if not (0.0 <= theta_start < theta_stop <= 1.0):
        raise InvalidInputError(
            f"need 0 <= theta_start < theta_stop <= 1, got {theta_start!r}, {theta_stop!r}"
        )
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    theta = np.concatenate(([0.0], np.cumsum(chords))) / max(float(chords.sum()), 1e-300)
    idx = np.flatnonzero((theta >= theta_start) & (theta <= theta_stop))
    if idx.size == 0:
        raise InvalidInputError(f"no point has a parameter in [{theta_start}, {theta_stop}]")
    return flatten(pts, int(idx[0]), int(idx[-1]) + 1, z)
