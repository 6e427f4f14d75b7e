"""The skeleton and the proposal as ``visualization_msgs/MarkerArray`` (the headset, RViz and
Foxglove show the same markers).

Positions are pixels of the camera image scaled by :data:`MARKER_M_PER_PX` in frame
:data:`MARKER_FRAME`; ``z`` is metres above the table.
"""

from __future__ import annotations

from typing import Any, Final

from plans.dialogue import ProposalUpdate
from skeleton.graph import SkeletonGraph
from vr_bridge.cdr import stamp
from vr_bridge.interface_table import MARKER_FRAME, MARKER_M_PER_PX


def _marker(ns: str, mid: int, mtype: int, t_s: float) -> Any:
    from visualization_msgs.msg import Marker

    m = Marker()
    m.header.frame_id = MARKER_FRAME
    stamp(m.header, t_s)
    m.ns = ns
    m.id = mid
    m.type = mtype
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.color.a = 1.0
    return m


def _point(xy: tuple[float, float], z_m: float = 0.0) -> Any:
    from geometry_msgs.msg import Point

    return Point(x=xy[0] * MARKER_M_PER_PX, y=xy[1] * MARKER_M_PER_PX, z=z_m)


_KIND_COLOURS: Final[dict[str, tuple[float, float, float]]] = {
    "end": (0.95, 0.3, 0.2),
    "junction": (0.2, 0.5, 0.95),
    "along": (0.95, 0.85, 0.2),
}


def skeleton_markers(skeleton: SkeletonGraph, *, t_s: float) -> Any:
    """The skeleton as markers: a DELETEALL first (so stale nodes vanish), then one sphere
    (ns ``skeleton_nodes``, id = node id), one label and one line strip per edge."""
    from visualization_msgs.msg import Marker, MarkerArray

    arr = MarkerArray()
    clear = _marker("", 0, Marker.SPHERE, t_s)
    clear.action = Marker.DELETEALL
    arr.markers.append(clear)
    for nd in skeleton.nodes:
        m = _marker("skeleton_nodes", nd.id, Marker.SPHERE, t_s)
        m.pose.position = _point(nd.xy)
        m.scale.x = m.scale.y = m.scale.z = 0.012
        m.color.r, m.color.g, m.color.b = _KIND_COLOURS[nd.kind]
        arr.markers.append(m)
        label = _marker("skeleton_labels", nd.id, Marker.TEXT_VIEW_FACING, t_s)
        label.pose.position = _point(nd.xy, 0.01)
        label.scale.z = 0.012
        label.color.r = label.color.g = label.color.b = 1.0
        label.text = f"{nd.id}" + (f" {nd.part}" if nd.part else "")
        arr.markers.append(label)
    for i, e in enumerate(skeleton.edges):
        m = _marker("skeleton_edges", i, Marker.LINE_STRIP, t_s)
        m.scale.x = 0.003
        m.color.r, m.color.g, m.color.b = (0.2, 0.9, 0.3)
        path = e.path_xy or (skeleton.nodes[e.u].xy, skeleton.nodes[e.v].xy)
        m.points = [_point(p) for p in path]
        arr.markers.append(m)
    return arr


def proposal_markers(p: ProposalUpdate, *, t_s: float) -> Any:
    """Pick (id 0), middle node at the lift height (id 1), place (id 2), the arc (id 3) and
    the confidence text (id 4), all in ns ``proposal``."""
    from visualization_msgs.msg import Marker, MarkerArray

    mid_xy = ((p.pick_xy[0] + p.place_xy[0]) / 2, (p.pick_xy[1] + p.place_xy[1]) / 2)
    arr = MarkerArray()
    for mid, xy, z, rgb in (
        (0, p.pick_xy, 0.0, (0.1, 0.8, 0.1)),
        (1, mid_xy, p.lift_height_m, (0.9, 0.9, 0.1)),
        (2, p.place_xy, 0.0, (0.9, 0.1, 0.1)),
    ):
        m = _marker("proposal", mid, Marker.SPHERE, t_s)
        m.pose.position = _point(xy, z)
        m.scale.x = m.scale.y = m.scale.z = 0.02
        m.color.r, m.color.g, m.color.b = rgb
        arr.markers.append(m)
    arc = _marker("proposal", 3, Marker.LINE_STRIP, t_s)
    arc.scale.x = 0.004
    arc.color.r, arc.color.g, arc.color.b = (1.0, 1.0, 1.0)
    arc.points = [_point(p.pick_xy), _point(mid_xy, p.lift_height_m), _point(p.place_xy)]
    arr.markers.append(arc)
    text = _marker("proposal", 4, Marker.TEXT_VIEW_FACING, t_s)
    text.pose.position = _point(mid_xy, p.lift_height_m + 0.02)
    text.scale.z = 0.015
    text.color.r = text.color.g = text.color.b = 1.0
    text.text = f"{p.source} {p.pick_node}->{p.place_node} ({p.confidence:.2f})"
    arr.markers.append(text)
    return arr
