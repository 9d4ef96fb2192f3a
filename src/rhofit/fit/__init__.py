"""Per-cell fits of the 1D active Maxwell model: objectives, Nelder–Mead, profiles."""
