"""Validate: structural rules live on the models; this adds the rules that need the limits
or span several fields, reported with the location of the offending field exactly like
pydantic's own errors."""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

from .limits import RenderLimits, default_limits
from .request import (
    Box,
    DirectionalLight,
    Mesh,
    Plane,
    RenderRequest,
    Scene,
    SkyBackground,
    Sphere,
    SpotLight,
)


def triangle_count(obj: Sphere | Box | Plane | Mesh) -> int:
    if isinstance(obj, Sphere):
        u, v = obj.segments
        return 2 * u * (v - 1)
    if isinstance(obj, Box):
        return 12
    if isinstance(obj, Plane):
        return 2
    return len(obj.indices)


def _err(loc: tuple[str | int, ...], msg: str, value: Any) -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError("value_error", msg), loc=loc, input=value)


PNG_ONLY = ("layout",)
KTX2_ONLY = ("supercompression",)
TEXTURE_ONLY = ("mipmaps",)  # the texture containers, KTX2 and DDS


def semantic_errors(req: RenderRequest, limits: RenderLimits) -> list[InitErrorDetails]:
    """Rules that depend on the limits or on several fields."""
    errors: list[InitErrorDetails] = []
    if req.size < 1:
        errors.append(_err(("size",), "must be at least 1", req.size))
    elif req.size > limits.max_size:
        errors.append(_err(("size",), f"must be at most {limits.max_size}", req.size))
    if req.size == 1 and req.seam == "fov":
        errors.append(
            _err(
                ("size",),
                "must be at least 2 with seam 'fov' (the formula has no value at 1)",
                req.size,
            )
        )
    if req.far <= req.near:
        errors.append(_err(("far",), "must be greater than near", req.far))
    errors.extend(_format_errors(req))
    errors.extend(_ibl_errors(req, limits))
    scene = req.scene
    if len(scene.objects) > limits.max_objects:
        errors.append(
            _err(("scene", "objects"), f"at most {limits.max_objects} objects", len(scene.objects))
        )
    if len(scene.lights) > limits.max_lights:
        errors.append(
            _err(("scene", "lights"), f"at most {limits.max_lights} lights", len(scene.lights))
        )
    if scene.shadow_map_size > limits.max_shadow_map_size:
        errors.append(
            _err(
                ("scene", "shadow_map_size"),
                f"must be at most {limits.max_shadow_map_size}",
                scene.shadow_map_size,
            )
        )
    for i, light in enumerate(scene.lights):
        if isinstance(light, SpotLight) and light.inner_cone_angle >= light.outer_cone_angle:
            errors.append(
                _err(
                    ("scene", "lights", i, "inner_cone_angle"),
                    "must be less than outer_cone_angle",
                    light.inner_cone_angle,
                )
            )
    errors.extend(_sun_errors(scene))
    total = 0
    for i, obj in enumerate(scene.objects):
        total += triangle_count(obj)
        if isinstance(obj, Mesh):
            errors.extend(_mesh_errors(obj, ("scene", "objects", i)))
    if total > limits.max_triangles:
        errors.append(
            _err(
                ("scene", "objects"),
                f"{total} triangles in all, at most {limits.max_triangles}",
                total,
            )
        )
    return errors


def _format_errors(req: RenderRequest) -> list[InitErrorDetails]:
    """Fields that do not apply to the chosen format must keep their defaults."""
    errors = []
    defaults = RenderRequest.model_fields
    rules = [(PNG_ONLY, ("png",)), (TEXTURE_ONLY, ("ktx2", "dds")), (KTX2_ONLY, ("ktx2",))]
    for names, formats in rules:
        if req.format in formats:
            continue
        where = " and ".join(f"'{f}'" for f in formats)
        for name in names:
            if getattr(req, name) != defaults[name].default:
                errors.append(_err((name,), f"applies to format {where} only", getattr(req, name)))
    if req.pixel == "astc-4x4" and req.format != "ktx2":  # DDS has no standard ASTC format
        errors.append(_err(("pixel",), "'astc-4x4' needs format 'ktx2'", req.pixel))
    elif req.pixel != "rgba8" and req.format in ("png", "sh"):
        errors.append(_err(("pixel",), f"'{req.pixel}' needs format 'ktx2' or 'dds'", req.pixel))
    return errors


def _ibl_errors(req: RenderRequest, limits: RenderLimits) -> list[InitErrorDetails]:
    """Filters and spherical harmonics (renderer/ibl)."""
    errors = []
    if req.format == "sh":
        if req.size > limits.max_sh_size:
            errors.append(
                _err(("size",), f"must be at most {limits.max_sh_size} with format 'sh'", req.size)
            )
        if req.filter != "none":
            errors.append(
                _err(("filter",), "must be 'none' with format 'sh' (SH is of radiance)", req.filter)
            )
    if req.filter == "ggx" and req.format != "ktx2":
        errors.append(
            _err(("filter",), "'ggx' needs format 'ktx2' (it is a mip chain)", req.filter)
        )
    return errors


def _sun_errors(scene: Scene) -> list[InitErrorDetails]:
    """Light names unique; a `sky` background's sun given one way at most, above the horizon."""
    errors: list[InitErrorDetails] = []
    seen: set[str] = set()
    for i, light in enumerate(scene.lights):
        name = getattr(light, "name", None)
        if name is not None and name in seen:
            errors.append(_err(("scene", "lights", i, "name"), "must be unique", name))
        seen.add(name or "")
    bg = scene.background
    if not isinstance(bg, SkyBackground):
        return errors
    ways = [
        f
        for f, given in (
            ("sun_elevation", bg.sun_elevation is not None or bg.sun_azimuth is not None),
            ("sun_direction", bg.sun_direction is not None),
            ("sun_light", bg.sun_light is not None),
        )
        if given
    ]
    loc: tuple[str | int, ...] = ("scene", "background")
    if len(ways) > 1:
        msg = "give the sun one way: sun_elevation/sun_azimuth, sun_direction or sun_light"
        errors.append(_err((*loc, ways[1]), msg, getattr(bg, ways[1])))
        return errors
    below = "must travel level or downwards (y <= 0): the sun at or above the horizon"
    if bg.sun_direction is not None and bg.sun_direction[1] > 0.0:
        errors.append(_err((*loc, "sun_direction"), below, bg.sun_direction))
    if bg.sun_light is not None:
        sun = [x for x in scene.lights if isinstance(x, DirectionalLight)]
        named = next((x for x in sun if x.name == bg.sun_light), None)
        if named is None:
            msg = f"no directional light named {bg.sun_light!r} in scene.lights"
            errors.append(_err((*loc, "sun_light"), msg, bg.sun_light))
        elif named.direction[1] > 0.0:
            errors.append(_err((*loc, "sun_light"), f"the light's direction {below}", bg.sun_light))
    return errors


def _mesh_errors(mesh: Mesh, loc: tuple[str | int, ...]) -> list[InitErrorDetails]:
    """The first bad index and the first problem with the normals, each naming its place."""
    errors = []
    n = len(mesh.positions)
    bad = next(
        (
            (t, k, idx)
            for t, tri in enumerate(mesh.indices)
            for k, idx in enumerate(tri)
            if idx >= n
        ),
        None,
    )
    if bad is not None:
        t, k, idx = bad
        errors.append(
            _err(
                (*loc, "indices", t, k),
                f"vertex index {idx} out of range (mesh has {n} positions)",
                idx,
            )
        )
    if mesh.normals is not None:
        if len(mesh.normals) != n:
            errors.append(
                _err((*loc, "normals"), f"needs one normal per position ({n})", len(mesh.normals))
            )
        # A zero normal has no direction to shade with (GLSL normalize(0) is undefined).
        zero = next(
            (i for i, (x, y, z) in enumerate(mesh.normals) if x * x + y * y + z * z == 0), None
        )
        if zero is not None:
            errors.append(
                _err((*loc, "normals", zero), "a normal must not be zero", mesh.normals[zero])
            )
    return errors


def validate_request(data: Any, limits: RenderLimits | None = None) -> RenderRequest:
    """Parse and fully validate a request (dict, JSON text or model); raises ValidationError."""
    limits = limits or default_limits()
    if isinstance(data, str | bytes | bytearray):
        req = RenderRequest.model_validate_json(data)
    elif isinstance(data, RenderRequest):
        req = data
    else:
        req = RenderRequest.model_validate(data)
    errors = semantic_errors(req, limits)
    if errors:
        raise ValidationError.from_exception_data("RenderRequest", errors)
    return same_output_form(req)


def same_output_form(req: RenderRequest) -> RenderRequest:
    """Fields that cannot change the output take the value that says what it is, so the
    model (and with it the cache key, the file name and the manifest) is the output's one
    form: a ggx map is always the whole chain, so its `mipmaps` is true."""
    if req.filter == "ggx" and not req.mipmaps:
        return req.model_copy(update={"mipmaps": True})
    return req


_TAGS = {
    "sphere",
    "box",
    "plane",
    "mesh",
    "color",
    "gradient",
    "direction",
    "image",
    "sky",
    "directional",
    "point",
    "spot",
}


def field_path(loc: tuple[str | int, ...]) -> str:
    """('scene', 'objects', 3, 'sphere', 'radius') -> 'scene.objects[3].radius'."""
    out = ""
    prev: str | int | None = None
    for part in loc:
        if (
            isinstance(part, str)
            and part in _TAGS
            and (isinstance(prev, int) or prev == "background")
        ):
            prev = part
            continue  # the discriminator value pydantic adds for tagged unions
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
        prev = part
    return out or "body"


def error_lines(exc: ValidationError) -> list[str]:
    return [f"{field_path(tuple(e['loc']))}: {e['msg']}" for e in exc.errors()]
