"""compose.yaml, checked statically: there is no container engine here to `docker compose up`
it, and the docker CLI on this machine has no compose plugin, so Compose's validator runs
from Debian's docker-compose instead (`config` needs no engine). The rest parses the file
(merge keys and all) and checks what it says against the code: services, the settings the
app reads, `cubeprobe` subcommands, ports, volumes."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
import tomllib
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import pytest
import yaml

from app.batches.settings import BatchSettings
from app.cli import build_parser
from app.settings import ServiceSettings
from tests.service.conftest import free_port
from tests.setup_steps import need_module, need_program

ROOT = Path(__file__).resolve().parents[2]
APPS = ("api-a", "api-b", "worker")  # the services running the cubeprobe image
ENV_PREFIX = "CUBEPROBE_"


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    doc = yaml.safe_load((ROOT / "compose.yaml").read_text())
    assert isinstance(doc, dict)
    return doc


def dockerfile() -> tuple[dict[str, str], list[str], set[str]]:
    """The image's ENV values, its CMD and its ARG names, read from the Dockerfile."""
    text = (ROOT / "Dockerfile").read_text().replace("\\\n", " ")
    env: dict[str, str] = {}
    cmd: list[str] = []
    args: set[str] = set()
    for line in text.splitlines():
        word, _, rest = line.strip().partition(" ")
        if word == "ENV":
            env.update(pair.split("=", 1) for pair in rest.split())  # type: ignore[misc]
        elif word == "CMD":
            cmd = yaml.safe_load(rest)  # the exec form is a JSON list
        elif word == "ARG":
            args.add(rest.split("=", 1)[0])
    return env, cmd, args


def settings_names() -> set[str]:
    fields = {*ServiceSettings.model_fields, *BatchSettings.model_fields}
    return {ENV_PREFIX + name.upper() for name in fields}


def test_services_are_redis_two_api_replicas_and_workers(compose: dict[str, Any]) -> None:
    services = compose["services"]
    assert set(services) == {"redis", *APPS}
    for name in APPS:
        service = services[name]
        assert service["image"] == "cubeprobe:scale" and service["build"]["context"] == "."
        # started only once Redis answers its healthcheck
        assert service["depends_on"] == {"redis": {"condition": "service_healthy"}}
    assert services["redis"]["healthcheck"]["test"] == ["CMD", "redis-cli", "ping"]


def test_every_cubeprobe_variable_is_a_setting_the_app_reads(compose: dict[str, Any]) -> None:
    image_env, _, _ = dockerfile()
    known = settings_names()
    for name in APPS:
        env = {**image_env, **compose["services"][name]["environment"]}
        names = {k for k in env if k.startswith(ENV_PREFIX)}
        assert names <= known, f"{name}: not settings of app/settings.py: {names - known}"
        # and the values are valid: the settings load from exactly this environment
        with pytest.MonkeyPatch.context() as mp:
            for key in os.environ:
                if key.startswith(ENV_PREFIX):
                    mp.delenv(key)
            for key, value in env.items():
                mp.setenv(key, str(value))
            settings = ServiceSettings()
            BatchSettings()
        # every Redis URL names a service of the file
        for url in (settings.broker_url, settings.shared_cache_url):
            assert url is not None and urlsplit(url).hostname in compose["services"]


def test_commands_are_cubeprobe_subcommands(compose: dict[str, Any]) -> None:
    _, image_cmd, _ = dockerfile()
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    parser = build_parser()
    commands = {}
    for name in APPS:
        cmd = compose["services"][name].get("command", image_cmd)
        assert cmd[0] in scripts, cmd
        commands[name] = parser.parse_args(cmd[1:]).command  # exits (fails) when unknown
    assert commands == {"api-a": "serve", "api-b": "serve", "worker": "worker"}


def test_ports_and_volumes(compose: dict[str, Any]) -> None:
    image_env, _, _ = dockerfile()
    services = compose["services"]
    published = []
    for name in ("api-a", "api-b"):
        service = services[name]
        env = {**image_env, **service["environment"]}
        (mapping,) = service["ports"]
        host, container = (int(p) for p in str(mapping).split(":"))
        assert container == int(env["CUBEPROBE_PORT"]) and 0 < host < 65536
        assert env.get("CUBEPROBE_HOST", "127.0.0.1") == "0.0.0.0"  # reachable from outside
        published.append(host)
        (volume,) = service["volumes"]
        source, target = volume.split(":")
        assert source in compose["volumes"]  # a declared named volume
        assert target == env["CUBEPROBE_DATA_DIR"]  # the disk tier and batches persist
    assert len(set(published)) == len(published)  # one host port per replica
    sources = [services[n]["volumes"][0].split(":")[0] for n in ("api-a", "api-b")]
    assert len(set(sources)) == 2  # replicas never share a SQLite batch database
    assert "ports" not in services["worker"] and "ports" not in services["redis"]


def test_image_build_arg_is_the_scale_extra(compose: dict[str, Any]) -> None:
    _, _, args = dockerfile()
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    for name in APPS:
        build_args = compose["services"][name]["build"]["args"]
        assert set(build_args) <= args
        assert build_args["CUBEPROBE_EXTRAS"].strip("[]") in extras


def _flags(cmd: list[str]) -> dict[str, str]:
    """redis-server's `--name value` pairs (every flag of the file takes one value)."""
    assert all(word.startswith("--") for word in cmd[1::2]), cmd
    names, values = cmd[1::2], cmd[2::2]
    assert len(names) == len(values), cmd
    return {n.removeprefix("--"): v for n, v in zip(names, values, strict=True)}


def test_redis_persists_the_queues_in_an_append_only_file_on_a_volume(
    compose: dict[str, Any],
) -> None:
    redis = compose["services"]["redis"]
    flags = _flags(redis["command"])
    # AOF, fsync'd every second: a restart loses at most a second of queued tasks; no RDB
    # snapshots (their fork copies the whole tier's memory).
    assert flags["appendonly"] == "yes" and flags["appendfsync"] == "everysec"
    assert flags["save"] == ""
    (volume,) = redis["volumes"]
    source, target = volume.split(":")
    # The official image's working directory, Redis's default `dir`: the AOF outlives the
    # container.
    assert "dir" not in flags and source in compose["volumes"] and target == "/data"


def _start_redis(server: str, cmd: list[str], port: int, data: Path) -> subprocess.Popen[bytes]:
    # Later flags win: the port, the address and the directory are this test's.
    return subprocess.Popen(
        [server, *cmd[1:], "--port", str(port), "--bind", "127.0.0.1", "--dir", str(data)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )


def _wait_answer(redis: Any, proc: subprocess.Popen[bytes], port: int) -> Any:
    client = redis.Redis(port=port, socket_connect_timeout=1)
    for _ in range(400):
        if proc.poll() is not None:
            pytest.fail(f"redis-server refused the flags: {proc.stdout.read()!r}")  # type: ignore[union-attr]
        try:
            client.ping()
            return client
        except (redis.exceptions.ConnectionError, redis.exceptions.BusyLoadingError):
            time.sleep(0.05)
    pytest.fail("redis-server did not answer")


def test_redis_command_starts_redis_server_and_keeps_the_queue_across_kill_9(
    compose: dict[str, Any], tmp_path: Path
) -> None:
    """The redis service's flags, given to Debian's redis-server (the tests' Redis): killed
    with SIGKILL and restarted on the same directory, it still holds what was queued."""
    cmd = compose["services"]["redis"]["command"]
    assert cmd[0] == "redis-server" and "noeviction" in cmd  # Redis must not drop queued tasks
    server = need_program("redis-server")
    redis = need_module("redis")
    port = free_port()
    proc = _start_redis(server, cmd, port, tmp_path)
    try:
        client = _wait_answer(redis, proc, port)
        assert client.config_get("maxmemory-policy") == {"maxmemory-policy": "noeviction"}
        assert client.config_get("appendonly") == {"appendonly": "yes"}
        tasks = [f"task-{i}".encode() for i in range(100)]
        client.lpush("interactive", *tasks)  # a Celery queue is a Redis list
        # Redis writes the AOF before it answers (the fsync is what everysec defers): once
        # acknowledged, the tasks are in the file, and a killed process loses none of them.
        proc.kill()  # kill -9: no shutdown, no final save
        proc.wait(timeout=10)
        proc = _start_redis(server, cmd, port, tmp_path)
        client = _wait_answer(redis, proc, port)
        assert client.lrange("interactive", 0, -1) == list(reversed(tasks))
    finally:
        proc.kill()
        proc.wait(timeout=10)


def _compose_config(path: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Compose's own validation: `docker compose config` where the docker CLI has its
    compose plugin, else Debian's docker-compose (make test-deps installs it), whose `config`
    validates the file without a container engine."""
    docker = shutil.which("docker")
    plugin = docker and subprocess.run([docker, "compose", "version"], capture_output=True)
    cmd = [docker, "compose"] if docker and plugin and plugin.returncode == 0 else []
    cmd = cmd or [need_program("docker-compose")]
    return subprocess.run(
        [*cmd, "-f", str(path), "config", "--quiet"], capture_output=True, text=True, cwd=cwd
    )


def test_compose_config_passes_composes_own_validator(tmp_path: Path) -> None:
    result = _compose_config(ROOT / "compose.yaml", tmp_path)
    assert result.returncode == 0, result.stderr


def test_the_compose_validator_refuses_a_misspelt_option(tmp_path: Path) -> None:
    """The validator can fail: a copy of the file with one option misspelt is refused."""
    text = (ROOT / "compose.yaml").read_text()
    assert "    healthcheck:" in text
    broken = tmp_path / "compose.yaml"
    broken.write_text(text.replace("    healthcheck:", "    healthchek:", 1))
    result = _compose_config(broken, tmp_path)
    assert result.returncode != 0 and "healthchek" in result.stdout + result.stderr
