"""The cell sheet: the shipped one parses; every bad row names the file and the line."""

import shutil
from pathlib import Path

import pytest
import yaml

from rhofit.io.errors import InputError
from rhofit.io.sheet import (
    COLUMNS,
    REQUIRED,
    SCENES,
    Cell,
    parse_pulses,
    read_cell_sheet,
    sheet_conditions,
)

ROOT = Path(__file__).resolve().parents[2]
SHEET = ROOT / "data" / "synthetic" / "cells.tsv"
HEADER = "\t".join(
    [
        "cell_id",
        "condition",
        "scene",
        "data",
        "L_um",
        "l0_um",
        "pulses",
        "width_um",
        "pixel_size_um",
        "frame_interval_s",
        "coord_units",
        "center_x",
        "time_axis",
    ]
)
GOOD_K = "k1\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500\t\t\t\t\t\t"
GOOD_S = "s1\t3T3\tstrain_energy\tw.csv\t25\t6\t300:600;1500:1800\t30\t\t\t\t\t"
GOOD_R = "r1\trescue\tkymograph\tRoiSet.zip\t25\t2.5\t600:1500\t\t0.2\t10\tpixel\t130\ty"


def _sheet(tmp_path, *rows, header=HEADER):
    p = tmp_path / "cells.tsv"
    p.write_text("\n".join([header, *rows]) + "\n")
    return p


def test_shipped_sheet_parses():
    cells = read_cell_sheet(SHEET, root=ROOT)
    assert len(cells) >= 30
    conds = {c.condition for c in cells if c.scene == "kymograph"}
    assert conds == {"3T3", "zyxin_null", "rescue", "kv_control"}  # and the controls
    assert sum(c.scene == "strain_energy" for c in cells) >= 6
    assert all(c.data.is_file() for c in cells)


def test_the_controls_are_conditions_only_where_the_config_allows_them():
    """sheet_conditions: the config's conditions, then its controls (default: none, as the
    config schema says); a sheet with a control the config does not list fails naming it."""
    schema = yaml.safe_load((ROOT / "workflow/schemas/config.schema.yaml").read_text())
    assert schema["properties"]["controls"]["default"] == []
    assert sheet_conditions({"conditions": ["a", "b"]}) == ("a", "b")
    assert sheet_conditions({"conditions": ["a"], "controls": ["k"]}) == ("a", "k")
    assert sheet_conditions({"conditions": ["a", "k"], "controls": ["k"]}) == ("a", "k")
    assert sheet_conditions({}) == ("3T3", "zyxin_null", "rescue")
    with pytest.raises(InputError, match="unknown condition 'kv_control'"):
        read_cell_sheet(SHEET, ("3T3", "zyxin_null", "rescue"), root=ROOT)


def test_schema_and_reader_agree():
    schema = yaml.safe_load((ROOT / "workflow/schemas/cells.schema.yaml").read_text())
    assert set(schema["properties"]) == set(COLUMNS)
    assert tuple(schema["required"]) == REQUIRED
    assert tuple(schema["properties"]["scene"]["enum"]) == SCENES


def test_rows_validate_against_the_schema():
    import jsonschema

    schema = yaml.safe_load((ROOT / "workflow/schemas/cells.schema.yaml").read_text())
    for cell in read_cell_sheet(SHEET, root=ROOT):
        jsonschema.validate(cell.as_row(ROOT), schema)


def test_good_rows(tmp_path):
    cells = read_cell_sheet(_sheet(tmp_path, GOOD_K, GOOD_S, GOOD_R))
    k, s, r = cells
    assert k.pulses == ((600.0, 1500.0),) and k.model_scene == "glass"
    assert s.width_um == 30 and s.pulses == ((300.0, 600.0), (1500.0, 1800.0))
    assert r.is_imagej and r.pixel_size_um == 0.2 and r.center_x == 130
    assert k.data == tmp_path.parent / "p.csv"  # relative to the sheet's parent's parent


@pytest.mark.parametrize(
    ("row", "message"),
    [
        (
            GOOD_K.replace("3T3", "3t3"),
            "cells.tsv:3: column condition: unknown condition '3t3' (did you mean '3T3'?)",
        ),
        (GOOD_K.replace("kymograph", "kymo"), "cells.tsv:3: column scene: unknown scene 'kymo'"),
        (GOOD_K.replace("\t25\t", "\tabc\t"), "cells.tsv:3: column L_um: 'abc' is not a number"),
        (GOOD_K.replace("\t25\t", "\tnan\t"), "cells.tsv:3: column L_um: must be a finite number"),
        (GOOD_K.replace("\t2.5\t", "\t30\t"), "cells.tsv:3: column l0_um: must be < L_um = 25"),
        (GOOD_K.replace("600:1500", "600:500"), "cells.tsv:3: column pulses: pulse '600:500' ends"),
        (
            GOOD_K.replace("600:1500", "600:1500;1000:2000"),
            "cells.tsv:3: column pulses: pulses 600:1500 and 1000:2000 overlap",
        ),
        (
            GOOD_K.replace("600:1500", "600-1500"),
            "cells.tsv:3: column pulses: pulse '600-1500' is not",
        ),
        (GOOD_K.replace("600:1500", "-5:100"), "cells.tsv:3: column pulses: pulse '-5:100' starts"),
        (
            GOOD_S.replace("\t30\t", "\t\t"),
            "cells.tsv:3: column width_um: required for strain_energy",
        ),
        (GOOD_R.replace("pixel", ""), "cells.tsv:3: column coord_units: must be one of pixel"),
        (GOOD_R.replace("\t130", "\t"), "cells.tsv:3: column center_x: required for ImageJ input"),
        (GOOD_R.replace("\ty", "\t"), "cells.tsv:3: column time_axis: required for ImageJ input"),
        (GOOD_R.replace("\ty", "\tt"), "cells.tsv:3: column time_axis: must be x or y"),
        (
            GOOD_R.replace("pixel", "calibrated"),
            "cells.tsv:3: column coord_units: ImageJ ROI files (RoiSet.zip) store pixel",
        ),
        (GOOD_K.replace("\t25\t", "\t25,5\t"), "L_um: '25,5' is not a number (a decimal comma?"),
        (GOOD_K + "\t\tx", "cells.tsv:3: field 15 holds 'x', but the header names only 13"),
        (
            GOOD_K.replace("\t", "  "),
            "cells.tsv:3: expected 13 tab-separated fields, found 1 (blank",
        ),
        (GOOD_R.replace("\t0.2\t", "\t\t"), "cells.tsv:3: column pixel_size_um: required"),
        (GOOD_K.replace("k1", "k 1"), "cells.tsv:3: column cell_id: 'k 1' is not a valid id"),
        (GOOD_K.replace("p.csv", ""), "cells.tsv:3: column data: empty"),
        ("k1\t3T3", "cells.tsv:3: expected 13 tab-separated fields, found 2: the required columns"),
    ],
)
def test_bad_rows(tmp_path, row, message):
    p = _sheet(tmp_path, GOOD_S.replace("s1", "base"), row)
    with pytest.raises(InputError) as err:
        read_cell_sheet(p)
    assert str(err.value).startswith(str(p) + ":")
    assert message in str(err.value)


def test_duplicate_id_names_both_lines(tmp_path):
    p = _sheet(tmp_path, GOOD_K, GOOD_S, GOOD_K)
    with pytest.raises(
        InputError, match=r"cells.tsv:4: duplicate cell_id 'k1' \(first on line 2\)"
    ):
        read_cell_sheet(p)


def test_missing_and_misspelt_columns(tmp_path):
    p = _sheet(tmp_path, GOOD_K, header=HEADER.replace("pulses", "pulse"))
    with pytest.raises(InputError, match=r":1: missing column 'pulses' \(did you mean 'pulse'"):
        read_cell_sheet(p)
    p = _sheet(tmp_path, GOOD_K + "\tx", header=HEADER + "\tcomment")
    with pytest.raises(InputError, match="unknown column 'comment'"):
        read_cell_sheet(p)
    with pytest.raises(InputError, match="file not found"):
        read_cell_sheet(tmp_path / "none.tsv")


def test_errors_are_collected_and_good_rows_kept(tmp_path):
    p = _sheet(tmp_path, GOOD_K, GOOD_S.replace("3T3", "xx"), GOOD_R)
    errors = []
    cells = read_cell_sheet(p, errors=errors)
    assert [c.cell_id for c in cells] == ["k1", "r1"]
    assert len(errors) == 1 and errors[0].line == 3


def test_parse_pulses():
    assert parse_pulses(" 1500:1800 ; 300:600 ") == ((300.0, 600.0), (1500.0, 1800.0))
    with pytest.raises(ValueError, match="no pulse"):
        parse_pulses("")


def test_sheet_copies_are_independent(tmp_path):
    # a copy of the shipped sheet elsewhere resolves its data against --root
    dst = tmp_path / "cells.tsv"
    shutil.copy(SHEET, dst)
    cells = read_cell_sheet(dst, root=ROOT)
    assert all(c.data.is_file() for c in cells)


def test_every_column_is_documented():
    for doc in ("config/README.md", "docs/inputs.md"):
        text = (ROOT / doc).read_text()
        missing = [c for c in COLUMNS if f"| `{c}` |" not in text]
        assert not missing, (doc, missing)


def test_optional_columns_in_any_order_and_left_out_at_the_end(tmp_path):
    header = "\t".join(
        ["cell_id", "condition", "scene", "data", "L_um", "l0_um", "pulses", "notes", "width_um"]
    )
    p = _sheet(
        tmp_path,
        "s1\t3T3\tstrain_energy\tw.csv\t25\t6\t300:600\tfirst\t30",
        "k1\t3T3\tkymograph\tp.csv\t25\t2.5\t600:1500",
        header=header,
    )
    s, k = read_cell_sheet(p)
    assert (s.notes, s.width_um, k.notes, k.width_um) == ("first", 30.0, "", None)


def test_a_strain_energy_row_with_an_infinite_history_is_refused(tmp_path):
    p = tmp_path / "cells.tsv"
    (tmp_path / "w.csv").write_text("t_s,strain_energy_pJ\n10,0.1\n20,0.2\n30,0.1\n")
    p.write_text(
        "cell_id\tcondition\tscene\tdata\tL_um\tl0_um\tpulses\twidth_um\thistory_s\n"
        "s1\t3T3\tstrain_energy\tw.csv\t25\t8\t12:18\t30\tinf\n"
    )
    with pytest.raises(InputError, match=r"cells.tsv:2: column history_s: inf .* substrate"):
        read_cell_sheet(p, root=tmp_path)


def test_the_params_of_a_cell_leave_out_its_notes_and_round_trip():
    cells = read_cell_sheet(SHEET, root=ROOT)
    c = cells[0]
    params = c.to_params(ROOT)
    assert "notes" not in params and "sheet" not in params and "line" not in params
    back = Cell.from_params(params)
    assert back.data == Path(params["data"]) and back.pulses == c.pulses
    assert back.history_s == c.history_s and back.time_axis == c.time_axis
