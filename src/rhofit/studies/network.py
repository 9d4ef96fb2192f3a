"""What the pipeline asks of the network: the seed's Fig. 4h, Fig. 3e,f and Fig. 3d, and the
network's error against run time.

* :func:`fibre_kymograph` (Fig. 4h): a fibre along the cell's long axis with the continuum
  parameters fitted to a cell; material points of the fibre at the marked paths' reference
  positions, side by side with the 1D bar's paths for the same parameters. Only the
  response to the activation is compared: the seed's network has no uniform motor stress
  (σ_out of the fit, which at the bar's free ends is a separate contraction), so both
  sides run without it. The cable network's dipole strength F0 is fitted to the bar's
  paths (:func:`fit_dipole`): the seed's Fig. 4h takes "the fitted parameters from the
  continuum model, which are E_c, η_c, γ_c" and gives no F0.
* :func:`background_contraction` (Fig. 3e,f): three fibres through an activation region
  that spans part of the cell's width, with only the fibres contracting or the background
  too; the fibres' transverse pinching and how much the background flows.
* :func:`flow_calibration` (Fig. 3d): the mean flow next to the activation region of a
  uniform network and of its continuum twin, the 2D model with the same elastic constants.
The network's error against run time is in :mod:`rhofit.verification.network`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
from scipy.optimize import minimize_scalar

from rhofit.models.bar import MaxwellBar
from rhofit.models.network.mechanics import Activation, NetworkParameters
from rhofit.models.parameters import build_model
from rhofit.models.protocol import Pulse, StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate
from rhofit.solvers.network import build_cell, run_network

__all__ = [
    "flow_calibration",
    "bar_from_fit",
    "fibre_flow",
    "fibre_kymograph",
    "fit_dipole",
    "mapping_dipole",
    "scaled",
    "DipoleFit",
    "outside_rms",
    "kymograph_summary",
    "background_contraction",
    "box_flow",
]

LINKS = ("cable", "spring")


def bar_from_fit(fit: pd.DataFrame, cell) -> tuple[MaxwellBar, StressProtocol]:
    """The glass bar and protocol of a kymograph cell's fit (its parquet of parameters)."""
    v = fit.set_index("parameter")["value"]
    need = ("E_Pa", "eta_Pa_s", "gamma_Pa_s_per_um2", "sigma_act_Pa", "tau_act_s", "tau_rel_s")
    missing = [k for k in need if k not in v.index]
    if missing:
        msg = f"cell {cell.cell_id}: the fit has no {', '.join(missing)} (not a kymograph fit?)"
        raise ValueError(msg)
    phys = {k: float(x) for k, x in v.items()}
    return build_model(phys, "kymograph", cell.L_um, cell.l0_um, cell.pulses)


def box_flow(
    vertices: pd.DataFrame,
    l0_um: float,
    width_um: float = 3.0,
    fibres_only: bool = True,
    halfheight_um: float = np.inf,
) -> pd.DataFrame:
    """Mean inward velocity (nm/s, positive: towards the activation region) of the vertices
    with l0 < |x| < l0 + width and |y| < halfheight (the fibres' only, by default), per time."""
    v = vertices[vertices.fibre >= 0] if fibres_only else vertices
    ax = v.x_um.abs()
    box = v[(ax > l0_um) & (ax < l0_um + width_um) & (v.y_um.abs() < halfheight_um)]
    inward = -np.sign(box.x_um) * box.vx_um_per_s * 1e3
    return (
        inward.groupby(box.t_s).mean().rename("flow_nm_per_s").reset_index().astype(float)
    )  # fmt: skip


def fibre_flow(
    bar: MaxwellBar, protocol: StressProtocol, vertices: pd.DataFrame, width_um: float = 3.0
) -> pd.DataFrame:
    """Mean inward flow (nm/s) of the fibre next to the activation region, l0 < |x| < l0 + w:
    one row per source (``continuum``: the 1D bar without σ_out, as in
    :func:`fibre_kymograph`; ``network (...)``: its fibre vertices) and time."""
    t = np.unique(vertices.t_s)
    x = np.linspace(bar.l0_um, min(bar.l0_um + width_um, bar.L_um), 16)
    sol = simulate(
        bar, StressProtocol(0.0, protocol.pulses), Request(t_s=t[t > 0], x_um=x, velocity=True),
        "exact", SolverOptions(tol=1e-6, max_modes=8192, strict=False),
    )  # fmt: skip
    inward = -1e3 * sol.velocity_um_per_s.mean(axis=1)  # x > 0: inwards is -x
    cont = np.concatenate([np.zeros(int(np.sum(t <= 0))), inward])
    frames = [pd.DataFrame({"source": "continuum", "t_s": t, "flow_nm_per_s": cont})]
    for kind, v in vertices.groupby("links", sort=False):
        f = box_flow(v, bar.l0_um, width_um)
        frames.append(f.assign(source=f"network ({kind})")[["source", "t_s", "flow_nm_per_s"]])
    return pd.concat(frames, ignore_index=True)


def scaled(protocol: StressProtocol, scale: float) -> StressProtocol:
    """The protocol without σ_out and with every pulse's stresses times ``scale``."""
    return StressProtocol(0.0, tuple(
        dataclasses.replace(p, sigma_act_Pa=scale * p.sigma_act_Pa,
                            sigma_rel_Pa=scale * p.sigma_rel_Pa)
        for p in protocol.pulses
    ))  # fmt: skip


def outside_rms(x_net: np.ndarray, x_cont: np.ndarray, X_um: np.ndarray, l0_um: float) -> float:
    """RMS distance (µm) of network paths from continuum paths (rows: times, columns:
    tracers), over the tracers that start outside the activation region, |X| > l0."""
    out = np.abs(np.asarray(X_um)) > l0_um
    return float(np.sqrt(np.mean((x_net[:, out] - x_cont[:, out]) ** 2)))


@dataclasses.dataclass(frozen=True)
class DipoleFit:
    """The fitted dipole: ``scale`` times the mapping's F0 = σ_act A_f (``F0_pN``, per
    link at the plateau), the RMS it leaves outside the region (µm) and the network runs
    the fit took; ``best``: the (network, run) at ``scale`` with its vertices recorded, so
    that its kymograph is not run again."""

    scale: float
    F0_pN: float
    F0_mapping_pN: float
    rms_um: float
    n_runs: int
    converged: bool
    best: tuple | None = dataclasses.field(default=None, compare=False, repr=False)


def _network_paths(bar, protocol, X_um, t_end_s, width_um, spacing_um, background_E,
                   background_eta, record_every_s, links, remeshing=True,
                   record_vertices=True, activation=None):  # fmt: skip
    params = NetworkParameters.from_bar(
        bar, background_E=background_E, background_eta=background_eta, links=links
    )
    net = build_cell(
        params, bar.L_um, width_um / 2, spacing_um, (0.0,), protocol,
        activation or Activation(bar.l0_um),
    )  # fmt: skip
    run = run_network(
        net, t_end_s, record_every_s, tracers_X_um=X_um, record_vertices=record_vertices,
        remesh_every=1 if remeshing else 2**62,
    )  # fmt: skip
    return net, run


def mapping_dipole(
    bar: MaxwellBar,
    protocol: StressProtocol,
    width_um: float,
    spacing_um: float,
    links: str = "cable",
) -> float:
    """The mapping's dipole (pN) at the plateau of the largest pulse: σ_act A_f, with the
    cross-section A_f at the cell's mean initial rest length."""
    net = build_cell(NetworkParameters.from_bar(bar, links=links), bar.L_um, width_um / 2,
                     spacing_um, (0.0,))  # fmt: skip
    sigma = max((p.sigma_act_Pa for p in protocol.pulses), default=0.0)
    return float(net.params.fibre_area(net.l0_mean) * sigma)


def fit_dipole(
    bar: MaxwellBar,
    protocol: StressProtocol,
    X_um: np.ndarray,
    x_cont: np.ndarray,
    t_end_s: float,
    width_um: float = 20.0,
    spacing_um: float = 1.0,
    background_E: float = 0.01,
    background_eta: float = 0.001,
    record_every_s: float = 10.0,
    links: str = "cable",
    bounds: tuple[float, float] = (0.05, 1.5),
    xatol: float = 0.01,
    remeshing: bool = True,
) -> DipoleFit:
    r"""Fit the dipole strength of the network's fibre to the continuum paths.

    One parameter, the factor s on the mapping's dipole :math:`F_0 = \sigma_{act} A_f`
    (:class:`rhofit.models.network.mechanics.CableNetwork`): bounded Brent minimisation of
    :func:`outside_rms`, the RMS distance of the network's tracers that start outside the
    activation region from the continuum's paths ``x_cont`` (rows: the times 0,
    ``record_every_s``, ..., ``t_end_s``; columns: ``X_um``) over the whole record, the
    activation and the flow back after it. Ours: the seed fits its network's kymograph to
    the continuum's (Fig. 4h) with E_c, η_c, γ_c of the continuum fit and gives no F0.
    Each evaluation is one network run (``bench/bench_network.py`` times one); the best
    run is kept (``best``), so the kymograph need not run it again.
    """
    runs, best = [], {}

    def rms(s: float) -> float:
        net, run = _network_paths(
            bar, scaled(protocol, s), X_um, t_end_s, width_um, spacing_um, background_E,
            background_eta, record_every_s, links, remeshing,
        )  # fmt: skip
        x = run.tracers.pivot(index="t_s", columns="tracer", values="x_um").to_numpy()
        r = outside_rms(x, x_cont, X_um, bar.l0_um)
        if not runs or r < min(rr for _, rr in runs):
            best["run"] = (net, run)
        runs.append((s, r))
        return r

    res = minimize_scalar(rms, bounds=bounds, method="bounded", options={"xatol": xatol})
    s_best, r_best = min(runs, key=lambda sr: sr[1])
    F0 = mapping_dipole(bar, protocol, width_um, spacing_um, links)
    return DipoleFit(float(s_best), float(s_best * F0), float(F0), float(r_best), len(runs),
                     bool(res.success), best["run"])  # fmt: skip


def fibre_kymograph(
    bar: MaxwellBar,
    protocol: StressProtocol,
    X_um: np.ndarray,
    t_end_s: float,
    width_um: float = 20.0,
    spacing_um: float = 1.0,
    background_E: float = 0.01,
    background_eta: float = 0.001,
    record_every_s: float = 10.0,
    links: tuple[str, ...] = LINKS,
    fit_F0: tuple[str, ...] = ("cable",),
    remeshing_off: tuple[str, ...] = ("cable",),
    fit_bounds: tuple[float, float] = (0.05, 1.5),
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(paths, vertices, runs): tidy tracer and continuum paths, the network's vertices,
    and one row per run (steps, time step, wall time, remeshing counts, dipole).

    The cell is 2 L long (the bar's half length L each side, free ends like the bar's) and
    ``width_um`` wide, with one fibre along y = 0 and the bar's activation region |x| < l0
    (fixed in space, seed eq. 1.17). The networks in ``fit_F0`` get the dipole strength
    fitted to the bar's paths (:func:`fit_dipole`), the others the mapping's σ_act A_f;
    those in ``remeshing_off`` are run once more at the same dipole without remeshing
    (source ``network (<links>, remeshing off)``: remeshing must not change the paths).
    """
    active = StressProtocol(0.0, protocol.pulses)
    t = np.arange(0.0, t_end_s + record_every_s / 2, record_every_s)
    sol = simulate(
        bar, active, Request(t_s=t[1:], x_um=X_um), "exact",
        SolverOptions(tol=1e-6, max_modes=8192, strict=False),
    )  # fmt: skip
    x_cont = np.asarray(X_um)[None, :] + np.vstack(
        [np.zeros((1, len(X_um))), sol.displacement_um]
    )  # fmt: skip
    frames = [
        pd.DataFrame({"source": "continuum", "path": j, "X_um": X, "t_s": t, "x_um": x_cont[:, j]})
        for j, X in enumerate(X_um)
    ]
    verts, runs = [], []
    geometry = (width_um, spacing_um, background_E, background_eta, record_every_s)
    for kind in links:
        F0 = mapping_dipole(bar, active, width_um, spacing_um, kind)
        fit = None
        if kind in fit_F0:
            fit = fit_dipole(bar, active, X_um, x_cont, t_end_s, *geometry, links=kind,
                             bounds=fit_bounds)  # fmt: skip
        scale = fit.scale if fit is not None else 1.0
        cases = [(f"network ({kind})", True)]
        if kind in remeshing_off:
            cases.append((f"network ({kind}, remeshing off)", False))
        for source, remeshing in cases:
            if remeshing and fit is not None:  # the fit's best run is this one
                net, run = fit.best
            else:
                net, run = _network_paths(
                    bar, scaled(active, scale), X_um, t_end_s, *geometry, kind, remeshing,
                    record_vertices=remeshing,
                )  # fmt: skip
            tr = run.tracers
            frames.append(pd.DataFrame({"source": source, "path": tr.tracer, "X_um": tr.X_um,
                                        "t_s": tr.t_s, "x_um": tr.x_um}))  # fmt: skip
            if remeshing:
                verts.append(run.vertices.assign(links=kind))
            runs.append({
                "source": source, "links": kind, "remeshing": remeshing,
                "n_vertices": int(net.mesh.alive.sum()), "n_steps": run.n_steps,
                "dt_max_s": run.dt_max_s, "wall_s": run.wall_s,
                "F0_fitted": fit is not None, "dipole_scale": scale,
                "F0_pN": scale * F0, "F0_mapping_pN": F0,
                "fit_runs": 0 if fit is None else fit.n_runs,
                "fit_converged": True if fit is None else fit.converged,
                **run.stats,
            })  # fmt: skip
    return (
        pd.concat(frames, ignore_index=True),
        pd.concat(verts, ignore_index=True),
        pd.DataFrame(runs),
    )


def kymograph_summary(
    paths: pd.DataFrame, l0_um: float | None = None, t_off_s: float | None = None
) -> pd.DataFrame:
    """Per network source: RMS and largest distance to the continuum paths (µm), and both
    relative to the continuum's largest displacement. With ``l0_um``, also the RMS over the
    tracers that start outside the activation region (``rms_outside_um``); with ``t_off_s``
    (the light off), the flow back of those tracers from then to the end of the record,
    outwards positive and averaged, the network's (``flowback_um``) and the continuum's."""
    cont_rows = paths[paths.source == "continuum"].set_index(["path", "t_s"])
    cont = cont_rows.x_um
    disp = (cont - cont_rows.X_um).abs()

    def flowback(g):
        g = g[g.X_um.abs() > l0_um]
        t = g.t_s.max()
        a = g[np.isclose(g.t_s, t_off_s)].set_index("path")
        b = g[np.isclose(g.t_s, t)].set_index("path")
        return float((np.sign(b.X_um) * (b.x_um - a.x_um)).mean())

    rows = []
    for src, g in paths[paths.source != "continuum"].groupby("source", sort=False):
        d = g.set_index(["path", "t_s"]).x_um - cont
        d = d.dropna()
        row = {
            "source": src, "rms_um": float(np.sqrt((d**2).mean())),
            "max_um": float(d.abs().max()), "continuum_max_displacement_um": float(disp.max()),
            "rms_relative": float(np.sqrt((d**2).mean()) / disp.max()),
        }  # fmt: skip
        if l0_um is not None:
            X = g.set_index(["path", "t_s"]).X_um.reindex(d.index)
            out = d[X.abs() > l0_um]
            row["rms_outside_um"] = float(np.sqrt((out**2).mean()))
            if t_off_s is not None:
                row["flowback_um"] = flowback(g)
                row["continuum_flowback_um"] = flowback(paths[paths.source == "continuum"])
        rows.append(row)
    return pd.DataFrame(rows)


def background_contraction(
    params: NetworkParameters,
    pulse: Pulse,
    t_end_s: float,
    Lx_um: float = 25.0,
    Ly_um: float = 10.0,
    fibres_y_um: tuple[float, ...] = (-5.0, 0.0, 5.0),
    region_um: tuple[float, float] = (5.0, 7.5),
    spacing_um: float = 1.0,
    record_every_s: float = 30.0,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(vertices, summary) of the two cases of the seed's Fig. 3e,f.

    Fibre ends are held (focal adhesions). ``region_um``: half-widths in x and y of the
    activated rectangle, narrower than the cell. Summary per case: the largest inward
    (towards y = 0) displacement of the outer fibres' vertices, ``pinch_um``, and the ratio
    of the background's mean speed to the fibres' inside the region during activation,
    ``background_over_fibre_speed``.
    """
    protocol = StressProtocol(0.0, (pulse,))
    frames, rows = [], []
    for case, background in (("fibres only", False), ("fibres and background", True)):
        act = Activation(region_um[0], region_um[1], background=background)
        net = build_cell(
            params, Lx_um, Ly_um, spacing_um, fibres_y_um, protocol, act, fix="fibre_ends"
        )
        run = run_network(net, t_end_s, record_every_s)
        v = run.vertices.assign(case=case)
        frames.append(v)
        first = v[v.t_s == 0][["vertex", "y_um"]].rename(columns={"y_um": "y_um0"})
        fib = v[v.fibre >= 0].merge(first, on="vertex")
        outer = fib[fib.y_um0.abs() > 1e-9]
        inward = (outer.y_um0.abs() - outer.y_um.abs()).groupby(outer.t_s).max()
        during = v[(v.t_s > pulse.t_on_s) & (v.t_s <= pulse.t_off_s)]
        inside = (during.x_um.abs() < region_um[0]) & (during.y_um.abs() < region_um[1])
        speed = np.hypot(during.vx_um_per_s, during.vy_um_per_s)
        bg = speed[inside & (during.fibre < 0)].mean()
        fb = speed[inside & (during.fibre >= 0)].mean()
        rows.append({
            "case": case, "pinch_um": float(inward.max()),
            "pinch_at_off_um": float(inward.loc[inward.index <= pulse.t_off_s].iloc[-1]),
            "background_over_fibre_speed": float(bg / fb), "n_steps": run.n_steps,
            "wall_s": run.wall_s, **run.stats,
        })  # fmt: skip
    return pd.concat(frames, ignore_index=True), pd.DataFrame(rows)


#: the seed's 2D parametrisation (λ' = ν/(1 - 2ν), μ' = 1/2) that has the triangular
#: lattice's elastic constants, λ = μ (ν = 1/4), and the mapping factor that makes the
#: lattice's λ = μ = (3/8) c E equal to E/2
LATTICE_NU = 0.25
LATTICE_C = 4.0 / 3.0


def flow_calibration(
    E_Pa: float,
    eta_Pa_s: float,
    gamma_Pa_s_per_um2: float,
    Lx_um: float,
    Ly_um: float,
    l0_um: float,
    pulse: Pulse,
    t_end_s: float,
    spacing_um: float = 1.5,
    record_every_s: float = 20.0,
    box_width_um: float = 3.0,
    h_um: float = 1.5,
    dt_s: float = 4.0,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(flow, summary): the seed's Fig. 3d, discrete against continuum.

    The network is a uniform lattice (every link the material: background = fibre values)
    on [-Lx, Lx] x [-Ly, Ly], boundary held, dipoles on the links along x of the material
    in |x| < l0 at t = 0 (a uniaxial active stress σ0 along x; material, as the twin's
    region). Its continuum twin is :class:`HalfCell2D` with a
    Maxwell activation region, mirrored at x = 0, sides and end fixed, and ν = 1/4 with
    the mapping factor c = 4/3, which give it the lattice's elastic constants. Beside it
    the seed's own continuum side of Fig. 3d, the half cell of Suppl. Note Fig. 5B with
    the same constants: Newtonian activation region and the open cut at x = 0 (zero
    passive traction, seed eq. 1.38; :mod:`rhofit.solvers.twod`), sides and end fixed.
    Flow: the mean x velocity (nm/s, negative: towards the activation region) in the box
    l0 < |x| < l0 + w, |y| < Ly/2, mirrored. Summary per network: the difference from the
    twin over time relative to the twin's peak: median, 90th percentile and largest (the
    lattice snaps now and then under the activation: short spikes); ``half_cell_*``: the
    same against the seed's half cell.
    """
    from rhofit.models.halfcell import HalfCell2D
    from rhofit.solvers.twod import Options2D, default_box, simulate_2d

    protocol = StressProtocol(0.0, (pulse,))
    cell = HalfCell2D(
        E_Pa, eta_Pa_s, gamma_Pa_s_per_um2, Lx_um, Ly_um, l0_um, nu=LATTICE_NU, mu=0.5,
        activation="maxwell", left="symmetric", sides="fixed",
    )  # fmt: skip
    res = simulate_2d(
        cell, protocol, t_end_s, Options2D(h_um=h_um, dt_s=dt_s),
        box_um=default_box(cell, box_width_um),
    )  # fmt: skip
    half_cell = HalfCell2D(
        E_Pa, eta_Pa_s, gamma_Pa_s_per_um2, Lx_um, Ly_um, l0_um, nu=LATTICE_NU, mu=0.5,
    )  # fmt: skip
    half = simulate_2d(
        half_cell, protocol, t_end_s, Options2D(h_um=h_um, dt_s=dt_s),
        box_um=default_box(half_cell, box_width_um),
    )  # fmt: skip
    t = np.arange(0.0, t_end_s + record_every_s / 2, record_every_s)
    cont = np.interp(t, res.t_s, res.box_flow_um_per_s) * 1e3
    cont_half = np.interp(t, half.t_s, half.box_flow_um_per_s) * 1e3
    frames = [
        pd.DataFrame({"source": "continuum (2D twin)", "t_s": t, "flow_nm_per_s": cont}),
        pd.DataFrame(
            {"source": "continuum (seed's half cell)", "t_s": t, "flow_nm_per_s": cont_half}
        ),
    ]
    rows = []
    peak = float(np.abs(cont).max())
    peak_half = float(np.abs(cont_half).max())
    for kind in LINKS:
        params = NetworkParameters(
            E_Pa, eta_Pa_s, gamma_Pa_s_per_um2, c=LATTICE_C, background_E=1.0,
            background_eta=1.0, links=kind,
        )  # fmt: skip
        # the twin's region is its elements with x < l0 on the reference mesh (small
        # strain), i.e. material: the lattice gets the same, not the Eulerian default
        act = Activation(l0_um, background=True, along_x=True, material=True)
        net = build_cell(params, Lx_um, Ly_um, spacing_um, (), protocol, act, fix="boundary")
        run = run_network(net, t_end_s, record_every_s)
        inward = box_flow(run.vertices, l0_um, box_width_um, False, Ly_um / 2)
        flow = -inward.set_index("t_s").flow_nm_per_s.reindex(t).to_numpy()  # x, like 2D
        frames.append(pd.DataFrame({"source": f"network ({kind})", "t_s": t,
                                    "flow_nm_per_s": flow}))  # fmt: skip
        diff = np.abs(flow - cont)
        diff_half = np.abs(flow - cont_half)
        rows.append({
            "source": f"network ({kind})", "continuum_peak_nm_per_s": peak,
            "max_difference_nm_per_s": float(np.nanmax(diff)),
            "max_difference_relative": float(np.nanmax(diff)) / peak,
            "median_difference_relative": float(np.nanmedian(diff)) / peak,
            "p90_difference_relative": float(np.nanquantile(diff, 0.9)) / peak,
            "half_cell_peak_nm_per_s": peak_half,
            "half_cell_median_difference_relative": float(np.nanmedian(diff_half)) / peak_half,
            "half_cell_p90_difference_relative": float(np.nanquantile(diff_half, 0.9)) / peak_half,
            "n_vertices": int(net.mesh.alive.sum()), "n_steps": run.n_steps,
            "wall_s": run.wall_s, **run.stats,
        })  # fmt: skip
    return pd.concat(frames, ignore_index=True), pd.DataFrame(rows)
