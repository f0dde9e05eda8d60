"""POST /images (upload an HDR environment image), GET /images/{id}[/file].

Thin: the work is in app/images/ (upload -> validate -> store). Failures are exceptions that
app/http/errors.py's table turns into problem+json."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Request
from fastapi.responses import FileResponse, JSONResponse, Response

from renderer.request import IMAGE_ID_PATTERN

from ..context import context, note
from ..http.auth import require_key, require_read_key
from ..http.negotiation import etag_matches
from ..images.service import ImageService, image_url
from ..images.upload import MEDIA_TYPES
from ..openapi_spec import binary_responses, problem_responses

router = APIRouter(tags=["images"])

ImageId = Annotated[
    str,
    Path(
        pattern=IMAGE_ID_PATTERN,
        description="Image id: SHA-256 hex of the uploaded file.",
        examples=["9" * 64],
    ),
]
_NO_STORE = {"Cache-Control": "no-store"}
_IMMUTABLE = "public, max-age=31536000, immutable"
_EXTENSIONS = {"image/vnd.radiance": "hdr", "image/x-exr": "exr", "image/png": "png"}

_SUMMARY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["id", "url", "bytes", "format", "width", "height", "layout"],
    "properties": {
        "id": {"type": "string", "description": "SHA-256 hex of the file."},
        "url": {"type": "string"},
        "file_url": {"type": "string", "description": "GET this for the stored bytes."},
        "bytes": {"type": "integer"},
        "media_type": {"type": "string", "enum": list(MEDIA_TYPES)},
        "format": {"type": "string", "enum": ["hdr", "exr", "png"]},
        "width": {"type": "integer"},
        "height": {"type": "integer"},
        "channels": {"type": "integer"},
        "bit_depth": {"type": "integer"},
        "layout": {
            "type": "string",
            "enum": [
                "equirect",
                "cross-horizontal",
                "cross-vertical",
                "strip-horizontal",
                "strip-vertical",
            ],
            "description": "Found from the dimensions: 2:1, 4:3, 3:4, 6:1, 1:6.",
        },
        "face_size": {"type": ["integer", "null"], "description": "Cube layouts: N."},
        "transfer": {"type": "string", "enum": ["linear", "srgb"]},
    },
}
_SUMMARY = {"application/json": {"schema": _SUMMARY_SCHEMA}}
_UPLOAD_BODY = {
    "requestBody": {
        "required": True,
        "description": "A Radiance .hdr, OpenEXR or 8/16-bit PNG (sRGB-encoded), equirect or "
        "one of the cross/strip layouts (limits: CUBEPROBE_MAX_IMAGE_BYTES, "
        "CUBEPROBE_MAX_IMAGE_PIXELS). The header is checked before anything is decoded.",
        "content": binary_responses(tuple(MEDIA_TYPES)),
    }
}


def images(request: Request) -> ImageService:
    return context(request).images


def _summary_response(info: dict[str, Any], status: int) -> JSONResponse:
    headers = {"Location": image_url(info["id"]), **_NO_STORE}
    return JSONResponse(info, status_code=status, headers=headers)


@router.post(
    "/images",
    operation_id="uploadImage",
    summary="Upload an HDR environment image (Radiance .hdr, OpenEXR, PNG)",
    description="Streams the file to disk within CUBEPROBE_MAX_IMAGE_BYTES (413 beyond), "
    "hashes it (the id is its SHA-256 hex), checks its header (dimensions within "
    "CUBEPROBE_MAX_IMAGE_PIXELS, a known layout), decodes all of it and stores it. 201 when "
    "new, 200 when these bytes were already stored. Use it as "
    '`"background": {"type": "image", "image": "<id>"}`.',
    responses={
        200: {"description": "Already stored.", "content": _SUMMARY},
        201: {"description": "Stored.", "content": _SUMMARY},
        **problem_responses(400, 401, 413, 415, 422),
    },
    response_class=JSONResponse,
    dependencies=[Depends(require_key)],
    openapi_extra=_UPLOAD_BODY,
)
async def upload_image(request: Request) -> JSONResponse:
    info, created = await images(request).upload(request)
    note(request, image=info["id"], created=created)
    return _summary_response(info, 201 if created else 200)


@router.get(
    "/images/{image_id}",
    operation_id="getImage",
    summary="What the upload of a stored image answered",
    description="The JSON POST /images answered for this id; 404 when it is not stored.",
    responses={
        200: {"description": "The summary.", "content": _SUMMARY},
        **problem_responses(401, 404, 422),
    },
    response_class=JSONResponse,
    dependencies=[Depends(require_read_key)],
)
async def get_image(request: Request, image_id: ImageId) -> JSONResponse:
    return _summary_response(await images(request).info(image_id), 200)


@router.get(
    "/images/{image_id}/file",
    operation_id="getImageFile",
    summary="The stored image file, as uploaded",
    description="The bytes POST /images received, with their media type, a strong ETag (the "
    "id) and byte-range support.",
    responses={
        200: {"description": "The bytes.", "content": binary_responses(tuple(MEDIA_TYPES))},
        **problem_responses(401, 404, 416, 422),
    },
    response_class=Response,
    dependencies=[Depends(require_read_key)],
)
async def get_image_file(request: Request, image_id: ImageId) -> Response:
    service = images(request)
    info = await service.info(image_id)
    if etag_matches(request.headers.get("if-none-match"), image_id, any_ok=True):
        return Response(status_code=304, headers={"ETag": f'"{image_id}"'})
    return FileResponse(
        service.store.file_path(image_id),
        media_type=info["media_type"],
        filename=f"image-{image_id[:12]}.{_EXTENSIONS[info['media_type']]}",
        content_disposition_type="inline",
        headers={"ETag": f'"{image_id}"', "Cache-Control": _IMMUTABLE},
    )
