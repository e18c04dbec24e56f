"""``ropewind execute``: connect to a robot and run a winding at the wall clock.

``--robot udp://HOST:PORT`` connects a :class:`~ropewind.rt.udp.UdpRobot` (``ropewind
sim-server``, or a bridge to a real arm that speaks ``docs/protocol.md``); ``--robot sim`` runs
the in-process simulator at the wall clock (the same loop runner, no link).
"""

from __future__ import annotations

import os

from ropewind.rt.protocol import parse_robot_url, scenario_fingerprint
from ropewind.rt.runner import run_realtime
from ropewind.rt.udp import UdpRobot
from ropewind.sim.cell import SimulatedRobot
from ropewind.sim.planner import resolve_plan
from ropewind.sim.setup import build_setup

__all__ = ["connect", "execute"]


def connect(address: str, setup, connect_timeout_s: float = 2.0):
    """The robot interface for ``address`` (``udp://HOST:PORT`` or ``sim``).

    A simulated robot across the link is asked to start at rest at the setup's initial
    configuration (a real robot ignores the request and starts where it is).
    """
    a = parse_robot_url(address)
    if a.scheme == "sim":
        return SimulatedRobot(setup)
    sc = setup.scenario
    return UdpRobot(
        a.host, a.port, sc.sim.dt_s, scenario_fingerprint(sc), q_init=setup.q_init,
        connect_timeout_s=connect_timeout_s,
    )  # fmt: skip


def execute(
    scenario,
    robot: str,
    frame: str | None = None,
    log_path: str | os.PathLike | None = None,
    progress: bool = False,
    t_end_s: float | None = None,
):
    """Run one winding of ``scenario`` against ``robot`` (an address, see :func:`connect`).

    Returns the :class:`~ropewind.sim.closed_loop.SimulationResult` of
    :func:`~ropewind.rt.runner.run_realtime`: its summary has the timing statistics and, as
    every run's summary, the verdict (``verdict``, ``wound_all``, ``checks``: the rope is a
    check, :func:`ropewind.sim.verdict.summary_verdict`); ``ropewind execute`` exits with it.
    """
    if frame is not None:
        scenario = scenario.with_frame(frame)
    setup = build_setup(resolve_plan(scenario))  # plan = "rods": planned for this frame
    return run_realtime(
        setup, connect(robot, setup), log_path=log_path, t_end_s=t_end_s, progress=progress
    )
