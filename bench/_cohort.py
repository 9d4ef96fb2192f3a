"""The shipped synthetic cohort with the config's fit settings, for the bench scripts."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import yaml

from rhofit.fit.optimize import FitOptions, fit_options
from rhofit.io.parameter_table import read_parameter_table
from rhofit.io.sheet import Cell, read_cell_sheet

ROOT = Path(__file__).resolve().parents[1]


def shipped() -> tuple[dict, FitOptions, dict[str, Cell]]:
    """(parameter table, fit options of config.yaml, {cell_id: cell} of the cell sheet)."""
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    table = read_parameter_table(ROOT / "config" / "parameters.tsv")
    sheet = ROOT / "data" / "synthetic" / "cells.tsv"
    cells = {c.cell_id: c for c in read_cell_sheet(sheet, root=ROOT)}
    return table, fit_options(cfg["fit"]), cells


def smoke_options(options: FitOptions) -> FitOptions:
    """The fit settings of a benchmark's ``--smoke`` run: its code paths, not its numbers
    (one short start, short profiles)."""
    return dataclasses.replace(options, n_starts=1, maxfev_per_dim=40, profile_max_steps=4)
