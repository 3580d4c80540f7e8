"""The nominal structural-dynamics reference (eqs. 7-8) and its fit on training transitions."""
from .reference import PhysicsParams, PhysicsReference

__all__ = ["PhysicsParams", "PhysicsReference"]
