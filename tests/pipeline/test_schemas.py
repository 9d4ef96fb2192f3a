"""The parameter table's schema (workflow/schemas/parameters.schema.yaml): it agrees with the
shipped table and its reader, and the workflow refuses a bad table before any job, naming the
file, the line and the problem."""

import subprocess
import sys
from pathlib import Path

import jsonschema
import pandas as pd
import pytest
import yaml

from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.tables import csv_rows, read_text_checked

ROOT = Path(__file__).resolve().parents[2]
TABLE = ROOT / "config/parameters.tsv"
SCHEMA = yaml.safe_load((ROOT / "workflow/schemas/parameters.schema.yaml").read_text())


def _rows(path: Path) -> dict[int, dict]:
    """{line: row} as the workflow validates them (pandas' types, empty cells left out)."""
    lines = [n for n, _ in csv_rows(path, read_text_checked(path), delimiter="\t")]
    keep = set(lines)
    df = pd.read_csv(path, sep="\t", skiprows=lambda i: i + 1 not in keep)
    records = [{k: v for k, v in r.items() if pd.notnull(v)} for r in df.to_dict("records")]
    return dict(zip(lines[1:], records, strict=True))


def test_schema_and_table_agree():
    header = csv_rows(TABLE, read_text_checked(TABLE), delimiter="\t")[0][1]
    assert list(SCHEMA["properties"]) == header
    scenes = set(read_parameter_table(TABLE))
    assert set(SCHEMA["properties"]["scene"]["enum"]) == scenes
    for row in _rows(TABLE).values():
        jsonschema.validate(row, SCHEMA)


@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        (("tau_act_s\tkymograph\tlog10", "tau_act_s\tkymograph\tlog"), "'log' is not one of"),
        (("tau_rel_s\tkymograph\tlog10\t1\t", "tau_rel_s\tkymograph\tlog10\tone\t"), "'one'"),
        (("E_Pa\tkymograph\tlog10\t10\t1e7\t2300\t1", "E_Pa\tkymograph\tlog10\t10\t1e7\t2300\t2"),
         "2 is not one of [0, 1]"),
    ],
)  # fmt: skip
def test_a_bad_row_is_refused(edit, problem, tmp_path):
    bad = tmp_path / "parameters.tsv"
    text = TABLE.read_text()
    assert edit[0] in text
    bad.write_text(text.replace(*edit, 1))
    line = next(n for n, ln in enumerate(bad.read_text().splitlines(), 1) if edit[1] in ln)
    with pytest.raises(jsonschema.ValidationError) as err:
        jsonschema.validate(_rows(bad)[line], SCHEMA)
    assert problem in err.value.message


def test_the_workflow_refuses_a_bad_table_naming_file_and_line(tmp_path):
    (tmp_path / "config").mkdir()
    cfg = (ROOT / ".test/config/config.yaml").read_text().replace("../", f"{ROOT}/")
    cfg = cfg.replace(f"parameters: {ROOT}/config/parameters.tsv", "parameters: bad.tsv")
    assert "parameters: bad.tsv" in cfg
    (tmp_path / "config/config.yaml").write_text(cfg)
    sheet = (ROOT / ".test/config/cells.tsv").read_text().replace("../", f"{ROOT}/")
    (tmp_path / "config/cells.tsv").write_text(sheet)
    text = TABLE.read_text().replace("tau_act_s\tkymograph\tlog10", "tau_act_s\tkymograph\tlog")
    (tmp_path / "bad.tsv").write_text(text)
    line = next(n for n, ln in enumerate(text.splitlines(), 1) if "kymograph\tlog\t" in ln)
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-n"]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    assert f"bad.tsv, line {line} (tau_act_s, kymograph)" in out, out
    assert "parameters.schema.yaml" in out and "'log' is not one of ['log10', 'lin']" in out, out
