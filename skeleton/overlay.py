"""Drawing a :class:`~skeleton.graph.SkeletonGraph` on its image, for people to check it.

Used by ``foldtree skeleton IMAGE --overlay OUT.png`` and the benchmark's contact sheet. The
colours are chosen to stay visible on light and dark garments: outline in cyan, edges in
yellow with a dark border, canonical nodes red, extra nodes blue, each with its index.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from skeleton.errors import InputError
from skeleton.graph import SkeletonGraph

_OUTLINE = (0, 255, 255)
_EDGE = (255, 220, 0)
_CANONICAL = (230, 30, 30)
_EXTRA = (40, 90, 255)


def draw_overlay(
    image_rgb: np.ndarray, skeleton: SkeletonGraph, *, show_parts: bool = False
) -> np.ndarray:
    """An RGB copy of the image with the outline, edges and numbered nodes drawn on it.

    Line widths and font scale grow with the image so the drawing reads the same at 400 px and
    at 1280 px.
    """
    out = np.ascontiguousarray(image_rgb[..., :3].copy())
    h, w = out.shape[:2]
    s = max(h, w) / 640.0
    thick = max(1, round(2 * s))
    if skeleton.outline_xy:
        pts = np.rint(np.asarray(skeleton.outline_xy)).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], True, _OUTLINE, thick, cv2.LINE_AA)
    for e in skeleton.edges:
        pts = np.rint(np.asarray(e.path_xy)).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], False, (0, 0, 0), thick + 2, cv2.LINE_AA)
        cv2.polylines(out, [pts], False, _EDGE, thick, cv2.LINE_AA)
    radius = max(3, round(6 * s))
    font = 0.45 * s + 0.15
    for nd in skeleton.nodes:
        c = (round(nd.xy[0]), round(nd.xy[1]))
        colour = _CANONICAL if nd.part is not None else _EXTRA
        cv2.circle(out, c, radius + 1, (0, 0, 0), -1, cv2.LINE_AA)
        cv2.circle(out, c, radius, colour, -1, cv2.LINE_AA)
        label = str(nd.id) + (f" {nd.part}" if show_parts and nd.part else "")
        org = (c[0] + radius + 2, c[1] - radius)
        cv2.putText(out, label, org, cv2.FONT_HERSHEY_SIMPLEX, font, (0, 0, 0), thick + 2)
        cv2.putText(out, label, org, cv2.FONT_HERSHEY_SIMPLEX, font, (255, 255, 255), thick)
    if skeleton.garment_class is not None:
        cv2.putText(
            out, skeleton.garment_class.value, (5, round(20 * s)),
            cv2.FONT_HERSHEY_SIMPLEX, font, (0, 0, 0), thick + 2,
        )  # fmt: skip
        cv2.putText(
            out, skeleton.garment_class.value, (5, round(20 * s)),
            cv2.FONT_HERSHEY_SIMPLEX, font, (255, 255, 255), thick,
        )  # fmt: skip
    return out


_ARROW = (40, 255, 60)
_ARROW_FLAGGED = (255, 140, 0)


@dataclass(frozen=True)
class Arrow:
    """A pick -> place arrow [px] with its label (e.g. step, lift height, confidence);
    ``flagged`` draws it in the warning colour (a proposal the operator should check)."""

    start_xy: tuple[float, float]
    end_xy: tuple[float, float]
    label: str
    flagged: bool = False


def draw_arrows(image_rgb: np.ndarray, arrows: Sequence[Arrow], *, title: str = "") -> np.ndarray:
    """An RGB copy of ``image_rgb`` with arrows (green, orange when flagged), each label
    beside its arrow's middle, and ``title`` at the bottom left.

    Why here and generic: the skeleton package draws; what an arrow means (a plan's action)
    belongs to the layers above, which build the arrows."""
    out = np.ascontiguousarray(image_rgb[..., :3].copy())
    h, w = out.shape[:2]
    s = max(h, w) / 640.0
    thick = max(1, round(2 * s))
    font = 0.45 * s + 0.15
    for a in arrows:
        p = (round(a.start_xy[0]), round(a.start_xy[1]))
        q = (round(a.end_xy[0]), round(a.end_xy[1]))
        colour = _ARROW_FLAGGED if a.flagged else _ARROW
        cv2.arrowedLine(out, p, q, (0, 0, 0), thick + 3, cv2.LINE_AA, tipLength=0.08)
        cv2.arrowedLine(out, p, q, colour, thick + 1, cv2.LINE_AA, tipLength=0.08)
        cv2.circle(out, p, max(3, round(5 * s)), colour, -1, cv2.LINE_AA)
        # The label beside the arrow's middle, kept inside the image.
        (tw, th), _ = cv2.getTextSize(a.label, cv2.FONT_HERSHEY_SIMPLEX, font, thick + 2)
        x = min(max((p[0] + q[0]) // 2 + round(6 * s), 2), max(w - tw - 2, 2))
        y = min(max((p[1] + q[1]) // 2, th + 2), max(h - round(30 * s), th + 2))
        _text(out, a.label, (x, y), font, thick, colour)
    if title:
        _text(out, title, (5, h - round(8 * s)), font, thick, (255, 255, 255))
    return out


def _text(
    out: np.ndarray,
    text: str,
    org: tuple[int, int],
    font: float,
    thick: int,
    colour: tuple[int, int, int],
) -> None:
    cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, font, (0, 0, 0), thick + 2, cv2.LINE_AA)
    cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, font, colour, thick, cv2.LINE_AA)


def contact_sheet(
    images_rgb: Sequence[np.ndarray], *, tile_px: int = 240, columns: int = 8
) -> np.ndarray:
    """Tile images (each letter-boxed into ``tile_px`` squares) into one RGB sheet."""
    if not images_rgb:
        raise InputError("contact_sheet needs at least one image")
    tiles = []
    for img in images_rgb:
        h, w = img.shape[:2]
        f = tile_px / max(h, w)
        small = cv2.resize(img, (max(1, round(w * f)), max(1, round(h * f))))
        tile = np.zeros((tile_px, tile_px, 3), dtype=np.uint8)
        tile[: small.shape[0], : small.shape[1]] = small
        tiles.append(tile)
    while len(tiles) % columns:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i : i + columns]) for i in range(0, len(tiles), columns)]
    return np.vstack(rows)


def write_png(path: str | os.PathLike[str], image_rgb: np.ndarray) -> None:
    """Write an RGB image atomically (temp file in the same folder, fsync, rename)."""
    p = Path(path)
    if not p.parent.is_dir():
        raise InputError(f"{path}: folder {p.parent} does not exist")
    ok, buf = cv2.imencode(p.suffix or ".png", cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise InputError(f"{path}: cannot encode an image with suffix {p.suffix!r}")
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(buf.tobytes())
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
