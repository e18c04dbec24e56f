"""Speed of the planner (plain script): planning a 3-rod layout from its rods.

Run: ``python benchmarks/bench_plan.py [--runs N] [--frames fs,pt]``. Plans the three-rod layout
of thesis Fig. 4.1 (rods A, B, C of the default scenario, ``plan = "rods"``) N times (default 3)
and prints the median wall time, with the planner's stages (the candidates' geometry and wrap
fitting, and each candidate's proof: planned traversal, joint reference, pre-flight) and, as
the machine's reference measured in the same run, one ``pin.computeAllTerms`` of the LWR
(this machine's speed drifts by 2x between days: compare ratios). Goal (issue 15): <= 2 s.
"""

from __future__ import annotations

import argparse
import statistics
import time

from machine_reference import compute_all_terms_us

import ropewind.sim.planner as planner
from ropewind.sim.scenario import Scenario, default_scenario


def three_rods_planned() -> Scenario:
    d = default_scenario(check_files=False).to_dict()
    d["path"] = {"plan": "rods"}
    return Scenario.from_dict(d)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--frames", default="fs")
    args = ap.parse_args()
    frames = tuple(args.frames.split(","))
    sc = three_rods_planned()
    stages: dict[str, float] = {}
    orig = planner._prove

    def timed_prove(*a, **k):
        t0 = time.perf_counter()
        out = orig(*a, **k)
        stages["proofs"] = stages.get("proofs", 0.0) + time.perf_counter() - t0
        return out

    planner._prove = timed_prove
    times, proofs = [], []
    for _ in range(args.runs):
        stages.clear()
        t0 = time.perf_counter()
        plan = planner.plan_rods(sc, frames=frames)
        times.append(time.perf_counter() - t0)
        proofs.append((plan.candidates, stages.get("proofs", 0.0)))
    ref = compute_all_terms_us()
    med = statistics.median(times)
    print(f"plan 3 rods ({'/'.join(frames).upper()}): median {med:.2f} s over {args.runs} runs "
          f"(min {min(times):.2f}, max {max(times):.2f}); goal <= 2 s")  # fmt: skip
    k = sorted(range(len(times)), key=times.__getitem__)[len(times) // 2]  # the median run
    n, t_proofs = proofs[k]
    print(f"  candidates proved: {n}; proofs {t_proofs:.2f} s ({t_proofs / n:.2f} s each), "
          f"geometry and wrap fitting {times[k] - t_proofs:.2f} s")  # fmt: skip
    for r in plan.rods:
        print(f"  {r.name}: {r.direction} loop R {r.loop_radius_m:.3f} m, {r.loop_turns:.2f} "
              f"turns, predicted wrap {r.predicted_wrap_deg:.0f} deg")  # fmt: skip
    print(f"reference: one pin.computeAllTerms (LWR) {ref:.2f} us; plan / reference = "
          f"{med / (ref * 1e-6):.3g}")  # fmt: skip


if __name__ == "__main__":
    main()
