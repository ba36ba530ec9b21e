#!/usr/bin/env python3
"""Error of our solution at given settings against ours at a much tighter accuracy
(issue #3 validation): illuminance on an N x N work-plane grid, RMS and max relative
difference over points lit to at least 5 % of the reference median.

Usage (from the repository root, after
`cargo build --release -p radiosity --example illuminance_points`):

    python3 scripts/convergence.py SCENE[:HEIGHT] [--grid 8]
        [--accuracy 1e-4] [--reference-accuracy 1e-6] [--reference-tolerance 1e-6]
        [--reference-min-area-fraction 1e-5]
"""

import argparse
import csv
import io
import math
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def run(example, scene, grid, height, extra):
    t = time.time()
    out = subprocess.run(
        [example, scene, "--grid", str(grid), "--height", str(height)] + extra,
        check=True,
        capture_output=True,
        text=True,
    )
    sys.stderr.write(out.stderr)
    lux = [float(r["lux"]) for r in csv.DictReader(io.StringIO(out.stdout))]
    return lux, time.time() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", help="SCENE[:HEIGHT]")
    ap.add_argument("--grid", type=int, default=8)
    ap.add_argument("--accuracy", default="1e-4")
    ap.add_argument("--tolerance", default="1e-4")
    ap.add_argument("--reference-accuracy", default="1e-6")
    ap.add_argument("--reference-tolerance", default="1e-6")
    ap.add_argument("--max-iterations", default="200")
    ap.add_argument("--reference-min-area-fraction", default="1e-5",
                    help="minimum element area of the reference, fraction of the total (default 1e-5; ours 1e-3)")
    args = ap.parse_args()
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    example = os.path.join(target, "release", "examples", "illuminance_points")
    scene, _, h = args.scene.partition(":")
    height = float(h) if h else 0.8
    test, t_test = run(example, scene, args.grid, height,
                       ["--accuracy", args.accuracy, "--tolerance", args.tolerance,
                        "--max-iterations", args.max_iterations])
    ref, t_ref = run(example, scene, args.grid, height,
                     ["--accuracy", args.reference_accuracy, "--tolerance", args.reference_tolerance,
                      "--max-iterations", args.max_iterations,
                      "--min-area-fraction", args.reference_min_area_fraction])
    median = statistics.median(ref)
    rel = [(a - b) / b for a, b in zip(test, ref) if b > 0 and b >= 0.05 * median]
    rms = math.sqrt(sum(d * d for d in rel) / len(rel))
    worst = max(rel, key=abs)
    print(
        "%s: %d points (%d compared); accuracy %s vs %s: mean lux %.2f vs %.2f; relative "
        "difference RMS %.3f %%, mean %+.3f %%, max %+.3f %%; wall %.1f s vs %.1f s"
        % (scene, len(ref), len(rel), args.accuracy, args.reference_accuracy,
           statistics.mean(test), statistics.mean(ref), 100 * rms,
           100 * statistics.mean(rel), 100 * worst, t_test, t_ref)
    )


if __name__ == "__main__":
    main()
