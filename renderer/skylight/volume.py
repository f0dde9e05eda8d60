"""The irradiance volume: SH9 irradiance on a coarse grid around the probe, so that a surface
is lit by what its own place sees, not by what the probe sees (issue 19).

Built on the CPU from two cubes taken at the probe: an environment (its radiance) and the
sky mask's distances (alpha 2 + distance to the surface, 1 where the probe sees the sky,
shaders.BLACK_FS). For every grid point and direction a ray is marched through the probe's
distance cube, screen-space style: the first step behind a surface the probe sees is a hit,
and its radiance is the probe's texel there; a ray that reaches past the scene's extent
without a hit sees the environment in its own direction (the sky, at infinity). So the
floor of a room sees the ceiling and the walls from the floor, and a point near an object
loses the sky behind it (local occlusion). A grid point the probe cannot see (inside an
object, behind a wall) takes the probe's own irradiance. What the probe does not see cannot
light anything: a surface counts as solid for two steps behind it (a ray passes behind a
sphere to the sky, a wall stops it), and what lies behind it in the probe's view is its
front.

The grid spans the points the probe sees within twice their median distance (all of a
closed room, the near ground outdoors), at most VOLUME_CELLS cells along its longest side;
the shader clamps a position outside it to the nearest point. Hand-written: no maintained
package marches rays through a cube of distances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import direction_to_face, face_directions
from ..ibl.sh import sh_basis, texel_solid_angles

VOLUME_CELLS = 8  # grid points along the volume's longest side
RAY_FACE = 6  # a grid point's rays: the texel centres of a cube of this face size
RAY_STEPS = 12  # steps of a ray to the scene's extent (the last one just beyond it)
THICKNESS = 0.15  # of the distance from the probe: how deep a surface it sees is solid
_SKY = 1.5  # alpha under this: the probe sees the sky there


@dataclass(frozen=True)
class Volume:
    """(nx, ny, nz, 9, 3) radiance SH9 per grid point, and the grid's first and last point."""

    sh: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @property
    def bias(self) -> float:
        """How far along its normal a surface reads the volume: a quarter cell, off the
        surface into the space it faces (the points behind it are filled in, _fill)."""
        dims = np.array(self.sh.shape[:3]) - 1
        return float(0.25 * ((self.hi - self.lo) / np.maximum(dims, 1)).max())


def _lookup(cube: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Nearest texel of a seam-"none" (6, n, n, ...) cube in directions d (..., 3)."""
    n = cube.shape[1]
    face, sc, tc = direction_to_face(d)
    col = np.clip(((sc + 1.0) * 0.5 * n).astype(np.int64), 0, n - 1)
    row = np.clip(((tc + 1.0) * 0.5 * n).astype(np.int64), 0, n - 1)
    return cube[face, row, col]


def _grid(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, tuple[int, int, int]]:
    ext = np.maximum(hi - lo, 1e-6)
    step = ext.max() / (VOLUME_CELLS - 1)
    dims = tuple(int(max(2, min(VOLUME_CELLS, round(e / step) + 1))) for e in ext)
    axes = [np.linspace(lo[i], hi[i], dims[i]) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    return pts.reshape(-1, 3), (dims[0], dims[1], dims[2])


def irradiance_volume(
    env: np.ndarray, alpha: np.ndarray, probe: np.ndarray, probe_sh: np.ndarray
) -> Volume | None:
    """The volume of `env` ((6, n, n, >=3) linear radiance at `probe`) with the sky mask's
    alpha (6, n, n); None when the probe sees no surface (nothing to place a grid on)."""
    n = env.shape[1]
    probe = np.asarray(probe, dtype=np.float64)
    dirs = face_directions(n, "none")
    surf = alpha >= _SKY
    if not surf.any():
        return None
    dist = np.where(surf, alpha - 2.0, np.inf)
    pts = probe + dirs[surf] * dist[surf][:, None]
    reach = 2.0 * float(np.median(dist[surf]))
    near = pts[dist[surf] <= reach]
    lo = np.minimum(near.min(axis=0), probe)  # the probe's side of what it sees, too
    hi = np.maximum(near.max(axis=0), probe)
    inset = 0.02 * (hi - lo)  # off the bounding walls themselves
    lo, hi = lo + inset, hi - inset
    ext_lo, ext_hi = pts.min(axis=0), pts.max(axis=0)  # the scene's extent, as seen
    grid, dims = _grid(lo, hi)
    rgb = env[..., :3].astype(np.float64)

    rays = face_directions(RAY_FACE, "none").reshape(-1, 3)
    weight = np.broadcast_to(texel_solid_angles(RAY_FACE)[None], (6, RAY_FACE, RAY_FACE))
    basis = sh_basis(rays) * weight.reshape(-1)[:, None]  # (D, 9)
    # distance from each grid point to the extent's box along each ray
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / rays
        t1 = (ext_lo[None, None] - grid[:, None]) * inv[None]
        t2 = (ext_hi[None, None] - grid[:, None]) * inv[None]
    t_exit = np.nan_to_num(np.maximum(t1, t2), nan=np.inf, posinf=np.inf).min(axis=-1)
    t_exit = np.clip(t_exit, 1e-3, None) * 1.05  # (G, D), just beyond the extent
    frac = (np.arange(RAY_STEPS) + 1.0) / RAY_STEPS
    x = grid[:, None, None] + (t_exit[..., None, None] * frac[:, None]) * rays[None, :, None]
    u = x - probe
    r = np.linalg.norm(u, axis=-1)
    u = u / np.maximum(r, 1e-9)[..., None]
    # a hit: on or just behind what the probe sees (within two steps: objects have a
    # thickness, so a ray may pass behind a sphere to the sky, but not through a wall)
    seen_r = _lookup(dist, u)
    thick = np.maximum((2.0 * t_exit / RAY_STEPS)[..., None], THICKNESS * seen_r)
    hit = (r >= seen_r * 0.98) & (r <= seen_r + thick)
    first = hit.argmax(axis=-1)  # (G, D)
    any_hit = hit.any(axis=-1)
    u_hit = np.take_along_axis(u, first[..., None, None], axis=2)[:, :, 0]
    radiance = np.where(
        any_hit[..., None], _lookup(rgb, u_hit), _lookup(rgb, rays)[None]
    )  # (G, D, 3)
    sh = np.einsum("dk,gdc->gkc", basis, radiance)
    g_dir = grid - probe
    g_r = np.linalg.norm(g_dir, axis=-1)
    seen = g_r <= _lookup(dist, g_dir / np.maximum(g_r, 1e-9)[:, None]) * 0.98
    sh = _fill(sh.reshape(*dims, 9, 3), seen.reshape(dims), probe_sh)
    return Volume(sh, grid[0], grid[-1])


def _fill(sh: np.ndarray, seen: np.ndarray, probe_sh: np.ndarray) -> np.ndarray:
    """Points the probe cannot see take the mean of their seen neighbours (so that a floor
    next to a box is not lit by the box's inside), ring by ring; the probe's SH9 if none."""
    sh, seen = sh.copy(), seen.copy()
    for _ in range(max(sh.shape[:3])):
        if seen.all():
            break
        acc = np.zeros_like(sh)
        count = np.zeros(seen.shape)
        pad = np.pad(sh * seen[..., None, None], [(1, 1)] * 3 + [(0, 0)] * 2)
        pad_seen = np.pad(seen.astype(np.float64), 1)
        nx, ny, nz = seen.shape
        for dx in (0, 1, 2):
            for dy in (0, 1, 2):
                for dz in (0, 1, 2):
                    acc += pad[dx : dx + nx, dy : dy + ny, dz : dz + nz]
                    count += pad_seen[dx : dx + nx, dy : dy + ny, dz : dz + nz]
        grow = ~seen & (count > 0)
        sh[grow] = acc[grow] / count[grow][:, None, None]
        seen |= grow
    sh[~seen] = probe_sh
    return sh
