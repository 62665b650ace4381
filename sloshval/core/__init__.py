"""Core: value checks, the error family, reading the user's files, atomic output, JSON values, engine options."""
