r"""Where a misfit is: residual diagnostics per window, path and point, and the findings they
name in words (the fit's ``diagnostics`` table).

The misfit test of :mod:`rhofit.fit.noise` says *that* the whitened residuals keep
structure; this module says *where*, from the residual table of the fit
(:meth:`~rhofit.fit.objective.Objective.residual_table`). Under the error model the
whitened residuals :math:`e_i` are independent with one variance, so each check compares a
part of them with the rest:

* **windows**: the record cut at the light's edges (before pulse 1, pulse 1, after it up to
  the next pulse, ...; kymographs: every path together). Per window the mean square of
  :math:`e` over that of the other windows (an F ratio, :math:`p` from
  :math:`F_{n_w,\,n-n_w}`) and the runs test of its signs; a window is a finding when
  either :math:`p`, Bonferroni-corrected over the windows and the two tests, is below
  ``alpha``.
* **paths** (kymographs): the same F ratio per path against the other paths.
* **an isolated outlier**: a mark's :math:`|e_i|` over the rms of the other whitened
  residuals (under a wrong model their structure widens it, so a point must stand out
  beyond the structure); a trace's frame from the data alone, before any fit
  (:func:`_spikes`: its distance to the lines through both its neighbourhoods, over the sd
  that distance has under the trace's scatter), so that a bad frame cannot derail the fit.
  :math:`p = n\,\mathrm{erfc}(|z|/\sqrt2)` (Bonferroni over the points) and at least
  :data:`GROSS` sd; up to :data:`MAX_OUTLIERS` points. More than that is no isolated
  outlier but heavier tails than the error model (named as such).
* **a step** (strain energy): the jump of the raw residuals' means over :data:`STEP_SIDE`
  samples either side of each sample (outliers left out), in standard errors of the noise
  read from their first differences (:func:`_noise_rho`: AR(1) noise of correlation rho
  gives them the lag-1 correlation -(1 - rho)/2, a smooth misfit barely moves them; the
  whitening's rho, which a misfit drives up, would hide the step behind itself); the
  largest that is significant (Bonferroni over the samples), at least
  :data:`STEP_SHARP` standard errors and sharp (:data:`STEP_SHARPNESS`: the jump over 2
  samples either side is most of it; the fit's own bends after a light edge are not) is a
  step, named with its time and its size relative to the fit there. A smooth model cannot
  follow a jump of the data, so its residuals keep it, whatever the fit does
  elsewhere.
* **a drift** (strain energy): the slope of the raw residuals in time, its standard error
  inflated for the AR(1) correlation; named when significant and no step is.

Every p is Bonferroni-corrected within its check and over the family (:data:`FAMILY`: the
windows and paths, the trace's shape); a finding is a check whose corrected p is below
``alpha``, :func:`findings` names the most specific ones, and ``located_p`` is the smallest
corrected p: a finding and a located misfit are one thing. A finding's
``t_s``/``t_end_s``/``path_id``/``rows`` say which data it concerns, for
:func:`information_share` (what a misfit degrades).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.special import erfc, fdtrc

from rhofit.fit.noise import runs_test
from rhofit.fit.profiles import Information

__all__ = ["Finding", "diagnostics_table", "findings", "information_share", "MAX_OUTLIERS"]

#: isolated outliers named, at most; more significant points are heavier tails
MAX_OUTLIERS = 3
#: the located checks' family: the windows and paths, and the trace's shape (a step or a
#: drift); each p is Bonferroni-corrected within its check and for the family
FAMILY = 2
#: an outlier is a gross error: at least this many sd from the rest, whatever the
#: Bonferroni threshold (3.6 sd for 32 marks), which a fit under a wrong model meets where
#: several paths leave it at once
GROSS = 5.0
#: samples either side of a step for its size (medians)
STEP_SIDE = 8
#: the jump across a step, in standard errors, for it to be named a step (not a slope)
STEP_SHARP = 6.0
#: a step is sharp: the jump over 2 samples either side at least this share of the jump
#: over :data:`STEP_SIDE` (a ramp or a slow misfit: about 2 / STEP_SIDE)
STEP_SHARPNESS = 0.6


@dataclass(frozen=True)
class Finding:
    """One located structure of the residuals: ``kind`` (``outlier``, ``tails``, ``step``,
    ``drift``, ``window``, ``path``), the words a user reads, its corrected p, the data it
    concerns (times ``t_s``..``t_end_s``, a ``path_id``, ``rows`` of the residual table) and
    its ``size`` (outlier: its ratio to its neighbours or its offset in the data's unit;
    step: relative; drift: relative per hour; window and path: the mean-square ratio)."""

    kind: str
    text: str
    p: float
    t_s: float = math.nan
    t_end_s: float = math.nan
    path_id: str = ""
    size: float = math.nan
    rows: tuple = field(default=(), repr=False)


def _columns(res: pd.DataFrame) -> tuple[str, str, str, str]:
    """(data, fit, raw residual, whitened residual) columns of a scene's residual table."""
    if "strain_energy_pJ" in res:
        return "strain_energy_pJ", "fit_pJ", "residual_pJ", "whitened_pJ"
    return "x_um", "fit_um", "residual_um", "whitened_um"


def _robust_sd(e: np.ndarray) -> float:
    mad = 1.4826 * float(np.median(np.abs(e - np.median(e))))
    return mad if mad > 0 else float(np.std(e)) or 1.0


def _windows(t: np.ndarray, pulses) -> list[tuple[str, float, float]]:
    """The record cut at the light's edges: (label, start, end), half open."""
    edges = [-math.inf]
    labels = []
    for k, (on, off) in enumerate(pulses, start=1):
        labels += [("before pulse 1" if k == 1 else f"after pulse {k - 1}"), f"pulse {k}"]
        edges += [on, off]
    labels.append(f"after pulse {len(pulses)}" if pulses else "the record")
    edges.append(math.inf)
    out = []
    for label, a, b in zip(labels, edges[:-1], edges[1:], strict=True):
        inside = (t >= a) & (t < b)
        if inside.any():
            out.append((label, float(t[inside].min()), float(t[inside].max())))
    return out


def _part_tests(e: np.ndarray, mask: np.ndarray, groups: np.ndarray) -> tuple[float, float, float]:
    """(mean-square ratio, its F p, the runs test's p) of the residuals in ``mask``."""
    n_in, n_out = int(mask.sum()), int((~mask).sum())
    if n_in < 3 or n_out < 3:
        return math.nan, 1.0, 1.0
    ms_in, ms_out = float(np.mean(e[mask] ** 2)), float(np.mean(e[~mask] ** 2))
    if ms_in <= 1e-300 and ms_out <= 1e-300:  # an exact fit: nothing to compare
        return math.nan, 1.0, 1.0
    ratio = ms_in / ms_out if ms_out > 0 else math.inf
    p_f = float(fdtrc(n_in, n_out, ratio)) if np.isfinite(ratio) else 0.0
    series = [np.sign(e[mask & (groups == g)]) for g in np.unique(groups[mask])]
    _, _, p_runs = runs_test([s for s in series if s.size > 1])
    return ratio, p_f, float(p_runs)


def diagnostics_table(res: pd.DataFrame, pulses, alpha: float) -> tuple[pd.DataFrame, list]:
    """Per window (and per path of a kymograph): points, mean-square ratio, F p, runs p and
    the corrected p; and the findings among them (:class:`Finding` of kind window/path)."""
    _, _, _, wcol = _columns(res)
    e = res[wcol].to_numpy(float)
    t = res.t_s.to_numpy(float)
    groups = res.path_id.astype(str).to_numpy() if "path_id" in res else np.zeros(t.size, str)
    parts = [
        ("window", label, (t >= a) & (t <= b), a, b, "") for label, a, b in _windows(t, pulses)
    ]
    if "path_id" in res and len(np.unique(groups)) > 1:
        for g in dict.fromkeys(groups):
            m = groups == g
            parts.append(("path", f"path {g}", m, float(t[m].min()), float(t[m].max()), g))
    n_tests = FAMILY * 2 * max(len(parts), 1)
    rows, found = [], []
    for kind, label, m, a, b, g in parts:
        ratio, p_f, p_runs = _part_tests(e, m, groups)
        p = min(1.0, n_tests * min(p_f, p_runs))
        rows.append(dict(kind=kind, label=label, path_id=g, t_start_s=a, t_end_s=b,
                         n=int(m.sum()), mean_square_ratio=ratio, f_p=p_f, runs_p=p_runs,
                         p=p))  # fmt: skip
        if p < alpha:
            why = (f"residuals {ratio:.2g}× the rest's (mean square)" if p_f <= p_runs
                   else "residuals in long runs of one sign")  # fmt: skip
            where = f"during {label}" if label.startswith("pulse") else label
            if kind == "path":
                text = f"path {g} disagrees with the rest: {why}"
            else:
                text = f"the model does not follow the record {where} ({a:.0f}–{b:.0f} s): {why}"
            found.append(Finding(kind, text, p, a, b, g, ratio, tuple(np.flatnonzero(m))))
    return pd.DataFrame(rows), found


def outliers(res: pd.DataFrame, alpha: float, pulses=()) -> list[Finding]:
    """Isolated outlying points (module docstring); one ``tails`` finding where more than
    :data:`MAX_OUTLIERS` points are significant. A trace (strain energy) is judged by
    :func:`_spikes`, from the data alone; marks by their whitened residuals. ``pulses``:
    the light's edges (unused: a kink there is followed by one of the two lines)."""
    dcol, _, rcol, wcol = _columns(res)
    n = len(res)
    if n < 10:
        return []
    if dcol == "strain_energy_pJ":
        z = _spikes(res.t_s.to_numpy(float), res[dcol].to_numpy(float))
    else:  # the raw residual (its whitened one echoes in the next mark's) against the rms
        # of the others: under a wrong model their structure widens it, so that only a
        # point far beyond the structure is an outlier
        e = res[rcol].to_numpy(float)
        ss = float(e @ e)
        z = np.abs(e) / np.sqrt(np.maximum(ss - e**2, 1e-300) / (n - 1))
    groups = res.path_id.astype(str).to_numpy() if "path_id" in res else np.zeros(n, str)
    pz = n * erfc(z / math.sqrt(2.0))
    hits = np.flatnonzero((pz < alpha) & (z >= GROSS))
    if hits.size > MAX_OUTLIERS:
        text = (f"{hits.size} points lie far from the fit (beyond what the error model's normal "
                "errors allow): heavier tails, not one bad point")  # fmt: skip
        return [Finding("tails", text, float(min(1.0, pz.min())))]
    out = []
    for i in hits[np.argsort(-z[hits])]:
        out.append(_outlier(res, int(i), z[i], float(min(1.0, pz[i])), groups, dcol, rcol))
    return out


def _spikes(t: np.ndarray, y: np.ndarray, side: int = 4) -> np.ndarray:
    """|z| of each sample of a trace against both its neighbourhoods: the smaller of its
    distances to the straight lines through the ``side`` samples before and after it (its
    next neighbours left out, so that two bad frames in a row do not hide each other),
    extrapolated to it, and to their medians, where all lie on one side of it (a spike; at
    a kink, a step or a steep rise, the light's edges, one line continues through it; a bad
    frame among a side's samples moves its line, not its median); near an end of the trace,
    the one side there is. Over the sd such a distance has under noise alone: the
    scatter (a robust sd of the second differences) times sqrt(1 + the extrapolation's
    variance)."""
    n = y.size
    d = np.zeros(n)
    var_pred = np.full(n, np.inf)
    for i in range(n):
        sides = [sl for sl in (slice(i - 1 - side, i - 1), slice(i + 2, i + 2 + side))
                 if sl.start >= 0 and sl.stop <= n]  # fmt: skip
        if not sides:
            continue
        best, ok, v, sign = np.inf, True, 0.0, 0.0
        for sl in sides:
            tt, yy = t[sl], y[sl]
            tc = tt - tt.mean()
            slope = float(tc @ (yy - yy.mean()) / (tc @ tc))
            # the line, and the side's median (robust to a bad frame among its samples)
            for r in (y[i] - (yy.mean() + slope * (t[i] - tt.mean())), y[i] - np.median(yy)):
                ok &= sign == 0.0 or np.sign(r) == sign
                sign = np.sign(r)
                best = min(best, abs(r))
            v = max(v, 1.0 / side + (t[i] - tt.mean()) ** 2 / float(tc @ tc))
        if ok:
            d[i], var_pred[i] = best, v
    sd = _robust_sd(np.diff(y, 2)) / math.sqrt(6.0)  # var of a 2nd difference: 6 sd^2
    return d / (sd * np.sqrt(1.0 + var_pred))


def _outlier(res, i, z, p, groups, dcol, rcol) -> Finding:
    t = float(res.t_s.iloc[i])
    if dcol == "strain_energy_pJ":
        data = res[dcol].to_numpy(float)
        near = [j for j in range(max(i - 3, 0), min(i + 4, data.size)) if j != i]
        base = float(np.median(data[near])) if near else math.nan
        ratio = data[i] / base if base > 0 else math.nan
        if np.isfinite(ratio) and ratio >= 2.0:
            how = f"{ratio:.3g}× its neighbours"
        elif np.isfinite(ratio) and 0 < ratio <= 0.5:
            how = f"1/{1 / ratio:.3g} of its neighbours"
        else:
            how = f"{data[i] - base:+.3g} pJ off its neighbours"
        text = f"one frame at {t:.0f} s is {how} ({z:.0f} sd)"
        return Finding("outlier", text, p, t, t, "", ratio, (i,))
    off = float(res[rcol].iloc[i])
    text = f"one mark of path {groups[i]} at {t:.0f} s lies {off:+.2g} µm off its path ({z:.0f} sd)"
    return Finding("outlier", text, p, t, t, str(groups[i]), off, (i,))


def _noise_rho(dr: np.ndarray) -> float:
    """The AR(1) correlation of a noise from its first differences ``dr``: their lag-1
    correlation is -(1 - rho)/2 (-1/2 for independent noise), robust to a few large ones (a
    step, a bad frame: the largest 2 % left out); in [0, 0.95]."""
    if dr.size < 10:
        return 0.0
    d = dr - np.median(dr)
    keep = np.abs(d) <= np.quantile(np.abs(d), 0.98)
    a, b = d[:-1][keep[:-1] & keep[1:]], d[1:][keep[:-1] & keep[1:]]
    denom = math.sqrt(float(a @ a) * float(b @ b))
    if denom <= 0:
        return 0.0
    return float(np.clip(1.0 + 2.0 * float(a @ b) / denom, 0.0, 0.95))


def step_or_drift(res: pd.DataFrame, rho: float, alpha: float, keep: np.ndarray) -> list[Finding]:
    """A step in the trace (a sharp jump of the residuals) or else a drift (module
    docstring), over the samples in ``keep`` (outliers left out); strain energy only."""
    if "path_id" in res:
        return []
    idx = np.flatnonzero(keep)
    if idx.size < 4 * STEP_SIDE:
        return []
    r = res.residual_pJ.to_numpy(float)[idx]
    fit = res.fit_pJ.to_numpy(float)[idx]
    t = res.t_s.to_numpy(float)[idx]
    n = r.size
    inflate = math.sqrt((1 + abs(rho)) / (1 - abs(rho))) if abs(rho) < 1 else math.inf
    # the step's standard error from the noise alone, seen in the first differences: a
    # smooth misfit barely moves them (the AR(1) rho of the whitening, which a +30 % step
    # drives to 0.7 against 0 for the clean trace, would hide the step behind itself), while
    # AR(1) noise of correlation rho gives them the lag-1 correlation -(1 - rho)/2 and the
    # variance 2 sigma^2 (1 - rho)
    dr = np.diff(r)
    rho_n = _noise_rho(dr)
    sigma = _robust_sd(dr) / math.sqrt(2.0 * (1.0 - rho_n))  # the noise's marginal sd
    sd_r = sigma * math.sqrt((1.0 + rho_n) / (1.0 - rho_n))  # that of a mean, per sample
    m = STEP_SIDE
    c = np.concatenate([[0.0], np.cumsum(r)])
    k = np.arange(m - 1, n - m)  # the step between sample k and k + 1

    def jump(w: int) -> np.ndarray:  # the means of w samples after k + 1 less those before
        return (c[k + 1 + w] - c[k + 1]) / w - (c[k + 1] - c[k + 1 - w]) / w

    wide = jump(m)
    z = wide / (sd_r * math.sqrt(2.0 / m)) if sd_r > 0 else np.zeros(k.size)
    with np.errstate(divide="ignore", invalid="ignore"):
        sharp = jump(2) / wide  # a step: about 1; a bend or a slow misfit: about 2/m
    p_k = np.minimum(1.0, FAMILY * n * erfc(np.abs(z) / math.sqrt(2.0)))
    ok = (p_k < alpha) & (np.abs(z) >= STEP_SHARP) & (sharp >= STEP_SHARPNESS)
    if ok.any():
        best = int(np.argmax(np.where(ok, np.abs(z), 0.0)))
        kb = int(k[best])
        level = float(np.median(fit[kb + 1 - m : kb + 1 + m]))
        if level > 0:
            t_step = float(t[kb + 1])
            size = float(wide[best]) / level
            text = f"a step of {size:+.0%} at {t_step:.0f} s"
            return [Finding("step", text, float(min(1.0, p_k[best])), t_step, float(t[-1]), "",
                            size, tuple(idx[kb + 1 :]))]  # fmt: skip
    # a drift: the raw residuals' slope, least squares, its se inflated for AR(1)
    tc = t - t.mean()
    slope = float(tc @ (r - r.mean()) / (tc @ tc))
    resid = r - r.mean() - slope * tc
    se_slope = math.sqrt(float(resid @ resid) / (n - 2) / float(tc @ tc)) * inflate
    p_drift = float(erfc(abs(slope) / se_slope / math.sqrt(2.0))) if se_slope > 0 else 1.0
    p_drift = min(1.0, FAMILY * p_drift)
    mean_fit = float(np.mean(fit))
    if p_drift < alpha and mean_fit > 0:
        per_h = slope * 3600.0 / mean_fit
        text = f"a drift of {per_h:+.0%} of the mean energy per hour the model lacks"
        return [Finding("drift", text, p_drift, float(t[0]), float(t[-1]), "",
                        per_h, tuple(idx))]  # fmt: skip
    return []


def findings(
    res: pd.DataFrame, pulses, rho: float, alpha: float
) -> tuple[pd.DataFrame, list, float]:
    """The diagnostics table, the findings (outliers first, then a step or drift, then the
    windows and paths), and ``located_p``: the smallest p of the located checks, Bonferroni
    over them (windows and paths together, the step, the drift)."""
    out = outliers(res, alpha, pulses)
    keep = np.ones(len(res), bool)
    for f in out:
        keep[list(f.rows)] = False
    table, parts = diagnostics_table(res, pulses, alpha)
    shape = step_or_drift(res, rho, alpha, keep)
    located = [f.p for f in shape] + [float(table.p.min()) if len(table) else 1.0]
    located_p = min(located)  # each p is corrected within its check and for the family
    rows = [dict(kind=f.kind, label=f.text, path_id=f.path_id, t_start_s=f.t_s,
                 t_end_s=f.t_end_s, n=len(f.rows), size=f.size, p=f.p, finding=True)
            for f in [*out, *shape]]  # fmt: skip
    table = pd.concat([table.assign(finding=table.p < alpha), pd.DataFrame(rows)],
                      ignore_index=True)  # fmt: skip
    # the windows a step or a drift explains are not named again
    named = shape + ([p for p in parts if not shape])
    return table, [*out, *named], located_p


def information_share(J: np.ndarray, rows, a: np.ndarray) -> float:
    r"""The share of what the data know of :math:`c = a\cdot\theta` that comes from ``rows``:
    :math:`1 - \mathrm{var}(c)/\mathrm{var}_{-W}(c)`, the variances from the Gauss–Newton
    information :math:`J^TJ` of all rows and of the rows outside W (1 where c is not
    estimable without them)."""
    rows = np.asarray(rows, dtype=int)
    if rows.size == 0:
        return 0.0
    out = np.ones(J.shape[0], bool)
    out[rows] = False
    v_all, v_out = _variance(J, a), _variance(J[out], a)
    if not np.isfinite(v_all):
        return math.nan
    return 1.0 if not np.isfinite(v_out) else float(max(0.0, 1.0 - v_all / v_out))


def _variance(J: np.ndarray, a: np.ndarray) -> float:
    return Information.of(J).variance(np.asarray(a, dtype=float))
