"""One headless OpenGL context per process (EGL), created on first use and reused."""

from __future__ import annotations

import os
import threading

import moderngl

_lock = threading.Lock()
_ctx: moderngl.Context | None = None


class GLUnavailable(RuntimeError):
    """No usable OpenGL 3.3 context could be created."""


def get_context() -> moderngl.Context:
    global _ctx
    with _lock:
        if _ctx is None:
            backend = os.environ.get("CUBEPROBE_GL_BACKEND", "egl")
            # glcontext's EGL loader asks for libGL.so / libEGL.so by default, the -dev
            # packages' symlinks; name the run-time sonames (Debian's libgl1, libegl1).
            libs = {"libgl": "libGL.so.1", "libegl": "libEGL.so.1"} if backend == "egl" else {}
            try:
                _ctx = moderngl.create_standalone_context(
                    require=330,
                    backend=backend,  # type: ignore[arg-type]  # the stub types **settings wrongly
                    **libs,  # type: ignore[arg-type]
                )
            except Exception as exc:  # moderngl raises plain Exception subclasses
                raise GLUnavailable(f"cannot create an OpenGL context ({backend}): {exc}") from exc
        return _ctx


def renderer_string() -> str:
    info = get_context().info
    return f"{info['GL_RENDERER']} ({info['GL_VERSION']})"


def max_texture_size() -> int:
    return int(get_context().info["GL_MAX_TEXTURE_SIZE"])
