"""Physical plausibility monitors on a simulation result (placeholder, filled below)."""
