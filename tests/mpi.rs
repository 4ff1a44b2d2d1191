//! A run over MPI ranks (cargo feature `mpi`; `.ci/run` installs Open MPI and runs these with
//! `cargo test --release --features mpi --test mpi`): `mpirun -n 2` and `-n 3` give the very
//! outputs of one process, byte for byte, for the Cornell box's bake, the documented
//! daylight-factor study, the documented annual study, and a study of three cases and the year
//! (its cases side by side on parts of the ranks). Every item split over the ranks is
//! computed from its own index and seeds, and gathered in order, so no sum changes its order:
//! the reference is the single process's output, and the comparison is exact. Only what
//! measures the run itself (seconds, memory, the output paths) differs in the reports. A bad
//! input fails every rank with the same one-line error, and nothing is written.

#![cfg(feature = "mpi")]

mod common;
use common::*;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

/// `mpirun -n RANKS lambert ARGS` from the project's root (as root in CI, more ranks than
/// cores, each rank free to use any core).
fn mpirun(ranks: usize, args: &[&str]) -> Output {
    Command::new("mpirun")
        .args([
            "--allow-run-as-root",
            "--oversubscribe",
            "--bind-to",
            "none",
            "-n",
            &ranks.to_string(),
            env!("CARGO_BIN_EXE_lambert"),
        ])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run mpirun (apt-get install openmpi-bin, as .ci/run does)")
}

/// A report without what measures the run (times, memory, rays per second) and with the output
/// directory's name taken out of its paths.
fn comparable(v: &Value, out: &str) -> Value {
    const RUN: [&str; 7] = [
        "seconds",
        "memory",
        "bytes",
        "per_second",
        "peak",
        "resident",
        "embree_share",
    ];
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| !RUN.iter().any(|r| k.contains(r)))
                .map(|(k, x)| (k.clone(), comparable(x, out)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(|x| comparable(x, out)).collect()),
        Value::String(s) => Value::String(s.replace(out, "OUT")),
        x => x.clone(),
    }
}

/// Every file of `a` is in `b` with the same bytes (reports: the same once `comparable`).
fn same_outputs(a: &Path, b: &Path, what: &str) {
    let mut names: Vec<_> = std::fs::read_dir(a)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    let theirs = std::fs::read_dir(b).unwrap().count();
    assert_eq!(names.len(), theirs, "{what}: the same files");
    for name in names {
        let (x, y) = (
            std::fs::read(a.join(&name)).unwrap(),
            std::fs::read(b.join(&name)).unwrap(),
        );
        let name = name.to_string_lossy();
        if name.ends_with(".json") {
            let (x, y): (Value, Value) = (
                serde_json::from_slice(&x).unwrap(),
                serde_json::from_slice(&y).unwrap(),
            );
            let (x, y) = (
                comparable(&x, &a.display().to_string()),
                comparable(&y, &b.display().to_string()),
            );
            if x != y {
                let _ = std::fs::write(b.join("left.txt"), format!("{x:#}"));
                let _ = std::fs::write(b.join("right.txt"), format!("{y:#}"));
            }
            assert!(
                x == y,
                "{what}: {name} differs (left.txt, right.txt in {})",
                b.display()
            );
        } else if name.ends_with(".html") {
            // The report page shows the run's seconds and the output paths; its viewers and
            // plans are the parts that carry results.
            let strip = |h: &[u8], dir: &Path| {
                let h = String::from_utf8_lossy(h).replace(&dir.display().to_string(), "OUT");
                h.split("<iframe")
                    .skip(1)
                    .map(str::to_string)
                    .collect::<Vec<_>>()
            };
            assert_eq!(strip(&x, a), strip(&y, b), "{what}: {name}'s viewers");
        } else {
            assert!(x == y, "{what}: {name} differs");
        }
    }
}

/// A run that failed: its standard error, and its lines that report an error (one a rank).
fn failed(o: &Output) -> (String, Vec<String>) {
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let errors = stderr
        .lines()
        .filter(|l| l.starts_with("error: "))
        .map(str::to_string)
        .collect();
    (stderr, errors)
}

/// `lambert study STUDY --out OUT -q EXTRA..` on `ranks` ranks, which must fail with one and
/// the same error line on every rank: that line.
fn fails_alike(ranks: usize, study: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "study",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ];
    args.extend_from_slice(extra);
    let (stderr, errors) = failed(&mpirun(ranks, &args));
    assert_eq!(errors.len(), ranks, "one error line a rank: {stderr}");
    assert!(errors.iter().all(|l| *l == errors[0]), "{stderr}");
    errors[0].clone()
}

/// Files left in `out` (none when it was never made).
fn left_in(out: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(out)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// `study` written as `name` in `dir`: its path.
fn write_study(dir: &Path, name: &str, study: &Value) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, study.to_string()).unwrap();
    path
}

/// A study of three cases and the year on the shipped office: the year builds on the
/// daylight-factor case with all ranks, and the two other cases run side by side on parts of
/// the ranks (`study::parts`; on 3 ranks one part has ranks 1 and 2, led by rank 1).
fn cases_and_year(dir: &Path) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let study = serde_json::json!({
        "scene": root.join("models/side_office.gltf"),
        "quality": "draft",
        "cases": [
            {"name": "daylight factor", "sky": {"model": "cie-overcast"}},
            {"name": "21 December 10:00", "time": "2026-12-21T10:00",
             "sky": {"model": "cie-general", "type": 12,
                     "diffuse_horizontal_illuminance": 8000,
                     "direct_normal_illuminance": 45000}},
            {"name": "pendant", "sky": {"model": "none"}}
        ],
        "site": {"latitude": 52.37, "longitude": 4.9, "time_zone": 1.0},
        "annual": {"weather": root.join("models/synthetic_year.epw")},
        "grids": [
            {"type": "horizontal", "name": "work plane", "surface": "Floor"},
            {"type": "wall", "name": "north wall", "surface": "WallNorth", "spacing": 0.25}
        ]
    });
    write_study(dir, "cases_and_year.json", &study)
        .display()
        .to_string()
}

#[test]
fn ranks_give_one_process_s_bake_and_studies() {
    let dir = temp_dir("mpi");
    let mixed = cases_and_year(&dir);
    for (what, args) in [
        (
            "Cornell box",
            vec![
                "bake",
                "models/cornell_box.gltf",
                "--quality",
                "draft",
                "-q",
            ],
        ),
        (
            "daylight-factor study",
            vec![
                "study",
                "docs/study_example.json",
                "--sky",
                "cie-overcast",
                "--quality",
                "draft",
                "-q",
            ],
        ),
        (
            "annual study",
            vec![
                "study",
                "docs/study_annual_example.json",
                "--quality",
                "draft",
                "-q",
            ],
        ),
        ("three cases and the year", vec!["study", &mixed, "-q"]),
    ] {
        let out = |ranks: usize| dir.join(format!("{}-{ranks}", what.replace(' ', "_")));
        let with_out = |ranks: usize| -> Vec<String> {
            let o = out(ranks);
            std::fs::create_dir_all(&o).unwrap();
            let mut a: Vec<String> = args.iter().map(|s| s.to_string()).collect();
            if args[0] == "bake" {
                a.extend([
                    "-o".into(),
                    o.join("baked.glb").display().to_string(),
                    "--report".into(),
                    o.join("report.json").display().to_string(),
                ]);
            } else {
                a.extend(["--out".into(), o.display().to_string()]);
            }
            a
        };
        let single = with_out(0);
        let single: Vec<&str> = single.iter().map(String::as_str).collect();
        let o = lambert(&single);
        assert!(
            o.status.success(),
            "{what}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        for ranks in [2, 3] {
            let a = with_out(ranks);
            let a: Vec<&str> = a.iter().map(String::as_str).collect();
            let o = mpirun(ranks, &a);
            assert!(
                o.status.success(),
                "{what} on {ranks} ranks: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            same_outputs(&out(0), &out(ranks), &format!("{what}, {ranks} ranks"));
        }
    }
}

#[test]
fn a_bad_input_fails_every_rank_with_the_same_line() {
    let dir = temp_dir("mpi-bad");
    let study = write_study(
        &dir,
        "bad.json",
        &serde_json::json!({"scene": "no_such_model.gltf",
                            "cases": [{"name": "df", "sky": {"model": "cie-overcast"}}]}),
    );
    let out = dir.join("out");
    let line = fails_alike(3, &study, &out, &[]);
    assert!(line.contains("no_such_model.gltf"), "{line}");
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn a_failure_on_one_rank_alone_fails_them_all() {
    // Only rank 0 checks the outputs' places: an output folder that cannot be made fails rank 0
    // before the work, and the others learn it at the study's first agreement.
    let dir = temp_dir("mpi-unusable");
    let blocker = dir.join("file");
    std::fs::write(&blocker, b"not a folder").unwrap();
    let study = Path::new("docs/study_annual_example.json");
    fails_alike(2, study, &blocker.join("out"), &["--quality", "draft"]);
}

#[test]
fn a_dark_case_fails_every_rank_before_any_bake() {
    // On 2 ranks the two cases would run side by side, one a rank (`study::parts`). The second
    // case, with no sky and its lamps off, is refused when the study is read, on every rank
    // alike, before either case's bake: both ranks say the same line, and no file is left.
    // (What is left to fail within one part's bake is a memory limit, which
    // `a_memory_limit_passed_on_some_ranks_fails_all_with_one_line` agrees over the parts, or
    // a result that is not finite, which no shipped input gives.)
    let dir = temp_dir("mpi-part");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/side_office.gltf");
    let study = write_study(
        &dir,
        "dark.json",
        &serde_json::json!({
            "scene": scene,
            "quality": "draft",
            "cases": [
                {"name": "daylight factor", "sky": {"model": "cie-overcast"}},
                {"name": "dark", "sky": {"model": "none"}, "electric_light": false}
            ],
            "grids": [{"type": "horizontal", "name": "work plane", "surface": "Floor"}]
        }),
    );
    let out = dir.join("out");
    let line = fails_alike(2, &study, &out, &[]);
    assert!(
        line.contains("case 'dark'") && line.contains("nothing lights this case"),
        "{line}"
    );
    assert_eq!(left_in(&out), Vec::<String>::new(), "no file is left");
}

#[test]
fn a_memory_limit_passed_on_some_ranks_fails_all_with_one_line() {
    // The memory check reads each rank's own resident memory, so its message differs from
    // rank to rank; the check is agreed where it is made (`pipeline::memory::Budget`), and
    // every rank says the lowest failing rank's line. 3 ranks, four cases side by side.
    let dir = temp_dir("mpi-memory");
    let out = dir.join("out");
    let study = Path::new("docs/study_example.json");
    let line = fails_alike(
        3,
        study,
        &out,
        &["--quality", "draft", "--max-memory", "1M"],
    );
    // Rank 0 fails first, on its own first case: the line names it.
    assert!(
        line.contains("case 'daylight factor', mesh:") && line.contains("memory budget"),
        "{line}"
    );
    assert_eq!(left_in(&out), Vec::<String>::new(), "no file is left");
}

#[test]
fn an_output_refused_on_rank_0_mid_run_fails_every_rank() {
    // A points file named as the daylight-factor case's work-plane CSV will be, in the output
    // folder: rank 0 alone refuses that output (it would overwrite an input) when the case is
    // written, before the year's collectives. It keeps step with the others to the end
    // (`io::Outputs::stage` keeps the error for `commit`), so no rank waits for ever.
    let dir = temp_dir("mpi-collide");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::write(dir.join("df_work_plane.csv"), "2.0 0.8 2.0 0 1 0\n").unwrap();
    let study = write_study(
        &dir,
        "collide.json",
        &serde_json::json!({
            "scene": root.join("models/side_office.gltf"),
            "quality": "draft",
            "cases": [{"name": "df", "sky": {"model": "cie-overcast"}}],
            "annual": {"weather": root.join("models/synthetic_year.epw")},
            "points": [{"name": "desk", "file": "df_work_plane.csv"}],
            "grids": [{"type": "horizontal", "name": "work plane", "surface": "Floor"}]
        }),
    );
    let line = fails_alike(2, &study, &dir, &[]);
    assert!(line.contains("would overwrite the input"), "{line}");
    assert_eq!(
        left_in(&dir),
        ["collide.json", "df_work_plane.csv"],
        "no output is left"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("df_work_plane.csv")).unwrap(),
        "2.0 0.8 2.0 0 1 0\n",
        "the input is as it was"
    );
}

#[test]
fn rank_0_alone_reads_the_inputs() {
    // Rank 0 works in a folder with the study and every file it reads (the scene, a
    // luminaire schedule and its IES and EULUMDAT files, a points file, the weather); rank 1
    // works in an empty folder, where those relative paths name nothing. The run still gives
    // the single process's outputs: rank 1 read every input from rank 0
    // (`cluster::read_at_root`), and wrote nothing.
    let dir = temp_dir("mpi-inputs");
    let (here, empty) = (dir.join("inputs"), dir.join("empty"));
    std::fs::create_dir_all(&here).unwrap();
    std::fs::create_dir_all(&empty).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for f in [
        "models/side_office.gltf",
        "models/synthetic_year.epw",
        "models/luminaires/downlight.ies",
        "models/luminaires/wallwasher.ldt",
    ] {
        let from = root.join(f);
        std::fs::copy(&from, here.join(from.file_name().unwrap())).unwrap();
    }
    let schedule = std::fs::read_to_string(root.join("docs/luminaires_example.json")).unwrap();
    std::fs::write(
        here.join("lum.json"),
        schedule.replace("../models/luminaires/", ""),
    )
    .unwrap();
    std::fs::write(
        here.join("desk.pts"),
        "2.0 0.8 2.0 0 1 0\n3.0 0.8 2.5 0 1 0\n",
    )
    .unwrap();
    let study = serde_json::json!({
        "scene": "side_office.gltf",
        "quality": "draft",
        "luminaires": "lum.json",
        "cases": [
            {"name": "daylight factor", "sky": {"model": "cie-overcast"}},
            {"name": "lamps", "sky": {"model": "none"}}
        ],
        "annual": {"weather": "synthetic_year.epw"},
        "points": [{"name": "desk", "file": "desk.pts"}],
        "grids": [{"type": "horizontal", "name": "work plane", "surface": "Floor"}]
    });
    write_study(&here, "study.json", &study);
    // The outputs' folder by its full path: the report names its files so.
    let args = |out: &str| {
        let out = here.join(out).display().to_string();
        ["study", "study.json", "--out", &out, "-q"].map(String::from)
    };
    let lambert = env!("CARGO_BIN_EXE_lambert");
    let single = Command::new(lambert)
        .args(args("one"))
        .current_dir(&here)
        .output()
        .unwrap();
    assert!(
        single.status.success(),
        "{}",
        String::from_utf8_lossy(&single.stderr)
    );
    // mpirun's MPMD form: one rank a context, each with its own working folder.
    let mut mpi = Command::new("mpirun");
    mpi.args([
        "--allow-run-as-root",
        "--oversubscribe",
        "--bind-to",
        "none",
    ]);
    for (k, wdir) in [&here, &empty].into_iter().enumerate() {
        if k > 0 {
            mpi.arg(":");
        }
        mpi.args(["-n", "1", "--wdir", wdir.to_str().unwrap(), lambert]);
        mpi.args(args("two"));
    }
    let o = mpi.output().expect("run mpirun");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_outputs(
        &here.join("one"),
        &here.join("two"),
        "inputs read by rank 0",
    );
    assert_eq!(
        left_in(&empty),
        Vec::<String>::new(),
        "rank 1 wrote nothing"
    );
}
