"""Exact periodic orbits by shooting, their Floquet stability, and pseudo-arclength continuation."""
