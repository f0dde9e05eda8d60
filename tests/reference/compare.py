"""Errors of the service's faces against a reference, over the texels that see geometry:
mean relative error (per texel |ours - ref| summed over RGB over ref summed over RGB) of
the lit texels away from edges, of the edge texels (within one texel of a silhouette or a
shadow edge) separately, and the largest value ours gives where the reference is in shadow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.pipeline import render_request
from renderer.validate import validate_request
from tests.readers import levels_from_output

LIT = 1e-6  # reference radiance below this counts as unlit


def service(req: dict) -> tuple[np.ndarray, float]:
    """(6, n, n, 3) linear radiance of the service's rgba16f KTX2, and its render_ms."""
    result = render_request(validate_request(req))
    (level,) = levels_from_output("ktx2", "faces", result.data)
    return level[..., :3].astype(np.float64), float(result.render_ms)


@dataclass
class Errors:
    mre: float  # lit texels off edges
    mre_edge: float  # lit edge texels
    texels: int
    edge_texels: int
    dark_max: float  # the largest of ours where the reference is unlit, off edges
    dark_edge_max: float
    leaks: int  # unlit reference texels (off edges) where ours is above 1/255

    def row(self) -> str:
        return (
            f"{100 * self.mre:7.3f}% {100 * self.mre_edge:7.2f}% {self.texels:6d} "
            f"{self.edge_texels:5d} {self.dark_max:8.4f} {self.leaks:6d}"
        )


def relative(ours: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.abs(ours - ref).sum(-1) / np.maximum(ref.sum(-1), 1e-30)


def dilate(mask: np.ndarray) -> np.ndarray:
    """Texels of (6, n, n) with a 3x3 neighbour (within the face) in mask."""
    n = mask.shape[1]
    p = np.pad(mask, ((0, 0), (1, 1), (1, 1)))
    out = np.zeros_like(mask)
    for dj in (0, 1, 2):
        for di in (0, 1, 2):
            out |= p[:, dj : dj + n, di : di + n]
    return out


def errors(ours: np.ndarray, ref: np.ndarray, hit: np.ndarray, edge: np.ndarray) -> Errors:
    """`edge`: the lit texels' edges (silhouettes, creases, shadow edges: render.edges). An
    unlit texel is an edge texel when a neighbour is lit or sees no geometry: so a joint of
    two walls, both in shadow, is checked like any other shadowed texel."""
    hit = hit & np.isfinite(ref).all(-1)  # a path-traced reference may trace a subset only
    ref = np.nan_to_num(ref)
    lit = hit & (ref.sum(-1) > LIT)
    dark = hit & ~lit
    rel = relative(ours, ref)
    inner, rim = lit & ~edge, lit & edge
    dark_rim = dark & dilate(lit | ~hit)
    d_in, d_rim = ours.max(-1)[dark & ~dark_rim], ours.max(-1)[dark_rim]
    return Errors(
        mre=float(rel[inner].mean()) if inner.any() else 0.0,
        mre_edge=float(rel[rim].mean()) if rim.any() else 0.0,
        texels=int(inner.sum()),
        edge_texels=int(rim.sum()),
        dark_max=float(d_in.max()) if d_in.size else 0.0,
        dark_edge_max=float(d_rim.max()) if d_rim.size else 0.0,
        leaks=int((d_in > 1 / 255).sum()),
    )


def noise(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """The reference's relative standard error per texel (mean over `mask`, traced texels)
    of the average of two independent renders a and b: |a - b| / 2 estimates it, over
    their mean."""
    mask = mask & np.isfinite(a).all(-1) & np.isfinite(b).all(-1)
    m = (a + b) / 2
    rel = (np.abs(a - b).sum(-1) / 2) / np.maximum(m.sum(-1), 1e-30)
    return float(rel[mask & (m.sum(-1) > LIT)].mean()) if mask.any() else 0.0


def subset(mask: np.ndarray, count: int) -> np.ndarray:
    """At most `count` texels of mask, spread evenly over it (in face, row, column order)."""
    idx = np.flatnonzero(mask)
    if len(idx) > count:
        idx = idx[np.linspace(0, len(idx) - 1, count).round().astype(int)]
    out = np.zeros(mask.size, bool)
    out[idx] = True
    return out.reshape(mask.shape)


def per_object(values: np.ndarray, obj: np.ndarray, names: list[str]) -> dict[str, float]:
    """Sum over each object's texels of a (6, n, n, 3) quantity (RGB summed)."""
    s = np.nan_to_num(values).sum(-1)
    return {name: float(s[obj == k].sum()) for k, name in enumerate(names) if (obj == k).any()}
