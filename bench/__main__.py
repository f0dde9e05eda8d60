"""`make bench`: every speed table, each measured against a floor in the same run."""

from __future__ import annotations

import argparse
import importlib

SECTIONS = [
    ("Renderer (issue 2)", "bench.render_bench"),
    ("Service (issue 3)", "bench.service_bench"),
    ("Batches (issue 5)", "bench.batch_bench"),
    ("Scale-out (issue 12)", "bench.scaleout_bench"),
]


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench")
    parser.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    parser.add_argument("--only", help="run the sections whose module name contains this")
    args = parser.parse_args()
    for title, module in SECTIONS:
        if args.only and args.only not in module:
            continue
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue  # that part of the product is not built yet
        print(f"\n== {title} ==")
        print(mod.run(quick=args.quick))


if __name__ == "__main__":
    main()
