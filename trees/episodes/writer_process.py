"""The episode writer in a process of its own, beside the run.

Why: encoding a run's messages (CDR, JPEG, the MCAP records, zstd) is Python work, about
0.4 s of CPU per simulated garment, and in the run's process it competes for the interpreter
lock with the simulation's thread: each handover to a busy writer thread can stall the
physics for a switch interval (5 ms; with one busy Python thread beside it, 300 physics steps
took twice as long). In its own process the writer runs on the machine's other core and the
run only pickles the queued events and sends them.

A fresh interpreter (:func:`baxter.child_process.spawn_module`), as for the stream renderer.
The protocol over the socket, in order:

* run -> writer: ``("init", WriterSetup, forward)``, then ``("events", [event, ...])``
  batches, then ``("close",)``;
* writer -> run: ``("sink", [(topic, log_ns, payload), ...])`` when ``forward`` (the live
  ROS 2 view publishes in the run's process), ``("written", EpisodeWritten)`` for each
  finished episode, ``("faults", [(kind, traceback), ...], errors)`` when an event could not
  be recorded, and ``("closed", errors)`` last.

The writer runs at a lower priority than the run and ignores SIGINT and SIGTERM
(:func:`~baxter.child_process.become_helper`): the run turns a Ctrl-C into a STOP that still
needs the writer to end the open episode. When the run's end of the socket closes (the run
died, ``kill -9``), it stops at once and the episode in progress stays ``.mcap.partial``.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

from baxter.child_process import become_helper, reap_in_background, spawn_module
from trees.episodes.episode_writer import (
    EpisodeWriter,
    EpisodeWritten,
    Event,
    Sink,
    WriterSetup,
    log_fault,
)
from trees.episodes.topics import Topic

_log = logging.getLogger(__name__)

#: How long closing waits for the writer to finish what it was sent [s], by default.
CLOSE_TIMEOUT_S = 60.0


class WriterProcessError(RuntimeError):
    """The writer's process could not be started."""


class WriterProcess:
    """The writer process of one run (see the module docstring).

    ``sink`` receives every message (on this object's receiving thread), ``on_written``
    every finished episode; ``on_gone(reason)`` is called once if the process ends before
    it is closed.
    """

    def __init__(
        self,
        setup: WriterSetup,
        *,
        sink: Sink | None,
        on_written: Callable[[EpisodeWritten], None],
        on_gone: Callable[[str], None],
    ) -> None:
        try:
            self._proc, self._conn = spawn_module("trees.episodes.writer_process")
        except OSError as exc:
            raise WriterProcessError(f"could not start the episode writer: {exc}") from exc
        self._sink = sink
        self._on_written = on_written
        self._on_gone = on_gone
        self._closing = False
        self._writer_errors = 0  # events the writer could not record
        self._sink_errors = 0  # messages the sink could not take
        self._conn.send(("init", setup, sink is not None))
        self._receiver = threading.Thread(
            target=self._receive_all, name="episode writer in", daemon=True
        )
        self._receiver.start()

    @property
    def errors(self) -> int:
        """Events not recorded and messages the sink refused, so far."""
        return self._writer_errors + self._sink_errors

    @property
    def pid(self) -> int:
        return self._proc.pid

    def send(self, events: list[Event]) -> bool:
        """Hand ``events`` to the writer; blocks while it is behind (the socket is full).
        False: the process is gone."""
        try:
            self._conn.send(("events", events))
        except (OSError, ValueError):
            return False
        return True

    def close(self, timeout_s: float = CLOSE_TIMEOUT_S) -> bool:
        """Let the writer finish what it was sent; False if it did not within ``timeout_s``
        (then it is killed: its open file stays ``.partial``)."""
        self._closing = True
        with contextlib.suppress(OSError, ValueError):
            self._conn.send(("close",))
        self._receiver.join(timeout_s)
        finished = not self._receiver.is_alive()  # its last reply came: every file is closed
        if not finished:
            self._proc.kill()
            self._receiver.join(5.0)
        self._conn.close()
        reap_in_background(self._proc)
        return finished

    def _receive_all(self) -> None:
        while True:
            try:
                reply = self._conn.recv()
            except (EOFError, OSError):
                if not self._closing:
                    code = self._proc.wait()
                    self._on_gone(f"the episode writer's process ended (exit code {code})")
                return
            if not self._handle(reply):
                return

    def _handle(self, reply: tuple[Any, ...]) -> bool:
        """One reply of the writer; False when it was the last."""
        kind = reply[0]
        if kind == "sink" and self._sink is not None:
            for topic, log_ns, payload in reply[1]:
                self._call_sink(topic, log_ns, payload)
        elif kind == "written":
            self._on_written(reply[1])
        elif kind == "faults":
            for what, trace in reply[1]:
                log_fault(what, trace)
            self._writer_errors = reply[2]
        elif kind == "closed":
            self._writer_errors = reply[1]
            return False
        return True

    def _call_sink(self, topic: Topic, log_ns: int, payload: bytes) -> None:
        try:
            self._sink(topic, log_ns, payload)  # type: ignore[misc]
        except Exception:  # the live view's fault must not stop the files being written
            self._sink_errors += 1
            if self._sink_errors <= 3:
                _log.exception("episode recorder: the live view could not take %s", topic.name)


def _serve(conn: Connection) -> None:
    """The writer process: events in, files written, replies out (see the module docstring)."""
    try:
        _, setup, forward = conn.recv()
    except (EOFError, OSError):
        return
    outgoing: list[tuple[Topic, int, bytes]] = []
    sink: Sink | None = (lambda t, ns, b: outgoing.append((t, ns, b))) if forward else None
    faults: list[tuple[str, str]] = []  # to be sent with the batch's replies
    writer = EpisodeWriter(
        setup,
        sink=sink,
        on_written=lambda w: conn.send(("written", w)),
        on_fault=lambda kind, trace: faults.append((kind, trace)),
    )
    errors_sent = 0
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return  # the run is gone: the episode in progress stays .partial
        if message[0] == "close":
            conn.send(("closed", writer.errors))
            return
        writer.write(message[1])
        if outgoing:
            conn.send(("sink", outgoing))
            outgoing = []
        if writer.errors != errors_sent:
            conn.send(("faults", faults, writer.errors))
            faults, errors_sent = [], writer.errors


def main(argv: list[str]) -> None:
    become_helper()
    logging.basicConfig(level=logging.WARNING, format="episode writer: %(message)s")
    conn = Connection(int(argv[1]))
    try:
        _serve(conn)
    finally:
        conn.close()


if __name__ == "__main__":
    main(sys.argv)
