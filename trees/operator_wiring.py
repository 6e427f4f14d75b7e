"""Connecting the operator of a run: a scripted operator model in this process, a person in
the VR headset (on the embedded bridge, or relayed over ROS 2 by ``foldtree bridge``), or a
person at the operator console in the browser (its channel is opened with the run's web pages,
:class:`trees.run_watch.RunWatch`, and handed in).

The tree only sees an :class:`~behaviours.operator_channel.OperatorChannel`; a scripted model
additionally needs the run's clock (its delays and disconnects are driven by ``tick``), which
:class:`OperatorLink` gives it on every tick of the loop.
"""

from __future__ import annotations

import contextlib
import logging
import sys
from collections.abc import Iterator
from dataclasses import dataclass

from behaviours.operator_channel import InProcessChannel, OperatorChannel
from behaviours.operator_waits import TimeoutPolicy
from plans.operators.base import OperatorModel
from skeleton.errors import FoldtreeError, InputError
from trees.algorithm1 import WaitTimeouts
from trees.decision_recorder import read_run_settings
from trees.run_options import GARMENT_SETTINGS, RunOptions, RunSettings

_log = logging.getLogger(__name__)

#: The interpreter's thread switch interval while a headset operates [s]. The bridge's socket
#: thread hands each decision to the tree; with Python's default 5 ms a busy tick thread
#: delays that hand-off by up to 5 ms (the bridge benchmark's p99); 1 ms keeps a button press
#: under 2 ms end to end.
HEADSET_SWITCH_INTERVAL_S = 0.001


@contextlib.contextmanager
def switch_interval(interval_s: float) -> Iterator[None]:
    """``sys.setswitchinterval(interval_s)`` for the duration of the block, then the old one."""
    previous = sys.getswitchinterval()
    sys.setswitchinterval(interval_s)
    try:
        yield
    finally:
        sys.setswitchinterval(previous)


def open_headset(host: str, port: int) -> OperatorChannel:
    """The VR headset bridge as the operator channel (imported only when asked for)."""
    try:
        from vr_bridge.embedded import open_headset_channel
    except ImportError as exc:
        raise FoldtreeError(f"the VR headset bridge is not available: {exc}") from None
    return open_headset_channel(host=host, port=port)


def open_headset_relay() -> OperatorChannel:
    """The operator reached over ROS 2 topics relayed by ``foldtree bridge`` (relay mode)."""
    try:
        from vr_bridge.ros_channel import RosOperatorChannel
    except ImportError as exc:
        raise FoldtreeError(f"the ROS 2 operator channel is not available: {exc}") from None
    return RosOperatorChannel()


#: How often a wait prompts a scripted operator before it gives up, ending the run as failed:
#: a scripted operator answers every prompt it is shown, so a wait it leaves unanswered this
#: often means it never will, and an unattended run must end rather than wait forever.
SCRIPTED_PROMPT_BUDGET = 3
#: The timeout of every wait with a scripted operator [s of connected time] unless
#: ``--wait-timeout`` says otherwise: the slowest noisy operator answers within seconds.
SCRIPTED_WAIT_TIMEOUT_S = 60.0


@dataclass
class OperatorLink:
    """The operator's side of a run: the ``channel`` the tree talks to and, for a scripted
    operator, the ``model`` behind it (in ``in_process``)."""

    channel: OperatorChannel
    model: OperatorModel | None = None
    in_process: InProcessChannel | None = None

    def tick(self, now_s: float) -> None:
        """Let a scripted operator act at ``now_s`` (release delayed answers, drop or restore
        its link); nothing for a headset."""
        if self.model is None:
            return
        self.model.tick(now_s)
        self.sync_connection()

    def wait_timeouts(self, asked: WaitTimeouts | None) -> WaitTimeouts | None:
        """The waits' timeouts: ``asked`` (``None``: the tree's defaults) for a person; for a
        scripted operator a :data:`SCRIPTED_WAIT_TIMEOUT_S` timeout (unless asked otherwise)
        and at most :data:`SCRIPTED_PROMPT_BUDGET` prompts per wait."""
        if self.model is None:
            return asked
        if asked is None:
            asked = WaitTimeouts.uniform(TimeoutPolicy(SCRIPTED_WAIT_TIMEOUT_S))
        return asked.with_prompt_budget(SCRIPTED_PROMPT_BUDGET)

    def sync_connection(self) -> None:
        """A scripted operator's link is up while the model wants it (noisy disconnects)."""
        if self.model is not None and self.in_process is not None:
            self.in_process.set_connected(self.model.wants_connection)


def check_replay(options: RunOptions, settings: RunSettings) -> None:
    """Refuse to replay decisions recorded on other garments (``--operator replay:FILE``).

    Why: a decision file's pixel coordinates (off-node picks, moved nodes) belong to the
    garments of the run that recorded them; replayed onto another seed, backend or plan they
    land on other cloth, silently. The file's first line names its run's settings
    (:mod:`trees.decision_recorder`); a file that records none is taken as it is.

    Raises
    ------
    InputError
        The recorded settings differ in :data:`~trees.run_options.GARMENT_SETTINGS`, and
        ``options.replay_anyway`` is not set.
    """
    spec = options.operator or ""
    if options.replay_anyway or options.headset or options.headset_relay:
        return
    if not spec.startswith("replay:"):
        return
    path = spec.removeprefix("replay:")
    recorded = read_run_settings(path)
    if recorded is None:
        return
    differ = settings.differences(recorded, GARMENT_SETTINGS)
    if differ:
        raise InputError(
            f"{path} was recorded by a run with other settings ({'; '.join(differ)}): its "
            "decisions belong to other garments; give that run's --class, --plan, --garments, "
            "--repeats, --seed and --backend, or --replay-anyway to replay them regardless"
        )


def scripted_operator(options: RunOptions, model: OperatorModel | None) -> OperatorLink:
    """``model``, or the one ``options.operator`` names, attached to an in-process channel."""
    if model is None:
        if not options.operator:
            raise InputError("give --operator (oracle, noisy or replay:FILE) or --headset")
        from plans.operators.factory import make_operator

        model = make_operator(options.operator, rng_seed=options.seed, plan=options.plan)
    channel = InProcessChannel(on_update=model.on_update)
    model.attach(channel.submit)
    return OperatorLink(channel=channel, model=model, in_process=channel)


@contextlib.contextmanager
def connect_operator(
    options: RunOptions, model: OperatorModel | None, *, console: OperatorChannel | None = None
) -> Iterator[OperatorLink]:
    """The run's operator for the duration of the block: the operator ``console``, the headset
    (its bridge closed at the end), the relayed headset, or ``model`` / the scripted operator
    of the options."""
    if console is not None:
        yield OperatorLink(channel=console)
    elif options.headset:
        with switch_interval(HEADSET_SWITCH_INTERVAL_S):
            channel = open_headset(options.host, options.port)
            _log.info("waiting for the headset on %s:%d", options.host, options.port)
            try:
                yield OperatorLink(channel=channel)
            finally:
                _close(channel)
    elif options.headset_relay:
        channel = open_headset_relay()
        _log.info("waiting for a headset relayed over ROS 2 by 'foldtree bridge'")
        try:
            yield OperatorLink(channel=channel)
        finally:
            _close(channel)
    else:
        yield scripted_operator(options, model)


def _close(channel: OperatorChannel) -> None:
    close = getattr(channel, "close", None)
    if callable(close):
        close()
