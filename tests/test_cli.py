"""rhofit simulate end to end: P.yaml in, tidy parquet out, clear errors on bad input."""

import doctest

import numpy as np
import pandas as pd
import pytest

import rhofit.solvers
from rhofit.cli import main
from rhofit.io.tables import read_metadata

GLASS = """\
E_Pa: 2300
eta_Pa_s: 6.8e6
gamma_Pa_s_per_um2: 3.0e4
L_um: 30
l0_um: 2.5
sigma_out_Pa: 300
pulses:
  - {t_on_s: 300, t_off_s: 1200, sigma_act_Pa: 3000, tau_act_s: 60, tau_rel_s: 120,
     sigma_rel_Pa: 150}
"""

SUBSTRATE = """\
E_Pa: 2300
eta_Pa_s: 1.25e7
lp_um: 13.6
width_um: 20
L_um: 25
l0_um: 5
sigma_out_Pa: 2000
pulses:
  - {t_on_s: 300, t_off_s: 600, sigma_act_Pa: 4000, tau_act_s: 60, tau_rel_s: 150}
  - {t_on_s: 1500, t_off_s: 1800, sigma_act_Pa: 3500, tau_act_s: 50, tau_rel_s: 200}
"""


def _write(tmp_path, text, name="P.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_docstring_examples():
    assert doctest.testmod(rhofit.solvers, raise_on_error=False).failed == 0


def test_simulate_glass(tmp_path):
    p = _write(tmp_path, GLASS)
    out = tmp_path / "u.parquet"
    rc = main(
        [
            "simulate",
            "glass",
            "--params",
            str(p),
            "--x-um",
            "3,5,10",
            "--t-s",
            "100,300",
            "--out",
            str(out),
            "--velocity",
        ]
    )
    assert rc == 0
    df = pd.read_parquet(out)
    assert list(df.columns) == ["x_um", "t_s", "u_um", "v_um_per_s"]
    assert len(df) == 6
    assert np.all(df.u_um <= 0)  # inflow towards the centre before and at the onset
    meta = read_metadata(out)
    assert meta["solver"] == "exact" and meta["scene"] == "glass"


@pytest.mark.parametrize("history", ["inf", ".inf"])
def test_simulate_glass_after_infinite_history_flows_steadily(tmp_path, history):
    """history_s: inf gives the steady pre-light flow, v = Sigma_x/gamma with
    Sigma = sigma_out (1 - cosh(x/ell)/cosh(L/ell)), the same at every time before the light."""
    p = _write(tmp_path, GLASS + f"history_s: {history}\n")
    out = tmp_path / "u.parquet"
    args = ["simulate", "glass", "--params", str(p), "--x-um", "5,10,20"]
    rc = main(args + ["--t-s", "0,100,299", "--out", str(out), "--velocity"])
    assert rc == 0
    df = pd.read_parquet(out).pivot(index="t_s", columns="x_um", values="v_um_per_s")
    ell = np.sqrt(5.5 * 6.8e6 / 3e4)
    x = df.columns.to_numpy()
    v = -300 * np.sinh(x / ell) / (ell * np.cosh(30 / ell)) / 3e4
    assert np.allclose(df.to_numpy(), v[None, :], rtol=1e-6)


def test_simulate_with_no_history_is_unchanged(tmp_path):
    a, b = _write(tmp_path, GLASS, "a.yaml"), _write(tmp_path, GLASS + "history_s: 0\n", "b.yaml")
    outs = []
    for i, p in enumerate((a, b)):
        out = tmp_path / f"u{i}.parquet"
        assert main(["simulate", "glass", "--params", str(p), "--x-um", "3,10", "--t-s",
                     "0,100,600,1800", "--out", str(out)]) == 0  # fmt: skip
        outs.append(pd.read_parquet(out))
    pd.testing.assert_frame_equal(outs[0], outs[1])


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (GLASS + "history_s: -5\n", "P.yaml:10: history_s must be >= 0"),
        (GLASS + "history_s: forever\n", "P.yaml:10: history_s must be a number"),
        (SUBSTRATE + "history_s: inf\n", "P.yaml:11: history_s = inf asks for the steady"),
    ],
)
def test_bad_history_names_file_and_line(tmp_path, capsys, text, expected):
    p = _write(tmp_path, text)
    scene = "substrate" if "lp_um" in text else "glass"
    rc = main(["simulate", scene, "--params", str(p), "--t-s", "100", "--out",
               str(tmp_path / "o.parquet"), "--x-um", "3"])  # fmt: skip
    assert rc != 0
    assert expected in capsys.readouterr().err
    assert not (tmp_path / "o.parquet").exists()


@pytest.mark.parametrize("solver", ["exact", "fe-bdf2", "fe-bdf1", "seed"])
def test_simulate_substrate_all_solvers_agree(tmp_path, solver):
    p = _write(tmp_path, SUBSTRATE)
    out = tmp_path / f"{solver}.parquet"
    assert (
        main(
            [
                "simulate",
                "substrate",
                "--params",
                str(p),
                "--t-s",
                "10:2400:25",
                "--solver",
                solver,
                "--out",
                str(out),
            ]
        )
        == 0
    )
    df = pd.read_parquet(out)
    assert list(df.columns) == ["t_s", "strain_energy_pJ"]
    ref = pd.read_parquet(out) if solver == "exact" else None
    if solver != "exact":
        main(
            [
                "simulate",
                "substrate",
                "--params",
                str(p),
                "--t-s",
                "10:2400:25",
                "--out",
                str(tmp_path / "ref.parquet"),
            ]
        )
        ref = pd.read_parquet(tmp_path / "ref.parquet")
    rel = np.max(np.abs(df.strain_energy_pJ - ref.strain_energy_pJ)) / ref.strain_energy_pJ.max()
    assert rel < 5e-3


def test_simulate_full_has_both(tmp_path):
    text = SUBSTRATE.replace("lp_um: 13.6", "lp_um: 13.6\ngamma_Pa_s_per_um2: 3.0e4")
    p = _write(tmp_path, text)
    out = tmp_path / "f.parquet"
    assert (
        main(
            [
                "simulate",
                "full",
                "--params",
                str(p),
                "--x-um=-4,8",
                "--t-s",
                "0:600:4",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    df = pd.read_parquet(out)
    assert list(df.columns) == ["x_um", "t_s", "u_um", "strain_energy_pJ"]
    w = df.pivot(index="t_s", columns="x_um", values="strain_energy_pJ")
    np.testing.assert_array_equal(w[-4.0], w[8.0])


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (("eta_Pa_s: 6.8e6", "eta: 6.8e6"), "P.yaml:2: unknown key 'eta'"),
        (
            ("gamma_Pa_s_per_um2: 3.0e4", "gamma_Pa_s_per_um2: 3.0e4\nlp_um: 4"),
            "P.yaml:4: lp_um is not a parameter of the glass scene",
        ),
        (("E_Pa: 2300", "E_Pa: -2300"), "P.yaml:1: E_Pa must be finite and > 0"),
        (("l0_um: 2.5", "l0_um: 31"), "P.yaml:5: l0_um must be < L_um"),
        (("t_off_s: 1200", "t_off_s: 200"), "P.yaml:8: pulses[0]: t_off_s must be > t_on_s"),
        (("tau_act_s: 60", "tau_act_s: .nan"), "P.yaml:8: pulses[0]: tau_act_s must be finite"),
        (("sigma_rel_Pa: 150}", "sigma_rel: 150}"), "P.yaml:8: pulses[0]: unknown"),
        (("E_Pa: 2300", "E_Pa: [2300"), "P.yaml:"),
    ],
)
def test_bad_parameter_files_name_file_line_and_key(tmp_path, capsys, edit, expected):
    p = _write(tmp_path, GLASS.replace(*edit))
    rc = main(
        [
            "simulate",
            "glass",
            "--params",
            str(p),
            "--x-um",
            "3",
            "--t-s",
            "100",
            "--out",
            str(tmp_path / "o.parquet"),
        ]
    )
    assert rc == 1
    err = capsys.readouterr().err
    assert expected in err
    assert not (tmp_path / "o.parquet").exists()


def test_missing_file_and_bad_lists(tmp_path, capsys):
    rc = main(
        [
            "simulate",
            "glass",
            "--params",
            str(tmp_path / "nope.yaml"),
            "--x-um",
            "3",
            "--t-s",
            "1",
            "--out",
            str(tmp_path / "o.parquet"),
        ]
    )
    assert rc == 1 and "nope.yaml: file not found" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["simulate", "glass", "--params", "x", "--x-um", "3,a", "--t-s", "1", "--out", "o"])
    assert "--x-um: expected comma-separated numbers" in capsys.readouterr().err


def test_fit_of_a_bad_cell_names_file_and_line_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "paths.csv").write_text("path_id,t_s,x_um\na,0,3\na,10,x\na,20,3.1\n")
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(
        "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\n"
        f"k1\t3T3\tkymograph\t{tmp_path / 'paths.csv'}\t25\t2.5\t600:1500\n"
    )
    out = tmp_path / "res" / "k1.parquet"
    assert main(["fit", "--sheet", str(sheet), "--cell", "k1", "--out", str(out)]) != 0
    err = capsys.readouterr().err
    assert f"{tmp_path / 'paths.csv'}:3: column x_um: 'x' is not a number" in err
    assert not out.parent.exists() or not any(out.parent.iterdir())  # no partial output


def test_check_inputs_summary_reads_as_a_person_needs_it(tmp_path, capsys):
    rows = ["path_id,t_s,x_um"]
    rows += [f"a,{t},{5 + 0.001 * t:.3f}" for t in range(700, 2701, 200)]  # after the light
    rows += [f"b,{t},-4" for t in (2000, 2100, 2200)]  # short
    (tmp_path / "p.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "w.csv").write_text("t_s;strain_energy_pJ\n10;0,1\n20;0,2\n700;0,3\n")
    sheet = tmp_path / "cells.tsv"
    sheet.write_text(
        "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\twidth_um\n"
        "k1\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500\n"
        "s1\t3T3\tstrain_energy\tw.csv\t25\t8\t100:300\t30\n"
    )
    assert main(["check-inputs", str(sheet), "--root", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "paths     2, 3-11 (median 7) points per path, 14 points" in out
    assert "time      700 to 2700 s" in out and "position  -4 to 7.7 um (L = 25 um" in out
    assert (
        "pulses    600-1500 s (on at 100 s before the first sample, off at 40 %) of the "
        "record 700-2700 s" in out
    )
    assert "WARNING   no mark before the light goes on at 600 s (the first at 700 s)" in out
    assert "WARNING   1 path(s) shorter than a third of the record (700-2700 s): b" in out
    assert "note      w.csv: read as semicolon-separated, decimal comma" in out
    assert "energy    0.1 to 0.3 pJ" in out
    assert "2 of 2 cells passed (1 with warnings: read them)" in out


def test_synth_writes_its_sheet_beside_the_cohort_and_fit_reads_the_configs_sheet(tmp_path, capsys):
    """Nothing generated goes into config/: rhofit synth's sheet lies in its data folder, the
    shipped config points at it, and rhofit fit reads the config's sheet by default."""
    from pathlib import Path

    import yaml

    from rhofit.cli import _parser

    root = Path(__file__).resolve().parents[1]
    synth = _parser().parse_args(["synth"])
    assert Path(synth.sheet).parent == Path(synth.out) == Path("data/synthetic")
    cfg = yaml.safe_load((root / "config/config.yaml").read_text())
    assert cfg["cells"] == synth.sheet and (root / cfg["cells"]).is_file()
    mine = tmp_path / "config.yaml"
    mine.write_text(
        yaml.safe_dump(
            {
                "cells": str(root / cfg["cells"]),
                "controls": cfg["controls"],  # the shipped sheet holds the Kelvin-Voigt controls
                "fit": {"parameters": str(root / "config/parameters.tsv")},
            }
        )
    )
    out = tmp_path / "fit.parquet"
    rc = main(
        ["fit", "--config", str(mine), "--cell", "nope", "--out", str(out), "--root", str(root)]
    )
    assert rc == 1 and f"no cell 'nope' in {root / cfg['cells']}" in capsys.readouterr().err
    # without them in the config, their rows are refused, named
    mine.write_text(yaml.safe_dump({"cells": str(root / cfg["cells"])}))
    rc = main(
        ["fit", "--config", str(mine), "--cell", "kv_control_k01", "--out", str(out), "--root",
         str(root)]
    )  # fmt: skip
    assert rc == 1 and "unknown condition 'kv_control'" in capsys.readouterr().err
