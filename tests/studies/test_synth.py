"""The shipped synthetic cohort: regenerable, small, valid, and with the seed's flow pattern."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tifffile

from rhofit.cli import main
from rhofit.io.cells import read_cell_data
from rhofit.io.sheet import read_cell_sheet
from rhofit.studies.synth import make_cohort

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "synthetic"
SHEET = DATA / "cells.tsv"


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    root = tmp_path_factory.mktemp("root")
    out = root / "data" / "synthetic"
    truth = make_cohort(out, out / "cells.tsv", root=root)
    return root, out, truth


def test_regenerates_bit_for_bit(regenerated):
    root, out, _ = regenerated
    assert (out / "cells.tsv").read_bytes() == SHEET.read_bytes()
    shipped = sorted(p.relative_to(DATA) for p in DATA.rglob("*") if p.is_file())
    fresh = sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file())
    assert shipped == fresh
    for rel in shipped:
        a, b = DATA / rel, out / rel
        if rel.suffix in (".csv", ".zip"):
            assert a.read_bytes() == b.read_bytes(), rel
        elif rel.suffix == ".tif":  # pixel data and calibration (the writer's version tag aside)
            np.testing.assert_array_equal(tifffile.imread(a), tifffile.imread(b))
            with tifffile.TiffFile(a) as ta, tifffile.TiffFile(b) as tb:
                assert ta.imagej_metadata == tb.imagej_metadata
        elif rel.suffix == ".parquet":
            pd.testing.assert_frame_equal(pd.read_parquet(a), pd.read_parquet(b))


def test_dataset_is_small():
    size = sum(p.stat().st_size for p in DATA.rglob("*") if p.is_file())
    assert size < 10 * 2**20


def test_truth_table(regenerated):
    truth = pd.read_parquet(DATA / "truth.parquet")
    assert set(truth.columns) == {
        "cell_id", "condition", "scene", "model", "parameter", "value", "unit"
    }  # fmt: skip
    # the rheology comparison's positive controls: three cells drawn from a Kelvin-Voigt solid
    model = truth.drop_duplicates("cell_id").set_index("cell_id").model
    assert sorted(model[model != "maxwell"].index) == [f"kv_control_k0{i}" for i in (1, 2, 3)]
    assert set(model[model != "maxwell"]) == {"kelvin_voigt"}
    assert set(truth[truth.model != "maxwell"].condition) == {"kv_control"}
    wide = truth[truth.scene == "kymograph"].pivot(
        index="cell_id", columns="parameter", values="value"
    )
    cond = truth.drop_duplicates("cell_id").set_index("cell_id").condition
    med = wide.groupby(cond).median()
    # zyxin-null: stiffer and more fluid (higher E, lower eta and gamma, shorter Maxwell time)
    for wt in ("3T3", "rescue"):
        assert med.loc["zyxin_null", "E_Pa"] > 2 * med.loc[wt, "E_Pa"]
        assert med.loc["zyxin_null", "eta_Pa_s"] < 0.5 * med.loc[wt, "eta_Pa_s"]
        assert med.loc["zyxin_null", "gamma_Pa_s_per_um2"] < med.loc[wt, "gamma_Pa_s_per_um2"]
        assert med.loc["zyxin_null", "tau_s"] < 0.2 * med.loc[wt, "tau_s"]
    np.testing.assert_allclose(wide.tau_s, wide.eta_Pa_s / wide.E_Pa)
    energy = truth[truth.scene == "strain_energy"]
    assert energy.cell_id.nunique() >= 6
    tau = energy[energy.parameter == "tau_s"].value
    assert 4000 < tau.median() < 7000


def _outward_after_activation(data, inner: int = 4) -> float:
    """Mean outward displacement from the end of the light to the end of the record, over
    the ``inner`` marked paths closest to the activation region."""
    t_off = data.cell.pulses[-1][1]
    moves = []
    for _, g in data.table.groupby("path_id"):
        at_off = np.interp(t_off, g.t_s, g.x_um)
        moves.append((abs(at_off), np.sign(at_off) * (g.x_um.iloc[-1] - at_off)))
    return float(np.mean([m for _, m in sorted(moves)[:inner]]))


def _true_recoil(row) -> float:
    """Largest outward displacement after the light goes off, 1.5 um outside the region."""
    from rhofit import MaxwellBar, Pulse, StressProtocol
    from rhofit.solvers import Request, simulate

    bar = MaxwellBar(
        "glass",
        E_Pa=row.E_Pa,
        eta_Pa_s=row.eta_Pa_s,
        gamma_Pa_s_per_um2=row.gamma_Pa_s_per_um2,
        L_um=row.L_um,
        l0_um=row.l0_um,
    )
    prot = StressProtocol(
        row.sigma_out_Pa,
        (Pulse(600.0, 1500.0, row.sigma_act_Pa, row.tau_act_s, row.tau_rel_s, row.sigma_rel_Pa),),
    )
    t = np.linspace(1500.0, 2700.0, 121)
    u = simulate(bar, prot, Request(t_s=t, x_um=[row.l0_um + 1.5]), "exact").displacement_um
    return float(u.max() - u[0, 0])


def test_true_flow_reverses_in_every_wild_type_cell_and_in_no_zyxin_null_cell():
    truth = pd.read_parquet(DATA / "truth.parquet")
    truth = truth[truth.model == "maxwell"]  # the Kelvin-Voigt controls: below
    wide = truth[truth.scene == "kymograph"].pivot(
        index="cell_id", columns="parameter", values="value"
    )
    for cid, row in wide.iterrows():
        recoil = _true_recoil(row)
        if cid.startswith("zyxin_null"):
            assert recoil < 0.02, (cid, recoil)
        else:
            assert recoil > 0.15, (cid, recoil)


def test_marked_flow_reverses_in_3T3_and_rescue_but_not_in_zyxin_null():
    cells = [c for c in read_cell_sheet(SHEET, root=ROOT) if c.scene == "kymograph"]
    back = {}
    for cell in cells:
        back.setdefault(cell.condition, []).append(_outward_after_activation(read_cell_data(cell)))
    controls = back.pop("kv_control")
    assert min(len(v) for v in back.values()) >= 8
    assert len(controls) == 3 and min(controls) > 0.15  # a solid flows back, every cell
    assert np.median(back["3T3"]) > 0.15 and np.median(back["rescue"]) > 0.15
    assert np.median(back["zyxin_null"]) < -0.15
    assert sum(v > 0 for v in back["3T3"] + back["rescue"]) >= 14
    assert sum(v < 0 for v in back["zyxin_null"]) >= 7


def test_paths_look_hand_marked():
    cells = [c for c in read_cell_sheet(SHEET, root=ROOT) if c.scene == "kymograph"]
    for cell in cells:
        df = read_cell_data(cell).table
        assert df.path_id.nunique() == 10
        counts = df.groupby("path_id").size()
        assert counts.between(11, 13).all()  # 13 frames, a jittered pair may coincide
        assert (np.sign(df.groupby("path_id").x_um.first()) > 0).sum() == 5  # both sides
        assert np.allclose(df.t_s % 10.0, 0.0)  # at frame times


def test_check_inputs_passes_on_the_shipped_cohort(capsys):
    assert main(["check-inputs", str(SHEET), "--root", str(ROOT)]) == 0
    out = capsys.readouterr().out
    assert out.count("\nok ") + out.startswith("ok ") == 33
    assert "33 of 33 cells passed" in out


def test_check_inputs_fails_naming_file_and_line(tmp_path, capsys):
    text = SHEET.read_text().splitlines()
    bad = [
        ln.replace("3T3_k02\t3T3", "3T3_k02\t3T4") if ln.startswith("3T3_k02") else ln
        for ln in text
    ]
    # and a data file with a broken value
    src = DATA / "3T3_s01" / "strain_energy.csv"
    broken = tmp_path / "broken.csv"
    lines = src.read_text().splitlines()
    lines[5] = "60,oops"
    broken.write_text("\n".join(lines) + "\n")
    bad = [ln.replace("data/synthetic/3T3_s01/strain_energy.csv", str(broken)) for ln in bad]
    sheet = tmp_path / "cells.tsv"
    sheet.write_text("\n".join(bad) + "\n")
    assert main(["check-inputs", str(sheet), "--root", str(ROOT)]) == 1
    out = capsys.readouterr().out
    assert f"{sheet}:5: column condition: unknown condition '3T4'" in out
    assert f"{broken}:6: column strain_energy_pJ: 'oops' is not a number" in out
    assert "31 of 33 cells passed" in out


def test_marks_where_the_paths_bend_crowd_after_light_on_and_off(tmp_path):
    from rhofit.studies.synth import CohortSpec, _mark_frames

    frames = np.arange(0.0, 2700.0 + 5.0, 10.0)
    spec = CohortSpec(marking="bends")
    t = frames[np.round(_mark_frames(spec, frames)).astype(int)]
    uniform = frames[np.round(_mark_frames(CohortSpec(), frames)).astype(int)]
    assert t.size == uniform.size == 13
    near = (t >= 600) & (t < 900) | (t >= 1500) & (t < 1900)  # 300 s after on, 400 s after off
    assert (
        near.sum()
        >= 6
        > (((uniform >= 600) & (uniform < 900)) | (uniform >= 1500) & (uniform < 1900)).sum()
    )
    assert t.min() < 600 and t.max() > 1900  # the record is still covered
    with pytest.raises(ValueError, match="marking must be 'uniform' or 'bends', got 'random'"):
        make_cohort(tmp_path / "d", tmp_path / "c.tsv", CohortSpec(marking="random"))


def test_a_lag_delays_the_synthetic_traces(tmp_path):
    """CohortSpec.energy_lag_s: the traces' stress follows the light that late (build_model
    delays every pulse), and the truth says so; the kymographs do not change."""
    from rhofit.studies.synth import CohortSpec

    small = dict(kymograph_cells={"3T3": 1}, strain_energy_cells=1, control_cells={})
    plain = make_cohort(tmp_path / "a", tmp_path / "a.tsv", CohortSpec(**small), root=tmp_path)
    late = make_cohort(
        tmp_path / "b", tmp_path / "b.tsv", CohortSpec(energy_lag_s=60.0, **small), root=tmp_path
    )
    assert "lag_s" not in set(plain.parameter) and "lag_s" in set(late.parameter)
    assert late.set_index("parameter").loc["lag_s"].value == 60.0
    cid = plain[plain.scene == "strain_energy"].cell_id.iloc[0]
    w0 = pd.read_csv(tmp_path / "a" / cid / "strain_energy.csv")
    w1 = pd.read_csv(tmp_path / "b" / cid / "strain_energy.csv")
    first_on = 300.0  # the first pulse of the shipped design; the trace rises a minute later
    rise = w1.t_s.between(first_on, first_on + 60.0)
    assert (w1.strain_energy_pJ[rise] < w0.strain_energy_pJ[rise]).mean() > 0.8
