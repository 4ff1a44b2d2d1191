#!/usr/bin/env python3
"""Lambert's daylight glare probability and Radiance pictures against Radiance's own tools.

    pip install pyradiance
    cargo build --release
    python3 benches/peer_evalglare.py [--lambert target/release/lambert] [--resolution 400]

Bakes models/side_office.gltf under the CIE overcast sky (20,000 lx) at draft, then for an eye
at (2, 1.2, 3) m looking along four directions runs `lambert glare --dgp --fisheye F.hdr`
and Radiance's `evalglare -vta -vh 180 -vv 180 F.hdr` on the very picture Lambert rendered:
the two DGPs side by side. Then the uniform-sky check of the picture format: a floor under
the uniform sky of 10,000 lx seen straight up through `lambert render --view "-vta ..."`,
read by `getinfo` (the header) and `evalglare -V` (vertical illuminance, pi L = 10,000 lx).
Last, one view of the office written as .hdr and .exr: `pvalue` reads the HDR's pixels, whose
luminance is compared with the EXR's pixel by pixel (needs numpy and OpenEXR from PyPI).
"""
import argparse
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_radiance import radiance_env  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(args, env=None, check=True):
    return subprocess.run(args, check=check, capture_output=True, text=True, env=env).stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lambert", default=os.path.join(ROOT, "target/release/lambert"))
    ap.add_argument("--resolution", type=int, default=400)
    a = ap.parse_args()
    env = radiance_env()
    tmp = tempfile.mkdtemp(prefix="lambert-evalglare-")
    baked = os.path.join(tmp, "office.glb")
    run([a.lambert, "bake", os.path.join(ROOT, "models/side_office.gltf"), "--sky", "cie-overcast",
         "--sky-illuminance", "20000", "-o", baked, "--quality", "draft", "-q"])
    print("| view | Lambert DGP | evalglare DGP | difference |\n|---|---:|---:|---:|")
    worst = 0.0
    for view in ["0,0,-1", "0,0,1", "1,0,0", "-1,0,0"]:
        fisheye = os.path.join(tmp, "eye.hdr")
        out = run([a.lambert, "glare", baked, "--observer", "2,1.2,3", "--view", view, "--dgp",
                   "--resolution", str(a.resolution), "--fisheye", fisheye])
        ours = float(next(l for l in out.splitlines() if l.startswith("DGP")).split()[1].rstrip(":"))
        theirs = float(run(["evalglare", "-vta", "-vh", "180", "-vv", "180", fisheye], env).split(":")[1].split()[0])
        worst = max(worst, abs(ours - theirs))
        print("| %s | %.3f | %.3f | %+.3f |" % (view, ours, theirs, ours - theirs))
    print("largest difference %.3f (issue 15 asks for 0.02)" % worst)

    floor = os.path.join(tmp, "floor.gltf")
    import base64
    import json
    import struct
    pos = [-2, 0, -2, -2, 0, 2, 2, 0, 2, 2, 0, -2]
    blob = struct.pack("<12f", *pos) + struct.pack("<6I", 0, 1, 2, 0, 2, 3)
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "materials": [{"name": "floor"}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                          "min": [-2, 0, -2], "max": [2, 0, 2]},
                         {"bufferView": 1, "componentType": 5125, "count": 6, "type": "SCALAR"}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                           {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
           "buffers": [{"byteLength": len(blob),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}]}
    with open(floor, "w") as f:
        json.dump(doc, f)
    floor_baked = os.path.join(tmp, "floor.glb")
    run([a.lambert, "bake", floor, "--sky", "uniform", "--sky-illuminance", "10000", "-o", floor_baked,
         "--quality", "draft", "-q"])
    up = os.path.join(tmp, "up.hdr")
    run([a.lambert, "render", floor_baked, "-o", up, "--view",
         "-vta -vp 0 1 0 -vd 0 1 0 -vu 0 0 -1 -vh 180 -vv 180", "--width", "400", "--height", "400", "-q"])
    print("\ngetinfo:\n" + run(["getinfo", up], env))
    # evalglare -V prints the value and exits with status 1.
    e_v = float(run(["evalglare", "-V", up], env, check=False).split()[-1])
    print("uniform sky of 10,000 lx through the fisheye: evalglare -V reads %.1f lx (%+.2f%%)" % (e_v, 100 * (e_v / 1e4 - 1)))

    # The same view of the office as .hdr and .exr: Radiance's pvalue reads the HDR's pixels
    # back (original values, undoing EXPOSURE), and their luminance (Rec. 709 weights, times
    # Radiance's 179 lm/W) against the EXR's, pixel by pixel. RGBE keeps an 8-bit mantissa per
    # channel: about 0.4% per pixel is its own rounding.
    try:
        import numpy as np
        import OpenEXR
    except ImportError:
        print("\n(pip install numpy OpenEXR for the pvalue check against the EXR)")
        return
    view = "-vtv -vp 2 1.2 3 -vd 0 0 1 -vu 0 1 0 -vh 60 -vv 45"
    pictures = {}
    for ext in ["hdr", "exr"]:
        path = os.path.join(tmp, "view." + ext)
        run([a.lambert, "render", baked, "-o", path, "--view", view, "--width", "240", "--height", "180", "-q"])
        pictures[ext] = path
    text = run(["pvalue", "-h", "-H", "-o", "-d", pictures["hdr"]], env)
    rgb = np.array([float(v) for v in text.split()]).reshape(-1, 3)
    weights = np.array([0.2126, 0.7152, 0.0722])
    radiance_lum = 179.0 * rgb @ weights
    with OpenEXR.File(pictures["exr"]) as f:
        channels = f.channels()
        if "RGB" in channels:
            exr = np.asarray(channels["RGB"].pixels, dtype=float).reshape(-1, 3)
        else:
            exr = np.stack([np.asarray(channels[c].pixels, dtype=float).ravel() for c in "RGB"], axis=1)
    exr_lum = exr @ weights
    lit = exr_lum > 1e-3 * exr_lum.max()
    rel = np.abs(radiance_lum[lit] / exr_lum[lit] - 1)
    print("\npvalue on the .hdr against the .exr (%d pixels): mean luminance %.2f against %.2f cd/m2 (%+.3f%%), "
          "per pixel mean %.3f%%, largest %.3f%%" % (
              lit.sum(), radiance_lum.mean(), exr_lum.mean(), 100 * (radiance_lum.mean() / exr_lum.mean() - 1),
              100 * rel.mean(), 100 * rel.max()))


if __name__ == "__main__":
    main()
