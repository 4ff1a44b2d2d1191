#!/usr/bin/env python3
"""Seeded sensor points on a scene's surfaces, for a reference that a work plane cannot give:
shelf interiors, undersides, corners, the floor beside furniture.

    pip install mitsuba
    python3 benches/surface_points.py SCENE.gltf N [--seed S] [--undersides F] > SURFACE.pts

Points are drawn with probability proportional to area over every non-emitting triangle (a
fraction F of them, 0.25 by default, over the downward-facing triangles below the highest
ceiling only: the undersides of boards and desks, where leaks show first). A double-sided
surface's side is chosen at random. Each point sits 0.5 mm off its surface along the side's
normal (so that Lambert and a path tracer start their rays from the same point, off the
surface), facing it. A point is dropped and drawn again when more than a fifth of 64 probe rays
from it meet geometry within 5 mm (a contact: a box standing on the floor), fewer than 4 travel
beyond 0.25 m (inside a closed solid, whose faces are double-sided), more than a quarter leave
the scene (outside a closed room) or any meets a back face of a one-sided surface: no sensor
would be put there. For rooms lit by their own lamps, not for daylight through openings.
"""
import argparse
import math
import os
import random
import sys

import mitsuba as mi

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_triangles import load  # noqa: E402
import peer_mitsuba  # noqa: E402

OFFSET = 5e-4


def normal(t):
    a, b, c = t
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    return n, 0.5 * math.sqrt(sum(x * x for x in n))


def area_sampler(tris):
    cumulative, total = [], 0.0
    for t in tris:
        total += normal(t)[1]
        cumulative.append(total)

    def draw(rng):
        x = rng.random() * total
        lo, hi = 0, len(cumulative) - 1
        while lo < hi:
            mid = (lo + hi) // 2
            if cumulative[mid] < x:
                lo = mid + 1
            else:
                hi = mid
        return tris[lo]
    return draw


def enclosed(scene, p, n, rng):
    """Of 64 cosine rays, more than a fifth meet geometry within 5 mm (a contact), fewer than 4
    travel beyond 0.25 m (inside a closed solid: from inside a 2 cm board one ray in 150 does),
    more than a quarter leave the scene (the outside of a closed room) or any meets a one-sided
    back face."""
    frame = mi.Frame3f(mi.Vector3f(n))
    near, far, out = 0, 0, 0
    for _ in range(64):
        d = frame.to_world(mi.warp.square_to_cosine_hemisphere(mi.Point2f(rng.random(), rng.random())))
        si = scene.ray_intersect(mi.Ray3f(mi.Point3f(p), d))
        if not si.is_valid() or si.t > 0.25:
            far += 1
            out += not si.is_valid()
            continue
        if si.t < 5e-3:
            near += 1
        if mi.Frame3f(si.n).cos_theta(si.to_local(-d)) < 0 and not si.bsdf().flags() & mi.BSDFFlags.BackSide:
            return True
    return near > 64 // 5 or far < 4 or out > 64 // 4


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("count", type=int)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--undersides", type=float, default=0.25)
    args = ap.parse_args()
    doc, by_material, _ = load(args.scene)
    tris, two_sided = [], []
    for m, ts in by_material.items():
        mat = doc["materials"][m] if m >= 0 else {}
        if max(mat.get("emissiveFactor", [0, 0, 0])) > 0:
            continue
        tris += ts
        two_sided += [bool(mat.get("doubleSided"))] * len(ts)
    sided = dict(zip(map(id, tris), two_sided))
    up = 1  # glTF is +Y up
    top = max(p[up] for t in tris for p in t)
    # Downward-facing sides (either winding of a double-sided surface) below the ceiling.
    below = [t for t in tris if max(p[up] for p in t) < top - 0.05 and (
        normal(t)[0][up] < -0.9 * 2 * normal(t)[1] or (sided[id(t)] and abs(normal(t)[0][up]) > 0.9 * 2 * normal(t)[1]))]
    draws = [area_sampler(tris), area_sampler(below) if below else None]
    folder = __import__("tempfile").mkdtemp(prefix="lambert-points-")
    scene = mi.load_dict(peer_mitsuba.convert(args.scene, 1.0, folder))
    rng = random.Random(args.seed)
    made, tried = 0, 0
    print("# %d surface points on %s, seed %d (benches/surface_points.py)" % (args.count, os.path.basename(args.scene), args.seed))
    while made < args.count:
        tried += 1
        underside = draws[1] is not None and made < args.undersides * args.count
        t = draws[1 if underside else 0](rng)
        n, area = normal(t)
        n = [x / (2 * area) for x in n]
        if not underside and sided[id(t)] and rng.random() < 0.5:
            n = [-x for x in n]
        if underside and n[up] > 0:
            n = [-x for x in n]
        r1, r2 = rng.random(), rng.random()
        s = math.sqrt(r1)
        w = (1 - s, s * (1 - r2), s * r2)
        p = [sum(w[k] * t[k][i] for k in range(3)) + OFFSET * n[i] for i in range(3)]
        if enclosed(scene, p, n, rng):
            continue
        print("%.6f %.6f %.6f %.6f %.6f %.6f" % (*p, *n))
        made += 1
    print("# %d drawn, %d dropped as enclosed" % (tried, tried - made), file=sys.stderr)


if __name__ == "__main__":
    main()
