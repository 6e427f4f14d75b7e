"""Image -> canonically indexed :class:`~skeleton.graph.SkeletonGraph` (the paper's section III-A).

Stages, all but the first and last at a small working resolution (longest side
``max_side_px``) because a garment's skeleton is a coarse structure and thinning cost grows
with the number of pixels peeled (see :mod:`skeleton.thinning`):

1. mask: :func:`skeleton.segmentation.segment_garment_coverage` (at ``segment_side_px``,
   twice the working resolution by default; its coverage, not only its mask, is reduced, so
   that a leg gap narrower than a working pixel stays visible to the crotch search), or the
   caller's mask; cropped to the garment's box and reduced
   (:func:`skeleton.thinning.crop_and_downscale` / ``crop_and_downscale_coverage``); the
   largest blob is kept, found at the working resolution (:func:`_reduce`);
2. Lee thinning (:func:`skeleton.thinning.thin_lee`);
3. pixel graph, spur pruning relative to the garment's size, contraction of junctions that are
   a few pixels apart (:mod:`skeleton.pixel_graph`);
4. branch ends extended to the outline (:mod:`skeleton.extension`);
5. garment frame (:mod:`skeleton.garment_frame`, turned by :mod:`skeleton.frame_orientation`),
   class (given or inferred: :mod:`skeleton.class_inference`) and the semantic parts, adding end
   nodes at neck, hem and waist where the skeleton has none, then canonical ordering
   (:mod:`skeleton.canonical`);
6. coordinates mapped back to full resolution [px] (x right, y down).

Every stage after the first works on the small working mask only. ``benchmarks/skeleton.py``
prints the CPU ms per image and per stage (:func:`extract_skeleton_timed`) beside the plain
reference; at 640x480 on one core segmentation takes most of the time, the stages after it
about 1.5 ms. Those work on arrays of a few hundred values, where numpy's per-call overhead
(~1-2 us) outweighs the arithmetic, so their small steps are compiled kernels
(:mod:`skeleton.polyline`, :mod:`skeleton.garment_measures`, ...) that keep numpy's exact
floating-point results: the skeleton does not change with them.
"""

from __future__ import annotations

import functools
import itertools
import logging
import math
import os
import time
from collections.abc import Callable, Hashable, Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import networkx as nx
import numpy as np

from skeleton.canonical import assign_parts, canonical_order
from skeleton.class_inference import (
    infer_coarse_class,
    infer_garment_class,
    neck_dip_from_uv,
    notch_aspect,
    outline_uv,
    sleeve_protrusion_of_parts,
    sleeve_reach_of_parts,
    top_class,
)
from skeleton.class_model import model_reading, model_shape_class, sleeves_by_model
from skeleton.errors import InputError, SegmentationError, SkeletonError
from skeleton.extension import extend_ends_to_outline
from skeleton.frame_orientation import (
    orient_frame,
    skirt_way_from_outline,
    top_shallow_neckline_below,
)
from skeleton.garment_axis import cloth_axis
from skeleton.garment_classes import PARTS, TOP_CLASSES, GarmentClass, garment_family
from skeleton.garment_frame import Frame2D, boundary_points, estimate_frame, mask_points
from skeleton.graph import XY, GarmentFrame, SkeletonEdge, SkeletonGraph, SkeletonNode
from skeleton.hem_notch import shows_two_hems
from skeleton.leg_gap import make_gap_probe
from skeleton.leg_parts import GapProbe
from skeleton.mask_ops import cc_stats8, fill_holes, largest_component, settle_coverage
from skeleton.outline_model import CLASS_CHECK_TOLERANCE, CLASSES, OutlineFit, fit_outline
from skeleton.photo_gap_check import (
    is_legs_or_skirt_dispute,
    legs_by_gap_share,
    photo_class_check,
    photo_confirms,
    photo_gap_share,
)
from skeleton.pixel_graph import (
    add_along_nodes,
    contract_short_edges,
    edge_list,
    keep_largest_component,
    oriented_path,
    prune_spurs,
    skeleton_to_graph,
)
from skeleton.png_decode import decode_png_rgb
from skeleton.polyline import polyline_lengths
from skeleton.skirt_parts import skirt_axis
from skeleton.thinning import (
    crop_and_downscale,
    crop_and_downscale_coverage,
    lowres_to_fullres,
    thin_lee,
)
from skeleton.top_by_neckline import shows_top_by_neckline
from skeleton.top_parts import RULE_XY, shows_hanging_sleeves, shows_sleeves_along_body
from skeleton.waistband import waistband_end

#: A straight skirt's fit overrules its waistband from this orientation margin on
#: (:func:`_straight_skirt_upside_down`; the legs' LEGGED_ORIENTATION_OVERRIDE_MARGIN, a cue
#: as weak). Tuning roots 1000-3000: of the 5 bands read where the outline could not decide,
#: 4 were right; the fit was right on all 5, and its margin reached 0.3 on the wrong one only.
WAISTBAND_FIT_MARGIN = 0.3
#: A top whose bottom end dips like a shallow neckline, which does not turn it on its own
#: (:func:`skeleton.frame_orientation.top_shallow_neckline_below`), is turned when the
#: outline's fit says so from this margin on (the legs' margin, for a cue as weak). Tuning
#: extended roots 1000-3000 and 20000-20002, long sleeves: of the 7 tops left upside down,
#: 4 had such a dip and a fit saying "turned" at 0.33-0.65; no upright top had both.
SHALLOW_NECKLINE_FIT_MARGIN = 0.3
#: Fewer garment pixels than this at the working resolution is "no garment".
MIN_MASK_PX_LOWRES = 60


_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SkeletonOptions:
    """Options of :func:`extract_skeleton` (fractions are of the garment size sqrt(area)).

    Parameters
    ----------
    max_side_px : int
        Longest image side of the working resolution [px] (16..1024).
    min_branch_frac : float
        Spurs (end branches) shorter than this fraction of the size are pruned (0..0.5).
    merge_junction_frac : float
        Junctions closer than this (along the skeleton) become one (0..0.5).
    direction_frac : float
        Arc length over which an end branch's direction is measured for the extension.
    retract_frac : float
        Before extending, an end branch is cut back by this much: Lee's skeleton forks
        towards the two corners of an opening and the surviving fork points at a corner; cut
        back to the centre line, the extension follows the branch's axis to the middle of the
        opening (the sleeve or leg end).
    extend_ends : bool
        Extend branch ends to the outline.
    along_spacing_frac : float or None
        If set, extra ``along`` nodes are spaced this far apart on long edges (0.02..1).
    outline_tolerance_px : float
        Douglas-Peucker tolerance of the reported outline, at working resolution [px].
    segment_side_px : int or None
        Longest image side [px] at which the image is segmented when no mask is given
        (32..1024); ``None`` = ``2 * max_side_px``. The segmentation's cost grows with its
        pixel count and it is the slowest stage, but at ``max_side_px`` the garment's box
        keeps too few pixels across a sleeve on real photos (t-shirt structure 9/12 photos
        at 128 px, 11/12 at 256 px); the box, cropped from it, is reduced to ``max_side_px``.
    outline_fit : bool
        Settle the class and the way up by the parametric outline model as well
        (:mod:`skeleton.outline_model`).
    second_look : bool
        When the segmentation's mask fits no garment model (or it finds nothing), segment
        again by GrabCut and keep the mask that fits better (:mod:`skeleton.second_look`).
    """

    max_side_px: int = 112
    min_branch_frac: float = 0.12
    merge_junction_frac: float = 0.08
    direction_frac: float = 0.15
    retract_frac: float = 0.08
    extend_ends: bool = True
    along_spacing_frac: float | None = None
    outline_tolerance_px: float = 0.75
    segment_side_px: int | None = None
    outline_fit: bool = False
    second_look: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.max_side_px, int) or not 16 <= self.max_side_px <= 1024:
            raise InputError(f"max_side_px must be an int in 16..1024, got {self.max_side_px!r}")
        for name, lo, hi in (
            ("min_branch_frac", 0.0, 0.5),
            ("merge_junction_frac", 0.0, 0.5),
            ("direction_frac", 0.005, 0.5),
            ("retract_frac", 0.0, 0.3),
            ("outline_tolerance_px", 0.0, 10.0),
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and lo <= value <= hi):
                raise InputError(f"{name} must be a number in [{lo}, {hi}], got {value!r}")
        if self.segment_side_px is not None and not (
            isinstance(self.segment_side_px, int) and 32 <= self.segment_side_px <= 1024
        ):
            raise InputError(
                f"segment_side_px must be None or an int in 32..1024, got {self.segment_side_px!r}"
            )
        for flag in ("outline_fit", "second_look", "extend_ends"):
            if not isinstance(getattr(self, flag), bool):
                raise InputError(f"{flag} must be a bool, got {getattr(self, flag)!r}")
        if self.along_spacing_frac is not None and not (
            isinstance(self.along_spacing_frac, int | float)
            and 0.02 <= self.along_spacing_frac <= 1
        ):
            raise InputError(
                f"along_spacing_frac must be None or in [0.02, 1], got {self.along_spacing_frac!r}"
            )


def load_image(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an image file as an (H, W, 3) uint8 RGB array.

    Raises
    ------
    InputError
        Naming the file, when it does not exist, is not a file, or cannot be decoded.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{path}: no such file")
    if not p.is_file():
        raise InputError(f"{path}: is not a file")
    data = p.read_bytes()
    # Plain PNGs (the common case) decode in half the time of OpenCV's decoder, to the
    # same pixels (:mod:`skeleton.png_decode`); OpenCV takes everything else.
    rgb = decode_png_rgb(data)
    if rgb is not None:
        return rgb
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR) if data else None
    if img is None:
        raise InputError(f"{path}: not an image (cannot decode it as PNG/JPEG/...)")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


@dataclass(frozen=True)
class WorkingMask:
    """The garment at the working resolution (longest side of its box ``max_side_px``).

    Attributes
    ----------
    mask : (h, w) bool array
        Pixels at least half covered by the garment, one blob, holes filled.
    strict : (h, w) bool array
        Pixels at least 90 % covered (a narrow gap between two legs stays open).
    coverage : (h, w) uint8 array
        Garment coverage per pixel (255 = fully covered; 0 outside ``mask``).
    scale : float
        Working / full resolution.
    offset_xy : (float, float)
        Full-resolution position [px] of the working crop's top-left pixel corner.
    area_px : int
        Garment area at full resolution [px].
    """

    mask: np.ndarray
    strict: np.ndarray
    coverage: np.ndarray
    scale: float
    offset_xy: tuple[float, float]
    area_px: int


def _reduce(
    src: np.ndarray, max_side_px: int, *, coverage: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float, tuple[int, int], int | None]:
    """Crop ``src`` (bool) to its box and reduce it; keep the largest blob at low resolution.

    Strategy: the largest-blob step runs on the small image (a connected-components pass
    over a full-resolution mask costs as much as the rest of the pipeline). Only when other
    blobs made the box clearly larger than the kept blob's is the crop redone from the
    largest blob at the source resolution, so that the garment keeps its working resolution.

    Returns ``(coverage, kept, scale, offset, src_px)``; ``src_px`` is the kept blob's pixel
    count at the source resolution when it is known exactly (else ``None``).
    """
    src_cov = coverage

    def reduce(m: np.ndarray) -> tuple[np.ndarray, float, tuple[int, int]]:
        if src_cov is None:
            return crop_and_downscale(m, max_side_px=max_side_px)
        return crop_and_downscale_coverage(
            np.where(m, src_cov, np.minimum(src_cov, 127)), max_side_px=max_side_px
        )

    coverage, scale, offset = (
        crop_and_downscale(src, max_side_px=max_side_px)
        if src_cov is None
        else crop_and_downscale_coverage(src_cov, max_side_px=max_side_px)
    )
    low = (coverage >= 128).astype(np.uint8)
    n, labels, stats, _ = cc_stats8(low)
    if n <= 2:
        return coverage, low > 0, scale, offset, int(np.count_nonzero(src))
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    box = max(int(stats[best, cv2.CC_STAT_WIDTH]), int(stats[best, cv2.CC_STAT_HEIGHT]))
    if box < 0.8 * max(low.shape):
        blob = largest_component(src)
        coverage, scale, offset = reduce(blob)
        low = (coverage >= 128).astype(np.uint8)
        return coverage, largest_component(low), scale, offset, int(np.count_nonzero(blob))
    return coverage, labels == best, scale, offset, None


def _working_mask(image_rgb: np.ndarray, mask: np.ndarray, options: SkeletonOptions) -> WorkingMask:
    """The garment's :class:`WorkingMask` from the caller's mask (segmentation:
    :func:`_segmented`)."""
    if mask.shape[:2] != image_rgb.shape[:2]:
        raise InputError(
            f"mask shape {mask.shape[:2]} does not match image shape {image_rgb.shape[:2]}"
        )
    full = np.asarray(mask)
    if full.dtype != np.bool_:
        full = full > 0
    coverage, kept, scale, (ox, oy), full_px = _reduce(full, options.max_side_px)
    return _settled(coverage, kept, float(scale), (float(ox), float(oy)), full_px)


def _segment_side_px(options: SkeletonOptions) -> int:
    """The longest side of the segmentation's grid [px]."""
    return options.segment_side_px or min(2 * options.max_side_px, 1024)


#: An outline whose best model sample (of the given class, or of any class) leaves more
#: than this ``1 - Dice`` fits no garment: the mask is doubtful and the image gets a second
#: look. On generated garments (tuning root 1000, 200 garments of the extended variety)
#: masks within 0.037 were all but one above 0.92 IoU with the truth, and every mask beyond
#: 0.045 was below 0.9 (a piece of the garment, or the garment and some surface).
DOUBTFUL_OUTLINE_RESIDUAL = 0.045
#: The second look's mask replaces the first only when its misfit is below this share of
#: the first's: a real garment's outline often fits the models a little worse than a
#: generated one (trousers photos at 0.05-0.10 with right masks), and GrabCut's coarser mask
#: then fits a few percent better without being better (it fills a narrow leg gap).
SECOND_LOOK_GAIN = 0.6
#: Under a given class, a first mask whose outline another class's model fits within this
#: ``1 - Dice`` (well inside :data:`DOUBTFUL_OUTLINE_RESIDUAL`) was a garment already: the
#: second look it got because the given class fits it badly makes a mask that fits the
#: given class, and the plans' class check reads the first mask's class instead
#: (:func:`_segmented`). Extended tuning roots 1000-3000, garments the trousers, shorts and
#: skirt plans accepted: 0.015 / 0.02 / 0.025 / 0.03 rejected 14 / 16 / 18 / 20 of the other
#: classes' (trousers and skirts under the shorts plan 11-12), each for 1 own pair of
#: trousers (its first mask had lost the legs' lower half); 0.035 also 1 own shorts, 1 skirt.
FIRST_MASK_CLEAR_FIT = 0.03


def _segmented(
    image_rgb: np.ndarray, garment_class: GarmentClass | None, options: SkeletonOptions
) -> tuple[WorkingMask, Frame2D, OutlineFit, GarmentClass | None]:
    """The garment's :class:`WorkingMask` by segmentation, its free frame and outline fit,
    and the class of a replaced first mask that fit another class clearly.

    A mask that fits no garment model (:data:`DOUBTFUL_OUTLINE_RESIDUAL`), or none at all,
    gets a second look (:mod:`skeleton.second_look`); the mask whose outline fits better is
    kept, so a right first mask stays whatever the second look makes of the image. "Fits" is
    judged by the given class's model: under a plan, a first mask that fits another class
    clearly (:data:`FIRST_MASK_CLEAR_FIT`) gets a second look too, which then finds a
    coarser mask shaped like the given class (GrabCut fills a leg gap: trousers become
    shorts). When that mask replaces the first, the first's best class is returned for the
    class check; else ``None``.
    """
    from skeleton.segmentation import segment_garment_coverage

    side = _segment_side_px(options)
    first_cov: np.ndarray | None = None
    first: tuple[WorkingMask, Frame2D, OutlineFit] | None = None
    failure: SegmentationError | None = None
    try:
        first_cov, seg_scale = segment_garment_coverage(image_rgb, max_side_px=side)
        first = _fitted(_working_mask_of_coverage(first_cov, seg_scale, options))
    except SegmentationError as exc:
        failure = exc
    if not options.second_look or (
        first is not None and _misfit(first[2], garment_class) <= DOUBTFUL_OUTLINE_RESIDUAL
    ):
        if first is None:
            raise failure or SegmentationError("no garment found")
        return (*first, None)
    # The bar a second look must pass: a clear gain over the first mask, then the best yet;
    # without a first mask, the look of a garment (a surface alone must stay "no garment").
    bar = (
        DOUBTFUL_OUTLINE_RESIDUAL
        if first is None
        else SECOND_LOOK_GAIN * _misfit(first[2], garment_class)
    )
    best = first
    for second in _second_looks(image_rgb, first_cov, side, options):
        misfit = _misfit(second[2], garment_class)
        if misfit < bar:
            _log.debug("second look: GrabCut's mask fits the garment models better")
            best, bar = second, misfit
        if misfit <= DOUBTFUL_OUTLINE_RESIDUAL:
            break
    if best is None:
        raise failure or SegmentationError("no garment found")
    first_class = None
    if first is not None and best is not first:
        clear = first[2].best_class()
        if clear is not garment_class and first[2].class_residual(clear) <= FIRST_MASK_CLEAR_FIT:
            first_class = clear
    return (*best, first_class)


def _second_looks(
    image_rgb: np.ndarray,
    first_cov: np.ndarray | None,
    side: int,
    options: SkeletonOptions,
) -> Iterator[tuple[WorkingMask, Frame2D, OutlineFit]]:
    """GrabCut's masks, fitted: seeded by the first mask (when there is one), then by the
    whole image inside its frame (when the first mask misled it), then, when there was no
    first mask, on the image's texture (:func:`skeleton.second_look.texture_image`), lazily:
    the caller stops at the first that fits."""
    from skeleton.second_look import grabcut_coverage

    seeds = [first_cov, None] if first_cov is not None else [None]
    # Colour first (seeded by the first mask, then anywhere inside the frame). Texture only
    # when the first segmentation found nothing at all: a garment of the surface's colours
    # told apart only by a weave or print finer than the segmentation's grid. Where colour
    # found a garment, texture finds it with the surface's own grain (denim on a tiled
    # floor took the floor with it on a tuning photo).
    looks = [(seed, False) for seed in seeds]
    if first_cov is None:
        looks.append((None, True))
    for seed, texture in looks:
        found = grabcut_coverage(image_rgb, seed, max_side_px=side, texture=texture)
        if found is None:
            continue
        try:
            yield _fitted(_working_mask_of_coverage(*found, options))
        except SegmentationError:
            continue


def _fitted(wm: WorkingMask) -> tuple[WorkingMask, Frame2D, OutlineFit]:
    """``wm``, its free frame and its outline fit."""
    frame = estimate_frame(wm.mask)
    return wm, frame, fit_outline(wm.coverage, frame)


def _misfit(fit: OutlineFit, garment_class: GarmentClass | None) -> float:
    """How badly the outline fits a garment: the given class's model, or the best class's."""
    if garment_class is not None:
        return fit.class_residual(garment_class)
    return fit.class_residual(fit.best_class())


def _working_mask_of_coverage(
    seg_cov: np.ndarray, seg_scale: float, options: SkeletonOptions
) -> WorkingMask:
    """The :class:`WorkingMask` of a segmentation's coverage on its grid (``seg_scale``:
    that grid / full resolution)."""
    coverage, kept, crop_scale, (ox, oy), seg_px = _reduce(
        seg_cov >= 128, options.max_side_px, coverage=seg_cov
    )
    scale = crop_scale * seg_scale
    # Crop offset (in segmentation pixels) -> full-resolution pixel corner.
    offset = (ox / seg_scale, oy / seg_scale)
    area = None if seg_px is None else round(seg_px / (seg_scale * seg_scale))
    return _settled(coverage, kept, float(scale), offset, area)


def _settled(
    coverage: np.ndarray,
    kept: np.ndarray,
    scale: float,
    offset: tuple[float, float],
    area: int | None,
) -> WorkingMask:
    """The :class:`WorkingMask` of a reduced coverage and its kept blob; ``area``: the
    garment's full-resolution pixel count when it is known exactly, else it is read from
    the coverage."""
    if area is None:
        area = round(float(coverage[kept].sum()) / (255.0 * scale * scale))
    # A hole makes a ring in the skeleton: the background not connected to the outside
    # becomes garment.
    mask_low = fill_holes(kept).view(np.bool_)
    n_low = int(np.count_nonzero(mask_low))
    if n_low < MIN_MASK_PX_LOWRES:
        raise SegmentationError(
            "no garment found: the garment mask is empty or tiny "
            f"({n_low} px at the working resolution)"
        )
    # Partly covered pixels keep their coverage (the crotch search reads a narrow leg gap
    # from them); filled holes count as covered, other blobs as background.
    # Holes of the strict mask are shading inside the garment, not a gap (a gap reaches
    # the outside): the strict mask is filled too.
    cov, strict = settle_coverage(coverage, kept, mask_low, 230)
    return WorkingMask(
        mask=mask_low,
        strict=strict,
        coverage=cov,
        scale=float(scale),
        offset_xy=offset,
        area_px=int(area),
    )


def _outline(
    mask_low: np.ndarray, scale: float, offset: tuple[float, float], tol: float
) -> tuple[tuple[float, float], ...]:
    contours, _ = cv2.findContours(
        mask_low.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
    )
    if not contours:
        return ()
    c = contours[0] if len(contours) == 1 else max(contours, key=cv2.contourArea)
    if tol > 0:
        c = cv2.approxPolyDP(c, tol, True)
    pts = lowres_to_fullres(c[:, 0, :].astype(float), scale, offset)
    return tuple(zip(*pts.T.tolist(), strict=True))


def _skeleton_graph(
    g: nx.MultiGraph,
    order: list[Hashable],
    parts: dict[str, Hashable],
    frame: Frame2D,
    cls: GarmentClass,
    wm: WorkingMask,
    image_size: tuple[int, int],
    opts: SkeletonOptions,
) -> SkeletonGraph:
    """Stage 6: the working-resolution graph as a full-resolution :class:`SkeletonGraph`
    (node ids in canonical ``order``)."""
    scale, offset = wm.scale, wm.offset_xy
    new_id = {v: i for i, v in enumerate(order)}
    part_of = {v: p for p, v in parts.items()}
    node_xy = lowres_to_fullres(
        np.array([g.nodes[v]["xy"] for v in order], dtype=float), scale, offset
    )
    nodes = []
    for i, v in enumerate(order):
        kind = g.nodes[v]["kind"]
        if kind not in ("end", "junction", "along"):
            kind = "junction"
        nodes.append(
            SkeletonNode(
                id=i,
                xy=(float(node_xy[i, 0]), float(node_xy[i, 1])),
                kind=kind,
                part=part_of.get(v),
            )
        )
    # All edge paths mapped, measured and converted to tuples at once (one numpy call each
    # instead of several per edge: the paths are short, so the calls' overhead dominates).
    ends = []
    oriented = []
    for a, b, _k, d in edge_list(g):
        u, v = (a, b) if new_id[a] <= new_id[b] else (b, a)
        ends.append((new_id[u], new_id[v]))
        oriented.append(oriented_path(d, u))
    edges = []
    if oriented:
        bounds = list(itertools.accumulate((len(p) for p in oriented), initial=0))
        full = lowres_to_fullres(np.concatenate(oriented), scale, offset)
        # The same sums as SkeletonEdge.from_path, so a JSON round trip is exact.
        lengths = polyline_lengths(full, np.array(bounds)).tolist()
        # (x, y) tuples of Python floats; zipping the two columns' lists builds them about
        # twice as fast as tuple() of each row's list.
        rows = list(zip(*full.T.tolist(), strict=True))
        for k, (iu, iv) in enumerate(ends):
            path_xy = tuple(rows[bounds[k] : bounds[k + 1]])
            edges.append(SkeletonEdge(iu, iv, path_xy, lengths[k]))
    edges.sort(key=lambda e: (e.u, e.v, e.length_px))

    origin_full = lowres_to_fullres(frame.origin, scale, offset)
    result = SkeletonGraph(
        image_size=image_size,
        nodes=tuple(nodes),
        edges=tuple(edges),
        mask_area_px=wm.area_px,
        frame=GarmentFrame(
            origin_xy=(float(origin_full[0]), float(origin_full[1])),
            angle_rad=frame.angle_rad,
            size_px=math.sqrt(wm.area_px),
        ),
        garment_class=cls,
        outline_xy=_outline(wm.mask, scale, offset, opts.outline_tolerance_px),
    )
    return result


def _no_lap(_stage: str) -> None:
    """A :data:`Lap` that times nothing."""


#: ``lap(stage)``: called at the end of each piece of work with the name of the stage (of
#: :data:`STAGES`) that the work since the previous call belongs to.
Lap = Callable[[str], None]


def build_graph(
    mask_low: np.ndarray,
    options: SkeletonOptions,
    *,
    lap: Lap = _no_lap,
    frame: Frame2D | None = None,
) -> tuple[nx.MultiGraph, Frame2D]:
    """Stages 2-4 on a working-resolution mask: the pruned, extended skeleton graph and the
    class-agnostic garment frame (the ``thin``, ``graph``, ``frame`` and ``extend`` stages
    of :func:`extract_skeleton_timed`, which reports them through ``lap``); ``frame``: the
    mask's :func:`~skeleton.garment_frame.estimate_frame` when the caller has it already."""
    skel = thin_lee(mask_low)
    lap("thin")
    g = skeleton_to_graph(skel)
    keep_largest_component(g)
    lap("graph")
    if frame is None:
        frame = estimate_frame(mask_low)
    lap("frame")
    prune_spurs(g, min_branch_px=options.min_branch_frac * frame.size)
    contract_short_edges(g, max_edge_px=options.merge_junction_frac * frame.size)
    lap("graph")
    if options.extend_ends:
        extend_ends_to_outline(
            g,
            mask_low,
            direction_px=options.direction_frac * frame.size,
            retract_px=options.retract_frac * frame.size,
        )
    lap("extend")
    return g, frame


def outline_fit_of_image(
    image_rgb: np.ndarray, *, mask: np.ndarray | None = None, options: SkeletonOptions | None = None
) -> OutlineFit:
    """The outline fit :func:`extract_skeleton` reads the image's class and way up with (the
    working mask in its class-agnostic frame). Why public: the learned read-out of the fit
    (:mod:`skeleton.class_model`) is trained on exactly what the pipeline sees."""
    opts = options or SkeletonOptions()
    img = np.asarray(image_rgb)
    if mask is None:
        return _segmented(img, None, opts)[2]
    wm = _working_mask(img, mask, opts)
    return fit_outline(wm.coverage, estimate_frame(wm.mask))


def extract_skeleton(
    image_rgb: np.ndarray,
    *,
    mask: np.ndarray | None = None,
    garment_class: GarmentClass | None = None,
    options: SkeletonOptions | None = None,
) -> SkeletonGraph:
    """The canonically indexed skeleton of the garment in an image.

    Parameters
    ----------
    image_rgb : (H, W, 3) uint8 array
        The photo (RGB).
    mask : (H, W) array, optional
        The caller's garment mask (non-zero = garment); segmentation is skipped.
    garment_class : GarmentClass, optional
        When omitted the class is inferred (rule in :mod:`skeleton.class_inference`).
    options : SkeletonOptions, optional

    Returns
    -------
    SkeletonGraph
        Node ids are canonical: ``0..len(PARTS[cls])-1`` are the parts of the class in
        ``PARTS`` order (with ``part`` set), extra nodes follow. Coordinates [px] at full
        resolution, x right, y down.

    Raises
    ------
    InputError
        The image or mask is malformed.
    SegmentationError
        No garment found in the image.
    SkeletonError
        The skeleton could not be indexed (e.g. a blob without branches as a top).
    """
    return extract_skeleton_timed(
        image_rgb, mask=mask, garment_class=garment_class, options=options
    )[0]


#: Stage names reported by :func:`extract_skeleton_timed`, in pipeline order.
STAGES = ("mask", "thin", "graph", "frame", "extend", "parts", "output")


def extract_skeleton_timed(
    image_rgb: np.ndarray,
    *,
    mask: np.ndarray | None = None,
    garment_class: GarmentClass | None = None,
    options: SkeletonOptions | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> tuple[SkeletonGraph, dict[str, float]]:
    """:func:`extract_skeleton` and the time spent in each stage of :data:`STAGES` [ms].

    ``mask``: segmentation (or reducing the caller's mask) to the working mask; ``thin``:
    Lee thinning; ``graph``: pixel graph, spur pruning, junction merging; ``frame``: garment
    frame; ``extend``: branch ends to the outline; ``parts``: class, orientation, semantic
    parts, canonical order; ``output``: the full-resolution :class:`SkeletonGraph`.
    ``clock`` returns seconds; ``time.process_time`` measures CPU time, which other
    processes on a shared machine do not inflate.
    """
    times: dict[str, float] = {}
    t0 = clock()

    def lap(stage: str) -> None:
        nonlocal t0
        t1 = clock()
        times[stage] = times.get(stage, 0.0) + (t1 - t0) * 1000.0
        t0 = t1

    opts = options or SkeletonOptions()
    img = np.asarray(image_rgb)
    from skeleton.segmentation import MIN_IMAGE_SIDE_PX as side

    if img.ndim != 3 or img.shape[2] != 3 or img.shape[0] < side or img.shape[1] < side:
        raise InputError(
            f"expected an (H, W, 3) RGB image of at least {side}x{side} px, got {img.shape}"
        )
    h, w = img.shape[:2]
    first_class = None
    if mask is None:
        wm, seg_frame, seg_fit, first_class = _segmented(img, garment_class, opts)
    else:
        wm, seg_frame, seg_fit = _working_mask(img, mask, opts), None, None
    lap("mask")
    g, free_frame = build_graph(wm.mask, opts, lap=lap, frame=seg_frame)
    fit = seg_fit or fit_outline(wm.coverage, free_frame)
    if (garment_class is None or garment_class in _LEGS_AND_SKIRT) and not opts.outline_fit:
        # A rectangle's axis from the seams across its ends (skeleton.garment_axis).
        axis = cloth_axis(
            img, wm.mask, wm.coverage, free_frame, scale=wm.scale, offset_xy=wm.offset_xy
        )
        if axis is not free_frame:
            free_frame, fit = axis, fit_outline(wm.coverage, axis)
    if garment_class is GarmentClass.SKIRT and not opts.outline_fit:
        free_frame, fit = skirt_axis(wm.coverage, free_frame, fit)
    cls, frame, parts, shape_cls = _class_and_parts(
        g,
        wm,
        free_frame,
        img,
        garment_class=garment_class,
        photo_probe=mask is None,
        fit=fit,
        settle_by_fit=opts.outline_fit,
    )
    if garment_class in _LEGS_AND_SKIRT and not opts.outline_fit:
        shape_cls = model_shape_class(fit, given=garment_class, seen=shape_cls)
        # The second look made the mask fit the plan's class; the first mask showed another.
        shape_cls = first_class or shape_cls
    residual = fit.class_residual(cls)
    turned_over = bool(frame.up @ free_frame.up < 0)
    model_parts = fit.model_parts_xy(cls, upside_down=turned_over)
    if opts.along_spacing_frac is not None:
        add_along_nodes(g, spacing_px=opts.along_spacing_frac * frame.size)
    order = canonical_order(g, parts, frame, cls)
    lap("parts")
    result = replace(
        _skeleton_graph(g, order, parts, frame, cls, wm, (w, h), opts),
        shape_class=shape_cls,
        outline_residual=residual,
        outline_way_residuals=(
            fit.way_residual(cls, upside_down=turned_over),
            fit.way_residual(cls, upside_down=not turned_over),
        ),
        outline_residual_other_class=min(fit.class_residual(c) for c in CLASSES if c is not cls),
        outline_parts_xy=_fullres_points(model_parts, wm),
        rule_parts_xy=_fullres_points(_rule_readings(g, parts), wm),
    )
    lap("output")
    return result, times


def _rule_readings(g: nx.MultiGraph, parts: dict[str, Hashable]) -> dict[str, XY]:
    """The rule's own readings of the parts it put on the outline model's
    (:data:`skeleton.top_parts.RULE_XY`) [working px]."""
    out = {}
    for name, node in parts.items():
        xy = g.nodes[node].get(RULE_XY) if node in g else None
        if xy is not None:
            out[name] = (float(xy[0]), float(xy[1]))
    return out


def _fullres_points(points: dict[str, XY], wm: WorkingMask) -> dict[str, XY]:
    """Named working-resolution points in the full image [px]."""
    if not points:
        return {}
    full = lowres_to_fullres(np.array(list(points.values())), wm.scale, wm.offset_xy)
    return {name: (float(x), float(y)) for name, (x, y) in zip(points, full, strict=True)}


def _class_and_parts(
    g: nx.MultiGraph,
    wm: WorkingMask,
    frame: Frame2D,
    img: np.ndarray,
    *,
    garment_class: GarmentClass | None,
    photo_probe: bool,
    fit: OutlineFit,
    settle_by_fit: bool = False,
) -> tuple[GarmentClass, Frame2D, dict[str, Hashable], GarmentClass]:
    """Stage 5 up to the canonical order: the class (given, or inferred), the frame turned
    by the class cue, the parts assigned (edits ``g``), and the class the shape suggests
    (the inferred one, also when a class is given: a plan checks it).

    Legs and skirts are told from the shape; a top's sleeve length from its assigned parts,
    so the parts of a top are assigned once (as a top), then the class is settled.
    ``photo_probe``: the crotch of legged garments may be read from the photo (the pipeline
    segmented it, so the masks may have lost the leg gap's narrow top). ``settle_by_fit``:
    the outline fit settles class, way up and the class check
    (:class:`SkeletonOptions` ``outline_fit``); else the cue rules do, and the fit only
    overrules a family it clearly does not describe (:meth:`OutlineFit.overruling_class`)
    and confirms a class of the plan's family the rule reads (:func:`_shape_class_checked`).
    Either way the fit overrules the class cue's way up when it clearly fits the other way
    (:meth:`OutlineFit.settle_upside_down`)."""
    mask_low, strict = wm.mask, wm.strict
    # Traced once: it reads both ends of the axis, so the way up the frame settles on below
    # (this frame or its flip) does not change it.
    photo_probe_once = _gap_probe(img, wm)
    gap_share = functools.cache(
        functools.partial(photo_gap_share, mask_low, strict, frame, photo_probe_once)
    )
    photo_share = gap_share if photo_probe else None
    boundary, strict_boundary = boundary_points(mask_low), boundary_points(strict)
    coarse = infer_coarse_class(
        mask_low, frame, strict_mask=strict, boundary=boundary, strict_boundary=strict_boundary
    )
    if settle_by_fit:
        reading = fit.settle_class(coarse)
    else:
        over = fit.overruling_class(coarse)
        reading = coarse if over is None else (None if over in TOP_CLASSES else over)
        if garment_class is None and photo_probe and reading is not None and over is None:
            reading = _legs_or_skirt_from_photo(reading, fit, gap_share)
        elif garment_class is None and photo_probe and reading is GarmentClass.SKIRT:
            # The fit overruled the rule's family with a skirt: the photo's legs may still
            # say otherwise, as for the rule's own skirt (_legs_or_skirt_from_photo).
            reading = photo_class_check(reading, reading, fit, gap_share)
        if garment_class is None:
            reading = _long_sleeves_along_body(model_reading(fit, reading), mask_low, frame)
            if reading is not None:
                reading = _two_hems_are_legs(reading, wm, frame, photo_share)
    cls = reading if garment_class is None else garment_class
    free_frame = frame
    work_cls = GarmentClass.LONG_SLEEVE_TOP if cls is None else cls
    probe = None
    if photo_probe and work_cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS):
        probe = photo_probe_once
    # A top's armpit notches (long sleeves) and closed wedges (short sleeves) are read from
    # the photo too, once its class is known (given, or read from the shape); not while the
    # class is inferred from the sleeves (their reach is measured from the chest).
    top_probe = photo_probe_once if photo_probe and cls in TOP_CLASSES else probe
    frame, down = _way_up_as_class(
        g,
        wm,
        free_frame,
        fit,
        work_cls,
        boundary=boundary,
        strict_boundary=strict_boundary,
        gap_probe=probe,
        image=img,
    )
    # The mask's pixels: the sleeves' and legs' openings are read from them (not a skirt's).
    pts = None if work_cls is GarmentClass.SKIRT else mask_points(mask_low)
    # A top's parts the rule cannot see (no armpit, no sleeve beside the body) are read
    # from the outline model's best sample (skeleton.top_parts.assign_top_parts); not while
    # the top's class is inferred from its sleeves (a short sleeve would read long), only
    # once it is read.
    model_xy = fit.model_parts_xy(cls, upside_down=down) if cls in TOP_CLASSES else None
    if cls is None:
        # The sleeves' reach says the top's class, from parts assigned on a copy; the parts
        # are then assigned as that class's, as for a class given (a short sleeve's own
        # ends and chest, the model's reading of hidden parts, the photo's armpits).
        h = g.copy()
        first = assign_parts(
            h, mask_low, frame, work_cls, strict_mask=strict, coverage=wm.coverage, pts=pts
        )
        cls = top_class(
            sleeve_reach_of_parts(h, first, frame),
            protrusion=sleeve_protrusion_of_parts(h, first, mask_low, frame),
        )
        if not settle_by_fit:
            # A long sleeve along the body reads short by its ends; the outline still shows it.
            cls = sleeves_by_model(fit, cls)
        if cls is not work_cls:
            frame, down = _way_up_as_class(
                g, wm, free_frame, fit, cls, boundary=boundary, strict_boundary=strict_boundary
            )
        parts = _top_parts_as_class(
            g,
            h,
            first,
            cls,
            wm,
            frame,
            pts=pts,
            gap_probe=photo_probe_once if photo_probe else None,
            model_xy=fit.model_parts_xy(cls, upside_down=down),
        )
    else:
        parts = assign_parts(
            g,
            mask_low,
            frame,
            work_cls,
            strict_mask=strict,
            coverage=wm.coverage,
            pts=pts,
            gap_probe=top_probe,
            model_xy=model_xy,
        )
    if garment_class is None:
        return cls, frame, parts, cls
    if settle_by_fit:
        if fit.accepts(cls, coarse):
            return cls, frame, parts, cls
        return cls, frame, parts, fit.best_top_class() if reading is None else reading
    if (
        _cue_is_specific(cls, mask_low, free_frame, boundary)
        and frame.up @ free_frame.up < 0
        and garment_family(coarse) != garment_family(cls)
    ):
        # The legs' gap turned the garment over: its shape is read that way up too (upside
        # down, the gap looks like a neckline). Not for the other classes' cues: a skirt's
        # (the narrower end up) turns a top over as well, and a top's (a neckline) turns
        # shorts over, whose gap between the legs can be as wide as a neckline.
        turned = infer_coarse_class(
            mask_low, frame, strict_mask=strict, boundary=boundary, strict_boundary=strict_boundary
        )
        if garment_family(turned) == garment_family(cls):
            coarse = turned

    def sleeves() -> GarmentClass:
        # A top's class by its sleeves, for a top the shape rules read as another family.
        return _sleeves_read(g, parts, cls, wm, frame, fit, pts=pts)

    def checked(shape_cls: GarmentClass) -> GarmentClass:
        # The shape's class as the plans' class check reads it, asked of the photo's gap and
        # of the hems too, whichever rule read the shape.
        if photo_probe:
            shape_cls = photo_class_check(shape_cls, cls, fit, gap_share)
        if cls in _LEGS_AND_SKIRT:
            shape_cls = _two_hems_are_legs(shape_cls, wm, free_frame, photo_share)
        return _top_with_sleeves_stands(shape_cls, cls, mask_low, frame, sleeves)

    if coarse is not None:
        shape_cls = _shape_class_checked(coarse, cls, fit)
        if photo_probe and is_legs_or_skirt_dispute(shape_cls, cls, fit):
            if photo_confirms(cls, gap_share()):
                shape_cls = cls
        elif photo_probe and shape_cls is GarmentClass.SHORTS:
            shape_cls = legs_by_gap_share(shape_cls, gap_share())
        return cls, frame, parts, checked(shape_cls)
    if work_cls in TOP_CLASSES:
        shape_cls = _sleeves_read(g, parts, work_cls, wm, frame, fit, pts=pts)
    else:
        # A top's shape under another class: its sleeves need a top's part assignment
        # (on a copy; only a garment that is no top pays for it).
        shape_cls = infer_garment_class(g.copy(), mask_low, free_frame, strict_mask=strict)
    return cls, frame, parts, checked(_shape_class_checked(shape_cls, cls, fit))


def _sleeves_read(
    g: nx.MultiGraph,
    parts: dict[str, Hashable],
    cls: GarmentClass,
    wm: WorkingMask,
    frame: Frame2D,
    fit: OutlineFit,
    *,
    pts: np.ndarray | None,
) -> GarmentClass:
    """The class a top's sleeves say, of a garment whose parts were assigned as the top
    class ``cls``: the rule on the sleeves' reach and protrusion, then the outline
    (:func:`skeleton.class_model.sleeves_by_model`: a long sleeve along the body reads short
    by its ends). Under a short-sleeved top's parts they are read from a long sleeve's, on a
    copy: a short sleeve's opening (its longest straight edge) lies near the shoulder on any
    sleeve, and a long-sleeved top under a t-shirt plan then reads short-sleeved."""
    if cls is GarmentClass.SHORT_SLEEVE_TOP:
        g = g.copy()
        parts = assign_parts(
            g,
            wm.mask,
            frame,
            GarmentClass.LONG_SLEEVE_TOP,
            strict_mask=wm.strict,
            coverage=wm.coverage,
            pts=pts,
        )
    read = top_class(
        sleeve_reach_of_parts(g, parts, frame),
        protrusion=sleeve_protrusion_of_parts(g, parts, wm.mask, frame),
    )
    return sleeves_by_model(fit, read)


def _way_up_as_class(
    g: nx.MultiGraph,
    wm: WorkingMask,
    free_frame: Frame2D,
    fit: OutlineFit,
    cls: GarmentClass,
    *,
    boundary: np.ndarray,
    strict_boundary: np.ndarray,
    gap_probe: GapProbe | None = None,
    image: np.ndarray | None = None,
) -> tuple[Frame2D, bool]:
    """The frame settled as for ``cls``, and whether it lies upside down: the class cue of
    ``cls``, which stands unless the whole outline clearly fits the other way
    (:meth:`OutlineFit.settle_upside_down`, ORIENTATION_OVERRIDE_MARGIN: laundry mostly lies
    upright; at any angle a cue can hide).

    ``image``: the photo; a skirt whose ends the outline cannot tell apart is settled by its
    waistband and the fit instead (:func:`_straight_skirt_upside_down`).

    Asked again once an inferred top's class is read: the way up was settled with a long
    sleeve's model while the sleeves were unread, and a short-sleeved top that model fits
    the other way came out upside down where the class given reads it upright."""
    if (
        cls is GarmentClass.SKIRT
        and image is not None
        and skirt_way_from_outline(wm.mask, free_frame, boundary) == 0
    ):
        down = _straight_skirt_upside_down(image, wm, free_frame, fit)
        return (free_frame.flipped() if down else free_frame), down
    cued = orient_frame(
        g,
        wm.mask,
        free_frame,
        cls,
        strict_mask=wm.strict,
        boundary=boundary,
        strict_boundary=strict_boundary,
        gap_probe=gap_probe,
    )
    cue_down = bool(cued.up @ free_frame.up < 0)
    margin = None
    if (
        cls in TOP_CLASSES
        and not cue_down
        and top_shallow_neckline_below(wm.mask, free_frame, boundary)
    ):
        margin = SHALLOW_NECKLINE_FIT_MARGIN
    down = fit.settle_upside_down(cls, cue_upside_down=cue_down, margin=margin)
    return (free_frame.flipped() if down else free_frame), down


def _straight_skirt_upside_down(
    image: np.ndarray, wm: WorkingMask, frame: Frame2D, fit: OutlineFit
) -> bool:
    """Whether a skirt whose two ends are equally wide lies upside down in ``frame``: the
    photo's waistband (:func:`skeleton.waistband.waistband_end`) says so unless the outline's
    fit prefers the other way by :data:`WAISTBAND_FIT_MARGIN`; without a band, the fit's way,
    however slight its preference.

    Why the fit at any margin: the image's up, which a silent cue keeps elsewhere, was right
    for 11 of the 21 such skirts on tuning roots 1000-3000, the fit's way for 18. Why a lower
    margin than a neckline's or a skirt's flare (ORIENTATION_OVERRIDE_MARGIN 0.7): a band is a
    weak cue; on the real tuning photos of skirts, trousers and shorts it named 6 ends, 3 of
    them hems (a denim skirt's frayed hem, a pair of shorts' folded one)."""
    band = waistband_end(image, wm.coverage, frame, scale=wm.scale, offset_xy=wm.offset_xy)
    if band and fit.orientation_margin(GarmentClass.SKIRT) < WAISTBAND_FIT_MARGIN:
        return band < 0
    return fit.upside_down(GarmentClass.SKIRT)


def _top_parts_as_class(
    g: nx.MultiGraph,
    classified: nx.MultiGraph,
    classified_parts: dict[str, Hashable],
    cls: GarmentClass,
    wm: WorkingMask,
    frame: Frame2D,
    *,
    pts: np.ndarray | None,
    gap_probe: GapProbe | None,
    model_xy: Mapping[str, XY] | None,
) -> dict[str, Hashable]:
    """A top's parts assigned on ``g`` as ``cls``'s, the class its sleeves were read as
    from ``classified_parts`` (assigned as a long sleeve's on the copy ``classified``).

    Why again: the parts the class was read from are a long sleeve's, and a short sleeve
    assigned so loses its own ends and chest rule, the outline model's reading of hidden
    parts and the photo's armpits (tuning roots 1000-3000, class inferred: the top plans
    820 -> 924 of 1080 actions). Where that assignment fails, ``g`` takes the classified
    copy and its parts (what the class was read from)."""
    try:
        return assign_parts(
            g,
            wm.mask,
            frame,
            cls,
            strict_mask=wm.strict,
            coverage=wm.coverage,
            pts=pts,
            gap_probe=gap_probe,
            model_xy=model_xy,
        )
    except SkeletonError:
        g.clear()
        g.graph.update(classified.graph)
        g.add_nodes_from(classified.nodes(data=True))
        g.add_edges_from(classified.edges(keys=True, data=True))
        return classified_parts


def _top_with_sleeves_stands(
    shape_cls: GarmentClass,
    given: GarmentClass,
    mask: np.ndarray,
    frame: Frame2D,
    sleeves: Callable[[], GarmentClass],
) -> GarmentClass:
    """``given`` when it is a top, ``shape_cls`` reads another family, and both sleeves
    hang apart from the body (:func:`skeleton.top_parts.shows_hanging_sleeves`); a long
    sleeve's class when both lie along the body instead
    (:func:`skeleton.top_parts.shows_sleeves_along_body`: under a t-shirt's plan that is
    the sibling class, a mismatch); the class its sleeves say (``sleeves()``, asked only
    then; a dress without sleeves reads short-sleeved) when it shows a top's neckline over
    a body its sleeves do not widen (:func:`skeleton.top_by_neckline.shows_top_by_neckline`:
    a dress, long sleeves lying along the body); else ``shape_cls``."""
    if given not in TOP_CLASSES or garment_family(shape_cls) == "top":
        return shape_cls
    if shows_hanging_sleeves(mask, frame):
        return given
    if shows_sleeves_along_body(mask, frame):
        return GarmentClass.LONG_SLEEVE_TOP
    if shows_top_by_neckline(mask, frame):
        try:
            return sleeves()
        except SkeletonError:
            return shape_cls
    return shape_cls


def _long_sleeves_along_body(
    reading: GarmentClass | None, mask: np.ndarray, frame: Frame2D
) -> GarmentClass | None:
    """The class inferred (no class given) from the shape's ``reading``: a long-sleeved top
    where the reading is legs or a skirt and the mask shows long sleeves lying along the
    body on both sides (:func:`skeleton.top_parts.shows_sleeves_along_body`); else
    ``reading``.

    Why: such a top's outline is a rectangle without shoulders or a neckline, which the
    rule reads as a skirt and the outline fit does not contradict (a skirt's grid cells),
    while the long slit between each sleeve and the body is a shape only long sleeves make
    (the class check of the long-sleeve plan reads the same cue). Tuning roots 1000-3000
    and 20000-20002 and the tuning photos, 713 garments read as legs or skirts: 3 long
    sleeves show it (slits 0.31-0.36 size) and one skirt (0.21, read as trousers before),
    none that was read right."""
    if reading is None or reading in TOP_CLASSES:
        return reading
    return GarmentClass.LONG_SLEEVE_TOP if shows_sleeves_along_body(mask, frame) else reading


def _gap_probe(img: np.ndarray, wm: WorkingMask) -> GapProbe:
    """The photo's leg-gap probe at the working mask's scale, remembering its answers.

    Why remember: each call traces the photo, and a legged garment's photo is asked the same
    question twice, by the class inference (:func:`photo_gap_share`, at both ends of the
    axis) and by the legs' parts (the crotch, at the end the frame settled on): the same
    frame and levels give the same trace, so the second one is read from the first."""
    probe = make_gap_probe(img, wm.coverage, scale=wm.scale, offset_xy=wm.offset_xy)
    answers: dict[tuple[bytes, bytes, float, float, float, float], tuple[float, float] | None]
    answers = {}

    def remembered(
        frame: Frame2D, v_low: float, v_gap: float, v_max: float
    ) -> tuple[float, float] | None:
        key = (frame.origin.tobytes(), frame.up.tobytes(), frame.size, v_low, v_gap, v_max)
        if key not in answers:
            answers[key] = probe(frame, v_low, v_gap, v_max)
        return answers[key]

    return remembered


def _legs_or_skirt_from_photo(
    reading: GarmentClass, fit: OutlineFit, gap_share: Callable[[], float]
) -> GarmentClass:
    """The class inferred (no class given) when the cue rule reads a skirt or trousers and
    the fit sides with the other kind (:func:`is_legs_or_skirt_dispute`): the other kind
    when the photo's leg gap confirms it (:func:`photo_confirms`), else the rule's reading;
    shorts whose photo shows long legs are trousers (:func:`legs_by_gap_share`); where the
    two do not dispute, a reading the photo's gap and the read-out together contradict is
    the class they name (:func:`photo_class_check`: a skirt whose photo shows legs).
    The other kind of a skirt is the better fitting of trousers and shorts; ``gap_share``:
    the photo's :func:`photo_gap_share`."""
    if reading is GarmentClass.SHORTS:
        return legs_by_gap_share(reading, gap_share())
    if reading is GarmentClass.SKIRT:
        other = min((GarmentClass.TROUSERS, GarmentClass.SHORTS), key=fit.class_residual)
    elif reading is GarmentClass.TROUSERS:
        other = GarmentClass.SKIRT
    else:
        return reading
    if not is_legs_or_skirt_dispute(reading, other, fit):
        # A skirt whose photo shows legs and whose outline the read-out calls legged.
        return photo_class_check(reading, reading, fit, gap_share)
    return other if photo_confirms(other, gap_share()) else reading


def _two_hems_are_legs(
    reading: GarmentClass,
    wm: WorkingMask,
    frame: Frame2D,
    gap_share: Callable[[], float] | None,
) -> GarmentClass:
    """A skirt reading whose outline shows two hems meeting at the axis
    (:func:`skeleton.hem_notch.shows_two_hems`) is shorts, or trousers when the photo's leg
    gap (``gap_share``, :func:`photo_gap_share`; ``None``: no photo to ask) runs as long as
    trousers' legs (:func:`legs_by_gap_share`); any other reading stays.

    Why: legs lying together close the gap on the masks and short shorts then have a skirt's
    outline, so the rules and the fit read a skirt; the notch where the legs' hems meet
    survives (a skirt's hem runs on across the axis), and the photo's gap, when it shows
    one, says how long the legs are."""
    if reading is not GarmentClass.SKIRT or not shows_two_hems(wm.coverage, wm.mask, frame):
        return reading
    if gap_share is None:
        return GarmentClass.SHORTS
    return legs_by_gap_share(GarmentClass.SHORTS, gap_share())


def _shape_class_checked(seen: GarmentClass, given: GarmentClass, fit: OutlineFit) -> GarmentClass:
    """The class the shape suggests (for the plans' class check), from the cue rule's
    reading ``seen`` of a garment extracted as ``given``: the fit's class when it overrules
    the rule's family (:meth:`OutlineFit.overruling_class`), unless ``given`` fits within
    :data:`skeleton.outline_model.CLASS_CHECK_TOLERANCE` of it; within ``given``'s family
    the rule's other class only when the fit prefers it too, else ``given``.

    Why both within a family: a plan's class check of the very class (trousers against
    shorts, long against short sleeves) rejects a right garment whenever one reading misses
    a cue (shorts whose hems the rule reads as long legs, a sleeve folded short); the rule
    and the fit read different things (the legs' gap and sleeves' reach; the whole
    outline), so two agreeing readings are rarely both wrong."""
    over = fit.overruling_class(seen)
    if over is not None:
        # The rule's reading is discredited; the fit alone cannot tell classes whose
        # outlines agree at its scale (short shorts and a skirt), so the given class stands
        # when it fits within the class check's tolerance of the best.
        return given if fit.within(given, CLASS_CHECK_TOLERANCE) else over
    if (
        seen is not given
        and garment_family(seen) == garment_family(given)
        and not fit.prefers(seen, given)
    ):
        return given
    return seen


def _cue_is_specific(
    cls: GarmentClass, mask_low: np.ndarray, free_frame: Frame2D, boundary: np.ndarray
) -> bool:
    """Whether the cue that turned a garment of the given class over belongs to that class
    alone, so that its shape may be read that way up too: the legs' gap does; a skirt's (the
    narrower end up) also turns a top over, unless the end that was up shows no neckline at
    all (a skirt's hem bulges out, a top's neckline dips; real tops dip 0.002-0.2 of the
    height); a top's (a neckline) also turns shorts over, unless the notch now on top is a
    wide scoop (``NECKLINE_MIN_NOTCH_ASPECT``; the gap between legs is mostly a slit)."""
    if cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS):
        return True
    uv = outline_uv(mask_low, free_frame, boundary)
    if cls is GarmentClass.SKIRT:
        return neck_dip_from_uv(mask_low, free_frame, uv) < SKIRT_HEM_MAX_DIP
    return notch_aspect(mask_low, free_frame.flipped(), -uv) >= NECKLINE_MIN_NOTCH_ASPECT


#: The most [fraction of the height] the end of a skirt lying upside down (its hem) may dip
#: at the axis for the skirt to be read that way up.
SKIRT_HEM_MAX_DIP = 0.002
#: A notch at least this much wider at half depth than deep is a neckline, for a top lying
#: upside down to be read that way up (generated necklines 0.8-9, mostly above 1.2; the
#: gap between real shorts' legs 0.35-3.8, mostly below 1).
NECKLINE_MIN_NOTCH_ASPECT = 1.2


#: The plans' classes whose class check also asks the learned model (skeleton.class_model).
_LEGS_AND_SKIRT = (GarmentClass.TROUSERS, GarmentClass.SHORTS, GarmentClass.SKIRT)


__all__ = [
    "PARTS",
    "STAGES",
    "SkeletonOptions",
    "WorkingMask",
    "build_graph",
    "extract_skeleton",
    "extract_skeleton_timed",
    "load_image",
    "outline_fit_of_image",
]
