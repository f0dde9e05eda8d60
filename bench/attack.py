"""The outside attack at scale (issue 13's goal): schemathesis, every check, against a real
`cubeprobe serve`, round after round with a new seed until the server has answered at least
`--target` requests. Not part of `make bench` (it runs for tens of minutes):

    nice -n 10 .venv/bin/python -m bench.attack --target 40000 --out attack-output

The server keeps renders tiny (a small `max_size`) and has a queue deep enough that load
shedding cannot answer 503, so every 5xx is a real failure. Requests are counted from the
server's own access log (one JSON line per request), failures from schemathesis' output.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

from .processes import free_port, process

BIN = Path(sys.executable).parent
RUNNING: set[subprocess.Popen[bytes]] = set()  # the schemathesis processes now running
KEY = "attack-bench-key-0123"
# The suite's settings (tests/service/test_bad_input.py) with a deep queue: no shedding.
SETTINGS: dict[str, Any] = {
    "workers": 1,
    "log_level": "info",
    "max_size": 32,
    # Short lists keep generated bodies small: generating them, not serving, is the cost.
    "max_objects": 4,
    "max_lights": 4,
    "max_triangles": 20_000,
    "batch_max_items": 2,
    "queue_size": 100_000,
    "batch_queue_size": 100_000,
    "api_keys": [KEY],
}
# A schema-valid request may still break a rule JSON Schema cannot state (far > near, ...):
# 422 is an accepted answer to valid data, as in the suite.
CONFIG = (
    '[checks.positive_data_acceptance]\nexpected-statuses = ["2xx", "3xx", "401", "404", "422"]\n'
)
SUMMARY = re.compile(r"Test cases:\s*\n\s*(\d+) generated, (\d+) passed(?:, (\d+) failed)?")
# The summary's count per failed check ("  ❌ SE Server error: 3"), and in the FAILURES
# section the `curl` lines that reproduce each failure.
FAILED_CHECK = re.compile(r"^\s*❌ (?P<check>.+?): (?P<count>\d+)\s*$")
SECTION = re.compile(r"^=+ (?P<name>[A-Z ]+?) =+$")


def failures(text: str) -> tuple[Counter[str], list[str]]:
    """Failed checks with their counts, and the `curl` lines that reproduce them."""
    checks: Counter[str] = Counter()
    curls: list[str] = []
    section = ""
    for line in text.splitlines():
        if m := SECTION.match(line.strip()):
            section = m["name"]
        elif section == "SUMMARY" and (m := FAILED_CHECK.match(line)):
            checks[m["check"]] += int(m["count"])
        elif section == "FAILURES" and line.strip().startswith("curl "):
            curls.append(line.strip())
    return checks, curls


def server_env(data_dir: Path, port: int) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CUBEPROBE_")}
    for name, value in {**SETTINGS, "data_dir": data_dir, "port": port}.items():
        text = json.dumps(value) if isinstance(value, list) else str(value)
        env[f"CUBEPROBE_{name.upper()}"] = text
    return env


def served(log: Path) -> list[dict[str, Any]]:
    """The access-log records (event "request") the server has written so far."""
    records = []
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith("{"):
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if record.get("event") == "request":
                records.append(record)
    return records


def one_round(url: str, seed: int, examples: int, phases: str, out: Path) -> dict[str, Any]:
    cmd = [
        str(BIN / "schemathesis"), "--config-file", str(out / "schemathesis.toml"),
        "run", f"{url}/openapi.json", "--url", url,
        "--checks", "all",
        # Schemathesis cannot generate GLB bodies; tests/service/test_scenes.py fuzzes them.
        "--exclude-operation-id", "uploadScene",
        "--max-examples", str(examples), "--seed", str(seed), "--phases", phases,
        "--request-timeout", "60", "--continue-on-failure",
        "--no-color", "--output-truncate", "false",
        "-H", f"Authorization: Bearer {KEY}",
    ]  # fmt: skip
    started = time.monotonic()
    path = out / f"round-{seed}.txt"  # written as it runs: a cut-off round keeps its output
    with open(path, "wb") as sink:
        run = subprocess.Popen(cmd, stdout=sink, stderr=subprocess.STDOUT, cwd=out)
        RUNNING.add(run)
        run.wait()
        RUNNING.discard(run)
    text = path.read_text(errors="replace")
    summary = SUMMARY.search(text)
    checks, curls = failures(text)
    return {
        "seed": seed,
        "rc": run.returncode,
        "seconds": round(time.monotonic() - started, 1),
        "generated": int(summary[1]) if summary else None,
        "passed": int(summary[2]) if summary else None,
        "failed": int(summary[3] or 0) if summary else None,
        "failed_checks": dict(checks),
        "reproduce": curls[:20],
        "command": " ".join(cmd),
    }


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.attack")
    parser.add_argument("--target", type=int, default=40_000, help="requests to reach")
    parser.add_argument("--max-examples", type=int, default=400, help="per operation, per round")
    parser.add_argument("--lanes", type=int, default=3, help="schemathesis processes at once")
    parser.add_argument("--first-phases", default="examples,coverage,fuzzing,stateful")
    parser.add_argument("--seed", type=int, default=20261221, help="first round's seed")
    parser.add_argument("--max-rounds", type=int, default=40)
    parser.add_argument("--deadline-s", type=float, default=4 * 3600, help="no new round after")
    parser.add_argument("--out", type=Path, default=Path("attack-output"))
    args = parser.parse_args()
    # SIGTERM unwinds like Ctrl-C, so the server is stopped and the summary still written.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / "schemathesis.toml").write_text(CONFIG)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    log = out / "server.log"
    cmd = [str(BIN / "cubeprobe"), "serve"]
    rounds: list[dict[str, Any]] = []
    started = time.monotonic()
    with process(cmd, server_env(out / "data", port), f"{url}/readyz", log, timeout=180):
        before = len(served(log))  # the start-up's own /readyz polls are not the attack
        done = threading.Event()

        def lane(n: int) -> None:  # rounds, each with its own seed, until the target is met
            for i in range(args.max_rounds):
                if done.is_set():
                    return
                # The coverage phase's cases barely depend on the seed: one round runs it.
                first = n == 0 and i == 0
                phases = args.first_phases if first else "fuzzing,stateful"
                seed = args.seed + 1000 * n + i
                result = one_round(url, seed, args.max_examples, phases, out)
                result["requests_so_far"] = len(served(log)) - before
                rounds.append(result)
                print(json.dumps(result), flush=True)
                late = time.monotonic() - started > args.deadline_s
                if result["requests_so_far"] >= args.target or late:
                    done.set()

        # Several schemathesis processes at once: each is bound by its own data generation.
        lanes = [threading.Thread(target=lane, args=(n,), daemon=True) for n in range(args.lanes)]
        for t in lanes:
            t.start()
        try:
            while any(t.is_alive() for t in lanes):
                time.sleep(1)
        except KeyboardInterrupt:
            done.set()
            for run in list(RUNNING):
                run.terminate()
            for t in lanes:
                t.join(timeout=30)
            print("interrupted: the summary covers the requests served so far", flush=True)
    records = served(log)[before:]
    statuses = Counter(str(r["status"]) for r in records)
    errors = [r for r in records if r["status"] >= 500]
    report = {
        "requests": len(records),
        "statuses": dict(sorted(statuses.items())),
        "five_xx": errors[:50],
        "five_xx_count": len(errors),
        "generated": sum(r["generated"] or 0 for r in rounds),
        "failed": sum(r["failed"] or 0 for r in rounds),
        "failed_checks": dict(sum((Counter(r["failed_checks"]) for r in rounds), Counter())),
        "rounds": rounds,
        "seconds": round(time.monotonic() - started, 1),
        "settings": {k: v for k, v in SETTINGS.items() if k != "api_keys"},
    }
    (out / "summary.json").write_text(json.dumps(report, indent=2))
    print(json.dumps({k: v for k, v in report.items() if k != "rounds"}, indent=2))


if __name__ == "__main__":
    main()
