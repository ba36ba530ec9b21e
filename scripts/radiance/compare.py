#!/usr/bin/env python3
"""Compares Provis's illuminance with Radiance's on a work-plane grid (DESIGN §6).

For each scene: our solver computes illuminance on an N x N work-plane grid (the
`illuminance_points` example of crates/radiosity, `--grid N --height H`); the scene is
converted to Radiance with `provis convert SCENE OUT.rad` (crates/scene/src/export/radiance.rs:
our photometric units per channel, no 179 lm/W factor), compiled with `oconv`, and `rtrace -I`
computes the illuminance at the same points and normals. Reports the RMS and the maximum of
the relative difference (ours - Radiance) / Radiance, over points whose Radiance illuminance
is at least 5 % of the median (points inside furniture are dropped).

Our side is `provis illuminance SCENE --points FILE` (DESIGN §5) when the binary has that
command, else the example (`--ours` chooses). Usage (from the repository root):

    python3 scripts/radiance/compare.py [--scene examples/office.wrl:0.8 ...] [--grid 8]
        [--ab 12] [--ad 4096] [--tolerance 0.05] [--release] [--keep DIR]

Installs pyradiance (which ships oconv and rtrace) with pip when it is missing, and builds
the two binaries with cargo. Exit status 1 when a scene's RMS difference exceeds
--tolerance.
"""

import argparse
import csv
import io
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

REC709 = (0.2126, 0.7152, 0.0722)
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
# scene: work-plane height above the lowest point (m). The Cornell box is 0.55 m tall:
# its plane is above both blocks (0.33 m).
DEFAULT_SCENES = ["examples/office.wrl:0.8", "examples/cornell-box.wrl:0.35"]


def radiance_bin():
    """The folder of pyradiance's Radiance binaries and its library folder (for RAYPATH),
    installing pyradiance first when it is missing."""
    try:
        import pyradiance  # noqa: F401
    except ImportError:
        print("installing pyradiance with pip", file=sys.stderr)
        pip = [sys.executable, "-m", "pip", "install", "--quiet", "pyradiance"]
        if subprocess.run(pip).returncode != 0:
            # Debian's system Python refuses pip installs (PEP 668) unless told otherwise.
            subprocess.run(pip + ["--user", "--break-system-packages"], check=True)
    import pyradiance

    d = os.path.dirname(pyradiance.__file__)
    return os.path.join(d, "bin"), os.path.join(d, "lib")


def cargo_bins(release):
    profile = ["--release"] if release else []
    subprocess.run(["cargo", "build", "--quiet", "-p", "provis"] + profile, cwd=ROOT, check=True)
    subprocess.run(
        ["cargo", "build", "--quiet", "-p", "radiosity", "--example", "illuminance_points"] + profile,
        cwd=ROOT,
        check=True,
    )
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    d = os.path.join(target, "release" if release else "debug")
    return os.path.join(d, "provis"), os.path.join(d, "examples", "illuminance_points")


def has_provis_illuminance(provis):
    """Whether this `provis` has the `illuminance` command (DESIGN §5)."""
    r = subprocess.run([provis, "illuminance", "--help"], capture_output=True, text=True)
    return r.returncode == 0


def ours_provis(provis, scene, grid, height, work):
    """Rows (x, y, z, nx, ny, nz, lux) from `provis illuminance SCENE --points FILE`, on
    the same cell-centred grid as the example, over `provis inspect --json`'s bbox."""
    info = subprocess.run([provis, "inspect", scene, "--json"], check=True, capture_output=True, text=True)
    box = json.loads(info.stdout.splitlines()[0])["bbox"]
    lo, hi = box["min"], box["max"]
    pts = []
    for k in range(grid):
        for i in range(grid):
            x = lo[0] + (i + 0.5) / grid * (hi[0] - lo[0])
            z = lo[2] + (k + 0.5) / grid * (hi[2] - lo[2])
            pts.append((x, lo[1] + height, z, 0.0, 1.0, 0.0))
    path = os.path.join(work, os.path.basename(scene) + ".points.csv")
    with open(path, "w") as f:
        f.write("x,y,z,nx,ny,nz\n")
        f.writelines("%r,%r,%r,%r,%r,%r\n" % p for p in pts)
    out = subprocess.run([provis, "illuminance", scene, "--points", path], check=True, capture_output=True, text=True)
    sys.stderr.write(out.stderr)
    lux = [float(line.split(",")[3]) for line in out.stdout.splitlines() if line.strip()]
    if len(lux) != len(pts):
        raise RuntimeError("provis illuminance returned %d rows for %d points" % (len(lux), len(pts)))
    return [p + (e,) for p, e in zip(pts, lux)]


def ours(example, scene, grid, height):
    """Rows (x, y, z, nx, ny, nz, lux) from our solver (the `illuminance_points` example)."""
    out = subprocess.run(
        [example, scene, "--grid", str(grid), "--height", str(height)],
        check=True,
        capture_output=True,
        text=True,
    )
    sys.stderr.write(out.stderr)
    rows = []
    for r in csv.DictReader(io.StringIO(out.stdout)):
        rows.append(tuple(float(r[k]) for k in ("x", "y", "z", "nx", "ny", "nz", "lux")))
    return rows


def radiance(provis, bindir, libdir, scene, rows, args, work):
    """Radiance's lux at the rows' points (rtrace -I, Rec. 709 weights)."""
    rad = os.path.join(work, os.path.basename(scene) + ".rad")
    octree = rad + ".oct"
    subprocess.run([provis, "convert", scene, rad, "--format", "radiance"], check=True)
    env = dict(os.environ, RAYPATH=".:" + libdir)
    with open(octree, "wb") as f:
        subprocess.run([os.path.join(bindir, "oconv"), rad], check=True, stdout=f, env=env)
    return rtrace_lux(bindir, env, octree, [r[:6] for r in rows], args)


def rtrace_lux(bindir, env, octree, points, args):
    """Lux (Rec. 709 weights of rtrace -I's channels) at `points` (x, y, z, nx, ny, nz)
    in `octree`, with pure Monte Carlo ambient sampling (`-aa 0`), and the command."""
    cmd = [
        os.path.join(bindir, "rtrace"),
        "-h", "-I+", "-w",
        "-ab", str(args.ab), "-aa", "0", "-ad", str(args.ad), "-as", "0",
        "-lw", str(args.lw), "-lr", "-" + str(4 * args.ab),
        "-dj", "0", "-ds", "0.02", "-dt", "0", "-dc", "1", "-dr", "3",
        "-n", str(args.jobs),
        octree,
    ]
    text = "".join("%r %r %r %r %r %r\n" % tuple(p) for p in points)
    out = subprocess.run(cmd, input=text, check=True, capture_output=True, text=True, env=env)
    lux = []
    for line in out.stdout.splitlines():
        v = [float(t) for t in line.split()]
        if len(v) >= 3:
            lux.append(sum(c * w for c, w in zip(v[:3], REC709)))
    if len(lux) != len(points):
        raise RuntimeError("rtrace returned %d values for %d points" % (len(lux), len(points)))
    return lux, " ".join(cmd[:-1])


def provis_bin(release):
    """The `provis` binary, built first (debug, or release)."""
    profile = ["--release"] if release else []
    subprocess.run(["cargo", "build", "--quiet", "-p", "provis"] + profile, cwd=ROOT, check=True)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    return os.path.join(target, "release" if release else "debug", "provis")


def compare(rows, ref):
    """RMS and max |relative difference| over points lit to at least 5 % of the median."""
    median = statistics.median(ref)
    rel = []
    for r, e in zip(rows, ref):
        if e >= 0.05 * median and e > 0:
            rel.append((r[6] - e) / e)
    rms = math.sqrt(sum(d * d for d in rel) / len(rel)) if rel else float("nan")
    worst = max(rel, key=abs) if rel else float("nan")
    mean = statistics.mean(rel) if rel else float("nan")
    return rms, worst, mean, len(rel)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", action="append", help="SCENE[:HEIGHT] (repeatable)")
    ap.add_argument("--grid", type=int, default=8, help="N: N x N points (default 8: 64)")
    ap.add_argument("--ab", type=int, default=12, help="rtrace ambient bounces")
    ap.add_argument("--ad", type=int, default=4096, help="rtrace ambient divisions")
    ap.add_argument("--lw", type=float, default=1e-5, help="rtrace limit weight")
    ap.add_argument("--jobs", type=int, default=2, help="rtrace processes (-n)")
    ap.add_argument("--tolerance", type=float, default=0.05, help="RMS relative limit")
    ap.add_argument("--release", action="store_true", help="build with --release")
    ap.add_argument("--keep", help="keep the .rad/.oct files and CSVs in this folder")
    ap.add_argument("--ours", choices=["auto", "provis", "example"], default="auto",
                    help="our side: `provis illuminance` or the illuminance_points example "
                         "(auto: provis when it has the command)")
    args = ap.parse_args()
    bindir, libdir = radiance_bin()
    provis, example = cargo_bins(args.release)
    work = args.keep or tempfile.mkdtemp(prefix="provis-radiance-")
    os.makedirs(work, exist_ok=True)
    failed = False
    use_provis = args.ours == "provis" or (args.ours == "auto" and has_provis_illuminance(provis))
    print("ours: %s" % ("provis illuminance" if use_provis else "illuminance_points example"))
    try:
        for spec in args.scene or DEFAULT_SCENES:
            scene, _, h = spec.partition(":")
            height = float(h) if h else 0.8
            path = os.path.join(ROOT, scene) if not os.path.isabs(scene) else scene
            if use_provis:
                rows = ours_provis(provis, path, args.grid, height, work)
            else:
                rows = ours(example, path, args.grid, height)
            ref, cmd = radiance(provis, bindir, libdir, path, rows, args, work)
            with open(os.path.join(work, os.path.basename(scene) + ".csv"), "w") as f:
                f.write("x,y,z,nx,ny,nz,ours_lux,radiance_lux\n")
                for r, e in zip(rows, ref):
                    f.write("%g,%g,%g,%g,%g,%g,%.6g,%.6g\n" % (r + (e,)))
            rms, worst, mean, n = compare(rows, ref)
            ok = rms <= args.tolerance
            failed |= not ok
            print(
                "%s: %d points (%d compared), work plane %.2f m; mean lux ours %.1f, Radiance %.1f; "
                "relative difference: RMS %.2f %%, mean %+.2f %%, max %+.2f %% -> %s"
                % (
                    scene, len(rows), n, height,
                    statistics.mean(r[6] for r in rows), statistics.mean(ref),
                    100 * rms, 100 * mean, 100 * worst, "ok" if ok else "OVER %.0f %%" % (100 * args.tolerance),
                )
            )
            print("  radiance: %s" % cmd)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
