#!/usr/bin/env python3
"""Lambert over MPI ranks on one machine: wall time with 1, 2 and 4 ranks against one process.

    apt-get install openmpi-bin libopenmpi-dev libclang-dev
    cargo build --release --features mpi
    python3 benches/mpi_ranks.py [--lambert target/release/lambert] [--quality medium]

Runs, each once: the Cornell box's bake and the Radiance office's bake (the shared model, when
../shared/models is there), the documented annual study (docs/study_annual_example.json) and
the documented study of four cases (docs/study_example.json, its cases side by side),
as one plain process and under `mpirun --bind-to none -n N` for N = 1, 2, 4 (4 is
oversubscribed on a 2-core machine: each rank then gets one thread). Prints the wall time, the
stages that the ranks split (form factors; the year's element coefficients, source solve,
sensor coefficients, hours and surfaces; each case's bake) and checks that each run's outputs equal the plain
run's byte for byte (the baked file, the annual CSVs and annual.glb). docs/benchmarks.md has the
figures and the model of larger runs.
"""
import argparse
import filecmp
import json
import os
import shutil
import subprocess
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def timed(args):
    t = time.time()
    subprocess.run(args, check=True, cwd=ROOT, capture_output=True)
    return time.time() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lambert", default=os.path.join(ROOT, "target/release/lambert"))
    ap.add_argument("--quality", default="medium")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="lambert-mpi-")
    jobs = [("Cornell box bake", ["bake", "models/cornell_box.gltf"])]
    office = os.path.join(ROOT, "../shared/models/radiance-office/radiance_office.gltf")
    if os.path.exists(office):
        jobs.append(("Radiance office bake", ["bake", office, "--emissive-scale", "179"]))
    jobs.append(("annual study", ["study", "docs/study_annual_example.json"]))
    # Four cases: side by side on parts of the ranks (study::parts).
    jobs.append(("four-case study", ["study", "docs/study_example.json"]))
    print("| job | ranks | wall s | ratio to one process | split stages s | same outputs |")
    print("|---|---:|---:|---:|---|---|")
    for name, args in jobs:
        plain = None
        for ranks in [0, 1, 2, 4]:
            out = os.path.join(tmp, f"{name.replace(' ', '_')}-{ranks}")
            os.makedirs(out)
            full = [a.lambert] + args + ["--quality", a.quality, "-q"]
            if args[0] == "bake":
                full += ["-o", os.path.join(out, "baked.glb"), "--report", os.path.join(out, "report.json")]
            else:
                full += ["--out", out]
            if ranks:
                full = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--bind-to", "none", "-n", str(ranks)] + full
            wall = timed(full)
            report = json.load(open(os.path.join(out, "report.json")))
            if args[0] == "bake":
                split = "form factors %.2f" % sum(s["seconds"] for s in report["stages"] if s["name"] == "form factors")
                files = ["baked.glb"]
            elif report.get("annual") is None:
                split = "cases %s s" % ", ".join("%.2f" % c["bake"]["total_seconds"] for c in report["cases"])
                files = sorted(f for f in os.listdir(out) if f.endswith((".csv", ".glb", ".png")))
            else:
                s = report["annual"]["stats"]
                split = "elements %.2f, solve %.2f, sensors %.2f, hours %.2f, surfaces %.2f" % (
                    s["seconds_element_coefficients"], s["seconds_solve"], s["seconds_sensor_coefficients"],
                    s["seconds_hours"], s["seconds_surfaces"])
                files = sorted(f for f in os.listdir(out) if f.endswith((".csv", ".glb", ".png")))
            if plain is None:
                plain = (out, wall)
                same = "(reference)"
            else:
                same = "yes" if all(filecmp.cmp(os.path.join(plain[0], f), os.path.join(out, f), shallow=False)
                                    for f in files) else "NO"
            label = "plain" if ranks == 0 else str(ranks)
            print("| %s | %s | %.2f | %.2f | %s | %s |" % (name, label, wall, wall / plain[1], split, same))
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
