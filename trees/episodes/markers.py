"""The skeleton, a proposal and the ground truth as ``visualization_msgs/MarkerArray``.

Why in the camera frame: the skeleton and the proposals are pixel points; each is drawn where
its viewing ray meets the table, given in the camera's optical frame, so Foxglove's 3D panel
puts them on the cloth and its image panel (with ``/camera/camera_info``) onto the image. The
ground truth is given in the world frame (``base``), where the simulation knows it.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

import numpy as np

from plans.dialogue import ProposalUpdate
from skeleton.camera import CameraModel
from skeleton.graph import XY, SkeletonGraph
from trees.episodes.messages import (
    DELETEALL,
    LINE_LIST,
    LINE_STRIP,
    SPHERE,
    SPHERE_LIST,
    TEXT_VIEW_FACING,
    Marker,
    Vec3,
)

_NODE_RGBA = (0.95, 0.2, 0.2, 1.0)
_EDGE_RGBA = (1.0, 0.85, 0.1, 1.0)
_PICK_RGBA = (0.2, 0.9, 0.3, 1.0)
_PLACE_RGBA = (0.2, 0.4, 1.0, 1.0)
_TRUTH_RGBA = (1.0, 0.3, 1.0, 1.0)
_TEXT_RGBA = (1.0, 1.0, 1.0, 1.0)


class ImagePoints:
    """Pixel points -> their table points in the camera's optical frame [m]."""

    def __init__(self, camera: CameraModel) -> None:
        self._camera = camera
        self._T_camera_world = np.linalg.inv(camera.T_world_camera)

    def in_camera(self, p_world: Sequence[float]) -> Vec3:
        p = self._T_camera_world @ np.array([p_world[0], p_world[1], p_world[2], 1.0])
        return (float(p[0]), float(p[1]), float(p[2]))

    def on_table(self, xy: XY, *, above_m: float = 0.0) -> Vec3:
        """Where pixel ``xy`` sees the table, ``above_m`` higher, in the camera frame."""
        x, y, z = self._camera.pixel_to_table(xy)
        return self.in_camera((x, y, z + above_m))


def _clear(ns: str) -> Marker:
    return Marker(ns=ns, id=0, type=0, action=DELETEALL)


def skeleton_markers(points: ImagePoints, skeleton: SkeletonGraph) -> list[Marker]:
    """Nodes (spheres, with their ids) and edges (lines along their pixel paths)."""
    nodes = [points.on_table(n.xy) for n in skeleton.nodes]
    segments: list[Vec3] = []
    for edge in skeleton.edges:
        path = [points.on_table(xy) for xy in edge.path_xy[:: max(1, len(edge.path_xy) // 12)]]
        path.append(points.on_table(edge.path_xy[-1]))
        for a, b in itertools.pairwise(path):
            segments += [a, b]
    markers = [
        _clear("skeleton"),
        Marker(
            "skeleton", 1, SPHERE_LIST, scale=(0.02, 0.02, 0.02), color=_NODE_RGBA, points=nodes
        ),
        Marker("skeleton", 2, LINE_LIST, scale=(0.005, 0, 0), color=_EDGE_RGBA, points=segments),
    ]
    for node, p in zip(skeleton.nodes, nodes, strict=True):
        above = (p[0], p[1], p[2] - 0.03)  # towards the camera
        markers.append(
            Marker(
                "skeleton",
                10 + node.id,
                TEXT_VIEW_FACING,
                above,
                (0, 0, 0.03),
                _TEXT_RGBA,
                text=str(node.id),
            )
        )
    return markers


def proposal_markers(points: ImagePoints, proposal: ProposalUpdate) -> list[Marker]:
    """The pick (green) and place (blue) points and the lift arc through the middle node."""
    pick = points.on_table(proposal.pick_xy)
    place = points.on_table(proposal.place_xy)
    mid_xy = (
        (proposal.pick_xy[0] + proposal.place_xy[0]) / 2,
        (proposal.pick_xy[1] + proposal.place_xy[1]) / 2,
    )
    top = points.on_table(mid_xy, above_m=proposal.lift_height_m)
    arc = [
        tuple(
            float(c)
            for c in (1 - s) ** 2 * np.array(pick)
            + 2 * (1 - s) * s * (2 * np.array(top) - (np.array(pick) + np.array(place)) / 2)
            + s**2 * np.array(place)
        )
        for s in np.linspace(0.0, 1.0, 17)
    ]
    label = f"step {proposal.step} ({proposal.source}, {proposal.confidence:.2f})"
    return [
        _clear("proposal"),
        Marker("proposal", 1, SPHERE, pick, (0.03, 0.03, 0.03), _PICK_RGBA),
        Marker("proposal", 2, SPHERE, place, (0.03, 0.03, 0.03), _PLACE_RGBA),
        Marker("proposal", 3, LINE_STRIP, scale=(0.006, 0, 0), color=_PICK_RGBA, points=arc),  # type: ignore[arg-type]
        Marker("proposal", 4, TEXT_VIEW_FACING, top, (0, 0, 0.03), _TEXT_RGBA, text=label),
    ]


def truth_markers(parts_world: Mapping[str, Sequence[float]]) -> list[Marker]:
    """The garment's semantic parts (world frame), each a sphere with its name."""
    markers = [_clear("ground_truth")]
    for i, (name, p) in enumerate(sorted(parts_world.items())):
        at = (float(p[0]), float(p[1]), float(p[2]))
        markers.append(
            Marker("ground_truth", 1 + 2 * i, SPHERE, at, (0.02, 0.02, 0.02), _TRUTH_RGBA)
        )
        label_at = (at[0], at[1], at[2] + 0.03)
        markers.append(
            Marker(
                "ground_truth",
                2 + 2 * i,
                TEXT_VIEW_FACING,
                label_at,
                (0, 0, 0.025),
                _TEXT_RGBA,
                text=name,
            )
        )
    return markers
