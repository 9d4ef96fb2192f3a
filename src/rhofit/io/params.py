"""Parameter files (``P.yaml``) of ``rhofit simulate``: unit-suffixed keys, one per parameter.

Example::

    E_Pa: 2300            # Young's modulus
    eta_Pa_s: 6.8e6       # viscosity
    gamma_Pa_s_per_um2: 3.0e4   # friction (glass, full)
    lp_um: 13.6           # penetration length (substrate, full), or kN_Pa_per_um2
    nu: 0.45              # Poisson ratio (Lame factor lambda = nu / (1 - 2 nu))
    mu: 0.5
    L_um: 30              # centre of the activation region to the end
    l0_um: 2.5            # half width of the activation region
    width_um: 20          # cell width (substrate, full: strain energy)
    height_um: 1          # cell height (substrate, full; default 1)
    end: free             # free | fixed
    sigma_out_Pa: 300     # background stress
    history_s: .inf       # how long it has acted before t = 0: 0 (default, the seed's start
                          # from rest), seconds, or .inf / inf (steady state; glass, full)
    pulses:
      - {t_on_s: 300, t_off_s: 1200, sigma_act_Pa: 3000, tau_act_s: 60, tau_rel_s: 120,
         sigma_rel_Pa: 150}
"""

from __future__ import annotations

from pathlib import Path

from rhofit.io.errors import InputError
from rhofit.io.yamlfile import load_yaml
from rhofit.models.bar import MaxwellBar
from rhofit.models.protocol import Pulse, StressProtocol, parse_history
from rhofit.solvers.base import check_history

__all__ = ["read_parameters", "BAR_KEYS", "PULSE_KEYS"]

BAR_KEYS = (
    "E_Pa",
    "eta_Pa_s",
    "gamma_Pa_s_per_um2",
    "lp_um",
    "kN_Pa_per_um2",
    "nu",
    "mu",
    "L_um",
    "l0_um",
    "width_um",
    "height_um",
    "end",
)
PULSE_KEYS = ("t_on_s", "t_off_s", "sigma_act_Pa", "tau_act_s", "tau_rel_s", "sigma_rel_Pa")
_REQUIRED_PULSE = PULSE_KEYS[:-1]


def _line_of(lines: dict, *key) -> int | None:
    return lines.get(tuple(key))


def _named_key(message: str, keys: tuple[str, ...]) -> str | None:
    """The first key named at the start of a validation message."""
    for k in sorted(keys, key=len, reverse=True):
        if message.startswith(k) or f" {k} " in message:
            return k
    return None


def read_parameters(path: str | Path, scene: str) -> tuple[MaxwellBar, StressProtocol]:
    """Read a ``P.yaml`` for ``scene``; errors name the file, the line and the key."""
    path = Path(path)
    data, lines = load_yaml(path)
    if not isinstance(data, dict):
        raise InputError(path, "expected a mapping of parameter names to values")
    known = set(BAR_KEYS) | {"sigma_out_Pa", "history_s", "pulses"}
    for key in data:
        if key not in known:
            msg = f"unknown key {key!r}; known keys: {', '.join(sorted(known))}"
            raise InputError(path, msg, _line_of(lines, key))
    bar_args = {k: data[k] for k in BAR_KEYS if k in data and data[k] is not None}
    try:
        bar = MaxwellBar(scene, **bar_args)
    except (TypeError, ValueError) as exc:
        key = _named_key(str(exc), tuple(bar_args))
        raise InputError(path, str(exc), _line_of(lines, key) if key else None) from None
    raw_pulses = data.get("pulses") or []
    if not isinstance(raw_pulses, list):
        raise InputError(path, "pulses must be a list of mappings", _line_of(lines, "pulses"))
    pulses = []
    for i, item in enumerate(raw_pulses):
        where = _line_of(lines, "pulses", i)
        if not isinstance(item, dict):
            raise InputError(path, f"pulses[{i}] must be a mapping of {PULSE_KEYS}", where)
        unknown = set(item) - set(PULSE_KEYS)
        missing = [k for k in _REQUIRED_PULSE if k not in item]
        if unknown or missing:
            what = f"unknown {sorted(unknown)}" if unknown else f"missing {missing}"
            raise InputError(path, f"pulses[{i}]: {what}; keys are {', '.join(PULSE_KEYS)}", where)
        try:
            pulses.append(Pulse(**item))
        except (TypeError, ValueError) as exc:
            key = _named_key(str(exc), PULSE_KEYS)
            line = _line_of(lines, "pulses", i, key) if key else where
            raise InputError(path, f"pulses[{i}]: {exc}", line or where) from None
    try:
        history = parse_history(data.get("history_s", 0.0))
    except ValueError as exc:
        raise InputError(path, str(exc), _line_of(lines, "history_s")) from None
    try:
        protocol = StressProtocol(data.get("sigma_out_Pa", 0.0), tuple(pulses), history)
    except (TypeError, ValueError) as exc:
        key = _named_key(str(exc), ("sigma_out_Pa", "history_s"))
        line = _line_of(lines, key) if key else None
        raise InputError(path, str(exc), line or _line_of(lines, "pulses")) from None
    try:
        check_history(bar, protocol)
    except ValueError as exc:
        raise InputError(path, str(exc), _line_of(lines, "history_s")) from None
    return bar, protocol
