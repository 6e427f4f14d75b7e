"""The dry-run backend lays garments as the PyBullet workcell does, so its reachability verdicts
match the simulation's."""

from __future__ import annotations

import pytest

from baxter.sim_backend import SimOptions
from behaviours.workflow_state import GarmentJob
from skeleton.garment_classes import GarmentClass
from trees.dry_run_backend import DryRunBackend, workcell_reach_depth_m


def test_dry_run_reach_depth_is_the_simulations() -> None:
    assert workcell_reach_depth_m() == SimOptions().reach_depth_m


@pytest.mark.parametrize("seed", [0, 1, 4])
def test_dry_run_scales_adult_trousers_into_the_simulations_reach(seed: int) -> None:
    # regression: a stale copy of the reach (0.62 m, the simulation has 0.48 m) and a length
    # estimated from another shape than the one drawn laid trousers longer than the simulation
    # does, so the dry run called trouser folds unreachable that the simulation folds
    dry = DryRunBackend()
    job = GarmentJob(index=0, item="x", repeat=0, garment_class=GarmentClass.TROUSERS, seed=seed)
    parts = dry.reset_garment(job)
    m_per_px = dry.camera().metres_per_pixel_on_table()
    waist_y = parts["waist"][1]
    # the garment lies with its waist away from the robot, turned by at most 15 degrees
    depth_m = max(abs(parts[leg][1] - waist_y) for leg in ("left_leg_end", "right_leg_end"))
    assert depth_m * m_per_px <= SimOptions().reach_depth_m * 1.03
