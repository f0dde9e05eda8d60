"""Issue 2, check 5: the same request gives byte-identical output in two processes."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import pytest

from tests.scenes import edge_scene

SCRIPT = """
import hashlib, json, sys
from renderer.pipeline import render_request
from renderer.validate import validate_request
for line in sys.stdin:
    print(hashlib.sha256(render_request(validate_request(json.loads(line))).data).hexdigest())
"""

REQUESTS = [
    {"size": 48, "scene": edge_scene()},
    {"size": 48, "samples": 4, "layout": "equirect", "scene": edge_scene()},
    {"size": 48, "samples": 8, "layout": "faces", "scene": edge_scene()},
    {
        "size": 48,
        "format": "ktx2",
        "mipmaps": True,
        "supercompression": "zstd",
        "scene": edge_scene(),
    },
    {"size": 48, "format": "ktx2", "pixel": "rgba16f", "mipmaps": True, "scene": edge_scene()},
]


def digests() -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        capture_output=True,
        text=True,
        input="\n".join(json.dumps(r) for r in REQUESTS),
        timeout=300,
        check=True,
    )
    return proc.stdout.split()


@pytest.mark.timeout(600)
def test_two_processes_agree() -> None:
    first, second = digests(), digests()
    assert len(first) == len(REQUESTS)
    assert first == second
    assert len(set(first)) == len(REQUESTS)


def test_same_process_repeats() -> None:
    from renderer.pipeline import render_request
    from renderer.validate import validate_request

    req = validate_request(REQUESTS[1])
    a, b = (hashlib.sha256(render_request(req).data).digest() for _ in range(2))
    assert a == b
