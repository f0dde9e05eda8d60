"""The archive's layout: member names and manifest.json, shared by the server's archive and
`cubeprobe batch --local`, so both produce the same OUTDIR byte for byte.

Nothing here depends on the server (no batch id, no URLs, no times): the manifest is a
function of the batch's requests and the rendered bytes only.
"""

from __future__ import annotations

import json
import re
from typing import Any

from renderer.conventions import CONVENTIONS_VERSION, level_sizes, lookup_scale
from renderer.request import RenderRequest

MANIFEST_NAME = "manifest.json"
SH_PROBES_NAME = "probes.json"  # batches with format "sh": the light-probe group
SH_PROBES_FORMAT = "cubeprobe-sh-probes/1"
MANIFEST_FORMAT = "cubeprobe-batch-manifest/1"
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
LOOKUP_CORRECTION = (
    "seam 'fov': scale the two minor components of a lookup vector by lookup_scale "
    "((N_L - 1) / N_L at mip level L of size N_L, see level_lookup_scales); seam 'none': 1"
)


def member_name(index: int, name: str | None, extension: str) -> str:
    """`00007-hall.png`, or `00007.png` for a probe without a name; index order sorts."""
    return f"{index:05d}-{name}.{extension}" if name else f"{index:05d}.{extension}"


def item_meta(req: RenderRequest, cell: tuple[int, int, int] | None = None) -> dict[str, Any]:
    """What an engine importer needs about one probe, derived from its request alone."""
    chain = req.mipmaps or req.filter == "ggx"
    levels = level_sizes(req.size, chain) if req.format in ("ktx2", "dds") else [req.size]
    return {
        "position": [float(c) for c in req.position],
        "cell": list(cell) if cell is not None else None,
        "size": req.size,
        "format": req.format,
        "layout": req.layout if req.format == "png" else None,
        "pixel": req.pixel,
        "mipmaps": req.mipmaps,
        "supercompression": req.supercompression,
        "media_type": req.media_type,
        "extension": req.extension,
        "seam": req.seam,
        "filter": req.filter,
        "levels": levels,
        "lookup_scale": lookup_scale(req.size, req.seam),
        "level_lookup_scales": [lookup_scale(n, req.seam) for n in levels],
        "conventions": CONVENTIONS_VERSION,
    }


def manifest_entry(
    index: int, name: str | None, key: str, meta: dict[str, Any], size_bytes: int
) -> dict[str, Any]:
    return {
        "index": index,
        "name": name,
        "file": member_name(index, name, str(meta["extension"])),
        "key": key,
        "bytes": size_bytes,
        **meta,
    }


def manifest_bytes(
    total: int, probes: list[dict[str, Any]], missing: list[dict[str, Any]]
) -> bytes:
    """probes: manifest_entry() of every file present, index order; missing: {index, name,
    status, error} of the items without a file (failed, cancelled, unfinished)."""
    doc = {
        "format": MANIFEST_FORMAT,
        "conventions": CONVENTIONS_VERSION,
        "lookup_correction": LOOKUP_CORRECTION,
        "total": total,
        "count": len(probes),
        "probes": probes,
        "missing": missing,
    }
    return (json.dumps(doc, indent=2, ensure_ascii=False) + "\n").encode()


def sh_probe(entry: dict[str, Any], data: bytes) -> dict[str, Any] | None:
    """One probes.json entry from a manifest entry and its SH document (None for others)."""
    if entry.get("format") != "sh":
        return None
    doc = json.loads(data)
    return {
        "index": entry["index"],
        "name": entry["name"],
        "position": entry["position"],
        "cell": entry["cell"],
        "coefficients": doc["coefficients"],
    }


def sh_probes_bytes(probes: list[dict[str, Any]]) -> bytes:
    """probes.json: every SH probe in index (= grid) order, x fastest, then y, then z."""
    doc = {
        "format": SH_PROBES_FORMAT,
        "basis": "three.js SphericalHarmonics3",
        "quantity": "radiance: coefficient i = integral of L(w) Y_i(w) dw",
        "space": "world, +Y up",
        "conventions": CONVENTIONS_VERSION,
        "count": len(probes),
        "probes": probes,
    }
    return (json.dumps(doc, indent=1) + "\n").encode()
