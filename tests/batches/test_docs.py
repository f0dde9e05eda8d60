"""The manual's Batches page lists every batch setting and error; bad settings stop start-up."""

from __future__ import annotations

import os
import subprocess

from app.batches.settings import BatchSettings
from app.http.errors import ERROR_TABLE
from tests.service.conftest import CUBEPROBE, ROOT

SECTION = (ROOT / "docs" / "batches.md").read_text()


def test_manual_lists_every_batch_setting_and_error() -> None:
    for name in BatchSettings.model_fields:
        assert f"`CUBEPROBE_{name.upper()}`" in SECTION, name
    for rule in ERROR_TABLE:
        if rule.slug.startswith("batch-"):
            assert f"| {rule.status} | `{rule.slug}`" in SECTION, rule.slug


def test_a_bad_batch_setting_stops_start_up_naming_it() -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    env["CUBEPROBE_BATCH_MAX_ITEMS"] = "0"
    run = subprocess.run(
        [CUBEPROBE, "serve", "--port", "1"], env=env, capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 2
    assert "invalid setting CUBEPROBE_BATCH_MAX_ITEMS" in run.stderr
