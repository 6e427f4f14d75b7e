"""Build an operator model from a command-line spec: ``oracle``, ``noisy[:OPTS]``, ``replay:FILE``.

Why one parser: ``foldtree run --operator`` and the VR bridge's simulated headset take the same
spec, so a session driven over TCP behaves exactly like one driven in-process.

``noisy`` options are comma-separated ``key=value`` pairs, e.g.
``noisy:mistake=0.2,delay=0.1-0.5,disconnect=0.05,disconnect_s=1-2``:

- ``mistake``: probability of flipping a verdict (default 0.1)
- ``delay``: response delay [s], ``A`` or ``A-B`` (default 0)
- ``disconnect``: disconnects started per second (default 0)
- ``disconnect_s``: duration of a disconnect [s], ``A`` or ``A-B`` (default 1-3)
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from plans.operators.base import OperatorModel
from skeleton.errors import InputError

if TYPE_CHECKING:
    from plans.operators.noisy import NoiseProfile
    from plans.plan import FoldingPlan

SPEC_HELP = "oracle | noisy[:mistake=P,delay=A-B,disconnect=RATE,disconnect_s=A-B] | replay:FILE"


def _range(spec: str, key: str, value: str) -> tuple[float, float]:
    try:
        parts = [float(v) for v in value.split("-", 1)] if value else []
    except ValueError:
        parts = []
    if len(parts) not in (1, 2):
        raise InputError(
            f"operator spec {spec!r}: {key}={value!r} is not a number or a range A-B [s]"
        )
    return (parts[0], parts[-1])


def parse_noise_profile(spec: str, options: str) -> NoiseProfile:
    """Parse the options of a ``noisy:`` spec into a :class:`NoiseProfile`."""
    from plans.operators.noisy import NoiseProfile

    kwargs: dict[str, object] = {}
    for item in filter(None, (s.strip() for s in options.split(","))):
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep:
            raise InputError(f"operator spec {spec!r}: option {item!r} must be key=value")
        if key == "mistake":
            try:
                kwargs["mistake_rate"] = float(value)
            except ValueError:
                raise InputError(
                    f"operator spec {spec!r}: mistake={value!r} is not a number"
                ) from None
        elif key == "delay":
            kwargs["delay_s"] = _range(spec, key, value)
        elif key == "disconnect":
            try:
                kwargs["disconnect_rate_per_s"] = float(value)
            except ValueError:
                raise InputError(
                    f"operator spec {spec!r}: disconnect={value!r} is not a rate [1/s]"
                ) from None
        elif key == "disconnect_s":
            kwargs["disconnect_s"] = _range(spec, key, value)
        else:
            raise InputError(
                f"operator spec {spec!r}: unknown option {key!r}; valid: mistake, delay, "
                "disconnect, disconnect_s"
            )
    return NoiseProfile(**kwargs)  # type: ignore[arg-type]


def _resolve_plan(spec: str, plan: FoldingPlan | str | Path | None) -> FoldingPlan:
    if plan is None:
        raise InputError(
            f"operator {spec!r} judges proposals against the exemplary plan: pass plan= "
            "(a FoldingPlan or the path of a plan JSON file)"
        )
    if isinstance(plan, str | Path):
        from plans.plan import load_plan

        return load_plan(Path(plan))
    return plan


def make_operator(
    spec: str,
    *,
    rng_seed: int = 0,
    plan: FoldingPlan | str | Path | None = None,
    node_tolerance: float | None = None,
    node_tolerance_px: float | None = None,
) -> OperatorModel:
    """An operator model for ``spec`` (see the module docstring).

    Parameters
    ----------
    spec
        ``oracle``, ``noisy[:OPTIONS]`` or ``replay:FILE``.
    rng_seed
        Seed of the noisy operator's random generator.
    plan
        The exemplary plan (needed by ``oracle`` and ``noisy``, ignored by ``replay``).
    node_tolerance
        The oracle's (and the noisy operator's) judging tolerance, a fraction of the
        garment's size (None: :class:`~plans.operators.oracle.OracleOperator`'s default).
    node_tolerance_px
        That tolerance in pixels instead (``node_tolerance_px`` of the oracle).

    Raises
    ------
    InputError
        For an unknown spec, a bad option, a missing plan or an unreadable/malformed replay file.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise InputError(f"operator spec {spec!r} is empty; valid: {SPEC_HELP}")
    name, _, rest = spec.strip().partition(":")
    name = name.strip().lower()
    tolerance: dict[str, float] = {}
    if node_tolerance is not None:
        tolerance["node_tolerance"] = node_tolerance
    if node_tolerance_px is not None:
        tolerance["node_tolerance_px"] = node_tolerance_px
    if name == "oracle":
        if rest:
            raise InputError(f"operator spec {spec!r}: 'oracle' takes no options")
        from plans.operators.oracle import OracleOperator

        return OracleOperator(_resolve_plan(spec, plan), **tolerance)
    if name == "noisy":
        from plans.operators.noisy import NoisyOperator
        from plans.operators.oracle import OracleOperator

        profile = parse_noise_profile(spec, rest)
        return NoisyOperator(
            OracleOperator(_resolve_plan(spec, plan), **tolerance),
            profile=profile,
            rng=np.random.default_rng(rng_seed),
        )
    if name == "replay":
        if not rest.strip():
            raise InputError(f"operator spec {spec!r}: give the decision file, replay:FILE")
        from plans.operators.replay import ReplayOperator

        return ReplayOperator.from_file(Path(rest.strip()).expanduser())
    raise InputError(f"unknown operator {spec!r}; valid: {SPEC_HELP}")
