"""`cubeprobe`: render (local or --server), batch, serve, demo-request, openapi."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from renderer.cli import add_render_parser, run_render

from .batches.cli import add_batch_parser
from .scaleout.worker_cli import add_worker_parser

EXIT_INVALID = 2


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from .http.errors import wire_answer
    from .http.server_protocol import protocol_class
    from .logs import configure_logging
    from .main import create_app
    from .setting_names import refuse_unknown
    from .settings import ServiceSettings, setting_errors

    if refuse_unknown("serve"):
        return EXIT_INVALID
    overrides: dict[str, Any] = {
        name: value
        for name in ("host", "port", "workers", "data_dir", "log_level")
        if (value := getattr(args, name)) is not None
    }
    try:
        settings = ServiceSettings(**overrides)
    except ValidationError as exc:
        for line in setting_errors(exc):
            print(f"cubeprobe serve: invalid setting {line}", file=sys.stderr)
        return EXIT_INVALID
    configure_logging(settings.log_level)
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_config=None,  # logs.py set up JSON lines
        access_log=False,  # access_log.py writes one line per request
        lifespan="on",
        timeout_graceful_shutdown=10,
        # Slow or hostile clients: uvicorn's own limits, plus a head deadline and size bound
        # (server_protocol.py); the body deadline is in request_body.py.
        http=protocol_class(
            settings.header_timeout_s, settings.max_header_bytes, wire_answer
        ),
        timeout_keep_alive=settings.keep_alive_s,
        limit_concurrency=settings.max_connections,
        h11_max_incomplete_event_size=settings.max_header_bytes,
    )
    return 0


def _demo_request(args: argparse.Namespace) -> int:
    from renderer.demo import demo_request

    print(json.dumps(demo_request(), indent=2))
    return 0


def _openapi(args: argparse.Namespace) -> int:
    from .main import create_app
    from .openapi_spec import spec_text
    from .settings import ServiceSettings

    # The spec does not depend on settings; defaults keep the environment out of it.
    text = spec_text(create_app(ServiceSettings.model_construct()))
    if args.check:
        current = Path(args.output).read_text() if Path(args.output).exists() else ""
        if json.loads(current or "null") != json.loads(text):
            print(f"{args.output} is out of date: run `make openapi`", file=sys.stderr)
            return 1
        return 0
    if args.output == "-":
        sys.stdout.write(text)
    else:
        Path(args.output).write_text(text)
    return 0


def _render(args: argparse.Namespace) -> int:
    if not args.server:
        return run_render(args)
    from .client import CubeprobeClient, CubeprobeError

    client = CubeprobeClient(args.server)

    def remote(data: dict[str, Any], files: dict[str, Any]) -> bytes:
        for found in files.values():  # each glTF or image file it names, unless stored
            if found.media_type.startswith("image/"):
                client.upload_image(found.data, found.media_type)
            else:
                client.upload_scene(found.data, found.media_type)
        return client.render(data)

    try:
        return run_render(args, remote=remote)
    except CubeprobeError as exc:
        for e in (exc.problem or {}).get("errors") or []:
            print(f"invalid request: {e['field']}: {e['message']}", file=sys.stderr)
        print(f"cubeprobe render: {exc}", file=sys.stderr)
        return EXIT_INVALID if exc.status == 422 else 1
    finally:
        client.close()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cubeprobe", description="Seam-free cube-map probes.")
    sub = parser.add_subparsers(dest="command", required=True)
    render = add_render_parser(sub)
    render.add_argument("--server", metavar="URL", help="send the request to a cubeprobe server")
    render.set_defaults(func=_render)
    add_batch_parser(sub)

    serve = sub.add_parser(
        "serve",
        help="start the HTTP service",
        description="Start the service; every setting also reads CUBEPROBE_<NAME> "
        "(see docs/service.md).",
    )
    serve.add_argument("--host", help="listen address (CUBEPROBE_HOST, default 127.0.0.1)")
    serve.add_argument("--port", type=int, help="listen port (CUBEPROBE_PORT, default 8000)")
    serve.add_argument("--workers", type=int, help="render processes (CUBEPROBE_WORKERS)")
    serve.add_argument("--data-dir", type=Path, help="cache directory (CUBEPROBE_DATA_DIR)")
    serve.add_argument(
        "--log-level", choices=["debug", "info", "warning", "error"], help="CUBEPROBE_LOG_LEVEL"
    )
    serve.set_defaults(func=_serve)
    add_worker_parser(sub)

    demo = sub.add_parser("demo-request", help="print the demo render request as JSON")
    demo.set_defaults(func=_demo_request)

    spec = sub.add_parser("openapi", help="write the OpenAPI document")
    spec.add_argument("-o", "--output", default="openapi/openapi.json", help="'-' for stdout")
    spec.add_argument("--check", action="store_true", help="exit 1 if OUTPUT differs")
    spec.set_defaults(func=_openapi)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
