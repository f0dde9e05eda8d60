"""The irradiance volume: SH9 irradiance on a coarse grid around the probe, so that a surface
is lit by what its own place sees, not by what the probe sees (issue 19).

Built from two cubes taken at the probe: an environment (its radiance) and the sky mask's
distances (alpha 2 + distance to the surface, 1 where the probe sees the sky,
shaders.BLACK_FS). For every grid point and direction a ray is marched through the probe's
distance cube, screen-space style, on the GPU (march.py): the first step behind a surface
the probe sees is a hit, and its radiance is the probe's texel there; a ray that reaches
past the scene's extent without a hit sees the environment in its own direction (the sky,
at infinity). So the floor of a room sees the ceiling and the walls from the floor, and a
point near an object loses the sky behind it (local occlusion). A grid point the probe
cannot see (inside an object, behind a wall) takes its seen neighbours' mean (_fill). What
the probe does not see cannot light anything: a surface counts as solid for two steps
behind it (a ray passes behind a sphere to the sky, a wall stops it), and what lies behind
it in the probe's view is its front.

The march depends on the sky mask alone (`Sight`), so every bounce at the same position
reuses it and pays one gather and one SH projection. The grid spans the points the probe
sees within twice their median distance (all of a closed room, the near ground outdoors),
at most VOLUME_CELLS cells along its longest side; the shader clamps a position outside it
to the nearest point. Hand-written: no maintained package marches rays through a cube of
distances.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from ..conventions import direction_to_face, face_directions
from ..ibl.sh import sh_basis, texel_solid_angles
from .march import march

if TYPE_CHECKING:
    import moderngl

VOLUME_CELLS = 8  # grid points along the volume's longest side
RAY_FACE = 6  # a grid point's rays: the texel centres of a cube of this face size
RAY_STEPS = 6  # steps of a ray to the scene's extent (the last one just beyond it; 12 cost
# twice the march for no gain against Mitsuba: tests/lighting/test_mitsuba_sky_bounce.py)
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


@dataclass(frozen=True)
class Sight:
    """What the rays of a position's grid see: per (grid point, ray) the flat texel of the
    probe's cube it first hits, -1 for the sky; which points the probe sees; the grid."""

    hit: np.ndarray  # (G, D) int64
    seen: np.ndarray  # (nx, ny, nz) bool
    lo: np.ndarray
    hi: np.ndarray


def _lookup(cube: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Nearest texel of a seam-"none" (6, n, n, ...) cube in directions d (..., 3)."""
    n = cube.shape[1]
    face, sc, tc = direction_to_face(d)
    col = np.clip(((sc + 1.0) * 0.5 * n).astype(np.int64), 0, n - 1)
    row = np.clip(((tc + 1.0) * 0.5 * n).astype(np.int64), 0, n - 1)
    return cube[face, row, col]


def _texels(n: int, d: np.ndarray) -> np.ndarray:
    """Flat index (face * n * n + row * n + col) of _lookup's texel in directions d."""
    return _lookup(np.arange(6 * n * n).reshape(6, n, n), d)


def _grid(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, tuple[int, int, int]]:
    ext = np.maximum(hi - lo, 1e-6)
    step = ext.max() / (VOLUME_CELLS - 1)
    dims = tuple(int(max(2, min(VOLUME_CELLS, round(e / step) + 1))) for e in ext)
    axes = [np.linspace(lo[i], hi[i], dims[i]) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    return pts.reshape(-1, 3), (dims[0], dims[1], dims[2])


@lru_cache(maxsize=1)
def _rays() -> tuple[np.ndarray, np.ndarray]:
    """A grid point's ray directions (D, 3) and their SH9 basis times solid angle (D, 9)."""
    rays = face_directions(RAY_FACE, "none").reshape(-1, 3)
    weight = np.broadcast_to(texel_solid_angles(RAY_FACE)[None], (6, RAY_FACE, RAY_FACE))
    basis = sh_basis(rays) * weight.reshape(-1)[:, None]
    rays.flags.writeable = basis.flags.writeable = False  # shared by every call
    return rays, basis


def sight(ctx: moderngl.Context, alpha: np.ndarray, probe: np.ndarray) -> Sight | None:
    """The grid and its rays' hits from the sky mask's alpha (6, n, n) at `probe`; None
    when the probe sees no surface (nothing to place a grid on)."""
    probe = np.asarray(probe, dtype=np.float64)
    dirs = face_directions(alpha.shape[1], "none")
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
    extent = (pts.min(axis=0), pts.max(axis=0))  # the scene's extent, as seen
    grid, dims = _grid(lo, hi)
    g_dir = grid - probe
    g_r = np.linalg.norm(g_dir, axis=-1)
    seen = g_r <= _lookup(dist, g_dir / np.maximum(g_r, 1e-9)[:, None]) * 0.98
    rays = _rays()[0]
    hit = np.full((len(grid), len(rays)), -1, dtype=np.int64)
    if seen.any():  # only seen points: _fill replaces the others
        hit[seen] = march(ctx, dist, grid[seen], rays, probe, extent, RAY_STEPS, THICKNESS)
    return Sight(hit, seen.reshape(dims), grid[0], grid[-1])


def irradiance_volume(env: np.ndarray, at: Sight, probe_sh: np.ndarray) -> Volume:
    """The volume of `env` ((6, n, n, >=3) linear radiance at the position of `at`)."""
    rgb = env[..., :3].astype(np.float64)
    rays, basis = _rays()
    sky = _texels(rgb.shape[1], rays)  # a ray that hits nothing sees the sky in its direction
    texel = np.where(at.hit >= 0, at.hit, sky[None])  # (G, D)
    radiance = np.take(rgb.reshape(-1, 3), texel.T, axis=0).reshape(len(rays), -1)  # (D, G*3)
    # einsum over contiguous rows, not matmul: OpenBLAS's threads alone cost 30 ms on a busy
    # machine, this 1 ms
    sh = np.einsum("dk,dx->kx", basis, radiance).reshape(9, -1, 3).transpose(1, 0, 2)
    sh = _fill(sh.reshape(*at.seen.shape, 9, 3), at.seen, probe_sh)
    return Volume(sh, at.lo, at.hi)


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
