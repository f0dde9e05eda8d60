"""The JSON POST /scenes answers (and GET /scenes/{id} repeats), from inspect_gltf's fields."""

from __future__ import annotations

from typing import Any

SUMMARY_COUNTS = ("triangles", "nodes", "meshes", "materials", "textures", "lights")


def scene_url(scene_id: str) -> str:
    return f"/scenes/{scene_id}"


def summary(scene_id: str, size: int, media_type: str, fields: dict[str, Any]) -> dict[str, Any]:
    """`fields` are SceneInfo's (renderer/gltf/model.py) as a dict."""
    out: dict[str, Any] = {
        "id": scene_id,
        "url": scene_url(scene_id),
        "file_url": f"{scene_url(scene_id)}/file",
        "bytes": size,
        "media_type": media_type,
    }
    for name in SUMMARY_COUNTS:
        out[name] = int(fields[name])
    out["bounds"] = {
        "min": [float(v) for v in fields["bounds_min"]],
        "max": [float(v) for v in fields["bounds_max"]],
    }
    out["extensions_used"] = [str(e) for e in fields["extensions_used"]]
    out["warnings"] = [str(w) for w in fields["warnings"]]
    # Optional SceneInfo fields: the request checks use them to name scene.gltf.scene and
    # scene.gltf.variant, and to count the triangles of the scene a request picks.
    for name in ("scenes", "default_scene", "scene_triangles", "variants"):
        if name in fields:
            out[name] = fields[name]
    return out
