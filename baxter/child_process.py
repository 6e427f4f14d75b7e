"""A helper process: a fresh interpreter running one of our modules, talked to over a socket.

Why a fresh interpreter (``python -m MODULE FD``) rather than :mod:`multiprocessing`: its
spawn re-runs the parent's main script (an unguarded script would run twice), and fork would
copy a process holding a physics client and threads. The stream renderer
(:mod:`baxter.stream_mirror`) and the episode writer (``trees.episodes.writer_process``) run
this way; each module's ``__main__`` takes the socket's file descriptor as its argument.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import signal
import socket
import subprocess
import sys
import threading
from multiprocessing.connection import Connection

#: How much lower than the run's a helper's priority is (``nice`` steps).
HELPER_NICENESS = 5
#: Send buffer of each end of a helper's socket [bytes]: a message that fits (the renderer's
#: reply of a few frames, ~230 kB; a shipped batch of events) is read in one system call,
#: rather than in a ping-pong of wake-ups between the two processes while its sender
#: refills the default ~200 kB. Linux doubles the request and caps it at net.core.wmem_max.
SOCKET_BUFFER_BYTES = 1 << 20


def spawn_module(module: str) -> tuple[subprocess.Popen[bytes], Connection]:
    """Start ``python -m module FD``; returns the process and our end of its socket (pickled
    messages, :class:`multiprocessing.connection.Connection`). Raises :class:`OSError` when
    the process cannot be started.

    The helper's standard output goes nowhere: it talks over its socket and logs to standard
    error, and anything it printed would land in the middle of the run's own output, which
    may be machine-read (``--json``)."""
    ours, theirs = socket.socketpair()
    for end in (ours, theirs):
        with contextlib.suppress(OSError):  # a request the kernel caps (net.core.wmem_max)
            end.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SOCKET_BUFFER_BYTES)
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", module, str(theirs.fileno())],
            pass_fds=[theirs.fileno()],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
        )
    except OSError:
        ours.close()
        raise
    finally:
        theirs.close()
    return proc, Connection(ours.detach())


def become_helper() -> None:
    """Called first in a helper process: ignore SIGINT and SIGTERM, and run at a lower
    priority than the run (:data:`HELPER_NICENESS`), as batch work (``SCHED_BATCH``).

    The signals: a terminal's Ctrl-C reaches the whole process group, and the run turns it
    (and SIGTERM) into a STOP that still needs its helpers; a helper's life is bound to its
    socket instead (it ends when the run's end closes). The priority: a helper woken by the
    run's message (a frame to render, events to write) would otherwise preempt the run's
    simulation thread on the core it was woken from; at a lower priority it waits for (or
    moves to) a free core, and on an idle machine it has the other core to itself anyway.
    ``SCHED_BATCH`` is Linux's word for that: a task that never preempts another on waking
    (it keeps its fair share of the CPU, so a loaded machine slows it but never starves it).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(HELPER_NICENESS)
    batch = getattr(os, "SCHED_BATCH", None)  # Linux only
    if batch is not None:
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, batch, os.sched_param(0))


def reap_in_background(proc: subprocess.Popen[bytes], *, grace_s: float = 10.0) -> None:
    """Wait for ``proc`` to exit on a daemon thread (killing it after ``grace_s``), so that a
    caller whose helper has done its work (told to close, its last reply received) does not
    wait for an interpreter's teardown (~0.1 s) on the run's path."""

    def reap() -> None:
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()

    threading.Thread(target=reap, name=f"reap {proc.pid}", daemon=True).start()


def import_quietly(module: str) -> None:
    """Import ``module`` with standard error silenced at the file descriptor: PyBullet's C
    module prints its build banner there on import, and from a helper the run's terminal
    would show it a second time, mid-run. An import error is still raised (and shown)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        importlib.import_module(module)
    finally:
        os.dup2(saved, 2)
        os.close(saved)
