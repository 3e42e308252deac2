"""bus/n2k."""
