//! The `lambert` command as a user meets it: the project's Cornell box and room baked
//! end to end, the baked file read back, and every kind of bad input refused with a one-line
//! error that names the file and the place, exit code 2, and no output left behind.

mod common;

use common::{lambert, temp_dir};
use serde_json::{json, Value};
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Read an accessor of float type from a GLB's binary chunk.
fn read_floats(doc: &Value, bin: &[u8], accessor: usize) -> Vec<f32> {
    let a = &doc["accessors"][accessor];
    let view = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    let width = match a["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC3" => 3,
        other => panic!("{other}"),
    };
    let count = a["count"].as_u64().unwrap() as usize * width;
    (0..count)
        .map(|k| f32::from_le_bytes(bin[offset + 4 * k..offset + 4 * k + 4].try_into().unwrap()))
        .collect()
}

fn read_u32(doc: &Value, bin: &[u8], accessor: usize) -> Vec<u32> {
    let a = &doc["accessors"][accessor];
    let view = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    let count = a["count"].as_u64().unwrap() as usize;
    (0..count)
        .map(|k| u32::from_le_bytes(bin[offset + 4 * k..offset + 4 * k + 4].try_into().unwrap()))
        .collect()
}

fn split_glb(bytes: &[u8]) -> (Value, Vec<u8>) {
    assert_eq!(&bytes[0..4], b"glTF");
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_start = 20 + json_len + 8;
    (doc, bytes[bin_start..].to_vec())
}

#[test]
fn bakes_the_cornell_box_and_the_file_round_trips() {
    let dir = temp_dir("cornell");
    let out = dir.join("cornell.glb");
    let report = dir.join("report.json");
    let o = lambert(&[
        "bake",
        "models/cornell_box.gltf",
        "-o",
        s(&out),
        "--report",
        s(&report),
        "--quality",
        "draft",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("elements")
            && stdout.contains("residual")
            && stdout.contains("cornell.glb"),
        "{stdout}"
    );
    let report: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    for key in [
        "stages",
        "counts",
        "rays_per_second",
        "peak_memory_bytes",
        "solver",
        "energy",
        "warnings",
        "skipped",
    ] {
        assert!(report.get(key).is_some(), "report lacks {key}");
    }
    assert!(report["solver"]["history"].as_array().unwrap().len() >= 2);
    assert!(report["energy"]["relative_error"].as_f64().unwrap() < 0.005);
    // Time inside Embree: the stages that cast rays spent some, the share is a share.
    let share = report["embree_share"].as_f64().unwrap();
    assert!(share > 0.0 && share <= 1.0, "embree_share {share}");
    let stages = report["stages"].as_array().unwrap();
    let form_factors = stages.iter().find(|s| s["name"] == "form factors").unwrap();
    assert!(
        form_factors["embree_seconds"].as_f64().unwrap() > 0.0,
        "{form_factors}"
    );

    // The baked file loads with the gltf crate and carries the documented attributes.
    let (gltf, _, _) = gltf::import(&out).expect("baked file loads");
    let prim = gltf.meshes().next().unwrap().primitives().next().unwrap();
    for name in [
        "POSITION",
        "NORMAL",
        "COLOR_0",
        "_LUMINANCE",
        "_ILLUMINANCE",
    ] {
        assert!(
            prim.attributes().any(|(sem, _)| sem.to_string() == name),
            "no {name}"
        );
    }
    // Its _ILLUMINANCE integrated over the triangles matches the report.
    let (doc, bin) = split_glb(&std::fs::read(&out).unwrap());
    let (mut area, mut integral) = (0.0f64, 0.0f64);
    for mesh in doc["meshes"].as_array().unwrap() {
        let p = &mesh["primitives"][0];
        let pos = read_floats(
            &doc,
            &bin,
            p["attributes"]["POSITION"].as_u64().unwrap() as usize,
        );
        let lux = read_floats(
            &doc,
            &bin,
            p["attributes"]["_ILLUMINANCE"].as_u64().unwrap() as usize,
        );
        let idx = read_u32(&doc, &bin, p["indices"].as_u64().unwrap() as usize);
        for t in idx.chunks(3) {
            let v = |k: usize| {
                let i = t[k] as usize;
                [
                    pos[3 * i] as f64,
                    pos[3 * i + 1] as f64,
                    pos[3 * i + 2] as f64,
                ]
            };
            let (a, b, c) = (v(0), v(1), v(2));
            let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let ac = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let cross = [
                ab[1] * ac[2] - ab[2] * ac[1],
                ab[2] * ac[0] - ab[0] * ac[2],
                ab[0] * ac[1] - ab[1] * ac[0],
            ];
            let tri_area =
                0.5 * (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
            area += tri_area;
            integral += tri_area * t.iter().map(|&i| lux[i as usize] as f64).sum::<f64>() / 3.0;
        }
    }
    let reported = report["illuminance"]["mean_lux"].as_f64().unwrap();
    assert!(
        ((integral / area) - reported).abs() <= 1e-4 * reported,
        "file {} vs report {reported}",
        integral / area
    );
    let extras = &doc["asset"]["extras"]["lambert"];
    assert_eq!(
        extras["units"]["_ILLUMINANCE"]
            .as_str()
            .unwrap()
            .split(' ')
            .next(),
        Some("lx")
    );
    assert!(extras["residual"].as_f64().unwrap() <= 1e-4);
    assert!(doc["materials"][0]["extensions"]
        .get("KHR_materials_unlit")
        .is_some());
}

#[test]
fn sensors_and_gltf_output_on_the_project_room() {
    let dir = temp_dir("room");
    let out = dir.join("room.gltf");
    let csv = dir.join("room.csv");
    let o = lambert(&[
        "bake",
        "models/simple_room.gltf",
        "-o",
        s(&out),
        "--points",
        "models/simple_room.pts",
        "--points-out",
        s(&csv),
        "--quality",
        "draft",
        "--solver",
        "progressive",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        dir.join("room.bin").is_file(),
        "a .gltf output gets its .bin beside it"
    );
    gltf::import(&out).expect("baked .gltf loads");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("illuminance_lux,"));
    let sensors = std::fs::read_to_string("models/simple_room.pts")
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .count();
    let values: Vec<f64> = lines
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(values.len(), sensors);
    assert!(values.iter().all(|v| v.is_finite() && *v > 0.0));
    // No temporary files are left.
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".partial"), "{name}");
    }
}

#[test]
fn the_viewer_error_is_measured_at_as_many_points_as_asked() {
    let dir = temp_dir("viewer");
    let bake = |points: &str, name: &str| {
        let out = dir.join(format!("{name}.glb"));
        let report = dir.join(format!("{name}.json"));
        let o = lambert(&[
            "bake",
            "models/simple_room.gltf",
            "-o",
            s(&out),
            "--quality",
            "draft",
            "--viewer-points",
            points,
            "--report",
            s(&report),
            "-q",
        ]);
        (o, report)
    };
    let (o, report) = bake("500", "many");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
    let v = &doc["viewer_error"];
    let counted = v["points"].as_u64().unwrap() + v["hidden_points"].as_u64().unwrap();
    assert_eq!(counted, 500, "{v}");
    let (o, report) = bake("0", "none");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
    assert!(doc["viewer_error"].is_null(), "{}", doc["viewer_error"]);
    let skipped = doc["skipped"].to_string();
    assert!(skipped.contains("viewer error: not measured"), "{skipped}");
    let (o, _) = bake("1000000", "absurd");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--viewer-points"), "{stderr}");
    assert!(!dir.join("absurd.glb").exists());
}

use common::{minimal, TRIANGLE};

/// Run a bake that must fail: exit code 2, one line on stderr containing every `needle`, no
/// output file.
fn refuses(name: &str, input: &Path, needles: &[&str]) {
    let out = input.with_file_name(format!("{name}_out.glb"));
    let o = lambert(&["bake", s(input), "-o", s(&out), "-q"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{name}: one line expected: {stderr}");
    assert!(lines[0].starts_with("error: "), "{name}: {stderr}");
    for needle in needles {
        assert!(
            lines[0].contains(needle),
            "{name}: '{needle}' missing from: {}",
            lines[0]
        );
    }
    assert!(!out.exists(), "{name}: output left behind");
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .contains(&format!("{name}_out"))
        })
        .collect();
    assert!(leftovers.is_empty(), "{name}: temporary output left behind");
}

#[test]
fn bad_input_is_refused_with_the_place_named() {
    let dir = temp_dir("bad");
    let write = |name: &str, doc: &Value| {
        let p = dir.join(format!("{name}.gltf"));
        std::fs::write(&p, serde_json::to_vec(doc).unwrap()).unwrap();
        p
    };

    refuses(
        "missing",
        &dir.join("does_not_exist.gltf"),
        &["does_not_exist.gltf"],
    );

    let p = dir.join("malformed.gltf");
    std::fs::write(&p, b"{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [").unwrap();
    refuses("malformed", &p, &["malformed.gltf", "JSON"]);

    // An accessor that claims more vertices than its buffer view holds.
    let mut doc = minimal(&TRIANGLE, None);
    doc["accessors"][0]["count"] = json!(300);
    refuses(
        "accessor",
        &write("accessor", &doc),
        &["accessor.gltf", "meshes[0].primitives[0]"],
    );

    // An index past the vertex count.
    let doc = minimal(&TRIANGLE, Some(&[0, 1, 7]));
    refuses(
        "index",
        &write("index", &doc),
        &["index.gltf", "meshes[0].primitives[0].indices", "past"],
    );

    // NaN coordinates.
    let mut nan = TRIANGLE;
    nan[4] = f32::NAN;
    refuses(
        "nan",
        &write("nan", &minimal(&nan, None)),
        &[
            "nan.gltf",
            "meshes[0].primitives[0].attributes.POSITION",
            "non-finite",
        ],
    );

    // A missing external buffer.
    let mut doc = minimal(&TRIANGLE, None);
    doc["buffers"][0]["uri"] = json!("gone.bin");
    refuses(
        "buffer",
        &write("buffer", &doc),
        &["buffer.gltf", "buffers[0]", "gone.bin"],
    );

    // An empty scene: only a degenerate triangle.
    let degenerate = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0];
    refuses(
        "empty",
        &write("empty", &minimal(&degenerate, None)),
        &["empty.gltf", "no usable triangles"],
    );

    // A scene without any light.
    let mut doc = minimal(&TRIANGLE, None);
    doc["materials"][0] =
        json!({"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0]}});
    refuses(
        "dark",
        &write("dark", &doc),
        &["dark.gltf", "no light source"],
    );

    // A truncated GLB.
    let p = dir.join("short.glb");
    std::fs::write(&p, b"glTF\x02\x00\x00\x00\xff\xff\x00\x00").unwrap();
    refuses("short", &p, &["short.glb", "GLB"]);
}

#[test]
fn bad_points_files_are_refused_with_the_line() {
    let dir = temp_dir("points");
    let pts = dir.join("bad.pts");
    std::fs::write(&pts, "1 0.8 1 0 1 0\n2 0.8 x 0 1 0\n").unwrap();
    let out = dir.join("out.glb");
    let csv = dir.join("out.csv");
    let o = lambert(&[
        "bake",
        "models/simple_room.gltf",
        "-o",
        s(&out),
        "--points",
        s(&pts),
        "--points-out",
        s(&csv),
        "-q",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("bad.pts:2") && stderr.contains("'x'"),
        "{stderr}"
    );
    assert!(!out.exists() && !csv.exists());
    // --points without --points-out is a usage error.
    let o = lambert(&[
        "bake",
        "models/simple_room.gltf",
        "-o",
        s(&out),
        "--points",
        s(&pts),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn help_has_examples() {
    let o = lambert(&["bake", "--help"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("Examples:")
            && text.contains("--emissive-scale")
            && text.contains("--threads")
    );
}

#[test]
fn renders_a_bake_to_png_and_exr() {
    let dir = temp_dir("render");
    let baked = dir.join("room.glb");
    let o = lambert(&[
        "bake",
        "models/simple_room.gltf",
        "-o",
        s(&baked),
        "--quality",
        "draft",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = dir.join("room.png");
    let report = dir.join("render.json");
    let o = lambert(&[
        "render",
        s(&baked),
        "-o",
        s(&png),
        "--look-from",
        "4.6,1.6,0.3",
        "--look-at",
        "1,0.8,3.5",
        "--fov",
        "70",
        "--width",
        "64",
        "--height",
        "48",
        "--report",
        s(&report),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (64, 48));
    assert!(
        img.pixels().any(|p| p.0 != [0, 0, 0]),
        "a lit room is not black"
    );
    let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["stats"]["primary_rays"].as_u64(), Some(64 * 48 * 4));
    assert_eq!(r["stats"]["secondary_rays"].as_u64(), Some(0));
    assert!(r["stats"]["specular_skipped"]
        .as_str()
        .unwrap()
        .contains("--specular"));
    // EXR with the extra layers.
    let exr_path = dir.join("room.exr");
    let o = lambert(&[
        "render",
        s(&baked),
        "-o",
        s(&exr_path),
        "--look-from",
        "4.6,1.6,0.3",
        "--look-at",
        "1,0.8,3.5",
        "--width",
        "32",
        "--height",
        "24",
        "--layers",
        "illuminance,depth",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&exr_path).unwrap();
    assert_eq!(
        &bytes[0..4],
        &[0x76, 0x2f, 0x31, 0x01],
        "OpenEXR magic number"
    );
    for name in [&b"illuminance"[..], b"Z\0", b"R\0"] {
        assert!(
            bytes.windows(name.len()).any(|w| w == name),
            "channel {:?} missing",
            String::from_utf8_lossy(name)
        );
    }
    // False colour with a legend.
    let fc = dir.join("lux.png");
    let o = lambert(&[
        "render",
        s(&baked),
        "-o",
        s(&fc),
        "--look-from",
        "2.5,2.9,2",
        "--look-at",
        "2.5,0,2.01",
        "--fov",
        "100",
        "--width",
        "60",
        "--height",
        "40",
        "--false-color",
        "lux",
        "--scale",
        "10:200:log",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        image::open(&fc).unwrap().width() > 60,
        "legend bar beside the image"
    );
    // No camera: a clear error, exit 2, no image.
    let none = dir.join("none.png");
    let o = lambert(&["render", s(&baked), "-o", s(&none), "-q"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no camera"));
    assert!(!none.exists());
}

#[test]
fn daylight_factor_under_an_open_sky() {
    // A lone floor triangle and no lamp: refused without a sky, lit by one. A sensor above the
    // floor facing up sees the whole uniform sky: daylight factor 100%. Facing down it sees the
    // floor (black here) and the ground around it (reflectance 0.2): less than 20%.
    let dir = temp_dir("sky");
    let mut doc = minimal(&TRIANGLE, None);
    doc["materials"][0] = json!({"pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0}});
    let scene = dir.join("floor.gltf");
    std::fs::write(&scene, serde_json::to_vec(&doc).unwrap()).unwrap();
    let pts = dir.join("s.pts");
    std::fs::write(&pts, "0.3 1 0.3 0 1 0\n0.3 0.5 0.3 0 -1 0\n").unwrap();
    let (out, csv) = (dir.join("out.glb"), dir.join("out.csv"));
    let o = lambert(&[
        "bake",
        s(&scene),
        "-o",
        s(&out),
        "--points",
        s(&pts),
        "--points-out",
        s(&csv),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2), "no light, no sky: refused");
    let o = lambert(&[
        "bake",
        s(&scene),
        "-o",
        s(&out),
        "--points",
        s(&pts),
        "--points-out",
        s(&csv),
        "--sky",
        "uniform",
        "--sky-illuminance",
        "20000",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().ends_with(",daylight_factor_percent"));
    let df: Vec<f64> = lines
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    assert!((df[0] - 100.0).abs() < 0.5, "facing up: {}", df[0]);
    assert!(df[1] > 10.0 && df[1] < 20.0, "facing down: {}", df[1]);
}

/// A daylight factor is daylight alone: the project's closed box, lit by a lamp and no window,
/// under `--sky` reads a daylight factor of 0 at its centre, with a warning that the lamps are
/// off. Before, the lamp counted (0.82%); and then 1e-4 of the sky still came in, through the
/// slot around the panel hung 1 mm under the ceiling, whose covered part had been left out of
/// the Embree scene (`conform::Conformed::coincident`).
#[test]
fn the_daylight_factor_of_a_windowless_room_with_a_lamp_is_zero() {
    let dir = temp_dir("windowless");
    let pts = dir.join("c.pts");
    std::fs::write(
        &pts,
        "0.5 0.2 0.5 0 1 0
",
    )
    .unwrap();
    let (out, csv) = (dir.join("c.glb"), dir.join("c.csv"));
    let o = lambert(&[
        "bake",
        "models/closed_box.gltf",
        "-o",
        s(&out),
        "--points",
        s(&pts),
        "--points-out",
        s(&csv),
        "--sky",
        "cie-overcast",
        "--quality",
        "draft",
        "--viewer-points",
        "0",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("--sky: the model's lamps"), "{stderr}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let df: f64 = text
        .lines()
        .nth(1)
        .unwrap()
        .rsplit(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(df, 0.0, "daylight factor {df}% in a closed box");
}

/// Specks (triangles far below any element: longest edge under 1e-5 of the diagonal) are left
/// out at import with a warning naming the primitive, the count and their area; the rest of
/// the primitive stays. The shared conference room holds 179,200 of them in two primitives, and
/// their contact search with one another took over 8 minutes of a draft bake.
#[test]
fn specks_are_left_out_with_a_warning() {
    let mut positions: Vec<f32> = TRIANGLE.to_vec();
    // 500 triangles of 1 micrometre in a 5 cm row, as some exports leave collapsed objects.
    for k in 0..500 {
        let x = 0.2 + 1e-4 * k as f32;
        positions.extend_from_slice(&[x, 0.0, 0.2, x, 0.0, 0.200_001, x + 1e-6, 0.0, 0.2]);
    }
    let path = temp_dir("specks").join("specks.gltf");
    std::fs::write(
        &path,
        serde_json::to_vec(&minimal(&positions, None)).unwrap(),
    )
    .unwrap();
    let imported = lambert::import(&path, &Default::default()).unwrap();
    assert_eq!(imported.scene.triangles.len(), 1);
    let w: Vec<String> = imported.warnings.iter().map(|w| w.to_string()).collect();
    let speck = w
        .iter()
        .find(|w| w.contains("smaller than"))
        .unwrap_or_else(|| panic!("no speck warning in {w:?}"));
    assert!(speck.contains("meshes[0].primitives[0]"), "{speck}");
    assert!(speck.contains("500 triangles"), "{speck}");
}

/// A run that fails after import has printed the import's warnings first, so that what might
/// explain the failure is on screen (issue 13: they were kept for the summary that never came).
#[test]
fn warnings_are_printed_before_a_later_failure() {
    let dir = temp_dir("warned-then-refused");
    let mut doc = minimal(&TRIANGLE, None);
    doc["materials"][0]["pbrMetallicRoughness"] = json!({"metallicFactor": 2.0});
    let scene = dir.join("metal.gltf");
    std::fs::write(&scene, serde_json::to_vec(&doc).unwrap()).unwrap();
    let o = lambert(&[
        "bake",
        s(&scene),
        "-o",
        s(&dir.join("o.glb")),
        "--max-memory",
        "1M",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert!(lines.len() >= 2, "{err}");
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("warning: materials[0]") && l.contains("metallicFactor")),
        "{err}"
    );
    assert!(
        lines.last().unwrap().starts_with("error: ") && err.contains("memory budget"),
        "{err}"
    );
    assert!(!dir.join("o.glb").exists());
}

#[test]
fn a_bake_that_would_pass_its_memory_budget_is_refused_before_it_allocates() {
    // The budget (`--max-memory`, `pipeline::memory`) is checked against the model of bytes per
    // element and per link before the mesh is refined and before the form factors: a budget
    // below what the Cornell box's base mesh needs is refused at the mesh stage with exit 2,
    // naming the budget, and leaves no output; one that fits the base mesh but not its full
    // refinement bakes a coarser mesh, says so, and reports the measured bytes per element and
    // per link.
    let dir = temp_dir("memory");
    let out = dir.join("refused.glb");
    let o = lambert(&[
        "bake",
        "models/cornell_box.gltf",
        "-o",
        s(&out),
        "--max-memory",
        "24M",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("mesh:") && err.contains("memory budget of") && err.contains("--max-memory"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!out.exists());
    let report = dir.join("tight.json");
    let tight = |budget: &str, name: &str| {
        let report = dir.join(format!("{name}.json"));
        let o = lambert(&[
            "bake",
            "models/cornell_box.gltf",
            "-o",
            s(&dir.join(format!("{name}.glb"))),
            "--max-memory",
            budget,
            "--viewer-points",
            "0",
            "--report",
            s(&report),
            "-q",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let doc: Value = serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
        (doc, String::from_utf8_lossy(&o.stderr).to_string())
    };
    let (free, _) = tight("20G", "free");
    let (doc, err) = tight("60M", "tight");
    assert!(
        doc["refinement"]["memory_limited"].as_bool().unwrap(),
        "{}",
        doc["refinement"]
    );
    assert!(err.contains("memory budget"), "{err}");
    let (n, m) = (
        doc["counts"]["elements"].as_u64().unwrap(),
        free["counts"]["elements"].as_u64().unwrap(),
    );
    assert!(n < m, "{n} elements under 60M, {m} under 20G");
    // The model holds: the bake stayed within the budget it was given.
    let peak = doc["peak_memory_bytes"].as_f64().unwrap();
    assert!(
        peak < 60.0 * 1024.0 * 1024.0,
        "peak {peak} bytes under a 60M budget"
    );
    assert!(!free["refinement"]["memory_limited"].as_bool().unwrap());
    let memory = &free["memory"];
    for key in [
        "per_element_bytes",
        "per_link_bytes",
        "held_bytes_per_link",
        "links_per_ray",
    ] {
        let v = memory[key].as_f64().unwrap();
        assert!(v > 0.0 && v.is_finite(), "{key}: {memory}");
    }
    assert!(report.exists());
}

#[test]
fn previews_are_written_while_the_bake_runs_and_replaced_by_the_result() {
    let dir = temp_dir("preview");
    let out = dir.join("room.glb");
    let o = lambert(&[
        "bake",
        "models/simple_room.gltf",
        "-o",
        s(&out),
        "--quality",
        "draft",
        "--preview-every",
        "0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        said.contains("preview: wrote") && said.contains("direct light only"),
        "{said}"
    );
    // The finished bake replaced the last preview.
    let text = String::from_utf8_lossy(&std::fs::read(&out).unwrap()).to_string();
    assert!(
        !text.contains("\"preview\""),
        "the result still says preview"
    );
    let o = lambert(&[
        "bake",
        "models/simple_room.gltf",
        "-o",
        s(&dir.join("never.glb")),
        "--preview-every=-1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--preview-every"));
}
