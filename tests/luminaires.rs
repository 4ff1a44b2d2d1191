//! Luminaires with measured photometry (issue 14): an IES LM-63 file named by a glTF light
//! node's `extras.photometry`, over a black floor, read at sensors against the closed form of
//! a point source, `E = I(gamma, C) cos(gamma) / d^2` (no inter-reflection from a black floor).

mod common;
use common::*;
use serde_json::json;

/// `I(gamma, C) = 1000 cos(gamma) (1 + 0.5 sin(gamma) cos(2 C))` below the horizon: the
/// analytic distribution the files tabulate (one value at nadir, as any real one has).
fn analytic(gamma_deg: f64, c_deg: f64) -> f64 {
    let g = gamma_deg.to_radians();
    if g >= std::f64::consts::FRAC_PI_2 {
        return 0.0;
    }
    1000.0 * g.cos() * (1.0 + 0.5 * g.sin() * (2.0 * c_deg.to_radians()).cos())
}

/// A distribution with no mirror symmetry, `1000 cos(gamma) (1 + 0.5 sin(gamma) sin(C))`:
/// brighter toward C90 than C270, so that it tells counter-clockwise from clockwise.
fn lopsided(gamma_deg: f64, c_deg: f64) -> f64 {
    let g = gamma_deg.to_radians();
    if g >= std::f64::consts::FRAC_PI_2 {
        return 0.0;
    }
    1000.0 * g.cos() * (1.0 + 0.5 * g.sin() * c_deg.to_radians().sin())
}

/// An IES LM-63-2002 file of `analytic` on 2.5 degree steps, with the horizontal angles of
/// `symmetry`: 0-90 (quadrant), 0-180 (bilateral) or 0-360 (full).
fn ies(last_c: u32) -> String {
    ies_of(last_c, analytic)
}

fn ies_of(last_c: u32, analytic: fn(f64, f64) -> f64) -> String {
    let gammas: Vec<f64> = (0..=36).map(|k| 2.5 * k as f64).collect();
    let cs: Vec<f64> = (0..=last_c / 5).map(|k| 5.0 * k as f64).collect();
    let mut text = format!(
        "IESNA:LM-63-2002\n[TEST] analytic\n[MANUFAC] Lambert tests\nTILT=NONE\n1 -1 1 {} {} 1 2 0 0 0\n1 1 25\n",
        gammas.len(),
        cs.len()
    );
    let line = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.6}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    text += &format!("{}\n{}\n", line(&gammas), line(&cs));
    for &c in &cs {
        let row: Vec<f64> = gammas.iter().map(|&g| analytic(g, c)).collect();
        text += &(line(&row) + "\n");
    }
    text
}

/// A EULUMDAT file of `analytic` on the same steps, for symmetry indicator `isym` (0: full,
/// 2: about C0-C180, 4: about both planes), 1,000 lm of lamps so that cd/klm are cd.
fn ldt_of(isym: u32, analytic: fn(f64, f64) -> f64) -> String {
    let gammas: Vec<f64> = (0..=36).map(|k| 2.5 * k as f64).collect();
    let all_c: Vec<f64> = (0..72).map(|k| 5.0 * k as f64).collect();
    let kept: Vec<f64> = match isym {
        0 => all_c.clone(),
        2 => all_c.iter().copied().filter(|&c| c <= 180.0).collect(),
        4 => all_c.iter().copied().filter(|&c| c <= 90.0).collect(),
        _ => unreachable!(),
    };
    let mut l: Vec<String> = vec![
        "Lambert tests".into(),
        "1".into(),
        isym.to_string(),
        all_c.len().to_string(),
        "5".into(),
        gammas.len().to_string(),
        "2.5".into(),
        "report".into(),
        "analytic luminaire".into(),
        "A-1".into(),
        "analytic.ldt".into(),
        "2026-12-18".into(),
    ];
    l.extend(
        [
            "100", "100", "50", "80", "80", "0", "0", "0", "0", "100", "100", "1", "0", "1",
        ]
        .map(String::from),
    );
    l.extend(["1", "LED", "1000", "3000", "80", "25"].map(String::from));
    l.extend((0..10).map(|_| "0.5".to_string()));
    l.extend(all_c.iter().map(|c| format!("{c}")));
    l.extend(gammas.iter().map(|g| format!("{g}")));
    for &c in &kept {
        l.extend(gammas.iter().map(|&g| format!("{:.6}", analytic(g, c))));
    }
    l.join("\n") + "\n"
}

/// An IES file of a Lambertian luminaire, `I = i0 cos(gamma)` cd, with a flat square opening
/// of side `size` metres.
fn lambertian_ies(i0: f64, size: f64) -> String {
    let gammas: Vec<String> = (0..=36).map(|k| format!("{}", 2.5 * k as f64)).collect();
    let values: Vec<String> = (0..=36)
        .map(|k| format!("{:.6}", i0 * (2.5 * k as f64).to_radians().cos().max(0.0)))
        .collect();
    format!(
        "IESNA:LM-63-2002\n[TEST] Lambertian square\nTILT=NONE\n1 -1 1 37 1 1 2 {size} {size} 0\n1 1 0\n{}\n0\n{}\n",
        gammas.join(" "),
        values.join(" ")
    )
}

/// A black 20 x 20 m floor at y = 0 and one light node 3 m over the origin whose -Z is the
/// nadir (straight down) and whose +X, the C0 plane, is turned `spin_deg` counter-clockwise
/// seen from above.
fn scene(photometry: &str, spin_deg: f64) -> serde_json::Value {
    scene_at(photometry, spin_deg, 3.0)
}

/// `scene` with the light `height` metres over the floor.
fn scene_at(photometry: &str, spin_deg: f64, height: f64) -> serde_json::Value {
    let s = 10.0f32;
    let positions = [
        -s, 0.0, -s, -s, 0.0, s, s, 0.0, s, -s, 0.0, -s, s, 0.0, s, s, 0.0, -s,
    ];
    let mut doc = minimal(&positions, None);
    doc["materials"] = json!([{"pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0}}]);
    // Rotation about Y by the spin, after -90 degrees about X (-Z to -Y).
    let (a, b) = ((spin_deg / 2.0).to_radians(), (-45.0f64).to_radians());
    let qy = [0.0, a.sin(), 0.0, a.cos()];
    let qx = [b.sin(), 0.0, 0.0, b.cos()];
    let q = [
        qy[3] * qx[0] + qy[0] * qx[3] + qy[1] * qx[2] - qy[2] * qx[1],
        qy[3] * qx[1] - qy[0] * qx[2] + qy[1] * qx[3] + qy[2] * qx[0],
        qy[3] * qx[2] + qy[0] * qx[1] - qy[1] * qx[0] + qy[2] * qx[3],
        qy[3] * qx[3] - qy[0] * qx[0] - qy[1] * qx[1] - qy[2] * qx[2],
    ];
    doc["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    doc["extensions"] =
        json!({"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 1000.0}]}});
    doc["nodes"].as_array_mut().unwrap().push(json!({
        "translation": [0.0, height, 0.0],
        "rotation": q,
        "extensions": {"KHR_lights_punctual": {"light": 0}},
        "extras": {"photometry": photometry}
    }));
    doc["scenes"][0]["nodes"] = json!([0, 1]);
    doc
}

/// Bake `doc` in `dir` with up-facing sensors at `points` on the floor; their illuminance.
fn readings(dir: &std::path::Path, doc: &serde_json::Value, points: &[(f64, f64)]) -> Vec<f64> {
    let gltf = dir.join("floor.gltf");
    std::fs::write(&gltf, serde_json::to_string(doc).unwrap()).unwrap();
    let pts = dir.join("floor.pts");
    let text: String = points
        .iter()
        .map(|(x, z)| format!("{x} 0 {z} 0 1 0\n"))
        .collect();
    std::fs::write(&pts, text).unwrap();
    let csv = dir.join("floor.csv");
    let out = lambert(&[
        "bake",
        gltf.to_str().unwrap(),
        "-o",
        dir.join("floor.glb").to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--points-out",
        csv.to_str().unwrap(),
        "--quality",
        "draft",
        "-q",
        "--report",
        dir.join("floor.json").to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "bake failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

/// Floor points in several C planes and at several angles from nadir, with the C angle each
/// lies in for a C0 plane turned `spin_deg` counter-clockwise seen from above.
fn points(spin_deg: f64) -> Vec<((f64, f64), f64, f64)> {
    let mut out = Vec::new();
    for world_deg in [0.0, 20.0, 55.0, 100.0, 160.0, 215.0, 300.0] {
        for r in [0.0, 1.0, 2.5, 4.0] {
            let w = f64::to_radians(world_deg);
            // Counter-clockwise seen from above (+Y) turns +X toward -Z.
            let (x, z) = (r * w.cos(), -r * w.sin());
            let h = 3.0f64;
            let gamma = r.atan2(h).to_degrees();
            let c = (world_deg - spin_deg).rem_euclid(360.0);
            out.push(((x, z), gamma, c));
        }
    }
    out
}

#[test]
fn a_photometric_luminaire_lights_a_black_floor_as_its_table_says() {
    // Reference: E = I(gamma, C) cos(gamma) / d^2 with d = h / cos(gamma), from the analytic
    // distribution the file tabulates (2.5 degree by 5 degree steps; interpolation error well
    // under 0.1%). Quadrant, bilateral and full files of the same distribution must agree, and
    // turning the node about its nadir must turn the C planes with it.
    let dir = temp_dir("luminaire-floor");
    // IES files by their last horizontal angle, EULUMDAT files (.ldt) by their symmetry
    // indicator: the same distributions must read the same.
    // Per case: the format, its last horizontal angle or symmetry, a rotation, the intensity.
    type Case = (&'static str, u32, f64, fn(f64, f64) -> f64);
    let cases: [Case; 9] = [
        ("ies", 90, 0.0, analytic),
        ("ies", 180, 0.0, analytic),
        ("ies", 360, 0.0, analytic),
        ("ies", 90, 30.0, analytic),
        ("ies", 360, 0.0, lopsided),
        ("ies", 360, 30.0, lopsided),
        ("ldt", 4, 30.0, analytic),
        ("ldt", 2, 0.0, analytic),
        ("ldt", 0, 30.0, lopsided),
    ];
    for (k, (format, last_c, spin, analytic)) in cases.into_iter().enumerate() {
        let file = format!("case{k}.{format}");
        let text = if format == "ies" {
            ies_of(last_c, analytic)
        } else {
            ldt_of(last_c, analytic)
        };
        std::fs::write(dir.join(&file), text).unwrap();
        let pts = points(spin);
        let xy: Vec<(f64, f64)> = pts.iter().map(|p| p.0).collect();
        let got = readings(&dir, &scene(&file, spin), &xy);
        for ((p, gamma, c), e) in pts.iter().zip(&got) {
            let g = gamma.to_radians();
            let d2 = 9.0 + p.0 * p.0 + p.1 * p.1;
            let want = analytic(*gamma, *c) * g.cos() / d2;
            assert!(
                rel(*e, want) < 0.005,
                "C 0..{last_c}, spin {spin}: at {p:?} (gamma {gamma:.1}, C {c:.1}) {e} lux, closed form {want}"
            );
        }
        // The report's luminaire: the flux of either distribution is that of its cosine part,
        // pi I0 = 1000 pi lm (the C terms integrate to 0 over the circle), and the file's 25 W.
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("floor.json")).unwrap()).unwrap();
        let l = &report["luminaires"][0];
        assert!(
            rel(
                l["flux_lm"].as_f64().unwrap(),
                1000.0 * std::f64::consts::PI
            ) < 2e-3,
            "{l}"
        );
        assert_eq!(l["watts"].as_f64(), Some(25.0), "{file}");
        assert_eq!(report["luminaire_watts"].as_f64(), Some(25.0));
        assert!(l["file"].as_str().unwrap().ends_with(&file));
    }
}

#[test]
fn a_malformed_photometry_file_is_refused_naming_its_line() {
    let dir = temp_dir("luminaire-bad");
    let mut text = ies(90);
    text = text.replacen("1 1 25", "1 1 x25", 1);
    std::fs::write(dir.join("bad.ies"), text).unwrap();
    let gltf = dir.join("bad.gltf");
    std::fs::write(
        &gltf,
        serde_json::to_string(&scene("bad.ies", 0.0)).unwrap(),
    )
    .unwrap();
    let out = lambert(&[
        "bake",
        gltf.to_str().unwrap(),
        "-o",
        dir.join("bad.glb").to_str().unwrap(),
        "--quality",
        "draft",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.ies:6: 'x25' is not a number")
            && err.contains("nodes[1].extras.photometry"),
        "{err}"
    );
    assert!(!dir.join("bad.glb").exists());
}

#[test]
fn an_output_onto_a_photometry_file_is_refused() {
    // The photometry file is an input like the glTF's buffers: no output may replace it.
    let dir = temp_dir("luminaire-overwrite");
    std::fs::write(dir.join("lamp.ies"), ies(90)).unwrap();
    let gltf = dir.join("lamp.gltf");
    std::fs::write(
        &gltf,
        serde_json::to_string(&scene("lamp.ies", 0.0)).unwrap(),
    )
    .unwrap();
    let before = std::fs::read(dir.join("lamp.ies")).unwrap();
    let out = lambert(&[
        "bake",
        gltf.to_str().unwrap(),
        "-o",
        dir.join("lamp.glb").to_str().unwrap(),
        "--report",
        dir.join("lamp.ies").to_str().unwrap(),
        "--quality",
        "draft",
    ]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(dir.join("lamp.ies")).unwrap(), before);
    assert!(!dir.join("lamp.glb").exists());
}

#[test]
fn a_schedule_places_aims_and_spins_luminaires() {
    // The same black floor with no light of its own; a schedule puts the lopsided EULUMDAT
    // luminaire 3 m over the origin, aimed down and spun 30 degrees, dimmed to 0.5 with a
    // maintenance factor of 0.8: E = 0.4 I(gamma, C) cos(gamma) / d^2 within 0.5%.
    let dir = temp_dir("luminaire-schedule");
    std::fs::write(dir.join("lamp.ldt"), ldt_of(0, lopsided)).unwrap();
    let mut doc = scene("lamp.ldt", 0.0);
    doc["nodes"].as_array_mut().unwrap().pop();
    doc["scenes"][0]["nodes"] = json!([0]);
    doc.as_object_mut().unwrap().remove("extensions");
    doc.as_object_mut().unwrap().remove("extensionsUsed");
    let gltf = dir.join("floor.gltf");
    std::fs::write(&gltf, serde_json::to_string(&doc).unwrap()).unwrap();
    let schedule = json!({"luminaires": [{"file": "lamp.ldt", "position": [0, 3, 0], "aim": [0, -1, 0],
        "spin": 30, "dimming": 0.5, "maintenance_factor": 0.8, "group": "task"}]});
    std::fs::write(dir.join("schedule.json"), schedule.to_string()).unwrap();
    let pts = points(30.0);
    let text: String = pts
        .iter()
        .map(|((x, z), _, _)| format!("{x} 0 {z} 0 1 0\n"))
        .collect();
    std::fs::write(dir.join("floor.pts"), text).unwrap();
    let out = lambert(&[
        "bake",
        gltf.to_str().unwrap(),
        "-o",
        dir.join("floor.glb").to_str().unwrap(),
        "--luminaires",
        dir.join("schedule.json").to_str().unwrap(),
        "--points",
        dir.join("floor.pts").to_str().unwrap(),
        "--points-out",
        dir.join("floor.csv").to_str().unwrap(),
        "--report",
        dir.join("floor.json").to_str().unwrap(),
        "--quality",
        "draft",
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: Vec<f64> = std::fs::read_to_string(dir.join("floor.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    for ((p, gamma, c), e) in pts.iter().zip(&got) {
        let d2 = 9.0 + p.0 * p.0 + p.1 * p.1;
        let want = 0.4 * lopsided(*gamma, *c) * gamma.to_radians().cos() / d2;
        assert!(
            rel(*e, want) < 0.005,
            "at {p:?} (gamma {gamma:.1}, C {c:.1}) {e} lux, closed form {want}"
        );
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("floor.json")).unwrap()).unwrap();
    assert_eq!(report["luminaires"][0]["group"], "task");
    assert!(rel(report["luminaires"][0]["factor"].as_f64().unwrap(), 0.4) < 1e-12);
}

#[test]
fn the_documented_schedule_lights_the_simple_room() {
    // docs/luminaires.md's example: four downlights (I = 900 cos^1.5, so 2 pi 900 / 2.5 =
    // 2,262 lm each, times the maintenance factor 0.8) and a wall washer.
    let dir = temp_dir("luminaire-docs");
    let report = dir.join("room.json");
    let out = lambert(&[
        "bake",
        "models/simple_room.gltf",
        "-o",
        dir.join("room.glb").to_str().unwrap(),
        "--luminaires",
        "docs/luminaires_example.json",
        "--report",
        report.to_str().unwrap(),
        "--quality",
        "draft",
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let l = r["luminaires"].as_array().unwrap();
    assert_eq!(l.len(), 5);
    let downlight = 2.0 * std::f64::consts::PI * 900.0 / 2.5 * 0.8;
    for d in &l[..4] {
        assert!(rel(d["flux_lm"].as_f64().unwrap(), downlight) < 2e-3, "{d}");
        assert_eq!(d["group"], "downlights");
    }
    assert_eq!(l[4]["group"], "wall");
    assert_eq!(r["luminaire_watts"].as_f64(), Some(72.0));
    // The baked file keeps the luminaires (a point light of the same flux for other viewers,
    // the photometry, its scale and group in the node's extras): imported again, they are
    // the same luminaires, their factors applied once.
    let again = lambert::import(&dir.join("room.glb"), &Default::default()).expect("baked file");
    let mut found = 0;
    for light in &again.scene.lights {
        if let lambert::scene::light::Light::Goniometric {
            scale,
            group,
            photometry,
            ..
        } = light
        {
            found += 1;
            let flux = photometry.flux * lambert::math::luminance(*scale);
            if group.as_deref() == Some("downlights") {
                assert!(rel(flux, downlight) < 2e-3, "{flux}");
            }
        }
    }
    assert_eq!(found, 5);
    // `lambert glare` on the bake: a seated eye looking at the wall washer's wall.
    let (g, text) = seated_glare(&dir, &dir.join("room.glb"));
    assert!(text.starts_with("UGR "), "{text}");
    let ugr = g["ugr"].as_f64().unwrap();
    assert!((0.0..40.0).contains(&ugr), "{g}");
    assert_eq!(g["terms"].as_array().unwrap().len(), 5);
}

#[test]
fn a_luminous_opening_near_the_floor_is_an_area_source() {
    // A Lambertian luminaire (I = I0 cos(gamma), I0 = 360 cd) with a 0.6 m square opening,
    // 0.5 m over the black floor: its luminance is I0 / A = 1,000 cd/m2, and the floor under
    // it reads E = pi L F, F the point-to-square factor (Lambert's contour integral,
    // `common::contour_factor`). A point source would read I0 cos^2 / d^2 there: 44% high
    // right under it. Beyond ten opening sizes (6 m) the point source stands, within 1%.
    let dir = temp_dir("luminaire-near");
    let text = lambertian_ies(360.0, 0.6);
    std::fs::write(dir.join("square.ies"), text).unwrap();
    let h = 0.5;
    let pts: Vec<(f64, f64)> = vec![
        (0.0, 0.0),
        (0.2, 0.1),
        (0.5, 0.0),
        (1.0, -0.4),
        (2.0, 0.0),
        (3.3, 0.0),
        (5.0, 3.0),
        (6.5, 0.0),
        (8.0, -4.0),
    ];
    let got = readings(&dir, &scene_at("square.ies", 0.0, h), &pts);
    for ((x, z), e) in pts.iter().zip(&got) {
        let p = lambert::math::DVec3::new(*x, 0.0, *z);
        let s = 0.3;
        let square = [
            lambert::math::DVec3::new(-s, h, -s),
            lambert::math::DVec3::new(s, h, -s),
            lambert::math::DVec3::new(s, h, s),
            lambert::math::DVec3::new(-s, h, s),
        ];
        let f = contour_factor(p, lambert::math::DVec3::Y, &square).abs();
        let want = std::f64::consts::PI * 1000.0 * f;
        let tolerance = if (x * x + z * z + h * h).sqrt() < 6.0 {
            0.005
        } else {
            0.01
        };
        assert!(
            rel(*e, want) < tolerance,
            "at ({x}, {z}): {e} lux, area source {want}"
        );
    }
}

#[test]
fn ugr_of_one_luminaire_against_the_hand_computed_value() {
    // CIE 117-1995: UGR = 8 log10(0.25 / L_b * L^2 omega / p^2). A closed black room whose
    // walls glow at 10 cd/m2 (so the background is L_b = 10 cd/m2 exactly: black walls
    // reflect nothing of the luminaire), and one Lambertian luminaire, I = 1000 cos(gamma) cd,
    // with a flat 0.5 x 0.5 m opening: L = I / (A cos gamma) = 4,000 cd/m2 from any side.
    // Eye at (2, 1.2, 3.5) looking along -Z; luminaire at (2, 2.8, 1): offset (0, 1.6, -2.5),
    // d^2 = 8.81, so sigma = acos(2.5 / 2.968) = 32.62 degrees, tau = 0 (straight above the
    // line of sight), omega = 0.25 * (1.6 / 2.968) / 8.81 = 0.015297 sr, and the Guth index
    // p = exp((35.2 - 1.22) 1e-3 sigma + 21e-5 sigma^2) = 3.7859. UGR = 8 log10(0.025 *
    // 4000^2 * 0.015297 / 3.7859^2) = 21.04.
    use lambert::math::{DVec3, Rgb};
    use lambert::scene::light::Light;

    let text = lambertian_ies(1000.0, 0.5);
    let photometry = std::sync::Arc::new(
        lambert::io::photometry::parse_ies(&text, std::path::Path::new("l.ies")).unwrap(),
    );
    let mut b = Builder::default();
    let glow = b.material(material("glowing black", 0.0, 10.0, false));
    b.closed_box(DVec3::ZERO, DVec3::new(4.0, 3.0, 4.0), [glow; 6]);
    let lamp = |position: DVec3| Light::Goniometric {
        position,
        nadir: DVec3::NEG_Y,
        c0: DVec3::X,
        photometry: photometry.clone(),
        scale: Rgb::ONE,
        group: None,
    };
    b.light(lamp(DVec3::new(2.0, 2.8, 1.0)));
    // Behind the observer: no term.
    b.light(lamp(DVec3::new(2.0, 2.8, 3.9)));
    let scene = b.build();
    let bake = bake_draft(&scene, &[]);
    let render = lambert::render::RenderScene::from_bake(&bake.scene, &bake);
    let vis = render.visibility(0).unwrap();
    let (eye, view) = (DVec3::new(2.0, 1.2, 3.5), DVec3::NEG_Z);
    let r = lambert::render::glare::ugr(&render, &vis, eye, view, DVec3::Y, 4096);
    assert!(
        rel(r.background_cd_m2, 10.0) < 1e-3,
        "background {}",
        r.background_cd_m2
    );
    let t = &r.terms[0];
    let (sigma, d2) = ((2.5f64 / 8.81f64.sqrt()).acos().to_degrees(), 8.81);
    let omega = 0.25 * (1.6 / 8.81f64.sqrt()) / d2;
    let p = ((35.2 - 1.22) * 1e-3 * sigma + 21e-5 * sigma * sigma).exp();
    assert!(rel(t.luminance_cd_m2, 4000.0) < 1e-3, "{t:?}");
    assert!(rel(t.solid_angle_sr, omega) < 1e-9, "{t:?}");
    assert!(rel(t.position_index, p) < 1e-9, "{t:?}");
    let want = 8.0 * (0.25 / 10.0 * 4000.0f64.powi(2) * omega / (p * p)).log10();
    assert!((want - 21.04).abs() < 0.01, "hand value {want}");
    let ugr = r.ugr.expect("a rating");
    assert!((ugr - want).abs() < 0.1, "UGR {ugr}, by hand {want}");
    assert_eq!(r.terms[1].left_out.as_deref(), Some("behind the observer"));
}

#[test]
fn study_cases_switch_and_dim_light_groups() {
    // A study over the simple room with docs/luminaires_example.json: the pendant alone (both
    // groups off), the downlights at full, and the downlights at 0.3. Light adds linearly,
    // so the work plane at 0.3 reads the pendant plus 0.3 of what the downlights add, within
    // the readings' noise; an unknown group is refused naming the case.
    let dir = temp_dir("luminaire-study");
    let root = env!("CARGO_MANIFEST_DIR");
    let study = json!({
        "scene": format!("{root}/models/simple_room.gltf"),
        "luminaires": format!("{root}/docs/luminaires_example.json"),
        "sensor_reuse": 0,
        "cases": [
            {"name": "pendant", "sky": {"model": "none"}, "groups": {"downlights": 0, "wall": 0}},
            {"name": "downlights", "sky": {"model": "none"}, "groups": {"wall": 0}},
            {"name": "dimmed", "sky": {"model": "none"}, "groups": {"downlights": 0.3, "wall": 0}}
        ],
        "grids": [{"name": "desk", "type": "horizontal", "region": {"min": [0.5, 0.5], "max": [4.5, 3.5]}, "spacing": 0.5}],
        "glare": [{"name": "seat", "observer": [2.5, 1.2, 3.5], "view": [0, 0, -1], "rays": 2048, "limit": 19}]
    });
    let (file, out) = run_study(&dir, &study);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let mean = |k: usize| {
        report["cases"][k]["grids"][0]["illuminance"]["average"]
            .as_f64()
            .unwrap()
    };
    let (pendant, full, dimmed) = (mean(0), mean(1), mean(2));
    // Installed power density over the grid's 4 x 3 m region: four 15 W downlights on (the
    // wall washer off), and none without luminaires.
    let grid = |k: usize| &report["cases"][k]["grids"][0];
    assert_eq!(grid(1)["floor_area_m2"].as_f64(), Some(12.0));
    assert!(
        rel(
            grid(1)["lighting_power_density_w_m2"].as_f64().unwrap(),
            60.0 / 12.0
        ) < 1e-9
    );
    assert!(grid(0).get("lighting_power_density_w_m2").is_none());
    // The study's glare observer: none without luminaires (the pendant alone); with the
    // downlights, what `lambert glare` gives on that case's baked file.
    assert!(report["cases"][0]["glare"].as_array().unwrap().is_empty());
    let seat = &report["cases"][1]["glare"][0];
    let (g, _) = seated_glare(&dir, &out.join("downlights.glb"));
    let (study_ugr, file_ugr) = (seat["ugr"].as_f64().unwrap(), g["ugr"].as_f64().unwrap());
    assert!(
        (study_ugr - file_ugr).abs() < 0.1,
        "study {study_ugr}, lambert glare {file_ugr}"
    );
    assert_eq!(seat["within_limit"].as_bool(), Some(study_ugr <= 19.0));
    let want = pendant + 0.3 * (full - pendant);
    assert!(
        full > 1.5 * pendant,
        "the downlights add light: {pendant} -> {full}"
    );
    assert!(
        rel(dimmed, want) < 0.01,
        "dimmed {dimmed} lux, pendant + 0.3 downlights {want}"
    );

    let mut bad = study.clone();
    bad["cases"][2]["groups"] = json!({"spots": 0.5});
    std::fs::write(&file, bad.to_string()).unwrap();
    let o = lambert(&[
        "study",
        file.to_str().unwrap(),
        "--quality",
        "draft",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("case 'dimmed'.groups.spots") && err.contains("downlights, pendant, wall"),
        "{err}"
    );
}

/// Bake `scene` at draft without refinement (so that both bakes have the same vertices), relight
/// it by `factors` with `lambert relight`, and check it against a bake of `dimmed`: the mean
/// absolute difference over the vertices under 0.5% and under that between two bakes of the
/// dimmed state with other seeds (the form factors' own noise); all factors 1 add up to the
/// whole within 0.1%. Returns the baked file.
fn assert_relit_equals_dimmed(
    dir: &std::path::Path,
    scene: &lambert::Scene,
    groups: &[&str],
    factors: &[(&str, f64)],
    dimmed_scene: &lambert::Scene,
    skies: [Option<lambert::daylight::sky::Sky>; 2],
) -> std::path::PathBuf {
    let mut settings = lambert::BakeSettings::preset(lambert::Quality::Draft);
    settings.refine_passes = 0;
    let dimmed_settings = settings.clone();
    let (mut lit, mut dimmed_lit) = (scene.clone(), dimmed_scene.clone());
    (lit.sky, dimmed_lit.sky) = (skies[0], skies[1]);
    let (scene, dimmed_scene) = (&lit, &dimmed_lit);
    let bake_to = |scene: &lambert::Scene, settings: &lambert::BakeSettings, name: &str| {
        let bake = lambert::run(scene, settings, &[], 0, &lambert::Silent).unwrap();
        let extras = lambert::io::baked::Extras::new("test", settings, &bake);
        let path = dir.join(name);
        lambert::io::baked::write(&path, &bake.scene, &bake.baked, &extras, None).unwrap();
        (bake, path)
    };
    let (whole, baked) = bake_to(scene, &settings, "whole.glb");
    let names: Vec<&str> = whole
        .report
        .light_groups
        .iter()
        .map(|g| g.name.as_str())
        .collect();
    assert_eq!(names, groups);
    let (_, dimmed) = bake_to(dimmed_scene, &dimmed_settings, "dimmed.glb");
    let mut other = dimmed_settings.clone();
    other.form_factors.seed ^= 0x9E37_79B9;
    let (_, dimmed2) = bake_to(dimmed_scene, &other, "dimmed2.glb");
    let relit = dir.join("relit.glb");
    let mut args = vec![
        "relight".to_string(),
        baked.to_string_lossy().into_owned(),
        "-o".into(),
        relit.to_string_lossy().into_owned(),
    ];
    for (g, f) in factors {
        args.push("--group".into());
        args.push(format!("{g}={f}"));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = lambert(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let l1 = |x: &[f32], y: &[f32]| {
        let diff: f64 = x
            .iter()
            .zip(y)
            .map(|(&p, &q)| (p as f64 - q as f64).abs())
            .sum();
        diff / y.iter().map(|&q| q as f64).sum::<f64>()
    };
    let (a, b) = (vertex_lux(&relit), vertex_lux(&dimmed));
    assert_eq!(a.len(), b.len(), "one mesh, the same vertices");
    let noise = l1(&vertex_lux(&dimmed2), &b);
    let error = l1(&a, &b);
    assert!(
        error < 5e-3 && error < noise,
        "relit against the dimmed bake: {:.3}% (mean absolute difference over the vertices); two bakes of the dimmed state: {:.3}%",
        100.0 * error,
        100.0 * noise
    );
    let same = dir.join("same.glb");
    let out = lambert(&[
        "relight",
        baked.to_str().unwrap(),
        "-o",
        same.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (s, w) = (vertex_lux(&same), vertex_lux(&baked));
    assert!(
        l1(&s, &w) < 1e-3,
        "sum of groups against the whole: {:.2e}",
        l1(&s, &w)
    );
    baked
}

/// `lambert glare` on `baked` for a seated eye at (2.5, 1.2, 3.5) m looking along -Z with 2048
/// background rays, which must succeed: its JSON and what it printed.
fn seated_glare(dir: &std::path::Path, baked: &std::path::Path) -> (serde_json::Value, String) {
    let json_out = dir.join("glare.json");
    let out = lambert(&[
        "glare",
        baked.to_str().unwrap(),
        "--observer",
        "2.5,1.2,3.5",
        "--view",
        "0,0,-1",
        "--rays",
        "2048",
        "--json",
        json_out.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let g = serde_json::from_slice(&std::fs::read(&json_out).unwrap()).unwrap();
    (g, String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Write `study` as `DIR/study.json` and run it at draft into `DIR/out`, which must succeed:
/// the study file and the results folder.
fn run_study(
    dir: &std::path::Path,
    study: &serde_json::Value,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let file = dir.join("study.json");
    std::fs::write(&file, study.to_string()).unwrap();
    let out = dir.join("out");
    let o = lambert(&[
        "study",
        file.to_str().unwrap(),
        "--quality",
        "draft",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (file, out)
}

/// Every vertex's `_ILLUMINANCE` of a baked `.glb`, primitive after primitive, lux.
fn vertex_lux(path: &std::path::Path) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin = &bytes[20 + json_len + 8..];
    let mut out = Vec::new();
    for mesh in doc["meshes"].as_array().unwrap() {
        let k = mesh["primitives"][0]["attributes"]["_ILLUMINANCE"]
            .as_u64()
            .unwrap() as usize;
        let a = &doc["accessors"][k];
        let view = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
        let count = a["count"].as_u64().unwrap() as usize;
        out.extend(
            bin[offset..offset + 4 * count]
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap())),
        );
    }
    out
}

#[test]
fn relighting_a_bake_equals_a_bake_of_the_dimmed_scene() {
    // The documented schedule in the simple room: three light groups (the glTF pendant, the
    // downlights, the wall washer). The radiosity system is linear in its sources, so one
    // bake's groups recombined (`lambert relight`) must give what a bake of the dimmed scene
    // gives: downlights at 0.3, the pendant off, the wall washer as it was.
    let dir = temp_dir("relight");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut scene = lambert::import(&root.join("models/simple_room.gltf"), &Default::default())
        .unwrap()
        .scene;
    let (lights, _) =
        lambert::io::luminaires::read(&root.join("docs/luminaires_example.json")).unwrap();
    for (light, name) in lights {
        scene.push_light(light, name);
    }
    // 1. On one mesh, the pendant kept at intensity 0 (its shadow lines stay in the
    // conforming split).
    let mut dimmed_scene = scene.clone();
    for i in 0..dimmed_scene.lights.len() {
        let f = match dimmed_scene.light_group(i).as_str() {
            "pendant" => 0.0,
            "downlights" => 0.3,
            _ => 1.0,
        };
        dimmed_scene.lights[i].scale_by(f);
    }
    let baked = assert_relit_equals_dimmed(
        &dir,
        &scene,
        &["pendant", "downlights", "wall"],
        &[("downlights", 0.3), ("pendant", 0.0)],
        &dimmed_scene,
        [None, None],
    );

    // 2. As a designer works: a study case of the dimmed state, baked on its own mesh
    // (refined as its own light asks), against the relit file: each surface's mean
    // illuminance within 0.5%. (Point by point the two meshes interpolate differently: two
    // bakes of one state on different meshes differ so too.)
    let study = json!({
        "scene": root.join("models/simple_room.gltf"),
        "luminaires": root.join("docs/luminaires_example.json"),
        "cases": [
            {"name": "all", "sky": {"model": "none"}},
            {"name": "dimmed", "sky": {"model": "none"}, "groups": {"downlights": 0.3, "pendant": 0}}
        ],
        "grids": [{"name": "desk", "type": "horizontal", "region": {"min": [0.5, 0.5], "max": [4.5, 3.5]}, "spacing": 1.0}]
    });
    let (_, results) = run_study(&dir, &study);
    let relit = dir.join("relit_study.glb");
    let o = lambert(&[
        "relight",
        results.join("all.glb").to_str().unwrap(),
        "-o",
        relit.to_str().unwrap(),
        "--group",
        "downlights=0.3",
        "--group",
        "pendant=0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let by_material = |path: &std::path::Path| {
        let scene = lambert::io::baked::read(path).unwrap().unwrap();
        scene.mean_illuminance_by_surface()
    };
    let (relit_means, case_means) = (
        by_material(&relit),
        by_material(&results.join("dimmed.glb")),
    );
    assert_eq!(relit_means.len(), case_means.len());
    for ((name, r), (_, c)) in relit_means.iter().zip(&case_means) {
        assert!(
            rel(*r, *c) < 5e-3,
            "{name}: relit {r} lx, bake of the dimmed case {c} lx"
        );
    }
    // A group the file does not have is refused, naming the groups it has.
    let o = lambert(&[
        "relight",
        baked.to_str().unwrap(),
        "-o",
        dir.join("x.glb").to_str().unwrap(),
        "--group",
        "spots=1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--group spots") && err.contains("pendant, downlights, wall"),
        "{err}"
    );
}

#[test]
fn a_baked_file_keeps_its_luminaires_when_their_files_are_gone() {
    // The baked file carries each luminaire's table (`photometry_text`): moved to a machine
    // without the photometry files, it is the same lighting design.
    let dir = temp_dir("luminaire-move");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let ies = dir.join("downlight.ies");
    std::fs::copy(root.join("models/luminaires/downlight.ies"), &ies).unwrap();
    let schedule = dir.join("schedule.json");
    std::fs::write(
        &schedule,
        json!({"luminaires": [{"file": "downlight.ies", "position": [2.5, 2.9, 2.0], "group": "downlights"}]})
            .to_string(),
    )
    .unwrap();
    let baked = dir.join("room.glb");
    let out = lambert(&[
        "bake",
        "models/simple_room.gltf",
        "-o",
        baked.to_str().unwrap(),
        "--luminaires",
        schedule.to_str().unwrap(),
        "--quality",
        "draft",
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_file(&ies).unwrap();
    let again = lambert::import(&baked, &Default::default()).expect("the baked file alone");
    let flux: Vec<f64> = again
        .scene
        .lights
        .iter()
        .filter_map(|l| match l {
            lambert::scene::light::Light::Goniometric {
                photometry, scale, ..
            } => Some(photometry.flux * lambert::math::luminance(*scale)),
            _ => None,
        })
        .collect();
    // I = 900 cos^1.5 over the lower hemisphere: 2 pi 900 / 2.5 lm.
    assert_eq!(flux.len(), 1);
    assert!(
        rel(flux[0], 2.0 * std::f64::consts::PI * 900.0 / 2.5) < 2e-3,
        "{flux:?}"
    );
}

#[test]
fn relighting_switches_emissive_materials() {
    // Two ceiling panels of two emissive materials in a grey box: each material is a light
    // group. The bright one off and the other at half, against a bake with those emissions;
    // the relit file's source parameters carry the new emissions.
    let dir = temp_dir("relight-emissive");
    let mut b = Builder {
        scene: lambert::Scene::default(),
    };
    let grey = b.material(material("grey", 0.5, 0.0, false));
    let a = b.material(material("panel a", 0.0, 800.0, false));
    let c = b.material(material("panel b", 0.0, 300.0, false));
    let p = lambert::math::DVec3::new;
    b.closed_box(p(0.0, 0.0, 0.0), p(4.0, 3.0, 4.0), [grey; 6]);
    let panel = |b: &mut Builder, x0: f64, z0: f64, m| {
        let (x1, z1, h) = (x0 + 0.6, z0 + 0.6, 2.95);
        b.quad(p(x0, h, z0), p(x1, h, z0), p(x1, h, z1), p(x0, h, z1), m);
    };
    panel(&mut b, 0.7, 0.7, a);
    panel(&mut b, 2.7, 2.7, c);
    let scene = b.build();
    let mut dimmed = scene.clone();
    dimmed.materials[a.0 as usize].emission *= 0.0;
    dimmed.materials[c.0 as usize].emission *= 0.5;
    assert_relit_equals_dimmed(
        &dir,
        &scene,
        &["panel a", "panel b"],
        &[("panel a", 0.0), ("panel b", 0.5)],
        &dimmed,
        [None, None],
    );
    let bytes = std::fs::read(dir.join("relit.glb")).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let emitted = |name: &str| {
        let m = doc["materials"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["name"] == name)
            .unwrap();
        m["extras"]["lambert_source_material"]["emitted_luminance_cd_m2"][0]
            .as_f64()
            .unwrap()
    };
    assert_eq!(emitted("panel a"), 0.0);
    assert!(rel(emitted("panel b"), 150.0) < 1e-9);
}

#[test]
fn relighting_dims_the_daylight_and_switches_a_lamp() {
    // CIE 171's room with a roof opening under the overcast sky, and a lamp: two groups, the
    // lamp (`light 1`) and the daylight. The daylight at half and the lamp off, against a bake
    // under a sky of half the illuminance with the lamp at intensity 0.
    use lambert::daylight::sky::{Sky, SkyModel};
    let dir = temp_dir("relight-daylight");
    let mut scene = roof_opening_room(None);
    scene.push_light(
        lambert::scene::light::Light::Point {
            position: lambert::math::DVec3::new(1.0, 2.0, 1.0),
            intensity_cd: lambert::math::Rgb::splat(300.0),
        },
        String::new(),
    );
    let mut dimmed = scene.clone();
    dimmed.lights[0].scale_by(0.0);
    let sky = |lux| Some(Sky::new(SkyModel::CieOvercast, lux, 0.2).unwrap());
    assert_relit_equals_dimmed(
        &dir,
        &scene,
        &["light 1", "daylight"],
        &[("daylight", 0.5), ("light 1", 0.0)],
        &dimmed,
        [sky(10_000.0), sky(5_000.0)],
    );
}
