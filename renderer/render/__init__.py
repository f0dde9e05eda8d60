"""Render faces: GL context, scene geometry, shaders, the face atlas and the seam fix."""
