"""The compiled single-pose IK (``AnalyticIK.ik`` / ``ik_all`` on ``ropewind.robot.ik_path``)
against the scalar pure-Python algorithm it replaced (kept below as a private reference, as it
was in src/ropewind/robot/ik.py): the same q bit for bit, the same arm angle, the same
UnreachableError / InvalidInputError (type, message, position, pose) in every case."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ropewind.exceptions import UnreachableError
from ropewind.robot import iiwa7, iiwa14, lwr4

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_BRANCH_ORDER = (0, 1, 2, 4, 3, 5, 6, 7)
_EPS_SIN = 1e-10
_EPS_AXIS = 1e-6
_TOL_REACH = 1e-9
_TOL_LIMIT = 1e-12
_PSI_GRID_STEP = math.radians(0.5)

ROBOTS = {
    "lwr4": lwr4(),
    "lwr4_tool": lwr4(tool_offset=0.12),
    "lwr4_flange": lwr4(tool_offset=0.05, base="flange"),
    "iiwa7": iiwa7(),
    "iiwa14": iiwa14(tool_offset=0.1),
}


# ---------------------------------------------------------------- the scalar reference
def _wrap(a: float) -> float:
    if -_PI < a <= _PI:
        return a
    a = math.fmod(a + _PI, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - _PI


def _flip(q: list[float], bits: int) -> list[float]:
    coupled_sh = q[1] == 0.0 and math.copysign(1.0, q[1]) > 0
    coupled_wr = q[5] == 0.0 and math.copysign(1.0, q[5]) > 0
    q = list(q)
    if bits & 1:
        q[0] += _PI
        q[1] = -q[1]
        q[2] += _PI
    if bits & 2:
        q[2] += _PI
        q[3] = -q[3]
        q[4] += _PI
    if bits & 4:
        q[4] += _PI
        q[5] = -q[5]
        q[6] += _PI
    for i in (0, 2, 4, 6):
        q[i] = _wrap(q[i])
    if coupled_sh:
        q[0] = q[2] = 0.5 * _wrap(q[0] + q[2])
    if coupled_wr:
        q[4] = q[6] = 0.5 * _wrap(q[4] + q[6])
    return q


class _ScalarIK:
    """AnalyticIK.ik and ik_all as they were (pure Python), on an AnalyticIK's constants; the
    pose and arm-angle checks and the arm-angle grid search are the (unchanged) AnalyticIK's."""

    def __init__(self, ik) -> None:
        self.ik_ = ik
        self.d3, self.d5 = ik.d3, ik.d5
        self.q_min, self.q_max = ik.q_min, ik.q_max
        self._qmin = [float(v) for v in ik.q_min]
        self._qmax = [float(v) for v in ik.q_max]
        self.tool_offset, self.shoulder_height = ik.tool_offset, ik.shoulder_height

    def _wrist(self, T):
        r = T[:3, :3].ravel().tolist()
        t = self.tool_offset
        x = float(T[0, 3]) - t * r[2]
        y = float(T[1, 3]) - t * r[5]
        z = float(T[2, 3]) - t * r[8] - self.shoulder_height
        return r, x, y, z

    def _base(self, r, x, y, z, psi):
        d3, d5 = self.d3, self.d5
        L2 = x * x + y * y + z * z
        c4 = (L2 - d3 * d3 - d5 * d5) / (2.0 * d3 * d5)
        if c4 > 1.0 + _TOL_REACH:
            return None, (
                f"wrist centre at distance {math.sqrt(L2):.4f} m from the shoulder is beyond the "
                f"reach d3 + d5 = {d3 + d5:.4f} m"
            )
        if c4 < -1.0 - _TOL_REACH:
            return None, (
                f"wrist centre at distance {math.sqrt(L2):.4f} m from the shoulder is closer than "
                f"|d3 - d5| = {abs(d3 - d5):.4f} m"
            )
        c4 = min(1.0, max(-1.0, c4))
        q4 = math.acos(c4)
        rxy = math.hypot(x, y)
        if rxy < _EPS_AXIS:
            return None, (
                f"singular: wrist centre on the shoulder axis z0 (distance {rxy:.2e} m), the "
                "reference plane of the arm angle is undefined"
            )
        s4 = math.sin(q4)
        q1o = math.atan2(y, x)
        q2o = math.atan2(-rxy, z) + math.atan2(d5 * s4, d3 + d5 * c4)
        c1, s1 = math.cos(q1o), math.sin(q1o)
        c2, s2 = math.cos(q2o), math.sin(q2o)
        o = (c1 * c2, c1 * s2, -s1, s1 * c2, s1 * s2, c1, s2, -c2, 0.0)
        L = math.sqrt(L2)
        ex, ey, ez = x / L, y / L, z / L
        sp, cp = math.sin(psi), math.cos(psi)
        v = 1.0 - cp
        w = (
            cp + v * ex * ex,
            v * ex * ey - sp * ez,
            v * ex * ez + sp * ey,
            v * ex * ey + sp * ez,
            cp + v * ey * ey,
            v * ey * ez - sp * ex,
            v * ex * ez - sp * ey,
            v * ey * ez + sp * ex,
            cp + v * ez * ez,
        )
        a = [
            w[3 * i] * o[j] + w[3 * i + 1] * o[3 + j] + w[3 * i + 2] * o[6 + j]
            for i in range(3)
            for j in range(3)
        ]
        s2 = math.hypot(a[1], a[4])
        q2 = math.atan2(s2, -a[7])
        if s2 > _EPS_SIN:
            q1 = math.atan2(a[4], a[1])
        else:
            q1 = 0.5 * math.atan2(a[3], a[0])
            q2 = 0.0
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        q3 = math.atan2(-s1 * a[0] + c1 * a[3], c1 * c2 * a[0] + s1 * c2 * a[3] + s2 * a[6])
        b = (
            a[0] * c4 + a[1] * s4,
            a[2],
            a[0] * s4 - a[1] * c4,
            a[3] * c4 + a[4] * s4,
            a[5],
            a[3] * s4 - a[4] * c4,
            a[6] * c4 + a[7] * s4,
            a[8],
            a[6] * s4 - a[7] * c4,
        )
        m = [
            b[i] * r[j] + b[3 + i] * r[3 + j] + b[6 + i] * r[6 + j]
            for i in range(3)
            for j in range(3)
        ]
        s6 = math.hypot(m[2], m[5])
        q6 = math.atan2(s6, m[8])
        if s6 > _EPS_SIN:
            q5 = math.atan2(-m[5], -m[2])
        else:
            q5 = 0.5 * math.atan2(m[3], m[0])
            q6 = 0.0
        c5, s5, c6, s6 = math.cos(q5), math.sin(q5), math.cos(q6), math.sin(q6)
        q7 = math.atan2(-s5 * m[0] + c5 * m[3], c5 * c6 * m[0] + s5 * c6 * m[3] + s6 * m[6])
        return [q1, q2, q3, q4, q5, q6, q7], ""

    def _within(self, q):
        lo, hi = self._qmin, self._qmax
        for i in range(7):
            if q[i] < lo[i] - _TOL_LIMIT or q[i] > hi[i] + _TOL_LIMIT:
                return False
        return True

    def _clip(self, q):
        return np.minimum(np.maximum(np.array(q), self.q_min), self.q_max)

    def _thesis_bits(self, q):
        lo, hi = self._qmin, self._qmax
        bits = 0
        q = list(q)
        for i, bit in ((0, 1), (2, 2), (4, 4), (6, 4)):
            if q[i] < lo[i] or q[i] > hi[i]:
                bits ^= bit
                q = _flip(q, bit)
        return bits

    def _select(self, base, q_ref):
        if q_ref is not None:
            best, best_d = None, math.inf
            for bits in _BRANCH_ORDER:
                qb = _flip(base, bits)
                if self._within(qb):
                    dist = sum((qb[i] - q_ref[i]) ** 2 for i in range(7))
                    if dist < best_d:
                        best, best_d = qb, dist
            return best
        qb = _flip(base, self._thesis_bits(base))
        if self._within(qb):
            return qb
        for bits in _BRANCH_ORDER:
            qb = _flip(base, bits)
            if self._within(qb):
                return qb
        return None

    def _checked_base(self, T_base_tcp, psi):
        T = self.ik_._check_pose(T_base_tcp)
        psi = self.ik_._check_psi(psi)
        wrist = self._wrist(T)
        base, reason = self._base(*wrist, psi)
        if base is None:
            raise UnreachableError(reason, position=T[:3, 3], pose=T)
        return T, psi, wrist, base

    def ik(self, T_base_tcp, psi, *, q_ref=None, search_psi=True, return_psi=False):
        T, psi, (r, x, y, z), base = self._checked_base(T_base_tcp, psi)
        q = self._select(base, q_ref)
        if q is not None:
            qa = self._clip(q)
            return (qa, psi) if return_psi else qa
        if base[3] > self._qmax[3] + _TOL_LIMIT:
            raise UnreachableError(
                f"elbow angle |q4| = {base[3]:.4f} rad exceeds its limit {self._qmax[3]:.4f} rad "
                "for every arm angle (wrist centre too close to the shoulder)",
                position=T[:3, 3],
                pose=T,
            )
        if not search_psi:
            raise UnreachableError(
                f"no IK branch within the joint limits at arm angle psi = {psi:.4f} rad "
                f"(base branch q = {np.array2string(np.array(base), precision=3)})",
                position=T[:3, 3],
                pose=T,
            )
        psi2 = self.ik_._search_psi(T, psi)
        if psi2 is None:
            raise UnreachableError(
                "no arm angle gives a solution within the joint limits "
                f"(searched a {math.degrees(_PSI_GRID_STEP):.1f} deg grid)",
                position=T[:3, 3],
                pose=T,
            )
        base, _ = self._base(r, x, y, z, psi2)
        q = self._select(base, q_ref) if base is not None else None
        if q is None:
            raise UnreachableError("arm-angle search inconsistent", position=T[:3, 3], pose=T)
        qa = self._clip(q)
        return (qa, psi2) if return_psi else qa

    def ik_all(self, T_base_tcp, psi):
        _, _, _, base = self._checked_base(T_base_tcp, psi)
        sols = [self._clip(qb) for bits in _BRANCH_ORDER if self._within(qb := _flip(base, bits))]
        return np.array(sols).reshape(-1, 7)


# ---------------------------------------------------------------- comparison
def _outcome(f, *args, **kwargs):
    """What ``f(*args, **kwargs)`` gives: the arrays' bytes (bit for bit), or the exception's
    every field (any exception: a pose or arm angle Python itself cannot convert included)."""
    try:
        out = f(*args, **kwargs)
    except Exception as exc:
        fields = [type(exc).__name__, str(exc)]
        for name in ("reason", "point_index"):
            fields.append(getattr(exc, name, None))
        for name in ("position", "pose"):
            v = getattr(exc, name, None)
            fields.append(None if v is None else v.tobytes())
        return ("raised", *fields)
    if isinstance(out, tuple):
        q, psi = out
        return ("ok", q.dtype.str, q.shape, q.tobytes(), type(psi).__name__, psi)
    return ("ok", out.dtype.str, out.shape, out.tobytes())


def _poses(robot, rng, n):
    """Random poses: reachable ones (about half near the wrist or shoulder singularity,
    sin q6 or sin q2 at 0 or down to 1e-13), beyond reach, too close to the shoulder, and
    with the wrist centre on (or near) the shoulder axis."""
    qs = rng.uniform(robot.q_min, robot.q_max, size=(n, 7))
    kind = rng.integers(0, 10, n)
    qs[kind == 1, 5] = 0.0
    qs[kind == 2, 5] = 10.0 ** rng.uniform(-13, -6, (kind == 2).sum())
    qs[kind == 3, 1] = 0.0
    qs[kind == 4, 1] = 10.0 ** rng.uniform(-13, -6, (kind == 4).sum())
    qs[kind == 5, 3] = 10.0 ** rng.uniform(-9, -3, (kind == 5).sum())  # stretched arm
    Ts = np.array([robot.fk(q) for q in qs])
    Ts[kind == 6, :3, 3] *= 3.0  # beyond reach
    ik = robot.analytic_ik
    sh = np.array([0.0, 0.0, ik.shoulder_height])
    for k in np.flatnonzero(kind == 7):  # the wrist centre near the shoulder or on its axis
        z7 = Ts[k, :3, 2]
        w = sh + rng.choice([0.0, 1e-7, 1e-5]) * rng.normal(size=3)
        if rng.uniform() < 0.5:
            w = sh + np.array([rng.choice([0.0, 1e-7, 3e-6]), 0.0, rng.uniform(-0.8, 0.8)])
        Ts[k, :3, 3] = w + ik.tool_offset * z7
    return qs, Ts


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_compiled_ik_equals_the_scalar_ik(name):
    robot = ROBOTS[name]
    ik = robot.analytic_ik
    ref = _ScalarIK(ik)
    rng = np.random.default_rng(sum(map(ord, name)))
    n = 1500
    qs, Ts = _poses(robot, rng, n)
    counts: dict[str, int] = {}
    for k in range(n):
        T = Ts[k]
        try:
            psi0 = robot.arm_angle(qs[k])
        except UnreachableError:
            psi0 = 0.3
        psi = float(rng.choice([psi0, psi0 + rng.normal(0.0, 0.05), rng.uniform(-4.0, 4.0)]))
        q_ref = None
        u = rng.uniform()
        if u < 0.4:
            q_ref = rng.uniform(robot.q_min, robot.q_max)
        elif u < 0.6:
            q_ref = qs[k] + rng.normal(0.0, 1e-3, 7)
        elif u < 0.7:  # half-way between two branches: a tie the scalar sum must break
            sols = ref.ik_all(T, psi) if _outcome(ref.ik_all, T, psi)[0] == "ok" else []
            if len(sols) >= 2:
                q_ref = 0.5 * (sols[0] + sols[1])
        search = bool(rng.uniform() < 0.5)
        for kw in ({"q_ref": q_ref, "search_psi": search}, {"q_ref": q_ref, "return_psi": True}):
            old = _outcome(ref.ik, T, psi, **kw)
            assert _outcome(robot.ik, T, psi, **kw) == old, (k, psi, kw)
            assert _outcome(ik.ik, T, psi, **kw) == old, (k, psi, kw)
            key = old[0] if old[0] == "ok" else old[3][:20]
            counts[key] = counts.get(key, 0) + 1
        assert _outcome(robot.ik_all, T, psi) == _outcome(ref.ik_all, T, psi), (k, psi)
    # every path was taken: solved, beyond reach, too close, singular, no branch, psi search
    assert counts["ok"] > n
    for start in ("wrist centre at dis", "singular: wrist cen", "no IK branch within"):
        assert any(key.startswith(start) for key in counts), (start, counts)


def test_near_ties_and_psi_search_equal_the_scalar_ik(monkeypatch):
    """q_ref exactly half-way between two branches (the kernel leaves the choice to the scalar
    sum of squares) and arm angles that need the grid search, with q_ref."""
    robot = ROBOTS["lwr4_tool"]
    ik = robot.analytic_ik
    ref = _ScalarIK(ik)
    handed_back = []
    nearest = ik._nearest
    monkeypatch.setattr(ik, "_nearest", lambda *a: handed_back.append(1) or nearest(*a))
    rng = np.random.default_rng(3)
    n_tie = n_search = 0
    for _ in range(400):
        q = rng.uniform(robot.q_min, robot.q_max)
        T = robot.fk(q)
        psi = float(rng.uniform(-np.pi, np.pi))
        sols = ref.ik_all(T, psi)
        for i, j in ((0, 1), (0, 2), (1, 3)):
            if len(sols) > j:
                q_ref = 0.5 * (sols[i] + sols[j])
                n_tie += 1
            else:
                q_ref = q
                n_search += len(sols) == 0
            args = {"q_ref": q_ref, "return_psi": True}
            assert _outcome(robot.ik, T, psi, **args) == _outcome(ref.ik, T, psi, **args)
    assert n_tie > 100 and n_search > 10
    assert len(handed_back) > n_tie // 2  # the ties went to the scalar sum of squares


def test_inputs_and_errors_equal_the_scalar_ik():
    """Lists, Fortran-order and strided poses, poses just inside and outside the rotation
    tolerance, bad arm angles, a bad pose and a bad arm angle together (the pose first)."""
    robot = ROBOTS["iiwa7"]
    ik = robot.analytic_ik
    ref = _ScalarIK(ik)
    q = np.array([0.3, 0.7, -0.4, 1.2, 0.5, -0.8, 0.2])
    T = robot.fk(q)
    psi = robot.arm_angle(q)
    big = np.zeros((4, 8))
    big[:, ::2] = T
    off = T.copy()
    off[0, 0] += 7e-7  # between the fast check's half tolerance and the full tolerance
    bad = T.copy()
    bad[0, 0] += 1e-3
    nan = T.copy()
    nan[1, 3] = np.nan
    row = T.copy()
    row[3, 3] = 1.0 + 1e-12
    poses = [T, T.tolist(), np.asfortranarray(T), big[:, ::2], off, bad, nan, row, T[:3], "x"]
    poses.append(T.astype(np.float32))
    for P in poses:
        for p in (psi, np.float64(psi), 1, float("nan"), math.inf, "a", None, 10**400):
            for kw in ({}, {"q_ref": q.tolist()}, {"search_psi": False, "return_psi": True}):
                assert _outcome(ik.ik, P, p, **kw) == _outcome(ref.ik, P, p, **kw), (P, p, kw)
            assert _outcome(ik.ik_all, P, p) == _outcome(ref.ik_all, P, p), (P, p)


def test_batch_fallback_equals_the_scalar_ik():
    """ik_batch's psi search goes through ik: row k is the scalar ik's, bit for bit."""
    robot = ROBOTS["iiwa14"]
    ref = _ScalarIK(robot.analytic_ik)
    rng = np.random.default_rng(8)
    qs = rng.uniform(robot.q_min, robot.q_max, size=(300, 7))
    Ts = np.array([robot.fk(q) for q in qs])
    psis = rng.uniform(-np.pi, np.pi, 300)
    q_b, valid = robot.ik_batch(Ts, psis, on_failure="mask")
    for k in np.flatnonzero(valid):
        q_s = robot.ik(Ts[k], psis[k])
        np.testing.assert_allclose(q_b[k], q_s, rtol=0.0, atol=1e-12)
        assert q_s.tobytes() == ref.ik(Ts[k], psis[k]).tobytes()


@pytest.mark.parametrize("name", ["lwr4", "lwr4_tool", "iiwa7"])
def test_ik_path_base_solutions_equal_the_scalar_ik(name):
    """path_bases against the scalar base solution: the same failures, the same angles (bit
    for bit on this platform; 1e-12 rad asserted)."""
    from ropewind.robot.ik_path import ik_params, path_bases

    robot = ROBOTS[name]
    ik = robot.analytic_ik
    ref = _ScalarIK(ik)
    rng = np.random.default_rng(11)
    qs = rng.uniform(robot.q_min, robot.q_max, size=(300, 7))
    Ts = np.array([robot.fk(q) for q in qs])
    Ts[::37, :3, 3] *= 3.0  # some beyond reach
    psis = rng.uniform(-math.pi, math.pi, 5)
    base, aux, code = path_bases(Ts, psis, ik_params(ik))
    for i, psi in enumerate(psis):
        for k, T in enumerate(Ts):
            q, _ = ref._base(*ref._wrist(T), float(psi))
            assert (q is None) == (code[i, k] != 0)
            if q is not None:
                np.testing.assert_allclose(base[i, k], q, rtol=0.0, atol=1e-12)
