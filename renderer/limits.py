"""Request limits, read from the environment (CUBEPROBE_*) and validated at start-up."""

from __future__ import annotations

from functools import lru_cache

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class RenderLimits(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="CUBEPROBE_", extra="ignore")

    max_size: int = Field(2048, ge=2, le=16384, description="Largest face edge in texels.")
    max_objects: int = Field(10_000, ge=1, description="Most objects in one scene.")
    max_triangles: int = Field(2_000_000, ge=1, description="Most triangles in one scene.")
    max_sh_size: int = Field(
        256, ge=1, le=16384, description="Largest face edge sampled for format 'sh'."
    )
    max_lights: int = Field(64, ge=0, le=256, description="Most lights in one scene.")
    max_shadow_map_size: int = Field(
        4096, ge=16, le=16384, description="Largest shadow map edge in texels."
    )
    max_texture_pixels: int = Field(
        8192 * 8192, ge=1, description="Most texels in one glTF image (width x height)."
    )
    max_total_texture_pixels: int = Field(
        8192 * 8192,
        ge=1,
        description="Most texels in all images of one glTF file (4 bytes each once decoded; "
        "a worker holds about 20 bytes a texel while it imports them).",
    )
    max_draw_items: int = Field(
        10_000,
        ge=1,
        description="Most draw items in one glTF scene: each primitive once for every "
        "instance of its mesh (nodes and EXT_mesh_gpu_instancing copies).",
    )
    max_nodes: int = Field(100_000, ge=1, description="Most nodes in one glTF file.")
    max_image_pixels: int = Field(
        8192 * 4096,
        ge=4,
        description="Most pixels in one environment image (POST /images; 12 bytes each "
        "once decoded).",
    )


@lru_cache(maxsize=1)
def default_limits() -> RenderLimits:
    return RenderLimits()
