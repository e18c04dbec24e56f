"""Nothing lost: a simulation killed while it runs leaves a readable log up to that moment."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from ropewind.sim.closed_loop import load_result
from ropewind.sim.log import read_log

SCRIPT = textwrap.dedent(
    """
    import sys
    from ropewind.sim.closed_loop import simulate
    from ropewind.sim.scenario import default_scenario
    simulate(default_scenario(), frame="pt", log_path=sys.argv[1])
    """
)
MIN_ROWS = 1000  # the run is killed after at least 1 s of simulated time was logged


def _start_and_wait(log):
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, str(log)])
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline:
        if log.exists() and log.stat().st_size > 2 * MIN_ROWS * 8 * 80:
            return proc
        if proc.poll() is not None:
            pytest.fail(f"the simulation ended before it could be killed (rc {proc.returncode})")
        time.sleep(0.2)
    proc.kill()
    pytest.fail("the simulation did not start writing its log in time")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_killed_run_keeps_its_log(tmp_path, sig):
    log = tmp_path / "run.rwlog"
    proc = _start_and_wait(log)
    os.kill(proc.pid, sig)
    proc.wait(timeout=60)
    back = read_log(log)
    n = back["t"].shape[0]
    assert n >= MIN_ROWS
    np.testing.assert_allclose(np.diff(back["t"]), 1e-3, rtol=1e-9)  # no gap, no torn row
    assert np.all(np.isfinite(back["q"]))
    assert back.meta["frame"] == "pt" and "scenario" in back.meta and "version" in back.meta
    res = load_result(log)
    assert res.summary["status"] == "aborted"
    if sig == signal.SIGINT:  # an orderly stop: the trailer says why
        assert back.complete
        assert res.summary["abort_reason"] == "interrupted"
    else:  # killed outright: no trailer, the valid prefix is still there
        assert not back.complete
        assert "truncated" in res.summary["abort_reason"]
