"""The true plant of a study by name, for scenario files, ``reproduce`` and the CLI."""

from __future__ import annotations

from finemotion.errors import ConfigError
from finemotion.plants.free import ExternalForce, FreePlant
from finemotion.plants.mujoco import MujocoPlant
from finemotion.plants.plant import Plant
from finemotion.robot import Robot
from finemotion.surfaces import Surface

__all__ = ["PLANT_NAMES", "true_plant"]

PLANT_NAMES = ("pinocchio", "mujoco")
"""The free plants a study can run on: Pinocchio's ABA ([`FreePlant`][finemotion.FreePlant]) or
MuJoCo
([`MujocoPlant`][finemotion.MujocoPlant])."""


def true_plant(
    name: str,
    robot: Robot,
    *,
    external_force: ExternalForce | None = None,
    obstacle: Surface | None = None,
) -> Plant:
    """The free plant ``name`` (one of [`PLANT_NAMES`][finemotion.plants.PLANT_NAMES]) for the
    true arm ``robot``.

    On ``"mujoco"`` the real object ``obstacle`` becomes a body the tool can hit when
    MuJoCo has a geom for it ([`OBSTACLE_KINDS`][finemotion.plants.OBSTACLE_KINDS]); other surfaces,
    and every surface on ``"pinocchio"``, are only measured against (contact is detected,
    nothing pushes back).

    Raises:
        ConfigError: an unknown plant name.
    """
    if name == "pinocchio":
        return FreePlant(robot, external_force=external_force)
    if name == "mujoco":
        held = obstacle if MujocoPlant.can_hold(obstacle) else None
        return MujocoPlant(robot, external_force=external_force, obstacle=held)
    raise ConfigError(f"plant must be one of {PLANT_NAMES}, got {name!r}", name="plant", value=name)
