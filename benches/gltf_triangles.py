"""Read a glTF scene as Lambert reads it, for the peer cross-check scripts: world-space
triangles per material (node transforms applied), materials and punctual lights."""
import base64
import json
import math
import os
import struct
import sys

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



def load(path):
    """Returns (doc, {material index: [(p0, p1, p2)]}, [(light, world position)]) with material
    index -1 for primitives without one."""
    with open(path) as f:
        doc = json.load(f)
    buffers = load_buffers(doc, os.path.dirname(path))
    tris_by_material, lights_out = {}, []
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
            lights_out.append((lights[light["light"]], apply(m, (0, 0, 0))))
        for child in node.get("children", []):
            visit(child, m)

    identity = [[1 if i == j else 0 for j in range(4)] for i in range(4)]
    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        visit(root, identity)
    return doc, tris_by_material, lights_out


def behind(t, distance):
    """The triangle reversed (so that it faces the other way) and moved `distance` against its normal."""
    a, b, c = t
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    length = math.sqrt(sum(x * x for x in n)) or 1.0
    d = [-distance * x / length for x in n]
    move = lambda p: tuple(p[i] + d[i] for i in range(3))
    return (move(a), move(c), move(b))


def diffuse_reflectance(doc, mat_index):
    """baseColor x (1 - metallic), clamped to 0.99 as Lambert does; 0.5 grey without a material."""
    if mat_index < 0:
        return [0.5] * 3
    mat = doc["materials"][mat_index]
    pbr = mat.get("pbrMetallicRoughness", {})
    base = pbr.get("baseColorFactor", [1, 1, 1, 1])
    metal = pbr.get("metallicFactor", 1.0)
    return [min(max(0.0, c * (1 - metal)), 0.99) for c in base[:3]]
