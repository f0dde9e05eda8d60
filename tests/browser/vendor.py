"""The vendored copies under app/static/vendor/: which npm file each one comes from.

`python -m tests.browser.vendor` refreshes them from node_modules/ (after `npm install`);
test_vendor.py checks that the committed copies still match. The page loads only these
copies, so `make serve` needs no npm and the page needs no network.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NODE_MODULES = ROOT / "node_modules"
VENDOR = ROOT / "app" / "static" / "vendor"

# vendored path -> npm package file. ES modules without imports, served as .js.
FILES = {
    "ktx-parse/ktx-parse.js": "ktx-parse/dist/index.mjs",
    "ktx-parse/LICENSE.txt": "ktx-parse/LICENSE",
    "fzstd/fzstd.js": "fzstd/esm/index.mjs",
    "fzstd/LICENSE.txt": "fzstd/LICENSE",
}


def vendored_text(source: Path) -> str:
    """The file as vendored: without a sourceMappingURL comment (the map is not shipped)."""
    lines = source.read_text().splitlines(keepends=True)
    return "".join(line for line in lines if not line.startswith("//# sourceMappingURL="))


def package_version(name: str) -> str:
    import json

    return str(json.loads((NODE_MODULES / name / "package.json").read_text())["version"])


def main() -> int:
    for target, source in FILES.items():
        out = VENDOR / target
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(vendored_text(NODE_MODULES / source))
        print(f"{out.relative_to(ROOT)} <- node_modules/{source}")
    versions = {name: package_version(name) for name in ("ktx-parse", "fzstd")}
    (VENDOR / "VERSIONS.txt").write_text(
        "".join(f"{name} {version}\n" for name, version in versions.items())
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
