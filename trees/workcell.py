"""The workcell a run folds in: an execution backend and the stage that lays its garments.

Both simulated backends are their own :class:`~baxter.backend.GarmentStage`: the PyBullet
simulation lays a deformable garment, the dry run renders one (:mod:`baxter.dry_run_backend`).
"""

from __future__ import annotations

from dataclasses import dataclass

from baxter.backend import ExecutionBackend, GarmentStage
from skeleton.errors import FoldtreeError, InputError
from trees.run_options import BACKENDS


@dataclass(frozen=True)
class Workcell:
    """The robot (``backend``) and who lays the garments in front of it (``stage``)."""

    backend: ExecutionBackend
    stage: GarmentStage

    def close(self) -> None:
        self.backend.close()


def create_workcell(name: str) -> Workcell:
    """The backend ``name`` (one of :data:`~trees.run_options.BACKENDS`), its own stage.

    Raises
    ------
    InputError
        An unknown backend name.
    FoldtreeError
        The PyBullet backend cannot be imported.
    """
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
