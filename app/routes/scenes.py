"""POST /scenes (upload a glTF file), GET/HEAD /scenes/{id}[/file], DELETE /scenes/{id}.

Thin: the work is in app/scenes/ (upload -> validate in a process -> store). Failures are
exceptions that app/http/errors.py's table turns into problem+json."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Request
from fastapi.responses import FileResponse, JSONResponse, Response

from renderer.request import SCENE_ID_PATTERN

from ..context import note
from ..http.auth import require_key, require_read_key
from ..http.negotiation import etag_matches
from ..openapi_spec import binary_responses, problem_responses
from ..scenes.service import SceneService
from ..scenes.summary import scene_url
from ..scenes.upload import MEDIA_TYPES

router = APIRouter(tags=["scenes"])

_ID_EXAMPLE = "5f2b7c0e9d1a3b4c6e8f0a2b4c6d8e0f1a3b5c7d9e1f3a5b7c9d1e3f5a7b9c1d"
SceneId = Annotated[
    str,
    Path(
        pattern=SCENE_ID_PATTERN,
        description="Scene id: SHA-256 hex of the uploaded file.",
        examples=[_ID_EXAMPLE],
    ),
]
_NO_STORE = {"Cache-Control": "no-store"}
_IMMUTABLE = "public, max-age=31536000, immutable"  # an id names its bytes forever

_SUMMARY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["id", "url", "bytes", "triangles", "bounds", "extensions_used", "warnings"],
    "properties": {
        "id": {"type": "string", "description": "SHA-256 hex of the file."},
        "url": {"type": "string", "description": "GET this for the summary."},
        "file_url": {"type": "string", "description": "GET this for the stored bytes."},
        "bytes": {"type": "integer"},
        "media_type": {"type": "string", "enum": list(MEDIA_TYPES)},
        "triangles": {"type": "integer", "description": "In the file's default scene."},
        "nodes": {"type": "integer"},
        "meshes": {"type": "integer"},
        "materials": {"type": "integer"},
        "textures": {"type": "integer"},
        "lights": {"type": "integer", "description": "KHR_lights_punctual lights."},
        "bounds": {
            "type": "object",
            "description": "World-space box of the default scene, metres.",
            "properties": {
                "min": {"type": "array", "items": {"type": "number"}},
                "max": {"type": "array", "items": {"type": "number"}},
            },
        },
        "extensions_used": {"type": "array", "items": {"type": "string"}},
        "variants": {
            "type": "array",
            "items": {"type": "string"},
            "description": "KHR_materials_variants names, for a request's scene.gltf.variant.",
        },
        "warnings": {
            "type": "array",
            "items": {"type": "string"},
            "description": "What was skipped or approximated.",
        },
    },
}
_SUMMARY = {"application/json": {"schema": _SUMMARY_SCHEMA}}
_UPLOAD_BODY = {
    "requestBody": {
        "required": True,
        "description": "A GLB, or a glTF JSON whose buffers and images are data: URIs "
        "(limit: CUBEPROBE_MAX_SCENE_BYTES). The whole file is validated before the answer.",
        "content": binary_responses(MEDIA_TYPES),
    }
}


def scenes(request: Request) -> SceneService:
    service: SceneService = request.app.state.scenes
    return service


def _summary_response(info: dict[str, Any], status: int) -> JSONResponse:
    headers = {"Location": scene_url(info["id"]), **_NO_STORE}
    return JSONResponse(info, status_code=status, headers=headers)


@router.post(
    "/scenes",
    operation_id="uploadScene",
    summary="Upload a glTF 2.0 scene (GLB or self-contained glTF)",
    description="Streams the file to disk within CUBEPROBE_MAX_SCENE_BYTES (413 beyond), "
    "hashes it (the id is its SHA-256 hex), validates all of it and stores it. 201 when new, "
    "200 when these bytes were already stored. A file the importer refuses is a 422 naming "
    "its JSON path (`accessors[4]`, `extensionsRequired[0]`).",
    responses={
        200: {"description": "Already stored.", "content": _SUMMARY},
        201: {"description": "Stored.", "content": _SUMMARY},
        **problem_responses(400, 401, 413, 415, 422),
    },
    response_class=JSONResponse,
    dependencies=[Depends(require_key)],
    openapi_extra=_UPLOAD_BODY,
)
async def upload_scene(request: Request) -> JSONResponse:
    info, created = await scenes(request).upload(request)
    note(request, scene=info["id"], created=created)
    return _summary_response(info, 201 if created else 200)


@router.get(
    "/scenes/{scene_id}",
    operation_id="getScene",
    summary="What the upload of a stored scene answered",
    description="The JSON POST /scenes answered for this id; 404 when it is not stored "
    "(never uploaded, deleted, or evicted from the scene store).",
    responses={
        200: {"description": "The summary.", "content": _SUMMARY},
        **problem_responses(401, 404, 422),
    },
    response_class=JSONResponse,
    dependencies=[Depends(require_read_key)],
)
async def get_scene(request: Request, scene_id: SceneId) -> JSONResponse:
    return _summary_response(await scenes(request).info(scene_id), 200)


@router.head(
    "/scenes/{scene_id}",
    operation_id="headScene",
    summary="Whether a scene is stored (200) or not (404)",
    description="As GET, without the body: the CLI asks this before uploading a file.",
    responses=problem_responses(401, 404, 422),
    response_class=Response,
    dependencies=[Depends(require_read_key)],
)
async def head_scene(request: Request, scene_id: SceneId) -> Response:
    info = await scenes(request).info(scene_id)
    body = JSONResponse(info).body
    return Response(
        status_code=200,
        media_type="application/json",
        headers={"Content-Length": str(len(body)), "Location": scene_url(scene_id), **_NO_STORE},
    )


def _file(request: Request, scene_id: str, info: dict[str, Any]) -> FileResponse:
    service = scenes(request)
    ext = "glb" if info["media_type"] == MEDIA_TYPES[0] else "gltf"
    return FileResponse(
        service.store.file_path(scene_id),
        media_type=info["media_type"],
        filename=f"scene-{scene_id[:12]}.{ext}",
        content_disposition_type="inline",
        headers={"ETag": f'"{scene_id}"', "Cache-Control": _IMMUTABLE},
    )


@router.get(
    "/scenes/{scene_id}/file",
    operation_id="getSceneFile",
    summary="The stored file, as uploaded",
    description="The bytes POST /scenes received, with their media type (model/gltf-binary "
    "or model/gltf+json), a strong ETag (the id) and byte-range support.",
    responses={
        200: {"description": "The bytes.", "content": binary_responses(MEDIA_TYPES)},
        **problem_responses(401, 404, 416, 422),
    },
    response_class=Response,
    dependencies=[Depends(require_read_key)],
)
async def get_scene_file(request: Request, scene_id: SceneId) -> Response:
    info = await scenes(request).info(scene_id)
    if etag_matches(request.headers.get("if-none-match"), scene_id, any_ok=True):
        return Response(status_code=304, headers={"ETag": f'"{scene_id}"'})
    return _file(request, scene_id, info)


@router.head(
    "/scenes/{scene_id}/file",
    operation_id="headSceneFile",
    summary="Headers of the stored file",
    description="As GET /scenes/{id}/file, without the body.",
    responses=problem_responses(401, 404, 422),
    response_class=Response,
    dependencies=[Depends(require_read_key)],
)
async def head_scene_file(request: Request, scene_id: SceneId) -> Response:
    info = await scenes(request).info(scene_id)
    return _file(request, scene_id, info)


@router.delete(
    "/scenes/{scene_id}",
    operation_id="deleteScene",
    summary="Remove a stored scene",
    description="Results rendered from it stay cached; requests naming it get a 422 until "
    "it is uploaded again.",
    status_code=204,
    responses=problem_responses(401, 404, 409, 422),
    response_class=Response,
    dependencies=[Depends(require_key)],
)
async def delete_scene(request: Request, scene_id: SceneId) -> Response:
    await scenes(request).delete(scene_id)
    return Response(status_code=204)
