"""firmware/hal."""
