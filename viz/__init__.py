"""Everything rerun: recordings, blueprint, viewer. Depends on sloshval; never the reverse."""
