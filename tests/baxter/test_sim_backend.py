"""PyBulletBackend: a fold really folds the simulated garment, a stop brakes smoothly and
returns an incomplete result, and garments are laid and tracked for the oracle operator."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np
import pytest
from scipy.spatial import cKDTree

from baxter.backend import ExecutionBackend, FoldRequest
from baxter.sim_backend import PyBulletBackend, SimOptions
from baxter.sim_scene import park_q
from skeleton.errors import InputError
from skeleton.garment_classes import PARTS, GarmentClass

pytestmark = pytest.mark.sim


@pytest.fixture
def backend() -> Iterator[PyBulletBackend]:
    be = PyBulletBackend(SimOptions(mesh_edge_m=0.045))
    yield be
    be.close()


def test_backend_satisfies_the_execution_backend_protocol(backend: PyBulletBackend) -> None:
    be: ExecutionBackend = backend
    img = be.capture_image()
    assert img.shape == (be.camera().height, be.camera().width, 3)


@pytest.mark.parametrize("seed", [0, 1])
def test_folding_the_left_sleeve_onto_the_chest_puts_it_on_top_of_the_body(seed: int) -> None:
    # Seed 0 (the CLI's default garment) is the regression of a sleeping cloth: Bullet had
    # deactivated the settled soft body, so only the 5 grasped vertices followed the gripper
    # and the "fold" was a stretched patch at table height (no sleeve vertex above the body).
    with PyBulletBackend(SimOptions(mesh_edge_m=0.04)) as backend:
        _fold_left_sleeve(backend, seed)


def _fold_left_sleeve(backend: PyBulletBackend, seed: int) -> None:
    shape = backend.reset_garment("short_sleeve_top", np.random.default_rng(seed))
    assert backend.cloth is not None
    # Pick and place at the part's mesh vertices: the fold this test was set up with (the
    # interpolated ground truth lies a few mm from them).
    rest = backend.cloth.positions_world()
    truth = {p: tuple(rest[backend.cloth.part_vertex(p)]) for p in ("left_sleeve_end", "chest")}
    mesh = backend.cloth.mesh
    # In the garment frame [m]: the left sleeve is the outer part towards its end, the body
    # the middle (the garment may be scaled to Baxter's reach, so relative to the sleeve end).
    x_end = shape.parts_m["left_sleeve_end"][0]
    sleeve = mesh.vertices_m[:, 0] < 0.62 * x_end
    body = np.abs(mesh.vertices_m[:, 0]) < 0.5 * abs(x_end)
    phases: list[str] = []
    result = backend.execute_fold(
        FoldRequest(truth["left_sleeve_end"], truth["chest"], 0.15),
        progress=lambda phase, fraction: phases.append(phase),
        stop=threading.Event(),
    )
    assert result.completed and result.arm == "left"
    assert backend.grasped_vertices >= 2
    assert result.max_velocity_ratio <= 1 + 1e-6 and result.max_acceleration_ratio <= 1 + 1e-6
    assert result.gripper_path_deviation_m <= 0.01 + 1e-9
    assert {"approach", "lift", "retreat"} <= set(phases)
    pos = backend.cloth.positions_world()
    # The sleeve end is now near the place point ...
    end = np.array(backend.ground_truth_parts_world()["left_sleeve_end"])
    assert np.linalg.norm(end[:2] - np.array(truth["chest"][:2])) < 0.06
    # ... and the folded-over sleeve lies above the body vertices it overlaps.
    moved = np.linalg.norm(pos[:, :2] - backend.cloth.p_world_rest[:, :2], axis=1) > 0.05
    folded = sleeve & moved
    tree = cKDTree(pos[body, :2])
    d, i = tree.query(pos[folded, :2])
    over = d < 0.02
    dz = pos[folded, 2][over] - pos[body, 2][i[over]]
    assert over.sum() >= 0.4 * sleeve.sum()
    # Few folded vertices are under the body; most are clearly on top. The margins come from
    # seeds 0-3, each alone in a fresh process and all four in one process in reverse order
    # (PyBullet's soft bodies depend on what ran before in the process): under 0.00-0.14,
    # on top 0.57-0.82, median height 3-30 mm (seeds 0 and 1: 18-30 mm). The cloth is coarse:
    # some 15 vertices lie over the body, so one vertex level with or just below it near the
    # fold line is 0.06; a quarter allows for three or four such vertices, a sleeve pushed
    # under the body would be most of them.
    assert np.mean(dz < -0.002) <= 0.25
    assert np.mean(dz > 0.001) > 0.5 and np.median(dz) > 0.005
    # The arm went back to its park pose, out of the camera view.
    assert backend.scene.arm_q("left") == pytest.approx(park_q("left"), abs=1e-6)
    # The cloth came to rest while the arm parked and is held as it lies until the next
    # grasp (PyBullet's flap at rest creeps through the layer below: docs/simulation.md).
    assert backend.cloth.is_pinned
    backend.scene.step(240)
    assert np.abs(backend.cloth.positions_world() - pos).max() < 1e-3


def test_stop_mid_motion_brakes_to_rest_and_reports_an_incomplete_fold(
    backend: PyBulletBackend,
) -> None:
    backend.reset_garment("short_sleeve_top", np.random.default_rng(0))
    truth = backend.ground_truth_parts_world()
    request = FoldRequest(truth["right_sleeve_end"], truth["chest"], 0.12)
    stop = threading.Event()
    seen: list[tuple[str, float]] = []

    def progress(phase: str, fraction: float) -> None:
        seen.append((phase, fraction))
        if phase == "approach" and fraction > 0.09:
            stop.set()  # the operator presses stop while the arm moves fast

    result = backend.execute_fold(request, progress=progress, stop=stop)
    assert not result.completed
    plan = backend.last_plan
    assert plan is not None and result.duration_s < plan.duration_s
    assert seen[-1][0] == "brake"
    # At rest where it stopped, gripper open, nothing grasped.
    import pybullet as p

    scene = backend.scene
    arm_joints = [scene._arms[result.arm].joint_indices]  # the test inspects the sim
    velocities = [
        p.getJointState(scene.robot_id, j, physicsClientId=scene.client_id)[1]
        for j in arm_joints[0]
    ]
    assert np.abs(velocities).max() < 1e-9
    # The brake started from the motion's state at the stop and came to rest smoothly.
    brake = backend.last_brake
    arm = backend.model.arm(result.arm)
    assert brake is not None and plan is not None
    t_stop = result.duration_s - brake.duration_s
    q0, v0, _ = plan.trajectory.state_at(t_stop)
    assert brake.positions[0] == pytest.approx(q0, abs=1e-9)
    assert brake.velocities[0] == pytest.approx(v0, abs=1e-9)
    assert np.abs(v0).max() > 0.3  # it was moving fast when stopped
    assert brake.velocities[-1] == pytest.approx(np.zeros(7), abs=1e-9)
    assert np.all(np.abs(brake.velocities) <= arm.v_max + 1e-9)
    assert np.all(np.abs(brake.accelerations) <= arm.a_max + 1e-6)
    dt = backend.scene.dt_s
    assert np.all(np.abs(np.diff(brake.accelerations, axis=0)) <= arm.j_max * dt * 1.01 + 1e-9)
    assert brake.duration_s < 2.0
    assert backend.cloth is not None and not backend.cloth.is_grasped
    # The next fold plans from the braked pose and completes.
    result2 = backend.execute_fold(request)
    assert result2.completed


def test_reset_garment_lays_a_new_garment_and_reports_parts_in_the_image(
    backend: PyBulletBackend,
) -> None:
    trousers = backend.reset_garment("trousers", np.random.default_rng(2))
    # Adult trousers (0.9 m) are scaled to Baxter's reach depth on the table.
    assert trousers.extent_m[1] == pytest.approx(backend.options.reach_depth_m)
    first = backend.cloth
    shape = backend.reset_garment("shorts", np.random.default_rng(2), yaw_rad=0.3)
    assert backend.cloth is not first and shape.garment_class == GarmentClass.SHORTS
    px = backend.ground_truth_parts_px()
    assert set(px) == set(PARTS[GarmentClass.SHORTS])
    cam = backend.camera()
    for x, y in px.values():
        assert 0 <= x < cam.width and 0 <= y < cam.height
    # The garment is where the image shows it: its parts' pixels are garment-coloured.
    img = backend.capture_image()
    table = np.array(backend.scene.table_rgba[:3]) * 255
    x, y = (round(c) for c in px["crotch"])
    assert np.abs(img[y, x].astype(float) - table).max() > 40


def test_ground_truth_without_a_garment_is_an_input_error(backend: PyBulletBackend) -> None:
    with pytest.raises(InputError, match="reset_garment"):
        backend.ground_truth_parts_px()


def test_stop_while_carrying_the_garment_brakes_and_lets_it_drop(
    backend: PyBulletBackend,
) -> None:
    backend.reset_garment("short_sleeve_top", np.random.default_rng(0))
    truth = backend.ground_truth_parts_world()
    stop = threading.Event()
    lift_calls = []

    def progress(phase: str, fraction: float) -> None:
        if phase == "lift":
            lift_calls.append(fraction)
            # (fractions are of the whole fold) a third into the lift, whatever the step
            if fraction >= lift_calls[0] + 0.08:
                stop.set()

    result = backend.execute_fold(
        FoldRequest(truth["left_sleeve_end"], truth["chest"], 0.15), progress=progress, stop=stop
    )
    assert not result.completed
    assert backend.grasped_vertices >= 1  # it held the sleeve when stopped
    assert backend.cloth is not None and not backend.cloth.is_grasped
    tip = backend.scene.gripper_position("left")
    assert tip[2] > backend.camera().table_height_m + 0.03  # stopped in the air


@pytest.mark.parametrize("rgb", [(0.92, 0.92, 0.9), (0.8, 0.75, 0.68), (0.1, 0.1, 0.12)])
def test_garment_always_contrasts_with_the_table(backend: PyBulletBackend, rgb: tuple) -> None:
    from skeleton.garment_classes import GarmentClass
    from skeleton.pipeline import extract_skeleton

    backend.reset_garment("skirt", np.random.default_rng(0), rgba=(*rgb, 1.0))
    skeleton = extract_skeleton(backend.capture_image(), garment_class=GarmentClass.SKIRT)
    truth = backend.ground_truth_parts_px()
    waist = skeleton.node_by_part("waist")
    assert waist is not None
    assert np.hypot(*np.subtract(waist.xy, truth["waist"])) < 0.1 * skeleton.frame.size_px


def test_fold_near_the_robot_falls_back_to_the_arm_that_reaches_the_pre_grasp(
    backend: PyBulletBackend,
) -> None:
    # Regression: at (0.26, 0.15) the left arm reaches the table but not 10 cm above it.
    table_z = backend.camera().table_height_m
    request = FoldRequest((0.263, 0.146, table_z), (0.45, 0.0, table_z), 0.1)
    result = backend.execute_fold(request)
    assert result.completed and result.arm == "right"


def test_a_settled_garment_never_falls_asleep() -> None:
    # Regression: Bullet deactivated this garment after ~2 s at rest; its nodes then stayed
    # frozen bit for bit and only anchored nodes moved, so its folds dragged a patch of
    # grasped vertices across the table while the sleeve lay still.
    with PyBulletBackend(SimOptions(mesh_edge_m=0.04)) as backend:
        backend.reset_garment("short_sleeve_top", np.random.default_rng(0))
        cloth = backend.cloth
        assert cloth is not None
        backend.scene.step(round(3.0 / backend.scene.dt_s))  # 3 s at rest
        before = cloth.positions_world().copy()
        backend.scene.step(8)
        assert not np.array_equal(before, cloth.positions_world())


def test_table_changes_when_the_pattern_colour_would_vanish_into_it() -> None:
    # Regression: purple trousers with white dots on the beige table were segmented into
    # pieces (the dots matched the table), although the purple contrasted well.
    from baxter.cloth_texture import second_colour
    from baxter.sim_backend import TABLE_COLOURS, table_colour_for

    beige = TABLE_COLOURS[0]
    purple = (0.47, 0.24, 0.59)
    assert table_colour_for(purple, beige) == beige  # plain: the purple alone contrasts
    dots = tuple(float(c) for c in second_colour(np.asarray(purple)))
    assert table_colour_for(purple, beige, pattern_rgb=dots) != beige


def test_realtime_factor_must_be_positive() -> None:
    from baxter.sim_backend import SimOptions
    from skeleton.errors import InputError

    with pytest.raises(InputError, match="max_realtime_factor"):
        SimOptions(max_realtime_factor=0.0)


def test_a_skirt_is_laid_with_its_own_cloth_damping(backend: PyBulletBackend) -> None:
    # The skirt's damping differs from every other class's (SimOptions.class_cloth).
    rng = np.random.default_rng(0)
    backend.reset_garment("skirt", rng)
    assert backend.cloth is not None
    assert backend.cloth.params.damping_stiffness == pytest.approx(0.2)
    backend.reset_garment("trousers", rng)
    assert backend.cloth is not None
    assert backend.cloth.params == backend.options.cloth


def test_a_class_cloth_setting_must_name_a_cloth_parameter_with_a_valid_value() -> None:
    with pytest.raises(InputError, match="not a ClothParams setting"):
        SimOptions(class_cloth=(("skirt", "dampnig", 0.2),))
    with pytest.raises(InputError, match="damping_stiffness"):
        SimOptions(class_cloth=(("skirt", "damping_stiffness", -1.0),))


def test_a_white_garment_with_a_black_print_gets_a_surface_that_shows_both() -> None:
    # Regression: on the grey table a white shirt's black print merged into the surface at
    # the outline, and the skeleton sprouted spurious branches (Table I's "white" items).
    from baxter.cloth_texture import second_colour
    from baxter.sim_backend import TABLE_COLOURS, _lab, table_colour_for

    white = (235 / 255, 235 / 255, 230 / 255)
    black = tuple(float(c) for c in second_colour(np.asarray(white)))
    table = table_colour_for(white, TABLE_COLOURS[0], pattern_rgb=black)
    contrast = min(float(np.linalg.norm(_lab(table) - _lab(c))) for c in (white, black))
    assert contrast >= 40.0


# -- fold fidelity per fold family ------------------------------------------------------------

#: (garment class, the folds in order: pick part, place part, lift [m]). The figures are those
#: of the last fold, made on the garment as the earlier folds left it.
FOLD_FAMILIES = {
    "sleeve onto chest": ("short_sleeve_top", (("left_sleeve_end", "chest", 0.10),)),
    "hem onto neck": ("short_sleeve_top", (("hem", "neck", 0.15),)),
    "leg onto leg": ("trousers", (("left_leg_end", "right_leg_end", 0.12),)),
    "legs onto waist": (
        "trousers",
        (("left_leg_end", "right_leg_end", 0.12), ("right_leg_end", "waist", 0.25)),
    ),
    "skirt hem onto waist": ("skirt", (("hem", "waist", 0.12),)),
}


#: Issue 18's bounds for the worst fold of a kind (IoU, on-top share, stretch p95), which
#: seed 0 must meet, except where the simulation falls short of them (docs/simulation.md,
#: seeds 100-109): a fold onto a stack (the layers' thickness) and the skirt's flap, whose
#: hem corners sink into the layer below and which stays stretched by up to 9 %. The
#: figures of one seed depend on what the process simulated before (0.047 alone and 0.089,
#: later 0.125, in the full suite for the skirt's stretch; 0.07-0.12 the worst of seeds
#: 300-309). Their bounds are what they reach with a margin, so that a change making them
#: clearly worse fails here.
BOUNDS = {family: (0.8, 0.8, 0.05) for family in FOLD_FAMILIES} | {
    # at the trousers plan's lift (0.25 m): IoU 0.82-0.88 and stretch 0.044-0.072 on seeds
    # 0-3 from the skeleton's nodes (benchmarks/fold_fidelity.py), IoU 0.87 and stretch 0.097
    # here (seed 0, ground-truth parts), 0.122 in a random-order full suite; 0.11 the worst
    # of seeds 300-309
    "legs onto waist": (0.75, 0.8, 0.15),
    "skirt hem onto waist": (0.8, 0.5, 0.15),
}


def _lay_like_the_main_job(backend: PyBulletBackend, garment: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    yaw = np.radians(rng.uniform(-15, 15))
    cx, cy = backend.options.scene.garment_centre_m
    dx, dy = rng.uniform(-0.03, 0.03, size=2)
    backend.reset_garment(
        garment,
        rng,
        yaw_rad=float(yaw),
        centre_m=(cx + dx, cy + dy),
        size_scale=float(rng.uniform(0.9, 1.1)),
    )


@pytest.fixture(scope="module")
def default_backend() -> Iterator[PyBulletBackend]:
    be = PyBulletBackend()
    yield be
    be.close()


@pytest.mark.parametrize("family", FOLD_FAMILIES)
def test_each_fold_family_folds_like_the_ideal_fold(
    default_backend: PyBulletBackend, family: str
) -> None:
    garment, folds = FOLD_FAMILIES[family]
    _lay_like_the_main_job(default_backend, garment, 0)
    for pick, place, lift_m in folds:
        truth = default_backend.ground_truth_parts_world()
        result = default_backend.execute_fold(FoldRequest(truth[pick], truth[place], lift_m))
        assert result.completed
    fidelity = default_backend.last_fidelity
    assert fidelity is not None and result.fidelity_iou == fidelity.iou
    assert result.grasped_vertices is not None and result.grasped_vertices >= 3
    # (benchmarks/fold_fidelity.py runs every fold of the example plans over ten seeds)
    min_iou, min_on_top, max_stretch = BOUNDS[family]
    assert fidelity.iou >= min_iou
    assert (result.failure == "") == (fidelity.iou >= 0.8)  # far from the ideal: a failure
    assert fidelity.on_top_fraction is not None and fidelity.on_top_fraction >= min_on_top
    assert fidelity.stretch_p95 <= max_stretch
    if family == "legs onto waist":
        # The leg folded onto the other lies one layer (2 x 6 mm collision margin) above it
        # and is held with it: at least 8 mm between the lowest and highest held vertex.
        z_held = default_backend.p_world_grasped[:, 2]
        assert float(np.ptp(z_held)) >= 0.008
