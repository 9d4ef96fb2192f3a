"""The ``rhofit`` command line: ``rhofit simulate``, ``rhofit verify`` and the pipeline's verbs."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rhofit.io.errors import InputError
from rhofit.io.tables import OutputError

__all__ = ["main", "parse_numbers"]


def parse_numbers(text: str, name: str) -> np.ndarray:
    """``"3,5,10"`` or ``"0:2400:13"`` (start:stop:count, both ends included) to floats."""
    text = text.strip()
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1:
                raise ValueError
            return np.linspace(start, stop, count)
        values = [float(v) for v in text.split(",") if v.strip()]
        if not values:
            raise ValueError
        return np.array(values)
    except ValueError:
        msg = f"{name}: expected comma-separated numbers or start:stop:count, got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None


def _simulate(args: argparse.Namespace) -> int:
    import pandas as pd

    from rhofit import __version__
    from rhofit.io import read_parameters, write_parquet
    from rhofit.solvers import Request, SolverOptions, simulate

    bar, protocol = read_parameters(args.params, args.scene)
    x = args.x_um if args.x_um is not None else np.empty(0)
    if bar.scene in ("glass", "full") and x.size == 0:
        print(f"rhofit simulate: the {bar.scene} scene needs --x-um", file=sys.stderr)
        return 2
    request = Request(
        t_s=args.t_s,
        x_um=x if bar.scene != "substrate" else np.empty(0),
        velocity=args.velocity and bar.scene != "substrate",
        strain_energy=bar.has_springs,
    )
    options = SolverOptions(n_elements=args.n_elements, dt_s=args.dt_s, tol=args.tol)
    sol = simulate(bar, protocol, request, args.solver, options)
    t = sol.t_s
    if bar.scene == "substrate":
        df = pd.DataFrame({"t_s": t, "strain_energy_pJ": sol.strain_energy_pJ})
    else:
        xx, tt = np.meshgrid(sol.x_um, t)
        df = pd.DataFrame(
            {"x_um": xx.ravel(), "t_s": tt.ravel(), "u_um": sol.displacement_um.ravel()}
        )
        if sol.velocity_um_per_s is not None:
            df["v_um_per_s"] = sol.velocity_um_per_s.ravel()
        if sol.strain_energy_pJ is not None:
            df["strain_energy_pJ"] = np.repeat(sol.strain_energy_pJ, sol.x_um.size)
    meta = {
        "rhofit": __version__,
        "scene": bar.scene,
        "solver": args.solver,
        "solver_info": sol.info,
        "params_file": str(args.params),
    }
    write_parquet(df, args.out, meta)
    print(f"wrote {len(df)} rows to {args.out} ({args.solver}: {sol.info.get('resolution', '')})")
    return 0


def _check_inputs(args: argparse.Namespace) -> int:
    from rhofit.io.cells import describe, read_cell_data
    from rhofit.io.sheet import DEFAULT_CONDITIONS, DEFAULT_CONTROLS, read_cell_sheet

    conditions = (
        tuple(args.conditions.split(",")) if args.conditions
        else DEFAULT_CONDITIONS + DEFAULT_CONTROLS
    )  # fmt: skip
    sheet_errors: list[InputError] = []
    cells = read_cell_sheet(args.sheet, conditions=conditions, root=args.root, errors=sheet_errors)
    for exc in sheet_errors:
        print(f"FAIL {exc}")
    failed = len(sheet_errors)
    warned = 0
    for cell in cells:
        try:
            data = read_cell_data(cell)
        except InputError as exc:
            failed += 1
            print(f"FAIL {cell.cell_id}: {exc}")
            continue
        warned += bool(data.warnings)
        print(f"ok   {describe(data)}")
    total = len(cells) + len(sheet_errors)
    with_warnings = f" ({warned} with warnings: read them)" if warned else ""
    print(f"{total - failed} of {total} cells passed{with_warnings}")
    return 1 if failed else 0


def _synth(args: argparse.Namespace) -> int:
    from rhofit.studies.synth import CohortSpec, make_cohort

    spec = CohortSpec(seed=args.seed, n_paths=args.paths, n_points=args.points)
    truth = make_cohort(args.out, args.sheet, spec, root=args.root)
    print(f"wrote {truth.cell_id.nunique()} cells to {args.out}, sheet {args.sheet}")
    return 0


def _fit(args: argparse.Namespace) -> int:
    import time

    import yaml

    from rhofit.fit.cell import fit_cell
    from rhofit.fit.optimize import fit_options
    from rhofit.io.cells import read_cell_data
    from rhofit.io.fit_tables import write_fit
    from rhofit.io.parameter_table import read_parameter_table
    from rhofit.io.sheet import read_cell_sheet, sheet_conditions

    cfg = {}
    if args.config and Path(args.config).is_file():
        cfg = yaml.safe_load(Path(args.config).read_text()) or {}
    fcfg = dict(cfg.get("fit", {}))
    if args.starts is not None:
        fcfg["n_starts"] = args.starts
    if args.no_profiles:
        fcfg["profiles"] = False
    options = fit_options(fcfg)
    params = args.params or fcfg.get("parameters", "config/parameters.tsv")
    table = read_parameter_table(params)
    conditions = sheet_conditions(cfg)
    sheet = args.sheet or cfg.get("cells")  # default: the sheet the pipeline fits
    if not sheet:
        print(f"rhofit fit: no --sheet, and no cells in {args.config}", file=sys.stderr)
        return 1
    cells = {c.cell_id: c for c in read_cell_sheet(sheet, conditions, root=args.root)}
    if args.cell not in cells:
        print(f"rhofit fit: no cell {args.cell!r} in {sheet}", file=sys.stderr)
        return 1
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        if not args.quiet:
            print(
                f"[{time.perf_counter() - t0:6.1f} s] {args.cell}: {msg}",
                file=sys.stderr,
                flush=True,
            )

    fit = fit_cell(read_cell_data(cells[args.cell]).record, table, options, progress)
    write_fit(fit, args.out, {"parameters_file": str(params), "sheet": str(sheet)})
    m = fit.meta
    print(
        f"{args.cell}: {m['status']}, f = {m['f']:.3f}, noise {m['noise_sd']:.3g}, "
        f"{m['nfev']} evaluations, {m['time_total_s']:.1f} s -> {args.out}"
    )
    return 0


def _verify(args: argparse.Namespace) -> int:
    from rhofit.verification.report import build_report

    build_report(args.out, quick=args.quick, repeats=args.repeats)
    print(f"verification report in {args.out}")
    return 0


def _parser() -> argparse.ArgumentParser:
    from rhofit.solvers import SOLVERS

    p = argparse.ArgumentParser(prog="rhofit", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="solve the 1D active Maxwell bar and write a parquet table")
    s.add_argument("scene", choices=("glass", "substrate", "full"))
    s.add_argument("--params", required=True, help="P.yaml with unit-suffixed parameter keys")
    s.add_argument(
        "--x-um",
        type=lambda v: parse_numbers(v, "--x-um"),
        help="material points, e.g. 3,5,10 or -20:20:9 (glass, full)",
    )
    s.add_argument(
        "--t-s",
        type=lambda v: parse_numbers(v, "--t-s"),
        required=True,
        help="output times, e.g. 100,300 or 0:2400:13",
    )
    s.add_argument("--solver", choices=SOLVERS, default="exact")
    s.add_argument("--out", required=True, help="output parquet")
    s.add_argument("--n-elements", type=int, default=None, help="FE: uniform mesh of N elements")
    s.add_argument("--dt-s", type=float, default=None, help="FE: time step in s")
    s.add_argument("--tol", type=float, default=1e-8, help="exact: relative tolerance")
    s.add_argument("--velocity", action="store_true", help="also write v_um_per_s")
    s.set_defaults(func=_simulate)

    c = sub.add_parser("check-inputs", help="validate the cell sheet and every cell's data")
    c.add_argument("sheet", help="cell sheet, e.g. data/synthetic/cells.tsv")
    c.add_argument("--root", default=".", help="directory the data paths are relative to")
    c.add_argument(
        "--conditions",
        default=None,
        help="allowed conditions, comma separated (default: 3T3,zyxin_null,rescue,kv_control)",
    )
    c.set_defaults(func=_check_inputs)

    y = sub.add_parser("synth", help="write the synthetic cohort and its cell sheet")
    y.add_argument("--out", default="data/synthetic")
    y.add_argument("--sheet", default="data/synthetic/cells.tsv")
    y.add_argument("--root", default=".", help="directory the sheet's paths are relative to")
    y.add_argument("--seed", type=int, default=20170619)
    y.add_argument("--paths", type=int, default=10, help="marked paths per kymograph")
    y.add_argument("--points", type=int, default=13, help="marked points per path")
    y.set_defaults(func=_synth)

    f = sub.add_parser("fit", help="fit one cell of the sheet (multistart, profiles)")
    f.add_argument("--sheet", default=None, help="cell sheet (default: the config's cells)")
    f.add_argument("--cell", required=True, help="cell_id")
    f.add_argument(
        "--out", required=True, help="output parquet (siblings .curves, .starts, .profiles)"
    )
    f.add_argument("--config", default="config/config.yaml", help="fit options (key fit)")
    f.add_argument("--params", default=None, help="parameter table (default from config)")
    f.add_argument("--root", default=".", help="directory the sheet's data paths are relative to")
    f.add_argument("--starts", type=int, default=None, help="number of starts")
    f.add_argument("--no-profiles", action="store_true", help="skip profiles (quick look)")
    f.add_argument("--quiet", action="store_true", help="no progress display")
    f.set_defaults(func=_fit)

    v = sub.add_parser(
        "verify", help="build the verification report (error vs run time, stiff cases)"
    )
    v.add_argument("--out", default="results/verification")
    v.add_argument("--quick", action="store_true", help="a coarse sweep (for tests)")
    v.add_argument("--repeats", type=int, default=5, help="timing repeats; the minimum is kept")
    v.set_defaults(func=_verify)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (InputError, OutputError) as exc:
        print(f"rhofit {args.command}: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f"rhofit {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
