"""How close a simulated fold came to the ideal geometric fold of the same pick and place.

Why a geometric ideal: a person folding a garment lifts the part beyond the crease and lays it
down mirrored, the rest does not move. For a pick point ``p`` carried to a place point ``q``
the crease of such a fold is the perpendicular bisector of ``p -> q`` (every point of the
flap lands as far beyond the crease as it lay before it, so ``p`` lands on ``q``). The ideal
fold is therefore: the cloth *carried* by the gripper reflected across that line, everything
else unchanged. Comparing the simulated result with it says whether the simulation folded,
dragged, rotated or crumpled the garment, for any class and any plan step, with no
per-garment reference.

What is carried: the cloth on the pick side of the crease that hangs together with what the
gripper holds, i.e. the connected pieces (over the mesh's edges, on the pick side) that
contain a held vertex. When the grasp reports the vertices it held (the simulation does),
those are the held ones: a gripper spread along its jaw line through every layer of a stack
carries the whole doubled leg, and an ideal seeded only at the pick point would carry the
piece of the top layer there and leave the rest where it lay. Otherwise the held ones are
the vertices within the gripper's reach of the pick point, whatever their height (folding a
garment that is already folded grasps all its layers). A piece that is on the pick side but
joined to the rest only across the crease (the other leg of a diagonal fold) stays.

The three figures (:class:`FoldFidelity`):

* ``iou``: intersection over union of the folded silhouette seen from above with the ideal
  one. Silhouettes are the cloth's triangles rasterised in the table plane on a 2 mm grid
  (an orthographic overhead view: exact reflection, no segmentation errors);
* ``on_top_fraction``: of the carried vertices that end up over the rest of the garment (and
  lay away from the crease), the share lying above every layer of the rest there: 1.0 is a
  flap on top, 0.0 a flap pushed into or under the layer below;
* ``residual_stretch``: the largest relative elongation of a mesh edge after the fold (0.05 is
  5 %), with ``stretch_p95`` its 95th percentile.

Frames: ``world`` = Baxter's base frame, z up [m]; only x, y matter for the silhouettes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from skeleton.errors import InputError

#: A fold whose silhouette overlaps its ideal less than this is an execution failure (the
#: issue's worst acceptable fold): the garment was dragged, rotated or crumpled, not folded.
MIN_FOLD_IOU = 0.8

#: Grid resolution of the silhouettes [m per cell] (the overhead camera sees ~1.9 mm/px).
GRID_M = 0.002


@dataclass(frozen=True)
class FoldLine:
    """The crease of the ideal fold of ``pick -> place``: their perpendicular bisector.

    pick_xy, place_xy : (2,) world x, y [m] of the pick and place points.
    """

    pick_xy: np.ndarray
    place_xy: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.pick_xy, dtype=float).reshape(-1)[:2]
        q = np.asarray(self.place_xy, dtype=float).reshape(-1)[:2]
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise InputError(f"pick {p} and place {q} must be finite")
        if float(np.linalg.norm(q - p)) < 1e-6:
            raise InputError(f"pick and place coincide at {p}: a fold needs them apart")
        object.__setattr__(self, "pick_xy", p)
        object.__setattr__(self, "place_xy", q)

    @property
    def normal(self) -> np.ndarray:
        """Unit vector from pick to place."""
        d = self.place_xy - self.pick_xy
        return np.asarray(d / np.linalg.norm(d))

    @property
    def midpoint(self) -> np.ndarray:
        return np.asarray(0.5 * (self.pick_xy + self.place_xy))

    def signed_distance_m(self, xy: np.ndarray) -> np.ndarray:
        """(N,) distance [m] of points (N, 2+) from the crease; negative on the pick side."""
        pts = np.asarray(xy, dtype=float)[:, :2]
        return np.asarray((pts - self.midpoint) @ self.normal)

    def reflect(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) mirror images of points (N, 2+) across the crease."""
        pts = np.asarray(xy, dtype=float)[:, :2]
        return np.asarray(pts - 2.0 * self.signed_distance_m(pts)[:, None] * self.normal)


@dataclass(frozen=True)
class FoldFidelity:
    """Figures of one fold against its ideal (see the module docstring).

    iou : silhouette IoU with the ideal fold, in [0, 1].
    on_top_fraction : share of the overlapping carried vertices on top of the rest; 0.0 when
        none overlaps though the ideal flap would, ``None`` when the ideal flap lies over
        nothing either (nothing to be on top of).
    residual_stretch / stretch_p95 : max and 95th percentile of the edge strain after the fold.
    carried_vertices : vertices of the ideal fold's flap.
    overlapping_vertices : carried vertices (away from the crease) over the rest after the fold.
    """

    iou: float
    on_top_fraction: float | None
    residual_stretch: float
    stretch_p95: float
    carried_vertices: int
    overlapping_vertices: int
    silhouettes: FoldSilhouettes | None = field(default=None, repr=False, compare=False)

    def to_json_dict(self) -> dict[str, float | int | None]:
        return {
            "fold_iou": self.iou,
            "fold_on_top_fraction": self.on_top_fraction,
            "fold_residual_stretch": self.residual_stretch,
            "fold_stretch_p95": self.stretch_p95,
            "fold_carried_vertices": self.carried_vertices,
            "fold_overlapping_vertices": self.overlapping_vertices,
        }


def _check_positions(name: str, p: np.ndarray, n_vertices: int) -> np.ndarray:
    arr = np.asarray(p, dtype=float)
    if arr.shape != (n_vertices, 3):
        raise InputError(f"{name} must be ({n_vertices}, 3) vertex positions, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or inf")
    return arr


def _edges(triangles: np.ndarray) -> np.ndarray:
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def carried_vertices(
    triangles: np.ndarray,
    p_world_before: np.ndarray,
    line: FoldLine,
    *,
    reach_m: float,
    held: np.ndarray | None = None,
) -> np.ndarray:
    """(N,) bool: the vertices the ideal fold lifts over the crease.

    Strategy: keep the mesh edges whose both ends lie on the pick side, label the connected
    pieces they form (scipy's connected components), and take every piece with a held vertex:
    one of ``held`` (indices of the vertices the grasp held) on the pick side, or, without
    any, one within ``reach_m`` (horizontally) of the pick point.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pos = np.asarray(p_world_before, dtype=float)
    n = pos.shape[0]
    pick_side = line.signed_distance_m(pos) < 0.0
    e = _edges(np.asarray(triangles))
    keep = pick_side[e[:, 0]] & pick_side[e[:, 1]]
    e = e[keep]
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    near = np.zeros(n, dtype=bool)
    if held is not None:
        near[np.asarray(held, dtype=np.int64)] = True
        near &= pick_side
    if not near.any():
        near = pick_side & (np.linalg.norm(pos[:, :2] - line.pick_xy, axis=1) <= reach_m)
    if not near.any():
        d = np.where(pick_side, np.linalg.norm(pos[:, :2] - line.pick_xy, axis=1), np.inf)
        if not np.isfinite(d.min()):
            return np.zeros(n, dtype=bool)
        near = np.zeros(n, dtype=bool)
        near[int(np.argmin(d))] = True
    return np.asarray(pick_side & np.isin(label, np.unique(label[near])))


@dataclass(frozen=True)
class _Grid:
    """A table-plane raster: cell (row, col) covers x in origin + col * GRID_M (and y alike)."""

    origin_xy: np.ndarray
    shape: tuple[int, int]

    @staticmethod
    def covering(*clouds: np.ndarray, margin_m: float = 0.02) -> _Grid:
        pts = np.concatenate([np.asarray(c, dtype=float)[:, :2] for c in clouds])
        lo = pts.min(axis=0) - margin_m
        hi = pts.max(axis=0) + margin_m
        cols, rows = (int(np.ceil(v)) + 1 for v in (hi - lo) / GRID_M)
        return _Grid(lo, (rows, cols))

    def rasterise(self, xy: np.ndarray, triangles: np.ndarray) -> np.ndarray:
        """(rows, cols) bool: cells covered by the triangles of vertex positions ``xy``."""
        import cv2

        shift = 4  # sub-cell precision of cv2's rasteriser (1/16 cell)
        mask = np.zeros(self.shape, dtype=np.uint8)
        if len(triangles) == 0:
            return mask.astype(bool)
        cells = (np.asarray(xy, dtype=float)[:, :2] - self.origin_xy) / GRID_M
        fixed = np.round(cells * (1 << shift)).astype(np.int32)
        # one call per triangle: a single fillPoly of many polygons fills their overlaps by
        # the even-odd rule, which punches holes where folded layers overlap
        for t in np.asarray(triangles):
            cv2.fillConvexPoly(mask, fixed[t], 1, lineType=cv2.LINE_8, shift=shift)
        return mask.astype(bool)

    def cell_centres_xy(self) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = self.shape
        x = self.origin_xy[0] + np.arange(cols) * GRID_M
        y = self.origin_xy[1] + np.arange(rows) * GRID_M
        return np.meshgrid(x, y)


@dataclass(frozen=True)
class FoldSilhouettes:
    """Before, after and ideal silhouettes on one table-plane grid (row = y, col = x)."""

    before: np.ndarray
    after: np.ndarray
    ideal: np.ndarray
    origin_xy: np.ndarray

    def iou(self) -> float:
        union = int(np.count_nonzero(self.after | self.ideal))
        return float(np.count_nonzero(self.after & self.ideal)) / union if union else 1.0


def fold_silhouettes(
    triangles: np.ndarray,
    p_world_before: np.ndarray,
    p_world_after: np.ndarray,
    line: FoldLine,
    carried: np.ndarray,
) -> FoldSilhouettes:
    """Rasterise the cloth before and after the fold and the ideal fold of ``carried``.

    The ideal keeps the triangles without a carried vertex where they were; a triangle with
    one keeps its part on the place side of the crease and has its pick-side part mirrored
    (the reflection of "triangle and pick side" is "mirrored triangle and place side").
    """
    tri = np.asarray(triangles)
    before = np.asarray(p_world_before, dtype=float)
    mirrored = line.reflect(before)
    grid = _Grid.covering(before, np.asarray(p_world_after), mirrored)
    touches = carried[tri].any(axis=1)
    gx, gy = grid.cell_centres_xy()
    place_side = line.signed_distance_m(np.column_stack([gx.ravel(), gy.ravel()])) >= 0
    place_side = place_side.reshape(grid.shape)
    flap = grid.rasterise(before, tri[touches])
    ideal = (
        grid.rasterise(before, tri[~touches])
        | (flap & place_side)
        | (grid.rasterise(mirrored, tri[touches]) & place_side)
    )
    return FoldSilhouettes(
        before=grid.rasterise(before, tri),
        after=grid.rasterise(p_world_after, tri),
        ideal=ideal,
        origin_xy=grid.origin_xy,
    )


def _heights_below(
    query_xy: np.ndarray, p_world: np.ndarray, triangles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For each query point (Q, 2): whether a triangle lies under it and the highest such
    triangle's height there [m] (barycentric interpolation; -inf when none)."""
    a, b, c = (p_world[triangles[:, k]] for k in range(3))
    q = query_xy[:, None, :]  # (Q, 1, 2)
    v0, v1 = (b - a)[None, :, :2], (c - a)[None, :, :2]
    v2 = q - a[None, :, :2]
    den = v0[..., 0] * v1[..., 1] - v1[..., 0] * v0[..., 1]
    den = np.where(np.abs(den) < 1e-12, np.nan, den)
    w1 = (v2[..., 0] * v1[..., 1] - v1[..., 0] * v2[..., 1]) / den
    w2 = (v0[..., 0] * v2[..., 1] - v2[..., 0] * v0[..., 1]) / den
    w0 = 1.0 - w1 - w2
    inside = (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
    z = w0 * a[None, :, 2] + w1 * b[None, :, 2] + w2 * c[None, :, 2]
    z = np.where(inside, z, -np.inf)
    return inside.any(axis=1), z.max(axis=1, initial=-np.inf)


def edge_strain(rest_xy: np.ndarray, p_world: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Relative elongation ``|e| / |e_rest| - 1`` of every unique mesh edge."""
    e = _edges(np.asarray(triangles))
    rest = np.linalg.norm(rest_xy[e[:, 0]] - rest_xy[e[:, 1]], axis=1)
    now = np.linalg.norm(p_world[e[:, 0]] - p_world[e[:, 1]], axis=1)
    return np.asarray(now / np.maximum(rest, 1e-12) - 1.0)


def measure_fold(
    vertices_m: np.ndarray,
    triangles: np.ndarray,
    p_world_before: np.ndarray,
    p_world_after: np.ndarray,
    p_world_pick: np.ndarray,
    p_world_place: np.ndarray,
    *,
    reach_m: float,
    held: np.ndarray | None = None,
    crease_m: float = 0.04,
    above_m: float = 0.001,
) -> FoldFidelity:
    """Compare one fold with its ideal (module docstring).

    Parameters
    ----------
    vertices_m : (N, 2) rest positions of the mesh in the garment frame [m] (for the strain).
    triangles : (M, 3) vertex indices.
    p_world_before, p_world_after : (N, 3) vertex positions before and after the fold [m].
    p_world_pick, p_world_place : the fold's pick and place points [m] (x, y used).
    reach_m : how far from the pick point the gripper holds the cloth [m].
    held : indices of the vertices the grasp held, when it reports them (the ideal's carried
        part grows from them, :func:`carried_vertices`).
    crease_m : carried vertices this close to the crease [m] do not count for
        ``on_top_fraction`` (the cloth bends over there, level with the layer below).
    above_m : how much higher than the layer below a vertex must lie to be on top [m].
    """
    tri = np.asarray(triangles, dtype=np.int64)
    rest_xy = np.asarray(vertices_m, dtype=float)
    n = rest_xy.shape[0]
    before = _check_positions("p_world_before", p_world_before, n)
    after = _check_positions("p_world_after", p_world_after, n)
    line = FoldLine(np.asarray(p_world_pick), np.asarray(p_world_place))
    carried = carried_vertices(tri, before, line, reach_m=reach_m, held=held)
    sil = fold_silhouettes(tri, before, after, line, carried)
    strain = edge_strain(rest_xy, after, tri)

    rest_tri = tri[~carried[tri].any(axis=1)]
    away = carried & (line.signed_distance_m(before) < -crease_m)
    over, z_below = _heights_below(after[away, :2], after, rest_tri)
    on_top: float | None = None
    if over.any():
        on_top = float(np.mean(after[away, 2][over] > z_below[over] + above_m))
    elif _heights_below(line.reflect(before[away]), before, rest_tri)[0].any():
        on_top = 0.0  # the ideal flap lies over the rest, the simulated one lies beside it
    return FoldFidelity(
        iou=sil.iou(),
        on_top_fraction=on_top,
        residual_stretch=float(max(0.0, strain.max())),
        stretch_p95=float(max(0.0, np.percentile(strain, 95))),
        carried_vertices=int(carried.sum()),
        overlapping_vertices=int(over.sum()),
        silhouettes=sil,
    )


def silhouette_panels(sil: FoldSilhouettes, *, scale: int = 1) -> np.ndarray:
    """(H, 3W + 2 * gap, 3) uint8 picture ``before | after | ideal``, seen from above with the
    robot at the bottom (world +x up the image, +y to the left, as the overhead camera shows
    it). The after panel draws the ideal's outline in red, the ideal panel the after's."""
    import cv2

    def view(mask: np.ndarray) -> np.ndarray:
        # grid rows are y, columns x: transpose, then x grows upwards and y to the left
        return np.asarray(mask.T[::-1, ::-1])

    def outline(mask: np.ndarray) -> np.ndarray:
        m = mask.astype(np.uint8)
        return np.asarray(cv2.morphologyEx(m, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)) > 0)

    before, after, ideal = (view(m) for m in (sil.before, sil.after, sil.ideal))
    panels = []
    for mask, other in ((before, None), (after, ideal), (ideal, after)):
        img = np.full((*mask.shape, 3), 235, dtype=np.uint8)
        img[mask] = (40, 80, 170)
        if other is not None:
            img[outline(other)] = (220, 30, 30)
        panels.append(img)
    gap = np.full((before.shape[0], 6, 3), 255, dtype=np.uint8)
    out = np.concatenate([panels[0], gap, panels[1], gap, panels[2]], axis=1)
    if scale != 1:
        out = cv2.resize(out, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    return out
