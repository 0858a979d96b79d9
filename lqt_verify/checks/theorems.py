"""Theorem checks (Theorems 1–3, extrapolation, ramps, Table I)."""
