"""Per-class parametric outline models fitted to the garment's outline, both ways up.

Why: the class and orientation rules (:mod:`skeleton.class_inference`,
:mod:`skeleton.frame_orientation`) read one cue each (a leg gap, a neckline's dip, which end
is wider); when a cue is hidden (legs lying together, a shallow neckline) the rule guesses,
and it cannot say how well the garment looks like its class. A polygonal garment model per
class (Miller et al. 2011, "Parametrized shape models for clothing"; Stria et al. 2014)
compares the *whole* outline with what a garment of that class can look like: the class and
the way up whose model fits best are read together, and the fit's residual says how well the
garment looks like the class a plan is for.

The models are the polygons of :func:`skeleton.garment_shapes.garment_shape` (each class a
handful of key vertices from a dozen proportions: body and sleeve lengths and angles, leg
length, gap between the legs, flare, ...), of both its varieties. Fitting a parameter vector
by local optimisation would cost hundreds of polygon rasterisations per image; instead the
parameter space is sampled once (:data:`SAMPLES_PER_CLASS` draws per class and variety, from
a seed of its own; cached on disk, :func:`load_or_build_models`), and the fit is the best
sample: an exhaustive search over a fixed design,
which vectorises into one matrix product.

Strategy: every outline is expressed in the garment frame (origin at the area centroid, unit =
sqrt(area), v up: the frame of :mod:`skeleton.garment_frame`, so position, size and the
rotation about the axis drop out), rasterised as soft occupancy on a :data:`GRID` x
:data:`GRID` grid over ``|u|, |v| <= EXTENT`` (drawn at 4x and area-averaged). The garment's
working mask is warped into the same grid for a few turns of the frame (:data:`TURNS_DEG`;
the axis from the mask's symmetry may be a few degrees off) and both ways up (a half turn of
the grid). The residual of a model sample is ``1 - Dice`` of the two occupancies,
``|o - t|^2 / (sum o + sum t)``, whose numerator is ``|o|^2 + |t|^2 - 2 o.t``: all samples
and views in one ``(views x samples)`` product. A class's residual is its best sample's.

Measured: docs/skeleton.md, "Outline models".
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import logging
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from skeleton import garment_shapes
from skeleton.errors import SegmentationError
from skeleton.garment_classes import PARTS, TOP_CLASSES, GarmentClass, garment_family
from skeleton.garment_frame import Frame2D
from skeleton.garment_shapes import VARIETIES, garment_shape
from skeleton.graph import XY

_log = logging.getLogger(__name__)

#: Cells per side of the occupancy grid.
GRID = 24
#: The grid spans ``-EXTENT..EXTENT`` garment sizes in u and v (long sleeves and trousers
#: reach about 1.4 from the centroid; what lies beyond is clipped alike in model and mask).
EXTENT = 1.6
#: Supersampling of the grid when drawing or warping (then area-averaged).
_SUPER = 4
#: Model samples per class and variety.
SAMPLES_PER_CLASS = 160
#: Seed root of the samples (no benchmark or test draws garments from it).
_SAMPLE_SEED = 77_001_313
#: Turns of the frame tried [deg] around its up axis.
TURNS_DEG = (-8.0, 0.0, 8.0)
CLASSES: tuple[GarmentClass, ...] = tuple(GarmentClass)
#: The most parts a class has (:data:`skeleton.garment_classes.PARTS`).
MAX_PARTS = max(len(p) for p in PARTS.values())
#: A given class whose model fits at most this much worse (relative) than the best class's
#: passes the class check (:meth:`OutlineFit.accepts`).
CLASS_CHECK_TOLERANCE = 0.2
#: The cue rule's legs or top stand when their model fits at most this much worse (relative)
#: than the best (:meth:`OutlineFit.settle_class`). Measured on the extended generator's seed
#: root 1000, the standard one's and the tuning photos: 0 (the fit alone) 165/193, 189/200,
#: 23/36 classes right; 0.5: 168, 196, 26; 1: 166, 196, 26; the rule alone 125, 198, 25.
RULE_TOLERANCE = 0.5
#: The fit overrules a class cue's way up when its other way fits this much worse
#: (:meth:`OutlineFit.orientation_margin`).
ORIENTATION_OVERRIDE_MARGIN = 0.7
#: The same for trousers and shorts, whose cue (the legs' gap, on the masks or the photo)
#: falls silent where the legs lie together and then keeps the image's up: the fit's way up
#: stands from this margin on. Tuning roots 1000-3000 and 20000-22000 of the extended
#: generator (legged garments whose cue and fit disagree): 0.2-0.25 turned 12 right and 1
#: wrong, 0.3 10 right and none wrong, 0.5 5, 0.7 none.
LEGGED_ORIENTATION_OVERRIDE_MARGIN = 0.3
#: The fit overrules the cue rule's family (:meth:`OutlineFit.overruling_class`) when the best
#: model of that family fits more than this many times worse than the best model of another
#: family: twice as bad, so that only an outline the rule's family clearly cannot describe
#: (sleeves folded onto a skirt-like body aside) is re-read.
FAMILY_OVERRULE_RATIO = 2.0
#: Principal components of the samples' grid vectors the distances are computed on.
COMPONENTS = 48


@dataclass(frozen=True)
class OutlineFit:
    """The per-class fit of an outline, both ways up.

    ``residual[c, s]``: the best model sample's ``1 - Dice`` for class ``CLASSES[c]`` with
    the frame as given (``s = 0``) or turned over (``s = 1``); 0 = a perfect fit, 1 = no
    overlap. ``turn_deg[c, s]``: the turn of the frame at which that sample fitted best.
    """

    residual: np.ndarray  # (len(CLASSES), 2) float
    turn_deg: np.ndarray  # (len(CLASSES), 2) float
    #: ``parts_xy[c, s, k]``: where that best sample puts part ``PARTS[CLASSES[c]][k]``, in
    #: the fitted mask's pixels (NaN past the class's parts); ``None``: not computed.
    parts_xy: np.ndarray | None = None  # (len(CLASSES), 2, MAX_PARTS, 2) float

    def model_parts_xy(self, cls: GarmentClass, *, upside_down: bool) -> dict[str, XY]:
        """Where the best sample of ``cls`` fitted with the frame as given (or turned over)
        puts each of the class's parts [px of the fitted mask]; empty when not computed.

        Why: a second reading of the parts, from the whole outline, beside the skeleton's
        (whose nodes the rules name): a proposal that picks far from where the model puts
        the part is one to doubt (:func:`plans.proposal.propose`)."""
        if self.parts_xy is None:
            return {}
        xy = self.parts_xy[CLASSES.index(cls), int(upside_down)]
        return {
            name: (float(xy[k, 0]), float(xy[k, 1]))
            for k, name in enumerate(PARTS[cls])
            if np.all(np.isfinite(xy[k]))
        }

    def way_residual(self, cls: GarmentClass, *, upside_down: bool) -> float:
        """The residual of ``cls`` with the frame as given (or turned over)."""
        return float(self.residual[CLASSES.index(cls), int(upside_down)])

    def class_residual(self, cls: GarmentClass) -> float:
        """The residual of ``cls``, the better way up."""
        return float(self.residual[CLASSES.index(cls)].min())

    def best_class(self) -> GarmentClass:
        return CLASSES[int(np.argmin(self.residual.min(axis=1)))]

    def within(self, cls: GarmentClass, tolerance: float) -> bool:
        """Whether ``cls``'s model fits at most ``tolerance`` (relative) worse than the best."""
        return self.class_residual(cls) <= float(self.residual.min()) * (1.0 + tolerance)

    def settle_class(self, rule: GarmentClass | None) -> GarmentClass | None:
        """The garment's class from this fit and the cue rule's reading ``rule``
        (:func:`skeleton.class_inference.infer_coarse_class`: trousers, shorts, skirt, or
        ``None`` for a top whose sleeves are not measured yet); ``None`` = a top, its sleeves'
        length left to the rule (:func:`skeleton.class_inference.top_class`).

        The rule's legs or top stand when their model fits within
        :data:`RULE_TOLERANCE` of the best. Why: the grid does not see what is narrower
        than a cell (a leg gap of a few centimetres, a neckline), which the rule measures on
        the masks; the fit sees the whole outline, which the rule reads through one cue. A
        rule's skirt ("no gap, no neckline, no shoulders") is what a hidden cue looks like,
        so it is not preferred."""
        if rule is not None and rule is not GarmentClass.SKIRT:
            if self.within(rule, RULE_TOLERANCE):
                return rule
        elif rule is None and any(self.within(c, RULE_TOLERANCE) for c in TOP_CLASSES):
            return None
        return self.best_class()

    def accepts(self, given: GarmentClass, rule: GarmentClass | None) -> bool:
        """Whether the outline may be a ``given`` (the class check): its model fits within
        :data:`CLASS_CHECK_TOLERANCE` of the best, or within :data:`RULE_TOLERANCE` when the
        cue rule's reading ``rule`` (as in :meth:`settle_class`) is of ``given``'s family.

        Why a tolerance: some shapes are two classes' at the grid's scale (trousers with
        their legs together and a long pencil skirt, short shorts with a hidden gap and a
        skirt), and the best fit is then a coin toss between them."""
        if self.within(given, CLASS_CHECK_TOLERANCE):
            return True
        same = garment_family(rule) == garment_family(given)
        return same and self.within(given, RULE_TOLERANCE)

    def overruling_class(self, rule: GarmentClass | None) -> GarmentClass | None:
        """The best fitting class when it is of another family than the cue rule's reading
        ``rule`` (``None``: a top) and ``rule``'s family fits more than
        :data:`FAMILY_OVERRULE_RATIO` times worse; else ``None`` (the rule stands).

        Why a ratio and not :data:`RULE_TOLERANCE`: with the rule deciding by default, the
        fit only corrects it where the outline clearly is of another family (a skirt whose
        waist dips read as a neckline, shorts lying sideways read as a top); where both
        families fit alike (trousers with their legs together and a long skirt, a dress and
        a skirt at this grid's scale) the rule's cue is sharper than the grid."""
        family = garment_family(rule)
        best = self.best_class()
        if garment_family(best) == family:
            return None
        own = min(self.class_residual(c) for c in CLASSES if garment_family(c) == family)
        return best if own > FAMILY_OVERRULE_RATIO * self.class_residual(best) else None

    def prefers(self, cls: GarmentClass, other: GarmentClass) -> bool:
        """Whether ``cls``'s model fits better than ``other``'s."""
        return self.class_residual(cls) < self.class_residual(other)

    def best_top_class(self) -> GarmentClass:
        """The better fitting of the two tops."""
        tops = (GarmentClass.SHORT_SLEEVE_TOP, GarmentClass.LONG_SLEEVE_TOP)
        return min(tops, key=self.class_residual)

    def upside_down(self, cls: GarmentClass) -> bool:
        """Whether ``cls``'s model fits better with the frame turned over."""
        r = self.residual[CLASSES.index(cls)]
        return bool(r[1] < r[0])

    def orientation_margin(self, cls: GarmentClass) -> float:
        """How much worse ``cls``'s model fits the worse way up, relative to that way's
        residual (0: both ways alike, 1: one way fits perfectly)."""
        r = self.residual[CLASSES.index(cls)]
        return float(abs(r[1] - r[0]) / max(float(r.max()), 1e-9))

    def settle_upside_down(
        self, cls: GarmentClass, *, cue_upside_down: bool, margin: float | None = None
    ) -> bool:
        """Whether the garment lies upside down, from a class cue and this fit: the cue
        stands unless the fit says otherwise by :data:`ORIENTATION_OVERRIDE_MARGIN`
        (:data:`LEGGED_ORIENTATION_OVERRIDE_MARGIN` for trousers and shorts).

        Why not the fit alone: laundry is mostly laid out upright, and a cue (a neckline, the
        legs' gap read from the photo) is sharper than the grid; on the tuning photos (all
        upright) the fit alone turned 5 of 35 over (dresses, which no model describes, and
        ragged trouser masks), each with a margin below 0.7, while on generated garments
        lying at any angle the fit corrects the cue where the cue is hidden (a shallow
        neckline, legs together). ``margin``: the caller's margin instead of the class's,
        for a cue it knows to be weak."""
        fit_says = self.upside_down(cls)
        if fit_says == cue_upside_down:
            return fit_says
        if margin is None:
            legged = cls in (GarmentClass.TROUSERS, GarmentClass.SHORTS)
            margin = LEGGED_ORIENTATION_OVERRIDE_MARGIN if legged else ORIENTATION_OVERRIDE_MARGIN
        return fit_says if self.orientation_margin(cls) >= margin else cue_upside_down

    def margin(self, cls: GarmentClass, others: tuple[GarmentClass, ...]) -> float:
        """Best residual among ``others`` minus ``cls``'s (> 0: ``cls`` fits best)."""
        rest = [self.class_residual(c) for c in others if c is not cls]
        return min(rest) - self.class_residual(cls) if rest else math.inf


@dataclass(frozen=True)
class _Models:
    """The sampled models, projected on the leading principal components of their grid
    vectors: ``mean`` (GRID*GRID,), ``basis`` (GRID*GRID, k), the samples' coordinates
    ``coords`` (k, n) and squared norms ``coords_sq`` (n,), what each sample has outside the
    basis ``perp_sq`` (n,), its total occupancy ``total`` (n,) and class index ``cls`` (n,).

    Why a basis: the distance of a view to every sample is a (views x n) product over the
    grid's cells; over ``k`` components instead of GRID*GRID cells it reads a tenth of the
    memory (the samples' vectors do not fit a core's cache, their coordinates do).
    ``parts_uv`` (n, MAX_PARTS, 2): each sample's parts in its garment frame (NaN past its
    class's parts)."""

    mean: np.ndarray
    basis: np.ndarray
    coords: np.ndarray
    coords_sq: np.ndarray
    perp_sq: np.ndarray
    total: np.ndarray
    cls: np.ndarray
    parts_uv: np.ndarray


def _polygon_occupancy(uv: np.ndarray) -> np.ndarray:
    """Soft occupancy (GRID, GRID) float32 of a polygon in garment coordinates (row 0 = top)."""
    hi = GRID * _SUPER
    scale = hi / (2.0 * EXTENT)
    # Pixel centres of the fine grid sit at (k + 0.5) / scale - EXTENT; fillPoly's integer
    # vertex k covers pixel k, so subtract the half pixel; 8 fractional bits.
    cols = (uv[:, 0] + EXTENT) * scale - 0.5
    rows = (EXTENT - uv[:, 1]) * scale - 0.5
    pts = np.round(np.column_stack([cols, rows]) * 256.0).astype(np.int32)
    fine = np.zeros((hi, hi), dtype=np.uint8)
    cv2.fillPoly(fine, [pts], 255, lineType=cv2.LINE_AA, shift=8)
    coarse = cv2.resize(fine, (GRID, GRID), interpolation=cv2.INTER_AREA)
    out: np.ndarray = coarse.astype(np.float32) / 255.0
    return out


def _garment_frame_of(outline: np.ndarray) -> tuple[np.ndarray, float]:
    """A polygon's (y up) area centroid and sqrt(area): its garment frame's origin and unit."""
    x, y = outline[:, 0], outline[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    c = np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)
    return c, math.sqrt(abs(area))


def _cache_file(cache_dir: Path) -> Path:
    """The models' file in ``cache_dir``, named by a hash of what they are made from (this
    module's and the shapes' sources, numpy's version): a change to either makes a new file."""
    digest = hashlib.sha256(np.__version__.encode())
    for src in (__file__, garment_shapes.__file__):
        digest.update(Path(src).read_bytes())
    return cache_dir / f"outline_models-{digest.hexdigest()[:16]}.npz"


def default_cache_dir() -> Path:
    """Where the models are cached: numba's cache directory (``NUMBA_CACHE_DIR``, which
    :mod:`skeleton.kernel_cache` sets when the sources' folder is read-only), else the
    package's ``__pycache__``."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    return Path(env) if env else Path(__file__).resolve().parent / "__pycache__"


@functools.cache
def _models() -> _Models:
    """The model samples, loaded from the cache (:func:`load_or_build_models`) once per
    process."""
    return load_or_build_models(default_cache_dir())


def load_or_build_models(cache_dir: Path) -> _Models:
    """The models from ``cache_dir``, or built (1-2.5 s: drawing 1,600 polygons) and written
    there atomically; an unreadable or unwritable cache only costs the build.

    Why a cache: every process that extracts a skeleton needs the models, and a command
    line run or a behaviour tree's first skeleton should not wait seconds for them."""
    path = _cache_file(cache_dir)
    try:
        with np.load(path) as data:
            return _Models(**{f.name: data[f.name] for f in dataclasses.fields(_Models)})
    except (OSError, KeyError, ValueError):
        pass
    models = _build_models()
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=cache_dir, suffix=".npz.tmp")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **dataclasses.asdict(models))
        os.replace(tmp, path)
    except OSError as exc:
        _log.debug("outline models not cached in %s: %s", cache_dir, exc)
    return models


def _build_models() -> _Models:
    """Draw the model samples and project them (see :class:`_Models`)."""
    occ, cls, parts = [], [], []
    for ci, c in enumerate(CLASSES):
        for vi, variety in enumerate(VARIETIES):
            for k in range(SAMPLES_PER_CLASS):
                rng = np.random.default_rng([_SAMPLE_SEED, ci, vi, k])
                shape = garment_shape(c, rng, variety=variety)  # type: ignore[arg-type]
                origin, unit = _garment_frame_of(shape.outline_m)
                occ.append(_polygon_occupancy((shape.outline_m - origin) / unit).ravel())
                cls.append(ci)
                uv = np.full((MAX_PARTS, 2), np.nan)
                for j, name in enumerate(PARTS[c]):
                    uv[j] = (np.asarray(shape.parts_m[name]) - origin) / unit
                parts.append(uv)
    m = np.asarray(occ, dtype=np.float64)
    mean = m.mean(axis=0)
    centred = m - mean
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    basis = vt[:COMPONENTS].T
    coords = centred @ basis
    perp_sq = np.einsum("ij,ij->i", centred, centred) - np.einsum("ij,ij->i", coords, coords)
    return _Models(
        mean=mean.astype(np.float32),
        basis=np.ascontiguousarray(basis, dtype=np.float32),
        coords=np.ascontiguousarray(coords.T, dtype=np.float32),
        coords_sq=np.einsum("ij,ij->i", coords, coords).astype(np.float32),
        perp_sq=np.maximum(perp_sq, 0.0).astype(np.float32),
        total=m.sum(axis=1).astype(np.float32),
        cls=np.asarray(cls, dtype=np.int64),
        parts_uv=np.asarray(parts, dtype=np.float32),
    )


def mask_views(mask: np.ndarray, frame: Frame2D) -> np.ndarray:
    """The mask (bool, or uint8 coverage with 255 = covered) warped into the grid,
    (2 * len(TURNS_DEG), GRID*GRID) float32: each turn of :data:`TURNS_DEG` with the frame
    as given, then the same turned over (a half turn)."""
    hi = GRID * _SUPER
    step = 2.0 * EXTENT / hi  # garment units per fine cell
    if mask.dtype == np.bool_:
        src = mask.view(np.uint8) * np.uint8(255)
    else:
        src = np.ascontiguousarray(mask, dtype=np.uint8)
    views = []
    for turn in TURNS_DEG:
        right, up = _turned_axes(frame, turn)
        a0 = -EXTENT + 0.5 * step
        b0 = EXTENT - 0.5 * step
        k = frame.size * step
        # Fine cell (col j, row i) -> image (x, y): origin + size * (u right + v up), with
        # u = a0 + j step, v = b0 - i step.
        corner = frame.origin + frame.size * (a0 * right + b0 * up)
        m = np.array(
            [
                [k * right[0], -k * up[0], corner[0]],
                [k * right[1], -k * up[1], corner[1]],
            ]
        )
        fine = cv2.warpAffine(
            src, m, (hi, hi), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderValue=0
        )
        coarse = cv2.resize(fine, (GRID, GRID), interpolation=cv2.INTER_AREA)
        views.append(coarse.astype(np.float32) / 255.0)
    turned = [v[::-1, ::-1] for v in views]
    return np.stack([v.ravel() for v in views + turned])


def _turned_axes(frame: Frame2D, turn_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """The image directions (right, up) of ``frame``'s axes turned by ``turn_deg``."""
    a = math.radians(turn_deg)
    c, s = math.cos(a), math.sin(a)
    up = np.array([c * frame.up[0] - s * frame.up[1], s * frame.up[0] + c * frame.up[1]])
    return np.array([-up[1], up[0]]), up


def _parts_in_image(
    models: _Models, sample: np.ndarray, turn_deg: np.ndarray, frame: Frame2D
) -> np.ndarray:
    """(len(CLASSES), 2, MAX_PARTS, 2): the parts of each class's and side's best sample
    (``sample``, ``turn_deg``: (side, class)) in the fitted mask's pixels. A view turned over
    is the grid's half turn, so a sample's (u, v) there is (-u, -v) in the frame as given."""
    out = np.full((len(CLASSES), 2, MAX_PARTS, 2), np.nan)
    for side in range(2):
        sign = -1.0 if side else 1.0
        for c in range(len(CLASSES)):
            right, up = _turned_axes(frame, float(turn_deg[side, c]))
            uv = sign * models.parts_uv[sample[side, c]].astype(float)
            out[c, side] = frame.origin + frame.size * (uv[:, :1] * right + uv[:, 1:] * up)
    return out


def fit_outline(mask: np.ndarray, frame: Frame2D) -> OutlineFit:
    """Fit every class's model to the garment ``mask`` (bool, working resolution) in
    ``frame``, both ways up (see the module docstring).

    Raises
    ------
    SegmentationError
        The mask is empty.
    """
    if not np.any(mask):
        raise SegmentationError("the mask is empty: no outline to fit")
    models = _models()
    views = mask_views(mask, frame)
    centred = views - models.mean
    z = centred @ models.basis  # (n_views, k)
    z_sq = np.einsum("ij,ij->i", z, z)
    view_perp = np.maximum(np.einsum("ij,ij->i", centred, centred) - z_sq, 0.0)
    # |o - t|^2 = |z_o - z_t|^2 + |o_perp - t_perp|^2; the cross term of the two parts
    # outside the basis is dropped (they are small and mostly unrelated).
    d_sq = (z_sq + view_perp)[:, None] + (models.coords_sq + models.perp_sq)[None, :]
    d_sq -= 2.0 * (z @ models.coords)
    vsum = views.sum(axis=1)
    resid = d_sq / np.maximum(vsum[:, None] + models.total[None, :], 1e-6)
    n_turns = len(TURNS_DEG)
    # The samples are stored class by class, in equal blocks.
    blocks = resid.reshape(2, n_turns, len(CLASSES), -1)
    best_in_block = blocks.argmin(axis=3)  # (side, turn, class)
    per_class = np.take_along_axis(blocks, best_in_block[..., None], axis=3)[..., 0]
    j = per_class.argmin(axis=1)  # (side, class)
    residual = np.take_along_axis(per_class, j[:, None, :], axis=1)[:, 0, :].T.astype(float)
    turn = np.asarray(TURNS_DEG)[j]  # (side, class)
    local = np.take_along_axis(best_in_block, j[:, None, :], axis=1)[:, 0, :]
    sample = local + blocks.shape[3] * np.arange(len(CLASSES))[None, :]
    parts = _parts_in_image(models, sample, turn, frame)
    return OutlineFit(residual=residual, turn_deg=turn.T, parts_xy=parts)
