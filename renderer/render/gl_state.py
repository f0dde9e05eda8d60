"""Small GL helpers of the face renderer: uniform writes and sRGB-encoding writes."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, cast

import moderngl

GL_SRGB8_ALPHA8 = 0x8C43
GL_FRAMEBUFFER_SRGB = 0x8DB9


def uniform(prog: moderngl.Program, name: str) -> moderngl.Uniform:
    return cast(moderngl.Uniform, prog[name])  # Program.__getitem__ is typed as any member


def set_uniform(prog: moderngl.Program, name: str, value: Any) -> None:
    if name in prog:  # the GLSL compiler drops uniforms a program does not use
        uniform(prog, name).value = value


@contextmanager
def srgb_writes(ctx: moderngl.Context, on: bool) -> Iterator[None]:
    if on:
        ctx.enable_direct(GL_FRAMEBUFFER_SRGB)
    try:
        yield
    finally:
        if on:
            ctx.disable_direct(GL_FRAMEBUFFER_SRGB)
