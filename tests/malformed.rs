//! Malformed input, one case a row (issue 13): each is refused with exit code 2 and one line
//! on stderr that names the file and the place, leaves every input byte-identical, and leaves
//! no output and no temporary file behind. The cases are the categories a user or a fuzzer
//! meets: truncated and empty files, bad GLB headers, missing or short buffers, bad data URIs,
//! indices and accessors out of range, accessor types the specification forbids, NaN and far
//! coordinates, node cycles, deep chains and graphs that instance a mesh 2^40 times, huge
//! counts, unsupported required extensions, outputs that would overwrite an input, points files
//! with wrong columns, NaN or zero directions, study files with unknown fields or bad grids,
//! and weather files with bad records.

mod common;

use common::{lambert, temp_dir};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The project's minimal glTF (`common::minimal`): one triangle facing +Y with an emissive
/// material, indexed when `indices`, with the POSITION bounds the specification asks for.
fn triangle(indices: bool) -> Value {
    let mut doc = common::minimal(&common::TRIANGLE, indices.then_some(&[0u32, 1, 2][..]));
    doc["accessors"][0]["min"] = json!([0.0, 0.0, 0.0]);
    doc["accessors"][0]["max"] = json!([1.0, 0.0, 1.0]);
    doc
}

/// A GLB of `json` and `bin`, its headers as the format defines them.
fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |n: usize| n.div_ceil(4) * 4;
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    let total = 12 + 8 + pad(json.len()) + 8 + pad(bin.len());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(pad(json.len()) as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.resize(20 + pad(json.len()), b' ');
    out.extend_from_slice(&(pad(bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out.resize(total, 0);
    out
}

/// One case: the files it writes into its own folder, the command's arguments (`{dir}` is the
/// folder), and what the one line of the error must contain.
struct Case {
    name: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: Vec<String>,
    needles: Vec<&'static str>,
}

fn json_bytes(v: &Value) -> Vec<u8> {
    serde_json::to_vec(v).unwrap()
}

/// Command-line arguments as owned strings.
fn argv(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// `lambert bake FILE -o out.glb -q --quality draft` on the case's scene.
fn bake(scene: &str) -> Vec<String> {
    argv(&["bake", scene, "-o", "out.glb", "-q", "--quality", "draft"])
}

fn gltf_case(name: &'static str, doc: Value, needles: &[&'static str]) -> Case {
    Case {
        name,
        files: vec![("scene.gltf", json_bytes(&doc))],
        args: bake("scene.gltf"),
        needles: [&["scene.gltf"], needles].concat(),
    }
}

fn edited(f: impl Fn(&mut Value)) -> Value {
    let mut doc = triangle(true);
    f(&mut doc);
    doc
}

/// Nodes 1..=levels each list the next one twice: the last node's mesh is instanced 2^levels
/// times.
fn doubling(levels: usize) -> Value {
    edited(|d| {
        let mut nodes = vec![json!({"children": [1]})];
        for k in 1..levels {
            nodes.push(json!({"children": [k + 1, k + 1]}));
        }
        nodes.push(json!({"mesh": 0}));
        d["nodes"] = json!(nodes);
    })
}

fn chain(depth: usize) -> Value {
    edited(|d| {
        let mut nodes: Vec<Value> = (0..depth).map(|k| json!({"children": [k + 1]})).collect();
        nodes.push(json!({"mesh": 0}));
        d["nodes"] = json!(nodes);
    })
}

fn cases() -> Vec<Case> {
    let good = json_bytes(&triangle(true));
    let points = |text: &str| {
        let mut args = bake("scene.gltf");
        args.extend(["--points", "p.pts", "--points-out", "p.csv"].map(String::from));
        (
            vec![
                ("scene.gltf", good.clone()),
                ("p.pts", text.as_bytes().to_vec()),
            ],
            args,
        )
    };
    let mut cases = vec![
        gltf_case("empty_file", json!(null), &["malformed glTF JSON"]),
        Case {
            name: "zero_bytes",
            files: vec![("scene.gltf", Vec::new())],
            args: bake("scene.gltf"),
            needles: vec!["scene.gltf"],
        },
        Case {
            name: "truncated_json",
            files: vec![("scene.gltf", good[..good.len() / 2].to_vec())],
            args: bake("scene.gltf"),
            needles: vec!["scene.gltf", "malformed glTF JSON"],
        },
        Case {
            name: "glb_short_header",
            files: vec![("scene.glb", b"glTF\x02\0\0\0".to_vec())],
            args: bake("scene.glb"),
            needles: vec!["scene.glb", "shorter than its 20-byte headers"],
        },
        Case {
            name: "glb_chunk_past_the_file",
            files: vec![("scene.glb", {
                let mut b = glb(&good, &[]);
                b[12..16].copy_from_slice(&100_000u32.to_le_bytes());
                b
            })],
            args: bake("scene.glb"),
            needles: vec!["scene.glb", "runs past the file"],
        },
        Case {
            name: "glb_wrong_magic",
            files: vec![("scene.glb", {
                let mut b = glb(&good, &[]);
                b[0..4].copy_from_slice(b"glTX");
                b
            })],
            args: bake("scene.glb"),
            needles: vec!["scene.glb"],
        },
        gltf_case(
            "missing_buffer_file",
            edited(|d| d["buffers"][0]["uri"] = json!("gone.bin")),
            &["buffers[0]", "gone.bin", "missing"],
        ),
        gltf_case(
            "short_buffer",
            edited(|d| d["buffers"][0]["byteLength"] = json!(4800)),
            &["buffers[0]", "4800"],
        ),
        gltf_case(
            "bad_base64",
            edited(|d| d["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@@")),
            &["buffers"],
        ),
        gltf_case(
            "index_past_the_vertices",
            {
                let mut d = triangle(true);
                let blob: Vec<u8> = common::TRIANGLE
                    .iter()
                    .flat_map(|v| v.to_le_bytes())
                    .chain([0u32, 1, 7].iter().flat_map(|v| v.to_le_bytes()))
                    .collect();
                d["buffers"][0]["uri"] = json!(format!(
                    "data:application/octet-stream;base64,{}",
                    common::base64(&blob)
                ));
                d
            },
            &["meshes[0].primitives[0].indices", "past the 3 vertices"],
        ),
        gltf_case(
            "position_accessor_out_of_range",
            edited(|d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(999)),
            &[
                "meshes[0].primitives[0].attributes.POSITION",
                "accessor 999",
            ],
        ),
        gltf_case(
            "float_indices",
            edited(|d| d["accessors"][1]["componentType"] = json!(5126)),
            &["meshes[0].primitives[0].indices", "Scalar"],
        ),
        gltf_case(
            "position_as_vec2",
            edited(|d| d["accessors"][0]["type"] = json!("VEC2")),
            &["attributes.POSITION", "Vec3"],
        ),
        gltf_case(
            "position_as_bytes",
            edited(|d| d["accessors"][0]["componentType"] = json!(5121)),
            &["attributes.POSITION", "F32"],
        ),
        gltf_case(
            "version_1",
            edited(|d| d["asset"]["version"] = json!("1.0")),
            &["asset.version", "glTF 2.0"],
        ),
        gltf_case(
            "version_3",
            edited(|d| d["asset"]["version"] = json!("3.0")),
            &["asset.version"],
        ),
        gltf_case(
            "node_scale_1e30",
            edited(|d| d["nodes"][0]["scale"] = json!([1e30, 1e30, 1e30])),
            &["attributes.POSITION", "further than"],
        ),
        gltf_case(
            "node_scale_inf",
            edited(|d| {
                d["nodes"][0]["matrix"] =
                    json!([1e38, 0, 0, 0, 0, 1e38, 0, 0, 0, 0, 1e38, 0, 0, 0, 0, 1e-38])
            }),
            &["attributes.POSITION", "further than"],
        ),
        gltf_case(
            "node_cycle",
            edited(|d| d["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}])),
            &["cycle"],
        ),
        gltf_case(
            "instances_2_to_the_40",
            doubling(40),
            &["instances", "triangles"],
        ),
        gltf_case("chain_2000_deep", chain(2000), &["levels deep"]),
        gltf_case(
            "huge_sparse_accessor",
            edited(|d| {
                d["accessors"].as_array_mut().unwrap().push(json!({
                    "componentType": 5126, "count": 2147483648u64, "type": "VEC3",
                    "sparse": {"count": 1,
                               "indices": {"bufferView": 1, "componentType": 5125},
                               "values": {"bufferView": 0}}
                }))
            }),
            &["accessors[2]", "count 2147483648"],
        ),
        gltf_case(
            "unsupported_required_extension",
            edited(|d| {
                d["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
                d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
            }),
            &["KHR_draco_mesh_compression"],
        ),
        gltf_case(
            "only_light_absurdly_bright",
            edited(|d| {
                d["materials"][0] = json!({});
                d["extensionsUsed"] = json!(["KHR_lights_punctual"]);
                d["extensions"] = json!({"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 3.4e38}]}});
                d["nodes"]
                    .as_array_mut()
                    .unwrap()
                    .push(json!({"extensions": {"KHR_lights_punctual": {"light": 0}}}));
                d["scenes"][0]["nodes"] = json!([0, 1]);
            }),
            // The warning that explains it is on the same line.
            &["no light source", "intensity", "light skipped"],
        ),
    ];
    let textured = |uri: &str| {
        edited(|d| {
            d["images"] = json!([{"uri": uri}]);
            d["textures"] = json!([{"source": 0}]);
            d["materials"][0]["pbrMetallicRoughness"] = json!({"baseColorTexture": {"index": 0}});
        })
    };
    cases.push(Case {
        name: "texture_not_an_image",
        files: vec![
            ("scene.gltf", json_bytes(&textured("wall.png"))),
            ("wall.png", b"not a picture".to_vec()),
        ],
        args: bake("scene.gltf"),
        needles: vec![
            "scene.gltf",
            "images[0]",
            "cannot be decoded",
            "baseColorTexture",
        ],
    });
    cases.push(Case {
        name: "texture_a_device",
        files: vec![("scene.gltf", json_bytes(&textured("/dev/zero")))],
        args: bake("scene.gltf"),
        needles: vec!["images[0]", "not a regular file"],
    });
    let (files, args) = points("0 0.5 0 0 1\n");
    cases.push(Case {
        name: "points_five_columns",
        files,
        args,
        needles: vec!["p.pts:1", "expected 6 numbers"],
    });
    let (files, args) = points("0.2 0.1 0.2 0 1 0\n0.2 NaN 0.2 0 1 0\n");
    cases.push(Case {
        name: "points_nan",
        files,
        args,
        needles: vec!["p.pts:2", "not finite"],
    });
    let (files, args) = points("0.2 0.1 0.2 0 0 0\n");
    cases.push(Case {
        name: "points_zero_direction",
        files,
        args,
        needles: vec!["p.pts:1", "direction is zero"],
    });
    let (files, args) = points("# x y z dx dy dz\n");
    cases.push(Case {
        name: "points_empty",
        files,
        args,
        needles: vec!["p.pts", "no sensor points"],
    });
    let (files, args) = points("1e300 0 0 0 1 0\n");
    cases.push(Case {
        name: "points_far",
        files,
        args,
        needles: vec!["p.pts:1", "further than"],
    });
    // Outputs that would overwrite an input.
    cases.push(Case {
        name: "output_is_the_input",
        files: vec![("scene.gltf", good.clone())],
        args: argv(&["bake", "scene.gltf", "-o", "./scene.gltf", "-q"]),
        needles: vec!["./scene.gltf", "overwrite the input"],
    });
    cases.push(Case {
        name: "output_is_the_input_by_absolute_path",
        files: vec![("scene.gltf", good.clone())],
        args: argv(&["bake", "scene.gltf", "-o", "{dir}/scene.gltf", "-q"]),
        needles: vec!["scene.gltf", "overwrite the input"],
    });
    cases.push(Case {
        name: "points_out_is_points",
        files: vec![
            ("scene.gltf", good.clone()),
            ("p.pts", b"0.2 0.1 0.2 0 1 0\n".to_vec()),
        ],
        args: argv(&[
            "bake",
            "scene.gltf",
            "-o",
            "out.glb",
            "--points",
            "p.pts",
            "--points-out",
            "p.pts",
            "-q",
        ]),
        needles: vec!["p.pts", "overwrite the input"],
    });
    cases.push(Case {
        name: "report_is_the_scene",
        files: vec![("scene.gltf", good.clone())],
        args: argv(&[
            "bake",
            "scene.gltf",
            "-o",
            "out.glb",
            "--report",
            "scene.gltf",
            "-q",
        ]),
        needles: vec!["scene.gltf", "overwrite the input"],
    });
    cases.push(Case {
        name: "report_in_a_missing_folder",
        files: vec![("scene.gltf", good.clone())],
        args: argv(&[
            "bake",
            "scene.gltf",
            "-o",
            "out.glb",
            "--report",
            "gone/r.json",
            "-q",
        ]),
        needles: vec!["gone/r.json", "does not exist"],
    });
    // Settings out of range, and negative numbers read as numbers.
    for (name, flag, value, needle) in [
        ("tolerance_negative", "--tolerance", "-1", "--tolerance"),
        ("tolerance_tiny", "--tolerance", "1e-300", "--tolerance"),
        ("threads_zero", "--threads", "0", "--threads"),
    ] {
        let mut args = bake("scene.gltf");
        args.extend([flag.to_string(), value.to_string()]);
        cases.push(Case {
            name,
            files: vec![("scene.gltf", good.clone())],
            args,
            needles: vec![needle],
        });
    }
    for (name, extra, needle) in [
        (
            "render_huge",
            vec!["--width", "16384", "--height", "16384"],
            "pixels",
        ),
        (
            "render_samples",
            vec!["--samples", "4000000000"],
            "--samples",
        ),
        ("render_fov_negative", vec!["--fov", "-30"], "--fov"),
    ] {
        let mut args = argv(&[
            "render",
            "scene.gltf",
            "-o",
            "out.png",
            "-q",
            "--look-from",
            "0,1,0",
            "--look-at",
            "0,0,0",
        ]);
        args.extend(extra.iter().map(|s| s.to_string()));
        cases.push(Case {
            name,
            files: vec![("scene.gltf", good.clone())],
            args,
            needles: vec![needle],
        });
    }
    // Study files.
    let study = |body: Value| {
        let mut files = vec![("scene.gltf", good.clone())];
        files.push(("study.json", json_bytes(&body)));
        files
    };
    let study_args = argv(&["study", "study.json", "--out", "{dir}/results", "-q"]);
    cases.push(Case {
        name: "study_unknown_field",
        files: study(json!({"scene": "scene.gltf", "cases": [{"name": "a", "sky": {"model": "cie-overcast"}}], "colour": 1})),
        args: study_args.clone(),
        needles: vec!["study.json", "colour"],
    });
    cases.push(Case {
        name: "study_emissive_scale_negative",
        files: study(json!({"scene": "scene.gltf", "emissive_scale": -1,
                            "cases": [{"name": "a", "sky": {"model": "cie-overcast"}}]})),
        args: study_args.clone(),
        needles: vec!["study.json: emissive_scale"],
    });
    cases.push(Case {
        name: "missing_scene",
        files: Vec::new(),
        args: bake("gone.gltf"),
        needles: vec!["gone.gltf: No such file or directory (os error 2)"],
    });
    cases.push(Case {
        name: "study_latitude_out_of_range",
        files: study(json!({"scene": "scene.gltf", "site": {"latitude": 123.0, "longitude": 0.0, "time_zone": 0.0},
                            "cases": [{"name": "a", "sky": {"model": "cie-overcast"}}]})),
        args: study_args.clone(),
        needles: vec!["study.json", "latitude"],
    });
    cases.push(Case {
        name: "study_grid_spacing_tiny",
        files: study(json!({"scene": "scene.gltf", "cases": [{"name": "a", "sky": {"model": "cie-overcast"}}],
                            "grids": [{"name": "g", "type": "horizontal", "region": {"min": [0.0, 0.0], "max": [1.0, 1.0]}, "height": 0.1, "border": 0.0, "spacing": 1e-300}]})),
        args: study_args.clone(),
        needles: vec!["study.json", "spacing"],
    });
    // Weather files.
    let epw = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models/synthetic_year.epw"),
    )
    .unwrap();
    let lines: Vec<&str> = epw.lines().collect();
    let office = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/side_office.gltf");
    let annual_study = vec![(
        "study.json",
        json_bytes(&json!({"scene": office, "quality": "draft", "annual": {"weather": "w.epw"}})),
    )];
    let mut truncated = annual_study.clone();
    // Cut in the middle of a record.
    truncated.push(("w.epw", epw.as_bytes()[..epw.len() / 2 + 7].to_vec()));
    cases.push(Case {
        name: "epw_truncated",
        files: truncated,
        args: study_args.clone(),
        needles: vec!["w.epw"],
    });
    let mut garbled = annual_study.clone();
    let mut bad: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let row = 8 + 100 * 24 + 11;
    let mut fields: Vec<String> = bad[row].split(',').map(String::from).collect();
    fields[14] = "bright".into();
    bad[row] = fields.join(",");
    garbled.push(("w.epw", bad.join("\n").into_bytes()));
    cases.push(Case {
        name: "epw_non_numeric",
        files: garbled,
        args: study_args.clone(),
        needles: vec!["w.epw", "bright"],
    });
    let mut february = annual_study;
    let mut bad: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let row = 8 + 24 * 40;
    let mut fields: Vec<String> = bad[row].split(',').map(String::from).collect();
    fields[2] = "31".into();
    bad[row] = fields.join(",");
    february.push(("w.epw", bad.join("\n").into_bytes()));
    cases.push(Case {
        name: "epw_february_31",
        files: february,
        args: study_args,
        needles: vec!["w.epw", "31"],
    });
    cases
}

/// Every file under `dir` with its bytes.
fn contents(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().filter_map(|e| e.ok()) {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn every_malformed_input_is_refused_in_one_line_and_changes_nothing() {
    let mut failures = Vec::new();
    let cases = cases();
    println!("{} malformed inputs", cases.len());
    for case in cases {
        let dir = temp_dir(&format!("malformed-{}", case.name));
        for (name, bytes) in &case.files {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
        let before = contents(&dir);
        let args: Vec<String> = case
            .args
            .iter()
            .map(|a| a.replace("{dir}", dir.to_str().unwrap()))
            .collect();
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_lambert"))
            .args(&refs)
            .current_dir(&dir)
            .output()
            .expect("run lambert");
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        let mut wrong = Vec::new();
        if o.status.code() != Some(2) {
            wrong.push(format!("exit {:?}", o.status.code()));
        }
        if lines.len() != 1 || !lines[0].starts_with("error: ") {
            wrong.push("not one error line".to_string());
        }
        for needle in &case.needles {
            if !stderr.contains(needle) {
                wrong.push(format!("'{needle}' missing"));
            }
        }
        // Each cause is said once (an I/O error's text was printed twice).
        if stderr.matches("(os error").count() > 1 {
            wrong.push("a system error repeated".into());
        }
        let after = contents(&dir);
        if after != before {
            let changed: Vec<String> = after
                .keys()
                .chain(before.keys())
                .filter(|k| after.get(*k) != before.get(*k))
                .map(|k| k.file_name().unwrap().to_string_lossy().into_owned())
                .collect();
            wrong.push(format!("files changed or left behind: {changed:?}"));
        }
        if !wrong.is_empty() {
            failures.push(format!(
                "{}: {}: {}",
                case.name,
                wrong.join(", "),
                stderr.trim()
            ));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = lambert(&["--version"]);
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

/// A `.gltf` output beside an input `.gltf` whose buffer is `x.bin`, under a name that differs
/// only in case (`X.GLTF`, whose buffer would be `X.bin` beside `x.bin`, and the same file on a
/// case-blind file system): the new buffer takes a name no file has, and the input's
/// buffer is left as it was.
#[test]
fn a_gltf_output_never_replaces_a_buffer_that_exists() {
    let dir = temp_dir("malformed-buffer-names");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/cornell_box.gltf");
    let first = lambert(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        dir.join("x.gltf").to_str().unwrap(),
        "-q",
        "--quality",
        "draft",
    ]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let bin = std::fs::read(dir.join("x.bin")).unwrap();
    let input = dir.join("x.gltf");
    let before = std::fs::read(&input).unwrap();
    // Baked again from the original scene into the same place: the earlier bake's buffer is
    // replaced by one of another name, and removed once the new .gltf names it.
    let again = lambert(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        input.to_str().unwrap(),
        "-q",
        "--quality",
        "draft",
    ]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let doc: Value = serde_json::from_slice(&std::fs::read(&input).unwrap()).unwrap();
    assert_eq!(doc["buffers"][0]["uri"], "x.1.bin");
    assert!(
        !dir.join("x.bin").exists(),
        "the replaced buffer is removed"
    );
    assert_eq!(std::fs::read(dir.join("x.1.bin")).unwrap(), bin);
    assert_ne!(std::fs::read(&input).unwrap().len(), 0);
    let _ = before;
    // An input whose buffer is x.1.bin, baked to X.GLTF: X.bin would be free, but x.1.bin is the
    // input's, and must stay as it was.
    let upper = dir.join("X.GLTF");
    let o = lambert(&[
        "bake",
        scene.to_str().unwrap(),
        "-o",
        upper.to_str().unwrap(),
        "-q",
        "--quality",
        "draft",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(dir.join("x.1.bin")).unwrap(), bin);
    let doc: Value = serde_json::from_slice(&std::fs::read(&upper).unwrap()).unwrap();
    assert_eq!(doc["buffers"][0]["uri"], "X.bin");
    let _ = std::fs::remove_dir_all(&dir);
}

/// One vertex of the project's room moved far off (a stray vertex, common in CAD exports): the
/// import names it, nothing of the room is dropped as a speck, and the room keeps its mesh (at
/// most 30% fewer elements: the floor triangle the vertex stretches is the only one that
/// changes). Before, the mesh size followed the bounding box: 1,276 elements fell to 22-85.
#[test]
fn a_stray_vertex_is_named_and_does_not_coarsen_the_room() {
    let dir = temp_dir("malformed-stray-vertex");
    let room = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/simple_room.gltf");
    let elements = |scene: &Path| {
        let report = dir.join("r.json");
        let o = lambert(&[
            "bake",
            scene.to_str().unwrap(),
            "-o",
            dir.join("r.glb").to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "-q",
            "--quality",
            "draft",
            "--viewer-points",
            "0",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        (
            r["counts"]["elements"].as_u64().unwrap(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    let (clean, _) = elements(&room);
    for far in [1e3f32, 1e5, 2e6] {
        let mut doc: Value = serde_json::from_slice(&std::fs::read(&room).unwrap()).unwrap();
        let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
        let (head, data) = uri.split_once(',').unwrap();
        let mut bytes = common::decode_base64(data);
        let a = &doc["accessors"][0];
        let offset = doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize]["byteOffset"]
            .as_u64()
            .unwrap_or(0) as usize;
        // The x of the last vertex of the first mesh's positions.
        let at = offset + 5 * 12;
        bytes[at..at + 4].copy_from_slice(&far.to_le_bytes());
        doc["buffers"][0]["uri"] = json!(format!("{head},{}", common::base64(&bytes)));
        doc["accessors"][0]["max"][0] = json!(far);
        let stray = dir.join(format!("stray_{far}.gltf"));
        std::fs::write(&stray, serde_json::to_vec(&doc).unwrap()).unwrap();
        let (n, stderr) = elements(&stray);
        assert!(
            stderr.contains("meshes[0].primitives[0]") && stderr.contains("far outside the rest"),
            "{far}: {stderr}"
        );
        assert!(!stderr.contains("left out"), "{far}: {stderr}");
        assert!(
            n as f64 >= 0.7 * clean as f64,
            "{far}: {n} elements against {clean}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
