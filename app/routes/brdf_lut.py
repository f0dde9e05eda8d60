"""GET /brdf-lut: the split-sum BRDF table (renderer/ibl/dfg.py), cached in the result store
like every probe. It needs no GL, so it is computed in a thread, not a render worker."""

from __future__ import annotations

import asyncio
import hashlib
import time
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import Response
from pydantic import AfterValidator

from renderer.conventions import CONVENTIONS_VERSION

from ..context import context, note
from ..http.auth import require_read_key
from ..http.negotiation import etag_matches
from ..openapi_spec import binary_responses, problem_responses
from ..respond import file_response, not_modified
from ..store import StoredResult

router = APIRouter(tags=["ibl"])

LUT_VERSION = "brdf-lut/1"
LUT_SIZES = (16, 32, 64, 128)  # numpy time grows with the area: 0.5 s at 128 (3 s under load)


def _lut_size(value: int) -> int:
    if value not in LUT_SIZES:
        raise ValueError(f"must be one of {', '.join(map(str, LUT_SIZES))}")
    return value


LutSize = Annotated[
    int,
    AfterValidator(_lut_size),
    Query(
        description="Edge in texels: 16, 32, 64 or 128.",
        examples=[128],
        json_schema_extra={"enum": list(LUT_SIZES)},
    ),
]
_MEDIA = {"png": "image/png", "ktx2": "image/ktx2"}


def lut_key(size: int, fmt: str) -> str:
    return hashlib.sha256(f"{CONVENTIONS_VERSION}\n{LUT_VERSION} {size} {fmt}".encode()).hexdigest()


def make_lut(size: int, fmt: str) -> StoredResult:
    from renderer.ibl import dfg_lut
    from renderer.ibl.lut_encode import lut_ktx2, lut_png

    t0 = time.perf_counter()
    lut = dfg_lut(size)
    t1 = time.perf_counter()
    data = lut_png(lut) if fmt == "png" else lut_ktx2(lut)
    t2 = time.perf_counter()
    return StoredResult(
        data=data,
        media_type=_MEDIA[fmt],
        extension=fmt,
        render_ms=(t1 - t0) * 1e3,
        encode_ms=(t2 - t1) * 1e3,
        filename=f"brdf-lut-{size}.{fmt}",
    )


@router.get(
    "/brdf-lut",
    operation_id="getBrdfLut",
    summary="The split-sum BRDF table (DFG LUT)",
    description="Texel (i, j), row 0 at the top: NdotV = (i+0.5)/size, roughness = "
    "(j+0.5)/size; R = A, G = B with specular = F0*A + B (GGX, height-correlated Smith). "
    "PNG is 16-bit RGB (blue 0), KTX2 is a 2D R16G16_SFLOAT texture. Cached.",
    response_class=Response,
    responses={
        200: {"description": "The table.", "content": binary_responses(_MEDIA.values())},
        304: {"description": "If-None-Match held the current ETag."},
        **problem_responses(401, 422),
    },
    dependencies=[Depends(require_read_key)],
)
async def get_brdf_lut(
    request: Request,
    size: LutSize = 128,
    format: Annotated[  # noqa: A002 - the parameter's public name
        Literal["png", "ktx2"], Query(description="File format.", examples=["png"])
    ] = "png",
) -> Response:
    key = lut_key(size, format)
    note(request, key=key)
    if etag_matches(request.headers.get("if-none-match"), key, any_ok=True):
        return not_modified(key, format)
    service = context(request).service
    result = await service.lookup(key)
    cache = "hit"
    if result is None:
        result, cache = await asyncio.to_thread(make_lut, size, format), "miss"
        await service.store.put(key, result)  # never raises: a broken store recomputes
    note(request, cache=cache)
    return file_response(key, result, cache)
