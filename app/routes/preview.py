"""The browser preview page: `GET /` (app/static/index.html), its files under `/static/`, and
`GET /preview/examples.json`, the example requests in the page's menu.

Everything the page loads is served from app/static/ (vendored libraries included), so it
works offline and under the strict Content-Security-Policy of security_headers.py. None of
these routes is part of the API, so none is in the OpenAPI document.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import FileResponse, JSONResponse, Response

from renderer.demo import demo_request

router = APIRouter(include_in_schema=False)

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"

# Module scripts need a JavaScript media type (browsers check it, and nosniff is on), so the
# types are fixed here rather than taken from the platform's mimetypes table.
MEDIA_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".json": "application/json",
    ".txt": "text/plain; charset=utf-8",
    ".woff2": "font/woff2",
}
# Revalidate every time (ETag and Last-Modified are sent): a page edited while `make serve`
# runs shows up on reload, and an unchanged file costs a 304.
STATIC_CACHE = "no-cache"


def _static_file(relative: str) -> Path:
    """The file under STATIC_DIR that `relative` names, or a 404 (never a path outside)."""
    try:
        path = (STATIC_DIR / relative).resolve()
        ok = (
            path.is_relative_to(STATIC_DIR)
            and path.suffix in MEDIA_TYPES
            and not any(part.startswith(".") for part in path.relative_to(STATIC_DIR).parts)
            and path.is_file()
        )
    except (OSError, ValueError):  # an embedded NUL byte, a name too long (ENAMETOOLONG)
        ok = False
    if not ok:
        raise HTTPException(404, "no such file in the preview page")
    return path


def file_response(request: Request, path: Path) -> Response:
    """The file, or 304 when the client's If-None-Match holds its ETag."""
    response = FileResponse(
        path,
        media_type=MEDIA_TYPES[path.suffix],
        headers={"Cache-Control": STATIC_CACHE},
        stat_result=path.stat(),  # sets ETag and Last-Modified now
    )
    etag = response.headers["etag"]
    held = request.headers.get("if-none-match", "")
    if etag in (tag.strip() for tag in held.split(",")) or held.strip() == "*":
        return Response(status_code=304, headers={"ETag": etag, "Cache-Control": STATIC_CACHE})
    return response


@router.get("/")
async def index(request: Request) -> Response:
    return file_response(request, STATIC_DIR / "index.html")


@router.get("/static/{relative:path}")
async def static(request: Request, relative: str) -> Response:
    return file_response(request, _static_file(relative))


@router.head("/static/{relative:path}")
async def static_head(request: Request, relative: str) -> Response:
    return file_response(request, _static_file(relative))


def _emissive(color: tuple[float, float, float]) -> dict[str, Any]:
    return {"color": [0.0, 0.0, 0.0], "emissive": list(color)}


# Marker colours per axis in face order (+X, -X, +Y, -Y, +Z, -Z), as in tests/scenes.py.
MARKERS: tuple[tuple[tuple[int, int, int], tuple[float, float, float]], ...] = (
    ((1, 0, 0), (1.0, 0.0, 0.0)),
    ((-1, 0, 0), (0.0, 1.0, 0.0)),
    ((0, 1, 0), (0.0, 0.0, 1.0)),
    ((0, -1, 0), (1.0, 1.0, 0.0)),
    ((0, 0, 1), (1.0, 0.0, 1.0)),
    ((0, 0, -1), (0.0, 1.0, 1.0)),
)


def markers_request() -> dict[str, Any]:
    """Six emissive spheres 6 m out along each axis on a black sky: +X red, -X green, +Y blue,
    -Y yellow, +Z magenta, -Z cyan."""
    objects = [
        {
            "type": "sphere",
            "center": [6.0 * a for a in axis],
            "radius": 2.5,
            "material": _emissive(colour),
        }
        for axis, colour in MARKERS
    ]
    return {
        "size": 64,
        "scene": {
            "background": {"type": "color", "color": [0.0, 0.0, 0.0]},
            "ambient": [0.0, 0.0, 0.0],
            "bounces": 0,  # pure colours: no marker reflected in another's glossy black
            "lights": [],
            "objects": objects,
        },
    }


def direction_request() -> dict[str, Any]:
    """The debug sky (radiance 0.5*d + 0.5): smooth everywhere, so any seam shows."""
    return {"size": 64, "scene": {"background": {"type": "direction"}, "objects": []}}


def _wall(center: list[float], normal: list[float], size: list[float], color: list[float]) -> Any:
    return {
        "type": "plane",
        "center": center,
        "normal": normal,
        "size": size,
        "material": {"color": color, "roughness": 0.9},
    }


def room_request() -> dict[str, Any]:
    """An 8 x 4 x 8 m room with coloured walls (red -X, green +X, blue -Z, yellow +Z), two
    point lights, an emissive panel and a few objects; the probe at head height."""
    return {
        "size": 128,
        "position": [0.0, 1.5, 0.0],
        "samples": 4,
        "scene": {
            "background": {"type": "color", "color": [0.0, 0.0, 0.0]},
            "ambient": [0.04, 0.04, 0.04],
            "lights": [
                {
                    "type": "point",
                    "position": [0.0, 3.6, 0.0],
                    "color": [1.0, 0.9, 0.75],
                    "intensity": 18.0,
                    "range": 14.0,
                },
                {
                    "type": "point",
                    "position": [2.5, 1.0, -2.5],
                    "color": [0.5, 0.7, 1.0],
                    "intensity": 6.0,
                    "range": 6.0,
                },
            ],
            "objects": [
                _wall([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [8.0, 8.0], [0.55, 0.5, 0.45]),
                _wall([0.0, 4.0, 0.0], [0.0, -1.0, 0.0], [8.0, 8.0], [0.9, 0.9, 0.9]),
                _wall([-4.0, 2.0, 0.0], [1.0, 0.0, 0.0], [8.0, 4.0], [0.8, 0.1, 0.1]),
                _wall([4.0, 2.0, 0.0], [-1.0, 0.0, 0.0], [8.0, 4.0], [0.1, 0.7, 0.15]),
                _wall([0.0, 2.0, -4.0], [0.0, 0.0, 1.0], [8.0, 4.0], [0.15, 0.25, 0.85]),
                _wall([0.0, 2.0, 4.0], [0.0, 0.0, -1.0], [8.0, 4.0], [0.9, 0.8, 0.15]),
                {
                    "type": "box",
                    "center": [0.0, 3.95, 0.0],
                    "size": [1.2, 0.05, 1.2],
                    "material": {"color": [1.0, 1.0, 1.0], "emissive": [4.0, 3.6, 3.0]},
                },
                {
                    "type": "sphere",
                    "center": [-1.5, 0.6, -2.0],
                    "radius": 0.6,
                    "material": {"color": [0.95, 0.95, 0.95], "roughness": 0.1, "metallic": 1.0},
                },
                {
                    "type": "box",
                    "center": [1.8, 0.5, 1.5],
                    "size": [1.0, 1.0, 1.0],
                    "rotation": [0.0, 0.3826834, 0.0, 0.9238795],
                    "material": {"color": [0.8, 0.5, 0.2], "roughness": 0.5},
                },
            ],
        },
    }


def examples() -> list[dict[str, Any]]:
    return [
        {
            "id": "demo",
            "title": "Demo: spheres, boxes and a gradient sky",
            "request": demo_request(),
        },
        {
            "id": "direction",
            "title": "Direction-debug sky (colour = 0.5·d + 0.5)",
            "request": direction_request(),
        },
        {
            "id": "markers",
            "title": "Six axis markers (+X red, -X green, +Y blue, -Y yellow, +Z magenta, -Z cyan)",
            "request": markers_request(),
        },
        {"id": "room", "title": "Room with coloured walls and lights", "request": room_request()},
    ]


@router.get("/preview/examples.json")
async def example_requests() -> JSONResponse:
    return JSONResponse(examples(), headers={"Cache-Control": "no-cache"})
