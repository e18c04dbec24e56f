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
    import pathlib, signal, sys, time
    from ropewind.sim.closed_loop import simulate
    from ropewind.sim.scenario import default_scenario
    held = pathlib.Path(sys.argv[2])
    # Ctrl-C as in a terminal, also when the tests run in a background job (which starts
    # its children with SIGINT ignored)
    signal.signal(signal.SIGINT, signal.default_int_handler)

    def hold(t_s, total_s):
        # the run waits here for the test's signal once 4 s are simulated, once (the bar's
        # close after Ctrl-C reports again): a run that finishes in under a second (the
        # compiled loop) cannot outrun the test
        if t_s >= 4.0 and not held.exists():
            held.touch()
            while True:
                time.sleep(0.05)

    simulate(default_scenario(), frame="pt", log_path=sys.argv[1], progress=hold)
    """
)
MIN_ROWS = 1000  # the run is killed after at least 1 s of simulated time was logged


def _start_and_wait(log):
    held = log.with_suffix(".held")
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, str(log), str(held)])
    deadline = time.monotonic() + 120.0  # only a bound for a broken run, not the condition
    while time.monotonic() < deadline:
        if held.exists() and log.exists() and log.stat().st_size > 2 * MIN_ROWS * 8 * 80:
            return proc
        if proc.poll() is not None:
            pytest.fail(f"the simulation ended before it could be killed (rc {proc.returncode})")
        time.sleep(0.2)
    proc.kill()
    pytest.fail("the simulation did not reach its hold with its log written in time")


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
