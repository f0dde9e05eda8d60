"""cubeprobe renderer: request model, GL rendering, layouts and encoders (no HTTP)."""
