"""MAVProxy (the PyPI package) driven through pexpect against a running `sitl`, its output kept."""

from __future__ import annotations

import sys
from pathlib import Path

import pexpect
import pytest

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


class MavProxy:
    """`mavproxy.py --master tcp:127.0.0.1:PORT` in `workdir`; `log` holds everything it printed.

    As a context manager it gives the pexpect child, closes MAVProxy on the way out, and turns an
    `expect` that timed out into a test failure showing MAVProxy's output."""

    def __init__(self, port: int, workdir: Path, timeout: float = 30):
        state = workdir / "mavproxy"
        state.mkdir(exist_ok=True)
        self.log: list[str] = []
        self.child = pexpect.spawn(
            sys.executable,
            [str(MAVPROXY), "--master", f"tcp:127.0.0.1:{port}", "--nowait", "--state-basedir", str(state)],
            cwd=str(workdir),
            encoding="utf-8",
            timeout=timeout,
        )
        log = self.log
        self.child.logfile_read = type("Log", (), {"write": lambda self, s: log.append(s), "flush": lambda self: None})()

    def output(self) -> str:
        return "".join(self.log)

    def close(self) -> None:
        self.child.terminate(force=True)

    def __enter__(self) -> pexpect.spawn:
        return self.child

    def __exit__(self, kind, error, traceback) -> bool:
        self.close()
        if kind is not None and issubclass(kind, pexpect.TIMEOUT):
            pytest.fail("MAVProxy never showed it; its output:\n" + self.output())
        return False
