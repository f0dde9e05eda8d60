"""POST /cubemap and GET /cubemap/{key}.{ext}: request -> validate -> cache key -> store or
render -> respond."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Header, Path, Request
from fastapi.responses import Response

from renderer.request import MEDIA_TYPES

from ..context import context, note
from ..http.auth import require_key, require_read_key
from ..http.errors import NotFound
from ..http.negotiation import etag_matches, wants_json
from ..http.output_guard import check_output_size
from ..http.request_body import body_reader
from ..models import RenderInfo
from ..openapi_spec import binary_responses, problem_responses, request_body_spec
from ..respond import file_response, info_response, not_modified
from ..store import KEY_RE

router = APIRouter(tags=["cubemap"])

_KEY_EXAMPLE = "3f1c2a9be0d4c6f8a7b5e3d1c9f0a2b4d6e8f0a1b3c5d7e9f1a3b5c7d9e1f3a5"
_EXTENSIONS = MEDIA_TYPES

IfNoneMatch = Annotated[
    str | None,
    Header(
        description="ETag(s) the client already holds; the current one answers 304.",
        examples=[f'"{_KEY_EXAMPLE}"'],
    ),
]

_FILE_HEADERS: dict[str, Any] = {
    "ETag": {"description": "Strong ETag: the quoted cache key.", "schema": {"type": "string"}},
    "X-Cache": {
        "description": "'hit' when the file was stored or being rendered, 'miss' when this "
        "request rendered it.",
        "schema": {"type": "string", "enum": ["hit", "miss"]},
    },
    "Location": {
        "description": "Where the file can be fetched again.",
        "schema": {"type": "string"},
    },
    "Content-Disposition": {
        "description": "inline, with a file name built from size, layout and key.",
        "schema": {"type": "string"},
    },
    "Cache-Control": {
        "description": "public, max-age=31536000, immutable",
        "schema": {"type": "string"},
    },
}

_POST_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "The rendered file: PNG image, KTX2 or DDS texture, a ZIP of six PNG "
        "faces (layout 'faces'), or the JSON of spherical harmonics (format 'sh').",
        "content": binary_responses(_EXTENSIONS.values()),
        "headers": _FILE_HEADERS,
    },
    201: {
        "description": "Sent instead of the file when the request has Accept: application/json.",
        "model": RenderInfo,
        "headers": {"Location": _FILE_HEADERS["Location"], "X-Cache": _FILE_HEADERS["X-Cache"]},
    },
    304: {"description": "If-None-Match held the current ETag; nothing was rendered."},
    **problem_responses(400, 401, 408, 413, 415, 422, 500, 503, 504),
}


@router.post(
    "/cubemap",
    operation_id="createCubemap",
    summary="Render a cube-map probe (or fetch it from the cache)",
    description="Renders the probe described by the body, or answers from the cache when the "
    "same request (after defaults and number normalisation) was rendered before. "
    "Answers with the file, or with a JSON description when Accept asks for "
    "application/json. Renders run in worker processes behind a bounded queue: when it is "
    "full the answer is 503 with Retry-After.",
    response_class=Response,
    responses=_POST_RESPONSES,
    dependencies=[Depends(require_key)],
    openapi_extra=request_body_spec(),
)
async def create_cubemap(request: Request, if_none_match: IfNoneMatch = None) -> Response:
    ctx = context(request)
    req, key = await body_reader(request).render_request(request, ctx.limits)
    await ctx.scenes.check_scene(req.scene, ctx.limits)  # scene.gltf: stored, within limits
    await ctx.images.check_scene(req.scene)  # background.image: stored
    note(request, key=key)
    check_output_size(req, ctx.settings.max_output_bytes)
    as_json = wants_json(request.headers.get("accept"), req.media_type)
    if not as_json and etag_matches(if_none_match, key):
        note(request, cache="not-modified")
        return not_modified(key, req.extension)
    outcome = await ctx.service.get_or_render(req, key)
    note(request, cache=outcome.cache)
    if outcome.cache == "miss":
        note(request, render_ms=round(outcome.result.render_ms, 1))
    if as_json:
        return info_response(key, req, outcome.result, outcome.cache)
    response = file_response(key, outcome.result, outcome.cache)
    response.headers["Vary"] = "Accept"
    return response


Key = Annotated[
    str,
    Path(
        pattern=KEY_RE.pattern,
        description="Cache key from ETag, Location or the JSON answer.",
        examples=[_KEY_EXAMPLE],
    ),
]
Extension = Annotated[
    Literal["png", "ktx2", "dds", "zip", "json"],
    Path(description="File extension of the stored result.", examples=["png"]),
]
RangeHeader = Annotated[
    str | None,
    Header(description="One byte range, e.g. bytes=0-1023.", examples=["bytes=0-1023"]),
]
IfRange = Annotated[
    str | None,
    Header(
        description="Apply Range only if this is the current ETag.", examples=[f'"{_KEY_EXAMPLE}"']
    ),
]

_GET_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "The stored file.",
        "content": binary_responses(_EXTENSIONS.values()),
        "headers": _FILE_HEADERS,
    },
    206: {
        "description": "One byte range of the stored file.",
        "content": binary_responses(_EXTENSIONS.values()),
        "headers": {
            "Content-Range": {"description": "bytes first-last/size", "schema": {"type": "string"}}
        },
    },
    304: {"description": "If-None-Match held the current ETag."},
    **problem_responses(401, 404, 416, 422),
}


async def _stored(
    request: Request,
    key: str,
    ext: str,
    if_none_match: str | None,
    range_header: str | None,
    if_range: str | None,
    head: bool,
) -> Response:
    note(request, key=key)
    result = await context(request).service.lookup(key)
    if result is None or result.extension != ext:
        raise NotFound()
    if etag_matches(if_none_match, key, any_ok=True):
        return not_modified(key, ext)
    if if_range is not None and if_range.strip() != f'"{key}"':
        range_header = None  # the client's copy is stale: send it all
    note(request, cache="hit")
    return file_response(key, result, "hit", range_header=range_header, head=head)


@router.get(
    "/cubemap/{key}.{ext}",
    operation_id="getCubemap",
    summary="Fetch a stored probe by key",
    description="Answers the file a POST stored under this key, with byte-range support. "
    "404 when it was never rendered or has been evicted: POST the request again.",
    response_class=Response,
    responses=_GET_RESPONSES,
    dependencies=[Depends(require_read_key)],
)
async def get_cubemap(
    request: Request,
    key: Key,
    ext: Extension,
    if_none_match: IfNoneMatch = None,
    range: RangeHeader = None,  # noqa: A002 - the header's name
    if_range: IfRange = None,
) -> Response:
    return await _stored(request, key, ext, if_none_match, range, if_range, head=False)


@router.head(
    "/cubemap/{key}.{ext}",
    operation_id="headCubemap",
    summary="Headers of a stored probe",
    description="As GET, without the body.",
    response_class=Response,
    responses={k: v for k, v in _GET_RESPONSES.items() if k != 206},
    dependencies=[Depends(require_read_key)],
)
async def head_cubemap(
    request: Request,
    key: Key,
    ext: Extension,
    if_none_match: IfNoneMatch = None,
) -> Response:
    return await _stored(request, key, ext, if_none_match, None, None, head=True)
