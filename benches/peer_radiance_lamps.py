#!/usr/bin/env python3
"""Electric-light cross-check of Lambert against Radiance (rtrace -I), at surface sensors.

    pip install pyradiance
    python3 benches/peer_radiance_lamps.py SCENE.gltf SENSORS.pts REFERENCE.csv [--ab 8] [--ad 1024]
        [--emissive-scale 179] [--processes 2] [--out RADIANCE.csv]

SENSORS.pts has a point and a direction a line (glTF axes); REFERENCE.csv the converged
illuminance at them, one value a line after its header (the stored Mitsuba reference,
benches/reference/office_surface_mitsuba.csv). The glTF is converted as Lambert reads it
by peer_radiance.write_geometry with its lamps: emissive materials as `light` of the emissive
factor times KHR_materials_emissive_strength (the shared Radiance office's lamps are in
Radiance's W/sr/m2, which Lambert reads with --emissive-scale 179 as cd/m2). rtrace runs without the
irradiance cache (-aa 0) at -ab bounces and -ad divisions, every lamp shadow-tested (-dt 0 -dc
1) with jittered, fine samples (-dj 0.7 -ds 0.05) unless told otherwise. Prints the RMS, bias and maximum of
(Radiance - reference) / max(reference, 10% of the mean), the metric of docs/benchmarks.md.
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_radiance import EFFICACY, radiance_env, to_rad, write_geometry  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("sensors")
    ap.add_argument("reference")
    ap.add_argument("--ab", type=int, default=8)
    ap.add_argument("--ad", type=int, default=1024)
    ap.add_argument("--emissive-scale", type=float, default=179.0)
    ap.add_argument("--processes", type=int, default=2)
    # The direct settings default to every source shadow-tested, with jittered and fine source
    # samples: under Radiance's own defaults (-dt 0.05 -dc 0.5 -dj 0 -ds 0.2) the office's
    # 724 weak lamp facets went untested, and its sensors read 6.2% RMS off at any -ad.
    ap.add_argument("--dj", type=float, default=0.7, help="rtrace -dj: source jitter (Radiance's default 0)")
    ap.add_argument("--ds", type=float, default=0.05, help="rtrace -ds: source subdivision (Radiance's 0.2)")
    ap.add_argument("--dt", type=float, default=0.0,
                    help="rtrace -dt: sources below this share are not shadow-tested (Radiance's 0.05)")
    ap.add_argument("--dc", type=float, default=1.0, help="rtrace -dc: direct certainty (Radiance's 0.5)")
    ap.add_argument("--lift", type=float, default=0.0,
                    help="move each sensor this many metres along its direction (rtrace does not offset)")
    ap.add_argument("--out")
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="lambert-radiance-lamps-")
    rad = write_geometry(args.scene, folder, glass_ior=1.52, lamps=True)
    octree = os.path.join(folder, "scene.oct")
    with open(octree, "wb") as f:
        subprocess.run(["oconv", rad], stdout=f, check=True, env=radiance_env())
    points = []
    for line in open(args.sensors):
        v = line.split()
        if len(v) == 6 and not line.startswith("#"):
            d = to_rad(tuple(map(float, v[3:])))
            p = tuple(a + args.lift * b for a, b in zip(to_rad(tuple(map(float, v[:3]))), d))
            points.append("%r %r %r %r %r %r" % (p + d))
    out = subprocess.run(
        ["rtrace", "-h", "-I", "-w", "-n", str(args.processes), "-ab", str(args.ab), "-aa", "0",
         "-ad", str(args.ad), "-as", str(args.ad // 4), "-lw", "1e-6", "-dj", str(args.dj),
         "-ds", str(args.ds), "-dt", str(args.dt), "-dc", str(args.dc), octree],
        input="\n".join(points) + "\n", capture_output=True, text=True, env=radiance_env())
    if out.returncode != 0:
        sys.exit("rtrace failed: %s" % out.stderr)
    # Radiance's W/m2 per channel to lux (its own luminous efficacy, 179 lm/W), times the
    # factor by which Lambert's run scaled the lamps over Radiance's units.
    scale = args.emissive_scale / EFFICACY
    theirs = []
    for line in out.stdout.split("\n"):
        if line.strip():
            r, g, b = map(float, line.split()[:3])
            theirs.append(scale * EFFICACY * (0.265 * r + 0.670 * g + 0.065 * b))
    ref_lines = [l.strip() for l in open(args.reference) if l.strip() and not l.startswith("#")]
    ref = [float(x.split(",")[0]) for x in ref_lines[1:]]
    if len(ref) != len(theirs):
        sys.exit("%d reference values, %d readings" % (len(ref), len(theirs)))
    mean = sum(ref) / len(ref)
    e = [(v - r) / max(r, 0.1 * mean) for v, r in zip(theirs, ref)]
    rms = math.sqrt(sum(x * x for x in e) / len(e))
    if args.out:
        with open(args.out, "w") as f:
            f.write("illuminance_lux\n" + "".join("%.6f\n" % v for v in theirs))
    print("radiance -ab %d -ad %d -aa 0 -dj %g -ds %g -dt %g -dc %g: %d sensors, mean %.2f lux (reference %.2f), RMS %.2f%%, bias %+.2f%%, max %.1f%%" % (
        args.ab, args.ad, args.dj, args.ds, args.dt, args.dc, len(theirs), sum(theirs) / len(theirs), mean, 100 * rms, 100 * sum(e) / len(e),
        100 * max(abs(x) for x in e)))


if __name__ == "__main__":
    main()
