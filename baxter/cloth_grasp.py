"""How the simulated gripper holds a garment: which cloth it grips and how that cloth turns.

Why a model of its own: PyBullet grasps cloth by anchoring mesh vertices to a body, and the
anchored vertices then move rigidly with it. A real pinch holds the cloth along the fingers'
jaw line and lets it pivot about that line; rigid anchoring of a patch instead carried it
translated (so the cloth held before the pinch landed that far beyond the place point) and,
anchored to the gripper link, turned it with the gripper's free yaw (a held hem twisted by
tens of degrees). So the cloth is anchored to a point body (the *grasp proxy*) that follows
the finger tips, and that body turns the held cloth over about the jaw line as the fold
progresses (:class:`FoldGrasp`).

Which cloth (:func:`grasped_vertices`): the jaws close along the line through the pick point
across the fold direction, i.e. parallel to the fold's crease, and hold the cloth within a jaw
depth of it, through all the layers they touch. Of all rigid motions of held cloth only that
of a line parallel to the crease puts it where the ideal fold (a reflection across the
crease, :mod:`baxter.fold_fidelity`) does; holding the whole line, as far as the cloth runs on
from the pinch, is how a person folds a hem or a trouser leg with the hand spread along it.

Frames: ``world`` = Baxter's base frame, z up [m].
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from skeleton.errors import InputError

_log = logging.getLogger(__name__)

#: How far above (or below) the finger tips closed cloth is still held [m]. A garment folded
#: once is not two flat layers 12 mm apart everywhere: the end of a trouser leg laid on the
#: other leg rested 35-45 mm above the table on seed 1 of the benchmark (its end turned under
#: itself), and a reach of 3 cm then held only the lower leg. The fingers closing at the table
#: hold what lies between them up to about their length; 8 cm up is beyond it.
JAW_HEIGHT_M = 0.06


def grasped_vertices(
    p_world: np.ndarray,
    triangles: np.ndarray,
    p_world_tip: np.ndarray,
    *,
    pinch_m: float,
    max_height_m: float = JAW_HEIGHT_M,
    jaw_direction_xy: np.ndarray | None = None,
    jaw_reach_m: float = 0.5,
    jaw_depth_m: float = 0.02,
    band_m: float = 0.035,
    through_layers: bool = True,
    edge_follow_m: float = 0.0,
) -> np.ndarray:
    """Indices of the vertices a gripper closed at ``p_world_tip`` holds.

    Only vertices within ``max_height_m`` of the tip's height count: the fingers pinch all
    the layers they touch, so a folded garment is grasped through its layers. The *pinch* is
    the cloth within ``pinch_m`` (horizontally) of the tip, else the single nearest vertex if
    it lies within ``2 * pinch_m``, else nothing (the gripper closed on air).

    Without ``jaw_direction_xy`` the pinch is all that is held. With it (the fold direction,
    pick -> place) the jaws hold the cloth within ``jaw_depth_m`` of the line through the tip
    across that direction and within ``jaw_reach_m`` of the tip along it, as far as the cloth
    runs on continuously from the pinch: the mesh's connected pieces in a band of ``band_m``
    about the line (wide enough to join the vertices along it) that contain pinched vertices.
    A gap in the garment (between two legs, between a sleeve and the body) ends the hold.
    With ``through_layers`` the jaws also hold every layer lying between them over the stretch
    of the line that held cloth spans, joined to the pinch or not (a folded garment's layers:
    :func:`_with_layers_between_jaws`). With ``edge_follow_m`` the jaws follow an edge that
    curves away from the line towards the place point by up to that much (a skirt's hem
    bulging down in an arc, :func:`_along_a_curved_edge`).

    Parameters
    ----------
    p_world : (N, 3) vertex positions [m]; triangles : (M, 3) vertex indices.
    """
    tip = np.asarray(p_world_tip, dtype=float)
    rel = p_world[:, :2] - tip[:2]
    layers = np.abs(p_world[:, 2] - tip[2]) <= max_height_m
    pinch = np.flatnonzero(layers & (np.linalg.norm(rel, axis=1) <= pinch_m))
    if pinch.size == 0:
        d = np.linalg.norm(p_world - tip, axis=1)
        nearest = int(np.argmin(d))
        if d[nearest] > 2 * pinch_m:
            _log.warning(
                "gripper closed %.3f m from the nearest cloth vertex: nothing grasped", d[nearest]
            )
            return np.empty(0, dtype=np.int64)
        pinch = np.array([nearest])
    if jaw_direction_xy is None:
        return pinch
    n = np.asarray(jaw_direction_xy, dtype=float)[:2]
    n = n / max(float(np.linalg.norm(n)), 1e-12)
    across = np.abs(rel @ n)
    along = np.abs(rel @ np.array([-n[1], n[0]]))
    band = layers & (across <= band_m) & (along <= jaw_reach_m)
    tri = np.asarray(triangles)
    label = _components(tri, band)
    held = np.flatnonzero(band & np.isin(label, label[pinch]) & (across <= jaw_depth_m))
    held = np.union1d(held, pinch[across[pinch] <= jaw_depth_m]) if held.size else pinch
    if edge_follow_m > 0:
        strip = _Strip(rel, n, layers, jaw_reach_m, band_m, jaw_depth_m, edge_follow_m)
        held = np.union1d(held, _along_a_curved_edge(strip, tri, pinch))
    if not through_layers:
        return held
    return _with_layers_between_jaws(held, rel, n, layers, jaw_depth_m)


@dataclass(frozen=True)
class _Strip:
    """The cloth near the jaw line: positions relative to the tip (``rel_xy``, (N, 2) [m]),
    the fold direction ``n`` and the grasp's extents [m] (:func:`grasped_vertices`)."""

    rel_xy: np.ndarray
    n: np.ndarray
    layers: np.ndarray
    reach_m: float
    band_m: float
    depth_m: float
    follow_m: float


def _along_a_curved_edge(strip: _Strip, triangles: np.ndarray, pinch: np.ndarray) -> np.ndarray:
    """The vertices within the jaw depth of the cloth's edge where that edge lies beyond the
    jaw line (towards the place point, by up to ``strip.follow_m``), along the stretch of edge
    that runs on smoothly from the pinch.

    Why: the jaw line is straight, a skirt's hem bulges down in an arc (up to 6 cm between its
    middle and its corners), so a line through the middle of the hem held only its middle
    (9-10 vertices on the two worst folds of seeds 500-509, the corners hanging and the flap
    sinking into the layer below). A hand spread along the hem holds it all. Held cloth moves
    rigidly, turned over about the jaw line and carried from pick to place, which is the ideal
    fold's reflection for every held point, wherever it lies, so holding the curved edge keeps
    the fold exact. Where the cloth already reaches the jaw line (a straight hem, a leg end,
    the pick inside the cloth) nothing is added.
    """
    s = strip.rel_xy @ strip.n  # towards the place point
    t = strip.rel_xy @ np.array([-strip.n[1], strip.n[0]])  # along the jaw line
    near = (
        strip.layers
        & (s >= -strip.band_m)
        & (s <= strip.follow_m + strip.depth_m)
        & (np.abs(t) <= strip.reach_m)
    )
    label = _components(triangles, near)
    piece = near & np.isin(label, label[pinch])
    bins = np.floor(t / (2 * strip.band_m)).astype(np.int64)  # each holds an edge vertex
    edge = {int(b): float(s[piece & (bins == b)].min()) for b in np.unique(bins[piece])}
    followed: set[int] = set()
    for start in {int(b) for b in bins[pinch]} & edge.keys():
        for step in (1, -1):
            b = start
            while b in edge and (b == start or abs(edge[b] - edge[b - step]) <= strip.band_m):
                followed.add(b)
                b += step
    out = [
        np.flatnonzero(piece & (bins == b) & (s <= edge[b] + strip.depth_m))
        for b in followed
        if edge[b] > 0
    ]
    return np.concatenate(out) if out else np.empty(0, dtype=np.int64)


def _components(triangles: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Connected-component label of every vertex over the mesh edges between kept vertices."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    tri = np.asarray(triangles)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    e = e[keep[e[:, 0]] & keep[e[:, 1]]]
    count = keep.shape[0]
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(count, count))
    return np.asarray(connected_components(graph, directed=False)[1])


def _with_layers_between_jaws(
    held: np.ndarray, rel_xy: np.ndarray, n: np.ndarray, layers: np.ndarray, jaw_depth_m: float
) -> np.ndarray:
    """``held`` plus every vertex of the layers the closed jaws span in x-y.

    Why: on a folded garment the layers lie on each other but are joined only far away (two
    legs at the waist, a hem folded up at its crease), so the line grasp, which follows the
    mesh from the pinch, holds only the layer the pinch caught when the layer above or below
    lies a few centimetres off it (a leg folded onto the other leg lands 1-4 cm short or
    wide). Closed fingers hold whatever lies between them: every vertex within the jaw depth
    of the jaw line, over the stretch of the line the held cloth spans, in every layer.
    """
    along = rel_xy @ np.array([-n[1], n[0]])
    across = np.abs(rel_xy @ n)
    lo, hi = float(along[held].min()), float(along[held].max())
    between = layers & (across <= jaw_depth_m) & (along >= lo) & (along <= hi)
    return np.union1d(held, np.flatnonzero(between))


@dataclass(frozen=True)
class FoldGrasp:
    """The held cloth's turn during one fold from ``pick_xy`` along ``direction_xy``.

    pick_xy : (2,) where the gripper closed [m]; direction_xy : (2,) pick -> place, whose
        length is the pick-place distance [m].
    """

    pick_xy: np.ndarray
    direction_xy: np.ndarray

    def __post_init__(self) -> None:
        d = np.asarray(self.direction_xy, dtype=float).reshape(-1)[:2]
        if not (np.all(np.isfinite(d)) and float(np.linalg.norm(d)) > 1e-6):
            raise InputError(f"the fold direction {d} must be finite and non-zero")
        object.__setattr__(self, "direction_xy", d)
        object.__setattr__(self, "pick_xy", np.asarray(self.pick_xy, dtype=float)[:2])

    def turn_rad(self, p_world_tip: np.ndarray) -> float:
        """How far the held cloth has turned over [rad] with the tip at ``p_world_tip``.

        In the ideal fold the flap turns about the crease; seen from above, a point of it
        that started ``L`` before the crease is ``-L cos(theta)`` from it after a turn
        ``theta``. So the tip ``x`` past the crease (along pick -> place) gives
        ``theta = acos(-x / L)``: 0 at the pick, pi/2 above the crease, pi at the place.
        """
        length = float(np.linalg.norm(self.direction_xy))
        n = self.direction_xy / length
        x = float((np.asarray(p_world_tip, dtype=float)[:2] - self.pick_xy) @ n) - 0.5 * length
        return math.acos(min(1.0, max(-1.0, -x / (0.5 * length))))

    def turn_quaternion(self, p_world_tip: np.ndarray) -> tuple[float, float, float, float]:
        """``(x, y, z, w)`` turning the held cloth by :meth:`turn_rad` about the jaw line.

        The axis is ``z x n`` (``n`` = pick -> place): a turn by pi/2 points ``n`` down, so
        the cloth held on the crease side of the pinch goes down first, as the flap does.
        """
        n = self.direction_xy / float(np.linalg.norm(self.direction_xy))
        half = 0.5 * self.turn_rad(p_world_tip)
        s = math.sin(half)
        return (-n[1] * s, n[0] * s, 0.0, math.cos(half))
