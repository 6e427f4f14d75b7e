"""The dry-run backend lays garments as the PyBullet workcell does, so its reachability verdicts
match the simulation's."""

from __future__ import annotations

import pytest

from baxter.dry_run_backend import DryRunBackend, workcell_reach_depth_m
from baxter.sim_backend import SimOptions
from behaviours.workflow_state import GarmentJob
from skeleton.garment_classes import GarmentClass


def test_dry_run_reach_depth_is_the_simulations() -> None:
    assert workcell_reach_depth_m() == SimOptions().reach_depth_m


@pytest.mark.parametrize("seed", [0, 1, 4])
def test_dry_run_scales_adult_trousers_into_the_simulations_reach(seed: int) -> None:
    # the dry run must lay trousers no longer than the simulation's reach (its own copy of
    # the reach, or a length estimated from another shape than the one drawn, would call
    # trouser folds unreachable that the simulation folds)
    dry = DryRunBackend()
    job = GarmentJob(index=0, item="x", repeat=0, garment_class=GarmentClass.TROUSERS, seed=seed)
    parts = dry.lay_garment(job)
    m_per_px = dry.camera().metres_per_pixel_on_table()
    waist_y = parts["waist"][1]
    # the garment lies with its waist away from the robot, turned by at most 15 degrees
    depth_m = max(abs(parts[leg][1] - waist_y) for leg in ("left_leg_end", "right_leg_end"))
    assert depth_m * m_per_px <= SimOptions().reach_depth_m * 1.03
