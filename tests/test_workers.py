"""The environment of spawned workers: one thread per pool inside the block, as before after."""

from __future__ import annotations

import os

from ropewind.workers import THREAD_VARS, one_thread_per_worker


def test_one_thread_inside_the_block_and_the_environment_restored(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    monkeypatch.delenv("MKL_NUM_THREADS", raising=False)
    with one_thread_per_worker():
        assert all(os.environ[k] == "1" for k in THREAD_VARS)
    assert os.environ["OMP_NUM_THREADS"] == "4"
    assert "MKL_NUM_THREADS" not in os.environ
