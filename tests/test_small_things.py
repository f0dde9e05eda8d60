"""Issue 13, items 10 and 13: what a new user reads and sees (README, .gitignore, bench)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from pydantic import ValidationError

from app.settings import ServiceSettings
from bench.__main__ import SECTIONS

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_readme_states_the_api_key_minimum_that_settings_enforce() -> None:
    ServiceSettings(api_keys=["k" * 8])
    with pytest.raises(ValidationError):
        ServiceSettings(api_keys=["k" * 7])
    assert "each at least 8 characters" in README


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
