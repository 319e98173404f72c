"""Plants: the true arm, free (a real arm) or held on the growth surface (Theorem 1)."""

from finemotion.plants.constrained import ConstrainedPlant
from finemotion.plants.free import ExternalForce, FreePlant, Push
from finemotion.plants.plant import Plant

__all__ = ["ConstrainedPlant", "ExternalForce", "FreePlant", "Plant", "Push"]
