"""`cubeprobe batch --local`: the same batch, validated the same way, rendered in this
process with renderer.pipeline, written in the same OUTDIR layout as the server's archive."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from renderer.limits import RenderLimits, default_limits

from .expand import expand
from .manifest import (
    MANIFEST_NAME,
    SH_PROBES_NAME,
    manifest_bytes,
    manifest_entry,
    member_name,
    sh_probe,
    sh_probes_bytes,
)
from .outdir import write_file
from .progress import BatchProgress
from .settings import BatchSettings


@dataclass(frozen=True)
class LocalResult:
    total: int
    done: int
    failed: int

    @property
    def status(self) -> str:
        return "failed" if self.failed else "done"


def run_local(
    data: Any,
    outdir: Path,
    on_progress: Callable[[BatchProgress], None] | None = None,
    limits: RenderLimits | None = None,
    settings: BatchSettings | None = None,
    scenes: Any = None,
) -> LocalResult:
    """Validate (ValidationError / BatchOutputTooLarge as the server), render every item in
    index order, write each file as it is done and manifest.json last. `scenes` is the
    SceneSource for a scene.gltf (renderer.scenefile.MemorySceneSource); a file it refuses
    is a GltfError before anything is written."""
    from renderer.pipeline import render_request  # GL only once there is work

    settings = settings or BatchSettings()
    batch = expand(
        data, limits or default_limits(), settings.batch_max_items, settings.batch_max_output_bytes
    )
    outdir.mkdir(parents=True, exist_ok=True)
    total = len(batch.items)
    probes: list[dict[str, Any]] = []
    missing: list[dict[str, Any]] = []
    sh_probes: list[dict[str, Any]] = []

    def report(event: str, item: dict[str, Any] | None) -> None:
        if on_progress is not None:
            status = "running" if event == "progress" else ("failed" if missing else "done")
            on_progress(
                BatchProgress(
                    event, status, total, len(probes), len(missing), 0, 0, event == "end", item
                )
            )

    from renderer.gltf.model import GltfError

    ref = batch.scene_model.gltf
    if ref is not None and (scenes is None or ref.id not in getattr(scenes, "files", {})):
        raise ValueError("scene.gltf: give the file's path (an id needs --server)")

    def render(req: Any) -> Any:
        return render_request(req, scenes) if ref is not None else render_request(req)

    report("progress", None)
    for item in batch.items:
        try:
            result = render(batch.request(item))
        except GltfError:
            raise  # the scene file is refused: every item would fail the same way
        except Exception as exc:  # one bad item must not lose the others
            error = f"render-failed: {type(exc).__name__}: {exc}"
            missing.append(
                {"index": item.index, "name": item.name, "status": "failed", "error": error}
            )
            report("progress", {"index": item.index, "name": item.name, "status": "failed"})
            continue
        ext = str(item.meta["extension"])
        write_file(outdir, member_name(item.index, item.name, ext), result.data)
        probes.append(manifest_entry(item.index, item.name, item.key, item.meta, len(result.data)))
        if (sh := sh_probe(probes[-1], result.data)) is not None:
            sh_probes.append(sh)
        report("progress", {"index": item.index, "name": item.name, "status": "done"})
    if sh_probes:
        write_file(outdir, SH_PROBES_NAME, sh_probes_bytes(sh_probes))
    write_file(outdir, MANIFEST_NAME, manifest_bytes(total, probes, missing))
    report("end", None)
    return LocalResult(total, len(probes), len(missing))
