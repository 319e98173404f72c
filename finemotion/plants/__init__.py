"""Plants: the true arm, free (a real arm), held on the growth surface (Theorem 1), or MuJoCo."""

from finemotion.plants.choose import PLANT_NAMES, true_plant
from finemotion.plants.constrained import ConstrainedPlant
from finemotion.plants.free import ExternalForce, FreePlant, Push
from finemotion.plants.mujoco import MUJOCO_INTEGRATORS, OBSTACLE_KINDS, MujocoPlant
from finemotion.plants.plant import Plant, PlantAcceleration, PlantStep

__all__ = [
    "MUJOCO_INTEGRATORS",
    "OBSTACLE_KINDS",
    "PLANT_NAMES",
    "ConstrainedPlant",
    "ExternalForce",
    "FreePlant",
    "MujocoPlant",
    "Plant",
    "PlantAcceleration",
    "PlantStep",
    "Push",
    "true_plant",
]
