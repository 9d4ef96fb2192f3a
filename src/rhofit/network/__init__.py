"""The seed's discrete cable-Maxwell network: mesh, mechanics, remeshing, runs, scenarios."""

from rhofit.network.mesh import MeshError, TriMesh, triangular_lattice
from rhofit.network.model import Activation, CableNetwork, NetworkError, NetworkParameters

__all__ = [
    "Activation",
    "CableNetwork",
    "MeshError",
    "NetworkError",
    "NetworkParameters",
    "TriMesh",
    "triangular_lattice",
]
