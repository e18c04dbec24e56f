"""The planner's layout matrix (plain script): layouts planned from their rods, each run with
both frames in closed loop, and the MuJoCo rope check of some of them.

Run: ``python benchmarks/planner_matrix.py [--only NAME ...] [--mujoco NAME ...]``. For every
layout: plan and prove it for FS and PT (``ropewind.sim.planner.plan_rods``), simulate both
frames, and print one row per frame: planning time, verdict, max path distance d, the wrap per
rod against what it needs, and with ``--mujoco`` (default: the layouts named in MUJOCO) the
MuJoCo rope check's verdict per rod on the same trajectory. The figures of docs/planner.md
come from this script.
"""

from __future__ import annotations

import argparse
import math
import time

from ropewind.sim.closed_loop import simulate
from ropewind.sim.planner import PlanRefused, plan_rods
from ropewind.sim.rope_check import check_rope_signals
from ropewind.sim.scenario import Scenario

Z = -0.3105  # the table top (the LWR's mounting plane), base frame [m]


def rod(name, base, axis=(0.0, 0.0, 1.0), length=0.30, turns=1.0, **kw):
    return {"name": name, "base": list(base), "axis": list(axis), "length_m": length,
            "radius_m": 0.015, "turns": turns, **kw}  # fmt: skip


def tilted(deg: float, towards=(1.0, 0.0)) -> list[float]:
    s, c = math.sin(math.radians(deg)), math.cos(math.radians(deg))
    return [s * towards[0], s * towards[1], c]


LAYOUTS: dict[str, dict] = {
    "vertical-2-turns-cw": {"rods": [rod("A", (0.45, 0.30, Z), turns=2, direction="cw")],
                            "anchor": (0.43, 0.50, -0.16)},
    "horizontal-3-turns": {"rods": [rod("B", (0.80, 0.0, -0.10), (-1.0, 0.0, 0.0), 0.22, turns=3)],
                           "anchor": (0.60, 0.25, -0.10)},
    "tilted-30": {"rods": [rod("T", (0.50, 0.20, Z), tilted(30.0, (0.0, 1.0)))],
                  "anchor": (0.40, 0.45, -0.18)},
    "tilted-45": {"rods": [rod("T", (0.60, -0.10, Z), tilted(45.0, (-1.0, 0.0)), 0.35)],
                  "anchor": (0.55, 0.20, -0.15)},
    "figure-eight": {"rods": [rod("A", (0.45, 0.25, Z), direction="ccw"),
                              rod("B", (0.45, -0.25, Z), direction="cw")],
                     "anchor": (0.43, 0.44, -0.16)},
    "three-rods": {"rods": [rod("A", (0.45, 0.30, Z)), rod("B", (0.80, 0.0, -0.10),
                            (-1.0, 0.0, 0.0), 0.22), rod("C", (0.45, -0.30, Z))],
                   "anchor": (0.43, 0.44, -0.16)},
    "different-heights": {
        "rods": [
            rod("LOW", (0.45, 0.28, Z), wind_height_m=0.10),
            rod("HIGH", (0.45, -0.22, Z), length=0.35, wind_height_m=0.22),
        ],
        "anchor": (0.43, 0.46, -0.21),
    },
    "four-rods": {
        "rods": [
            rod("A", (0.45, 0.30, Z)),
            rod("B", (0.80, 0.0, -0.10), (-1.0, 0.0, 0.0), 0.22, direction="cw"),
            rod("C", (0.45, -0.30, Z), turns=2),
            rod("D", (0.15, -0.55, Z), tilted(30.0, (0.0, -1.0))),
        ],
        "anchor": (0.43, 0.44, -0.16),
    },
    "five-rods": {"rods": [rod(f"R{k}", (0.55 * math.cos(math.radians(a)),
                                         0.55 * math.sin(math.radians(a)), Z))
                           for k, a in enumerate((60, 30, 0, -30, -60))],
                  "anchor": (0.20, 0.55, -0.16)},
}  # fmt: skip
MUJOCO = ("figure-eight", "vertical-2-turns-cw")


def scenario(name: str) -> Scenario:
    lay = LAYOUTS[name]
    return Scenario.from_dict({"name": name, "path": {"plan": "rods"}, "rods": lay["rods"],
                               "rope": {"anchor": list(lay["anchor"])}})  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--mujoco", nargs="*", default=list(MUJOCO))
    args = ap.parse_args()
    print("| layout | frame | plan [s] | verdict | max d [mm] | wrap / needed per rod [deg] "
          "| MuJoCo |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for name in args.only or LAYOUTS:
        sc = scenario(name)
        t0 = time.perf_counter()
        try:
            plan = plan_rods(sc, frames=("fs", "pt"))
        except PlanRefused as e:
            print(f"| {name} | – | {time.perf_counter() - t0:.1f} | refused: {e.reason} | | | |")
            continue
        t_plan = time.perf_counter() - t0
        for fr in ("fs", "pt"):
            res = simulate(plan.scenario, frame=fr)
            s = res.summary
            wraps = ", ".join(f"{r.name} {r.wrap_deg:.0f}/{360 * r.turns_required:.0f}"
                              + ("" if r.wound else " NOT WOUND") for r in s.rods)  # fmt: skip
            mj = ""
            if name in args.mujoco:
                m = check_rope_signals(plan.scenario.with_frame(fr), res.signals, method="mujoco")
                mj = ("valid, " if m.valid else "INVALID, ") + ", ".join(
                    f"{r.name} {r.final_wrap_deg:.0f} {'wound' if r.wound else 'NOT wound'}"
                    for r in m.rods)  # fmt: skip
            print(f"| {name} | {fr.upper()} | {t_plan:.1f} | {s.verdict} | "
                  f"{s.max_path_distance_mm:.3f} | {wraps} | {mj} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
