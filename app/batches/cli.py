"""`cubeprobe batch`: submit a batch to a server (or run it with --local), show a progress
bar fed by the events stream, and unpack the archive into OUTDIR.

Ctrl-C stops only the client: the batch goes on on the server, and `--resume ID` follows it
again and downloads it (a `--local` run just stops, keeping the files written). Exit status:
0 every probe done, 1 some failed or were cancelled, 2 invalid batch, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

EXIT_OK, EXIT_INCOMPLETE, EXIT_INVALID, EXIT_INTERRUPTED = 0, 1, 2, 130


def add_batch_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "batch",
        help="render a batch of probes (one scene, many positions) into a directory",
        description="Render a batch: BATCH.json is a POST /batches body (scene, defaults, "
        "probes or grid; scene.gltf may be a .glb/.gltf path relative to BATCH.json, uploaded "
        "first with --server); '-' reads standard input. OUTDIR receives one file per probe "
        "and manifest.json.",
    )
    p.add_argument("batch", nargs="?", metavar="BATCH.json", help="batch JSON, or '-'")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="output directory")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--server", metavar="URL", help="a cubeprobe server to run it")
    where.add_argument("--local", action="store_true", help="render here, without a server")
    p.add_argument("--resume", metavar="ID", help="follow and download a submitted batch")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--timeout", type=float, metavar="S", help="give up waiting after S seconds")
    p.set_defaults(func=run_batch)
    return p


def _load(path: str) -> Any:
    text = sys.stdin.read() if path == "-" else Path(path).read_text()
    return json.loads(text)


@contextmanager
def _progress_bar(quiet: bool) -> Iterator[Callable[[Any], None]]:
    """A rich progress bar on stderr; yields the on_progress callback that moves it."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} failed"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        disable=quiet,
    )
    task = progress.add_task("probes", total=None, failed=0)

    def on_progress(p: Any) -> None:
        progress.update(
            task, total=p.total, completed=p.done + p.failed + p.cancelled, failed=p.failed
        )

    with progress:
        yield on_progress


def _print_invalid(problem: dict[str, Any] | None, fallback: str) -> None:
    errors = (problem or {}).get("errors") or []
    if not errors:
        print(f"invalid batch: {(problem or {}).get('detail') or fallback}", file=sys.stderr)
    for e in errors:
        print(f"invalid batch: {e['field']}: {e['message']}", file=sys.stderr)


def _run_local(args: argparse.Namespace, data: Any, files: dict[str, Any]) -> int:
    from pydantic import ValidationError

    from renderer.gltf.model import GltfError
    from renderer.scenefile import MemorySceneSource
    from renderer.validate import error_lines

    from .errors import BatchOutputTooLarge
    from .local import run_local

    try:
        with _progress_bar(args.quiet) as on_progress:
            result = run_local(
                data, Path(args.output), on_progress, scenes=MemorySceneSource(files)
            )
    except GltfError as exc:
        print(f"invalid scene file: {exc.path}: {exc.message}", file=sys.stderr)
        return EXIT_INVALID
    except ValidationError as exc:
        for line in error_lines(exc):
            print(f"invalid batch: {line}", file=sys.stderr)
        return EXIT_INVALID
    except (BatchOutputTooLarge, ValueError) as exc:  # ValueError: scene.gltf without a file
        print(f"invalid batch: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        # No server keeps state for a local run: what is written stays, without a manifest.
        print(f"\ninterrupted; the probes done so far are in {args.output}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"{result.done}/{result.total} probes in {args.output}", file=sys.stderr)
    return EXIT_OK if result.status == "done" else EXIT_INCOMPLETE


def _run_server(args: argparse.Namespace, data: Any, files: dict[str, Any]) -> int:
    import httpx

    from ..client import CubeprobeError

    try:
        return _follow(args, data, files)
    except CubeprobeError as exc:
        print(f"cubeprobe batch: {exc}", file=sys.stderr)
    except httpx.TransportError as exc:
        print(f"cubeprobe batch: cannot reach {args.server}: {exc}", file=sys.stderr)
    return EXIT_INCOMPLETE


def _follow(args: argparse.Namespace, data: Any, files: dict[str, Any]) -> int:
    from ..client import CubeprobeClient, CubeprobeError
    from .outdir import unpack

    outdir = Path(args.output)
    with CubeprobeClient(args.server) as client:
        batch_id = args.resume
        if batch_id is None:
            try:
                for found in files.values():  # the scene file, unless the server has it
                    client.upload_scene(found.data, found.media_type)
                created = client.submit_batch(data)
            except CubeprobeError as exc:
                if exc.status == 422:
                    _print_invalid(exc.problem, str(exc))
                    return EXIT_INVALID
                raise
            batch_id = created["id"]
        try:  # from the first line on, Ctrl-C ends in the resume hint, never a traceback
            if args.resume is None:
                print(f"batch {batch_id}: {created['total']} probes", file=sys.stderr)
            with _progress_bar(args.quiet) as on_progress:
                state = client.wait(batch_id, on_progress, timeout=args.timeout)
            outdir.mkdir(parents=True, exist_ok=True)
            archive = client.download(batch_id, outdir / f".batch-{batch_id}.zip")
            try:
                unpack(archive, outdir)
            finally:
                archive.unlink(missing_ok=True)
        except KeyboardInterrupt:
            print(
                f"\ninterrupted; batch {batch_id} goes on on the server. Resume with:\n"
                f"  cubeprobe batch --resume {batch_id} --server {args.server} -o {args.output}",
                file=sys.stderr,
            )
            return EXIT_INTERRUPTED
    print(
        f"{state['done']}/{state['total']} probes in {args.output} ({state['status']})",
        file=sys.stderr,
    )
    return EXIT_OK if state["status"] == "done" else EXIT_INCOMPLETE


def run_batch(args: argparse.Namespace) -> int:
    if args.resume and (args.local or not args.server):
        print("cubeprobe batch: --resume needs --server URL", file=sys.stderr)
        return EXIT_INVALID
    if not args.local and not args.server:
        print("cubeprobe batch: give --server URL or --local", file=sys.stderr)
        return EXIT_INVALID
    data = None
    files: dict[str, Any] = {}
    if args.resume is None:
        if args.batch is None:
            print("cubeprobe batch: give BATCH.json (or --resume ID)", file=sys.stderr)
            return EXIT_INVALID
        from renderer.scenefile import SceneFileError, resolve_scene_paths

        try:
            data = _load(args.batch)
            if isinstance(data, dict):
                base = Path.cwd() if args.batch == "-" else Path(args.batch).resolve().parent
                files = resolve_scene_paths(data, base)
        except SceneFileError as exc:
            print(f"invalid scene file: {exc}", file=sys.stderr)
            return EXIT_INVALID
        except (OSError, ValueError) as exc:  # json.JSONDecodeError is a ValueError
            print(f"cannot read the batch: {exc}", file=sys.stderr)
            return EXIT_INVALID
    if args.local:
        return _run_local(args, data, files)
    return _run_server(args, data, files)
