"""rhofit: fit active Maxwell models of stress fibres to optogenetic RhoA experiments."""

from rhofit.models.bar import SCENES, BanerjeeMarchetti, MaxwellBar, lame_factor
from rhofit.models.protocol import Pulse, StressProtocol

__all__ = ["SCENES", "BanerjeeMarchetti", "MaxwellBar", "Pulse", "StressProtocol", "lame_factor"]
__version__ = "0.1.0"
