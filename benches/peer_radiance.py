#!/usr/bin/env python3
"""Daylight-factor cross-check of Lambert against Radiance (rtrace -I under gensky -c).

    pip install pyradiance
    python3 benches/peer_radiance.py SCENE.gltf LAMBERT.csv [--ab 10] [--ad 4096] [--glass-ior 1.52]

LAMBERT.csv is a study's (or bake's) sensor CSV with a `daylight_factor_percent` column, made
under the CIE overcast sky of 10000 lux with ground reflectance 0.2, for example:

    lambert study --scene models/side_office.gltf --sky cie-overcast --out df
    python3 benches/peer_radiance.py models/side_office.gltf df/daylight_factor_work_plane.csv

The glTF is converted as Lambert reads it (benches/gltf_triangles.py): world triangles,
`plastic` of the diffuse reflectance, and `KHR_materials_transmission` materials as Radiance
`glass` whose normal transmittance is the non-absorbing pane's (Radiance's glass has index
1.52: bake the Lambert side with `"glazing": [{"material": ..., "ior": 1.52}]` for the same
pane). Axes: glTF (x, y, z) is Radiance (x, -z, y), so glTF -Z (Lambert's north) is
Radiance's north, +Y. Lamps and emission are left out: a daylight factor is sky only. Radiance
surfaces are two-sided; Lambert's one-sided walls are black behind, which only the outside
sees.

The sky is `gensky -ang 45 0 -c -B 55.866` (10000 lux diffuse horizontal, 179 lm/W) with the
ground glow of gensky's own ground brightness. rtrace runs without the irradiance cache (-aa 0),
as the task notes ask, at -ab bounces. Prints one line per sensor and the RMS and maximum
relative differences.
"""
import argparse
import csv
import math
import os
import subprocess
import sys
import tempfile

import pyradiance

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_triangles import behind, diffuse_reflectance, load  # noqa: E402

E_H = 10_000.0
EFFICACY = 179.0


def to_rad(p):
    return (p[0], -p[2], p[1])


def pane_transmittance(n):
    r = ((n - 1) / (n + 1)) ** 2
    return (1 - r) / (1 + r)


def transmissivity(tau):
    """Radiance glass transmissivity for a normal transmittance tau (Radiance reference manual)."""
    return (math.sqrt(0.8402528435 + 0.0072522239 * tau * tau) - 0.9166530661) / 0.0036261119 / tau


def write_geometry(path, folder, glass_ior, lamps=False):
    """The glTF's triangles as Radiance polygons in `folder`/scene.rad (see the module doc).
    With `lamps`, emissive materials are Radiance `light` of the emissive factor times
    KHR_materials_emissive_strength, a double-sided one with a reversed copy 10 um behind it
    (as peer_mitsuba.py makes it); without, emission is left out."""
    doc, tris_by_material, _ = load(path)
    lines = []
    for mat_index, tris in tris_by_material.items():
        mat = doc["materials"][mat_index] if mat_index >= 0 else {}
        name = "m%d" % (mat_index + 1)
        transmission = mat.get("extensions", {}).get("KHR_materials_transmission", {}).get("transmissionFactor", 0.0)
        strength = mat.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
        emission = [c * strength for c in mat.get("emissiveFactor", [0, 0, 0])]
        if lamps and max(emission) > 0:
            lines.append("void light %s 0 0 3 %.6f %.6f %.6f" % ((name,) + tuple(emission)))
            if mat.get("doubleSided"):
                tris = list(tris) + [behind(t, 1e-5) for t in tris]
        elif transmission > 0:
            tn = transmissivity(transmission * pane_transmittance(glass_ior))
            lines.append("void glass %s 0 0 3 %.6f %.6f %.6f" % (name, tn, tn, tn))
        else:
            r, g, b = diffuse_reflectance(doc, mat_index)
            lines.append("void plastic %s 0 0 5 %.6f %.6f %.6f 0 0" % (name, r, g, b))
        for k, t in enumerate(tris):
            pts = " ".join("%.7f %.7f %.7f" % to_rad(p) for p in t)
            lines.append("%s polygon %s_%d 0 0 9 %s" % (name, name, k, pts))
    rad = os.path.join(folder, "scene.rad")
    with open(rad, "w") as f:
        f.write("\n".join(lines) + "\n")
    return rad


def write_scene(path, folder, glass_ior, sky_model, ground):
    rad = write_geometry(path, folder, glass_ior)
    sky = os.path.join(folder, "sky.rad")
    with open(sky, "w") as f:
        if sky_model == "cie-overcast":
            f.write(run(["gensky", "-ang", "45", "0", "-c", "-B", "%.4f" % (E_H / EFFICACY), "-g", "%g" % ground]))
            f.write("skyfunc glow sky_glow 0 0 4 1 1 1 0\nsky_glow source sky 0 0 4 0 0 1 180\n")
            f.write("skyfunc glow ground_glow 0 0 4 1 1 1 0\nground_glow source ground 0 0 4 0 0 -1 180\n")
        else:
            # Uniform sky of E_H on the horizontal, and a ground of reflectance `ground` lit by it.
            l_sky, l_ground = E_H / math.pi / EFFICACY, ground * E_H / math.pi / EFFICACY
            f.write("void glow sky_glow 0 0 4 %.6f %.6f %.6f 0\nsky_glow source sky 0 0 4 0 0 1 180\n" % ((l_sky,) * 3))
            f.write("void glow ground_glow 0 0 4 %.6f %.6f %.6f 0\nground_glow source ground 0 0 4 0 0 -1 180\n" % ((l_ground,) * 3))
    return sky, rad


def radiance_env():
    env = dict(os.environ)
    env["PATH"] = str(pyradiance.BINPATH) + os.pathsep + env.get("PATH", "")
    env["RAYPATH"] = "." + os.pathsep + os.path.join(os.path.dirname(pyradiance.__file__), "lib")
    return env


def read_sensors(path):
    """A Lambert CSV's rows, and its sensors as Radiance `x y z dx dy dz` lines."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    points = []
    for r in rows:
        p = to_rad((float(r["x"]), float(r["y"]), float(r["z"])))
        d = to_rad((float(r["dx"]), float(r["dy"]), float(r["dz"])))
        points.append("%r %r %r %r %r %r" % (p + d))
    return rows, points


def run(cmd, stdin=None):
    out = subprocess.run(cmd, input=stdin, capture_output=True, text=True, env=radiance_env())
    if out.returncode != 0:
        sys.exit("%s failed: %s" % (cmd[0], out.stderr))
    return out.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("lambert_csv")
    ap.add_argument("--ab", type=int, default=10)
    ap.add_argument("--ad", type=int, default=4096)
    ap.add_argument("--glass-ior", type=float, default=1.52)
    ap.add_argument("--sky", choices=["cie-overcast", "uniform"], default="cie-overcast")
    ap.add_argument("--ground-reflectance", type=float, default=0.2)
    ap.add_argument("--lw", type=float, default=-1e-6, help="rtrace -lw; negative: Russian roulette, unbiased")
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="lambert-radiance-")
    sky, rad = write_scene(args.scene, folder, args.glass_ior, args.sky, args.ground_reflectance)
    octree = os.path.join(folder, "scene.oct")
    with open(octree, "wb") as f:
        subprocess.run(["oconv", sky, rad], stdout=f, check=True, env=radiance_env())
    rows, points = read_sensors(args.lambert_csv)
    out = run(["rtrace", "-h", "-I", "-w", "-ab", str(args.ab), "-aa", "0", "-ad", str(args.ad),
               "-as", str(args.ad // 4), "-lw", str(args.lw), octree], "\n".join(points) + "\n")
    theirs = []
    for line in out.split("\n"):
        if line.strip():
            r, g, b = map(float, line.split()[:3])
            theirs.append(100 * EFFICACY * (0.265 * r + 0.670 * g + 0.065 * b) / E_H)
    ours = [float(r["daylight_factor_percent"]) for r in rows]
    for k, (a, b) in enumerate(zip(ours, theirs)):
        print("%3d  %s  lambert DF %7.3f%%  radiance DF %7.3f%%  %+6.2f%%" % (
            k, " ".join("%.2f" % float(rows[k][c]) for c in ("x", "y", "z")), a, b, 100 * (a - b) / max(b, 1e-12)))
    mean = sum(theirs) / len(theirs)
    rms = math.sqrt(sum((a - b) ** 2 for a, b in zip(ours, theirs)) / len(theirs)) / mean
    worst = max(abs(a - b) / b for a, b in zip(ours, theirs) if b > 0)
    print("sensors %d  mean DF radiance %.3f%%  lambert %.3f%%  RMS %.2f%% of mean  max %.2f%%  (-ab %d -ad %d -aa 0 -lw %g)" % (
        len(theirs), mean, sum(ours) / len(ours), 100 * rms, 100 * worst, args.ab, args.ad, args.lw))


if __name__ == "__main__":
    main()
