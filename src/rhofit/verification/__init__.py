"""Verification of the solvers, one module per model: :mod:`~rhofit.verification.bar` (the 1D
bar: work-precision, stiff and extreme cases, stability), :mod:`~rhofit.verification.twod`,
:mod:`~rhofit.verification.network`, and :mod:`~rhofit.verification.report` (the report's
tables and figures)."""
