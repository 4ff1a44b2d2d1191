#!/usr/bin/env python3
"""Cross-check Lambert's sensor illuminance against Mitsuba 3 (an unbiased path tracer).

    pip install mitsuba
    python3 benches/peer_mitsuba.py SCENE.gltf SENSORS.pts [LAMBERT.csv] [--emissive-scale F] [--spp N] [--out FILE]

The glTF is converted as Lambert reads it: world-space triangles (node transforms applied),
diffuse reflectance baseColor x (1 - metallic) clamped to 0.99, `doubleSided` as a two-sided
BSDF, KHR_materials_transmission as a `thindielectric` pane, emission emissiveFactor x KHR_materials_emissive_strength x scale as a one-sided area
emitter, KHR_lights_punctual point lights as Mitsuba point emitters (W/sr read as cd). Each
sensor is a 1 mm disk with a `null` BSDF (it blocks nothing) carrying an `irradiancemeter`,
rendered with the `path` integrator to unlimited depth. Radiance in cd/m2 in, illuminance in
lux out. Prints one line per sensor and the RMS and maximum relative differences.

`--constant-environment L` adds a uniform environment (a uniform sky whose ground is as bright);
`--no-lamps` leaves the model's own lights out, as a daylight study does.

A double-sided emitter becomes two one-sided ones, back to back 10 um apart. `--out FILE`
writes the reference values; without LAMBERT.csv the script only computes them.

Limits: spot and directional lights are refused rather than converted wrongly.
"""
import argparse
import math
import os
import sys
import tempfile

import mitsuba as mi

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_triangles import behind, diffuse_reflectance, load  # noqa: E402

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
        strength = mat.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
        emission = [c * strength * emissive_scale for c in mat.get("emissiveFactor", [0, 0, 0])]
        emits = max(emission) > 0 and lamps
        shape = {"type": "obj", "filename": write_obj(folder, "m%d" % (mat_index + 1), tris),
                 "face_normals": True, "bsdf": bsdf}
        if emits:
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": emission}}
            if mat.get("doubleSided"):
                # Lambert emits from both faces of a double-sided emitter; Mitsuba's area lights
                # are one-sided, so the back face is a second, reversed copy 10 um behind it (a
                # ray from either side meets the copy that faces it first).
                scene["shape%d_back" % (mat_index + 1)] = {
                    "type": "obj", "filename": write_obj(folder, "m%d_back" % (mat_index + 1), [behind(t, 1e-5) for t in tris]),
                    "face_normals": True, "bsdf": bsdf, "emitter": dict(shape["emitter"])}
        scene["shape%d" % (mat_index + 1)] = shape
    return scene


def write_obj(folder, name, tris):
    path = os.path.join(folder, name + ".obj")
    with open(path, "w") as f:
        for t in tris:
            for p in t:
                f.write("v %r %r %r\n" % p)
        for k in range(len(tris)):
            f.write("f %d %d %d\n" % (3 * k + 1, 3 * k + 2, 3 * k + 3))
    return path


def read_points(path):
    with open(path) as f:
        rows = [l.split("#")[0].split() for l in f]
    return [tuple(map(float, r)) for r in rows if r]


def meter(position, direction, spp):
    """A 1 mm disk at `position` facing `direction`, carrying an irradiance meter; its `null`
    BSDF blocks nothing."""
    x, yy, z = position
    n = math.sqrt(sum(c * c for c in direction))
    d = [c / n for c in direction]
    up = [0, 0, 1] if abs(d[2]) < 0.9 else [1, 0, 0]
    return {
        "type": "disk", "bsdf": {"type": "null"},
        "to_world": T().look_at(origin=[x, yy, z], target=[x + d[0], yy + d[1], z + d[2]], up=up) @ T().scale(1e-3),
        "sensor": {"type": "irradiancemeter", "sampler": {"type": "independent", "sample_count": spp},
                   "film": {"type": "hdrfilm", "width": 1, "height": 1, "rfilter": {"type": "box"},
                            "pixel_format": "rgb"}},
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("points")
    ap.add_argument("lambert_csv", nargs="?", help="Lambert's --points-out CSV to compare with")
    ap.add_argument("--emissive-scale", type=float, default=1.0)
    ap.add_argument("--spp", type=int, default=16384)
    ap.add_argument("--no-lamps", action="store_true", help="leave out punctual lights and emission (daylight only)")
    ap.add_argument("--constant-environment", type=float, default=0.0, metavar="L",
                    help="a uniform environment of luminance L cd/m2 in every direction (a uniform sky with a ground as bright)")
    ap.add_argument("--out", help="write Mitsuba's illuminance per sensor (lux, one per line after a header)")
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="lambert-mitsuba-")
    scene = convert(args.scene, args.emissive_scale, folder, lamps=not args.no_lamps)
    if args.constant_environment > 0:
        scene["environment"] = {"type": "constant", "radiance": {"type": "rgb", "value": [args.constant_environment] * 3}}
    sensors = read_points(args.points)
    # The shapes, emitters and integrator are instantiated once and shared by one small scene
    # per meter (Mitsuba 3.9 refuses two irradiance meters in one scene).
    parts = {k: v if isinstance(v, str) else mi.load_dict(v) for k, v in scene.items()}
    lambert = None
    if args.lambert_csv:
        with open(args.lambert_csv) as f:
            lambert = [float(l.split(",")[0]) for l in f.readlines()[1:]]
    y = lambda c: 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
    theirs = []
    for k, (x, yy, z, _, _, _) in enumerate(sensors):
        s = mi.load_dict(dict(parts, meter=meter((x, yy, z), sensors[k][3:], args.spp)))
        value = y(mi.render(s, spp=args.spp).array)
        theirs.append(value)
        if lambert:
            print("%3d  %8.3f %8.3f %8.3f   lambert %10.4f  mitsuba %10.4f  %+6.2f%%" % (
                k, x, yy, z, lambert[k], value, 100 * (lambert[k] - value) / max(value, 1e-12)), flush=True)
        else:
            print("%3d  %8.3f %8.3f %8.3f   mitsuba %10.4f" % (k, x, yy, z, value), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            f.write("mitsuba_lux  # Mitsuba %s path, %d spp, %s\n" % (mi.__version__, args.spp, os.path.basename(args.scene)))
            for v in theirs:
                f.write("%.6g\n" % v)
    if lambert:
        ours = lambert
        mean = sum(theirs) / len(theirs)
        rms = math.sqrt(sum((a - b) ** 2 for a, b in zip(ours, theirs)) / len(theirs)) / mean
        big = [abs(a - b) / b for a, b in zip(ours, theirs) if b > 0.1 * mean]
        print("sensors %d  mean mitsuba %.4f lux  mean lambert %.4f lux  RMS %.2f%% of mean  max %.2f%%" % (
            len(theirs), mean, sum(ours) / len(ours), 100 * rms, 100 * max(big)))


if __name__ == "__main__":
    main()
