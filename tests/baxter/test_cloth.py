"""The garment cloth: meshes tile the outline, the soft body lies flat, tracks its semantic
parts, can be grasped (anchored to Baxter's finger tips) and released, and a blow-up stops with
a clear error."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from scipy.spatial import cKDTree

from baxter.cloth import (
    Cloth,
    ClothMesh,
    ClothParams,
    garment_to_world,
    polygon_area_m2,
    triangulate_outline,
)
from baxter.sim_backend import PyBulletBackend
from baxter.sim_scene import SimScene
from skeleton.errors import InputError
from skeleton.garment_classes import PARTS, GarmentClass
from skeleton.garment_shapes import garment_shape


def _shape(cls: GarmentClass, seed: int = 0):  # type: ignore[no-untyped-def]
    return garment_shape(cls, np.random.default_rng(seed))


# -- mesh -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", list(GarmentClass))
@pytest.mark.parametrize("edge_m", [0.03, 0.05])
def test_mesh_tiles_the_garment_outline_without_gaps(cls: GarmentClass, edge_m: float) -> None:
    from skimage.measure import points_in_poly

    outline = _shape(cls).outline_m
    mesh = triangulate_outline(outline, edge_m=edge_m)
    # All triangles counter-clockwise, non-degenerate, inside the outline.
    areas = mesh.triangle_areas_m2()
    assert np.all(areas > 0)
    a, b, c = (mesh.vertices_m[mesh.triangles[:, k]] for k in range(3))
    assert np.all(points_in_poly((a + b + c) / 3, outline))
    # Area matches the polygon (the boundary is resampled, so curves lose a little).
    assert mesh.area_m2() == pytest.approx(polygon_area_m2(outline), rel=0.01)
    # The boundary is one closed loop: every boundary vertex has exactly two boundary edges.
    g = nx.Graph()
    g.add_edges_from(mesh.boundary_edges().tolist())
    assert nx.number_connected_components(g) == 1
    assert set(dict(g.degree()).values()) == {2}
    # Edges are near the requested length (no long slivers across notches).
    lengths = mesh.edge_lengths_m()
    assert lengths.max() < 2.0 * edge_m
    assert np.median(lengths) == pytest.approx(edge_m, rel=0.25)


def test_vertex_count_follows_the_edge_length() -> None:
    outline = _shape(GarmentClass.SHORT_SLEEVE_TOP).outline_m
    coarse = triangulate_outline(outline, edge_m=0.05)
    fine = triangulate_outline(outline, edge_m=0.025)
    # Interior density of a hexagonal lattice: 1 / (edge^2 * sqrt(3)/2) per m^2.
    expected = polygon_area_m2(outline) / (0.025**2 * np.sqrt(3) / 2)
    assert fine.n_vertices == pytest.approx(expected, rel=0.25)
    assert 3.0 < fine.n_vertices / coarse.n_vertices < 5.0


def test_clockwise_outline_gives_the_same_mesh_area() -> None:
    outline = _shape(GarmentClass.SKIRT).outline_m
    ccw = triangulate_outline(outline, edge_m=0.05)
    cw = triangulate_outline(outline[::-1], edge_m=0.05)
    assert cw.area_m2() == pytest.approx(ccw.area_m2(), rel=1e-6)


@pytest.mark.parametrize(
    ("outline", "edge_m", "match"),
    [
        (np.zeros((2, 2)), 0.04, "polygon"),
        (np.array([[0, 0], [1, 0], [np.nan, 1]]), 0.04, "NaN"),
        (np.array([[0, 0], [1, 0], [1, 1], [0, 1]]), 0.0001, "edge_m"),
        (np.array([[0, 0], [0.05, 0], [0.05, 0.05], [0, 0.05]]), 0.04, "too small"),
    ],
)
def test_bad_outline_is_an_input_error(outline: np.ndarray, edge_m: float, match: str) -> None:
    with pytest.raises(InputError, match=match):
        triangulate_outline(outline, edge_m=edge_m)


def test_mesh_rejects_triangles_that_reference_missing_vertices() -> None:
    with pytest.raises(InputError, match="do not exist"):
        ClothMesh(vertices_m=np.zeros((3, 2)), triangles=np.array([[0, 1, 3]]))


def test_cloth_params_are_validated() -> None:
    with pytest.raises(InputError, match="mass_kg"):
        ClothParams(mass_kg=0.0)
    with pytest.raises(InputError, match="repulsion_stiffness"):
        ClothParams(repulsion_stiffness=float("nan"))


def test_garment_frame_points_up_away_from_the_robot() -> None:
    T = garment_to_world(p_world_centre=(0.7, 0.0, -0.2))
    neck = T @ np.array([0.0, 0.3, 0.0, 1.0])
    right = T @ np.array([0.3, 0.0, 0.0, 1.0])
    assert neck[:3] == pytest.approx([1.0, 0.0, -0.2])
    assert right[:3] == pytest.approx([0.7, -0.3, -0.2])


# -- soft body ------------------------------------------------------------------------------------


@pytest.fixture
def scene() -> Iterator[SimScene]:
    s = SimScene()
    yield s
    s.close()


def _lay(scene: SimScene, cls: GarmentClass, params: ClothParams | None = None) -> Cloth:
    shape = _shape(cls)
    mesh = triangulate_outline(shape.outline_m, edge_m=0.05)
    z = scene.config.table_height_m + 0.01
    gx, gy = scene.config.garment_centre_m
    return Cloth(
        scene.client_id,
        mesh,
        T_world_garment=garment_to_world(p_world_centre=(gx, gy, z)),
        parts_m=shape.parts_m,
        params=params,
    )


def _run(scene: SimScene, cloth: Cloth, seconds: float) -> np.ndarray:
    pos = cloth.check_stable(scene.sim_time_s)
    for _ in range(round(seconds / scene.dt_s / 4)):
        scene.step(4)
        pos = cloth.check_stable(scene.sim_time_s)
    return pos


@pytest.mark.sim
def test_cloth_settles_flat_on_the_table_and_keeps_its_shape(scene: SimScene) -> None:
    cloth = _lay(scene, GarmentClass.SHORT_SLEEVE_TOP)
    pos = _run(scene, cloth, 0.5)
    table = scene.config.table_height_m
    assert np.all(pos[:, 2] > table - 0.01) and np.all(pos[:, 2] < table + 0.02)
    # In-plane shape preserved: the vertices barely moved horizontally.
    assert np.abs(pos[:, :2] - cloth.p_world_rest[:, :2]).max() < 0.01


def test_point_weights_reproduce_points_inside_on_and_outside_the_mesh() -> None:
    shape = _shape(GarmentClass.SHORT_SLEEVE_TOP)
    mesh = triangulate_outline(shape.outline_m, edge_m=0.04)
    v = mesh.vertices_m
    rng = np.random.default_rng(0)
    for t in rng.integers(0, len(mesh.triangles), 20):  # inside a triangle: exact
        w_true = rng.dirichlet([1.0, 1.0, 1.0])
        q = w_true @ v[mesh.triangles[t]]
        idx, w = mesh.point_weights(q)
        assert w.sum() == pytest.approx(1.0) and np.all(w >= 0)
        np.testing.assert_allclose(w @ v[idx], q, atol=1e-9)
    for i, j in mesh.boundary_edges()[:10]:  # on the outline between two vertices: exact
        q = 0.3 * v[i] + 0.7 * v[j]
        idx, w = mesh.point_weights(q)
        np.testing.assert_allclose(w @ v[idx], q, atol=1e-9)
    far = v[:, 0].max() + 0.05  # beyond the outline: its nearest outline point
    idx, w = mesh.point_weights(np.array([far, v[np.argmax(v[:, 0]), 1]]))
    assert (w @ v[idx])[0] == pytest.approx(v[:, 0].max(), abs=1e-9)


@pytest.mark.sim
def test_ground_truth_parts_follow_the_cloth_and_are_seen_by_the_camera(scene: SimScene) -> None:
    cloth = _lay(scene, GarmentClass.TROUSERS)
    shape = _shape(GarmentClass.TROUSERS)
    # At rest the parts are exactly the garment's own part points, not their nearest vertices.
    rest = cloth.ground_truth_parts_world()
    for part, (x, y) in shape.parts_m.items():
        expected = cloth.T_world_garment @ np.array([x, y, 0.0, 1.0])
        np.testing.assert_allclose(rest[part], expected[:3], atol=1e-5)  # float32 in Bullet
    _run(scene, cloth, 0.2)
    assert set(cloth.part_names) == set(PARTS[GarmentClass.TROUSERS])
    world = cloth.ground_truth_parts_world()
    px = cloth.ground_truth_parts_px(scene.camera)
    pos = cloth.positions_world()
    for part in cloth.part_names:
        # Within one mesh edge of the part's nearest vertex, which moved with it.
        assert np.linalg.norm(np.subtract(world[part], pos[cloth.part_vertex(part)])) < 0.05
        assert px[part] == pytest.approx(scene.camera.world_to_pixel(world[part]))
    # Viewer's left leg end is at smaller image x, the waist above the crotch.
    assert px["left_leg_end"][0] < px["right_leg_end"][0]
    assert px["waist"][1] < px["crotch"][1]
    with pytest.raises(InputError, match="waist"):
        cloth.part_vertex("sleeve")


@pytest.mark.sim
def test_grasped_vertices_follow_the_gripper_and_fall_back_when_released(
    scene: SimScene,
) -> None:
    from baxter.kinematics import ik_top_down
    from baxter.model import default_model

    cloth = _lay(scene, GarmentClass.SHORTS)
    _run(scene, cloth, 0.2)
    arm = default_model().arm("left")
    p_pick = np.array(cloth.ground_truth_parts_world()["left_leg_end"])
    q_pick = ik_top_down(arm, p_pick, scene.arm_q("left"))
    scene.set_arm_state("left", q_pick)
    scene.set_gripper("left", closed=True)
    tip = scene.gripper_position("left")
    assert tip == pytest.approx(p_pick, abs=2e-3)
    n = cloth.grasp(tip, body_id=scene.robot_id, link_index=scene.gripper_link("left"))
    assert n >= 1 and cloth.is_grasped
    grasped = cloth.anchored_vertices.copy()
    # Lift 15 cm in small steps (a slow kinematic motion).
    q = q_pick
    for k in range(1, 31):
        q = ik_top_down(arm, p_pick + np.array([0.0, 0.0, 0.005 * k]), q)
        scene.set_arm_state("left", q)
        scene.step(2)
    pos = _run(scene, cloth, 0.3)
    assert pos[grasped, 2].min() > scene.config.table_height_m + 0.12
    assert np.linalg.norm(pos[grasped] - scene.gripper_position("left"), axis=1).max() < 0.06
    cloth.release()
    assert not cloth.is_grasped and cloth.anchored_vertices.size == 0
    held_z = pos[grasped, 2].copy()
    pos = _run(scene, cloth, 1.5)
    # Released, the corner drops onto the crumpled leg below it (not held at the gripper).
    assert np.all(pos[grasped, 2] < held_z - 0.08)
    assert np.linalg.norm(pos[grasped] - scene.gripper_position("left"), axis=1).min() > 0.08


@pytest.mark.sim
def test_gripper_closing_on_air_grasps_nothing(scene: SimScene) -> None:
    cloth = _lay(scene, GarmentClass.SKIRT)
    far = np.array([0.7, 0.0, 0.3])
    assert cloth.grasp(far, body_id=scene.robot_id, link_index=scene.gripper_link("left")) == 0
    assert not cloth.is_grasped


_EXPLODING_CLOTH = """
import sys
sys.path.insert(0, sys.argv[1])
from test_cloth import _lay, _run
from baxter.cloth import ClothParams, ClothSimulationError
from baxter.sim_scene import SceneConfig, SimScene
from skeleton.garment_classes import GarmentClass
with SimScene(SceneConfig(physics_dt_s=1 / 120)) as scene:
    cloth = _lay(scene, GarmentClass.SHORTS, ClothParams(elastic_stiffness=5000.0))
    try:
        _run(scene, cloth, 2.0)
    except ClothSimulationError as exc:
        print(exc)
"""


@pytest.mark.sim
def test_stability_guard_stops_an_exploding_cloth_with_a_clear_error() -> None:
    # In a process of its own: in the suite's process, after some orders of other PyBullet
    # tests, this cloth once ran 2 s without diverging (PyBullet's soft bodies depend on what
    # the process simulated before: docs/simulation.md), so the guard went unexercised.
    here = str(Path(__file__).parent)
    done = subprocess.run(
        [sys.executable, "-c", _EXPLODING_CLOTH, here],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert re.search(r"diverged.*reduce the time step", done.stdout), done.stdout[-2000:]


@pytest.mark.sim
def test_texture_is_mapped_in_the_garment_frame(scene: SimScene) -> None:
    """Row 0 of the texture is the hem end, column 0 the viewer's left (regression: TinyRenderer
    samples rows bottom-up)."""
    shape = _shape(GarmentClass.SHORT_SLEEVE_TOP)
    mesh = triangulate_outline(shape.outline_m, edge_m=0.05)
    tex = np.zeros((100, 100, 3), np.uint8)
    tex[:50] = (255, 0, 0)  # lower half of the garment (hem) red
    tex[50:] = (0, 0, 255)  # upper half blue
    tex[:, :15] = (0, 255, 0)  # viewer's left edge green
    gx, gy = scene.config.garment_centre_m
    cloth = Cloth(
        scene.client_id,
        mesh,
        T_world_garment=garment_to_world(p_world_centre=(gx, gy, -0.19)),
        parts_m=shape.parts_m,
        rgba=(1, 1, 1, 1),
        texture_rgb=tex,
    )
    img = scene.render()
    px = cloth.ground_truth_parts_px(scene.camera)

    def colour(part: str, dy: float = 0.0) -> tuple[int, ...]:
        x, y = px[part]
        return tuple(int(c) for c in img[round(y + dy), round(x)])

    assert colour("hem", -5) == (255, 0, 0)
    assert colour("chest") == (0, 0, 255)
    x, y = px["left_sleeve_end"]
    assert tuple(int(c) for c in img[round(y), round(x) + 4]) == (0, 255, 0)
    x, y = px["right_sleeve_end"]
    assert tuple(int(c) for c in img[round(y), round(x) - 4]) == (0, 0, 255)


@pytest.mark.parametrize("pattern", ["plain", "stripes", "dots", "print"])
def test_fabric_textures_cover_the_garment_at_400_px_per_m(pattern: str) -> None:
    from baxter.cloth_texture import fabric_texture

    tex = fabric_texture(
        pattern,  # type: ignore[arg-type]
        size_m=(0.5, 0.25),
        rgb=(0.2, 0.3, 0.7),
        rng=np.random.default_rng(0),
    )
    assert tex.shape == (100, 200, 3) and tex.dtype == np.uint8
    light = tex.mean(axis=2) > 180  # the contrasting second colour of a dark base
    assert (light.mean() > 0.05) == (pattern != "plain")


def test_unknown_pattern_lists_the_valid_ones() -> None:
    from baxter.cloth_texture import parse_pattern

    with pytest.raises(InputError, match="stripes, dots, print"):
        parse_pattern("tartan")


# -- grasp ------------------------------------------------------------------------------------


def _grid_u(cell_m: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """Two 0.12 m wide legs 0.3 m long joined by a 0.4 x 0.15 m top (an upside-down U)."""
    outline = np.array(
        [[0.0, 0.0], [0.12, 0.0], [0.12, 0.3], [0.28, 0.3], [0.28, 0.0], [0.4, 0.0],
         [0.4, 0.45], [0.0, 0.45]]
    )  # fmt: skip
    mesh = triangulate_outline(outline, edge_m=cell_m)
    return np.column_stack([mesh.vertices_m, np.zeros(mesh.n_vertices)]), mesh.triangles


def test_jaws_hold_the_cloth_along_the_line_across_the_fold_up_to_a_gap() -> None:
    from baxter.cloth_grasp import grasped_vertices

    pos, tri = _grid_u()
    tip = np.array([0.06, 0.15, 0.0])  # the middle of the left leg
    # Folding sideways (along x): the jaw line runs along y, up the leg and into the top.
    held = grasped_vertices(
        pos, tri, tip, pinch_m=0.035, jaw_direction_xy=np.array([1.0, 0.0]), band_m=0.027
    )
    assert np.all(np.abs(pos[held, 0] - 0.06) <= 0.02 + 1e-9)
    assert pos[held, 1].min() < 0.05 and pos[held, 1].max() > 0.4
    # Folding lengthwise (along y): the line runs along x and stops at the gap between the
    # legs, so nothing of the right leg is held.
    held = grasped_vertices(
        pos, tri, tip, pinch_m=0.035, jaw_direction_xy=np.array([0.0, 1.0]), band_m=0.027
    )
    assert np.all(np.abs(pos[held, 1] - 0.15) <= 0.02 + 1e-9)
    assert pos[held, 0].max() <= 0.12 + 1e-9 and held.size >= 3
    # Without a fold direction the gripper holds what it pinches.
    pinched = grasped_vertices(pos, tri, tip, pinch_m=0.035)
    assert np.all(np.linalg.norm(pos[pinched, :2] - tip[:2], axis=1) <= 0.035)


def _skirt_like(sag_m: float, cell_m: float = 0.035) -> tuple[np.ndarray, np.ndarray]:
    """A 0.5 m wide, 0.4 m tall panel whose lower edge (the hem, y <= 0) bulges down by
    ``sag_m`` in the middle, as a skirt's hem does."""
    x = np.linspace(0.25, -0.25, 15)
    hem = np.column_stack([x, -sag_m * (1 - (x / 0.25) ** 2)])
    outline = np.vstack([[[0.25, 0.4], [-0.25, 0.4]], hem[::-1]])  # anticlockwise from x=-0.25
    mesh = triangulate_outline(outline, edge_m=cell_m)
    return np.column_stack([mesh.vertices_m, np.zeros(mesh.n_vertices)]), mesh.triangles


def test_jaws_follow_a_hem_that_curves_away_from_the_jaw_line() -> None:
    from baxter.cloth_grasp import grasped_vertices

    pos, tri = _skirt_like(0.06)
    tip = np.array([0.0, -0.06, 0.0])  # the middle of the hem, folding it up (+y)
    kw = {"pinch_m": 0.035, "jaw_direction_xy": np.array([0.0, 1.0]), "band_m": 0.0315}
    line = grasped_vertices(pos, tri, tip, **kw)
    curved = grasped_vertices(pos, tri, tip, edge_follow_m=0.08, **kw)
    # The straight jaw line holds the middle of the hem only; following it, the corners too.
    assert np.abs(pos[line, 0]).max() < 0.2
    assert np.abs(pos[curved, 0]).max() > 0.24
    assert set(line.tolist()) <= set(curved.tolist())
    # What it adds is the hem: within the jaw depth of the edge, nothing higher up.
    hem_y = -0.06 * (1 - (pos[curved, 0] / 0.25) ** 2)
    assert np.all(pos[curved, 1] <= hem_y + 0.02 + 0.01)
    # A straight hem gains nothing.
    flat, flat_tri = _skirt_like(0.0)
    tip = np.array([0.0, 0.0, 0.0])
    assert np.array_equal(
        grasped_vertices(flat, flat_tri, tip, **kw),
        grasped_vertices(flat, flat_tri, tip, edge_follow_m=0.08, **kw),
    )


def test_jaws_hold_every_layer_they_touch_and_nothing_out_of_reach_above() -> None:
    from baxter.cloth_grasp import grasped_vertices

    pos, tri = _grid_u()
    stacked = pos.copy()
    stacked[:, 2] = np.where(pos[:, 0] > 0.2, 0.016, 0.0)  # right half one layer up
    stacked[pos[:, 0] > 0.2, 0] = 0.4 - pos[pos[:, 0] > 0.2, 0]  # folded onto the left half
    tip = np.array([0.06, 0.15, 0.0])
    held = grasped_vertices(stacked, tri, tip, pinch_m=0.035, jaw_direction_xy=[0.0, 1.0])
    assert {0.0, 0.016} <= set(np.round(stacked[held, 2], 3))
    high = stacked.copy()
    high[pos[:, 0] > 0.2, 2] = 0.08  # a layer 8 cm up is out of the fingers' reach
    held = grasped_vertices(high, tri, tip, pinch_m=0.035, jaw_direction_xy=[0.0, 1.0])
    assert set(np.round(high[held, 2], 3)) == {0.0}


def test_jaws_hold_a_layer_below_or_above_that_the_pinch_missed() -> None:
    from baxter.cloth_grasp import grasped_vertices

    pos, tri = _grid_u()
    stacked = pos.copy()
    right = pos[:, 0] > 0.2
    # The right half folded onto the left one 5 cm wide of it (a leg folded onto the other leg
    # lands 1-4 cm off it): the right leg lies over x = 0.05..0.17, one layer up.
    stacked[right, 0] = 0.45 - pos[right, 0]
    stacked[right, 2] = 0.016
    tip = np.array([0.01, 0.15, 0.0])  # on the lower leg's edge, 4 cm from the upper leg
    folding_up = np.array([0.0, 1.0])  # the jaw line runs across the legs (along x)
    assert not right[grasped_vertices(stacked, tri, tip, pinch_m=0.035)].any()
    held = grasped_vertices(stacked, tri, tip, pinch_m=0.035, jaw_direction_xy=folding_up)
    upper = held[right[held]]
    assert upper.size >= 2 and np.all(np.abs(stacked[upper, 1] - 0.15) <= 0.02 + 1e-9)
    # ... over the stretch the lower layer's hold spans, and no farther (x <= 0.12)
    assert stacked[upper, 0].min() <= 0.07 and stacked[upper, 0].max() <= 0.12 + 1e-9
    one_layer = grasped_vertices(
        stacked, tri, tip, pinch_m=0.035, jaw_direction_xy=folding_up, through_layers=False
    )
    assert not right[one_layer].any()


def test_held_cloth_turns_over_with_the_fold() -> None:
    import math

    from baxter.cloth_grasp import FoldGrasp

    grasp = FoldGrasp(np.array([0.3, 0.0]), np.array([0.4, 0.0]))  # pick (0.3, 0) -> (0.7, 0)
    assert grasp.turn_rad(np.array([0.3, 0.0, 0.1])) == pytest.approx(0.0)
    assert grasp.turn_rad(np.array([0.5, 0.05, 0.2])) == pytest.approx(math.pi / 2)
    assert grasp.turn_rad(np.array([0.7, 0.0, 0.0])) == pytest.approx(math.pi)
    assert grasp.turn_rad(np.array([0.9, 0.0, 0.0])) == pytest.approx(math.pi)  # clipped
    # Half way the cloth held on the crease side of the pinch (+x) points down.
    x, y, z, w = grasp.turn_quaternion(np.array([0.5, 0.0, 0.2]))
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    assert R @ np.array([1.0, 0.0, 0.0]) == pytest.approx([0.0, 0.0, -1.0], abs=1e-12)
    assert R @ np.array([0.0, 1.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)


class _FoldedStrip(Cloth):
    """A cloth laid folded in half: its x > 0 half turned over onto the other round a half
    circle at x = 0, one layer (twice the collision margin) above it, as a fold leaves it."""

    def _load(self, p_world: np.ndarray) -> int:
        x, y = self.mesh.vertices_m.T
        r = self.params.collision_margin_m
        turn = np.clip(x / r, 0.0, np.pi)  # the crease's arc, as long as the cloth it holds
        gx = np.where(x <= 0, x, np.where(turn < np.pi, r * np.sin(turn), np.pi * r - x))
        gz = r - r * np.cos(turn)
        T = self.T_world_garment
        self.p_world_rest = (T[:3, :3] @ np.column_stack([gx, y, gz]).T).T + T[:3, 3]
        return super()._load(self.p_world_rest)


@pytest.mark.sim
def test_a_flap_laid_on_a_layer_stays_on_top_at_rest_and_lifts_when_grasped(
    scene: SimScene,
) -> None:
    # PyBullet's flap at rest creeps down through the layer below (its repulsion spring holds
    # less than a vertex's weight: docs/simulation.md, fold7); pinned, the cloth at rest stays
    # as it came to rest. A 0.6 x 0.3 m strip folded in half, 90 vertices in either layer.
    outline = np.array([[-0.3, -0.15], [0.3, -0.15], [0.3, 0.15], [-0.3, 0.15]])
    mesh = triangulate_outline(outline, edge_m=0.035)
    gx, gy = scene.config.garment_centre_m
    T = garment_to_world(p_world_centre=(gx, gy, scene.config.table_height_m + 0.002))
    cloth = _FoldedStrip(scene.client_id, mesh, T_world_garment=T)
    margin = cloth.params.collision_margin_m
    flap, layer = mesh.vertices_m[:, 0] > 0.05, mesh.vertices_m[:, 0] < -0.05
    _run(scene, cloth, 0.5)  # drops the 2 mm onto the table
    cloth.pin(scene.table_id)
    at_rest = cloth.positions_world()
    pos = _run(scene, cloth, 6.0)
    _, below = cKDTree(pos[layer, :2]).query(pos[flap, :2])
    assert np.all(pos[flap, 2] > pos[layer, 2][below] + margin)  # every flap vertex on top
    assert np.abs(pos - at_rest).max() < 1e-3
    # Grasping lets go of the pins: the cloth round the flap's free end rises with the
    # gripper, not just the vertices the gripper holds.
    u, v = mesh.vertices_m.T
    tip = pos[int(np.argmax(np.where(flap, u - np.abs(v), -np.inf)))]
    scene.move_grasp_proxy(tip)
    assert cloth.grasp(tip, body_id=scene.grasp_proxy_id, link_index=-1) >= 1
    assert not cloth.is_pinned
    for k in range(1, 121):
        scene.move_grasp_proxy(tip + np.array([0.0, 0.0, 0.1 * min(1.0, k / 60)]))
        scene.step(1)
    lifted = cloth.positions_world()
    near = np.linalg.norm(pos[:, :2] - tip[:2], axis=1) < 0.08
    assert np.mean(lifted[near, 2] - pos[near, 2] > 0.02) > 0.5


def test_a_fold_needs_a_direction() -> None:
    from baxter.cloth_grasp import FoldGrasp

    with pytest.raises(InputError, match="non-zero"):
        FoldGrasp(np.zeros(2), np.zeros(2))


# -- stability of the mesh and time step --------------------------------------------------------


def _yank_and_drop(backend: PyBulletBackend, garment: str) -> None:
    """Hang the garment from one vertex, yank it 0.3 m up in 0.3 s and let go."""
    backend.reset_garment(garment, np.random.default_rng(0), size_scale=1.1)
    cloth = backend.cloth
    assert cloth is not None
    tip = cloth.positions_world()[0]
    backend.scene.move_grasp_proxy(tip)
    cloth.grasp(tip, body_id=backend.scene.grasp_proxy_id, link_index=-1)
    dt = backend.scene.dt_s
    for k in range(round(0.6 / dt)):
        backend.scene.move_grasp_proxy(tip + np.array([0.0, 0.0, 0.3 * min(1.0, k * dt / 0.3)]))
        backend.scene.step(1)
        if k % 4 == 0:
            cloth.check_stable(backend.scene.sim_time_s)
    cloth.release()


@pytest.mark.sim
@pytest.mark.parametrize("garment", ["long_sleeve_top", "shorts"])
def test_the_default_mesh_and_step_survive_a_garment_yanked_up_by_one_vertex(
    garment: str,
) -> None:
    # The two classes with the most (so the lightest) vertices at 1.1 times their size. This
    # passes up to 1/80 s; what needs 1/240 s is folding a folded garment (at 1/120 s two of
    # the 15 folds of benchmarks/fold_fidelity.py, seed 0, diverged, both onto a stack;
    # tests/baxter/test_sim_backend.py folds one at the default step).
    # Stable: it comes to rest lying on the table again. Dropped from one corner, the shorts
    # land in a heap that spreads out for about 4 s (vertices slower than 0.03 m/s at 4.3 s).
    with PyBulletBackend() as backend:
        _yank_and_drop(backend, garment)
        assert backend.cloth is not None
        assert backend.settle(max_s=6.0) < 6.0  # at rest
        pos = backend.cloth.positions_world()
        assert np.ptp(pos[:, 2]) < 0.1  # lying on the table again
