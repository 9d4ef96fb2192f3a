"""The ``rhofit`` command line: ``rhofit simulate``, ``rhofit verify`` and the pipeline's verbs."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from rhofit.io.errors import InputError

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


def _verify(args: argparse.Namespace) -> int:
    from rhofit.verification_report import build_report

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
    except InputError as exc:
        print(f"rhofit {args.command}: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f"rhofit {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
