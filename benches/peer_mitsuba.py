#!/usr/bin/env python3
"""Cross-check Lambert's sensor illuminance against Mitsuba 3 (an unbiased path tracer).

    pip install mitsuba
    python3 benches/peer_mitsuba.py SCENE.gltf SENSORS.pts LAMBERT.csv [--emissive-scale F] [--spp N]

The glTF is converted as Lambert reads it: world-space triangles (node transforms applied),
diffuse reflectance baseColor x (1 - metallic) clamped to 0.99, `doubleSided` as a two-sided
BSDF, emission emissiveFactor x KHR_materials_emissive_strength x scale as a one-sided area
emitter, KHR_lights_punctual point lights as Mitsuba point emitters (W/sr read as cd). Each
sensor is a 1 mm disk with a `null` BSDF (it blocks nothing) carrying an `irradiancemeter`,
rendered with the `path` integrator to unlimited depth. Radiance in cd/m2 in, illuminance in
lux out. Prints one line per sensor and the RMS and maximum relative differences.

Limits: double-sided emitters (Mitsuba's area lights are one-sided) and spot or directional
lights are refused rather than converted wrongly.
"""
import argparse
import base64
import json
import math
import os
import struct
import sys
import tempfile

import mitsuba as mi

mi.set_variant("scalar_rgb")
T = mi.ScalarTransform4f

COMPONENT = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def load_buffers(doc, base):
    out = []
    for b in doc["buffers"]:
        uri = b["uri"]
        if uri.startswith("data:"):
            out.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            with open(os.path.join(base, uri), "rb") as f:
                out.append(f.read())
    return out


def read_accessor(doc, buffers, index):
    a = doc["accessors"][index]
    v = doc["bufferViews"][a["bufferView"]]
    fmt, size = COMPONENT[a["componentType"]]
    width = WIDTH[a["type"]]
    stride = v.get("byteStride", size * width)
    data = buffers[v["buffer"]]
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    return [struct.unpack_from("<%d%s" % (width, fmt), data, start + i * stride) for i in range(a["count"])]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def node_matrix(node):
    if "matrix" in node:
        m = node["matrix"]
        return [[m[c * 4 + r] for c in range(4)] for r in range(4)]
    t = node.get("translation", [0, 0, 0])
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    s = node.get("scale", [1, 1, 1])
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return [[r[i][0] * s[0], r[i][1] * s[1], r[i][2] * s[2], t[i]] for i in range(3)] + [[0, 0, 0, 1]]


def apply(m, p):
    return tuple(m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3] for i in range(3))


def convert(path, emissive_scale, folder):
    with open(path) as f:
        doc = json.load(f)
    buffers = load_buffers(doc, os.path.dirname(path))
    scene = {"type": "scene", "integrator": {"type": "path", "max_depth": -1}}
    tris_by_material = {}
    lights = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])

    def visit(index, parent):
        node = doc["nodes"][index]
        m = matmul(parent, node_matrix(node))
        if "mesh" in node:
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                if prim.get("mode", 4) != 4:
                    sys.exit("only triangle lists are converted")
                pos = [apply(m, p) for p in read_accessor(doc, buffers, prim["attributes"]["POSITION"])]
                idx = [i[0] for i in read_accessor(doc, buffers, prim["indices"])] if "indices" in prim else list(range(len(pos)))
                tris_by_material.setdefault(prim.get("material", -1), []).extend(
                    (pos[idx[k]], pos[idx[k + 1]], pos[idx[k + 2]]) for k in range(0, len(idx) - 2, 3))
        light = node.get("extensions", {}).get("KHR_lights_punctual")
        if light is not None:
            l = lights[light["light"]]
            if l["type"] != "point":
                sys.exit("only point lights are converted, not %s" % l["type"])
            c = [x * l.get("intensity", 1.0) for x in l.get("color", [1, 1, 1])]
            scene["light%d" % index] = {"type": "point", "position": list(apply(m, (0, 0, 0))),
                                        "intensity": {"type": "rgb", "value": c}}
        for child in node.get("children", []):
            visit(child, m)

    identity = [[1 if i == j else 0 for j in range(4)] for i in range(4)]
    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        visit(root, identity)
    for mat_index, tris in tris_by_material.items():
        mat = doc["materials"][mat_index] if mat_index >= 0 else {}
        pbr = mat.get("pbrMetallicRoughness", {})
        base = pbr.get("baseColorFactor", [1, 1, 1, 1])
        metal = pbr.get("metallicFactor", 1.0 if mat_index >= 0 else 0.0)
        rho = [max(0.0, c * (1 - metal)) for c in base[:3]]
        if max(rho) >= 1.0:
            rho = [min(c, 0.99) for c in rho]
        if mat_index < 0:
            rho = [0.5] * 3
        bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": rho}}
        if mat.get("doubleSided"):
            bsdf = {"type": "twosided", "material": bsdf}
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
        if max(emission) > 0:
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
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="lambert-mitsuba-")
    base = convert(args.scene, args.emissive_scale, folder)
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
