#!/usr/bin/env python3
"""Compares Provis's daylight factors under a CIE overcast sky with Radiance's gensky -c
(DESIGN §6, docs/daylight.md).

The scene (default examples/daylight-room.wrl) names `provis:sky=cie-overcast` and its
unobstructed horizontal illuminance E_h. Our side: `provis illuminance` on an N x N grid at
the work-plane height over the scene's bounding box (compare.py's grid), DF = E / E_h.
Radiance's side: `provis convert SCENE OUT.rad` (the geometry and materials in our units;
the export writes no sky), turned from our +Y up to Radiance's +Z up with `xform -rx 90`
(x, y, z) -> (x, -z, y), under the sky of `gensky -ang 45 0 -c -B E_h -g 0` (the CIE
overcast sky whose diffuse horizontal irradiance is E_h in our per-channel units, no
ground, as ours: skybright.cal's `glow` over the upper hemisphere), and `rtrace -I` at the
same points and normals turned the same way (`-ab 10 -aa 0 -ad 16384`). Reports the RMS,
mean and worst of the relative difference of DF over points with a DF of at least 5 % of
the median, and fails (exit 1) over --tolerance (8 %: where interreflections dominate,
Radiance's own estimate moves by up to 6 % between -ad 4096 and -ad 16384).

    python3 scripts/radiance/daylight_compare.py [--scene SCENE[:HEIGHT]] [--grid 8]
        [--ab 10] [--ad 16384] [--tolerance 0.08] [--release] [--keep DIR]
"""

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare import ROOT, compare, ours_provis, provis_bin, radiance_bin, rtrace_lux  # noqa: E402


def sky_of(scene):
    """The scene's sky kind and E_h from its provis:sky keys."""
    text = open(scene, encoding="utf-8", errors="replace").read()
    kind = re.search(r'"provis:sky=([a-z-]+)"', text)
    eh = re.search(r'"provis:sky-horizontal-illuminance=([0-9.eE+-]+)"', text)
    if not kind or kind.group(1) != "cie-overcast":
        raise SystemExit("%s: name provis:sky=cie-overcast (gensky -c is the reference)" % scene)
    return float(eh.group(1)) if eh else 10000.0


def radiance(provis, bindir, libdir, scene, rows, eh, args, work):
    """Radiance's lux at the rows' points under gensky -c (rtrace -I, Rec. 709 weights)."""
    rad = os.path.join(work, os.path.basename(scene) + ".rad")
    subprocess.run([provis, "convert", scene, rad, "--format", "radiance"], check=True)
    env = dict(os.environ, RAYPATH=".:" + libdir)
    sky = subprocess.run(
        [os.path.join(bindir, "gensky"), "-ang", "45", "0", "-c", "-B", repr(eh), "-g", "0"],
        check=True, capture_output=True, text=True, env=env,
    ).stdout
    whole = os.path.join(work, "sky-and-room.rad")
    with open(whole, "w") as f:
        f.write(sky)
        f.write("\nskyfunc glow skyglow\n0\n0\n4 1 1 1 0\n\nskyglow source sky\n0\n0\n4 0 0 1 180\n\n")
        f.write("!%s -rx 90 %s\n" % (os.path.join(bindir, "xform"), rad))
    octree = whole + ".oct"
    with open(octree, "wb") as f:
        subprocess.run([os.path.join(bindir, "oconv"), whole], check=True, stdout=f, env=dict(env, PATH=bindir + os.pathsep + env.get("PATH", "")))
    # (x, y, z) -> (x, -z, y), as xform -rx 90 turns the geometry.
    points = [(r[0], -r[2], r[1], r[3], -r[5], r[4]) for r in rows]
    return rtrace_lux(bindir, env, octree, points, args)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="examples/daylight-room.wrl:0.85", help="SCENE[:HEIGHT]")
    ap.add_argument("--grid", type=int, default=8)
    ap.add_argument("--ab", type=int, default=10)
    ap.add_argument("--ad", type=int, default=16384)
    ap.add_argument("--lw", type=float, default=1e-5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tolerance", type=float, default=0.08, help="RMS relative limit")
    ap.add_argument("--release", action="store_true")
    ap.add_argument("--keep", help="keep the files in this folder")
    args = ap.parse_args()
    bindir, libdir = radiance_bin()
    provis = provis_bin(args.release)
    work = args.keep or tempfile.mkdtemp(prefix="provis-daylight-")
    os.makedirs(work, exist_ok=True)
    scene, _, h = args.scene.partition(":")
    height = float(h) if h else 0.85
    path = os.path.join(ROOT, scene) if not os.path.isabs(scene) else scene
    try:
        eh = sky_of(path)
        rows = ours_provis(provis, path, args.grid, height, work)
        ref, cmd = radiance(provis, bindir, libdir, path, rows, eh, args, work)
        with open(os.path.join(work, os.path.basename(scene) + ".df.csv"), "w") as f:
            f.write("x,y,z,ours_df_percent,radiance_df_percent\n")
            for r, e in zip(rows, ref):
                f.write("%g,%g,%g,%.4f,%.4f\n" % (r[0], r[1], r[2], 100 * r[6] / eh, 100 * e / eh))
        rms, worst, mean, n = compare(rows, ref)
        ok = rms <= args.tolerance
        print(
            "%s: %d points (%d compared), work plane %.2f m, E_h %.0f lx; mean DF ours %.3f %%, "
            "Radiance %.3f %%; relative difference: RMS %.2f %%, mean %+.2f %%, max %+.2f %% -> %s"
            % (
                scene, len(rows), n, height, eh,
                100 * statistics.mean(r[6] for r in rows) / eh, 100 * statistics.mean(ref) / eh,
                100 * rms, 100 * mean, 100 * worst, "ok" if ok else "OVER %.0f %%" % (100 * args.tolerance),
            )
        )
        print("  radiance: gensky -ang 45 0 -c -B %g -g 0; %s" % (eh, cmd))
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
