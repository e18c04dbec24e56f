"""ropewind.sim: scenario files, plant, closed-loop simulation and logs.

The scenario API is re-exported here; import the simulator from ``ropewind.sim.closed_loop``.
"""

from ropewind.sim.scenario import Scenario, default_scenario, load_scenario

__all__ = ["Scenario", "load_scenario", "default_scenario"]
