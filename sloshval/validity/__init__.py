"""The validity map of the pendulum-impact model against the liquid (`sloshval validity`; docs/validity.md)."""

from sloshval.validity.core import ValidityResult, validity_map

__all__ = ["validity_map", "ValidityResult"]
