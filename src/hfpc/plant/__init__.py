"""The physical arm: the MJCF, the wall's contact parameters, and the compiled MuJoCo model."""

from hfpc.plant.contact import ContactParams, solref_solimp
from hfpc.plant.model import DEFAULT_MODEL, Plant, PlantParams, build_plant

__all__ = ["DEFAULT_MODEL", "ContactParams", "Plant", "PlantParams", "build_plant", "solref_solimp"]
