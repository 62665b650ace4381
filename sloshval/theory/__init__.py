"""The theory side: the STTT series and the exact periodic orbits (shooting, Floquet, continuation)."""
