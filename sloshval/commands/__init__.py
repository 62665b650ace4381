"""Sub-commands of `sloshval`, one module each (see ``sloshval.cli``)."""
