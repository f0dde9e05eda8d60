"""The embedded default is untouched: without scale-out settings nothing of Celery or Redis
is imported; bad scale-out settings stop `cubeprobe serve` / `cubeprobe worker` clearly."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tests.service.conftest import CUBEPROBE


def _env(**settings: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    env.update({f"CUBEPROBE_{k.upper()}": v for k, v in settings.items()})
    return env


def test_the_default_app_imports_neither_celery_nor_redis(tmp_path: object) -> None:
    code = (
        "import sys\n"
        "from app.main import create_app\n"
        "from app.settings import ServiceSettings\n"
        f"app = create_app(ServiceSettings(workers=1, data_dir={str(tmp_path)!r}))\n"
        "print(sorted(m for m in ('celery', 'kombu', 'redis') if m in sys.modules))\n"
        "print(type(app.state.ctx.service.executor).__name__)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", code], env=_env(), capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split("\n")[:2] == ["[]", "ProcessPool"]


@pytest.mark.parametrize(
    ("command", "settings", "says"),
    [
        (["serve"], {"workers": "0"}, "CUBEPROBE_WORKERS=0 needs CUBEPROBE_BROKER_URL"),
        (["serve"], {"broker_url": "http://x"}, "CUBEPROBE_BROKER_URL"),
        (["serve"], {"shared_cache_url": "localhost"}, "CUBEPROBE_SHARED_CACHE_URL"),
        (["serve"], {"shared_cache_bytes": "0"}, "CUBEPROBE_SHARED_CACHE_BYTES"),
        (["worker"], {}, "--broker or CUBEPROBE_BROKER_URL is required"),
        (["worker", "--broker", "amqp://x"], {}, "CUBEPROBE_BROKER_URL"),
    ],
)
def test_bad_scaleout_settings_stop_with_a_clear_message(
    command: list[str], settings: dict[str, str], says: str
) -> None:
    run = subprocess.run(
        [CUBEPROBE, *command], env=_env(**settings), capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 2
    assert says in run.stderr, run.stderr
