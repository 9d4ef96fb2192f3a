# Helpers shared by the rules (and only helpers: no rules here).
from pathlib import Path

import pandas as pd
from snakemake.utils import validate

from snakemake.exceptions import WorkflowError

from rhofit.io.sheet import read_cell_sheet, sheet_conditions
from rhofit.io.tables import csv_rows, read_text_checked
from rhofit.pipeline.provenance import CODE_PARTS, source_hash

validate(config, "../schemas/config.schema.yaml")


def _validate_parameter_table(path):
    """The parameter table against workflow/schemas/parameters.schema.yaml, row by row, so a
    bad row stops the workflow naming the file, the line and the parameter."""
    rows = csv_rows(Path(path), read_text_checked(path), delimiter="\t")
    lines = [n for n, _ in rows]
    # pandas' types (numbers as numbers) on the rows the reader sees: comments skipped
    keep = set(lines)
    table = pd.read_csv(path, sep="\t", skiprows=lambda i: i + 1 not in keep)
    for k, line in enumerate(lines[1:]):
        row = table.iloc[[k]]
        try:
            validate(row, "../schemas/parameters.schema.yaml")
        except WorkflowError as e:
            what = ", ".join(str(row[c].iloc[0]) for c in ("parameter_id", "scene") if c in row)
            msg = (f"{path}, line {line} ({what}): the row does not match the parameter "
                   "table's schema (workflow/schemas/parameters.schema.yaml)")
            raise WorkflowError(msg, e) from None


_validate_parameter_table(config["fit"]["parameters"])

VERIFICATION_DIR = "results/verification"
VERIFICATION_TABLES = ("work_precision", "stiff_cases", "stability")

# The cell sheet is the contract of the run: a bad row stops the workflow here, with the
# file and line in the message; a bad data file fails only its own cell's job.
# The sheet may use the conditions and the controls (config conditions, controls)
ALL_CONDITIONS = sheet_conditions(config)
CELLS = {c.cell_id: c for c in read_cell_sheet(config["cells"], ALL_CONDITIONS, root=Path.cwd())}
validate(pd.DataFrame([c.as_row(Path.cwd()) for c in CELLS.values()]),
         "../schemas/cells.schema.yaml")
KYMOGRAPH_CELLS = [cid for cid, c in CELLS.items() if c.scene == "kymograph"]
# The code each kind of job runs, as a parameter: a change of it reruns the jobs it affects
# (Snakemake's params rerun trigger), so results never silently belong to older code.
# The source hashed is the repository's own (src/rhofit beside the workflow), whatever rhofit
# the Snakemake process imported.
_SOURCE = Path(workflow.basedir).parent / "src" / "rhofit"
if not _SOURCE.is_dir():
    _SOURCE = Path(workflow.basedir) / "src" / "rhofit"
CODE = {kind: source_hash(parts, _SOURCE if _SOURCE.is_dir() else None)
        for kind, parts in CODE_PARTS.items()}
ENERGY_CELLS = [cid for cid, c in CELLS.items() if c.scene == "strain_energy"]
COMPARE_CELLS = [cid for cid, c in CELLS.items() if c.scene in config["comparison"]["scenes"]]
TRUTH = config.get("truth", "")
HAS_TRUTH = bool(TRUTH) and Path(TRUTH).is_file()

wildcard_constraints:
    kcell="|".join(KYMOGRAPH_CELLS) or "__none__",
    ecell="|".join(ENERGY_CELLS) or "__none__",


def _cell_id(wildcards):
    for key in ("cell", "kcell", "ecell"):
        cid = getattr(wildcards, key, None)
        if cid is not None:
            return cid
    raise KeyError(f"no cell wildcard in {dict(wildcards)}")


def cell_params(wildcards):
    """The cell of a per-cell job as plain values: editing its sheet row reruns it alone
    (not its notes, nor its image, which only the figure reads)."""
    return CELLS[_cell_id(wildcards)].to_params(Path.cwd(), drop=("notes", "image"))


def figure_params(wildcards):
    """The cell of a figure job: with its image."""
    return CELLS[_cell_id(wildcards)].to_params(Path.cwd())


def cell_image(wildcards):
    """The kymograph image of a cell, an input of its figure (none: no input)."""
    image = CELLS[_cell_id(wildcards)].image
    return [str(image)] if image is not None and Path(image).is_file() else []


def cells_params(cids):
    """Several cells as plain values, for the jobs that use them together."""
    return {cid: CELLS[cid].to_params(Path.cwd(), drop=("notes", "image")) for cid in cids}


def cell_data(wildcards):
    """The input file of a cell (kymograph or strain energy)."""
    for key in ("cell", "kcell", "ecell"):
        cid = getattr(wildcards, key, None)
        if cid is not None:
            return str(CELLS[cid].data)
    raise KeyError(f"no cell wildcard in {dict(wildcards)}")


def fit_outputs():
    return [f"results/fits/{cid}.parquet" for cid in CELLS]


def verification_outputs():
    """Figures and tables of the verification (verification.smk): the 1D bar's report, the
    2D half cell's and the network's error against run time."""
    out = [f"{VERIFICATION_DIR}/{name}.parquet" for name in VERIFICATION_TABLES]
    out += [f"{VERIFICATION_DIR}/{name}.png" for name in VERIFICATION_TABLES]
    out.append(f"{VERIFICATION_DIR}/summary.md")
    out += [f"{VERIFICATION_DIR}/twod_work_precision.parquet",
            f"{VERIFICATION_DIR}/twod_work_precision.png",
            f"{VERIFICATION_DIR}/network_work_precision.png"]
    return out


def twod_outputs():
    """The 2D half cell: flow next to the activation region."""
    return ["results/twod/flow.parquet", "results/figures/twod_flow.png"]


def figure_outputs():
    out = ["results/figures/boxplots_parameters.png", "results/figures/boxplots_combinations.png",
           "results/figures/flow.png", "results/condition_tests.parquet"]
    out += [f"results/figures/kymographs/{cid}.png" for cid in KYMOGRAPH_CELLS]
    out += [f"results/figures/strain_energy/{cid}.png" for cid in ENERGY_CELLS]
    if any(CELLS[c].condition == "zyxin_null" for c in KYMOGRAPH_CELLS):
        out.append("results/figures/zyxin_null_stiffening.png")
    return out


def _network_cell():
    """The kymograph cell whose fit drives the network's Fig. 4h (config network.cell)."""
    want = config["network"]["cell"]
    if want != "auto":
        if want not in KYMOGRAPH_CELLS:
            raise ValueError(f"config network.cell: {want!r} is not a kymograph cell of "
                             f"{config['cells']}")
        return want
    for cid in KYMOGRAPH_CELLS:
        if CELLS[cid].condition == "3T3":
            return cid
    # else the first of a condition (a control's fit is no cell's to build a network on)
    cells = [cid for cid in KYMOGRAPH_CELLS if CELLS[cid].condition in config["conditions"]]
    return cells[0] if cells else None


NETWORK_CELL = _network_cell()


def network_outputs():
    out = ["results/network/background_summary.parquet", "results/figures/network_background.png",
           "results/network/calibration_summary.parquet", "results/figures/network_calibration.png"]
    if NETWORK_CELL is not None:
        out += ["results/network/kymograph_summary.parquet",
                "results/figures/network_kymograph.png"]
    return out


def final_outputs():
    out = ["results/parameters.parquet", "results/fits.parquet", "results/provenance.json"]
    out += ["results/inputs.txt"]
    out += figure_outputs() + verification_outputs() + twod_outputs() + network_outputs()
    if HAS_TRUTH:
        out += ["results/recovery.parquet", "results/recovery.md"]
    if COMPARE_CELLS:
        out += ["results/model_comparison.parquet", "results/figures/model_comparison.png"]
    return out
