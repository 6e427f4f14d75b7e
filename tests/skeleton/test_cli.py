"""``foldtree skeleton`` as other tools use it: a subprocess with JSON lines on stdout."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from skeleton.garment_classes import GarmentClass
from skeleton.synthetic import generate_garment

FOLDTREE = Path(sys.executable).with_name("foldtree")


@pytest.fixture(scope="module")
def images(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("cli")
    out = {}
    for i, cls in enumerate([GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.TROUSERS]):
        gm = generate_garment(cls, np.random.default_rng(40 + i))
        p = d / f"{cls.value}.png"
        cv2.imwrite(str(p), cv2.cvtColor(gm.image_rgb, cv2.COLOR_RGB2BGR))
        out[cls.value] = p
    bad = d / "bad.png"
    bad.write_text("not an image")
    out["bad"] = bad
    blank = d / "blank.png"
    cv2.imwrite(str(blank), np.full((120, 160, 3), 200, np.uint8))
    out["blank"] = blank
    return out


def _run(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(FOLDTREE), "skeleton", *map(str, args)], capture_output=True, text=True, timeout=60
    )


def test_json_lines_follow_the_contract(images: dict[str, Path]) -> None:
    paths = [images["short_sleeve_top"], images["trousers"]]
    r = _run(*paths, "--json")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 2
    for path, line in zip(paths, lines, strict=True):
        doc = json.loads(line)
        assert doc["path"] == str(path)
        assert doc["image"] == {"width": 640, "height": 480}
        assert [n["id"] for n in doc["nodes"]] == list(range(len(doc["nodes"])))
        for n in doc["nodes"]:
            assert isinstance(n["xy"][0], float) and isinstance(n["degree"], int)
        n_nodes = len(doc["nodes"])
        assert all(0 <= a < n_nodes and 0 <= b < n_nodes for a, b in doc["edges"])
        degrees = np.zeros(n_nodes, int)
        for a, b in doc["edges"]:
            degrees[a] += 1
            degrees[b] += 1
        assert degrees.tolist() == [n["degree"] for n in doc["nodes"]]
        assert doc["mask_area_px"] > 1000
    assert json.loads(lines[0])["nodes"][1]["part"] == "left_sleeve_end"


def test_bad_inputs_are_reported_and_the_others_still_processed(images: dict[str, Path]) -> None:
    missing = images["bad"].with_name("missing.jpg")
    r = _run(missing, images["bad"], images["short_sleeve_top"], images["blank"], "--json")
    assert r.returncode == 2
    assert len(r.stdout.splitlines()) == 1
    assert f"{missing}: no such file" in r.stderr
    assert f"{images['bad']}: not an image" in r.stderr
    assert f"{images['blank']}:" in r.stderr


def test_overlay_is_written_for_one_image(images: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "overlay.png"
    r = _run(images["trousers"], "--overlay", out, "--class", "trousers")
    assert r.returncode == 0, r.stderr
    img = cv2.imread(str(out))
    assert img is not None and img.shape == (480, 640, 3)
    assert "trousers" in r.stdout
    # The drawing is there: every node of the skeleton is a filled red (canonical) or blue
    # (extra) disc at its position, and the edges' yellow covers a visible share of the image.
    doc = json.loads(_run(images["trousers"], "--json", "--class", "trousers").stdout)
    rgb = cv2.cvtColor(img, cv2.COLOR_BGR2RGB).astype(int)
    for node in doc["nodes"]:
        x, y = (round(v) for v in node["xy"])
        r_, g_, b_ = rgb[y, x]
        is_red, is_blue = r_ > 180 and g_ < 80 and b_ < 80, b_ > 200 and r_ < 90
        assert is_red or is_blue, f"node {node['id']} at {(x, y)} is drawn as {(r_, g_, b_)}"
    yellow = (rgb[..., 0] > 200) & (rgb[..., 1] > 180) & (rgb[..., 2] < 60)
    original = cv2.cvtColor(cv2.imread(str(images["trousers"])), cv2.COLOR_BGR2RGB).astype(int)
    was_yellow = (original[..., 0] > 200) & (original[..., 1] > 180) & (original[..., 2] < 60)
    assert (yellow & ~was_yellow).sum() > 200


def test_overlay_with_several_images_needs_a_directory(
    images: dict[str, Path], tmp_path: Path
) -> None:
    paths = [images["short_sleeve_top"], images["trousers"]]
    r = _run(*paths, "--overlay", tmp_path / "x.png")
    assert r.returncode == 2 and "directory" in r.stderr
    r = _run(*paths, "--overlay", tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.glob("*.overlay.png")) == [
        "short_sleeve_top.overlay.png",
        "trousers.overlay.png",
    ]


def _opencv_record(path: Path) -> dict[str, object]:
    """The contract's record of one image, by the slow path: OpenCV's decoder (not the
    command line's own PNG decoder) and the pipeline, through a JSON round trip."""
    from skeleton.pipeline import extract_skeleton

    rgb = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    doc = extract_skeleton(rgb).to_json_dict(include_paths=False)
    keys = ("image", "nodes", "edges", "mask_area_px", "garment_class", "frame")
    record: dict[str, object] = {"path": str(path), **{k: doc[k] for k in keys}}
    loaded: dict[str, object] = json.loads(json.dumps(record))
    return loaded


def test_the_default_path_gives_the_records_of_opencvs_pixels(tmp_path: Path) -> None:
    """The command line's default path (class inferred) over PNGs of every class, written
    with different row filters, and a JPEG: the same JSON as OpenCV's pixels give."""
    rng = np.random.default_rng(7)
    paths = []
    for i, cls in enumerate(GarmentClass):
        bgr = cv2.cvtColor(generate_garment(cls, rng).image_rgb, cv2.COLOR_RGB2BGR)
        png_filter = (cv2.IMWRITE_PNG_FILTER_SUB, cv2.IMWRITE_PNG_ALL_FILTERS)[i % 2]
        paths.append(tmp_path / f"{cls.value}.png")
        assert cv2.imwrite(str(paths[-1]), bgr, [cv2.IMWRITE_PNG_FILTER, png_filter])
    paths.append(tmp_path / "trousers.jpg")
    assert cv2.imwrite(str(paths[-1]), cv2.imread(str(paths[2])))
    r = _run(*paths, "--json")
    assert r.returncode == 0, r.stderr
    got = [json.loads(line) for line in r.stdout.splitlines()]
    assert got == [_opencv_record(p) for p in paths]
