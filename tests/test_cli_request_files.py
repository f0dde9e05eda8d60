"""Issue 13, item 14: `cubeprobe render FILE` tells a request from a scene by its top-level
keys, and says clearly when a file is neither."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from renderer.cli import main

KTX2_MAGIC = b"\xabKTX 20\xbb\r\n\x1a\n"


def _run(tmp_path: Path, content: object, out: str = "out.ktx2") -> tuple[int, Path]:
    src = tmp_path / "in.json"
    src.write_text(json.dumps(content))
    target = tmp_path / out
    return main(["render", str(src), "-o", str(target)]), target


def test_request_fields_without_a_scene_are_a_request(tmp_path: Path) -> None:
    code, out = _run(tmp_path, {"size": 16, "format": "ktx2"})
    assert code == 0
    data = out.read_bytes()
    assert data.startswith(KTX2_MAGIC)
    assert int.from_bytes(data[20:24], "little") == 16  # pixelWidth: the file's size was used


def test_a_bare_scene_is_still_a_scene(tmp_path: Path) -> None:
    code, out = _run(tmp_path, {"background": {"type": "color", "color": [1, 0, 0]}})
    assert code == 0 and out.read_bytes().startswith(KTX2_MAGIC)


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ({"size": 16, "objects": []}, ["neither a request nor a scene", 'under "scene"']),
        ({"sise": 16}, ["neither a request nor a scene", "unknown top-level field(s) sise"]),
        ([1, 2], ["must hold a JSON object"]),
    ],
)
def test_neither_gets_a_clear_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: object, words: list[str]
) -> None:
    code, out = _run(tmp_path, content)
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    for word in words:
        assert word in err, err
    assert "Extra inputs" not in err
