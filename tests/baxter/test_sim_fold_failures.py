"""PyBulletBackend reports a fold that grasped nothing as an execution failure (the arm moved,
the cloth did not), and a fold on the cloth as none: the grasped-vertex check of the cloth."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from baxter.backend import FoldRequest
from baxter.sim_backend import PyBulletBackend, SimOptions

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def backend() -> Iterator[PyBulletBackend]:
    be = PyBulletBackend(SimOptions(mesh_edge_m=0.045))
    yield be
    be.close()


def _parts(backend: PyBulletBackend) -> dict[str, tuple[float, float, float]]:
    backend.reset_garment("short_sleeve_top", np.random.default_rng(0))
    assert backend.cloth is not None
    rest = backend.cloth.positions_world()
    return {p: tuple(rest[backend.cloth.part_vertex(p)]) for p in ("left_sleeve_end", "chest")}


def test_a_fold_on_the_cloth_is_no_failure(backend: PyBulletBackend) -> None:
    parts = _parts(backend)
    result = backend.execute_fold(FoldRequest(parts["left_sleeve_end"], parts["chest"], 0.15))
    assert result.completed and result.failure == ""
    assert backend.grasped_vertices > 0
    # the ideal fold carries what the grasp held (all of it lay on the pick side), and more
    assert backend.last_fidelity is not None
    assert backend.last_fidelity.carried_vertices > backend.grasped_vertices


def test_a_fold_that_closes_the_gripper_beside_the_garment_grasped_nothing(
    backend: PyBulletBackend,
) -> None:
    parts = _parts(backend)
    x, y, z = parts["left_sleeve_end"]
    # 15 cm further out than the sleeve's end, beyond the 2 x 3.5 cm the gripper reaches for cloth
    beside = (x, y + 0.15 if y > 0 else y - 0.15, z)
    result = backend.execute_fold(FoldRequest(beside, parts["chest"], 0.15))
    assert result.completed  # the arm went all the way ...
    assert result.failure.startswith("nothing grasped: the gripper closed")  # ... for nothing
    assert backend.grasped_vertices == 0
