"""extract_skeleton end to end: options, inputs, errors, and the structure of the output."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skeleton.errors import InputError, SegmentationError
from skeleton.garment_classes import PARTS, GarmentClass
from skeleton.graph import SkeletonGraph
from skeleton.pipeline import (
    STAGES,
    SkeletonOptions,
    extract_skeleton,
    extract_skeleton_timed,
    load_image,
)
from skeleton.synthetic import generate_garment


def test_options_are_validated() -> None:
    with pytest.raises(InputError, match="min_branch_frac"):
        SkeletonOptions(min_branch_frac=2.0)
    with pytest.raises(InputError, match="max_side_px"):
        SkeletonOptions(max_side_px=4)
    with pytest.raises(InputError, match="along_spacing_frac"):
        SkeletonOptions(along_spacing_frac=0.0)


def test_given_mask_gives_full_resolution_graph_with_canonical_parts_first() -> None:
    gm = generate_garment(GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(1))
    sk = extract_skeleton(gm.image_rgb, mask=gm.mask, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    assert sk.image_size == (640, 480)
    assert sk.mask_area_px == int(gm.mask.sum())
    assert [n.part for n in sk.nodes[:5]] == list(PARTS[GarmentClass.SHORT_SLEEVE_TOP])
    assert all(n.part is None for n in sk.nodes[5:])
    assert abs(sk.frame.size_px - np.sqrt(gm.mask.sum())) < 1e-6
    for n in sk.nodes:  # every node lies on (or within 3 px of) the garment
        x, y = round(n.xy[0]), round(n.xy[1])
        assert gm.mask[max(y - 3, 0) : y + 4, max(x - 3, 0) : x + 4].any()
    assert len(sk.outline_xy) >= 8
    assert SkeletonGraph.from_json_dict(sk.to_json_dict()) == sk


def test_along_nodes_are_extra_nodes_after_the_parts() -> None:
    gm = generate_garment(GarmentClass.TROUSERS, np.random.default_rng(2))
    plain = extract_skeleton(gm.image_rgb, mask=gm.mask, garment_class=GarmentClass.TROUSERS)
    along = extract_skeleton(
        gm.image_rgb,
        mask=gm.mask,
        garment_class=GarmentClass.TROUSERS,
        options=SkeletonOptions(along_spacing_frac=0.1),
    )
    assert len(along.nodes) > len(plain.nodes)
    assert [n.xy for n in along.nodes[:4]] == [n.xy for n in plain.nodes[:4]]
    assert any(n.kind == "along" for n in along.nodes[4:])


def test_segmentation_path_finds_the_garment_without_a_mask() -> None:
    gm = generate_garment(GarmentClass.SKIRT, np.random.default_rng(5))
    sk = extract_skeleton(gm.image_rgb, garment_class=GarmentClass.SKIRT)
    assert abs(sk.mask_area_px - gm.mask.sum()) / gm.mask.sum() < 0.15
    size = np.sqrt(gm.mask.sum())
    for k, part in enumerate(PARTS[GarmentClass.SKIRT]):
        assert np.hypot(*(np.asarray(sk.nodes[k].xy) - gm.parts_xy[part])) < 0.1 * size


def test_empty_mask_is_no_garment() -> None:
    img = np.zeros((100, 100, 3), np.uint8)
    with pytest.raises(SegmentationError, match="no garment"):
        extract_skeleton(img, mask=np.zeros((100, 100), bool))


def test_mask_of_the_wrong_shape_is_rejected() -> None:
    with pytest.raises(InputError, match="does not match"):
        extract_skeleton(np.zeros((100, 100, 3), np.uint8), mask=np.ones((50, 50), bool))


def test_load_image_names_the_missing_or_undecodable_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"nope\.png: no such file"):
        load_image(tmp_path / "nope.png")
    bad = tmp_path / "bad.png"
    bad.write_text("not an image")
    with pytest.raises(InputError, match=r"bad\.png: not an image"):
        load_image(bad)


def test_a_far_away_speck_in_the_given_mask_changes_neither_the_skeleton_nor_its_resolution() -> (
    None
):
    # The largest-blob step runs at the low resolution: a speck far from the garment
    # stretches the crop's box, and the crop must then be redone from the largest blob.
    gm = generate_garment(GarmentClass.TROUSERS, np.random.default_rng(3))
    clean = extract_skeleton(gm.image_rgb, mask=gm.mask, garment_class=GarmentClass.TROUSERS)
    specked = gm.mask.copy()
    specked[2:8, 2:8] = True
    sk = extract_skeleton(gm.image_rgb, mask=specked, garment_class=GarmentClass.TROUSERS)
    assert len(sk.nodes) == len(clean.nodes)
    for a, b in zip(sk.nodes, clean.nodes, strict=True):
        assert np.hypot(a.xy[0] - b.xy[0], a.xy[1] - b.xy[1]) < 1.0
    assert abs(sk.mask_area_px - clean.mask_area_px) < 0.01 * clean.mask_area_px


def test_shorts_with_legs_lying_together_get_a_crotch_above_both_leg_openings() -> None:
    # A block with only a small notch at the bottom: the leg gap is hidden, so the crotch is
    # placed by the inseam prior, above the two leg openings, and the leg ends sit in the
    # middle of the two halves of the hem.
    mask = np.zeros((240, 320), bool)
    mask[40:200, 70:250] = True
    mask[192:200, 158:162] = False
    img = np.zeros((240, 320, 3), np.uint8)
    sk = extract_skeleton(img, mask=mask, garment_class=GarmentClass.SHORTS)
    waist, left, right, crotch = (np.asarray(n.xy) for n in sk.nodes[:4])
    assert [n.part for n in sk.nodes[:4]] == list(PARTS[GarmentClass.SHORTS])
    size = sk.frame.size_px
    assert crotch[1] < min(left[1], right[1]) - 0.1 * size
    assert abs(crotch[0] - 160) < 3 and abs(waist[1] - 40) < 3
    assert abs(left[0] - 115) < 0.06 * size and abs(right[0] - 205) < 0.06 * size
    assert left[1] > 195 and right[1] > 195


def test_timed_extraction_reports_every_stage_and_the_same_skeleton() -> None:
    gm = generate_garment(GarmentClass.SKIRT, np.random.default_rng(4))
    sk, times = extract_skeleton_timed(gm.image_rgb, mask=gm.mask)
    assert tuple(times) == STAGES
    assert all(t >= 0 for t in times.values())
    assert sk == extract_skeleton(gm.image_rgb, mask=gm.mask)


def test_segment_side_is_validated() -> None:
    with pytest.raises(InputError, match="segment_side_px"):
        SkeletonOptions(segment_side_px=8)


@pytest.mark.parametrize(
    ("cls", "min_hits"),
    [
        (GarmentClass.SHORT_SLEEVE_TOP, 10),
        (GarmentClass.LONG_SLEEVE_TOP, 10),
        (GarmentClass.SKIRT, 11),
        # Measured on seeds 5000-5049: trousers 47/50, shorts 50/50 with the crotch read
        # from the photo at full resolution (skeleton.leg_gap; 24/50 and 29/50 from the
        # working-resolution coverage alone); on these 12 seeds 12 and 12.
        (GarmentClass.TROUSERS, 11),
        (GarmentClass.SHORTS, 11),
    ],
)
def test_segmented_images_give_every_part_within_ten_percent(
    cls: GarmentClass, min_hits: int
) -> None:
    hits = 0
    for seed in range(5000, 5012):
        gm = generate_garment(cls, np.random.default_rng(seed))
        sk = extract_skeleton(gm.image_rgb, garment_class=cls)  # segmented, no mask given
        xy = np.array([nd.xy for nd in sk.nodes])
        size = np.sqrt(gm.mask.sum())
        hits += all(
            np.hypot(*(xy - np.asarray(p)).T).min() <= 0.1 * size for p in gm.parts_xy.values()
        )
    assert hits >= min_hits


@pytest.mark.parametrize(
    ("true", "given"),
    [
        (GarmentClass.LONG_SLEEVE_TOP, GarmentClass.SHORT_SLEEVE_TOP),
        (GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP),
        (GarmentClass.TROUSERS, GarmentClass.SHORTS),
        (GarmentClass.SHORTS, GarmentClass.TROUSERS),
    ],
)
def test_the_shape_class_names_a_sibling_class_extracted_as_the_other(
    true: GarmentClass, given: GarmentClass
) -> None:
    # The plans' class check requires the very class: a long-sleeved top under a t-shirt
    # plan must read long-sleeved (its sleeves read with a long sleeve's parts), shorts under
    # a trousers plan shorts (the rule and the outline fit agree).
    for seed in range(3):
        gm = generate_garment(true, np.random.default_rng(seed))
        assert extract_skeleton(gm.image_rgb, garment_class=given).shape_class is true
        assert extract_skeleton(gm.image_rgb, garment_class=true).shape_class is true


def test_the_photos_leg_gap_is_traced_once_per_question(monkeypatch: pytest.MonkeyPatch) -> None:
    # The class inference and the legs' parts ask the photo the same question (same frame,
    # same levels): the second answer is the first one's, not a second trace.
    import skeleton.pipeline as pipeline
    from skeleton.garment_frame import Frame2D

    traced: list[tuple[float, float, float]] = []

    def fake_probe(*_args: object, **_kwargs: object):  # type: ignore[no-untyped-def]
        def probe(frame: Frame2D, v_low: float, v_gap: float, v_max: float):  # type: ignore[no-untyped-def]
            traced.append((v_low, v_gap, v_max))
            return (0.0, v_low + 0.2)

        return probe

    monkeypatch.setattr(pipeline, "make_gap_probe", fake_probe)
    gm = generate_garment(GarmentClass.TROUSERS, np.random.default_rng(3))
    wm = pipeline._working_mask(gm.image_rgb, gm.mask, pipeline.SkeletonOptions())
    probe = pipeline._gap_probe(gm.image_rgb, wm)
    frame = Frame2D(np.array([50.0, 60.0]), np.array([0.0, -1.0]), 40.0)
    first = probe(frame, -0.4, 0.0, 0.3)
    assert probe(frame, -0.4, 0.0, 0.3) == first
    assert probe(frame.flipped(), -0.4, 0.0, 0.3) == first  # another question: traced
    assert probe(frame, -0.5, 0.0, 0.3) == (0.0, -0.3)
    assert len(traced) == 3


def _parts_xy(sk: SkeletonGraph) -> dict[str, np.ndarray]:
    return {n.part: np.array(n.xy) for n in sk.nodes if n.part}


@pytest.mark.parametrize("seed", range(6))
def test_a_short_sleeved_top_without_its_class_gets_the_parts_it_gets_with_it(seed: int) -> None:
    # The class is read from parts assigned as a long sleeve's; the parts are then assigned
    # as the class read (a short sleeve's ends and chest, the model, the photo's armpits).
    gm = generate_garment(
        GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(seed), variety="extended"
    )
    size = float(np.sqrt(np.count_nonzero(gm.mask)))
    given = extract_skeleton(gm.image_rgb, garment_class=GarmentClass.SHORT_SLEEVE_TOP)
    free = extract_skeleton(gm.image_rgb)
    assert free.garment_class is GarmentClass.SHORT_SLEEVE_TOP
    a, b = _parts_xy(given), _parts_xy(free)
    assert set(a) == set(b) == set(PARTS[GarmentClass.SHORT_SLEEVE_TOP])
    for part in a:
        assert float(np.hypot(*(a[part] - b[part]))) < 0.01 * size, part


@pytest.mark.parametrize("k", [14, 16, 21])
def test_a_short_sleeved_top_without_its_class_lies_the_way_up_it_lies_with_it(k: int) -> None:
    # Tops of tuning root 1000 that a long sleeve's outline model fits the other way up:
    # once the sleeves read short, the way up is settled again as a short sleeve's.
    from plans.proposal_eval import heldout_garment_rng

    cls = GarmentClass.SHORT_SLEEVE_TOP
    gm = generate_garment(cls, heldout_garment_rng(cls, k, seed=1000), variety="extended")
    given = extract_skeleton(gm.image_rgb, garment_class=cls)
    free = extract_skeleton(gm.image_rgb)
    assert free.garment_class is cls
    assert np.cos(free.frame.angle_rad - given.frame.angle_rad) > 0.99
    assert set(_parts_xy(free)) == set(_parts_xy(given))


def test_a_top_whose_parts_fail_as_the_class_read_keeps_the_parts_it_was_read_from(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import skeleton.pipeline as pipeline
    from skeleton.errors import SkeletonError

    gm = generate_garment(
        GarmentClass.SHORT_SLEEVE_TOP, np.random.default_rng(0), variety="extended"
    )
    real = pipeline.assign_parts
    calls: list[GarmentClass] = []

    def failing_second(g, mask, frame, garment_class, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(garment_class)
        if len(calls) == 2:
            g.remove_nodes_from(list(g.nodes)[:3])  # a failed assignment may leave g edited
            raise SkeletonError("no sleeves found")
        return real(g, mask, frame, garment_class, **kwargs)

    monkeypatch.setattr(pipeline, "assign_parts", failing_second)
    free = extract_skeleton(gm.image_rgb)
    assert calls[:2] == [GarmentClass.LONG_SLEEVE_TOP, GarmentClass.SHORT_SLEEVE_TOP]
    assert free.garment_class is GarmentClass.SHORT_SLEEVE_TOP
    assert set(_parts_xy(free)) == set(PARTS[GarmentClass.SHORT_SLEEVE_TOP])


def test_legs_or_a_skirt_whose_mask_shows_long_sleeves_along_the_body_are_a_long_sleeve() -> None:
    import cv2

    from skeleton.pipeline import _long_sleeves_along_body
    from tests.skeleton.test_armpits import ALONG_BODY_SLEEVE
    from tests.skeleton.top_masks import frame_and_run, top_mask

    # Both sleeves lie along the body with a gap beside it: no shape of legs or a skirt.
    along = top_mask(ALONG_BODY_SLEEVE, fill=None)
    frame, _, _ = frame_and_run(along, upright=True)
    for reading in (GarmentClass.SKIRT, GarmentClass.TROUSERS, GarmentClass.SHORTS):
        assert _long_sleeves_along_body(reading, along, frame) is GarmentClass.LONG_SLEEVE_TOP
    # A top's reading (its sleeves still to be read) and a plain skirt stand.
    assert _long_sleeves_along_body(None, along, frame) is None
    skirt = np.zeros((240, 320), np.uint8)
    cv2.fillPoly(skirt, [np.array([[120, 40], [200, 40], [250, 200], [70, 200]], np.int32)], 1)
    frame, _, _ = frame_and_run(skirt.astype(bool))
    assert _long_sleeves_along_body(GarmentClass.SKIRT, skirt.astype(bool), frame) is (
        GarmentClass.SKIRT
    )


def test_a_long_sleeved_top_whose_outline_reads_as_a_skirt_is_inferred_long_sleeved() -> None:
    # Extended generator, tuning root 1000, long-sleeved top #7: its sleeves lie along the
    # body and the outline fit calls the rectangle a skirt; the slits beside the body show.
    from plans.proposal_eval import heldout_garment_rng

    cls = GarmentClass.LONG_SLEEVE_TOP
    gm = generate_garment(cls, heldout_garment_rng(cls, 7, seed=1000), variety="extended")
    assert extract_skeleton(gm.image_rgb).garment_class is cls
