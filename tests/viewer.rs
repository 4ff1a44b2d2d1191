//! `lambert view` in a real browser: Debian's headless Chromium (`chromium-headless-shell`,
//! which .ci/run installs; SwiftShader gives WebGL2 without a GPU) opens the page from the
//! disk, with no network. The screenshot is not blank and shows the false-colour legend; the
//! page's own reading at a pixel (its click handler's code, run by the `#probe=` hook) equals
//! the baked file's value interpolated at the point it reports; the network log holds no
//! request.

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn browser() -> PathBuf {
    for name in ["chromium-headless-shell", "chromium", "chromium-browser"] {
        if let Ok(out) = Command::new("which").arg(name).output() {
            if out.status.success() {
                return PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
            }
        }
    }
    panic!("no headless Chromium: apt-get install chromium-headless-shell (as .ci/run does)");
}

/// Run the browser on `url` with `extra` (a screenshot, or the DOM dumped), no network.
fn chromium(dir: &Path, url: &str, extra: &[&str]) -> std::process::Output {
    let profile = dir.join(format!("profile-{}", extra.len()));
    let mut args = vec![
        "--headless".to_string(),
        "--no-sandbox".into(),
        "--disable-background-networking".into(),
        "--disable-component-update".into(),
        "--disable-sync".into(),
        "--enable-unsafe-swiftshader".into(),
        "--use-angle=swiftshader".into(),
        "--window-size=800,600".into(),
        format!("--user-data-dir={}", profile.display()),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    args.push(url.into());
    let out = Command::new(browser())
        .args(&args)
        .output()
        .expect("run chromium");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `lambert view BAKED -o PAGE`, expected to succeed.
fn view(baked: &Path, page: &Path) {
    let o = lambert(&[
        "view",
        baked.to_str().unwrap(),
        "-o",
        page.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Run the study `file` at draft quality into `out`.
fn draft_study(file: &str, out: &Path) {
    let o = lambert(&[
        "study",
        file,
        "--quality",
        "draft",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The page's `#probe` element after it ran the hook in `url`'s hash, as JSON.
fn probe(dir: &Path, url: &str) -> serde_json::Value {
    probe_in(&dom(dir, url))
}

/// The page's DOM once its script ran.
fn dom(dir: &Path, url: &str) -> String {
    String::from_utf8_lossy(&chromium(dir, url, &["--dump-dom"]).stdout).into_owned()
}

/// The `#probe` element of a dumped DOM, as JSON.
fn probe_in(dom: &str) -> serde_json::Value {
    let start = dom.find("<pre id=\"probe\">").expect("the probe") + "<pre id=\"probe\">".len();
    let text = &dom[start..start + dom[start..].find("</pre>").unwrap()];
    serde_json::from_str(&text.replace("&quot;", "\"")).unwrap()
}

/// The corner values `v` of the baked triangle `t` of `scene`, interpolated at the point a
/// probe's `reading` reports (by its barycentric coordinates there).
fn interpolated(
    scene: &lambert::render::RenderScene,
    reading: &serde_json::Value,
    v: impl Fn(usize) -> [f64; 3],
) -> f64 {
    let t = reading["triangle"].as_u64().unwrap() as usize;
    let at: Vec<f64> = reading["at"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let [a, b, c] = scene.triangles[t];
    let p = lambert::math::DVec3::new(at[0], at[1], at[2]);
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let (d00, d01, d11, d20, d21) = (v0.dot(v0), v0.dot(v1), v1.dot(v1), v2.dot(v0), v2.dot(v1));
    let den = d00 * d11 - d01 * d01;
    let (y, z) = ((d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den);
    let e = v(t);
    (1.0 - y - z) * e[0] + y * e[1] + z * e[2]
}

#[test]
fn the_viewer_opens_offline_shows_the_bake_and_reads_what_it_stores() {
    let dir = temp_dir("viewer");
    let baked = dir.join("cornell.glb");
    let o = lambert(&[
        "bake",
        "models/cornell_box.gltf",
        "-o",
        baked.to_str().unwrap(),
        "--quality",
        "draft",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = dir.join("cornell.html");
    view(&baked, &page);
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page names no address"
    );
    assert!(!html.contains(" src="), "the page loads nothing");
    let url = format!("file://{}#cam=0&mode=1&probe=400,300", page.display());

    // The screenshot: the box in false colour, and the legend's palette at the right.
    let shot = dir.join("shot.png");
    let netlog = dir.join("net.json");
    chromium(
        &dir,
        &url,
        &[
            &format!("--screenshot={}", shot.display()),
            &format!("--log-net-log={}", netlog.display()),
        ],
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (800, 600));
    let mut colours = std::collections::HashSet::new();
    for (_, _, p) in img.enumerate_pixels() {
        colours.insert(p.0);
    }
    assert!(
        colours.len() > 200,
        "a blank page: {} colours",
        colours.len()
    );
    let background = [34u8, 34, 34];
    assert_ne!(
        img.get_pixel(400, 300).0,
        background,
        "nothing drawn at the centre"
    );
    // The legend's bar (8 px in from its box at the right, 20 px down): magenta at its top, dark
    // blue at its foot, as the palette runs.
    let (top, foot) = (
        img.get_pixel(800 - 110 + 16, 32).0,
        img.get_pixel(800 - 110 + 16, 294).0,
    );
    assert!(
        top[0] > 150 && top[1] < 80 && top[2] > 150,
        "legend top {top:?}"
    );
    assert!(
        foot[2] > 60 && foot[0] < 40 && foot[1] < 60,
        "legend foot {foot:?}"
    );
    // No request left the page: the network log names no http(s) address.
    let log = std::fs::read_to_string(&netlog).unwrap_or_default();
    assert!(
        !log.contains("\"http://") && !log.contains("\"https://"),
        "a request in the net log"
    );

    // The page's reading at the centre pixel against the baked file at the point it hit.
    let probe = probe(&dir, &url);
    assert_eq!(probe["webgl"], true, "WebGL2 in the headless browser");
    let reading = &probe["reading"];
    let scene = lambert::io::baked::read(&baked).unwrap().unwrap();
    let want = interpolated(&scene, reading, |t| scene.illuminance[t]);
    let got = reading["lux"].as_f64().unwrap();
    assert!(
        want > 0.0 && rel(got, want) < 1e-4,
        "the page reads {got} lx, the bake stores {want} lx"
    );
}

#[test]
fn the_study_report_opens_offline_with_its_plans_and_viewers() {
    // docs/study_example.json's report.html in the browser: each case's bake in an embedded
    // viewer (an iframe from srcdoc), the plans as data URIs; the page draws and fetches nothing.
    let dir = temp_dir("report-browser");
    let out = dir.join("out");
    draft_study("docs/study_example.json", &out);
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert_eq!(html.matches("<iframe").count(), 4, "a viewer per case");
    let shot = dir.join("report.png");
    let netlog = dir.join("net.json");
    chromium(
        &dir,
        &format!("file://{}", page.display()),
        &[
            &format!("--screenshot={}", shot.display()),
            &format!("--log-net-log={}", netlog.display()),
        ],
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    let colours: std::collections::HashSet<_> = img.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 50,
        "a blank report: {} colours",
        colours.len()
    );
    let log = std::fs::read_to_string(&netlog).unwrap_or_default();
    assert!(
        !log.contains("\"http://") && !log.contains("\"https://"),
        "a request in the net log"
    );

    // The first case's viewer carries the work plane's sensors as an overlay: opened on its own
    // from inside the room, the point drawn for sensor K reads the illuminance its CSV has.
    let start = html.find("srcdoc=\"").unwrap() + "srcdoc=\"".len();
    let srcdoc = &html[start..start + html[start..].find('"').unwrap()];
    let viewer = srcdoc
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let case_page = dir.join("case0.html");
    std::fs::write(&case_page, viewer).unwrap();
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let plane = &report["cases"][0]["grids"][0];
    assert_eq!(plane["name"], "work plane");
    let csv = std::path::PathBuf::from(plane["picture"].as_str().unwrap()).with_extension("csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "illuminance_lux").unwrap();
    let lux: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(column).unwrap().parse().unwrap())
        .collect();
    let k = lux.len() / 2;
    let url = format!(
        "file://{}#eye=2,2.6,0.5&target=2,0.8,3.5&mode=1&point=0,{k}",
        case_page.display()
    );
    let probe = probe(&dir, &url);
    let point = &probe["point"];
    assert_eq!(point["grid"], "work plane", "{probe}");
    assert_eq!(point["point"].as_u64(), Some(k as u64), "{probe}");
    let got = point["value"].as_f64().unwrap();
    assert!(
        rel(got, lux[k]) < 1e-3,
        "the overlay reads {got} lx at sensor {k}, its CSV {} lx",
        lux[k]
    );
}

#[test]
fn the_viewer_shows_the_year_on_every_surface() {
    // The annual study's per-vertex metrics (annual.glb) in the viewer: daylight autonomy is
    // a false-colour mode over 0-100 %, and the page's reading of it at a pixel equals the
    // baked value interpolated at the point it hit; the HTML report embeds this viewer.
    let dir = temp_dir("viewer-annual");
    let out = dir.join("out");
    draft_study("docs/study_annual_example.json", &out);
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("<iframe title=\"the year on every surface\""));
    let baked = out.join("annual.glb");
    let page = dir.join("annual.html");
    view(&baked, &page);
    // Modes: 1 illuminance, 2 luminance, then the channels: 3 daylight autonomy.
    let url = format!("file://{}#mode=3&probe=400,300", page.display());
    let dom = dom(&dir, &url);
    assert!(dom.contains("daylight autonomy (300 lx), % of occupied hours"));
    let probe = probe_in(&dom);
    assert_eq!(probe["webgl"], true, "WebGL2 in the headless browser");
    let reading = &probe["reading"];
    let field = &reading["fields"][0];
    assert_eq!(field["name"], "daylight autonomy (300 lx)");
    let scene = lambert::io::baked::read(&baked).unwrap().unwrap();
    let want = interpolated(&scene, reading, |t| {
        scene.channels[0].values[t].map(f64::from)
    });
    let got = field["value"].as_f64().unwrap();
    assert!(
        (got - want).abs() < 1e-3 && want > 0.0 && want <= 100.0,
        "the page reads DA {got} %, the bake stores {want} %"
    );
}
