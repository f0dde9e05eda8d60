"""Issue 13, items 10 and 13: what a new user reads and sees (README, the manual, .gitignore,
bench)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from pydantic import ValidationError

from app.settings import ServiceSettings
from bench.__main__ import SECTIONS

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
SERVICE_DOCS = (ROOT / "docs" / "service.md").read_text()


def test_manual_states_the_api_key_minimum_that_settings_enforce() -> None:
    ServiceSettings(api_keys=["k" * 8])
    with pytest.raises(ValidationError):
        ServiceSettings(api_keys=["k" * 7])
    assert "each at least 8 characters" in SERVICE_DOCS


def test_quick_start_says_to_wait_for_readyz() -> None:
    quick_start = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    assert "/readyz" in quick_start


def test_make_demo_output_is_ignored_by_git() -> None:
    ignored = subprocess.run(
        ["git", "check-ignore", "-q", "demo.png"], cwd=ROOT, check=False
    ).returncode
    assert ignored == 0


def test_bench_sections_say_what_they_measure() -> None:
    for title, _ in SECTIONS:
        assert "issue" not in title.lower() and ":" in title, title


def _packages(name: str) -> set[str]:
    lines = (ROOT / name).read_text().splitlines()
    return {line.strip() for line in lines if line.strip() and not line.startswith("#")}


def test_make_serve_installs_what_a_bare_debian_lacks() -> None:
    # Found by tools/fresh-debian.sh on a debootstrapped minbase: pip compiles meshoptimizer
    # (source only on PyPI), and the quick start's /readyz wait and examples are curl commands.
    serve = _packages("system-packages.txt")
    assert {"g++", "python3-dev", "python3-venv", "curl"} <= serve
    assert "meshoptimizer" in (ROOT / "pyproject.toml").read_text()
    quick_start = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    assert "curl -fsS http://127.0.0.1:8000/readyz" in quick_start
    assert "tools/fresh-debian.sh" in quick_start and (ROOT / "tools/fresh-debian.sh").exists()


def test_readme_request_example_is_a_valid_request() -> None:
    import json
    import re

    from renderer.validate import validate_request

    section = README.split("## One request", 1)[1].split("\n## ", 1)[0]
    body = re.search(r"-d '(\{.*?\})' http://127\.0\.0\.1:8000/cubemap", section, re.S)
    assert body, "the README's one request is a curl POST to /cubemap"
    req = validate_request(json.loads(body.group(1)))
    assert req.size == 128 and req.layout == "cross-horizontal"


def test_readme_picture_is_the_committed_demo_cross() -> None:
    picture = ROOT / "docs" / "images" / "demo-cross.png"
    assert "](docs/images/demo-cross.png)" in README
    data = picture.read_bytes()
    assert data.startswith(b"\x89PNG") and len(data) < 64 * 1024  # kept small
