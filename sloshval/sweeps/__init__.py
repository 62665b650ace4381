"""Stepped-sine sweeps and 2-D response maps, with the exact orbits continued beside them."""
