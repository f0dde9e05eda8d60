"""`cubeprobe render`: render one probe from a scene or request file."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from .request import RenderRequest, Scene, parse_json
from .scenefile import (
    MemorySceneSource,
    SceneFile,
    SceneFileError,
    is_scene_path,
    load_scene_file,
    resolve_image_path,
    resolve_scene_paths,
)
from .validate import error_lines, validate_request

EXIT_INVALID = 2

# CLI option -> request field; each option overrides the file's value.
_FIELD_OPTIONS = (
    "size",
    "near",
    "far",
    "seam",
    "format",
    "layout",
    "pixel",
    "supercompression",
    "samples",
    "exposure",
    "filter",
)


def add_render_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    fields = RenderRequest.model_fields
    p = sub.add_parser(
        "render",
        help="render one cube-map probe to a file",
        description="Render a probe. SCENE is a .glb or .gltf file, or JSON holding a scene or "
        "a whole request (whose scene.gltf may be a path relative to it); '-' reads standard "
        "input.",
    )
    p.add_argument(
        "scene",
        nargs="?",
        metavar="SCENE",
        help="a .glb/.gltf file, scene or request JSON, or '-'",
    )
    p.add_argument("--demo", action="store_true", help="render the built-in demo scene")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="output file (.png, .ktx2, .dds, .zip, .json for SH); '-' for standard output",
    )
    p.add_argument("--size", type=int, help=fields["size"].description)
    p.add_argument(
        "--position",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help=fields["position"].description,
    )
    p.add_argument("--near", type=float, help=fields["near"].description)
    p.add_argument("--far", type=float, help=fields["far"].description)
    p.add_argument("--seam", choices=["fov", "none"], help=fields["seam"].description)
    p.add_argument(
        "--format", choices=["png", "ktx2", "dds", "sh"], help="default: from OUT's extension"
    )
    p.add_argument(
        "--filter", choices=["none", "ggx", "lambertian"], help=fields["filter"].description
    )
    p.add_argument("--layout", help=fields["layout"].description)
    p.add_argument(
        "--pixel",
        choices=["rgba8", "rgba16f", "bc7", "bc6h", "astc-4x4"],
        help=fields["pixel"].description,
    )
    p.add_argument(
        "--mipmaps",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=fields["mipmaps"].description,
    )
    p.add_argument(
        "--supercompression", choices=["none", "zstd"], help=fields["supercompression"].description
    )
    p.add_argument("--samples", type=int, help=fields["samples"].description)
    p.add_argument("--exposure", type=float, help=fields["exposure"].description)
    p.set_defaults(func=run_render)
    return p


SceneFiles = dict[str, SceneFile]
# The app's HTTP client: request data and the scene files it names -> the rendered bytes.
Remote = Callable[[dict[str, Any], SceneFiles], bytes]


def _load(args: argparse.Namespace) -> tuple[dict[str, Any], SceneFiles]:
    if args.demo:
        from .demo import demo_request

        return demo_request(), {}
    if args.scene is None:
        raise SystemExit("cubeprobe render: give SCENE, '-' or --demo")
    if args.scene != "-" and is_scene_path(args.scene):
        found = load_scene_file(Path(args.scene))
        return {"scene": {"gltf": found.scene_id}}, {found.scene_id: found}
    raw = sys.stdin.buffer.read() if args.scene == "-" else Path(args.scene).read_bytes()
    data = request_or_scene(parse_json(raw))
    base = Path.cwd() if args.scene == "-" else Path(args.scene).resolve().parent
    files = resolve_scene_paths(data, base)
    return data, {**files, **resolve_image_path(data, base)}


def request_or_scene(data: Any) -> dict[str, Any]:
    """A whole request when the top-level keys are request fields, `{"scene": data}` when
    they are scene fields; a clear ValueError when they are neither."""
    if not isinstance(data, dict):
        raise ValueError("the file must hold a JSON object (a request or a scene)")
    keys = set(data)
    request_fields, scene_fields = set(RenderRequest.model_fields), set(Scene.model_fields)
    if "scene" in keys or (keys and keys <= request_fields):
        return data
    if keys <= scene_fields:
        return {"scene": data}
    unknown = sorted(keys - request_fields - scene_fields)
    if unknown:
        why = f"unknown top-level field(s) {', '.join(unknown)}"
    else:
        why = (
            f"request fields ({', '.join(sorted(keys & request_fields))}) and scene fields "
            f"({', '.join(sorted(keys & scene_fields))}) at the same level; put the scene's "
            'under "scene"'
        )
    raise ValueError(
        f"the file is neither a request nor a scene: {why} (a request has "
        f"{', '.join(sorted(request_fields))}; a scene has {', '.join(sorted(scene_fields))})"
    )


def build_request_data(args: argparse.Namespace) -> dict[str, Any]:
    return build_request(args)[0]


def build_request(args: argparse.Namespace) -> tuple[dict[str, Any], SceneFiles]:
    """The request data (file, then flags) and the glTF files it names, by id."""
    data, files = _load(args)
    for name in _FIELD_OPTIONS:
        value = getattr(args, name)
        if value is not None:
            data[name] = value
    if args.position is not None:
        data["position"] = args.position
    if args.mipmaps is not None:
        data["mipmaps"] = args.mipmaps
    suffix = Path(args.output).suffix.lower()
    by_suffix = {".png": "png", ".ktx2": "ktx2", ".dds": "dds", ".json": "sh"}.get(suffix)
    if args.format is None and by_suffix is not None:
        # OUT's extension decides unless --format says otherwise, even over the file.
        if data.get("format", by_suffix) != by_suffix:
            print(
                f"note: writing {by_suffix} as OUT ends in {suffix} (the file says"
                f" {data['format']}; --format chooses otherwise)",
                file=sys.stderr,
            )
        data["format"] = by_suffix
    elif args.format is None and suffix == ".zip" and "format" not in data:
        data.setdefault("layout", "faces")
    return data, files


def run_render(args: argparse.Namespace, remote: Remote | None = None) -> int:
    """Render locally, or hand the request data and its scene files to `remote` (the app's
    HTTP client: this package stays free of HTTP)."""
    try:
        data, files = build_request(args)
        req = validate_request(data)
    except ValidationError as exc:
        for line in error_lines(exc):
            print(f"invalid request: {line}", file=sys.stderr)
        return EXIT_INVALID
    except SceneFileError as exc:
        print(f"invalid scene file: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except (OSError, ValueError) as exc:  # InvalidJSON is a ValueError
        print(f"cannot read the request: {exc}", file=sys.stderr)
        return EXIT_INVALID
    if remote is not None:
        body = remote(data, files)
    else:
        rendered = _render_local(req, files)
        if rendered is None:
            return EXIT_INVALID
        body = rendered
    if args.output == "-":
        sys.stdout.buffer.write(body)
    else:
        Path(args.output).write_bytes(body)
    return 0


def _render_local(req: RenderRequest, files: SceneFiles) -> bytes | None:
    """The rendered bytes, or None after printing why the scene file was refused."""
    from .gltf.model import GltfError
    from .images import ImageError
    from .pipeline import ImageNotFound

    try:
        return _render_files(req, files)
    except ImageNotFound:
        print(
            "invalid request: scene.background.image: an id needs --server; locally, give "
            "the image file's path",
            file=sys.stderr,
        )
    except ImageError as exc:
        print(f"invalid image file: {exc.message}", file=sys.stderr)
    except GltfError as exc:
        print(f"invalid scene file: {exc.path}: {exc.message}", file=sys.stderr)
    return None


def _render_files(req: RenderRequest, files: SceneFiles) -> bytes | None:
    from .pipeline import render_request

    images = MemorySceneSource(files)  # image files by id, like the glTF files
    if req.scene.gltf is None:
        return render_request(req, None, images).data
    if req.scene.gltf.id not in files:
        print(
            "invalid request: scene.gltf: an id needs --server; locally, give the file's path",
            file=sys.stderr,
        )
        return None
    return render_request(req, MemorySceneSource(files), images).data


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cubeprobe", description="Seam-free cube-map probes.")
    sub = parser.add_subparsers(dest="command", required=True)
    add_render_parser(sub)
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
