"""The minimum scaling factor α* of two shapes (problem 8/32) and its KKT sensitivity (eqs. 11–13)."""
