"""Canonical indices: the same part gets the same index whatever the pose, size and colour."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from skeleton.garment_classes import PARTS, GarmentClass
from skeleton.pipeline import extract_skeleton
from skeleton.synthetic import generate_garment


def _part_errors(cls: GarmentClass, **kw: object) -> list[float]:
    """Distance of canonical node k to the ground-truth part PARTS[cls][k], / garment size."""
    seed = int(kw.pop("seed"))  # type: ignore[call-overload]
    gm = generate_garment(cls, np.random.default_rng(seed), **kw)  # type: ignore[arg-type]
    sk = extract_skeleton(gm.image_rgb, mask=gm.mask, garment_class=cls)
    size = float(np.sqrt(gm.mask.sum()))
    out = []
    for k, part in enumerate(PARTS[cls]):
        assert sk.nodes[k].part == part
        gt = np.asarray(gm.parts_xy[part])
        out.append(float(np.hypot(*(np.asarray(sk.nodes[k].xy) - gt))) / size)
    return out


_SETTINGS = settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


@_SETTINGS
@given(
    cls=st.sampled_from(list(GarmentClass)),
    seed=st.integers(0, 10_000),
    deg=st.floats(-30, 30),
    cx=st.floats(0.4, 0.6),
    cy=st.floats(0.4, 0.6),
    size_scale=st.floats(0.8, 1.15),
)
def test_canonical_node_k_is_part_k_under_rotation_translation_and_scale(
    cls: GarmentClass, seed: int, deg: float, cx: float, cy: float, size_scale: float
) -> None:
    errors = _part_errors(
        cls, seed=seed, rotation_deg=deg, centre_xy=(640 * cx, 480 * cy), size_scale=size_scale
    )
    assert max(errors) <= 0.1, dict(zip(PARTS[cls], errors, strict=True))


@_SETTINGS
@given(
    cls=st.sampled_from(list(GarmentClass)),
    colour=st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255)),
    pattern=st.sampled_from(["plain", "stripes", "dots", "print"]),
)
def test_recolouring_does_not_change_the_indexing(
    cls: GarmentClass, colour: tuple[int, int, int], pattern: str
) -> None:
    # Same seed, same pose: only colour and pattern change, so the mask (given) is the same and
    # the skeleton must be identical node for node.
    a = generate_garment(cls, np.random.default_rng(7), rotation_deg=12.0)
    b = generate_garment(
        cls,
        np.random.default_rng(7),
        rotation_deg=12.0,
        colour_rgb=colour,
        pattern=pattern,  # type: ignore[arg-type]
    )
    sa = extract_skeleton(a.image_rgb, mask=a.mask, garment_class=cls)
    sb = extract_skeleton(b.image_rgb, mask=a.mask, garment_class=cls)
    assert [n.xy for n in sa.nodes] == [n.xy for n in sb.nodes]
    assert sa.adjacency().tolist() == sb.adjacency().tolist()


@pytest.mark.parametrize(
    ("cls", "min_rate"),
    [
        (GarmentClass.SHORT_SLEEVE_TOP, 0.95),
        (GarmentClass.LONG_SLEEVE_TOP, 0.95),
        (GarmentClass.SKIRT, 0.95),
        (GarmentClass.TROUSERS, 0.95),
        (GarmentClass.SHORTS, 0.95),
    ],
)
def test_every_semantic_part_has_a_node_within_ten_percent_of_the_garment_size(
    cls: GarmentClass, min_rate: float
) -> None:
    n = 30
    hits = 0
    for seed in range(1000, 1000 + n):
        gm = generate_garment(cls, np.random.default_rng(seed))
        sk = extract_skeleton(gm.image_rgb, mask=gm.mask, garment_class=cls)
        xy = np.array([nd.xy for nd in sk.nodes])
        size = np.sqrt(gm.mask.sum())
        hits += all(
            np.hypot(*(xy - np.asarray(p)).T).min() <= 0.1 * size for p in gm.parts_xy.values()
        )
    assert hits / n >= min_rate
