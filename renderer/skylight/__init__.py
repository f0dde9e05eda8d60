"""Sky light and reflection bounces: the environment a probe's surfaces are lit by.

- `environment(renderer, req, geometry, gltf)`: the request's environment (GGX-prefiltered
  cube, SH9 irradiance), from the renderer's LRU or built bottom-up (chain.py), or None
  when the scene has no surfaces or `sky_light` is 0; `renderer` is a BounceRenderer: the
  asking renderer's callback for bounce probes, its GL context and LRU.
- `chain_changes_pixels(req, geometry, gltf, sky_images)`: False where the environment
  would add nothing to any pixel (skip.py), so the renderer builds no chain.
- `ENV_GLSL`: the shader side (uniforms and `env_light`), shared by both scene programs.
"""

from __future__ import annotations

from .chain import ENV_SIZE, BounceRenderer, bounce_request, environment, environment_key
from .environment import Environment, EnvironmentCache
from .glsl import ENV_GLSL
from .skip import chain_changes_pixels, reads_light

__all__ = [
    "BounceRenderer",
    "ENV_GLSL",
    "ENV_SIZE",
    "Environment",
    "EnvironmentCache",
    "bounce_request",
    "chain_changes_pixels",
    "environment",
    "environment_key",
    "reads_light",
]
