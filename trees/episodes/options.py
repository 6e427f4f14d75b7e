"""What a run records, and how (``foldtree run --no-record``, ``--camera-rate``, ``--ros``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from skeleton.errors import InputError


@dataclass(frozen=True)
class RecordingOptions:
    """``record``: write ``DIR/episodes/``; ``ros``: publish the same messages live on ROS 2.

    camera_rate_hz : camera frames per second of the clock during motions [Hz] (the captures
        the workflow asks for are recorded in addition, at full size).
    stream_scale : the size of those frames relative to the camera's: a simulation renders
        each one, and a quarter (160 x 120 of 640 x 480) costs a sixteenth of a full render.
    tf_rate_hz : rate of ``/tf`` (the robot's link frames) [Hz]; ``/joint_states`` goes at the
        control rate.
    jpeg_quality : of the recorded images (0-100).
    """

    record: bool = True
    ros: bool = False
    camera_rate_hz: float = 10.0
    stream_scale: float = 0.25
    tf_rate_hz: float = 30.0
    jpeg_quality: int = 85

    def __post_init__(self) -> None:
        for name in ("camera_rate_hz", "tf_rate_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a rate > 0 Hz, got {value!r}")
        if not 0 < self.stream_scale <= 1:
            raise InputError(f"stream_scale must be in (0, 1], got {self.stream_scale!r}")
        if not 1 <= self.jpeg_quality <= 100:
            raise InputError(f"jpeg_quality must be in 1..100, got {self.jpeg_quality!r}")

    @property
    def active(self) -> bool:
        return self.record or self.ros


def add_recording_arguments(parser: Any) -> None:
    """``--no-record``, ``--ros``, ``--camera-rate`` on a ``foldtree`` subcommand."""
    parser.add_argument(
        "--no-record",
        action="store_true",
        help="do not record the episodes (DIR/episodes/*.mcap, one per garment repetition)",
    )
    parser.add_argument(
        "--ros",
        action="store_true",
        help="publish the recorded messages live on ROS 2 (/joint_states, /tf, camera, markers, "
        "tree status, /robot_description latched)",
    )
    parser.add_argument(
        "--camera-rate",
        type=float,
        default=RecordingOptions.camera_rate_hz,
        metavar="HZ",
        help="camera frames per second recorded during motions (default 10)",
    )


def recording_options(args: Any) -> RecordingOptions:
    """The :class:`RecordingOptions` of parsed :func:`add_recording_arguments` flags."""
    return RecordingOptions(
        record=not args.no_record, ros=args.ros, camera_rate_hz=float(args.camera_rate)
    )
