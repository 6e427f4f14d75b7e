"""The fold-fidelity measure on hand-made cloths: a fold folded exactly scores 1, doing nothing
or dragging the flap scores what the geometry says, only what hangs together with the grasp is
carried, and the flap counts as on top only when it lies above the layer below."""

from __future__ import annotations

import numpy as np
import pytest

from baxter.cloth import triangulate_outline
from baxter.fold_fidelity import (
    FoldLine,
    carried_vertices,
    edge_strain,
    fold_silhouettes,
    measure_fold,
    silhouette_panels,
)
from skeleton.errors import InputError

# The silhouettes are rasterised on a 2 mm grid; a cell on the outline counts as covered, so
# the areas of a 0.4 x 0.2 m strip carry about 1 % of rasterisation error.
RASTER = 0.01


def _rectangle(w_m: float, h_m: float, cell_m: float = 0.025) -> tuple[np.ndarray, np.ndarray]:
    """A structured grid mesh (two triangles per cell), so that a crease along a grid line
    cuts no triangle and the exact fold of its vertices is the exact fold of the strip."""
    nx, ny = round(w_m / cell_m), round(h_m / cell_m)
    gx, gy = np.meshgrid(np.linspace(0, w_m, nx + 1), np.linspace(0, h_m, ny + 1))
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    a = (j * (nx + 1) + i).ravel()
    b, c, d = a + 1, a + nx + 1, a + nx + 2
    return xy, np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])


def _flat(xy: np.ndarray, z_m: float = 0.0) -> np.ndarray:
    return np.column_stack([xy, np.full(len(xy), z_m)])


def _folded(xy: np.ndarray, line: FoldLine, carried: np.ndarray, lift_m: float) -> np.ndarray:
    """The exact fold: the carried vertices mirrored and laid ``lift_m`` higher."""
    out = _flat(xy)
    out[carried, :2] = line.reflect(xy[carried])
    out[carried, 2] = lift_m
    return out


def test_fold_line_mirrors_the_pick_onto_the_place() -> None:
    line = FoldLine(np.array([0.4, 0.1]), np.array([0.0, 0.1]))
    assert line.reflect(np.array([[0.4, 0.1]])) == pytest.approx(np.array([[0.0, 0.1]]))
    assert line.reflect(np.array([[0.2, 0.7]])) == pytest.approx(np.array([[0.2, 0.7]]))
    assert line.signed_distance_m(np.array([[0.4, 0.0], [0.0, 0.0]])) == pytest.approx([-0.2, 0.2])


def test_fold_line_needs_two_different_points() -> None:
    with pytest.raises(InputError, match="coincide"):
        FoldLine(np.array([0.1, 0.1]), np.array([0.1, 0.1]))


def test_an_exact_half_fold_scores_one_and_lies_on_top() -> None:
    xy, tri = _rectangle(0.4, 0.2)
    pick, place = np.array([0.4, 0.1, 0.0]), np.array([0.0, 0.1, 0.0])
    line = FoldLine(pick, place)
    carried = carried_vertices(tri, _flat(xy), line, reach_m=0.05)
    assert np.array_equal(carried, xy[:, 0] > 0.2 + 1e-9)
    # The flap lies 3 mm higher: the edges across the crease stretch by sqrt(25^2 + 3^2) / 25.
    fid = measure_fold(
        xy, tri, _flat(xy), _folded(xy, line, carried, 0.003), pick, place, reach_m=0.05
    )
    assert fid.iou == pytest.approx(1.0, abs=1e-9)
    assert fid.on_top_fraction == 1.0
    assert fid.residual_stretch == pytest.approx(np.hypot(25, 3) / 25 - 1, abs=1e-9)
    assert fid.carried_vertices == int(carried.sum())


def test_doing_nothing_scores_the_unfolded_share_of_the_garment() -> None:
    # Folding the outer third of a strip onto the middle: the ideal keeps two thirds of the
    # area, so the untouched strip overlaps it by 2/3.
    xy, tri = _rectangle(0.45, 0.2)
    pick, place = np.array([0.45, 0.1, 0.0]), np.array([0.15, 0.1, 0.0])
    fid = measure_fold(xy, tri, _flat(xy), _flat(xy), pick, place, reach_m=0.05)
    assert fid.iou == pytest.approx(2 / 3, abs=RASTER)
    # The flap never left the table beside the rest: nothing of it lies on top.
    assert fid.on_top_fraction == 0.0


def test_a_flap_dragged_instead_of_folded_scores_the_overlap_of_the_shifted_strip() -> None:
    # The whole strip slid 0.1 m towards the place point: it covers [-0.1, 0.3] x [0, 0.2],
    # the ideal half fold [0, 0.2] x [0, 0.2]: IoU = 0.04 / 0.08.
    xy, tri = _rectangle(0.4, 0.2)
    pick, place = np.array([0.4, 0.1, 0.0]), np.array([0.0, 0.1, 0.0])
    dragged = _flat(xy - np.array([0.1, 0.0]))
    fid = measure_fold(xy, tri, _flat(xy), dragged, pick, place, reach_m=0.05)
    assert fid.iou == pytest.approx(0.5, abs=RASTER)


def test_a_flap_pushed_under_the_layer_below_is_not_on_top() -> None:
    xy, tri = _rectangle(0.4, 0.2)
    pick, place = np.array([0.4, 0.1, 0.0]), np.array([0.0, 0.1, 0.0])
    line = FoldLine(pick, place)
    carried = carried_vertices(tri, _flat(xy), line, reach_m=0.05)
    under = _folded(xy, line, carried, -0.008)
    fid = measure_fold(xy, tri, _flat(xy), under, pick, place, reach_m=0.05)
    assert fid.iou == pytest.approx(1.0, abs=1e-9)  # the silhouette cannot tell
    assert fid.on_top_fraction == 0.0


def test_only_the_piece_that_hangs_together_with_the_grasp_is_carried() -> None:
    # Two legs joined at the top (a "U" upside down); folding the left leg's end to the right
    # across a vertical crease carries the left leg and the left part of the top, never the
    # right leg, though its lower end lies on the pick side of a slanted crease.
    outline = np.array(
        [
            [0.0, 0.0],
            [0.12, 0.0],
            [0.12, 0.3],
            [0.28, 0.3],
            [0.28, 0.0],
            [0.4, 0.0],
            [0.4, 0.45],
            [0.0, 0.45],
        ]
    )
    mesh = triangulate_outline(outline, edge_m=0.03)
    xy = mesh.vertices_m
    pick, place = np.array([0.06, 0.0, 0.0]), np.array([0.46, 0.2, 0.0])
    line = FoldLine(pick, place)
    carried = carried_vertices(mesh.triangles, _flat(xy), line, reach_m=0.05)
    pick_side = line.signed_distance_m(xy) < 0
    right_leg = (xy[:, 0] > 0.28 - 1e-9) & (xy[:, 1] < 0.3 - 1e-9)
    assert (pick_side & right_leg).any()
    assert not carried[right_leg].any()
    assert carried[(xy[:, 0] < 0.12) & pick_side].all()


def test_every_layer_under_the_grasp_is_carried() -> None:
    # A strip already folded in half (the right half lies on the left one): folding the
    # stack's end onto its middle carries both layers, which are joined only at the crease.
    xy, tri = _rectangle(0.4, 0.2)
    first = FoldLine(np.array([0.4, 0.1]), np.array([0.0, 0.1]))
    top = xy[:, 0] > 0.2 + 1e-9
    stack = _folded(xy, first, top, 0.008)
    line = FoldLine(np.array([0.0, 0.1]), np.array([0.2, 0.1]))
    carried = carried_vertices(tri, stack, line, reach_m=0.05)
    bottom_end = ~top & (xy[:, 0] < 0.1 - 1e-9)
    top_end = top & (xy[:, 0] > 0.3 + 1e-9)
    assert carried[bottom_end].all() and carried[top_end].all()


def test_the_ideal_carries_what_the_grasp_held() -> None:
    # A strip 10 cm wide folded in half, its top layer laid 12 cm to the side (a leg folded
    # onto the other leg lands off it): beyond the gripper's reach of the pick point, so an
    # ideal grown from the pick point carries only the bottom layer's end; a grasp along the
    # jaw line through both layers holds both ends, and the ideal then carries both.
    xy, tri = _rectangle(0.4, 0.1)
    first = FoldLine(np.array([0.4, 0.05]), np.array([0.0, 0.05]))
    top = xy[:, 0] > 0.2 + 1e-9
    stack = _folded(xy, first, top, 0.008)
    stack[top, 1] += 0.12
    line = FoldLine(np.array([0.0, 0.05]), np.array([0.2, 0.05]))
    bottom_end = ~top & (xy[:, 0] < 0.1 - 1e-9)
    top_end = top & (xy[:, 0] > 0.3 + 1e-9)
    from_pick = carried_vertices(tri, stack, line, reach_m=0.05)
    assert from_pick[bottom_end].all() and not from_pick[top_end].any()
    jaw_line = np.flatnonzero(stack[:, 0] < 0.01)  # both layers' ends, along the jaw line
    held = carried_vertices(tri, stack, line, reach_m=0.05, held=jaw_line)
    assert held[bottom_end].all() and held[top_end].all()
    assert not held[stack[:, 0] > 0.1 + 1e-9].any()  # nothing beyond the crease


def test_residual_stretch_is_the_largest_edge_elongation() -> None:
    xy, tri = _rectangle(0.4, 0.2)
    stretched = _flat(xy * np.array([1.1, 1.0]))
    strain = edge_strain(xy, stretched, tri)
    assert strain.max() == pytest.approx(0.1, abs=1e-9)
    pick, place = np.array([0.4, 0.1, 0.0]), np.array([0.0, 0.1, 0.0])
    fid = measure_fold(xy, tri, _flat(xy), stretched, pick, place, reach_m=0.05)
    assert fid.residual_stretch == pytest.approx(0.1, abs=1e-9)
    assert 0.0 < fid.stretch_p95 <= fid.residual_stretch


def test_silhouettes_show_before_after_and_ideal_side_by_side() -> None:
    xy, tri = _rectangle(0.4, 0.2)
    line = FoldLine(np.array([0.4, 0.1]), np.array([0.0, 0.1]))
    carried = carried_vertices(tri, _flat(xy), line, reach_m=0.05)
    sil = fold_silhouettes(tri, _flat(xy), _flat(xy), line, carried)
    assert np.count_nonzero(sil.ideal) == pytest.approx(
        0.5 * np.count_nonzero(sil.before), rel=RASTER
    )
    picture = silhouette_panels(sil)
    rows, cols = sil.before.shape
    assert picture.shape == (cols, 3 * rows + 12, 3) and picture.dtype == np.uint8


@pytest.mark.parametrize(
    ("after", "match"),
    [(np.zeros((3, 3)), r"p_world_after must be \("), (np.full((4, 3), np.nan), "NaN")],
)
def test_bad_positions_are_an_input_error(after: np.ndarray, match: str) -> None:
    xy = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1], [0.1, 0.1]])
    tri = np.array([[0, 1, 2], [1, 3, 2]])
    with pytest.raises(InputError, match=match):
        measure_fold(
            xy, tri, _flat(xy), after, np.array([0.1, 0.05]), np.array([0.0, 0.05]), reach_m=0.05
        )
