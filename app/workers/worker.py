"""The worker process: creates its GL context once, then renders requests sent over a pipe.

Protocol (parent -> worker): a RenderRequest, a WarmScene, or None to exit.
(worker -> parent): ("ready", renderer, pid) or ("failed", message) once at start; then per
request ("ok", render_ms, encode_ms, scene_cache) followed by the bytes via send_bytes (no
pickle copy of a large result; scene_cache is "hit", "miss" or None as in RenderResult),
("refused", field, message) when the request's glTF scene cannot be used (gone from the
store, or refused by the importer), or ("error", message); per WarmScene ("warmed", outcome)
(renderer.pipeline.warm_scene's), "refused" or "error".
"""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from ..child_logs import capture_stderr


@dataclass(frozen=True)
class WorkerOptions:
    scene_source: Any = None  # a picklable renderer.pipeline.SceneSource (the scene store)
    scene_cache_bytes: int = 0  # the renderer's LRU of imported scenes, per worker
    image_source: Any = None  # a picklable renderer.pipeline.ImageSource (the image store)
    image_cache_bytes: int = 1 << 30  # the renderer's LRU of decoded images, per worker


@dataclass(frozen=True)
class WarmScene:
    """Import a stored scene into the worker's scene cache ahead of its first render."""

    scene_id: str
    scene: int | None = None  # the file's scene index; None: its default (as "gltf": id)


def _configure_scene_cache(nbytes: int) -> None:
    from renderer import pipeline

    setter = getattr(pipeline, "set_scene_cache_bytes", None)
    if setter is not None:
        setter(nbytes)


def worker_main(conn: Connection, options: WorkerOptions) -> None:
    # Ctrl-C (and systemd's SIGTERM) reach the whole process group; the parent decides when
    # workers stop: it sends None, or its death closes the pipe. SIGKILL still works.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    capture_stderr("render-worker")  # Mesa, libpng, numpy print to fd 2 themselves
    try:
        from renderer.gltf.model import GltfError
        from renderer.pipeline import SceneNotFound, render_request, warm_scene
        from renderer.render.gl_context import renderer_string
        from renderer.request import GltfRef, RenderRequest

        renderer = renderer_string()
        _configure_scene_cache(options.scene_cache_bytes)
        from renderer.images import ImageError
        from renderer.pipeline import ImageNotFound, set_image_cache_bytes

        set_image_cache_bytes(options.image_cache_bytes)
        render_request(RenderRequest(size=2))  # compile shaders now, not on the first request
    except Exception as exc:  # GLUnavailable, a missing driver, a broken install
        conn.send(("failed", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", renderer, os.getpid()))
    while True:
        try:
            req = conn.recv()
        except (EOFError, OSError):
            return  # the parent went away
        if req is None:
            return
        if isinstance(req, WarmScene):
            try:
                ref = GltfRef(id=req.scene_id, scene=req.scene)
                conn.send(("warmed", warm_scene(ref, options.scene_source)))
            except SceneNotFound as exc:
                conn.send(("refused", "scene.gltf", exc.message))
            except GltfError as exc:
                conn.send(("refused", f"scene.gltf: {exc.path}", exc.message))
            except Exception as exc:
                conn.send(("error", f"{type(exc).__name__}: {exc}"))
            continue
        try:
            # A summary (a big body) is parsed here; the scene store serves scene.gltf.
            result = render_request(req.full(), options.scene_source, options.image_source)
        except ImageNotFound as exc:
            conn.send(("refused", "scene.background.image", exc.message))
            continue
        except ImageError as exc:
            conn.send(("refused", "scene.background.image", exc.message))
            continue
        except SceneNotFound as exc:
            conn.send(("refused", "scene.gltf", exc.message))
            continue
        except GltfError as exc:
            conn.send(("refused", f"scene.gltf: {exc.path}", exc.message))
            continue
        except Exception as exc:
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
            continue
        conn.send(("ok", result.render_ms, result.encode_ms, result.scene_cache))
        conn.send_bytes(result.data)
