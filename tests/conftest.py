"""Shared fixtures: a real `sitl` process per test, on free ports, and a pymavlink ground station."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from helpers.sitl import SitlProcess, Vehicle, sitl_binary  # noqa: E402


@pytest.fixture(scope="session")
def sitl_bin() -> Path:
    return sitl_binary()


@pytest.fixture
def sitl(sitl_bin, tmp_path):
    """A running `sitl` on map A at 5× speed (tcpin on a free port); stopped after the test."""
    proc = SitlProcess.start(sitl_bin, tmp_path)
    yield proc
    proc.stop()


@pytest.fixture
def vehicle(sitl):
    """A pymavlink ground station connected to `sitl`, heartbeat already received."""
    v = Vehicle(f"tcp:127.0.0.1:{sitl.tcp_port}")
    yield v
    v.close()
