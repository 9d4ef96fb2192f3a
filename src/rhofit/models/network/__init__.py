"""The seed's discrete cable-Maxwell network: mesh, mechanics, remeshing, runs, scenarios."""

from rhofit.models.network.mechanics import (
    Activation,
    CableNetwork,
    NetworkError,
    NetworkParameters,
)
from rhofit.models.network.mesh import MeshError, TriMesh, triangular_lattice

__all__ = [
    "Activation",
    "CableNetwork",
    "MeshError",
    "NetworkError",
    "NetworkParameters",
    "TriMesh",
    "triangular_lattice",
]
