"""The decision record journals: each decision is on disk (flushed) as soon as it is recorded,
the first line names the run's settings, and a resumed record keeps exactly the decisions it
is told to, moving the rest (once) to the discarded file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plans.dialogue import Decision, DecisionKind
from plans.operators.replay import read_decisions
from skeleton.errors import InputError
from trees.decision_recorder import DecisionRecorder, read_run_settings

SETTINGS = {"seed": 3, "backend": "dry-run"}


def _d(seq: int, kind: DecisionKind = DecisionKind.PROPOSE_ACTION) -> Decision:
    return Decision(kind=kind, seq=seq)


def test_every_decision_is_on_disk_when_recorded_not_only_at_close(tmp_path: Path) -> None:
    path = tmp_path / "decisions.jsonl"
    recorder = DecisionRecorder(path, settings=SETTINGS)
    try:
        assert read_run_settings(path) == SETTINGS
        recorder.record(_d(0))
        recorder.record(_d(1, DecisionKind.SEND_ACTION_TO_ROBOT))
        # read by another handle while the recorder is open: what a kill -9 would leave
        lines = path.read_text().splitlines()
        assert [json.loads(line) for line in lines[1:]] == [
            _d(0).to_json_dict(),
            _d(1, DecisionKind.SEND_ACTION_TO_ROBOT).to_json_dict(),
        ]
        assert recorder.count == 2
    finally:
        recorder.close()
    assert [d.kind for d in read_decisions(path)] == [
        DecisionKind.PROPOSE_ACTION,
        DecisionKind.SEND_ACTION_TO_ROBOT,
    ]  # the settings line is no decision


def test_a_resumed_record_keeps_what_it_is_told_and_discards_the_rest_once(
    tmp_path: Path,
) -> None:
    path = tmp_path / "decisions.jsonl"
    with DecisionRecorder(path, settings=SETTINGS) as first:
        for seq in range(5):
            first.record(_d(seq))
    with open(path, "a") as f:
        f.write('{"kind": "propose_act')  # a line cut off by a crash
    with DecisionRecorder(path, settings=SETTINGS, keep=3) as resumed:
        assert resumed.count == 3
        resumed.record(_d(0, DecisionKind.STOP))
    lines = path.read_text().splitlines()
    assert read_run_settings(path) == SETTINGS
    assert [json.loads(x)["seq"] for x in lines[1:]] == [0, 1, 2, 0]
    discarded = (tmp_path / "decisions.discarded.jsonl").read_text().splitlines()
    assert [x[:30] for x in discarded] == [
        json.dumps(_d(3).to_json_dict(), separators=(",", ":"))[:30],
        json.dumps(_d(4).to_json_dict(), separators=(",", ":"))[:30],
        '{"kind": "propose_act',
    ]


def test_a_resume_cannot_keep_more_decisions_than_were_recorded(tmp_path: Path) -> None:
    path = tmp_path / "decisions.jsonl"
    with DecisionRecorder(path, settings=SETTINGS) as first:
        first.record(_d(0))
    with pytest.raises(InputError, match="holds 1 decisions, but the garments"):
        DecisionRecorder(path, settings=SETTINGS, keep=2)
