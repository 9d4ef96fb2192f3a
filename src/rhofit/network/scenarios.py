"""What the pipeline asks of the network: the seed's Fig. 4h, Fig. 3e,f and Fig. 3d, and the
network's error against run time.

* :func:`fibre_kymograph` (Fig. 4h): a fibre along the cell's long axis with the continuum
  parameters fitted to a cell; material points of the fibre at the marked paths' reference
  positions, side by side with the 1D bar's paths for the same parameters. Only the
  response to the activation is compared: the seed's network has no uniform motor stress
  (σ_out of the fit, which at the bar's free ends is a separate contraction), so both
  sides run without it.
* :func:`background_contraction` (Fig. 3e,f): three fibres through an activation region
  that spans part of the cell's width, with only the fibres contracting or the background
  too; the fibres' transverse pinching and how much the background flows.
* :func:`flow_calibration` (Fig. 3d): the mean flow next to the activation region of a
  uniform network and of its continuum twin, the 2D model with the same elastic constants.
* :func:`network_work_precision`: the observables as the spacing and the step shrink.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from rhofit.model import MaxwellBar
from rhofit.network.model import Activation, NetworkParameters
from rhofit.network.run import build_cell, run_network
from rhofit.protocol import Pulse, StressProtocol
from rhofit.solvers import Request, SolverOptions, simulate

__all__ = [
    "flow_calibration",
    "bar_from_fit",
    "fibre_flow",
    "fibre_kymograph",
    "kymograph_summary",
    "background_contraction",
    "network_work_precision",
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
    bar = MaxwellBar(
        "glass", E_Pa=v.E_Pa, eta_Pa_s=v.eta_Pa_s, gamma_Pa_s_per_um2=v.gamma_Pa_s_per_um2,
        L_um=cell.L_um, l0_um=cell.l0_um,
    )  # fmt: skip
    pulses = tuple(
        Pulse(a, b, v.sigma_act_Pa, v.tau_act_s, v.tau_rel_s, v.get("sigma_rel_Pa", 0.0))
        for a, b in cell.pulses
    )
    return bar, StressProtocol(float(v.get("sigma_out_Pa", 0.0)), pulses)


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
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(paths, vertices, runs): tidy tracer and continuum paths, the network's vertices,
    and one row per run (steps, time step, wall time, remeshing counts).

    The cell is 2 L long (the bar's half length L each side, free ends like the bar's) and
    ``width_um`` wide, with one fibre along y = 0 and the bar's activation region |x| < l0.
    """
    active = StressProtocol(0.0, protocol.pulses)
    t = np.arange(0.0, t_end_s + record_every_s / 2, record_every_s)
    sol = simulate(
        bar, active, Request(t_s=t[1:], x_um=X_um), "exact",
        SolverOptions(tol=1e-6, max_modes=8192, strict=False),
    )  # fmt: skip
    frames = [
        pd.DataFrame(
            {
                "source": "continuum",
                "path": j,
                "X_um": X,
                "t_s": t,
                "x_um": X + np.concatenate([[0.0], sol.displacement_um[:, j]]),
            }
        )  # fmt: skip
        for j, X in enumerate(X_um)
    ]
    verts, runs = [], []
    for kind in links:
        params = NetworkParameters.from_bar(
            bar, background_E=background_E, background_eta=background_eta, links=kind
        )
        net = build_cell(
            params, bar.L_um, width_um / 2, spacing_um, (0.0,), active, Activation(bar.l0_um)
        )
        run = run_network(net, t_end_s, record_every_s, tracers_X_um=X_um)
        tr = run.tracers
        frames.append(
            pd.DataFrame(
                {
                    "source": f"network ({kind})",
                    "path": tr.tracer,
                    "X_um": tr.X_um,
                    "t_s": tr.t_s,
                    "x_um": tr.x_um,
                }
            )  # fmt: skip
        )
        verts.append(run.vertices.assign(links=kind))
        runs.append(
            {
                "links": kind,
                "n_vertices": int(net.mesh.alive.sum()),
                "n_steps": run.n_steps,
                "dt_max_s": run.dt_max_s,
                "wall_s": run.wall_s,
                **run.stats,
            }  # fmt: skip
        )
    return (
        pd.concat(frames, ignore_index=True),
        pd.concat(verts, ignore_index=True),
        pd.DataFrame(runs),
    )


def kymograph_summary(paths: pd.DataFrame) -> pd.DataFrame:
    """Per network source: RMS and largest distance to the continuum paths (µm), and both
    relative to the continuum's largest displacement."""
    cont = paths[paths.source == "continuum"].set_index(["path", "t_s"]).x_um
    disp = (cont - paths[paths.source == "continuum"].set_index(["path", "t_s"]).X_um).abs()
    rows = []
    for src, g in paths[paths.source != "continuum"].groupby("source"):
        d = g.set_index(["path", "t_s"]).x_um - cont
        d = d.dropna()
        rows.append({
            "source": src, "rms_um": float(np.sqrt((d**2).mean())),
            "max_um": float(d.abs().max()), "continuum_max_displacement_um": float(disp.max()),
            "rms_relative": float(np.sqrt((d**2).mean()) / disp.max()),
        })  # fmt: skip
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


def network_work_precision(quick: bool = False) -> pd.DataFrame:
    """Error of the fibre kymograph and of the box flow against the finest run, and wall time.

    A 24 x 8 µm cell with one fibre, the seed's parameters, one activation of 300 s at 1 kPa
    (at 5 kPa the activated stretch of fibre implodes, strain σ/E > 1, and the observables
    jump with every remeshing event). Two sweeps, each against its own finest run: the
    spacing at the automatic step, and the step (a fraction of the automatic one) at 1 µm
    spacing. Errors: the largest distance of the tracers from the finest run's (µm), and
    the largest difference of the box flow (nm/s).
    """
    pulse = Pulse(100.0, 400.0, 1000.0, 70.0, 70.0)
    spacings = (2.0, 1.4, 1.0) if quick else (2.0, 1.4, 1.0, 0.7, 0.5)
    fractions = (1.0, 0.5, 0.25) if quick else (1.0, 0.5, 0.25, 0.125)
    X = np.array([-9.0, -6.0, -4.0, 4.0, 6.0, 9.0])
    rows = []
    for kind in LINKS:
        params = NetworkParameters(links=kind, background_E=0.05, background_eta=0.005)
        for sweep, cases in (
            ("spacing", [(h, None) for h in spacings]),
            ("dt", [(1.0, f) for f in fractions]),
        ):
            runs = []
            for h, frac in cases:
                net = build_cell(
                    params, 12.0, 4.0, h, (0.0,), StressProtocol(0.0, (pulse,)), Activation(2.0)
                )
                dt = None if frac is None else frac * net.stable_dt()
                start = time.perf_counter()
                run = run_network(net, 600.0, 10.0, dt_s=dt, tracers_X_um=X)
                runs.append((h, frac, run, time.perf_counter() - start))
            finest = runs[-1][2]
            ref_x = finest.tracers.x_um.to_numpy()
            ref_flow = box_flow(finest.vertices, 2.0).set_index("t_s").flow_nm_per_s
            for h, frac, run, wall in runs[:-1]:
                flow = box_flow(run.vertices, 2.0).set_index("t_s").flow_nm_per_s
                rows.append({
                    "links": kind, "sweep": sweep, "spacing_um": h,
                    "dt_fraction": 1.0 if frac is None else frac, "n_steps": run.n_steps,
                    "n_vertices": int(run.vertices.groupby("t_s").size().iloc[-1]),
                    "kymograph_error_um": float(
                        np.abs(run.tracers.x_um.to_numpy() - ref_x).max()),
                    "flow_error_nm_per_s": float((flow - ref_flow).abs().max()),  # common t
                    "wall_s": wall,
                })  # fmt: skip
    return pd.DataFrame(rows)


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
    on [-Lx, Lx] x [-Ly, Ly], boundary held, dipoles on the links along x in |x| < l0 (a
    uniaxial active stress σ0 along x). Its continuum twin is :class:`HalfCell2D` with a
    Maxwell activation region, mirrored at x = 0, sides and end fixed, and ν = 1/4 with
    the mapping factor c = 4/3, which give it the lattice's elastic constants. Beside it
    the seed's own continuum side of Fig. 3d, the half cell of Suppl. Note Fig. 5B with
    the same constants: Newtonian activation region and the open cut at x = 0 (zero
    passive traction, seed eq. 1.38; :mod:`rhofit.twod.solver`), sides and end fixed.
    Flow: the mean x velocity (nm/s, negative: towards the activation region) in the box
    l0 < |x| < l0 + w, |y| < Ly/2, mirrored. Summary per network: the difference from the
    twin over time relative to the twin's peak: median, 90th percentile and largest (the
    lattice snaps now and then under the activation: short spikes); ``half_cell_*``: the
    same against the seed's half cell.
    """
    from rhofit.twod import HalfCell2D, Options2D, simulate_2d
    from rhofit.twod.solver import default_box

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
        act = Activation(l0_um, background=True, along_x=True)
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
