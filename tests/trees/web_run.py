"""``foldtree run`` as a child process with its web pages, for the browser tests: its printed
page addresses, its exit code, and the run folder."""

from __future__ import annotations

import contextlib
import os
import queue
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

PLANS = Path(__file__).resolve().parents[2] / "plans"
PLAN2 = str(PLANS / "short_sleeve_top_2step.json")


class WebRun:
    """``foldtree run --class short_sleeve_top --plan PLAN2 --backend dry-run --out OUT *extra``
    in a child process; :meth:`url` waits for the page address it prints."""

    def __init__(self, out_dir: Path, *extra: str) -> None:
        self.out_dir = out_dir
        argv = [
            sys.executable,
            "-m",
            "trees.cli",
            "run",
            "--class",
            "short_sleeve_top",
            "--plan",
            PLAN2,
            "--backend",
            "dry-run",
            "--out",
            str(out_dir),
            *extra,
        ]
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
        )
        self.lines: list[str] = []
        self._queue: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))
            self._queue.put(line)

    def url(self, page: str, timeout_s: float = 60.0) -> str:
        """The address of ``page`` ("viewer" or "console") the run printed."""
        pattern = re.compile(rf"(http://\S+/{page}\S*)")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.lines:
                m = pattern.search(line)
                if m:
                    return m.group(1)
            if self.proc.poll() is not None:
                break
            with contextlib.suppress(queue.Empty):
                self._queue.get(timeout=0.2)
        raise AssertionError(f"the run printed no {page} address:\n" + "\n".join(self.lines))

    def wait(self, timeout_s: float = 60.0) -> int:
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise AssertionError("the run did not end:\n" + "\n".join(self.lines)) from None

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
