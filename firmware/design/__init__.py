"""firmware/design."""
