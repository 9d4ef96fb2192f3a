"""The models, pure: frozen dataclasses of parameters, no files, no solvers.

* :mod:`rhofit.models.bar`: the seed's 1D active Maxwell bar (``MaxwellBar``, its scenes,
  ``BanerjeeMarchetti``);
* :mod:`rhofit.models.protocol`: the light's stress protocol (``StressProtocol``, ``Pulse``);
* :mod:`rhofit.models.halfcell`: the seed's 2D half cell (``HalfCell2D``);
* :mod:`rhofit.models.network`: the seed's discrete cable-Maxwell network.
"""
