r"""Active stress protocol: the motor stress :math:`\sigma_m(x, t)` of the 1D model.

The motor stress is a uniform background :math:`\sigma_{out}`, on since :math:`t = -t_h`
(the history ``history_s``; 0, the seed's start from rest, by default), plus, inside the
activation region :math:`|x| < l_0`, the activation stress
:math:`\sigma_0(t) = \sum_i f_i(t)` of the light pulses (seed, Suppl. Note Fig. 1B and 2):

.. math::

    \sigma_m(x, t) = \sigma_{out} H(t + t_h) + \sigma_0(t)\, H(l_0 - |x|),

    f_i(t) = \begin{cases}
        0 & t < t_{on,i} \\
        \sigma_{act,i}\,(1 - e^{-(t - t_{on,i})/\tau_{act,i}}) & t_{on,i} \le t < t_{off,i} \\
        \sigma_{rel,i} + (f_i(t_{off,i}) - \sigma_{rel,i})\, e^{-(t - t_{off,i})/\tau_{rel,i}}
            & t \ge t_{off,i}
    \end{cases}

("exponential plateauing of the active stress with activation and relaxation time constants",
seed Suppl. Note Fig. 2). Stresses in Pa, times in s. Pulses add up (the model is linear);
they must not overlap.

The history: the seed starts its simulations from rest ("At the beginning of the simulation,
we assume that the displacement and the strain in the cell is zero", eq. 1.15–1.16), so a
record would begin with the transient of the background stress switching on. Real records
start with the cell long adhered. ``history_s`` = :math:`t_h` says how long the background
has acted before the record's t = 0: 0 is the seed's start, ``inf`` the steady state of the
background stress where one exists (see :func:`rhofit.solvers.base.check_history`). Times of
the pulses and of the record are counted from the record's start either way, and so are the
displacements (marks are positions in the record).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rhofit.models._checks import require_finite, require_nonnegative, require_positive

__all__ = ["Pulse", "StressProtocol", "Segment", "parse_history", "delayed"]


def delayed(pulses, lag_s: float) -> tuple[tuple[float, float], ...]:
    """The light's ``(t_on_s, t_off_s)`` pulses as the stress follows them, ``lag_s`` later
    (the optional light-to-stress lag of the parameter table; 0: none)."""
    return tuple((a + lag_s, b + lag_s) for a, b in pulses)


def parse_history(value: object) -> float:
    """A history in s: a number >= 0, or inf (a float, or the words ``inf``/``infinity``).

    Shared by every reader of ``history_s`` (``P.yaml``, the cell sheet) and by
    :class:`StressProtocol`, so that all of them accept and refuse the same values.
    """
    if isinstance(value, str):
        text = value.strip()
        if text.lower() in ("inf", "infinity", "+inf"):
            return math.inf
        try:
            value = float(text)
        except ValueError:
            value = text
    if isinstance(value, bool) or not isinstance(value, int | float):
        msg = f"history_s must be a number of seconds >= 0 or inf, got {value!r}"
        raise ValueError(msg)
    history = float(value)
    if not (history >= 0.0):  # also NaN
        msg = (
            f"history_s must be >= 0 s (how long the background stress has acted before "
            f"t = 0) or inf (its steady state), got {value!r}"
        )
        raise ValueError(msg)
    return history


@dataclass(frozen=True)
class Pulse:
    """One light pulse: on at ``t_on_s``, off at ``t_off_s``.

    The stress rises towards ``sigma_act_Pa`` with time constant ``tau_act_s`` and, after
    ``t_off_s``, relaxes from the value it reached towards ``sigma_rel_Pa`` with ``tau_rel_s``.
    """

    t_on_s: float
    t_off_s: float
    sigma_act_Pa: float
    tau_act_s: float
    tau_rel_s: float
    sigma_rel_Pa: float = 0.0

    def __post_init__(self) -> None:
        t_on = require_nonnegative("t_on_s", self.t_on_s, "s")
        t_off = require_finite("t_off_s", self.t_off_s)
        if not t_off > t_on:
            msg = (
                f"t_off_s must be > t_on_s = {t_on:g} s (a pulse ends after it starts), "
                f"got {t_off:g}"
            )
            raise ValueError(msg)
        object.__setattr__(self, "t_on_s", t_on)
        object.__setattr__(self, "t_off_s", t_off)
        object.__setattr__(
            self, "sigma_act_Pa", require_nonnegative("sigma_act_Pa", self.sigma_act_Pa, "Pa")
        )
        object.__setattr__(self, "tau_act_s", require_positive("tau_act_s", self.tau_act_s, "s"))
        object.__setattr__(self, "tau_rel_s", require_positive("tau_rel_s", self.tau_rel_s, "s"))
        object.__setattr__(
            self, "sigma_rel_Pa", require_nonnegative("sigma_rel_Pa", self.sigma_rel_Pa, "Pa")
        )

    @property
    def sigma_off_Pa(self) -> float:
        """Stress reached when the light goes off, :math:`f(t_{off})`."""
        d = (self.t_off_s - self.t_on_s) / self.tau_act_s
        return self.sigma_act_Pa * float(-np.expm1(-d))

    def _since(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Time into the rise (clipped to [0, t_off - t_on]) and time since t_off (>= 0)."""
        t = np.asarray(t, dtype=float)
        a = np.clip(t - self.t_on_s, 0.0, self.t_off_s - self.t_on_s)
        b = np.maximum(t - self.t_off_s, 0.0)
        return a, b

    def stress(self, t: np.ndarray) -> np.ndarray:
        """:math:`f(t)` in Pa."""
        a, b = self._since(t)
        rise = -self.sigma_act_Pa * np.expm1(-a / self.tau_act_s)
        return rise + (self.sigma_off_Pa - self.sigma_rel_Pa) * np.expm1(-b / self.tau_rel_s)

    def rate(self, t: np.ndarray, left: bool = False) -> np.ndarray:
        """:math:`df/dt` in Pa/s (right derivative at the break points, or left)."""
        t = np.asarray(t, dtype=float)
        a, b = self._since(t)
        if left:
            on, off = (t > self.t_on_s) & (t <= self.t_off_s), t > self.t_off_s
        else:
            on, off = (t >= self.t_on_s) & (t < self.t_off_s), t >= self.t_off_s
        up = (self.sigma_act_Pa / self.tau_act_s) * np.exp(-a / self.tau_act_s)
        down = ((self.sigma_off_Pa - self.sigma_rel_Pa) / self.tau_rel_s) * np.exp(
            -b / self.tau_rel_s
        )
        return np.where(on, up, 0.0) - np.where(off, down, 0.0)

    def integral(self, t: np.ndarray) -> np.ndarray:
        r""":math:`\int_0^t f\,dt'` in Pa·s."""
        a, b = self._since(t)
        ta, tr = self.tau_act_s, self.tau_rel_s
        rise = self.sigma_act_Pa * (a + ta * np.expm1(-a / ta))
        relax = self.sigma_rel_Pa * b - (self.sigma_off_Pa - self.sigma_rel_Pa) * tr * np.expm1(
            -b / tr
        )
        return rise + relax


def _pulse_samples(pulses: tuple[Pulse, ...], t: np.ndarray, left: bool) -> tuple:
    """:meth:`Pulse.stress`, :meth:`Pulse.integral` and :meth:`Pulse.rate` of every pulse
    at the times t, arrays (pulses, *t.shape): their expressions, so equal bit for bit, with
    each pulse's times since its start and end and their exponentials formed once."""
    shape = (len(pulses),) + (1,) * t.ndim

    def col(name: str) -> np.ndarray:
        return np.array([getattr(p, name) for p in pulses]).reshape(shape)

    return pulse_curves(
        t,
        col("t_on_s"),
        col("t_off_s"),
        col("sigma_act_Pa"),
        col("tau_act_s"),
        col("tau_rel_s"),
        col("sigma_rel_Pa"),
        col("sigma_off_Pa"),
        left,
    )


def pulse_curves(t, t_on, t_off, sa, ta, tr, sr, s_off, left: bool) -> tuple:
    """Stress, its integral and its rate of pulses given by their parameters (arrays that
    broadcast against ``t[None]``; ``s_off`` is :attr:`Pulse.sigma_off_Pa`): the
    expressions of :class:`Pulse` (:func:`_pulse_samples`; the unit pulses of
    :class:`~rhofit.solvers.gram.EnergyGram`, whose parameters are arrays)."""
    t = t[None, ...]
    drop = s_off - sr
    a = np.clip(t - t_on, 0.0, t_off - t_on)
    b = np.maximum(t - t_off, 0.0)
    ea, eb = -a / ta, -b / tr
    rise_e, fall_e = np.expm1(ea), np.expm1(eb)
    value = -sa * rise_e + drop * fall_e
    integral = sa * (a + ta * rise_e) + (sr * b - drop * tr * fall_e)
    if left:
        on, off = (t > t_on) & (t <= t_off), t > t_off
    else:
        on, off = (t >= t_on) & (t < t_off), t >= t_off
    rate = np.where(on, (sa / ta) * np.exp(ea), 0.0) - np.where(off, (drop / tr) * np.exp(eb), 0.0)
    return value, integral, rate


@dataclass(frozen=True)
class Segment:
    r"""The activation stress on one interval :math:`[t_0, t_1)` between break points.

    :math:`\sigma_0(t) = c_0 + \sum_m c_m e^{-\mu_m (t - t_0)}` with ``rates`` :math:`\mu_m`
    (1/s) and ``amplitudes`` :math:`c_m` (Pa) at the start of the interval.
    """

    t0: float
    t1: float
    constant: float
    rates: tuple[float, ...]
    amplitudes: tuple[float, ...]


@dataclass(frozen=True)
class StressProtocol:
    """Background stress ``sigma_out_Pa`` (uniform) and light pulses.

    ``history_s``: how long the background stress has acted before t = 0 (s, >= 0 or
    ``inf``; 0: switched on at t = 0, the seed's start from rest).
    """

    sigma_out_Pa: float = 0.0
    pulses: tuple[Pulse, ...] = field(default_factory=tuple)
    history_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "sigma_out_Pa", require_nonnegative("sigma_out_Pa", self.sigma_out_Pa, "Pa")
        )
        object.__setattr__(self, "history_s", parse_history(self.history_s))
        pulses = tuple(self.pulses)
        for i, p in enumerate(pulses):
            if not isinstance(p, Pulse):
                msg = f"pulses[{i}] must be a Pulse, got {type(p).__name__}"
                raise TypeError(msg)
        order = sorted(range(len(pulses)), key=lambda i: pulses[i].t_on_s)
        for a, b in zip(order, order[1:], strict=False):
            if pulses[b].t_on_s < pulses[a].t_off_s:
                msg = (
                    f"pulses overlap: pulse {b + 1} starts at t_on_s = {pulses[b].t_on_s:g} s "
                    f"before pulse {a + 1} ends at t_off_s = {pulses[a].t_off_s:g} s; "
                    "each pulse must start at or after the end of the previous one"
                )
                raise ValueError(msg)
        object.__setattr__(self, "pulses", tuple(pulses[i] for i in order))

    # --- time functions -------------------------------------------------------------
    def sigma_out(self, t: np.ndarray) -> np.ndarray:
        """Background stress at times ``t`` (0 before -history_s, the value at 0+ at t = 0)."""
        t = np.asarray(t, dtype=float)
        return np.where(t >= -self.history_s, self.sigma_out_Pa, 0.0)

    @property
    def starts_at_rest(self) -> bool:
        """True when the background switches on at t = 0 (no history, the seed's start)."""
        return self.history_s == 0.0

    def sigma_0(self, t: np.ndarray) -> np.ndarray:
        """Activation stress :math:`\\sigma_0(t)` in Pa."""
        t = np.asarray(t, dtype=float)
        out = np.zeros_like(t)
        for p in self.pulses:
            out = out + p.stress(t)
        return out

    def sigma_0_rate(self, t: np.ndarray, left: bool = False) -> np.ndarray:
        """:math:`d\\sigma_0/dt` in Pa/s (right derivative at break points, or left)."""
        t = np.asarray(t, dtype=float)
        out = np.zeros_like(t)
        for p in self.pulses:
            out = out + p.rate(t, left=left)
        return out

    def sigma_0_integral(self, t: np.ndarray) -> np.ndarray:
        """:math:`\\int_0^t \\sigma_0` in Pa·s."""
        t = np.asarray(t, dtype=float)
        out = np.zeros_like(t)
        for p in self.pulses:
            out = out + p.integral(t)
        return out

    def samples(self, t: np.ndarray, left: bool = False) -> tuple[np.ndarray, ...]:
        """:meth:`sigma_0`, :meth:`sigma_0_integral` and :meth:`sigma_0_rate` at ``t`` at once.

        The same expressions, pulse by pulse (the results are equal bit for bit), with each
        pulse's times since its start and end, and its exponentials, formed once.
        """
        t = np.asarray(t, dtype=float)
        sig, isig, dsig = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
        if self.pulses:  # every pulse at once, one row each, summed in the pulses' order
            for value, integral, rate in zip(*_pulse_samples(self.pulses, t, left), strict=True):
                sig, isig, dsig = sig + value, isig + integral, dsig + rate
        return sig, isig, dsig

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times at which the protocol is not smooth: 0 and every t_on, t_off."""
        pts = {0.0}
        for p in self.pulses:
            pts.add(p.t_on_s)
            pts.add(p.t_off_s)
        return tuple(sorted(pts))

    @property
    def fastest_time_s(self) -> float:
        """Shortest time constant of the protocol (inf without pulses)."""
        taus = [min(p.tau_act_s, p.tau_rel_s) for p in self.pulses]
        return min(taus) if taus else float("inf")

    def segments(self, t_end: float) -> list[Segment]:
        """Split ``[0, t_end]`` at the break points; each piece is constant + exponentials."""
        knots = [b for b in self.breakpoints if b < t_end] + [float(t_end)]
        segs: list[Segment] = []
        for t0, t1 in zip(knots[:-1], knots[1:], strict=True):
            const = 0.0
            amps: dict[float, float] = {}
            for p in self.pulses:
                if t0 < p.t_on_s:
                    continue
                if t0 < p.t_off_s:  # rising
                    const += p.sigma_act_Pa
                    mu = 1.0 / p.tau_act_s
                    a = -p.sigma_act_Pa * np.exp(-(t0 - p.t_on_s) * mu)
                else:  # relaxing
                    const += p.sigma_rel_Pa
                    mu = 1.0 / p.tau_rel_s
                    a = (p.sigma_off_Pa - p.sigma_rel_Pa) * np.exp(-(t0 - p.t_off_s) * mu)
                amps[mu] = amps.get(mu, 0.0) + float(a)
            rates = tuple(amps)
            segs.append(Segment(t0, t1, const, rates, tuple(amps[m] for m in rates)))
        return segs
