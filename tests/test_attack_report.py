"""bench/attack.py's reading of schemathesis' report and of the server's access log: the
counts it reports are only as good as these parsers (the text follows schemathesis 4's
output layout)."""

from __future__ import annotations

import json
from pathlib import Path

from bench import attack

REPORT = """\
=================================== FAILURES ===================================
________________________________ POST /cubemap _________________________________
1. Test Case ID: aB3dE

- SE Server error

[500] Internal Server Error:

    `{"type": "about:blank"}`

Reproduce with:

    curl -X POST -H 'Content-Type: application/json' -d '{"size": 4}' http://127.0.0.1:1/cubemap

=================================== SUMMARY ====================================

Failures:
  ❌ SE Server error: 2
  ❌ RS Response violates schema: 1

- POST /batches
Test cases:
  120 generated, 117 passed, 3 failed
"""


def test_failed_checks_and_reproductions_are_read_from_the_report() -> None:
    checks, curls = attack.failures(REPORT)
    assert checks == {"SE Server error": 2, "RS Response violates schema": 1}
    assert curls == [
        "curl -X POST -H 'Content-Type: application/json' -d '{\"size\": 4}' "
        "http://127.0.0.1:1/cubemap"
    ]
    summary = attack.SUMMARY.search(REPORT)
    assert summary and summary.groups() == ("120", "117", "3")


def test_a_clean_report_has_no_failures() -> None:
    assert attack.failures("== SUMMARY ==\n\nTest cases:\n  5 generated, 5 passed\n") == ({}, [])


def test_only_access_log_records_count_as_requests(tmp_path: Path) -> None:
    log = tmp_path / "server.log"
    lines = [
        json.dumps({"event": "request", "status": 200}),
        json.dumps({"event": "worker-started"}),
        "plain text from a library",
        '{"event": "request", "status": 5',  # a line cut off mid-write
        json.dumps({"event": "request", "status": 503}),
    ]
    log.write_text("\n".join(lines) + "\n")
    assert [r["status"] for r in attack.served(log)] == [200, 503]
