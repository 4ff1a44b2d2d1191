#!/usr/bin/env python3
"""Annual cross-check of Lambert's daylight coefficients against Radiance's two-phase method.

    pip install pyradiance
    lambert study docs/study_annual_example.json      # writes study_annual_example_results/
    python3 benches/peer_radiance_annual.py models/side_office.gltf models/synthetic_year.epw \\
        study_annual_example_results/annual_work_plane.csv [--ab 6] [--ad 16384] [--glass-ior 1.52]

Radiance side (pyradiance's binaries): the scene as benches/peer_radiance.py converts it
(glTF (x, y, z) is Radiance (x, -z, y): Lambert's north at model -Z is Radiance's +Y), daylight
coefficients from `rfluxmtx` to the ground and Tregenza's 145 sky patches (`h=u` and `h=r1`,
`u=Y`), the sky of every hour from `epw2wea` and `gendaymtx -m 1 -g 0.2` (Perez all-weather
sky, the sun spread into its patches), `dctimestep` and 179 lm/W. The per-sensor metrics are
computed here from the hourly values with the study's default thresholds (occupied hours
8 to 18 local standard time, DA 300 lux) and compared with Lambert's CSV.

The two methods differ where they should: Radiance's two-phase method spreads the sun over
sky patches, Lambert traces it at its place every hour, so near a sunlit window the two differ
hour by hour; over the year, mean illuminance and exposure should agree to a few percent.
Lambert's CSV must come from a study without glazing overrides, or with an ior of 1.52 (Radiance
glass), and the same ground reflectance (0.2).
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_radiance import radiance_env, read_sensors, run, write_geometry  # noqa: E402

EFFICACY = 179.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("epw")
    ap.add_argument("lambert_csv")
    ap.add_argument("--ab", type=int, default=6)
    ap.add_argument("--ad", type=int, default=16384)
    ap.add_argument("--lw", type=float, default=1e-5)
    ap.add_argument("--glass-ior", type=float, default=1.52)
    ap.add_argument("--ground-reflectance", type=float, default=0.2)
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="lambert-radiance-annual-")
    rad = write_geometry(args.scene, folder, args.glass_ior)
    sky = os.path.join(folder, "skyglow.rad")
    with open(sky, "w") as f:
        f.write("#@rfluxmtx h=u u=Y\nvoid glow ground_glow 0 0 4 1 1 1 0\n"
                "ground_glow source ground 0 0 4 0 0 -1 180\n"
                "#@rfluxmtx h=r1 u=Y\nvoid glow sky_glow 0 0 4 1 1 1 0\n"
                "sky_glow source skydome 0 0 4 0 0 1 180\n")
    rows, points = read_sensors(args.lambert_csv)
    dc = os.path.join(folder, "dc.mtx")
    with open(dc, "w") as f:
        out = subprocess.run(
            ["rfluxmtx", "-I+", "-y", str(len(points)), "-ab", str(args.ab), "-ad", str(args.ad),
             "-lw", str(args.lw), "-", sky, rad],
            input="\n".join(points) + "\n", stdout=f, stderr=subprocess.PIPE, text=True, env=radiance_env())
    if out.returncode != 0:
        sys.exit("rfluxmtx failed: %s" % out.stderr)
    wea = os.path.join(folder, "year.wea")
    run(["epw2wea", args.epw, wea])
    smx = os.path.join(folder, "sky.smx")
    g = "%g" % args.ground_reflectance
    with open(smx, "w") as f:
        f.write(run(["gendaymtx", "-m", "1", "-g", g, g, g, wea]))
    ill = run(["dctimestep", dc, smx])
    ill_file = os.path.join(folder, "ill.mtx")
    with open(ill_file, "w") as f:
        f.write(ill)
    lux = run(["rmtxop", "-fa", "-c", "%g" % (EFFICACY * 0.265), "%g" % (EFFICACY * 0.670),
               "%g" % (EFFICACY * 0.065), ill_file])
    # The header ends at the first empty line; then one row of hourly values per sensor.
    body = lux.split("\n\n", 1)[1]
    values = [[float(v) for v in line.split()] for line in body.split("\n") if line.strip()]
    if len(values) != len(points):
        sys.exit("expected %d sensor rows from dctimestep, got %d" % (len(points), len(values)))
    hours = len(values[0])
    occupied = [8.0 <= (k % 24) + 0.5 < 18.0 for k in range(hours)]
    n_occ = sum(occupied)
    keys = ("daylight_autonomy_percent", "mean_occupied_lux", "exposure_lux_hours")
    diffs = {k: [] for k in keys}
    for i, (r, v) in enumerate(zip(rows, values)):
        theirs = {
            "daylight_autonomy_percent": 100.0 * sum(1 for e, o in zip(v, occupied) if o and e >= 300.0) / n_occ,
            "mean_occupied_lux": sum(e for e, o in zip(v, occupied) if o) / n_occ,
            "exposure_lux_hours": sum(v),
        }
        line = []
        for k in keys:
            ours = float(r[k])
            diffs[k].append((ours, theirs[k]))
            line.append("%s %.1f / %.1f" % (k.split("_")[0], ours, theirs[k]))
        print("%3d  %s  (lambert / radiance)  %s" % (
            i, " ".join("%.2f" % float(r[c]) for c in ("x", "y", "z")), "  ".join(line)))
    for k in keys:
        pairs = diffs[k]
        mean = sum(b for _, b in pairs) / len(pairs)
        if k == "daylight_autonomy_percent":
            rms = math.sqrt(sum((a - b) ** 2 for a, b in pairs) / len(pairs))
            worst = max(abs(a - b) for a, b in pairs)
            print("%s: radiance mean %.2f, lambert mean %.2f, RMS difference %.2f points, max %.2f points" % (
                k, mean, sum(a for a, _ in pairs) / len(pairs), rms, worst))
        else:
            rel = [(a - b) / b for a, b in pairs if b > 0]
            rms = math.sqrt(sum(r * r for r in rel) / len(rel))
            worst = max(abs(r) for r in rel)
            print("%s: radiance mean %.1f, lambert mean %.1f, RMS relative difference %.2f%%, max %.2f%%" % (
                k, mean, sum(a for a, _ in pairs) / len(pairs), 100 * rms, 100 * worst))
    print("(%d sensors, %d hours, %d occupied; rfluxmtx -ab %d -ad %d -lw %g)" % (
        len(points), hours, n_occ, args.ab, args.ad, args.lw))


if __name__ == "__main__":
    main()
