"""3D views of a run: the arm (capsule links from the link poses), the rods, the path and the rope.

* :func:`scene_from_result` turns a result (or a log, via :func:`scene_from_log`) into an
  :class:`ArmScene`: plain arrays, sub-sampled in time.
* :func:`render_gif` renders it offscreen with matplotlib (Agg) into an animated GIF - for the
  report, no display needed.
* :func:`serve` shows it interactively in the browser with `viser <https://viser.studio>`_
  (``ropewind view LOG``): a time slider, play/pause and the speed; bound to 127.0.0.1.

Why viser: it is maintained (releases every few weeks), pure Python with the web client bundled
in the wheel (works offline, no CDN, no build step, no separate server process), speaks WebSocket
from the same process, and has the primitives needed here (cylinders, spheres, line segments,
GUI sliders). meshcat-python, the usual alternative in robotics, needs a ZeroMQ server process
and has had few releases in recent years.

The rope is drawn as the simulation models it (``ropewind.sim.closed_loop``): the straight free
segment from the anchor to the spool centre, which pulls with the tension; the TCP trace so far
shows where the rope has been laid.
"""

from __future__ import annotations

import io
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.sim.states import Phase

__all__ = [
    "ArmScene",
    "RodGeometry",
    "scene_from_result",
    "scene_from_log",
    "render_gif",
    "serve",
    "LINK_RADIUS_M",
    "TABLE_Z_M",
]

LINK_RADIUS_M = 0.06  # radius of the capsule links (LWR IV+ links are ~0.06-0.07 m) [m]
TABLE_Z_M = -0.3105  # the LWR IV+'s mounting plane in the shoulder base frame [m] (default)
SPOOL_RADIUS_M = 0.03  # drawn spool radius [m]
_MIN_SEGMENT_M = 1e-3  # link segments shorter than this are not drawn


@dataclass(frozen=True)
class RodGeometry:
    """A rod to draw: name, base centre and tip centre [m] (3,), radius [m]."""

    name: str
    base: np.ndarray
    tip: np.ndarray
    radius_m: float


@dataclass(frozen=True)
class ArmScene:
    """Everything a 3D view of a run needs, sub-sampled in time.

    Attributes:
        t: times [s], shape (K,).
        chain: capsule chain points [m], shape (K, P, 3): pedestal foot, DH frame origins
            (duplicates removed) and the TCP.
        tcp: spool centre y_t [m], shape (K, 3).
        spool_axis: spool axis B, shape (K, 3).
        rods: the rods.
        anchor: fixed rope end [m], shape (3,), or None.
        path: the desired path σ(ϑ) sampled [m], shape (M, 3), or the TCP trace.
        trace: the full TCP trace [m], shape (K, 3).
        frame: "fs" or "pt" (or "").
        title: a title.
        table_z_m: height of the robot's mounting plane in the base frame [m] (the shoulder
            base: minus the model's ``base_to_shoulder``).
    """

    t: np.ndarray
    chain: np.ndarray
    tcp: np.ndarray
    spool_axis: np.ndarray
    rods: tuple[RodGeometry, ...]
    anchor: np.ndarray | None
    path: np.ndarray
    trace: np.ndarray
    frame: str = ""
    title: str = ""
    table_z_m: float = TABLE_Z_M


def _table_z(robot) -> float:
    """The robot's mounting plane in its base frame [m]: the flange, ``base_to_shoulder``
    below the shoulder (0 with ``base="flange"``)."""
    return -float(robot.params.base_to_shoulder) if robot.base == "shoulder" else 0.0


def _rods_geometry(rods) -> tuple[RodGeometry, ...]:
    out = []
    for r in rods or ():
        if isinstance(r, dict):
            name, base, axis = r["name"], r["base"], r["axis"]
            length, radius = r["length_m"], r["radius_m"]
        else:
            name, base, axis, length, radius = r.name, r.base, r.axis, r.length_m, r.radius_m
        b = np.asarray(base, dtype=float)
        a = np.asarray(axis, dtype=float)
        a = a / np.linalg.norm(a)
        out.append(RodGeometry(str(name), b, b + float(length) * a, float(radius)))
    return tuple(out)


def scene_from_result(
    res,
    robot=None,
    rods=None,
    anchor=None,
    path_points=None,
    rate_hz: float = 20.0,
) -> ArmScene:
    """An :class:`ArmScene` from a result: link poses of the logged q at ``rate_hz``.

    Args:
        res: a :class:`~ropewind.sim.closed_loop.SimulationResult` (signals t, q, y_t, B).
        robot: the robot model; default: the model (``[robot] model``) and tool offset of the
            result's scenario.
        rods: rods (``Rod`` objects or scenario dicts); default: from the result's meta.
        anchor: rope anchor [m], shape (3,); default: from the result's meta.
        path_points: the desired path sampled [m], shape (M, 3); default: the TCP trace of the
            traversal.
        rate_hz: frames per simulated second [Hz], > 0.
    """
    meta = getattr(res, "meta", None) or {}
    sc = meta.get("scenario") or {}
    if robot is None:
        from ropewind.robot import robot_model

        rc = sc.get("robot", {})
        robot = robot_model(
            str(rc.get("model", "lwr4")), tool_offset=float(rc.get("tool_offset_m", 0.0))
        )
    if rods is None:
        rods = sc.get("rods", ())
    if anchor is None and "rope" in sc:
        anchor = sc["rope"].get("anchor")
    t_all = np.asarray(res["t"])
    dt = float(np.median(np.diff(t_all))) if t_all.size > 1 else 1.0
    stride = max(1, int(round(1.0 / (rate_hz * dt))))
    idx = np.arange(0, t_all.size, stride)
    if idx[-1] != t_all.size - 1:
        idx = np.append(idx, t_all.size - 1)
    q = np.asarray(res["q"])[idx]
    chain = []
    table_z = _table_z(robot)
    for qk in q:
        T = robot.link_poses(qk)
        pts = [np.array([0.0, 0.0, table_z])]
        for p in T[:, :3, 3]:
            if np.linalg.norm(p - pts[-1]) > _MIN_SEGMENT_M:
                pts.append(p)
        tcp = robot.fk(qk)[:3, 3]
        if np.linalg.norm(tcp - pts[-1]) > _MIN_SEGMENT_M:
            pts.append(tcp)
        chain.append(pts)
    n = max(len(c) for c in chain)
    chain_arr = np.array([c + [c[-1]] * (n - len(c)) for c in chain])
    y = np.asarray(res["y_t"])
    if path_points is None:
        trav = np.asarray(res["phase"]) >= Phase.TRAVERSAL  # and a stop after it
        path_points = y[trav] if np.any(trav) else y
    frame = str(meta.get("frame", ""))
    return ArmScene(
        t=t_all[idx],
        chain=chain_arr,
        tcp=y[idx],
        spool_axis=np.asarray(res["B"])[idx],
        rods=_rods_geometry(rods),
        anchor=None if anchor is None else np.asarray(anchor, dtype=float),
        path=np.asarray(path_points, dtype=float),
        trace=y[idx],
        frame=frame,
        title=f"{sc.get('name', 'run')} ({frame.upper()})" if frame else str(sc.get("name", "")),
        table_z_m=table_z,
    )


def _path_from_meta(meta: dict[str, Any], log_path: Path) -> np.ndarray | None:
    """The desired path of a logged run, if its scenario and path files can still be found."""
    import importlib.resources

    from ropewind.sim.scenario import Scenario
    from ropewind.sim.setup import build_path

    data = meta.get("scenario")
    if not data:
        return None
    pkg = importlib.resources.files("ropewind") / "scenarios"
    for base in (log_path.parent, Path.cwd(), Path(str(pkg))):
        try:
            sc = Scenario.from_dict(data, base_dir=base, check_files=True)
            curve = build_path(sc)
        except Exception:  # noqa: BLE001 - try the next folder; the TCP trace is the fallback
            continue
        return curve(np.linspace(0.0, 1.0, 1500))
    return None


def scene_from_log(log_path, rate_hz: float = 20.0) -> ArmScene:
    """An :class:`ArmScene` from a log file written by ``ropewind simulate``/``run``.

    Raises:
        InvalidInputError: the file is missing or not a ropewind log.
    """
    from ropewind.exceptions import InvalidInputError
    from ropewind.sim.closed_loop import load_result

    p = Path(log_path)
    if not p.is_file():
        raise InvalidInputError(f"{p}: log file not found (expected a .rwlog written by ropewind)")
    res = load_result(p)
    if res["t"].size == 0:
        raise InvalidInputError(f"{p}: the log holds no samples")
    return scene_from_result(res, path_points=_path_from_meta(res.meta, p), rate_hz=rate_hz)


# --------------------------------------------------------------------------- offscreen GIF
def render_gif(
    scene: ArmScene,
    path=None,
    n_frames: int = 30,
    size_in: tuple[float, float] = (5.6, 4.8),
    dpi: int = 80,
    frame_s: float = 0.2,
) -> bytes:
    """Render the scene offscreen into an animated GIF (matplotlib Agg + Pillow).

    Args:
        scene: the scene.
        path: also write the GIF here, or None.
        n_frames: number of frames, evenly spaced over the run.
        size_in: image size [in] (times ``dpi`` gives pixels).
        dpi: resolution [dots per inch].
        frame_s: display time of one frame [s].

    Returns:
        The GIF file content.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from PIL import Image

    K = scene.t.size
    ks = np.unique(np.linspace(0, K - 1, max(1, n_frames)).astype(int))
    allpts = np.vstack([scene.chain.reshape(-1, 3), scene.path] + [r.tip[None] for r in scene.rods])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 0.85
    fig = plt.figure(figsize=size_in, dpi=dpi)
    ax = fig.add_subplot(projection="3d")
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.93)
    # The axes and the still parts are made once; each frame moves the arm's artists and
    # draws (rebuilding the axes per frame made its ticks anew: most of the render time).
    ax.plot(*scene.path.T, ":", color="0.55", lw=0.8)
    trace = ax.plot(*scene.trace[:1].T, color="C0", lw=1.0)[0]
    for rod in scene.rods:
        ax.plot(*np.c_[rod.base, rod.tip], color="0.3", lw=4, solid_capstyle="round")
    ch0 = scene.chain[0]
    arm = ax.plot(*ch0.T, color="#f08a24", lw=11, solid_capstyle="round", alpha=0.55)[0]
    joints = ax.scatter(*ch0[1:-1].T, color="0.25", s=10, depthshade=False)
    spool = ax.plot(*np.zeros((3, 2)), color="C2", lw=6, solid_capstyle="butt")[0]
    rope = None
    if scene.anchor is not None:
        rope = ax.plot(*np.c_[scene.anchor, scene.anchor], color="C3", lw=1.2)[0]
        ax.scatter(*scene.anchor, color="C3", s=12)
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=32, azim=-50)
    ax.set_xlabel("x [m]", fontsize=7, labelpad=-6)
    ax.set_ylabel("y [m]", fontsize=7, labelpad=-6)
    ax.set_zlabel("z [m]", fontsize=7, labelpad=-6)
    ax.tick_params(labelsize=6, pad=-2)
    title = ax.set_title("", fontsize=9)
    frames = []
    for k in ks:
        trace.set_data_3d(*scene.trace[: k + 1].T)
        ch = scene.chain[k]
        arm.set_data_3d(*ch.T)
        joints._offsets3d = tuple(ch[1:-1].T)  # mplot3d's own store of a 3D scatter's points
        p, b = scene.tcp[k], scene.spool_axis[k]
        spool.set_data_3d(*np.c_[p - 0.02 * b, p + 0.02 * b])
        if rope is not None:
            rope.set_data_3d(*np.c_[scene.anchor, p])
        title.set_text(f"{scene.title}  t = {scene.t[k]:5.1f} s")
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        frames.append(Image.fromarray(rgba[..., :3]).quantize(colors=96))
    plt.close(fig)
    buf = io.BytesIO()
    frames[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=int(frame_s * 1000),
        loop=0,
        optimize=True,
    )
    data = buf.getvalue()
    if path is not None:
        Path(path).write_bytes(data)
    return data


# --------------------------------------------------------------------------- interactive view
def _quat_z_to(v: np.ndarray) -> tuple[float, float, float, float]:
    """wxyz quaternion of the shortest rotation taking +z to the unit vector v."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, v))
    if c < -1.0 + 1e-9:
        return (0.0, 1.0, 0.0, 0.0)
    axis = np.cross(z, v)
    w = math.sqrt(0.5 * (1.0 + c))
    xyz = axis / (2.0 * w)
    return (w, float(xyz[0]), float(xyz[1]), float(xyz[2]))


def serve(
    scene: ArmScene,
    port: int = 8080,
    open_browser: bool = True,
    host: str = "127.0.0.1",
    duration_s: float | None = None,
    ready=None,
) -> None:
    """Show the scene in the browser with viser until interrupted (Ctrl-C).

    Args:
        scene: the scene.
        port: TCP port of the web server.
        open_browser: open the default browser at the view.
        host: address to bind (default 127.0.0.1: not reachable from other machines).
        duration_s: stop after this long [s] (None: until interrupted).
        ready: called with the URL once the server listens, or None.
    """
    import viser

    server = viser.ViserServer(host=host, port=port, label=f"ropewind {scene.title}", verbose=False)
    url = f"http://{host}:{server.get_port()}"
    if ready is not None:  # the server listens from here; the scene streams to clients as built
        ready(url)
    sc = server.scene
    sc.set_up_direction("+z")
    try:  # a view of the workspace like the report's animation
        server.initial_camera.position = (1.7, -1.3, 0.8)
        server.initial_camera.look_at = (0.45, 0.0, -0.1)
    except AttributeError:  # older viser: default camera
        pass
    sc.add_grid(
        "/table", width=2.0, height=2.0, position=(0.4, 0.0, scene.table_z_m), cell_size=0.1
    )
    for r in scene.rods:
        axis = r.tip - r.base
        L = float(np.linalg.norm(axis))
        sc.add_cylinder(
            f"/rods/{r.name}",
            radius=r.radius_m,
            height=L,
            color=(90, 90, 90),
            wxyz=_quat_z_to(axis / L),
            position=tuple(0.5 * (r.base + r.tip)),
        )
        sc.add_label(f"/rod_labels/{r.name}", r.name, position=tuple(r.tip + [0, 0, 0.03]))
    P = scene.path
    seg = np.stack([P[:-1], P[1:]], axis=1)
    sc.add_line_segments(
        "/path", seg, colors=(120, 120, 120), thickness=2.0, thickness_units="screen"
    )
    n_seg = scene.chain.shape[1] - 1
    links = [
        sc.add_cylinder(f"/arm/link{i}", radius=LINK_RADIUS_M, height=1.0, color=(240, 138, 36))
        for i in range(n_seg)
    ]
    joints = [
        sc.add_icosphere(f"/arm/joint{i}", radius=LINK_RADIUS_M, color=(240, 138, 36))
        for i in range(n_seg + 1)
    ]
    spool = sc.add_cylinder("/arm/spool", radius=SPOOL_RADIUS_M, height=0.04, color=(40, 160, 60))
    rope = None
    gui_t = server.gui.add_slider(
        "time t [s]",
        min=float(scene.t[0]),
        max=float(scene.t[-1]),
        step=float(np.min(np.diff(scene.t))) if scene.t.size > 1 else 1.0,
        initial_value=float(scene.t[0]),
    )
    gui_play = server.gui.add_checkbox("play", True)
    gui_speed = server.gui.add_slider(
        "speed [x real time]", min=0.25, max=8.0, step=0.25, initial_value=2.0
    )
    lock = threading.Lock()

    def show(k: int) -> None:
        nonlocal rope
        ch = scene.chain[k]
        for i, h in enumerate(links):
            a, b = ch[i], ch[i + 1]
            d = b - a
            L = float(np.linalg.norm(d))
            h.visible = L > _MIN_SEGMENT_M
            if h.visible:
                h.position = tuple(0.5 * (a + b))
                h.wxyz = _quat_z_to(d / L)
                h.scale = (1.0, 1.0, L)
        for i, h in enumerate(joints):
            h.position = tuple(ch[i])
        p, b = scene.tcp[k], scene.spool_axis[k]
        spool.position = tuple(p)
        spool.wxyz = _quat_z_to(b / np.linalg.norm(b))
        if scene.anchor is not None:
            rope = sc.add_line_segments(
                "/rope",
                np.array([[scene.anchor, p]]),
                colors=(220, 40, 40),
                thickness=3.0,
                thickness_units="screen",
            )
        tr = scene.trace[: k + 1]
        if tr.shape[0] > 1:
            sc.add_line_segments(
                "/trace",
                np.stack([tr[:-1], tr[1:]], axis=1),
                colors=(31, 119, 180),
                thickness=2.5,
                thickness_units="screen",
            )

    def index_of(t: float) -> int:
        return int(min(np.searchsorted(scene.t, t), scene.t.size - 1))

    @gui_t.on_update
    def _(_event) -> None:
        with lock:
            show(index_of(gui_t.value))

    show(0)
    if open_browser:
        import webbrowser

        webbrowser.open(url)
    t0 = time.monotonic()
    try:
        while duration_s is None or time.monotonic() - t0 < duration_s:
            time.sleep(0.1)
            if gui_play.value:
                t_new = gui_t.value + 0.1 * gui_speed.value
                gui_t.value = float(scene.t[0]) if t_new > scene.t[-1] else t_new
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
