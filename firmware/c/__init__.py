"""The C port of the firmware core and its equivalence harness (the C sources live beside this file)."""
