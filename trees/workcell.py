"""The workcell a run folds in: an execution backend and the stage that lays its garments.

Both simulated backends are their own :class:`~baxter.backend.GarmentStage`: the PyBullet
simulation lays a deformable garment, the dry run renders one (:mod:`baxter.dry_run_backend`).
A real cell (a cell file, :mod:`baxter.cell`) is the ROS 2 robot, or the dry run behind the
cell's camera; there a person lays the garments (:class:`~baxter.cell_backend.OperatorStage`)
and the tree waits for their "garment placed".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from baxter.backend import ExecutionBackend, GarmentStage
from skeleton.errors import FoldtreeError, InputError
from trees.run_options import BACKENDS

if TYPE_CHECKING:
    from baxter.cell import Cell


@dataclass(frozen=True)
class Workcell:
    """The robot (``backend``) and who lays the garments in front of it (``stage``)."""

    backend: ExecutionBackend
    stage: GarmentStage
    #: a person lays the garments: the tree waits for "garment placed" before capturing
    confirm_placement: bool = False

    def close(self) -> None:
        self.backend.close()


def create_workcell(name: str, *, cell: Cell | None = None) -> Workcell:
    """The backend ``name`` (one of :data:`~trees.run_options.BACKENDS`), its own stage; with
    a ``cell``, the cell's robot (``ros``) or its rehearsal (``dry-run``), laid by a person.

    Raises
    ------
    InputError
        An unknown backend name.
    FoldtreeError
        The PyBullet backend cannot be imported.
    """
    if cell is not None:
        return _cell_workcell(name, cell)
    if name == "ros":
        raise InputError("--backend ros needs --cell CELL")
    if name == "dry-run":
        from baxter.dry_run_backend import DryRunBackend

        dry = DryRunBackend()
        return Workcell(dry, dry)
    if name == "pybullet":
        try:
            from baxter.sim_backend import PyBulletBackend
        except ImportError as exc:
            raise FoldtreeError(
                f"the PyBullet backend is not available ({exc}); use --backend dry-run"
            ) from None
        sim = PyBulletBackend()
        return Workcell(sim, sim)
    raise InputError(f"unknown backend {name!r}; valid: {', '.join(BACKENDS)}")


def _cell_workcell(name: str, cell: Cell) -> Workcell:
    from baxter.cell_backend import CellDryRun, OperatorStage, ros_backend_for_cell

    backend: ExecutionBackend
    if name == "ros":
        backend = ros_backend_for_cell(cell)
    elif name == "dry-run":
        backend = CellDryRun(cell)
    else:
        raise InputError(f"--cell works with --backend ros or dry-run, not {name!r}")
    return Workcell(backend, OperatorStage(), confirm_placement=True)
