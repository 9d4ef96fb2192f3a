"""Readers and writers: every input is converted to µm and s once, here, at the boundary."""

from rhofit.io.errors import InputError
from rhofit.io.params import read_parameters
from rhofit.io.tables import write_parquet

__all__ = ["InputError", "read_parameters", "write_parquet"]
