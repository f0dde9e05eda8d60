"""cubeprobe HTTP service over the renderer."""
