"""GL sampler objects with glTF's wrap modes and filters.

Hand-written with ctypes because moderngl's Sampler only knows repeat on/off, not
MIRRORED_REPEAT, and keeps its GL name private: four core GL 3.3 entry points, looked up
through the same loader the context came from (EGL by default).
"""

from __future__ import annotations

import ctypes
import os
from functools import lru_cache
from typing import Any

from ..gltf.model import Sampler

GL_TEXTURE_MAG_FILTER, GL_TEXTURE_MIN_FILTER = 0x2800, 0x2801
GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T = 0x2802, 0x2803

_uint = ctypes.c_uint


@lru_cache(maxsize=1)
def _gl() -> dict[str, Any]:
    if os.environ.get("CUBEPROBE_GL_BACKEND", "egl") == "egl":
        lib = ctypes.CDLL("libEGL.so.1")
        lookup = lib.eglGetProcAddress
    else:
        lib = ctypes.CDLL("libGL.so.1")
        lookup = lib.glXGetProcAddressARB
    lookup.restype, lookup.argtypes = ctypes.c_void_p, [ctypes.c_char_p]

    def fn(name: str, *args: Any) -> Any:
        addr = lookup(name.encode())
        if not addr:
            raise RuntimeError(f"OpenGL entry point {name} is missing")
        return ctypes.CFUNCTYPE(None, *args)(addr)

    return {
        "gen": fn("glGenSamplers", ctypes.c_int, ctypes.POINTER(_uint)),
        "delete": fn("glDeleteSamplers", ctypes.c_int, ctypes.POINTER(_uint)),
        "param": fn("glSamplerParameteri", _uint, _uint, ctypes.c_int),
        "bind": fn("glBindSampler", _uint, _uint),
    }


class GLSampler:
    """One sampler object; `use(unit)` binds it, `unbind(unit)` restores the texture's own."""

    def __init__(self, sampler: Sampler) -> None:
        gl = _gl()
        name = _uint(0)
        gl["gen"](1, ctypes.byref(name))
        self.name = name.value
        for pname, value in (
            (GL_TEXTURE_MIN_FILTER, sampler.min_filter),
            (GL_TEXTURE_MAG_FILTER, sampler.mag_filter),
            (GL_TEXTURE_WRAP_S, sampler.wrap_s),
            (GL_TEXTURE_WRAP_T, sampler.wrap_t),
        ):
            gl["param"](self.name, pname, value)

    def use(self, unit: int) -> None:
        _gl()["bind"](unit, self.name)

    @staticmethod
    def unbind(unit: int) -> None:
        _gl()["bind"](unit, 0)

    def release(self) -> None:
        if self.name:
            _gl()["delete"](1, ctypes.byref(_uint(self.name)))
            self.name = 0
