"""What one face render draws: the request's own objects (culled, then two-sided) and the
glTF scene."""

from __future__ import annotations

from dataclasses import dataclass

import moderngl

from .gltf_draw import GltfDraw

VERTEX_FORMAT = ("3f 3f 3f 3f 2f", "in_pos", "in_normal", "in_color", "in_emissive", "in_rm")


@dataclass(frozen=True)
class SceneDraw:
    """The uploaded scene: closed objects seen from outside first, drawn with back faces
    culled (on llvmpipe that halves their triangle setup), then the two-sided rest."""

    vao: moderngl.VertexArray
    one_sided: int  # leading indices
    count: int  # all indices

    def draw(self, ctx: moderngl.Context) -> None:
        if self.one_sided:
            ctx.enable(moderngl.CULL_FACE)
            try:  # the context outlives this render: never leave culling on for the next
                self.vao.render(moderngl.TRIANGLES, vertices=self.one_sided)
            finally:
                ctx.disable(moderngl.CULL_FACE)
        if self.count > self.one_sided:
            rest = self.count - self.one_sided
            self.vao.render(moderngl.TRIANGLES, vertices=rest, first=self.one_sided)


@dataclass(frozen=True)
class Drawables:
    """What one render draws: the request's own objects and the glTF scene."""

    objects: SceneDraw | None
    gltf: GltfDraw | None = None
