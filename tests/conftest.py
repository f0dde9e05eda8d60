"""Suite-wide hooks: every skip is listed with its reason at the end of the run, so a skip
is seen and read, never taken for a pass (only what cannot exist here may skip); and the
groups `make test` distributes over its two processes (pytest-xdist, --dist loadgroup)."""

from __future__ import annotations

import pytest


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook reads the marks
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """One group per file, so a file runs on one process in its order (module fixtures start
    once; a few tests read what an earlier one in their file left), and one for the browser
    package (one Chromium and one server for all of it)."""
    for item in items:
        parts = item.path.relative_to(config.rootpath).parts
        group = "browser" if parts[:2] == ("tests", "browser") else "/".join(parts)
        item.add_marker(pytest.mark.xdist_group(group))


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    skipped = terminalreporter.stats.get("skipped", [])
    if not skipped:
        return
    terminalreporter.section(f"{len(skipped)} skipped: each must be what cannot exist here")
    for report in skipped:
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        terminalreporter.line(f"SKIPPED {report.nodeid}: {reason.removeprefix('Skipped: ')}")
