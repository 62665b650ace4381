"""Excitations: the profiles, their scenario/command-line specs, and the paper's two forcings."""
