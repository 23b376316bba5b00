"""Studies: many runs of the protocol over cells of settings (issue 11)."""
