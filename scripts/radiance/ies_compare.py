#!/usr/bin/env python3
"""Compares measured luminaires with Radiance's ies2rad (DESIGN §6, docs/validation.md).

Writes a room (4 m x 4 m x 2.8 m; floor, walls, ceiling reflecting 0.2, 0.5, 0.7) lit by
library luminaires through their IES files, each at a photometric-centre Transform
(`provis:photometry=FILE`: γ = 0 along local −Y, C = 0 along +X, C = 90° along −Z), one of
them turned; `provis illuminance` gives our work-plane grid (compare.py's). For Radiance the
room goes through `provis convert` (geometry only: the export writes no distribution) and
each luminaire through `ies2rad -dm -i 0.01 -c 1 1 1 -m 179` (a 1 cm illum sphere at the
photometric centre, white, in our units: ies2rad divides by 179 lm/W, the export does not),
placed with `xform -rx -90` (ies2rad's nadir −Z and C = 90° +Y onto our −Y and −Z), then
the Transform's own rotation and translation; `rtrace -I -ab 8 -aa 0 -ad 4096` at the same
points. Reports the RMS, mean and worst relative difference over points lit to 5 % of the
median; exit 1 over --tolerance.

    python3 scripts/radiance/ies_compare.py [--grid 8] [--height 0.8] [--tolerance 0.05]
        [--release] [--keep DIR]
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare import ROOT, compare, ours_provis, provis_bin, radiance_bin, rtrace_lux  # noqa: E402

# (file in library/, translation, rotation axis and angle in degrees or None)
LUMINAIRES = [
    ("ceiling-panel-600/ceiling-panel-600.ies", (1.3, 2.75, 2.0), None),
    ("floor-lamp/floor-lamp.ies", (3.2, 1.7, 1.0), None),
    ("desk-lamp/desk-lamp.ies", (2.8, 1.4, 2.8), ((1.0, 0.0, 0.0), 35.0)),
]

SIZE = (4.0, 2.8, 4.0)
REFLECTANCE = {"floor": 0.2, "walls": 0.5, "ceiling": 0.7}


def room_vrml():
    """The room's VRML, surfaces facing in, and its luminaires."""
    x, h, z = SIZE
    faces = [
        ("floor", [(0, 0, 0), (0, 0, z), (x, 0, z), (x, 0, 0)]),
        ("ceiling", [(0, h, 0), (x, h, 0), (x, h, z), (0, h, z)]),
        ("walls", [(0, 0, 0), (x, 0, 0), (x, h, 0), (0, h, 0)]),
        ("walls", [(0, 0, z), (0, h, z), (x, h, z), (x, 0, z)]),
        ("walls", [(0, 0, 0), (0, h, 0), (0, h, z), (0, 0, z)]),
        ("walls", [(x, 0, 0), (x, 0, z), (x, h, z), (x, h, 0)]),
    ]
    out = ["#VRML V2.0 utf8\n"]
    for name, pts in faces:
        r = REFLECTANCE[name]
        out.append(
            "Shape { appearance Appearance { material Material { diffuseColor %g %g %g } }\n"
            "  geometry IndexedFaceSet { coord Coordinate { point [ %s ] } coordIndex [ 0 1 2 3 -1 ] } }\n"
            % (r, r, r, ", ".join("%g %g %g" % p for p in pts))
        )
    for k, (path, t, rot) in enumerate(LUMINAIRES):
        rotation = "rotation %g %g %g %.9f " % (rot[0] + (rot[1] * 3.141592653589793 / 180,)) if rot else ""
        out.append(
            'DEF Luminaire%d Transform { translation %g %g %g %schildren [ WorldInfo { info [ "provis:photometry=%s" ] } ] }\n'
            % (k + 1, t[0], t[1], t[2], rotation, os.path.basename(path))
        )
    return "".join(out)


def radiance(provis, bindir, libdir, scene, rows, args, work):
    rad = os.path.join(work, "room.rad")
    subprocess.run([provis, "convert", scene, rad, "--format", "radiance"], check=True)
    env = dict(os.environ, RAYPATH=".:" + libdir + os.pathsep + work)
    whole = os.path.join(work, "room-and-luminaires.rad")
    with open(whole, "w") as f:
        f.write("!cat %s\n" % rad)
        for k, (path, t, rot) in enumerate(LUMINAIRES):
            name = "lum%d" % (k + 1)
            subprocess.run(
                [os.path.join(bindir, "ies2rad"), "-dm", "-i", "0.01", "-c", "1", "1", "1",
                 "-m", "179", "-l", work, "-o", name, os.path.join(work, os.path.basename(path))],
                check=True, cwd=work, env=env, capture_output=True,
            )
            turn = []
            if rot:
                axis, deg = rot
                turn = ["-r" + "xyz"[axis.index(1.0)], repr(deg)]
            f.write("!%s -rx -90 %s -t %r %r %r %s.rad\n"
                    % (os.path.join(bindir, "xform"), " ".join(turn), t[0], t[1], t[2], name))
    octree = whole + ".oct"
    with open(octree, "wb") as f:
        subprocess.run([os.path.join(bindir, "oconv"), whole], check=True, stdout=f, cwd=work,
                       env=dict(env, PATH=bindir + os.pathsep + env.get("PATH", "")))
    return rtrace_lux(bindir, dict(env), octree, [r[:6] for r in rows], args)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grid", type=int, default=8)
    ap.add_argument("--height", type=float, default=0.8)
    ap.add_argument("--ab", type=int, default=8)
    ap.add_argument("--ad", type=int, default=4096)
    ap.add_argument("--lw", type=float, default=1e-5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tolerance", type=float, default=0.05)
    ap.add_argument("--release", action="store_true")
    ap.add_argument("--keep")
    args = ap.parse_args()
    bindir, libdir = radiance_bin()
    provis = provis_bin(args.release)
    work = args.keep or tempfile.mkdtemp(prefix="provis-ies-")
    os.makedirs(work, exist_ok=True)
    try:
        for path, _, _ in LUMINAIRES:
            shutil.copy(os.path.join(ROOT, "library", path), work)
        scene = os.path.join(work, "ies-room.wrl")
        with open(scene, "w") as f:
            f.write(room_vrml())
        rows = ours_provis(provis, scene, args.grid, args.height, work)
        ref, cmd = radiance(provis, bindir, libdir, scene, rows, args, work)
        with open(os.path.join(work, "ies-room.csv"), "w") as f:
            f.write("x,y,z,ours_lux,radiance_lux\n")
            for r, e in zip(rows, ref):
                f.write("%g,%g,%g,%.6g,%.6g\n" % (r[0], r[1], r[2], r[6], e))
        rms, worst, mean, n = compare(rows, ref)
        ok = rms <= args.tolerance
        print(
            "ies-room (%d luminaires from library/*.ies): %d points (%d compared), work plane %.2f m; "
            "mean lux ours %.1f, Radiance %.1f; relative difference: RMS %.2f %%, mean %+.2f %%, "
            "max %+.2f %% -> %s"
            % (len(LUMINAIRES), len(rows), n, args.height, statistics.mean(r[6] for r in rows),
               statistics.mean(ref), 100 * rms, 100 * mean, 100 * worst,
               "ok" if ok else "OVER %.0f %%" % (100 * args.tolerance))
        )
        print("  radiance: ies2rad -dm -i 0.01 -c 1 1 1 -m 179; %s" % cmd)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
