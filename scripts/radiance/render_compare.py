#!/usr/bin/env python3
"""Compares `provis render` with Radiance pixel for pixel (DESIGN §6, docs/render.md).

For each scene and camera: `provis render SCENE --camera ... --size WxH -o ours.hdr` (each
pixel the luminance of the surface its centre ray meets, cd/m² per channel); the scene is
converted with `provis convert SCENE OUT.rad` (our photometric units per channel), compiled
with `oconv`, and Radiance traces the same view: `vwrays -ff -pa 0` makes the rays through
the pixel centres of the `-vtv` view that `provis render` prints in its header (Radiance's
own view code, so the cameras are checked too), and `rtrace -ff` gives their radiance with
the ambient calculation below (irradiance caching, which rpict uses too; `rtrace -n` runs
on every core). Per pixel, the relative difference of the Rec. 709 luminance
(ours − Radiance) / Radiance is taken over the pixels whose Radiance luminance is at least
1 % of the median (the open front of the Cornell box sees nothing); the median and the
95th percentile of its absolute value are reported, also without the pixels on an edge (a
4-neighbour more than 25 % apart in Radiance's picture, where a pixel's one ray decides
between two surfaces).

    python3 scripts/radiance/render_compare.py [--scene SCENE@CAMERA ...] [--size 64x64]
        [--shading gather] [--ab 6] [--ad 512] [--as 128] [--aa 0.1] [--ar 128]
        [--median 0.03] [--p95 0.15] [--release] [--keep DIR]

CAMERA is `x,y,z,tx,ty,tz,fov` or `viewpoint=NAME`. Exit status 1 when a scene's median
or 95th percentile (all pixels) is over its limit. Installs pyradiance when missing, as
compare.py does.
"""

import argparse
import array
import math
import os
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare import REC709, ROOT, provis_bin, radiance_bin  # noqa: E402

DEFAULT_SCENES = [
    "examples/cornell-box.wrl@0.278,0.273,-0.8,0.278,0.273,0.3,40",
    "examples/office.wrl@viewpoint=Entrance",
]


def read_hdr(path):
    """(width, height, header lines, [luminance per pixel]) of a Radiance RGBE picture
    (new RLE or flat scanlines), rows top to bottom."""
    data = open(path, "rb").read()
    end = data.index(b"\n\n")
    header = data[:end].decode("latin-1").splitlines()
    rest = data[end + 2:]
    nl = rest.index(b"\n")
    res = rest[:nl].split()
    if len(res) != 4 or res[0] != b"-Y" or res[2] != b"+X":
        raise ValueError("%s: only -Y h +X w pictures" % path)
    h, w = int(res[1]), int(res[3])
    p = nl + 1
    lum = []
    for _ in range(h):
        scan = [[0, 0, 0, 0] for _ in range(w)]
        if 8 <= w <= 0x7FFF and rest[p] == 2 and rest[p + 1] == 2 and rest[p + 2] < 128:
            p += 4
            for c in range(4):
                x = 0
                while x < w:
                    n = rest[p]
                    p += 1
                    if n > 128:
                        v = rest[p]
                        p += 1
                        for _ in range(n - 128):
                            scan[x][c] = v
                            x += 1
                    else:
                        for _ in range(n):
                            scan[x][c] = rest[p]
                            p += 1
                            x += 1
        else:
            for x in range(w):
                scan[x] = list(rest[p:p + 4])
                p += 4
        for r, g, b, e in scan:
            if e == 0:
                lum.append(0.0)
            else:
                f = math.ldexp(1.0, e - 136)
                lum.append(sum(wt * (v + 0.5) * f for v, wt in zip((r, g, b), REC709)))
    return w, h, header, lum


def radiance_pixels(provis, bindir, libdir, scene, view, w, h, args, work):
    """Radiance's luminance through the pixel centres of `view` (vwrays | rtrace)."""
    rad = os.path.join(work, os.path.basename(scene) + ".rad")
    octree = rad + ".oct"
    subprocess.run([provis, "convert", scene, rad, "--format", "radiance"], check=True)
    env = dict(os.environ, RAYPATH=".:" + libdir)
    with open(octree, "wb") as f:
        subprocess.run([os.path.join(bindir, "oconv"), rad], check=True, stdout=f, env=env)
    vw = [os.path.join(bindir, "vwrays"), "-ff", "-pa", "0", "-x", str(w), "-y", str(h)] + view.split()
    rays = subprocess.run(vw, check=True, capture_output=True, env=env).stdout
    if len(rays) != 24 * w * h:
        raise RuntimeError("vwrays gave %d rays for %d pixels" % (len(rays) // 24, w * h))
    ambient = os.path.join(work, os.path.basename(scene) + ".amb")
    cmd = [
        os.path.join(bindir, "rtrace"), "-ff", "-h", "-ov",
        "-ab", str(args.ab), "-ad", str(args.ad), "-as", str(args.as_), "-aa", str(args.aa),
        "-ar", str(args.ar), "-af", ambient, "-lw", str(args.lw), "-lr", "-" + str(4 * args.ab),
        "-dj", "0", "-ds", "0.02", "-dt", "0", "-dc", "1", "-dr", "3",
        "-n", str(args.jobs), octree,
    ]
    out = subprocess.run(cmd, input=rays, check=True, capture_output=True, env=env).stdout
    vals = array.array("f")
    vals.frombytes(out)
    if len(vals) != 3 * w * h:
        raise RuntimeError("rtrace gave %d values for %d pixels" % (len(vals) // 3, w * h))
    lum = [sum(vals[3 * k + c] * REC709[c] for c in range(3)) for k in range(w * h)]
    return lum, " ".join(cmd[:-1])


def percentile(v, q):
    s = sorted(v)
    if not s:
        return float("nan")
    k = min(len(s) - 1, max(0, int(math.ceil(q * len(s))) - 1))
    return s[k]


def compare(ours, ref, w, h):
    """|relative differences| over the pixels lit to 1 % of the median, and over those
    off the edges."""
    lit = [v for v in ref if v > 0]
    floor = 0.01 * statistics.median(lit) if lit else 0.0
    every, inner, signed = [], [], []
    for k, (a, b) in enumerate(zip(ours, ref)):
        if b <= floor:
            continue
        d = (a - b) / b
        every.append(abs(d))
        signed.append(d)
        x, y = k % w, k // w
        nbrs = [ref[k2] for k2, ok in (
            (k - 1, x > 0), (k + 1, x < w - 1), (k - w, y > 0), (k + w, y < h - 1)) if ok]
        if all(abs(n - b) <= 0.25 * b for n in nbrs):
            inner.append(abs(d))
    return every, inner, signed


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", action="append", help="SCENE@CAMERA (repeatable)")
    ap.add_argument("--size", default="64x64", help="WxH (default 64x64)")
    ap.add_argument("--shading", default="gather", choices=["gather", "textures", "elements"])
    ap.add_argument("--texel-gather", nargs="?", const="full", choices=["full", "direct"],
                    help="with --shading textures: the final gather at texels (full: direct and reflected light, the default; direct: the direct light only)")
    ap.add_argument("--ab", type=int, default=6)
    ap.add_argument("--ad", type=int, default=512)
    ap.add_argument("--as", dest="as_", type=int, default=128)
    ap.add_argument("--aa", type=float, default=0.1)
    ap.add_argument("--ar", type=int, default=128)
    ap.add_argument("--lw", type=float, default=1e-4)
    ap.add_argument("--jobs", type=int, default=2, help="rtrace processes (-n)")
    ap.add_argument("--median", type=float, default=0.03, help="limit of the median |rel. diff.|")
    ap.add_argument("--p95", type=float, default=0.15, help="limit of the 95th percentile")
    ap.add_argument("--release", action="store_true", help="build with --release")
    ap.add_argument("--keep", help="keep the pictures and scene files in this folder")
    args = ap.parse_args()
    bindir, libdir = radiance_bin()
    provis = provis_bin(args.release)
    work = args.keep or tempfile.mkdtemp(prefix="provis-render-")
    os.makedirs(work, exist_ok=True)
    failed = False
    try:
        for spec in args.scene or DEFAULT_SCENES:
            scene, _, cam = spec.partition("@")
            path = os.path.join(ROOT, scene) if not os.path.isabs(scene) else scene
            label = args.shading + (f"+gather-{args.texel_gather}" if args.texel_gather else "")
            ours_hdr = os.path.join(work, os.path.basename(scene) + ".%s.hdr" % label)
            camera = ["--viewpoint", cam[len("viewpoint="):]] if cam.startswith("viewpoint=") else ["--camera", cam]
            subprocess.run(
                [provis, "render", path] + camera
                + ["--size", args.size, "--shading", args.shading, "-o", ours_hdr]
                + (["--texel-gather", args.texel_gather] if args.texel_gather else []),
                check=True,
            )
            w, h, header, ours = read_hdr(ours_hdr)
            view = next(l for l in header if l.startswith("# VIEW=")).split("=", 1)[1]
            ref, cmd = radiance_pixels(provis, bindir, libdir, path, view, w, h, args, work)
            every, inner, signed = compare(ours, ref, w, h)
            med, p95 = statistics.median(every), percentile(every, 0.95)
            ok = med <= args.median and p95 <= args.p95
            failed |= not ok
            print(
                "%s (%s, %d x %d): %d pixels compared; |relative difference| median %.2f %%, "
                "95th percentile %.2f %%, mean signed %+.2f %%; off edges (%d pixels) median "
                "%.2f %%, 95th %.2f %%; mean luminance ours %.2f, Radiance %.2f cd/m2 -> %s"
                % (
                    scene, label, w, h, len(every), 100 * med, 100 * p95,
                    100 * statistics.mean(signed), len(inner), 100 * statistics.median(inner),
                    100 * percentile(inner, 0.95), statistics.mean(ours), statistics.mean(ref),
                    "ok" if ok else "OVER (limits %.0f %%, %.0f %%)" % (100 * args.median, 100 * args.p95),
                )
            )
            print("  view: %s" % view)
            print("  radiance: %s" % cmd)
            if args.keep:
                with open(os.path.join(work, os.path.basename(scene) + ".pixels.csv"), "w") as f:
                    f.write("x,y,ours_cd_m2,radiance_cd_m2\n")
                    for k, (a, b) in enumerate(zip(ours, ref)):
                        f.write("%d,%d,%.6g,%.6g\n" % (k % w, k // w, a, b))
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
