"""The validation suite: the cases and the report."""
