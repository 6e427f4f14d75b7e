"""A deformable garment in PyBullet: a mass-spring cloth whose mesh is cut from a garment outline.

Why we triangulate the outline ourselves: the skeleton issue's generator describes a garment as
a 2-D polygon (:class:`skeleton.garment_shapes.GarmentShape`) with ground-truth semantic points.
Meshing exactly that polygon makes the simulated garment, the synthetic images and the ground
truth agree, and it keeps a map from every cloth vertex back to garment-frame coordinates, so the
simulated oracle operator knows where the sleeve end *is* after a fold moved it.

Why PyBullet's deformable world (``RESET_USE_DEFORMABLE_WORLD``): it is the only soft-body world
in PyBullet that anchors cloth nodes to the links of a multibody robot and that handles cloth
self-collision, which a fold needs so the folded sleeve lies *on* the body rather than through it.
Its mass-spring model is stiff and explodes easily, so the parameters below were tuned for a
0.2 kg garment at a physics step of 1/120 s, and :meth:`Cloth.check_stable` stops a run with a
clear :class:`ClothSimulationError` when it does blow up.

Frames: ``world`` is Baxter's base frame (x forward, y left, z up) [m]. The garment frame is the
generator's: x to the viewer's right, y towards the neck/waist, z out of the table [m].
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from baxter.errors import BackendError
from skeleton.camera import CameraModel
from skeleton.errors import InputError

_log = logging.getLogger(__name__)


class ClothSimulationError(BackendError):
    """The cloth simulation became unstable (NaN, runaway extent or vertex speed)."""


# -- mesh ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClothMesh:
    """A triangle mesh of a flat garment in its own frame.

    Attributes
    ----------
    vertices_m : (N, 2) float, vertex positions in the garment frame [m].
    triangles : (M, 3) int, counter-clockwise vertex indices.
    """

    vertices_m: np.ndarray = field(repr=False)
    triangles: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        v = np.array(self.vertices_m, dtype=float)
        t = np.array(self.triangles, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            raise InputError(f"vertices_m must be (N>=3, 2), got {v.shape}")
        if t.ndim != 2 or t.shape[1] != 3 or t.shape[0] < 1:
            raise InputError(f"triangles must be (M>=1, 3), got {t.shape}")
        if t.min() < 0 or t.max() >= v.shape[0]:
            raise InputError("triangles reference vertices that do not exist")
        if not np.all(np.isfinite(v)):
            raise InputError("vertices_m contains NaN or inf")
        v.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "vertices_m", v)
        object.__setattr__(self, "triangles", t)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices_m.shape[0])

    def triangle_areas_m2(self) -> np.ndarray:
        """(M,) signed areas [m^2]; positive for counter-clockwise triangles."""
        a, b, c = (self.vertices_m[self.triangles[:, k]] for k in range(3))
        return 0.5 * (
            (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        )

    def area_m2(self) -> float:
        return float(self.triangle_areas_m2().sum())

    def boundary_edges(self) -> np.ndarray:
        """(K, 2) vertex pairs of the edges used by exactly one triangle."""
        e = np.concatenate(
            [self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]]
        )
        key = np.sort(e, axis=1)
        uniq, counts = np.unique(key, axis=0, return_counts=True)
        return uniq[counts == 1]

    def point_weights(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Three vertex indices and weights (summing to 1) that interpolate the mesh point
        nearest ``xy_m`` (garment plane [m]).

        Why: a semantic part (a sleeve end's middle, the crotch) lies between vertices of a
        4 cm mesh; its nearest vertex is up to half an edge away, which is 0.02-0.06 of a
        garment's size and enough to fail a proposal judged against it. Inside a triangle
        the weights are its barycentric coordinates, so the point follows the deformed cloth;
        outside (a point on the outline between two boundary vertices, or just beyond it) it
        is the nearest point of the nearest boundary edge.
        """
        q = np.asarray(xy_m, dtype=float).reshape(2)
        v = self.vertices_m
        a, b, c = (v[self.triangles[:, k]] for k in range(3))
        den = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
        den = np.where(np.abs(den) < 1e-15, np.nan, den)
        w0 = ((b[:, 1] - c[:, 1]) * (q[0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (q[1] - c[:, 1])) / den
        w1 = ((c[:, 1] - a[:, 1]) * (q[0] - c[:, 0]) + (a[:, 0] - c[:, 0]) * (q[1] - c[:, 1])) / den
        w2 = 1.0 - w0 - w1
        inside = np.flatnonzero((w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9))
        if inside.size:
            t = int(inside[0])
            weights = np.clip(np.array([w0[t], w1[t], w2[t]]), 0.0, 1.0)
            return self.triangles[t].copy(), weights / weights.sum()
        edges = self.boundary_edges()
        p0, p1 = v[edges[:, 0]], v[edges[:, 1]]
        seg = p1 - p0
        t_along = np.clip(
            ((q - p0) * seg).sum(axis=1) / np.maximum((seg * seg).sum(axis=1), 1e-18), 0.0, 1.0
        )
        closest = p0 + t_along[:, None] * seg
        k = int(np.argmin(np.linalg.norm(closest - q, axis=1)))
        i, j = (int(x) for x in edges[k])
        return np.array([i, j, j]), np.array([1.0 - t_along[k], t_along[k], 0.0])

    def edge_lengths_m(self) -> np.ndarray:
        """Lengths [m] of all unique edges."""
        e = np.concatenate(
            [self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]]
        )
        uniq = np.unique(np.sort(e, axis=1), axis=0)
        return np.asarray(
            np.linalg.norm(self.vertices_m[uniq[:, 0]] - self.vertices_m[uniq[:, 1]], axis=1)
        )


def polygon_area_m2(outline_m: np.ndarray) -> float:
    """Signed shoelace area [m^2] of a closed polygon (positive when counter-clockwise)."""
    x, y = outline_m[:, 0], outline_m[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _points_in_polygon(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    from skimage.measure import points_in_poly

    return np.asarray(points_in_poly(points, outline), dtype=bool)


def _distance_to_polyline(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """(P,) distance [m] of each point to the closed polygon's boundary."""
    a = outline
    b = np.roll(outline, -1, axis=0)
    ab = b - a  # (S, 2)
    ap = points[:, None, :] - a[None, :, :]  # (P, S, 2)
    denom = np.maximum((ab**2).sum(axis=1), 1e-18)
    s = np.clip((ap * ab[None]).sum(axis=2) / denom[None], 0.0, 1.0)
    closest = a[None] + s[..., None] * ab[None]
    return np.asarray(np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1))


def _resample_boundary(outline: np.ndarray, spacing_m: float, *, corner_deg: float) -> np.ndarray:
    """Points along the closed outline about ``spacing_m`` apart, keeping its sharp corners."""
    prev = np.roll(outline, 1, axis=0)
    nxt = np.roll(outline, -1, axis=0)
    d_in = outline - prev
    d_out = nxt - outline
    cos_turn = (d_in * d_out).sum(axis=1) / np.maximum(
        np.linalg.norm(d_in, axis=1) * np.linalg.norm(d_out, axis=1), 1e-18
    )
    corners = np.flatnonzero(cos_turn < math.cos(math.radians(corner_deg)))
    if corners.size == 0:
        corners = np.array([0])
    pieces: list[np.ndarray] = []
    n = outline.shape[0]
    for k, start in enumerate(corners):
        stop = corners[(k + 1) % corners.size]
        idx = np.arange(start, start + ((stop - start) % n or n) + 1) % n
        chain = outline[idx]
        seg = np.linalg.norm(np.diff(chain, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        count = max(1, round(s[-1] / spacing_m))
        targets = np.linspace(0.0, s[-1], count + 1)[:-1]  # the end corner starts the next chain
        pieces.append(
            np.column_stack(
                [np.interp(targets, s, chain[:, 0]), np.interp(targets, s, chain[:, 1])]
            )
        )
    return np.concatenate(pieces)


def triangulate_outline(
    outline_m: np.ndarray, *, edge_m: float = 0.04, corner_deg: float = 35.0
) -> ClothMesh:
    """Mesh the interior of a simple polygon with near-equilateral triangles of side ``edge_m``.

    Strategy: sample the boundary every ``edge_m`` (keeping corners sharper than ``corner_deg``),
    fill the interior with a hexagonal lattice of the same spacing, drop lattice points closer
    than ``0.55 * edge_m`` to the boundary (they would make slivers), Delaunay-triangulate all
    points, splitting boundary segments that Delaunay skipped until every one is an edge
    (a conforming triangulation), and keep the triangles whose centroid lies inside the sampled
    outline (this removes the triangles across concave notches such as the armpits and neck).

    Parameters
    ----------
    outline_m : (N, 2) float, the garment outline [m], counter-clockwise or clockwise.
    edge_m : target edge length [m]; 0.02-0.06 is sensible for a garment.
    corner_deg : boundary vertices that turn by more than this [deg] are kept exactly.
    """
    from scipy.spatial import Delaunay

    outline = np.asarray(outline_m, dtype=float)
    if outline.ndim != 2 or outline.shape[1] != 2 or outline.shape[0] < 3:
        raise InputError(f"outline_m must be an (N>=3, 2) polygon, got shape {outline.shape}")
    if not np.all(np.isfinite(outline)):
        raise InputError("outline_m contains NaN or inf")
    if not 0.005 <= edge_m <= 0.5:
        raise InputError(f"edge_m must be in [0.005, 0.5] m, got {edge_m}")
    if polygon_area_m2(outline) < 0:
        outline = outline[::-1]
    span = np.ptp(outline, axis=0)
    if min(span) < 2 * edge_m:
        raise InputError(
            f"outline ({span[0]:.3f} x {span[1]:.3f} m) is too small for edge_m={edge_m}"
        )

    boundary = _resample_boundary(outline, edge_m, corner_deg=corner_deg)
    dy = edge_m * math.sqrt(3) / 2
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    rows = np.arange(lo[1] + dy / 2, hi[1], dy)
    lattice: list[np.ndarray] = []
    for r, y in enumerate(rows):
        xs = np.arange(lo[0] + (edge_m / 2 if r % 2 else 0.0), hi[0], edge_m)
        lattice.append(np.column_stack([xs, np.full_like(xs, y)]))
    interior = np.concatenate(lattice) if lattice else np.empty((0, 2))
    if interior.size:
        interior = interior[_points_in_polygon(interior, outline)]
    if interior.size:
        interior = interior[_distance_to_polyline(interior, outline) > 0.55 * edge_m]
    # Conforming Delaunay: split every boundary segment that is not a Delaunay edge at its
    # midpoint until all are, so the triangles kept below tile the polygon without gaps.
    for _ in range(8):
        points = np.concatenate([boundary, interior])
        tri = Delaunay(points).simplices
        edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
        nb = boundary.shape[0]
        seg = np.sort(np.column_stack([np.arange(nb), (np.arange(nb) + 1) % nb]), axis=1)
        have = {(int(a), int(b)) for a, b in edges}
        missing = [i for i, (a, b) in enumerate(seg) if (int(a), int(b)) not in have]
        if not missing:
            break
        mids = {i: (boundary[i] + boundary[(i + 1) % nb]) / 2 for i in missing}
        refined: list[np.ndarray] = []
        for i in range(nb):
            refined.append(boundary[i])
            if i in mids:
                refined.append(mids[i])
        boundary = np.asarray(refined)
    a, b, c = points[tri[:, 0]], points[tri[:, 1]], points[tri[:, 2]]
    centroid_inside = _points_in_polygon((a + b + c) / 3, boundary)
    tri = tri[centroid_inside]
    a, b, c = points[tri[:, 0]], points[tri[:, 1]], points[tri[:, 2]]
    # Orient counter-clockwise and drop degenerate triangles.
    area = 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    tri = np.where((area < 0)[:, None], tri[:, [0, 2, 1]], tri)
    tri = tri[np.abs(area) > 1e-4 * edge_m**2]
    used = np.unique(tri)
    remap = np.full(points.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    return ClothMesh(vertices_m=points[used], triangles=remap[tri])


# -- parameters ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClothParams:
    """Material and solver settings of the simulated garment (PyBullet mass-spring model).

    Why these values (measured in ``benchmarks/fold_fidelity.py`` and ``docs/simulation.md``;
    they hold for 0.2 kg garments meshed at 3.5 cm with a physics step of 1/240 s):

    * ``elastic_stiffness`` 50 N/m per edge: PyBullet integrates the springs explicitly, so
      the step bounds it. At 30 N/m a garment hanging from the gripper stretched by a quarter
      near the grip and kept up to a fifth of it after the fold; 50 N/m halves that, and
      100 N/m diverged for two of five classes.
    * ``collision_margin_m`` 6 mm: PyBullet's cloth self-collision picks the contact normal
      from the side a vertex is on, so a vertex that once crosses the layer below is pushed
      through it, and a flap lying on a layer sank through it within a second or two at
      4-5 mm. At 6 mm (layers twice that apart) 95 % of a flap still lay on top 3.5 s after
      an ideal fold; thicker layers make folding a folded garment stretch the outer layer
      round the inner one.
    * ``damping_stiffness`` 0.1 (implicit, damps the neighbours' relative velocities): at
      0.05 a fold of a folded garment diverged in about one run of ten; at 0.3 and more the
      cloth settled slowly and stood off the table. 0.2 slows a skirt's flap sinking into the
      layer below after the release (fresh seeds 500-509: on top 0.71 instead of 0.42 at
      worst, stretch p95 at most 0.045), but on trousers tuning seed 1 the leg onto leg lay only
      half on top and the fold onto the stack failed (``docs/simulation.md``), so 0.2 is the
      skirt's alone (:attr:`baxter.sim_backend.SimOptions.class_cloth`).
    * ``friction`` 1.0 (cloth on cloth; 2.0 on the table, :class:`~baxter.sim_scene.SceneConfig`):
      the layer below must grip the table harder than the flap grips it, or laying the flap
      down drags the whole garment along.
    * ``repulsion_stiffness`` 0.5 N/m (PyBullet's default): after the contact solve, Bullet
      pushes a vertex inside a face's margin out with the spring ``k d`` (``d`` its depth in
      the margin; ``btSoftBody::applyRepulsionForce``). At 0.5 N/m that is a few mN, less than
      a vertex's weight (about 11 mN), so it cannot hold a flap up by itself; 5 N/m was tried
      on the skirt's flap sinking into the layer below and changed it within the scatter of
      the process history (``docs/simulation.md``), so the default stays; 5 N/m for the
      trousers and shorts kept their flaps on top at rest but changed the folds themselves
      (fold7), and a lighter cloth is stiffer springs and repulsion together (fold9). A cloth
      at rest is held by :meth:`Cloth.pin` instead.
    """

    mass_kg: float = 0.2
    elastic_stiffness: float = 50.0  # spring stiffness per edge [N/m]
    damping_stiffness: float = 0.1
    bending_stiffness: float = 0.5
    friction: float = 1.0  # PyBullet's kDF: cloth-cloth = kDF^2, cloth-table = kDF * table's
    collision_margin_m: float = 0.006
    #: PyBullet's self-collision repulsion spring [N/m] (``repulsionStiffness``; 0.5 is its
    #: default).
    repulsion_stiffness: float = 0.5
    self_collision: bool = True
    #: stability guard: the cloth's bounding-box diagonal may grow to at most this multiple of
    #: its rest diagonal (plus 0.2 m) and no vertex may move faster than ``max_speed_mps``.
    max_extent_ratio: float = 3.0
    max_speed_mps: float = 25.0

    def __post_init__(self) -> None:
        for name in (
            "mass_kg",
            "elastic_stiffness",
            "damping_stiffness",
            "repulsion_stiffness",
            "max_extent_ratio",
            "max_speed_mps",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"ClothParams.{name} must be finite and > 0, got {value!r}")
        for name in ("bending_stiffness", "friction", "collision_margin_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"ClothParams.{name} must be finite and >= 0, got {value!r}")


def garment_to_world(
    *, p_world_centre: tuple[float, float, float], yaw_rad: float = 0.0
) -> np.ndarray:
    """``T_world_garment`` (4x4) of a garment lying flat with its centre at ``p_world_centre``.

    At ``yaw_rad = 0`` the garment's "up" (neck/waist) points away from the robot (world +x)
    and its right (garment +x) points to world -y, which is how the overhead camera
    (:meth:`skeleton.camera.CameraModel.overhead`) shows it upright. ``yaw_rad`` turns it
    counter-clockwise seen from above.
    """
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    R0 = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = Rz @ R0
    T[:3, 3] = p_world_centre
    return T


# -- the soft body ------------------------------------------------------------------------------


class Cloth:
    """A garment soft body in one PyBullet client (which must be a deformable world).

    Parameters
    ----------
    client_id : the PyBullet physics client (never the global default).
    mesh : the garment mesh in its frame.
    T_world_garment : (4, 4) pose of the laid-down garment frame (:func:`garment_to_world`).
    parts_m : ground-truth semantic points in the garment frame [m] (name -> (x, y)).
    params : material and guard settings.
    rgba : colour of the cloth (multiplies the texture, so white for a textured cloth).
    texture_rgb : optional (H, W, 3) uint8 fabric texture over the mesh's bounding box in the
        garment frame (row 0 at the smallest garment y), see :mod:`baxter.cloth_texture`.
    """

    def __init__(
        self,
        client_id: int,
        mesh: ClothMesh,
        *,
        T_world_garment: np.ndarray,
        parts_m: Mapping[str, tuple[float, float]] | None = None,
        params: ClothParams | None = None,
        rgba: tuple[float, float, float, float] = (0.15, 0.3, 0.75, 1.0),
        texture_rgb: np.ndarray | None = None,
    ) -> None:
        import pybullet as p

        self._p = p
        self._cid = client_id
        self.mesh = mesh
        self.params = params if params is not None else ClothParams()
        T = np.asarray(T_world_garment, dtype=float)
        if T.shape != (4, 4):
            raise InputError(f"T_world_garment must be 4x4, got {T.shape}")
        self.T_world_garment = T
        xyz = np.column_stack([mesh.vertices_m, np.zeros(mesh.n_vertices)])
        self.p_world_rest = (T[:3, :3] @ xyz.T).T + T[:3, 3]
        lo, hi = mesh.vertices_m.min(axis=0), mesh.vertices_m.max(axis=0)
        self.uv = (mesh.vertices_m - lo) / np.maximum(hi - lo, 1e-9)
        self.rgba = rgba
        self.texture_rgb = texture_rgb
        self.body_id = self._load(self.p_world_rest)
        p.changeVisualShape(
            self.body_id,
            -1,
            rgbaColor=list(rgba),
            flags=p.VISUAL_SHAPE_DOUBLE_SIDED,
            physicsClientId=client_id,
        )
        if texture_rgb is not None:
            self._apply_texture(texture_rgb)
        # Map our vertices to PyBullet's simulation nodes (the obj loader may reorder them).
        from scipy.spatial import cKDTree

        nodes = self._raw_nodes()
        dist, idx = cKDTree(nodes).query(self.p_world_rest)
        if float(dist.max()) > 1e-4:
            raise ClothSimulationError(
                f"PyBullet changed the cloth mesh on load (vertex offset {dist.max():.4f} m)"
            )
        self._node_of_vertex = np.asarray(idx, dtype=np.int64)
        self._rest_diag_m = float(np.linalg.norm(np.ptp(self.p_world_rest, axis=0)))
        self._edge_m = float(np.median(mesh.edge_lengths_m()))
        self._last_positions = self.p_world_rest.copy()
        self._last_time_s: float | None = None
        self._anchors: list[int] = []
        self._pins: list[int] = []
        self.anchored_vertices: np.ndarray = np.empty(0, dtype=np.int64)
        self._part_vertex: dict[str, int] = {}
        self._part_weights: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name, xy in (parts_m or {}).items():
            d = np.linalg.norm(mesh.vertices_m - np.asarray(xy, dtype=float), axis=1)
            self._part_vertex[name] = int(np.argmin(d))
            self._part_weights[name] = mesh.point_weights(np.asarray(xy, dtype=float))

    def _load(self, p_world: np.ndarray) -> int:
        p = self._p
        fd, path = tempfile.mkstemp(prefix="foldtree_cloth_", suffix=".obj")
        try:
            with os.fdopen(fd, "w") as f:
                f.write("# foldtree garment mesh\n")
                f.writelines(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in p_world)
                f.writelines(f"vt {u:.6f} {v:.6f}\n" for u, v in self.uv)
                f.writelines(
                    f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}\n"
                    for a, b, c in self.mesh.triangles
                )
            prm = self.params
            body = p.loadSoftBody(
                path,
                basePosition=[0, 0, 0],
                mass=prm.mass_kg,
                useNeoHookean=0,
                useMassSpring=1,
                useBendingSprings=1,
                springElasticStiffness=prm.elastic_stiffness,
                springDampingStiffness=prm.damping_stiffness,
                springDampingAllDirections=1,
                springBendingStiffness=prm.bending_stiffness,
                useSelfCollision=int(prm.self_collision),
                frictionCoeff=prm.friction,
                collisionMargin=prm.collision_margin_m,
                useFaceContact=1,
                repulsionStiffness=prm.repulsion_stiffness,
                physicsClientId=self._cid,
            )
        finally:
            os.unlink(path)
        if body < 0:
            raise ClothSimulationError("PyBullet refused to load the cloth soft body")
        # Never let Bullet deactivate the garment. Why: a settled cloth fell asleep after ~2 s
        # at rest; anchors then dragged only the grasped nodes while all others stayed frozen,
        # so a "fold" was a patch of 4-6 vertices stretched across the table at table height.
        p.changeDynamics(
            body,
            -1,
            activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=self._cid,
        )
        return int(body)

    def _apply_texture(self, texture_rgb: np.ndarray) -> None:
        import cv2

        tex = np.asarray(texture_rgb)
        if tex.ndim != 3 or tex.shape[2] != 3 or tex.dtype != np.uint8:
            raise InputError(f"texture_rgb must be (H, W, 3) uint8, got {tex.shape} {tex.dtype}")
        fd, path = tempfile.mkstemp(prefix="foldtree_cloth_", suffix=".png")
        os.close(fd)
        try:
            # TinyRenderer samples texture rows bottom-up: store row 0 (v = 0) last.
            if not cv2.imwrite(path, np.ascontiguousarray(tex[::-1, :, ::-1])):
                raise ClothSimulationError(f"could not write the cloth texture {path}")
            tex_id = self._p.loadTexture(path, physicsClientId=self._cid)
        finally:
            os.unlink(path)
        self._p.changeVisualShape(
            self.body_id,
            -1,
            textureUniqueId=tex_id,
            rgbaColor=[1, 1, 1, 1],
            flags=self._p.VISUAL_SHAPE_DOUBLE_SIDED,
            physicsClientId=self._cid,
        )

    def _raw_nodes(self) -> np.ndarray:
        _, pos = self._p.getMeshData(
            self.body_id, -1, flags=self._p.MESH_DATA_SIMULATION_MESH, physicsClientId=self._cid
        )
        return np.asarray(pos, dtype=float).reshape(-1, 3)

    def node_positions(self) -> np.ndarray:
        """(M, 3) PyBullet's simulation nodes [m], in PyBullet's order (not :attr:`mesh`'s):
        what :meth:`set_node_positions` of the same cloth in another client takes."""
        return self._raw_nodes()

    def set_node_positions(self, nodes: np.ndarray) -> None:
        """Move every node to ``nodes`` (:meth:`node_positions`), for a copy of the cloth that
        is rendered and never stepped."""
        self._p.resetMeshData(
            self.body_id,
            vertices=np.asarray(nodes, dtype=float).tolist(),
            physicsClientId=self._cid,
        )

    # -- state ----------------------------------------------------------------------------------

    def positions_world(self) -> np.ndarray:
        """(N, 3) current world positions [m] of the mesh vertices (in :attr:`mesh` order)."""
        return self._raw_nodes()[self._node_of_vertex]

    def check_stable(self, sim_time_s: float) -> np.ndarray:
        """Raise :class:`ClothSimulationError` if the cloth blew up; return the positions.

        Checks for NaN/inf, a bounding box grown beyond ``max_extent_ratio`` times the rest size,
        and vertex speeds (from the previous check) above ``max_speed_mps``.
        """
        pos = self.positions_world()
        prm = self.params
        if not np.all(np.isfinite(pos)):
            raise ClothSimulationError(
                f"cloth simulation diverged at t={sim_time_s:.3f} s: vertex positions are NaN/inf "
                "(reduce the time step or the spring stiffness)"
            )
        diag = float(np.linalg.norm(np.ptp(pos, axis=0)))
        if diag > prm.max_extent_ratio * self._rest_diag_m + 0.2:
            raise ClothSimulationError(
                f"cloth simulation diverged at t={sim_time_s:.3f} s: garment spans {diag:.2f} m, "
                f"more than {prm.max_extent_ratio}x its rest size {self._rest_diag_m:.2f} m "
                "(reduce the time step or the spring stiffness)"
            )
        if self._last_time_s is not None and sim_time_s > self._last_time_s:
            speed = np.linalg.norm(pos - self._last_positions, axis=1) / (
                sim_time_s - self._last_time_s
            )
            vmax = float(speed.max())
            if vmax > prm.max_speed_mps:
                raise ClothSimulationError(
                    f"cloth simulation diverged at t={sim_time_s:.3f} s: a vertex moves at "
                    f"{vmax:.1f} m/s (limit {prm.max_speed_mps} m/s; reduce the time step or the "
                    "spring stiffness)"
                )
        self._last_positions = pos
        self._last_time_s = sim_time_s
        return pos

    # -- ground truth ---------------------------------------------------------------------------

    @property
    def part_names(self) -> tuple[str, ...]:
        return tuple(self._part_vertex)

    def part_vertex(self, part: str) -> int:
        try:
            return self._part_vertex[part]
        except KeyError:
            raise InputError(
                f"unknown part {part!r}; valid: {', '.join(self._part_vertex)}"
            ) from None

    def ground_truth_parts_world(self) -> dict[str, tuple[float, float, float]]:
        """Current world positions [m] of each semantic part: interpolated from the vertices
        around its rest position (:meth:`ClothMesh.point_weights`), so it moves with the
        cloth and is not off by up to half a mesh edge as the nearest vertex is."""
        pos = self.positions_world()
        out: dict[str, tuple[float, float, float]] = {}
        for name, (idx, w) in self._part_weights.items():
            x, y, z = (w[:, None] * pos[idx]).sum(axis=0)
            out[name] = (float(x), float(y), float(z))
        return out

    def ground_truth_parts_px(self, camera: CameraModel) -> dict[str, tuple[float, float]]:
        """The same points as :meth:`ground_truth_parts_world`, projected to pixels ``(x, y)``."""
        return {
            name: camera.world_to_pixel(p) for name, p in self.ground_truth_parts_world().items()
        }

    # -- grasping -------------------------------------------------------------------------------

    @property
    def is_grasped(self) -> bool:
        return bool(self._anchors)

    def grasp(
        self,
        p_world_gripper: np.ndarray,
        *,
        body_id: int,
        link_index: int,
        radius_m: float = 0.03,
        max_height_m: float | None = None,
        jaw_direction_xy: np.ndarray | None = None,
        jaw_reach_m: float = 0.5,
        jaw_depth_m: float = 0.02,
        edge_follow_m: float = 0.0,
    ) -> int:
        """Anchor the cloth a gripper closed at ``p_world_gripper`` holds to ``body_id``'s
        link; returns how many vertices (0: it closed on air).

        ``radius_m`` is the pinch, ``jaw_*`` the line grasp across the fold direction, see
        :func:`baxter.cloth_grasp.grasped_vertices`.
        """
        from baxter.cloth_grasp import JAW_HEIGHT_M, grasped_vertices

        p = self._p
        if self._anchors:
            self.release()
        self.unpin()
        candidates = grasped_vertices(
            self.positions_world(),
            self.mesh.triangles,
            np.asarray(p_world_gripper, dtype=float),
            pinch_m=radius_m,
            max_height_m=JAW_HEIGHT_M if max_height_m is None else max_height_m,
            jaw_direction_xy=jaw_direction_xy,
            jaw_reach_m=jaw_reach_m,
            jaw_depth_m=jaw_depth_m,
            band_m=0.9 * self._edge_m,
            edge_follow_m=edge_follow_m,
        )
        for v in candidates:
            cid = p.createSoftBodyAnchor(
                self.body_id,
                int(self._node_of_vertex[v]),
                body_id,
                link_index,
                physicsClientId=self._cid,
            )
            self._anchors.append(int(cid))
        self.anchored_vertices = candidates
        return int(candidates.size)

    def release(self) -> None:
        """Remove all anchors (the gripper opens)."""
        for cid in self._anchors:
            self._p.removeConstraint(cid, physicsClientId=self._cid)
        self._anchors = []
        self.anchored_vertices = np.empty(0, dtype=np.int64)

    # -- at rest -------------------------------------------------------------------------------

    @property
    def is_pinned(self) -> bool:
        return bool(self._pins)

    def pin(self, body_id: int) -> None:
        """Hold every vertex where it lies, anchored to ``body_id`` (a static body: the table),
        until :meth:`unpin` or the next :meth:`grasp`.

        Why: a cloth lying still on a table stays where it is, but PyBullet's does not: a flap
        laid on a layer creeps down through it while nothing touches it. Bullet's
        self-collision only stops a vertex moving into a face; what pushes it back out of the
        collision margin is the repulsion spring (``ClothParams.repulsion_stiffness``), 3 mN
        at the full 6 mm margin at 0.5 N/m, less than a vertex's weight (5-11 mN), so a vertex
        at rest sinks through the margin until it crosses the face, whose normal then flips
        and pushes it on through (``docs/simulation.md``, fold7). A stiffer spring or a
        lighter cloth holds it but changes the folds themselves, and PyBullet cannot change
        a soft body's springs, margin or mass after loading it; an anchor per vertex holds
        the resting cloth as static friction and the table hold a real one. Pinning does not
        move a vertex: the cloth is what it was when it came to rest.
        """
        if self._pins:
            return
        p = self._p
        self._pins = [
            int(
                p.createSoftBodyAnchor(
                    self.body_id, int(node), body_id, -1, physicsClientId=self._cid
                )
            )
            for node in range(self._raw_nodes().shape[0])
        ]

    def unpin(self) -> None:
        """Let the vertices :meth:`pin` held move again."""
        for cid in self._pins:
            self._p.removeConstraint(cid, physicsClientId=self._cid)
        self._pins = []

    def remove(self) -> None:
        """Delete the soft body from the simulation."""
        self.release()
        self.unpin()
        self._p.removeBody(self.body_id, physicsClientId=self._cid)
