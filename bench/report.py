"""`python -m bench --write-docs`: each section's table into its marked block of docs/bench.md,
headed by what made it (the command, date, commit, CPU, GL_RENDERER, load), so a figure in the
manual always says where it came from."""

from __future__ import annotations

import datetime
import os
import platform
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH_PAGE = ROOT / "docs" / "bench.md"


def section_name(module: str) -> str:
    """'bench.render_bench' -> 'render': the block's name, and what `--only` matches."""
    return module.removeprefix("bench.").removesuffix("_bench")


def markers(name: str) -> tuple[str, str]:
    return (
        f"<!-- bench:{name} begin (python -m bench --write-docs rewrites this block) -->",
        f"<!-- bench:{name} end -->",
    )


@dataclass(frozen=True)
class Machine:
    cpu: str
    cores: int
    gl_renderer: str
    commit: str

    def describe(self) -> str:
        return f"{self.cpu}, {self.cores} cores; GL_RENDERER {self.gl_renderer}"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit() -> str:
    def git(*args: str) -> str:
        run = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
        return run.stdout.strip() if run.returncode == 0 else ""

    commit = git("rev-parse", "--short=12", "HEAD") or "unknown"
    # The page being written does not make the measured code differ from the commit.
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".", ":!docs/bench.md")
    return f"{commit} (with uncommitted changes)" if dirty else commit


def gl_renderer() -> str:
    from renderer.render.gl_context import renderer_string

    return renderer_string()


def this_machine() -> Machine:
    return Machine(cpu_model(), os.cpu_count() or 0, gl_renderer(), git_commit())


Load = tuple[float, float, float]


def load_average() -> Load:
    return os.getloadavg()


def load_line(cores: int, before: Load, after: Load) -> str:
    """The load average around the run, and what it means for the figures."""

    def show(load: Load) -> str:
        return ", ".join(f"{x:.2f}" for x in load)

    busy = max(before[0], after[0]) >= 0.75 * max(cores, 1)
    meaning = (
        "the cores were busy with other work too: compare the ratios within a table, "
        "not the milliseconds"
        if busy
        else "the cores were mostly free"
    )
    return f"Load average (1, 5, 15 min): {show(before)} before, {show(after)} after; {meaning}"


def block(command: str, machine: Machine, table: str, load_before: Load, load_after: Load) -> str:
    """The generated text between a section's markers: the heading lines, then the table."""
    date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    return "\n".join(
        [
            f"Command: `{command}`  ",
            f"Date: {date}; commit {machine.commit}  ",
            f"Machine: {machine.describe()}  ",
            load_line(machine.cores, load_before, load_after),
            "",
            "```text",
            table.rstrip("\n"),
            "```",
        ]
    )


def replace_block(page: str, name: str, text: str) -> str:
    begin, end = markers(name)
    pattern = re.compile(re.escape(begin) + r"\n.*?\n" + re.escape(end), re.S)
    if not pattern.search(page):
        raise KeyError(f"docs/bench.md has no block for {name!r}: add its two markers")
    return pattern.sub(lambda _: f"{begin}\n{text}\n{end}", page, count=1)


def write_section(
    module: str, command: str, table: str, load_before: Load, page: Path = BENCH_PAGE
) -> None:
    text = block(command, this_machine(), table, load_before, load_average())
    page.write_text(replace_block(page.read_text(), section_name(module), text))
