"""Barriers: h = α* − α0 along the relative velocity (eqs. 33–38, 42) in 2D and 3D; records, Lie terms."""
