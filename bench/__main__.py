"""`make bench`: every speed table, each measured against a floor in the same run."""

from __future__ import annotations

import argparse
import importlib
import sys

SECTIONS = [
    ("Renderer: render, readback and encode against GL floors", "bench.render_bench"),
    ("Service: cache hits, misses and concurrency over HTTP", "bench.service_bench"),
    ("Batches: throughput and interactive latency under a batch", "bench.batch_bench"),
    ("Hostile bodies: /healthz latency and server memory under 16 x 30 MiB", "bench.hostile_bench"),
    ("Costly scenes: upload, N=16 probe, memory", "bench.costly_scenes_bench"),
    ("DDS encoding: cube maps for the engines", "bench.engines_bench"),
    ("Block-compressed probes: quality, seams, size and encode cost", "bench.bcn_bench"),
    ("Image-based lighting: prefilter cost and error against quadrature", "bench.ibl_bench"),
    ("glTF scenes: upload, cold and warm probes against a pyrender script", "bench.gltf_bench"),
    ("glTF upload: validate and import against trimesh's load", "bench.upload_bench"),
    ("Culling: six-face cost per triangle of large meshes", "bench.cull_bench"),
    ("three.js peer: CubeCamera on the shared glTF assets", "bench.three_bench"),
    ("Shadows: the cost of shadow maps against the same probe unshadowed", "bench.shadow_bench"),
    ("Skip and share: the defaults against the plain probe", "bench.share_bench"),
    ("Scale-out: remote path and shared tier against the local pool", "bench.scaleout_bench"),
    ("Failover: a stopped worker's task redelivered; the remote miss", "bench.failover_bench"),
    ("Lighting against Mitsuba 3: error and cost per scene and light", "bench.lighting_reference"),
    ("Physical sky against Mitsuba 3's sunsky: error and cost", "bench.sky_bench"),
]


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="python -m bench")
    parser.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    parser.add_argument("--only", help="run the sections whose module name contains this")
    parser.add_argument(
        "--write-docs",
        action="store_true",
        help="also write each table into its block of docs/bench.md, with how it was made",
    )
    args = parser.parse_args(argv)
    command = " ".join(["python -m bench", *argv])
    for title, module in SECTIONS:
        if args.only and args.only.replace("-", "_") not in module:  # lighting-ref
            continue
        mod = importlib.import_module(module)  # a missing section is an error, not a skip
        print(f"\n== {title} ==")
        if args.write_docs:
            from bench import report

            load_before = report.load_average()
            table = mod.run(quick=args.quick)
            report.write_section(module, command, table, load_before)
        else:
            table = mod.run(quick=args.quick)
        print(table)


if __name__ == "__main__":
    main()
