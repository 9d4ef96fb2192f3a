"""Analyses built on the fits and the models: pooling and recovery, the synthetic cohort, the
design study, flows, stiffening, the 2D and network comparisons, the report's text. They
meet the fits through their tables."""
