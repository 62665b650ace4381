"""The paper's saw-tooth time transformation series, free (sections 3.2-3.3) and forced (3.4-3.5)."""
