"""Geometry: polygon validation and padding (2D), hulls, convex polytopes (3D), rotations, exact distances."""
