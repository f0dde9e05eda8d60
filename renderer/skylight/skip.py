"""When the environment chain changes no pixel, so that environment() builds none.

The environment term adds `sky_light * ((1 - spec) * diffuse * E + spec * pre)` to a lit
surface. It changes no pixel when
- no surface reads it: no request triangles and every drawn glTF material unlit
  (KHR_materials_unlit shades its base colour only, programs without the term), or
- it is exactly zero: E and pre are both 0 when every texel of the environment is 0.
  Bounce 0's environment is the sky seen past black surfaces, so it is 0 when the sky is
  black everywhere; bounce k >= 1's is the probe of bounce k - 1, which is 0 when its
  sky is black and nothing in it is a source (no light, no ambient, no emission, no unlit
  colour: every surface is then black, lit by a black environment in turn).

A surface with base colour 0 still reflects (F0 is 0.04 for a dielectric, and the
split-sum's B term for a metal), so an emissive-only scene is not skipped: its bytes with
the chain differ from those without.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..request import (
    ColorBackground,
    GradientBackground,
    ImageBackground,
    RenderRequest,
    SkyBackground,
)

if TYPE_CHECKING:
    from ..render.environment import SkyImageCache
    from ..render.geometry import SceneGeometry
    from ..render.gltf_scene import GpuScene


def _drawn_materials(gltf: GpuScene | None) -> list[Any]:
    if gltf is None:
        return []
    return [gltf.materials[r.material] for r in (*gltf.opaque, *gltf.blend)]


def reads_light(geometry: SceneGeometry, gltf: GpuScene | None) -> bool:
    """Some drawn surface is shaded by lights and the environment (not unlit)."""
    return geometry.triangle_count > 0 or any(not m.unlit for m in _drawn_materials(gltf))


def sky_is_black(req: RenderRequest, sky_images: SkyImageCache) -> bool:
    """The background's radiance is 0 in every direction."""
    bg = req.scene.background
    if isinstance(bg, ColorBackground):
        return not any(bg.color)
    if isinstance(bg, GradientBackground):
        return not any((*bg.zenith, *bg.horizon, *bg.ground))
    if isinstance(bg, ImageBackground):
        return bg.intensity == 0.0 or sky_images.require(bg.image).black
    if isinstance(bg, SkyBackground):
        return bg.intensity == 0.0  # the model is positive above the horizon
    return False  # the direction sky is never black


def has_sources(req: RenderRequest, gltf: GpuScene | None) -> bool:
    """Something makes a surface non-black without an environment: a light (the request's
    or the file's), ambient light, an emissive request object, an emissive glTF material or
    an unlit one with colour."""
    scene, ref = req.scene, req.scene.gltf
    file_lights = gltf is not None and ref is not None and ref.lights and gltf.imported.lights
    if scene.lights or file_lights or any(scene.ambient):
        return True
    if any(any(obj.material.emissive) for obj in scene.objects):
        return True
    for m in _drawn_materials(gltf):
        if any(m.base_color[:3]) if m.unlit else any(m.emissive):
            return True
    return False


def chain_changes_pixels(
    req: RenderRequest,
    geometry: SceneGeometry,
    gltf: GpuScene | None,
    sky_images: SkyImageCache,
) -> bool:
    """False where the environment of `req` would add exactly nothing to any pixel."""
    if req.scene.sky_light == 0.0 or not reads_light(geometry, gltf):
        return False
    if not sky_is_black(req, sky_images):
        return True
    return req.scene.bounces > 0 and has_sources(req, gltf)
