"""The manual builds with `mkdocs build --strict`: no broken link or anchor, no page left out of
the nav, no warning of any kind; and README.md's links into it (outside MkDocs' view) resolve."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import yaml
from markdown.extensions.toc import slugify

ROOT = Path(__file__).resolve().parents[1]
MKDOCS = Path(sys.executable).with_name("mkdocs")


def _mkdocs() -> str:
    found = str(MKDOCS) if MKDOCS.exists() else shutil.which("mkdocs")
    assert found, "mkdocs is missing: run `make test-deps` (the test extra pulls in `docs`)"
    return found


def _config() -> dict:
    class Loader(yaml.SafeLoader):
        pass

    Loader.add_multi_constructor("!", lambda loader, suffix, node: None)  # mkdocs' own tags
    return yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=Loader)  # noqa: S506


def test_mkdocs_build_strict_has_no_warning(tmp_path: Path) -> None:
    run = subprocess.run(
        [_mkdocs(), "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    output = run.stdout + run.stderr
    assert run.returncode == 0, output
    assert "WARNING" not in output, output
    assert (tmp_path / "site" / "index.html").exists()
    # Offline: no page loads a script or a stylesheet from elsewhere.
    for page in (tmp_path / "site").glob("*.html"):
        remote = re.findall(r'<(?:script|link)[^>]*(?:src|href)="(?:https?:)?//', page.read_text())
        assert not remote, page.name


def test_link_and_nav_validation_stay_on() -> None:
    """--strict fails only on warnings: each check must stay at `warn` for it to count."""
    validation = _config()["validation"]
    assert validation["links"] == {
        "not_found": "warn",
        "anchors": "warn",
        "absolute_links": "warn",
        "unrecognized_links": "warn",
    }
    assert validation["nav"]["omitted_files"] == "warn"
    assert validation["nav"]["not_found"] == "warn"


def test_the_theme_needs_no_package_and_no_network() -> None:
    theme = _config()["theme"]
    assert theme["name"] in {"mkdocs", "readthedocs"}, theme  # built into mkdocs
    assert theme.get("highlightjs") is False  # the mkdocs theme would fetch highlight.js


def _anchors(page: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    headings = re.findall(r"^#{1,6} (.+?)\s*$", text, re.M)
    return {slugify(re.sub(r"`([^`]*)`", r"\1", h), "-") for h in headings}


def test_readme_links_into_the_manual_resolve() -> None:
    readme = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)\s]+)\)", readme)
    local = [link for link in links if not re.match(r"[a-z]+:", link)]
    assert any(link.startswith("docs/") for link in local), "README links into docs/"
    for link in local:
        path, _, anchor = link.partition("#")
        target = ROOT / path
        assert target.exists(), link
        if anchor:
            assert anchor in _anchors(target), link


def test_readme_stays_a_front_door() -> None:
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250
