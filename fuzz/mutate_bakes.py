"""Bake-level mutation fuzzing (docs/robustness.md): the cargo-fuzz targets run the readers
only; this bakes. It mutates numbers in the JSON and floats in the buffers of the project's
small scenes, bakes each at draft with a 20 s timeout, and reports every exit other than 0 and
2 (a panic is 101, an abort 134) and every run over 10 s, keeping the input as bad_N_RC.gltf in
the working folder.

    cargo build --release && mkdir -p /tmp/mutate && cd /tmp/mutate && \
        python3 /path/to/lambert/fuzz/mutate_bakes.py SEED SECONDS
"""
import json, random, subprocess, sys, time, os, base64, struct
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
L = os.path.join(ROOT, "target/release/lambert")
seeds = [os.path.join(ROOT, "models", m) for m in ["simple_room.gltf", "two_plates.gltf", "closed_box.gltf", "cornell_box.gltf"]]
random.seed(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
extremes = [1e30, -1e30, 1e-30, 0.0, -1.0, 1e9, 3.4e38, 1e-300, 2**31, 2**32 - 1, -0.0, 1e6, 7]
deadline = time.time() + float(sys.argv[2] if len(sys.argv) > 2 else 300)
n = bad = 0
def walk(v, f):
    if isinstance(v, dict):
        for k in list(v):
            v[k] = walk(v[k], f)
        return v
    if isinstance(v, list):
        return [walk(x, f) for x in v]
    return f(v)
while time.time() < deadline:
    seed = random.choice(seeds)
    d = json.load(open(seed))
    kind = random.random()
    if kind < 0.5:
        # replace some numbers in the JSON
        def f(x):
            if isinstance(x, (int, float)) and not isinstance(x, bool) and random.random() < 0.05:
                return random.choice(extremes) if random.random() < 0.7 else type(x)(x * random.choice([2, 0.5, -1, 1000]))
            return x
        d = walk(d, f)
    else:
        # mutate floats in the buffer
        for b in d.get("buffers", []):
            uri = b.get("uri", "")
            if uri.startswith("data:"):
                head, data = uri.split(",", 1)
                raw = bytearray(base64.b64decode(data))
                for _ in range(random.randint(1, 4)):
                    if len(raw) >= 4:
                        k = random.randrange(0, len(raw) - 3) // 4 * 4
                        struct.pack_into("<f", raw, k, random.choice([1e30, -1e30, 1e-30, 0.0, float("nan"), 1e6, 3.0e38, 100.0, -5.0]))
                b["uri"] = head + "," + base64.b64encode(bytes(raw)).decode()
    try:
        text = json.dumps(d)
    except ValueError:
        continue
    open("m.gltf", "w").write(text)
    t0 = time.time()
    try:
        p = subprocess.run([L, "bake", "m.gltf", "-o", "m.glb", "--quality", "draft", "-q", "--viewer-points", "20"], capture_output=True, timeout=20)
        rc = p.returncode
        err = p.stderr.decode(errors="replace")
    except subprocess.TimeoutExpired:
        rc = "timeout"; err = ""
    dt = time.time() - t0
    n += 1
    if rc not in (0, 2) or dt > 10:
        bad += 1
        name = f"bad_{n}_{rc}.gltf"
        open(name, "w").write(text)
        print(f"{name}: rc {rc} {dt:.1f}s {err.strip()[-300:]}", flush=True)
    elif rc == 0 and "error" in err:
        print(f"odd {n}: {err[:200]}")
print(f"{n} bakes, {bad} bad")
