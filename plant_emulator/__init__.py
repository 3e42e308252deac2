"""plant_emulator."""
