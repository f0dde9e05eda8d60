"""respond: the headers and bodies of cube-map answers (file, 304, JSON info, byte ranges)."""

from __future__ import annotations

from starlette.responses import JSONResponse, Response

from renderer.request import RenderRequest

from .http.negotiation import parse_range
from .models import RenderInfo
from .store import StoredResult

IMMUTABLE = "public, max-age=31536000, immutable"  # a key names its bytes forever


def location(key: str, extension: str) -> str:
    return f"/cubemap/{key}.{extension}"


def download_name(req: RenderRequest, key: str) -> str:
    kind = req.layout if req.format == "png" else f"{req.pixel}{'-mips' if req.mipmaps else ''}"
    kind = "sh" if req.format == "sh" else kind
    kind = kind if req.filter == "none" else f"{req.filter}-{kind}"
    return f"probe-{req.size}-{kind}-{key[:12]}.{req.extension}"


def rendered_result(
    req: RenderRequest, key: str, data: bytes, render_ms: float, encode_ms: float
) -> StoredResult:
    """What a finished render is stored as, wherever it ran (local pool or remote worker)."""
    return StoredResult(
        data=data,
        media_type=req.media_type,
        extension=req.extension,
        render_ms=render_ms,
        encode_ms=encode_ms,
        filename=download_name(req, key),
    )


def _common(key: str, extension: str) -> dict[str, str]:
    return {"ETag": f'"{key}"', "Cache-Control": IMMUTABLE, "Location": location(key, extension)}


def not_modified(key: str, extension: str) -> Response:
    return Response(status_code=304, headers=_common(key, extension))


def file_response(
    key: str,
    result: StoredResult,
    cache: str,
    *,
    range_header: str | None = None,
    head: bool = False,
) -> Response:
    """200 with the file, or 206 with one byte range of it (RangeNotSatisfiable -> 416)."""
    headers = {
        **_common(key, result.extension),
        "X-Cache": cache,
        "Accept-Ranges": "bytes",
        "Content-Disposition": f'inline; filename="{result.filename}"',
    }
    data = result.data
    status = 200
    span = parse_range(range_header, len(data))
    if span is not None:
        first, last = span
        data = data[first : last + 1]
        headers["Content-Range"] = f"bytes {first}-{last}/{len(result.data)}"
        status = 206
    if head:
        headers["Content-Length"] = str(len(data))
        return Response(status_code=status, headers=headers, media_type=result.media_type)
    return Response(data, status_code=status, headers=headers, media_type=result.media_type)


def info_response(key: str, req: RenderRequest, result: StoredResult, cache: str) -> JSONResponse:
    info = RenderInfo(
        key=key,
        url=location(key, result.extension),
        etag=f'"{key}"',
        bytes=len(result.data),
        content_type=result.media_type,
        extension=result.extension,
        cache="miss" if cache == "miss" else "hit",
        render_ms=round(result.render_ms, 3),
        encode_ms=round(result.encode_ms, 3),
        size=req.size,
        seam=req.seam,
        format=req.format,
        layout=req.layout,
        pixel=req.pixel,
    )
    headers = {"Location": info.url, "X-Cache": info.cache, "Cache-Control": "no-store"}
    return JSONResponse(info.model_dump(), status_code=201, headers=headers)
