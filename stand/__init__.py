"""stand."""
