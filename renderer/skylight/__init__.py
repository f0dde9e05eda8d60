"""Sky light and reflection bounces: the environment a probe's surfaces are lit by.

- `environment(renderer, req, geometry, gltf)`: the request's environment (GGX-prefiltered
  cube, SH9 irradiance), from the renderer's LRU or built bottom-up (chain.py), or None
  when the scene has no surfaces or `sky_light` is 0; `renderer` is a BounceRenderer: the
  asking renderer's callback for bounce probes, its GL context and LRU.
- `ENV_GLSL`: the shader side (uniforms and `env_light`), shared by both scene programs.
"""

from __future__ import annotations

from .chain import ENV_SIZE, BounceRenderer, bounce_request, environment, environment_key
from .environment import Environment, EnvironmentCache
from .glsl import ENV_GLSL

__all__ = [
    "BounceRenderer",
    "ENV_GLSL",
    "ENV_SIZE",
    "Environment",
    "EnvironmentCache",
    "bounce_request",
    "environment",
    "environment_key",
]
