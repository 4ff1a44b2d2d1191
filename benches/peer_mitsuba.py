#!/usr/bin/env python3
"""Cross-check Lambert's sensor illuminance against Mitsuba 3 (an unbiased path tracer).

    pip install mitsuba
    python3 benches/peer_mitsuba.py SCENE.gltf SENSORS.pts LAMBERT.csv [--emissive-scale F] [--spp N]

The glTF is converted as Lambert reads it: world-space triangles (node transforms applied),
diffuse reflectance baseColor x (1 - metallic) clamped to 0.99, `doubleSided` as a two-sided
BSDF, KHR_materials_transmission as a `thindielectric` pane, emission emissiveFactor x KHR_materials_emissive_strength x scale as a one-sided area
emitter, KHR_lights_punctual point lights as Mitsuba point emitters (W/sr read as cd). Each
sensor is a 1 mm disk with a `null` BSDF (it blocks nothing) carrying an `irradiancemeter`,
rendered with the `path` integrator to unlimited depth. Radiance in cd/m2 in, illuminance in
lux out. Prints one line per sensor and the RMS and maximum relative differences.

`--constant-environment L` adds a uniform environment (a uniform sky whose ground is as bright);
`--no-lamps` leaves the model's own lights out, as a daylight study does.

Limits: double-sided emitters (Mitsuba's area lights are one-sided) and spot or directional
lights are refused rather than converted wrongly.
"""
import argparse
import math
import os
import sys
import tempfile

import mitsuba as mi

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_triangles import diffuse_reflectance, load  # noqa: E402

mi.set_variant("scalar_rgb")
T = mi.ScalarTransform4f

def convert(path, emissive_scale, folder, lamps=True):
    doc, tris_by_material, lights = load(path)
    if not lamps:
        lights = []
    scene = {"type": "scene", "integrator": {"type": "path", "max_depth": -1}}
    for k, (l, position) in enumerate(lights):
        if l["type"] != "point":
            sys.exit("only point lights are converted, not %s" % l["type"])
        c = [x * l.get("intensity", 1.0) for x in l.get("color", [1, 1, 1])]
        scene["light%d" % k] = {"type": "point", "position": list(position),
                                "intensity": {"type": "rgb", "value": c}}
    for mat_index, tris in tris_by_material.items():
        mat = doc["materials"][mat_index] if mat_index >= 0 else {}
        rho = diffuse_reflectance(doc, mat_index)
        bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": rho}}
        if mat.get("doubleSided"):
            bsdf = {"type": "twosided", "material": bsdf}
        ext = mat.get("extensions", {})
        if ext.get("KHR_materials_transmission", {}).get("transmissionFactor", 0) > 0:
            # A pane: both interfaces and the reflections between them (Lambert's glazing.rs).
            bsdf = {"type": "thindielectric", "int_ior": ext.get("KHR_materials_ior", {}).get("ior", 1.5), "ext_ior": 1.0}
        obj = os.path.join(folder, "m%d.obj" % (mat_index + 1))
        with open(obj, "w") as f:
            for t in tris:
                for p in t:
                    f.write("v %r %r %r\n" % p)
            for k in range(len(tris)):
                f.write("f %d %d %d\n" % (3 * k + 1, 3 * k + 2, 3 * k + 3))
        shape = {"type": "obj", "filename": obj, "face_normals": True, "bsdf": bsdf}
        strength = mat.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
        emission = [c * strength * emissive_scale for c in mat.get("emissiveFactor", [0, 0, 0])]
        if max(emission) > 0 and lamps:
            if mat.get("doubleSided"):
                sys.exit("material %s emits on both sides; Mitsuba's area lights are one-sided" % mat.get("name"))
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": emission}}
        scene["shape%d" % (mat_index + 1)] = shape
    return scene


def read_points(path):
    with open(path) as f:
        rows = [l.split("#")[0].split() for l in f]
    return [tuple(map(float, r)) for r in rows if r]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("points")
    ap.add_argument("lambert_csv")
    ap.add_argument("--emissive-scale", type=float, default=1.0)
    ap.add_argument("--spp", type=int, default=16384)
    ap.add_argument("--no-lamps", action="store_true", help="leave out punctual lights and emission (daylight only)")
    ap.add_argument("--constant-environment", type=float, default=0.0, metavar="L",
                    help="a uniform environment of luminance L cd/m2 in every direction (a uniform sky with a ground as bright)")
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="lambert-mitsuba-")
    base = convert(args.scene, args.emissive_scale, folder, lamps=not args.no_lamps)
    if args.constant_environment > 0:
        base["environment"] = {"type": "constant", "radiance": {"type": "rgb", "value": [args.constant_environment] * 3}}
    sensors = read_points(args.points)
    with open(args.lambert_csv) as f:
        lambert = [float(l.split(",")[0]) for l in f.readlines()[1:]]
    y = lambda c: 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
    ours, theirs = [], []
    for k, (x, yy, z, dx, dy, dz) in enumerate(sensors):
        d = [dx, dy, dz]
        n = math.sqrt(sum(c * c for c in d))
        d = [c / n for c in d]
        up = [0, 0, 1] if abs(d[2]) < 0.9 else [1, 0, 0]
        scene = dict(base)
        scene["meter"] = {
            "type": "disk", "bsdf": {"type": "null"},
            "to_world": T().look_at(origin=[x, yy, z], target=[x + d[0], yy + d[1], z + d[2]], up=up) @ T().scale(1e-3),
            "sensor": {"type": "irradiancemeter", "sampler": {"type": "independent", "sample_count": args.spp},
                       "film": {"type": "hdrfilm", "width": 1, "height": 1, "rfilter": {"type": "box"},
                                "pixel_format": "rgb"}},
        }
        s = mi.load_dict(scene)
        value = y(mi.render(s, spp=args.spp).array)
        ours.append(lambert[k])
        theirs.append(value)
        print("%3d  %8.3f %8.3f %8.3f   lambert %10.4f  mitsuba %10.4f  %+6.2f%%" % (k, x, yy, z, lambert[k], value, 100 * (lambert[k] - value) / max(value, 1e-12)))
    mean = sum(theirs) / len(theirs)
    rms = math.sqrt(sum((a - b) ** 2 for a, b in zip(ours, theirs)) / len(theirs)) / mean
    big = [abs(a - b) / b for a, b in zip(ours, theirs) if b > 0.1 * mean]
    print("sensors %d  mean mitsuba %.4f lux  mean lambert %.4f lux  RMS %.2f%% of mean  max %.2f%%" % (
        len(theirs), mean, sum(ours) / len(ours), 100 * rms, 100 * max(big)))


if __name__ == "__main__":
    main()
