"""The main job end to end: ``foldtree run`` on generated garments (dry run and PyBullet),
its report files, the recorded decisions replayed, and bad input."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from plans.dialogue import Decision, DecisionKind, PromptUpdate, WaitingFor
from plans.operators.oracle import OracleOperator
from plans.plan import load_plan
from skeleton.garment_classes import GarmentClass
from trees.cli import main
from trees.garment_items import default_items
from trees.run import run_main_job
from trees.run_options import RunOptions

PLANS = Path(__file__).resolve().parents[2] / "plans"
PLAN2 = str(PLANS / "short_sleeve_top_2step.json")


def _run(tmp: Path, *extra: str, out: str = "out") -> tuple[int, Path]:
    out_dir = tmp / out
    argv = ["run", "--class", "short_sleeve_top", "--plan", PLAN2, "--out", str(out_dir)]
    return main([*argv, *extra]), out_dir


def test_dry_run_writes_report_results_images_and_a_replayable_decision_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out = _run(tmp_path, "--backend", "dry-run", "--garments", "2", "--repeats", "1")
    assert code == 0
    captured = capsys.readouterr()
    decisions = re.findall(r"^decision #(\d+) \(garment (\d+)\): (\w+)", captured.err, re.M)
    assert [int(seq) for seq, _, _ in decisions] == list(range(len(decisions)))  # one line each
    assert {g for _, g, _ in decisions} == {"0", "1"}
    assert "send_action_to_robot" in {kind for _, _, kind in decisions}
    assert "completed" in captured.out
    report = (out / "report.md").read_text()
    assert "| Class | Folding plan | Item |" in report
    rows = list(csv.DictReader((out / "report.csv").open()))
    assert len(rows) == 2 and all(r["repetitions"] == "1" for r in rows)
    garments = sorted((out / "garments").iterdir())
    assert len(garments) == 2
    for g in garments:
        result = json.loads((g / "result.json").read_text())
        assert result["plan_steps"] == 2
        assert (g / "before.png").stat().st_size > 0 and (g / "after.png").stat().st_size > 0
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "completed" and run["garments_finished"] == 2

    # the recorded session replays to the same counts
    code, again = _run(
        tmp_path,
        "--backend",
        "dry-run",
        "--garments",
        "2",
        "--operator",
        f"replay:{out / 'decisions.jsonl'}",
        out="again",
    )
    assert code == 0
    assert list(csv.DictReader((again / "report.csv").open())) == rows
    # the same decisions; the first line records each run's settings (the operator differs)
    recorded, replayed = ((d / "decisions.jsonl").read_text().splitlines() for d in (out, again))
    assert replayed[1:] == recorded[1:]
    first, second = (json.loads(r[0])["run_settings"] for r in (recorded, replayed))
    assert {k for k in first if first[k] != second[k]} == {"operator"}


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--class", "jumper"], "unknown garment class"),
        (["--class", "trousers"], "the plan is for 'short_sleeve_top'"),
        (["--operator", "wizard"], "unknown operator"),
        (["--garments", "0"], "--garments must be >= 1"),
        (["--headset", "--operator", "oracle"], "exclude each other"),
        (["--wait-timeout", "-1"], "--wait-timeout must be > 0"),
    ],
)
def test_bad_input_exits_2_with_a_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], fragment: str
) -> None:
    code, _ = _run(tmp_path, "--backend", "dry-run", *extra)
    assert code == 2
    assert fragment in capsys.readouterr().err


def test_a_missing_plan_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["run", "--class", "skirt", "--plan", str(tmp_path / "no.json"), "--out", str(tmp_path)]
    assert main([*argv, "--backend", "dry-run"]) == 2
    assert "no.json" in capsys.readouterr().err


@pytest.mark.sim
@pytest.mark.slow
def test_main_job_folds_one_garment_in_the_pybullet_simulation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out = _run(tmp_path, "--backend", "pybullet", "--show-tree")
    assert code == 0
    err = capsys.readouterr().err
    assert "Algorithm 1" in err  # --show-tree printed the live tree
    run = json.loads((out / "run.json").read_text())
    assert run["backend"] == "pybullet" and run["garments_finished"] == 1
    (garment,) = (out / "garments").iterdir()
    result = json.loads((garment / "result.json").read_text())
    assert len(result["executed"]) >= 1
    assert (garment / "after.png").stat().st_size > 0


def test_a_noisy_operator_run_saves_the_operators_new_plan_and_counts_errors(
    tmp_path: Path,
) -> None:
    from plans.plan import load_plan

    code, out = _run(
        tmp_path,
        "--backend",
        "dry-run",
        "--garments",
        "1",
        "--repeats",
        "3",
        "--operator",
        "noisy:mistake=0.5",
        "--seed",
        "4",
    )
    assert code == 0
    results = [
        json.loads((g / "result.json").read_text()) for g in sorted((out / "garments").iterdir())
    ]
    rejected = [r for r in results if r["representation_error"]]
    errors = sum(r["proposal_errors"] for r in results) + len(rejected)
    assert errors > 0  # with a 50 % mistake rate over 3 repetitions some verdict flipped
    for g, r in zip(sorted((out / "garments").iterdir()), results, strict=True):
        if r["representation_error"]:
            plan = load_plan(g / "new_plan.json")  # the operator's plan, valid and reloadable
            assert len(plan.actions) == len(r["new_plan"]) == 2
    (row,) = list(csv.DictReader((out / "report.csv").open()))
    assert int(row["representations_correct"]) == 3 - len(rejected)


@pytest.mark.timeout(120)
def test_headset_run_over_real_tcp_with_the_simulated_headset(tmp_path: Path) -> None:
    import socket
    import sys
    import threading

    from plans.operators.factory import make_operator
    from plans.plan import load_plan
    from vr_bridge.headset_sim import HeadsetSimulator

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    headset = HeadsetSimulator(make_operator("oracle", plan=load_plan(PLAN2)), port=port)
    stop = threading.Event()
    thread = threading.Thread(
        target=headset.run, kwargs={"stop": stop, "give_up_after_s": 60.0}, daemon=True
    )
    thread.start()
    switch_interval_s = sys.getswitchinterval()
    try:
        # seed 1: a yellow item, whose skeleton the headset gets before the first prompt
        code, out = _run(
            tmp_path, "--backend", "dry-run", "--headset", "--port", str(port), "--seed", "1"
        )
    finally:
        stop.set()
        thread.join(10.0)
        headset.client.close()
    assert code == 0
    # the run shortens the interpreter's switch interval for the bridge, and restores it: it
    # must not leak into whatever runs next in this process
    assert sys.getswitchinterval() == switch_interval_s
    run = json.loads((out / "run.json").read_text())
    assert run["operator"] == "headset" and run["garments_finished"] == 1
    assert run["decisions_recorded"] == 5  # accept, then propose + send for each of 2 steps


def _stop_during_second_garment(tmp_path: Path, *, garments: int = 3) -> Path:
    """A dry run of ``garments`` whose operator stops after the second garment's first fold."""
    kinds = ["accept_representation", *["propose_action", "send_action_to_robot"] * 2]
    kinds += ["accept_representation", "propose_action", "send_action_to_robot", "stop"]
    script = tmp_path / "stop.jsonl"
    script.write_text(
        "".join(json.dumps({"kind": k, "seq": i}) + "\n" for i, k in enumerate(kinds))
    )
    code, out = _run(
        tmp_path,
        "--backend",
        "dry-run",
        "--garments",
        str(garments),
        "--operator",
        f"replay:{script}",
    )
    assert code == 3  # stopped by the operator
    return out


class StopsInTheSecondGarment(OracleOperator):
    """The oracle, who presses STOP instead of asking for the second garment's second step."""

    def decide(self, prompt: PromptUpdate) -> list[Decision]:
        if (prompt.garment_index, prompt.step, prompt.waiting_for) == (
            1,
            1,
            WaitingFor.PROPOSE_REQUEST,
        ):
            return [Decision(kind=DecisionKind.STOP, seq=0)]
        return super().decide(prompt)


def _oracle_stops_in_the_second_garment(tmp_path: Path, *, garments: int = 3) -> Path:
    """What ``foldtree run ... --garments N --backend dry-run`` (the oracle) does when the
    operator stops after the second garment's first fold."""
    options = RunOptions(
        garment_class=GarmentClass.SHORT_SLEEVE_TOP,
        plan=load_plan(PLAN2),
        out_dir=tmp_path / "out",
        items=default_items(garments, seed=0),
        backend="dry-run",
    )
    summary = run_main_job(options, operator_model=StopsInTheSecondGarment(options.plan))
    assert summary.status == "stopped"
    return options.out_dir


def test_a_stop_mid_garment_keeps_that_garments_folds_and_reports_the_finished_ones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the robot already folded part of the garment a STOP interrupts: its files stay on disk
    out = _stop_during_second_garment(tmp_path, garments=2)
    assert (
        "stopped by the operator during garment 1 after 1 completed fold" in capsys.readouterr().out
    )
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "stopped"
    assert run["garments_finished"] == 1 and run["garment_stopped"] == 1
    finished, stopped = sorted((out / "garments").iterdir())
    assert json.loads((finished / "result.json").read_text())["stopped"] is False
    partial = json.loads((stopped / "result.json").read_text())
    assert partial["stopped"] is True
    assert [e["completed"] for e in partial["executed"]] == [True]
    assert (stopped / "before.png").stat().st_size > 0
    (row,) = list(csv.DictReader((out / "report.csv").open()))  # only the finished garment
    assert row["repetitions"] == "1" and row["proposals_correct"] == "2"
    assert "Stopped by the operator during garment 1" in (out / "report.md").read_text()


def test_an_empty_plan_is_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # a plan without actions is bad input, refused before the tree is built
    doc = json.loads(Path(PLAN2).read_text())
    doc["actions"] = []
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps(doc))
    argv = [
        "run",
        "--class",
        "short_sleeve_top",
        "--plan",
        str(empty),
        "--out",
        str(tmp_path / "o"),
    ]
    assert main([*argv, "--backend", "dry-run"]) == 2
    assert "has no actions" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_wait_timing_out_under_on_timeout_fail_keeps_the_unfinished_garment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    kinds = ["accept_representation", "propose_action", "send_action_to_robot"]  # then silence
    script = tmp_path / "silent.jsonl"
    script.write_text("\n".join(json.dumps({"kind": k, "seq": i}) for i, k in enumerate(kinds)))
    code, out = _run(
        tmp_path,
        "--backend",
        "dry-run",
        "--operator",
        f"replay:{script}",
        "--wait-timeout",
        "0.3",
        "--on-timeout",
        "fail",
    )
    assert code == 1
    # the message names the wait that timed out, not the condition the selector tried next
    said = capsys.readouterr().out
    assert "failed: Adjust nodes, request proposal: timed out" in said
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed" and run["garment_stopped"] == 0
    (garment,) = (out / "garments").iterdir()
    partial = json.loads((garment / "result.json").read_text())
    assert partial["stopped"] is True and len(partial["executed"]) == 1
    assert "The run failed" in (out / "report.md").read_text()


def test_a_noisy_operators_disconnects_show_as_pause_and_resume_lines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = "noisy:disconnect=20,disconnect_s=0.05-0.1"
    code, out = _run(tmp_path, "--backend", "dry-run", "--operator", spec, "--seed", "2")
    assert code == 0
    err = capsys.readouterr().err
    paused = err.count("operator disconnected: the tree is paused")
    resumed = err.count("operator connected: resuming")
    assert paused >= 1 and resumed in (paused, paused - 1)  # the last may outlast the run
    assert json.loads((out / "run.json").read_text())["garments_finished"] == 1


def test_resume_after_a_stop_keeps_the_finished_garment_and_folds_the_rest(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = _oracle_stops_in_the_second_garment(tmp_path)
    earlier = (out / "decisions.jsonl").read_text().splitlines()
    first = sorted((out / "garments").iterdir())[0]
    first_result = json.loads((first / "result.json").read_text())
    capsys.readouterr()

    code, _ = _run(tmp_path, "--backend", "dry-run", "--garments", "3", "--resume")
    assert code == 0
    captured = capsys.readouterr()
    assert (
        "resuming the run in" in captured.err and "1 of 3 garments finished earlier" in captured.err
    )
    assert "all garments folded" in captured.out
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "completed" and run["garment_stopped"] is None
    assert run["garments_finished"] == 3 and run["garments_carried_over"] == 1
    # the finished garment is untouched; the interrupted one is folded again, from the start
    assert json.loads((first / "result.json").read_text()) == first_result
    results = [
        json.loads((g / "result.json").read_text()) for g in sorted((out / "garments").iterdir())
    ]
    assert [r["job"]["index"] for r in results] == [0, 1, 2]
    assert not any(r["stopped"] for r in results)
    assert all(len(r["executed"]) == 2 for r in results)
    rows = list(csv.DictReader((out / "report.csv").open()))
    assert len(rows) == 3 and sum(int(r["proposals_correct"]) for r in rows) == 6
    assert "Resumed: 1 garment(s)" in (out / "report.md").read_text()
    # the first garment's decisions stay, once; the interrupted garment's (accept, propose,
    # send, stop) move to the discarded file, and its new ones follow
    kept = 1 + first_result["decisions_recorded"]  # the settings line, then the decisions
    decisions = (out / "decisions.jsonl").read_text().splitlines()
    assert decisions[:kept] == earlier[:kept]
    discarded = (out / "decisions.discarded.jsonl").read_text().splitlines()
    assert discarded == earlier[kept:]
    assert [json.loads(d)["kind"] for d in discarded][-1] == "stop"
    assert run["decisions_recorded"] == len(decisions) - 1 == 15  # 3 garments x 5

    # all finished: a second resume runs nothing and says so
    code, _ = _run(tmp_path, "--backend", "dry-run", "--garments", "3", "--resume")
    assert code == 0
    assert "nothing to resume: all 3 garments were finished earlier" in capsys.readouterr().out
    assert (out / "decisions.jsonl").read_text().splitlines() == decisions


def test_resume_with_other_settings_or_without_an_earlier_run_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = _oracle_stops_in_the_second_garment(tmp_path)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    code, _ = _run(tmp_path, "--backend", "dry-run", "--garments", "4", "--resume")
    assert code == 2
    err = capsys.readouterr().err
    assert "cannot resume the run in" in err and "garments 3 then, 4 now" in err
    code, _ = _run(tmp_path, "--backend", "dry-run", "--garments", "3", "--seed", "1", "--resume")
    assert code == 2 and "seed 0 then, 1 now" in capsys.readouterr().err
    # nothing of the earlier run changed
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before

    code, _ = _run(tmp_path, "--backend", "dry-run", "--resume", out="fresh")
    assert code == 2
    err = capsys.readouterr().err
    assert "nothing to resume in" in err and "no run.json" in err


def test_resume_refuses_another_plan_under_the_same_name_and_step_count(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = _oracle_stops_in_the_second_garment(tmp_path)
    doc = json.loads(Path(PLAN2).read_text())
    doc["actions"][1]["lift_height_m"] = 0.2  # the same name, the same 2 steps, another plan
    other = tmp_path / "short_sleeve_top_2step.json"
    other.write_text(json.dumps(doc))
    capsys.readouterr()
    argv = ["run", "--class", "short_sleeve_top", "--plan", str(other), "--out", str(out)]
    assert main([*argv, "--backend", "dry-run", "--garments", "3", "--resume"]) == 2
    err = capsys.readouterr().err
    assert "cannot resume" in err and "plan_sha256" in err and "plan 'short" not in err


def test_a_replay_onto_other_garments_is_refused_unless_replay_anyway(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out = _run(tmp_path, "--backend", "dry-run", "--seed", "0")
    assert code == 0
    replay = f"replay:{out / 'decisions.jsonl'}"
    capsys.readouterr()
    code, again = _run(
        tmp_path, "--backend", "dry-run", "--seed", "1", "--operator", replay, out="again"
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "recorded by a run with other settings" in err and "seed 0 then, 1 now" in err
    assert "--replay-anyway" in err
    assert not again.exists()  # refused before anything was written
    code, again = _run(
        tmp_path,
        "--backend",
        "dry-run",
        "--seed",
        "1",
        "--operator",
        replay,
        "--replay-anyway",
        out="again",
    )
    assert code == 0  # replayed regardless (these decisions carry no coordinates)
    assert (again / "run.json").is_file()


@pytest.mark.parametrize(
    "line",
    ['{"kind": "stop", "seq": ' + "9" * 5000 + "}", "[" * 100_000 + "]" * 100_000],
    ids=["5000_digit_integer", "nested_100k_deep"],
)
def test_a_malformed_decision_file_of_any_size_or_depth_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], line: str
) -> None:
    script = tmp_path / "bad.jsonl"
    script.write_text(line + "\n")
    code, _ = _run(tmp_path, "--backend", "dry-run", "--operator", f"replay:{script}")
    assert code == 2
    assert f"{script}:1: not valid JSON" in capsys.readouterr().err


def test_a_resume_onto_a_malformed_result_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = _oracle_stops_in_the_second_garment(tmp_path)
    first = sorted((out / "garments").iterdir())[0] / "result.json"
    first.write_text("[" * 100_000)
    capsys.readouterr()
    code, _ = _run(tmp_path, "--backend", "dry-run", "--garments", "3", "--resume")
    assert code == 2
    assert f"cannot resume: {first} is unreadable" in capsys.readouterr().err
