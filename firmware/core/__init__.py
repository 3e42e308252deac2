"""firmware/core."""
