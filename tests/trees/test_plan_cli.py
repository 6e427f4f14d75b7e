"""``foldtree plan new`` and ``foldtree propose`` on generated garment images."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest

from plans.plan import load_plan
from plans.proposal import ProposedAction
from plans.proposal_check import action_is_correct
from skeleton.garment_classes import GarmentClass
from skeleton.synthetic import SyntheticGarment, generate_garment
from trees.cli import main as foldtree_main

FOLDTREE = Path(sys.executable).with_name("foldtree")


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(FOLDTREE), *args], capture_output=True, text=True, timeout=120, check=False
    )


def _write(path: Path, garment: SyntheticGarment) -> str:
    ok = cv2.imwrite(str(path), cv2.cvtColor(garment.image_rgb, cv2.COLOR_RGB2BGR))
    assert ok
    return str(path)


@dataclass(frozen=True)
class Images:
    dir: Path
    ref: str
    new: list[str]
    new_garments: list[SyntheticGarment]


@pytest.fixture(scope="module")
def shirt_images(tmp_path_factory: pytest.TempPathFactory) -> Images:
    d = tmp_path_factory.mktemp("plan_cli")
    ref = generate_garment(
        GarmentClass.SHORT_SLEEVE_TOP,
        np.random.default_rng(11),
        rotation_deg=0.0,
        pattern="plain",
        background="table",
    )
    new = [
        generate_garment(GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(100 + k))
        for k in range(2)
    ]
    return Images(
        dir=d,
        ref=_write(d / "ref.png", ref),
        new=[_write(d / f"new{k}.png", g) for k, g in enumerate(new)],
        new_garments=new,
    )


@pytest.fixture(scope="module")
def shirt_plan(shirt_images: Images) -> Path:
    out = shirt_images.dir / "plan.json"
    r = _run(
        "plan",
        "new",
        "--class",
        "short-sleeve-top",
        "--image",
        shirt_images.ref,
        "--action",
        "1:3",
        "--action",
        "2:3:0.15",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    return out


def test_plan_new_records_actions_on_the_reference_skeleton(shirt_plan: Path) -> None:
    plan = load_plan(shirt_plan)
    assert plan.garment_class is GarmentClass.SHORT_SLEEVE_TOP
    assert [(a.pick_node, a.place_node, a.lift_height_m) for a in plan.actions] == [
        (1, 3, 0.10),
        (2, 3, 0.15),
    ]
    assert plan.reference.nodes[1].part == "left_sleeve_end"
    assert plan.name == "plan"


def test_propose_prints_one_json_line_per_image_on_the_right_parts(
    shirt_plan: Path, shirt_images: Images
) -> None:
    paths = shirt_images.new
    r = _run("propose", "--plan", str(shirt_plan), *paths, "--json")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == len(paths)
    plan = load_plan(shirt_plan)
    for line, path, garment in zip(
        lines,
        paths,
        shirt_images.new_garments,
        strict=True,
    ):
        doc = json.loads(line)
        assert doc["path"] == path
        assert doc["representation"] == "matched", doc
        assert [a["step"] for a in doc["actions"]] == [0, 1]
        for a in doc["actions"]:
            assert set(a) == {"step", "pick", "place", "lift_height_m", "confidence"}
            assert 0.0 <= a["confidence"] <= 1.0
            proposed = ProposedAction(
                step=a["step"],
                pick_node=a["pick"]["node"],
                pick_xy=tuple(a["pick"]["xy"]),
                place_node=a["place"]["node"],
                place_xy=tuple(a["place"]["xy"]),
                lift_height_m=a["lift_height_m"],
                confidence=a["confidence"],
            )
            size_px = float(np.sqrt(np.count_nonzero(garment.mask)))
            assert action_is_correct(plan, proposed, garment.parts_xy, size_px)


def test_propose_overlay_draws_each_garments_pick_to_place_arrows(
    shirt_plan: Path, shirt_images: Images, tmp_path: Path
) -> None:
    from skeleton.overlay import Arrow, draw_arrows

    paths = shirt_images.new
    r = _run("propose", "--plan", str(shirt_plan), *paths, "--json", "--overlay", str(tmp_path))
    assert r.returncode == 0, r.stderr
    for line, path in zip(r.stdout.splitlines(), paths, strict=True):
        doc = json.loads(line)
        drawn = cv2.imread(str(tmp_path / f"{Path(path).stem}.proposal.png"))
        assert drawn is not None
        image = cv2.imread(path)
        assert drawn.shape == image.shape
        # The arrows' colour (green, or orange for a low confidence) lies along each arrow.
        rgb = cv2.cvtColor(drawn, cv2.COLOR_BGR2RGB).astype(int)
        arrow_colour = (np.abs(rgb - (40, 255, 60)).sum(axis=2) < 60) | (
            np.abs(rgb - (255, 140, 0)).sum(axis=2) < 60
        )
        for a in doc["actions"]:
            (px, py), (qx, qy) = a["pick"]["xy"], a["place"]["xy"]
            mid = (round((px + qx) / 2), round((py + qy) / 2))
            near = arrow_colour[mid[1] - 3 : mid[1] + 4, mid[0] - 3 : mid[0] + 4]
            assert near.any(), (path, a)
    # The labels: a drawing with them differs from one without, at the arrows' starts.
    blank = np.zeros((120, 200, 3), np.uint8)
    plain = draw_arrows(blank, [Arrow((20.0, 20.0), (150.0, 90.0), "")])
    labelled = draw_arrows(blank, [Arrow((20.0, 20.0), (150.0, 90.0), "1: lift 0.10 m")])
    assert (labelled != plain).any()


def test_propose_overlay_needs_an_existing_directory(shirt_plan: Path, tmp_path: Path) -> None:
    r = _run("propose", "--plan", str(shirt_plan), "x.png", "--overlay", str(tmp_path / "no"))
    assert r.returncode == 2
    assert "--overlay" in r.stderr and "not an existing directory" in r.stderr


def test_propose_keeps_going_past_a_bad_image_and_exits_2(
    shirt_plan: Path, shirt_images: Images, tmp_path: Path
) -> None:
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"not a png")
    good = shirt_images.new[0]
    r = _run("propose", "--plan", str(shirt_plan), str(bad), good, "--json")
    assert r.returncode == 2
    assert "broken.png" in r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 1 and json.loads(lines[0])["path"] == good


def test_propose_rejects_a_plan_with_the_wrong_schema(
    shirt_plan: Path, shirt_images: Images, tmp_path: Path
) -> None:
    doc = json.loads(shirt_plan.read_text())
    doc["schema"] = "foldtree.plan/9"
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps(doc))
    r = _run("propose", "--plan", str(wrong), shirt_images.ref, "--json")
    assert r.returncode == 2
    assert "wrong.json" in r.stderr and "'foldtree.plan/9'" in r.stderr
    assert r.stdout == ""


@pytest.mark.parametrize(
    ("action", "expected"),
    [
        ("1-3", "--action '1-3' is not PICK:PLACE[:HEIGHT_M]"),
        ("1:3:high", "height 'high' is not a number"),
        ("1:3:-0.2", "lift_height_m = -0.2 must be in (0, 0.5] m"),
        ("1:3:0.9", "lift_height_m = 0.9 must be in (0, 0.5] m"),
        ("9:3", "pick node 9 is not a node of the skeleton"),
    ],
)
def test_plan_new_rejects_malformed_actions_with_exit_2(
    shirt_images: Images,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    action: str,
    expected: str,
) -> None:
    out = tmp_path / "p.json"
    code = foldtree_main(
        [
            "plan",
            "new",
            "--class",
            "short_sleeve_top",
            "--image",
            shirt_images.ref,
            "--action",
            action,
            "--out",
            str(out),
        ]
    )
    assert code == 2
    assert expected in capsys.readouterr().err
    assert not out.exists()


def test_plan_new_rejects_unknown_class_and_missing_image(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "p.json")
    base = ["plan", "new", "--action", "1:3", "--out", out]
    assert foldtree_main([*base, "--class", "hat", "--image", "x.png"]) == 2
    assert "unknown garment class 'hat'" in capsys.readouterr().err
    missing = str(tmp_path / "missing.png")
    assert foldtree_main([*base, "--class", "skirt", "--image", missing]) == 2
    assert "missing.png" in capsys.readouterr().err


def test_propose_with_missing_plan_file_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = foldtree_main(["propose", "--plan", str(tmp_path / "nope.json"), "a.png", "--json"])
    assert code == 2
    assert "nope.json: no such plan file" in capsys.readouterr().err


def test_plan_new_with_a_directory_as_out_exits_2_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # a directory as --out is bad input (exit 2), not a traceback from os.replace
    g = generate_garment(GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(3))
    image = tmp_path / "ref.png"
    cv2.imwrite(str(image), g.image_rgb[..., ::-1])
    argv = ["plan", "new", "--class", "short_sleeve_top", "--image", str(image)]
    assert foldtree_main([*argv, "--action", "1:3", "--out", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_plan_new_on_a_too_small_image_names_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tiny = tmp_path / "tiny.png"
    cv2.imwrite(str(tiny), np.full((10, 12, 3), 200, np.uint8))
    argv = ["plan", "new", "--class", "short_sleeve_top", "--image", str(tiny)]
    assert foldtree_main([*argv, "--action", "1:3", "--out", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert f"{tiny}: " in err and "at least 16x16 px" in err


def test_plan_new_refuses_a_class_the_reference_image_does_not_show_unless_forced(
    shirt_images: Images, capsys: pytest.CaptureFixture[str]
) -> None:
    out = shirt_images.dir / "trousers_on_a_shirt.json"
    argv = ["plan", "new", "--class", "trousers", "--image", shirt_images.ref]
    argv += ["--action", "1:3", "--out", str(out)]
    assert foldtree_main(argv) == 2
    err = capsys.readouterr().err
    assert "looks like a short_sleeve_top, not a trousers" in err and "--force-class" in err
    assert not out.exists()
    assert foldtree_main([*argv, "--force-class"]) == 0
    assert load_plan(out).garment_class is GarmentClass.TROUSERS


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ('{"schema": ' + "1" * 5000 + "}", "not valid JSON (Exceeds the limit (4300 digits)"),
        ("[" * 100_000 + "]" * 100_000, "not valid JSON (nested too deeply)"),
    ],
    ids=["5000_digit_integer", "nested_100k_deep"],
)
def test_malformed_plan_json_of_any_size_or_depth_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, fragment: str
) -> None:
    plan = tmp_path / "bad.json"
    plan.write_text(text)
    assert foldtree_main(["propose", "--plan", str(plan), "x.png"]) == 2
    err = capsys.readouterr().err
    assert f"{plan}: {fragment}" in err


def test_plans_have_size_limits(
    shirt_plan: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from plans.plan import MAX_PLAN_ACTIONS, MAX_PLAN_FILE_BYTES

    doc = json.loads(shirt_plan.read_text())
    doc["actions"] = doc["actions"][:1] * (MAX_PLAN_ACTIONS + 1)
    many = tmp_path / "many.json"
    many.write_text(json.dumps(doc))
    assert foldtree_main(["propose", "--plan", str(many), "x.png"]) == 2
    assert f"65 actions; a plan has at most {MAX_PLAN_ACTIONS}" in capsys.readouterr().err
    doc["actions"] = doc["actions"][:1] * 100_000  # 13 MB
    huge = tmp_path / "huge.json"
    huge.write_text(json.dumps(doc))
    assert huge.stat().st_size > MAX_PLAN_FILE_BYTES
    assert foldtree_main(["propose", "--plan", str(huge), "x.png"]) == 2
    assert "is larger than a plan file may be" in capsys.readouterr().err
