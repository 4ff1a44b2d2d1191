#!/usr/bin/env python3
"""Writes the project's own small scenes (glTF 2.0, embedded buffers) and sensor files.

Run from this folder: python3 make_models.py. Every scene is in metres, +Y up, with one-sided
surfaces wound counter-clockwise seen from the side that takes part in lighting.

`python3 make_models.py block SOURCE.gltf OUT.gltf [--nx 6] [--nz 5] [--gap 0.5]` writes a
block of copies of another scene (the shared Radiance office, for the scale benches) as glTF
node instances: every copy's nodes point at the source's meshes, and its buffers at the
source's files, so that nothing is copied and a 1M-triangle block is a few kilobytes.
"""
import argparse
import base64
import copy
import json
import math
import os
import struct
import sys


def quad(a, b, c, d):
    """Two triangles of the quad a b c d (counter-clockwise from the front)."""
    return [(a, b, c), (a, c, d)]


def box_inward(lo, hi):
    """The six inward-facing walls of [lo, hi]: floor, ceiling, x-, x+, z-, z+."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    p = lambda x, y, z: (x, y, z)
    return {
        "floor": quad(p(x0, y0, z0), p(x0, y0, z1), p(x1, y0, z1), p(x1, y0, z0)),
        "ceiling": quad(p(x0, y1, z0), p(x1, y1, z0), p(x1, y1, z1), p(x0, y1, z1)),
        "wall_x0": quad(p(x0, y0, z0), p(x0, y1, z0), p(x0, y1, z1), p(x0, y0, z1)),
        "wall_x1": quad(p(x1, y0, z0), p(x1, y0, z1), p(x1, y1, z1), p(x1, y1, z0)),
        "wall_z0": quad(p(x0, y0, z0), p(x1, y0, z0), p(x1, y1, z0), p(x0, y1, z0)),
        "wall_z1": quad(p(x0, y0, z1), p(x0, y1, z1), p(x1, y1, z1), p(x1, y0, z1)),
    }


def box_outward(lo, hi):
    """The five outward faces of a block standing on the floor (no bottom)."""
    faces = box_inward(lo, hi)
    flip = lambda tris: [(a, c, b) for (a, b, c) in tris]
    return {k: flip(v) for k, v in faces.items() if k != "floor"}


def write(path, meshes, materials, lights=None, extras=None, cameras=None):
    """meshes: list of (name, material index, triangles); cameras: list of (camera, node) where
    node holds the camera node's transform."""
    blob = bytearray()
    accessors, views, gl_meshes, nodes = [], [], [], []
    for name, material, tris in meshes:
        positions = [c for t in tris for v in t for c in v]
        offset = len(blob)
        blob += struct.pack("<%df" % len(positions), *positions)
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": 4 * len(positions), "target": 34962})
        xs, ys, zs = positions[0::3], positions[1::3], positions[2::3]
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(positions) // 3,
                          "type": "VEC3", "min": [min(xs), min(ys), min(zs)], "max": [max(xs), max(ys), max(zs)]})
        gl_meshes.append({"name": name, "primitives": [{"attributes": {"POSITION": len(accessors) - 1},
                                                        "material": material, "mode": 4}]})
        nodes.append({"name": name, "mesh": len(gl_meshes) - 1})
    doc = {
        "asset": {"version": "2.0", "generator": "lambert models/make_models.py", "extras": extras or {}},
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": gl_meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    }
    if lights:
        doc["extensionsUsed"] = ["KHR_lights_punctual"]
        doc["extensions"] = {"KHR_lights_punctual": {"lights": [l for l, _ in lights]}}
        for i, (_, position) in enumerate(lights):
            doc["nodes"].append({"name": "light%d" % i, "translation": position,
                                 "extensions": {"KHR_lights_punctual": {"light": i}}})
            doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
    if cameras:
        doc["cameras"] = [c for c, _ in cameras]
        for i, (_, node) in enumerate(cameras):
            doc["nodes"].append(dict(node, camera=i))
            doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
    if any("KHR_materials_emissive_strength" in m.get("extensions", {}) for m in materials):
        doc.setdefault("extensionsUsed", []).append("KHR_materials_emissive_strength")
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)


def diffuse(name, rho, emission=None, strength=None):
    m = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": [rho, rho, rho, 1.0],
                                                "metallicFactor": 0.0, "roughnessFactor": 1.0}}
    if emission is not None:
        m["emissiveFactor"] = [1.0, 1.0, 1.0]
        m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": emission}}
    return m


def closed_box():
    # 1 m cube, reflectance 0.5, a 0.4 x 0.4 m luminous panel of 1000 cd/m2 just under the ceiling.
    faces = box_inward((0, 0, 0), (1, 1, 1))
    y = 0.999
    panel = quad((0.3, y, 0.3), (0.7, y, 0.3), (0.7, y, 0.7), (0.3, y, 0.7))
    meshes = [(k, 0, v) for k, v in faces.items()] + [("panel", 1, panel)]
    write("closed_box.gltf", meshes, [diffuse("wall", 0.5), diffuse("panel", 0.0, emission=1000.0)],
          extras={"title": "closed 1 m cube, reflectance 0.5, 0.4 x 0.4 m panel of 1000 cd/m2"})


def two_plates():
    # Unit squares 1 m apart facing each other; the upper one emits 1 cd/m2, both black.
    # Illuminance averaged over the lower plate: E = pi L F = pi * 0.199825 lux (Howell C-11).
    lower = quad((0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0))
    upper = quad((0, 1, 0), (1, 1, 0), (1, 1, 1), (0, 1, 1))
    write("two_plates.gltf", [("lower", 0, lower), ("upper", 1, upper)],
          [diffuse("receiver", 0.0), diffuse("emitter", 0.0, emission=1.0)],
          extras={"title": "two facing unit plates 1 m apart; F = 0.199825"})


def simple_room():
    # A 5 x 3 x 4 m room with a table and a 300 cd point light under the ceiling centre.
    faces = box_inward((0, 0, 0), (5, 3, 4))
    table = box_outward((1.7, 0, 1.6), (3.3, 0.75, 2.4))
    materials = [diffuse("floor", 0.3), diffuse("ceiling", 0.8), diffuse("wall", 0.6), diffuse("table", 0.4)]
    meshes = [("floor", 0, faces["floor"]), ("ceiling", 1, faces["ceiling"])]
    meshes += [(k, 2, faces[k]) for k in ("wall_x0", "wall_x1", "wall_z0", "wall_z1")]
    meshes += [("table_" + k, 3, v) for k, v in table.items()]
    lights = [({"type": "point", "name": "pendant", "intensity": 300.0, "color": [1.0, 1.0, 1.0]}, [2.5, 2.9, 2.0])]
    write("simple_room.gltf", meshes, materials, lights,
          extras={"title": "5 x 3 x 4 m room, table, 300 cd point light at (2.5, 2.9, 2.0)"})
    # Work-plane sensors at 0.8 m facing up, a 0.5 m grid inset 0.5 m from the walls.
    with open("simple_room.pts", "w") as f:
        f.write("# x y z dx dy dz: work plane at 0.8 m, facing up\n")
        for i in range(9):
            for k in range(7):
                x, z = 0.5 + 0.5 * i, 0.5 + 0.5 * k
                if 1.7 <= x <= 3.3 and 1.6 <= z <= 2.4:
                    continue  # inside the table
                f.write("%.2f 0.80 %.2f 0 1 0\n" % (x, z))


def side_office():
    # A side-lit office for daylight studies: 4 m wide (x), 6 m deep (z), 3 m high, one
    # 3 x 1.5 m window of clear glass (sill 0.9 m) in the south wall (z = 6; north is -Z), a
    # desk by the window, and a 400 cd pendant for the electric-light case.
    (x0, y0, z0), (x1, y1, z1) = (0, 0, 0), (4, 3, 6)
    faces = box_inward((x0, y0, z0), (x1, y1, z1))
    p = lambda x, y, z: (x, y, z)

    def south(xa, xb, ya, yb):  # part of the wall z = z1, facing into the room (-z)
        return quad(p(xa, ya, z1), p(xa, yb, z1), p(xb, yb, z1), p(xb, ya, z1))

    wx0, wx1, wy0, wy1 = 0.5, 3.5, 0.9, 2.4
    wall_south = (south(x0, x1, y0, wy0) + south(x0, x1, wy1, y1)
                  + south(x0, wx0, wy0, wy1) + south(wx1, x1, wy0, wy1))
    glass = south(wx0, wx1, wy0, wy1)
    desk = box_outward((1.2, 0, 4.4), (2.8, 0.75, 5.2))
    materials = [diffuse("floor", 0.3), diffuse("ceiling", 0.8), diffuse("wall", 0.6), diffuse("desk", 0.4),
                 {"name": "clear_glass", "doubleSided": True,
                  "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                           "roughnessFactor": 0.0},
                  "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                                 "KHR_materials_ior": {"ior": 1.5}}}]
    meshes = [("Floor", 0, faces["floor"]), ("Ceiling", 1, faces["ceiling"]),
              ("WallWest", 2, faces["wall_x0"]), ("WallEast", 2, faces["wall_x1"]),
              ("WallNorth", 2, faces["wall_z0"]), ("WallSouth", 2, wall_south), ("Window", 4, glass)]
    meshes += [("Desk_" + k, 3, v) for k, v in desk.items()]
    lights = [({"type": "point", "name": "pendant", "intensity": 400.0, "color": [1.0, 1.0, 1.0]}, [2.0, 2.8, 3.0])]
    write("side_office.gltf", meshes, materials, lights,
          extras={"title": "side-lit office 4 x 6 x 3 m, 3 x 1.5 m clear window facing south (+Z), desk, 400 cd pendant"})
    with open("side_office.gltf") as f:
        doc = json.load(f)
    doc.setdefault("extensionsUsed", []).extend(["KHR_materials_transmission", "KHR_materials_ior"])
    with open("side_office.gltf", "w") as f:
        json.dump(doc, f, indent=1)


def cornell_box():
    """The Cornell box from its published measurements: the geometry of the Cornell Program of
    Computer Graphics' "Cornell Box Data" page (www.graphics.cornell.edu/online/box/data.html,
    millimetres, here metres; the box is not quite square, as measured), with the camera given
    there (eye 0.278 0.273 -0.800 m looking along +Z, 35 mm lens on a 25 x 25 mm film).

    Reflectances are the RGB values of the McGuire Computer Graphics Archive's
    CornellBox-Original (Kd: white 0.725 0.71 0.68, red 0.63 0.065 0.05, green 0.14 0.45 0.091,
    light 0.78), reduced from the measured spectra. The light fills a 130 x 105 mm hole in the
    ceiling (the data page gives it in the ceiling's plane) with a warm white of the archive's
    chromaticity (Ke 17 : 12 : 4) at a photometric luminance of 10,000 cd/m2. The front is open.

    +X points to the camera's left (the red wall), +Y up. One-sided surfaces face into the box;
    the blocks' faces face out.
    """
    mm = lambda x, y, z: (x / 1000.0, y / 1000.0, z / 1000.0)
    inside = mm(278.0, 274.4, 279.6)

    def facing(quads, toward=None, away=None, normal=None):
        """Triangles of the quads, each wound so its normal points toward `toward`, away from
        `away`, or along `normal`."""
        tris = []
        for q in quads:
            a, b, c, d = [mm(*v) for v in q]
            u = [b[i] - a[i] for i in range(3)]
            v = [c[i] - a[i] for i in range(3)]
            n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
            centre = [(a[i] + b[i] + c[i] + d[i]) / 4.0 for i in range(3)]
            if normal is not None:
                want = normal
            elif toward is not None:
                want = [toward[i] - centre[i] for i in range(3)]
            else:
                want = [centre[i] - away[i] for i in range(3)]
            if sum(n[i] * want[i] for i in range(3)) < 0:
                a, b, c, d = d, c, b, a
            tris += quad(a, b, c, d)
        return tris

    floor = [[(552.8, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 559.2), (549.6, 0.0, 559.2)]]
    # The ceiling (556 x 559.2 at y = 548.8) around the light's hole.
    y = 548.8
    ceiling = [[(0.0, y, 0.0), (213.0, y, 0.0), (213.0, y, 559.2), (0.0, y, 559.2)],
               [(343.0, y, 0.0), (556.0, y, 0.0), (556.0, y, 559.2), (343.0, y, 559.2)],
               [(213.0, y, 0.0), (343.0, y, 0.0), (343.0, y, 227.0), (213.0, y, 227.0)],
               [(213.0, y, 332.0), (343.0, y, 332.0), (343.0, y, 559.2), (213.0, y, 559.2)]]
    light = [[(343.0, y, 227.0), (343.0, y, 332.0), (213.0, y, 332.0), (213.0, y, 227.0)]]
    back = [[(549.6, 0.0, 559.2), (0.0, 0.0, 559.2), (0.0, 548.8, 559.2), (556.0, 548.8, 559.2)]]
    green = [[(0.0, 0.0, 559.2), (0.0, 0.0, 0.0), (0.0, 548.8, 0.0), (0.0, 548.8, 559.2)]]
    red = [[(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (556.0, 548.8, 559.2), (556.0, 548.8, 0.0)]]
    short = [[(130.0, 165.0, 65.0), (82.0, 165.0, 225.0), (240.0, 165.0, 272.0), (290.0, 165.0, 114.0)],
             [(290.0, 0.0, 114.0), (290.0, 165.0, 114.0), (240.0, 165.0, 272.0), (240.0, 0.0, 272.0)],
             [(130.0, 0.0, 65.0), (130.0, 165.0, 65.0), (290.0, 165.0, 114.0), (290.0, 0.0, 114.0)],
             [(82.0, 0.0, 225.0), (82.0, 165.0, 225.0), (130.0, 165.0, 65.0), (130.0, 0.0, 65.0)],
             [(240.0, 0.0, 272.0), (240.0, 165.0, 272.0), (82.0, 165.0, 225.0), (82.0, 0.0, 225.0)]]
    tall = [[(423.0, 330.0, 247.0), (265.0, 330.0, 296.0), (314.0, 330.0, 456.0), (472.0, 330.0, 406.0)],
            [(423.0, 0.0, 247.0), (423.0, 330.0, 247.0), (472.0, 330.0, 406.0), (472.0, 0.0, 406.0)],
            [(472.0, 0.0, 406.0), (472.0, 330.0, 406.0), (314.0, 330.0, 456.0), (314.0, 0.0, 456.0)],
            [(314.0, 0.0, 456.0), (314.0, 330.0, 456.0), (265.0, 330.0, 296.0), (265.0, 0.0, 296.0)],
            [(265.0, 0.0, 296.0), (265.0, 330.0, 296.0), (423.0, 330.0, 247.0), (423.0, 0.0, 247.0)]]
    centre = lambda block: mm(sum(v[0] for q in block for v in q) / (4 * len(block)), 100.0,
                              sum(v[2] for q in block for v in q) / (4 * len(block)))

    def rgb(name, r, g, b):
        return {"name": name, "pbrMetallicRoughness": {"baseColorFactor": [r, g, b, 1.0],
                                                       "metallicFactor": 0.0, "roughnessFactor": 1.0}}
    # Luminance Y = s (0.2126 + 0.7152 * 12/17 + 0.0722 * 4/17) = 10,000 cd/m2.
    chroma = [1.0, 12.0 / 17.0, 4.0 / 17.0]
    strength = round(10000.0 / (0.2126 * chroma[0] + 0.7152 * chroma[1] + 0.0722 * chroma[2]), 3)
    emitter = rgb("light", 0.78, 0.78, 0.78)
    emitter["emissiveFactor"] = chroma
    emitter["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}
    materials = [rgb("white", 0.725, 0.71, 0.68), rgb("red", 0.63, 0.065, 0.05),
                 rgb("green", 0.14, 0.45, 0.091), emitter]
    meshes = [("floor", 0, facing(floor, toward=inside)),
              ("ceiling", 0, facing(ceiling, normal=(0, -1, 0))),
              ("light", 3, facing(light, normal=(0, -1, 0))),
              ("back_wall", 0, facing(back, toward=inside)),
              ("red_wall", 1, facing(red, toward=inside)),
              ("green_wall", 2, facing(green, toward=inside)),
              ("short_block", 0, facing(short, away=centre(short))),
              ("tall_block", 0, facing(tall, away=centre(tall)))]
    # A glTF camera looks along its node's -Z: turned half round +Y, it looks along +Z.
    camera = ({"type": "perspective", "name": "cornell",
               "perspective": {"yfov": 2 * math.atan(12.5 / 35.0), "aspectRatio": 1.0, "znear": 0.01}},
              {"name": "cornell camera", "translation": [0.278, 0.273, -0.8], "rotation": [0.0, 1.0, 0.0, 0.0]})
    write("cornell_box.gltf", meshes, materials, cameras=[camera],
          extras={"title": "Cornell box from the Cornell Program of Computer Graphics' published measurements (m)",
                  "geometry": "www.graphics.cornell.edu/online/box/data.html",
                  "reflectance": "McGuire Computer Graphics Archive, CornellBox-Original.mtl (Kd)",
                  "light": "10,000 cd/m2 warm white (chromaticity of the archive's Ke 17:12:4), filling the ceiling's hole"})


def synthetic_year():
    """A synthetic hourly year in EPW format for tests and examples, NOT measured weather: the
    site of Amsterdam (52.37 N, 4.90 E, UTC+1), clear-sky irradiance after Meinel and Meinel
    (DNI = 1353 * 0.7 ** (AM ** 0.678), AM = 1 / cos Z), thinned by a fixed pseudo-random
    cloudiness per day (clear, partly cloudy or overcast in turn, from a linear congruential
    sequence), diffuse light from the clearness. Use a real weather file for real studies."""
    import math
    lat, lon, tz = 52.37, 4.90, 1.0
    lines = [
        "LOCATION,Synthetic Amsterdam,NH,NLD,synthetic (Lambert make_models.py),000000,52.37,4.90,1.0,-2.0",
        "DESIGN CONDITIONS,0",
        "TYPICAL/EXTREME PERIODS,0",
        "GROUND TEMPERATURES,0",
        "HOLIDAYS/DAYLIGHT SAVINGS,No,0,0,0",
        "COMMENTS 1,Synthetic clear-sky year with pseudo-random daily cloudiness for tests; not measured weather",
        "COMMENTS 2,Generated by models/make_models.py",
        "DATA PERIODS,1,1,Data,Monday, 1/ 1,12/31",
    ]
    seed = 12345
    days = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31]
    doy = 0
    for month, count in enumerate(days, start=1):
        for day in range(1, count + 1):
            doy += 1
            seed = (1103515245 * seed + 12345) % 2**31
            cloud = [0.0, 0.5, 0.9][seed % 3]
            for hour in range(1, 25):
                t = hour - 0.5
                g = 2 * math.pi / 365 * (doy - 1 + (t - 12) / 24)
                decl = (0.006918 - 0.399912 * math.cos(g) + 0.070257 * math.sin(g)
                        - 0.006758 * math.cos(2 * g) + 0.000907 * math.sin(2 * g)
                        - 0.002697 * math.cos(3 * g) + 0.00148 * math.sin(3 * g))
                eot = 229.18 * (0.000075 + 0.001868 * math.cos(g) - 0.032077 * math.sin(g)
                                - 0.014615 * math.cos(2 * g) - 0.040849 * math.sin(2 * g))
                solar_time = t * 60 + eot + 4 * lon - 60 * tz
                ha = math.radians(solar_time / 4 - 180)
                cos_z = (math.sin(math.radians(lat)) * math.sin(decl)
                         + math.cos(math.radians(lat)) * math.cos(decl) * math.cos(ha))
                dni = dhi = 0
                if cos_z > 0.01:
                    am = 1 / cos_z
                    clear = 1353 * 0.7 ** (am ** 0.678)
                    dni = round(clear * (1 - cloud))
                    dhi = round(0.1 * clear * cos_z * (1 + 3 * cloud) + 20 * cos_z)
                ghi = round(dni * max(cos_z, 0) + dhi)
                lines.append(
                    f"2001,{month},{day},{hour},60,_,"
                    f"10.0,6.0,75,101325,0,0,300,{ghi},{dni},{dhi},999999,999999,999999,9999,"
                    "180,3.0,5,5,20.0,77777,9,999999999,10,0.100,0,88,0.200,0.0,1.0")
    with open("synthetic_year.epw", "w") as f:
        f.write("\n".join(lines) + "\n")


def block(source, out, nx, nz, gap):
    """nx by nz copies of the scene `source` on a grid in x and z, `gap` metres apart, each
    copy's node tree duplicated (glTF nodes have one parent) over the source's own meshes."""
    with open(source) as f:
        g = json.load(f)
    lo, hi = [math.inf] * 3, [-math.inf] * 3
    for node in g["nodes"]:
        if "mesh" not in node:
            continue
        if any(k in node for k in ("matrix", "translation", "rotation", "scale")):
            sys.exit(f"{source}: node {node.get('name')} has a transform; this generator "
                     "reads bounds from untransformed mesh nodes only")
        for prim in g["meshes"][node["mesh"]]["primitives"]:
            acc = g["accessors"][prim["attributes"]["POSITION"]]
            lo = [min(a, b) for a, b in zip(lo, acc["min"])]
            hi = [max(a, b) for a, b in zip(hi, acc["max"])]
    size = [b - a for a, b in zip(lo, hi)]
    roots = g["scenes"][g.get("scene", 0)]["nodes"]
    base = os.path.relpath(os.path.dirname(os.path.abspath(source)),
                           os.path.dirname(os.path.abspath(out)))
    for buf in g["buffers"]:
        if "uri" in buf and not buf["uri"].startswith("data:"):
            buf["uri"] = os.path.join(base, buf["uri"]).replace(os.sep, "/")
    originals = g["nodes"]
    nodes, scene_roots = [], []

    def clone(index, offset):
        node = copy.deepcopy(originals[index])
        if offset:
            # One set of cameras: the first copy's.
            node.pop("camera", None)
        children = [clone(c, offset) for c in node.pop("children", [])]
        if children:
            node["children"] = children
        nodes.append(node)
        return len(nodes) - 1

    for i in range(nx):
        for k in range(nz):
            offset = len(scene_roots)
            kids = [clone(r, offset) for r in roots]
            nodes.append({
                "name": f"room_{i}_{k}",
                "translation": [i * (size[0] + gap), 0.0, k * (size[2] + gap)],
                "children": kids,
            })
            scene_roots.append(len(nodes) - 1)
    g["nodes"] = nodes
    g["scenes"] = [{"name": f"block_{nx}x{nz}", "nodes": scene_roots}]
    g["scene"] = 0
    with open(out, "w") as f:
        json.dump(g, f)
    triangles = sum(
        g["accessors"][p["indices"]]["count"] // 3
        for n in originals if "mesh" in n
        for p in g["meshes"][n["mesh"]]["primitives"]) * nx * nz
    print(f"{out}: {nx} x {nz} copies of {source}, {triangles} triangles")


def luminaires():
    """Two luminaires of made-up photometry for docs/luminaires.md: a downlight as IES LM-63-2002
    (axial, I = 900 cos(g)^1.5 cd, 15 W) and a wall washer as EULUMDAT (symmetric about
    C0-C180, I = 250 cos(g) (1 + 0.6 sin(g) cos C) cd per 1000 lm of its 1200 lm lamp)."""
    os.makedirs("luminaires", exist_ok=True)
    gammas = [5.0 * k for k in range(19)]
    values = [900.0 * max(math.cos(math.radians(g)), 0.0) ** 1.5 for g in gammas]
    with open("luminaires/downlight.ies", "w") as f:
        f.write("IESNA:LM-63-2002\n[TEST] made up for Lambert's documentation\n")
        f.write("[MANUFAC] Lambert\n[LUMINAIRE] downlight, I = 900 cos^1.5\nTILT=NONE\n")
        f.write("1 -1 1 %d 1 1 2 0.15 0.15 0\n1 1 15\n" % len(gammas))
        f.write(" ".join("%g" % g for g in gammas) + "\n0\n")
        f.write(" ".join("%.3f" % v for v in values) + "\n")
    cs = [15.0 * k for k in range(24)]
    gammas = [5.0 * k for k in range(37)]
    lines = ["Lambert (made up for the documentation)", "1", "2", "24", "15", "37", "5",
             "-", "wall washer", "WW-1", "wallwasher.ldt", "2026-12-18",
             "300", "100", "80", "280", "80", "0", "0", "0", "0", "95", "70", "1", "0", "1",
             "1", "LED", "1200", "3000", "90", "12"]
    lines += ["0.5"] * 10
    lines += ["%g" % c for c in cs] + ["%g" % g for g in gammas]
    for c in cs:
        if c > 180.0:
            continue
        for g in gammas:
            r = math.radians(g)
            v = 250.0 * math.cos(r) * (1 + 0.6 * math.sin(r) * math.cos(math.radians(c))) if g < 90 else 0.0
            lines.append("%.3f" % v)
    with open("luminaires/wallwasher.ldt", "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "block":
    parser = argparse.ArgumentParser(description="a block of node-instanced copies of a scene")
    parser.add_argument("command")
    parser.add_argument("source")
    parser.add_argument("out")
    parser.add_argument("--nx", type=int, default=6)
    parser.add_argument("--nz", type=int, default=5)
    parser.add_argument("--gap", type=float, default=0.5)
    a = parser.parse_args()
    block(a.source, a.out, a.nx, a.nz, a.gap)
elif __name__ == "__main__":
    closed_box()
    two_plates()
    simple_room()
    side_office()
    cornell_box()
    synthetic_year()
    luminaires()
