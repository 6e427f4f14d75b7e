"""Connecting a run's operator: the scripted models and the interpreter setting a headset run
changes for the length of the run only."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from behaviours.operator_channel import InProcessChannel
from plans.dialogue import DecisionKind, PromptUpdate, WaitingFor
from plans.plan import load_plan
from skeleton.errors import InputError
from skeleton.garment_classes import GarmentClass
from trees.garment_items import default_items
from trees.operator_wiring import connect_operator, switch_interval
from trees.run_options import RunOptions

PLANS = Path(__file__).resolve().parents[2] / "plans"


def _options(tmp_path: Path, operator: str | None) -> RunOptions:
    return RunOptions(
        garment_class=GarmentClass.SHORT_SLEEVE_TOP,
        plan=load_plan(PLANS / "short_sleeve_top_2step.json"),
        out_dir=tmp_path,
        items=default_items(1),
        operator=operator,
    )


def test_switch_interval_is_restored_after_the_block_also_on_an_error() -> None:
    before = sys.getswitchinterval()
    with pytest.raises(RuntimeError), switch_interval(0.001):
        assert sys.getswitchinterval() == pytest.approx(0.001)
        raise RuntimeError("the run failed")
    assert sys.getswitchinterval() == before  # the same float, put back


def test_a_scripted_operator_answers_through_an_in_process_channel(tmp_path: Path) -> None:
    with connect_operator(_options(tmp_path, "oracle"), None) as link:
        assert isinstance(link.channel, InProcessChannel) and link.model is not None
        link.channel.publish(
            PromptUpdate(garment_index=0, step=0, waiting_for=WaitingFor.PROPOSE_REQUEST)
        )
        link.tick(0.0)
        decision = link.channel.poll()
    assert decision is not None and decision.kind is DecisionKind.PROPOSE_ACTION


def test_no_operator_and_no_headset_is_bad_input(tmp_path: Path) -> None:
    with (
        pytest.raises(InputError, match="give --operator"),
        connect_operator(_options(tmp_path, None), None),
    ):
        pass
