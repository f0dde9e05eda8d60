"""Interactive API documentation: `GET /docs`, Swagger UI over `/openapi.json`.

FastAPI's own /docs page loads Swagger UI from a CDN and starts it with an inline script, and
the Content-Security-Policy (security_headers.py) forbids both. Here the Swagger UI files
come from the `fastapi-offline` package, which bundles them, and the page starts it from
app/static/js/docs.js.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response

from .preview import STATIC_DIR, file_response

router = APIRouter(include_in_schema=False)

SWAGGER_DIR = Path(str(files("fastapi_offline") / "static"))
ASSETS = ("swagger-ui-bundle.js", "swagger-ui.css")


@router.get("/docs")
async def docs(request: Request) -> Response:
    return file_response(request, STATIC_DIR / "docs.html")


@router.get("/docs/assets/{name}")
async def asset(request: Request, name: str) -> Response:
    if name not in ASSETS:
        raise HTTPException(404, "no such documentation asset")
    return file_response(request, SWAGGER_DIR / name)
