"""`make mutants`: apply each deliberate bug in mutants.toml to a copy of the tree, one at a
time, run the tests that entry names, and report which mutants the suite caught.

A mutant is caught when its tests fail (pytest exits 1) or time out; it is missed when they
pass. Each selection is first run on the unmutated copy and must pass there, so a catch is
the mutant's doing, not a test that fails anyway. Exit status 1 when any mutant is missed
or broken (its snippet is not in the file exactly once, a baseline fails, pytest errors).

Hand-written rather than mutmut/cosmic-ray: those generate mutants by operator (a + for a -)
across whole modules and would take hours on llvmpipe here; the point is a short, curated
list of the bugs users actually hit, each pinned to the tests that must catch it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LIST = Path(__file__).with_name("mutants.toml")
DEFAULT_TIMEOUT_S = 240.0


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    original: str
    replacement: str
    tests: tuple[str, ...]
    why: str = ""
    timeout_s: float = DEFAULT_TIMEOUT_S


@dataclass
class Outcome:
    mutant: Mutant
    status: str  # caught | timeout | MISSED | BROKEN
    seconds: float
    detail: str = ""
    baseline_s: float = field(default=0.0)


def load(path: Path = LIST) -> list[Mutant]:
    data = tomllib.loads(path.read_text())
    out = []
    for entry in data["mutant"]:
        tests = entry["tests"]
        out.append(
            Mutant(
                name=entry["name"],
                file=entry["file"],
                original=entry["original"],
                replacement=entry["replacement"],
                tests=tuple([tests] if isinstance(tests, str) else tests),
                why=entry.get("why", ""),
                timeout_s=float(entry.get("timeout_s", DEFAULT_TIMEOUT_S)),
            )
        )
    names = [m.name for m in out]
    dupes = {n for n in names if names.count(n) > 1}
    if dupes:
        raise ValueError(f"duplicate mutant names: {sorted(dupes)}")
    return out


def check_snippet(m: Mutant, text: str) -> str | None:
    """Why `m` cannot be applied to `text`, or None."""
    count = text.count(m.original)
    if count != 1:
        return f"original snippet found {count} times in {m.file} (must be exactly once)"
    if m.original == m.replacement:
        return "replacement equals the original"
    return None


def copy_tree(dest: Path) -> Path:
    """The working tree's tracked and untracked-but-not-ignored files, copied to dest/repo;
    node_modules and ../shared (test assets) are linked, not copied."""
    repo = dest / "repo"
    files = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout.split(b"\0")
    for raw in files:
        if not raw:
            continue
        rel = raw.decode()
        src = ROOT / rel
        if not src.exists() or src.is_dir():
            continue  # deleted in the working tree, or a submodule
        target = repo / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target, follow_symlinks=False)
    for name in ("node_modules",):
        if (ROOT / name).exists() and not (repo / name).exists():
            (repo / name).symlink_to((ROOT / name).resolve())
    shared = (ROOT / ".." / "shared").resolve()
    if shared.is_dir():
        (dest / "shared").symlink_to(shared)
    return repo


def run_tests(repo: Path, tests: tuple[str, ...], timeout_s: float) -> tuple[str, float, str]:
    """('pass' | 'fail' | 'timeout' | 'error', seconds, output tail)."""
    env = {**os.environ, "PYTHONPATH": str(repo), "PYTHONDONTWRITEBYTECODE": "1"}
    env = {k: v for k, v in env.items() if not k.startswith("CUBEPROBE_")}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    started = time.monotonic()
    proc = subprocess.Popen(
        cmd,
        cwd=repo,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,  # so a timeout kills the servers a test started, too
    )
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, _ = proc.communicate()
        return "timeout", time.monotonic() - started, out.decode(errors="replace")[-1500:]
    seconds = time.monotonic() - started
    tail = out.decode(errors="replace")[-1500:]
    status = {0: "pass", 1: "fail"}.get(proc.returncode, "error")
    if status == "error":
        tail = f"pytest exit {proc.returncode}\n{tail}"
    return status, seconds, tail


BaselineCache = dict[tuple[str, ...], tuple[str, float, str]]


def try_mutant(
    repo: Path, m: Mutant, baseline: bool, baselines: BaselineCache | None = None
) -> Outcome:
    path = repo / m.file
    if not path.is_file():
        return Outcome(m, "BROKEN", 0.0, f"{m.file} does not exist")
    text = path.read_text()
    problem = check_snippet(m, text)
    if problem:
        return Outcome(m, "BROKEN", 0.0, problem)
    base_s = 0.0
    if baseline:
        # One unmutated run per selection: several mutants share one (the copy is restored
        # after each mutant, so its result holds for all of them).
        cache = {} if baselines is None else baselines
        if m.tests not in cache:
            cache[m.tests] = run_tests(repo, m.tests, m.timeout_s)
        status, base_s, tail = cache[m.tests]
        if status != "pass":
            return Outcome(m, "BROKEN", base_s, f"baseline {status} without the mutant:\n{tail}")
    path.write_text(text.replace(m.original, m.replacement))
    try:
        status, seconds, tail = run_tests(repo, m.tests, m.timeout_s)
    finally:
        path.write_text(text)
    verdict = {"fail": "caught", "timeout": "timeout", "pass": "MISSED"}.get(status, "BROKEN")
    if verdict == "caught":  # name the test that failed, so a reader can check it is the one
        tail = "\n".join(line for line in tail.splitlines() if line.startswith("FAILED"))
    return Outcome(m, verdict, seconds, tail, base_s)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-k", dest="names", action="append", help="only these mutants")
    parser.add_argument("--list", action="store_true", help="print the mutants and exit")
    parser.add_argument("--file", type=Path, default=LIST, help="the list (mutants.toml)")
    parser.add_argument(
        "--no-baseline", action="store_true", help="skip running each selection unmutated"
    )
    args = parser.parse_args(argv)
    mutants = load(args.file)
    if args.names:
        mutants = [m for m in mutants if any(n in m.name for n in args.names)]
    if args.list:
        for m in mutants:
            print(f"{m.name:32} {m.file:36} {' '.join(m.tests)}")
        return 0
    started = time.monotonic()
    outcomes: list[Outcome] = []
    with tempfile.TemporaryDirectory(prefix="cubeprobe-mutants-") as tmp:
        repo = copy_tree(Path(tmp))
        baselines: BaselineCache = {}
        for m in mutants:
            outcome = try_mutant(repo, m, baseline=not args.no_baseline, baselines=baselines)
            outcomes.append(outcome)
            print(
                f"{outcome.status:8} {m.name:32} {outcome.seconds:6.1f} s"
                f"  (baseline {outcome.baseline_s:.1f} s)",
                flush=True,
            )
            if outcome.detail:
                print("    " + outcome.detail.replace("\n", "\n    "), flush=True)
    caught = sum(o.status in ("caught", "timeout") for o in outcomes)
    total_s = time.monotonic() - started
    print(f"\n{caught} of {len(outcomes)} mutants caught in {total_s:.0f} s")
    bad = [o.mutant.name for o in outcomes if o.status not in ("caught", "timeout")]
    if bad:
        print("not caught or broken: " + ", ".join(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
