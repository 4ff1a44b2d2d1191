//! The renderer: view independence, the specular pass's physics (mirror with Fresnel, Snell's
//! offset through a glass slab, total internal reflection), an unlit scene, exposure and
//! false-colour mappings, and a golden image of the project's Cornell box.

use lambert::daylight::glazing::fresnel_dielectric;
use lambert::io::image::{self, Scale};
use lambert::math::{DVec3, Rgb};
use lambert::render::specular::refract;
use lambert::render::{render, RenderScene, RenderSettings, Surface, View};
use lambert::scene::{Camera, Projection};
use std::path::Path;

fn surface(name: &str) -> Surface {
    Surface::diffuse(name)
}

/// Quad a b c d (counter-clockwise from the front) with one luminance.
fn quad(out: &mut Vec<([DVec3; 3], Rgb, u32)>, q: [DVec3; 4], l: Rgb, s: u32) {
    out.push(([q[0], q[1], q[2]], l, s));
    out.push(([q[0], q[2], q[3]], l, s));
}

fn scene(tris: Vec<([DVec3; 3], Rgb, u32)>, surfaces: Vec<Surface>) -> RenderScene {
    let triangles = tris.iter().map(|t| t.0).collect();
    let luminance = tris.iter().map(|t| [t.1; 3]).collect();
    let illuminance = tris.iter().map(|_| [0.0; 3]).collect();
    let surface_of = tris.iter().map(|t| t.2).collect();
    RenderScene::new(
        triangles,
        (luminance, illuminance),
        surface_of,
        surfaces,
        Vec::new(),
        Vec::new(),
    )
}

fn shoot(
    scene: &RenderScene,
    camera: Camera,
    width: u32,
    height: u32,
    specular: bool,
) -> lambert::render::Rendered {
    let vis = scene.visibility(1).unwrap();
    let view = View::new(&camera).unwrap();
    let settings = RenderSettings {
        width,
        height,
        samples: 1,
        specular,
        ..Default::default()
    };
    render(scene, &vis, &view, &settings, &|_| {})
}

fn ortho(position: DVec3, forward: DVec3, up: DVec3, half_height: f64) -> Camera {
    Camera {
        name: "test".into(),
        position,
        forward,
        up,
        projection: Projection::Orthographic { ymag: half_height },
    }
}

#[test]
fn unlit_scene_renders_black_and_primary_rays_only() {
    let mut tris = Vec::new();
    quad(
        &mut tris,
        [
            DVec3::new(-1.0, 0.0, -1.0),
            DVec3::new(-1.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, -1.0),
        ],
        Rgb::ZERO,
        0,
    );
    let s = scene(tris, vec![surface("floor")]);
    let img = shoot(
        &s,
        ortho(DVec3::new(0.0, 1.0, 0.0), -DVec3::Y, DVec3::Z, 1.0),
        16,
        16,
        true,
    );
    assert!(img.luminance.iter().all(|c| *c == [0.0; 3]));
    // A diffuse-only scene casts no secondary rays even with --specular, and says why.
    assert_eq!(img.stats.secondary_rays, 0);
    assert!(img.stats.specular_skipped.is_some());
}

#[test]
fn gouraud_interpolates_the_baked_vertices() {
    // One triangle with corner luminances 0, 2, 4: its centroid reads their mean, 2.
    let t = [
        DVec3::new(-1.0, 0.0, -1.0),
        DVec3::new(-1.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 0.0),
    ];
    let s = RenderScene::new(
        vec![t],
        (
            vec![[Rgb::ZERO, Rgb::splat(2.0), Rgb::splat(4.0)]],
            vec![[0.0, 10.0, 20.0]],
        ),
        vec![0],
        vec![surface("s")],
        Vec::new(),
        Vec::new(),
    );
    let centroid = (t[0] + t[1] + t[2]) / 3.0;
    let img = shoot(
        &s,
        ortho(centroid + DVec3::Y, -DVec3::Y, DVec3::Z, 1e-3),
        1,
        1,
        false,
    );
    assert!(
        (img.luminance[0][0] - 2.0).abs() < 1e-3,
        "{:?}",
        img.luminance[0]
    );
    assert!((img.illuminance[0] - 10.0).abs() < 1e-2);
    assert!((img.depth[0] - 1.0).abs() < 1e-4);
}

#[test]
fn mirror_shows_the_patch_it_faces_times_fresnel() {
    // A metallic mirror (base colour 0.9) on the floor; an emissive patch of 100 cd/m2 above
    // it, facing down; an orthographic camera looks down at 45 degrees onto the mirror, so the
    // mirror reflects the camera rays straight... toward the patch along the other 45 degrees.
    // Seen in the mirror, the patch reads 100 * F, Schlick F = F0 + (1 - F0)(1 - cos)^5.
    let mut tris = Vec::new();
    quad(
        &mut tris,
        [
            DVec3::new(-5.0, 0.0, -5.0),
            DVec3::new(-5.0, 0.0, 5.0),
            DVec3::new(5.0, 0.0, 5.0),
            DVec3::new(5.0, 0.0, -5.0),
        ],
        Rgb::ZERO,
        0,
    );
    // Patch in the plane x = 3 facing -x (toward the mirror), spanning y in [1, 5].
    quad(
        &mut tris,
        [
            DVec3::new(3.0, 1.0, -5.0),
            DVec3::new(3.0, 1.0, 5.0),
            DVec3::new(3.0, 5.0, 5.0),
            DVec3::new(3.0, 5.0, -5.0),
        ],
        Rgb::splat(100.0),
        1,
    );
    let mut mirror = surface("mirror");
    mirror.metallic = 1.0;
    mirror.roughness = 0.0;
    mirror.base_color = Rgb::splat(0.9);
    let s = scene(tris, vec![mirror, surface("patch")]);
    let forward = DVec3::new(1.0, -1.0, 0.0).normalize();
    let cam = ortho(
        DVec3::new(-2.0, 2.0, 0.0),
        forward,
        DVec3::new(1.0, 1.0, 0.0).normalize(),
        0.05,
    );
    let img = shoot(&s, cam, 3, 3, true);
    let cos: f64 = std::f64::consts::FRAC_1_SQRT_2;
    let expected = 100.0 * (0.9 + 0.1 * (1.0 - cos).powi(5));
    let got = img.luminance[4][1] as f64;
    assert!(
        (got - expected).abs() < 1e-3 * expected,
        "{got} vs {expected}"
    );
    assert!(img.stats.secondary_rays > 0);
}

#[test]
fn glass_slab_shifts_an_edge_by_snells_offset() {
    // Orthographic rays at 40 degrees from the normal cross a closed glass slab of thickness
    // t = 0.5 (ior 1.5) lying on a floor whose half x > 0 is bright. Refraction displaces each
    // ray sideways by t sin(th - th_t) / cos(th_t) (perpendicular to the ray), so the edge
    // seen through the slab moves by that much in the image plane.
    let build = |with_slab: bool| {
        let mut tris = Vec::new();
        quad(
            &mut tris,
            [
                DVec3::new(-6.0, 0.0, -6.0),
                DVec3::new(-6.0, 0.0, 6.0),
                DVec3::new(0.0, 0.0, 6.0),
                DVec3::new(0.0, 0.0, -6.0),
            ],
            Rgb::ZERO,
            0,
        );
        quad(
            &mut tris,
            [
                DVec3::new(0.0, 0.0, -6.0),
                DVec3::new(0.0, 0.0, 6.0),
                DVec3::new(6.0, 0.0, 6.0),
                DVec3::new(6.0, 0.0, -6.0),
            ],
            Rgb::ONE,
            0,
        );
        if with_slab {
            // A closed box of glass from y = 0.1 to 0.6, wound outward.
            let (y0, y1, e) = (0.1, 0.6, 5.0);
            let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
            quad(
                &mut tris,
                [p(-e, y1, -e), p(-e, y1, e), p(e, y1, e), p(e, y1, -e)],
                Rgb::ZERO,
                1,
            ); // top, +y
            quad(
                &mut tris,
                [p(-e, y0, -e), p(e, y0, -e), p(e, y0, e), p(-e, y0, e)],
                Rgb::ZERO,
                1,
            ); // bottom, -y
            quad(
                &mut tris,
                [p(-e, y0, -e), p(-e, y0, e), p(-e, y1, e), p(-e, y1, -e)],
                Rgb::ZERO,
                1,
            ); // x-
            quad(
                &mut tris,
                [p(e, y0, -e), p(e, y1, -e), p(e, y1, e), p(e, y0, e)],
                Rgb::ZERO,
                1,
            ); // x+
            quad(
                &mut tris,
                [p(-e, y0, -e), p(-e, y1, -e), p(e, y1, -e), p(e, y0, -e)],
                Rgb::ZERO,
                1,
            ); // z-
            quad(
                &mut tris,
                [p(-e, y0, e), p(e, y0, e), p(e, y1, e), p(-e, y1, e)],
                Rgb::ZERO,
                1,
            ); // z+
        }
        let mut glass = surface("glass");
        glass.transmission = 1.0;
        glass.roughness = 0.0;
        scene(tris, vec![surface("floor"), glass])
    };
    let th = 40f64.to_radians();
    let forward = DVec3::new(th.sin(), -th.cos(), 0.0);
    let up = DVec3::new(th.cos(), th.sin(), 0.0);
    let width = 400u32;
    let half = 1.0;
    let cam = Camera {
        name: "slab".into(),
        position: DVec3::new(0.0, 0.0, 0.0) - forward * 5.0,
        forward,
        up,
        projection: Projection::Orthographic { ymag: half },
    };
    // The edge's position along the image's vertical axis (up): first row (top to bottom) that
    // turns dark, interpolated by the fraction of light transmitted.
    let edge = |img: &lambert::render::Rendered| {
        let column: Vec<f64> = (0..width)
            .map(|y| img.luminance[(y * 3 + 1) as usize][0] as f64)
            .collect();
        let bright = column.iter().cloned().fold(0.0, f64::max);
        let k = column.iter().position(|&v| v < 0.5 * bright).unwrap();
        // Pixel k's centre in image-plane units (top = +half).
        half - 2.0 * half * (k as f64 + 0.5) / width as f64
    };
    let render_it = |with_slab: bool| {
        let s = build(with_slab);
        let vis = s.visibility(1).unwrap();
        let view = View::new(&cam).unwrap();
        let settings = RenderSettings {
            width: 3,
            height: width,
            samples: 1,
            specular: true,
            ..Default::default()
        };
        // Aspect 3 / 400: the orthographic width is tiny, the height is 2 * half.
        render(&s, &vis, &view, &settings, &|_| {})
    };
    let (plain, through) = (render_it(false), render_it(true));
    let th_t = (th.sin() / 1.5).asin();
    let shift = 0.5 * (th - th_t).sin() / th_t.cos();
    let measured = edge(&through) - edge(&plain);
    let pixel = 2.0 * half / width as f64;
    assert!(
        (measured.abs() - shift).abs() < 1.5 * pixel,
        "measured {measured}, Snell {shift}, pixel {pixel}"
    );
}

#[test]
fn total_internal_reflection_past_the_critical_angle() {
    // Inside glass of ior 1.5 the critical angle is asin(1/1.5) = 41.81 degrees.
    let critical = (1.0f64 / 1.5).asin();
    for (deg, tir) in [(41.0, false), (42.5, true), (60.0, true)] {
        let th = f64::to_radians(deg);
        let v_e = DVec3::new(-th.sin(), th.cos(), 0.0);
        assert_eq!(
            refract(v_e, DVec3::Y, 1.5).is_none(),
            tir,
            "{deg} degrees (critical {:.2})",
            critical.to_degrees()
        );
        assert_eq!(fresnel_dielectric(th.cos(), 1.5) == 1.0, tir);
    }
}

#[test]
fn exposure_and_false_colour_map_known_values() {
    // PNG: value x 2^EV, c / (1 + c), sRGB. 1 cd/m2 at EV 0 -> 0.5 -> sRGB 0.7354 -> 188.
    let px = image::tone_map(1, 1, &[[1.0, 1.0, 1.0]], 0.0);
    assert_eq!(px.rgb[0], [188, 188, 188]);
    // EV +1 doubles: 2 -> 2/3 -> 213.
    assert_eq!(
        image::tone_map(1, 1, &[[1.0, 1.0, 1.0]], 1.0).rgb[0][0],
        213
    );
    // Auto exposure maps the log-average luminance to 0.18.
    let ev = image::auto_exposure(&[[50.0, 50.0, 50.0]; 4]);
    assert!((50.0 * ev.exp2() - 0.18).abs() < 1e-9);
    // False colour: the ends of the scale are the palette's ends, and a log scale puts the
    // geometric mean in the middle.
    let lin = Scale::parse("0:500").unwrap();
    assert_eq!(lin.position(0.0), 0.0);
    assert_eq!(lin.position(500.0), 1.0);
    assert_eq!(lin.position(250.0), 0.5);
    let log = Scale::parse("10:1000:log").unwrap();
    assert!((log.position(100.0) - 0.5).abs() < 1e-12);
    assert!(Scale::parse("5:1").is_err() && Scale::parse("0:10:log").is_err());
    let img = image::false_color(20, 10, &[250.0; 200], &lin, "lux");
    assert_eq!(img.rgb[0], image::palette(0.5));
    assert!(img.width > 20, "legend bar added");
}

#[test]
fn golden_image_of_the_cornell_box() {
    // The Cornell box (models/make_models.py, from the published measurements), baked at
    // draft quality and rendered 128 x 128 from its own camera (the data page's: eye (0.278,
    // 0.273, -0.8) m looking along +Z, 39.3 degree field of view), automatic exposure.
    // Compared with tests/golden/cornell_box.png within a tolerance; UPDATE_GOLDEN=1 rewrites it
    // and a failure writes target/cornell_box_diff.png.
    let imported =
        lambert::import(Path::new("models/cornell_box.gltf"), &Default::default()).unwrap();
    let bake = lambert::run(
        &imported.scene,
        &lambert::BakeSettings::preset(lambert::Quality::Draft),
        &[],
        0,
        &lambert::Silent,
    )
    .unwrap();
    let s = RenderScene::from_bake(&imported.scene, &bake);
    let cam = imported.scene.cameras[0].clone();
    let vis = s.visibility(0).unwrap();
    let settings = RenderSettings {
        width: 128,
        height: 128,
        samples: 4,
        ..Default::default()
    };
    let img = render(&s, &vis, &View::new(&cam).unwrap(), &settings, &|_| {});
    let px = image::tone_map(
        128,
        128,
        &img.luminance,
        image::auto_exposure(&img.luminance),
    );
    let golden = Path::new("tests/golden/cornell_box.png");
    if std::env::var_os("UPDATE_GOLDEN").is_some() || !golden.exists() {
        px.write_png(golden).unwrap();
        if std::env::var_os("UPDATE_GOLDEN").is_none() {
            panic!("golden image was missing and has been written; run again");
        }
        return;
    }
    let reference = ::image::open(golden).unwrap().to_rgb8();
    assert_eq!((reference.width(), reference.height()), (128, 128));
    let mut diff = Vec::with_capacity(px.rgb.len());
    let (mut sum, mut big) = (0u64, 0usize);
    for (i, p) in reference.pixels().enumerate() {
        let d = (0..3)
            .map(|c| (p.0[c] as i32 - px.rgb[i][c] as i32).unsigned_abs())
            .max()
            .unwrap();
        sum += d as u64;
        if d > 12 {
            big += 1;
        }
        diff.push([(d * 8).min(255) as u8; 3]);
    }
    let mean = sum as f64 / px.rgb.len() as f64;
    if mean > 2.0 || big > px.rgb.len() / 100 {
        let out = image::Pixels {
            width: 128,
            height: 128,
            rgb: diff,
        };
        let _ = out.write_png(Path::new("target/cornell_box_diff.png"));
        panic!("image differs from the golden one: mean {mean:.2}/255, {big} pixels over 12/255 (diff in target/cornell_box_diff.png)");
    }
}

mod common;

#[test]
fn a_fisheye_of_the_uniform_sky_gives_pi_l_and_hdr_matches_exr() {
    // A 4 x 4 m floor under the uniform sky of 10,000 lux, looked at from 1 m above it
    // straight up through Radiance's angular fisheye (-vta, 180 degrees). The picture's
    // illuminance on a plane facing up, sum of L cos(theta) d(omega) over its pixels, must be
    // the sky's horizontal illuminance, pi L, within 1%. Pixel solid angle of the equidistant
    // projection: d(omega) = sin(theta) (pi/2) / r dA for image radius r (theta = r pi/2) and
    // pixel area dA = (2/W)(2/H). The Radiance picture reads back (`read_hdr`) as the EXR does
    // within RGBE's 8-bit mantissa; `benches` check it with Radiance's own `pvalue`.
    let dir = common::temp_dir("fisheye");
    let q = [
        -2.0f32, 0.0, -2.0, -2.0, 0.0, 2.0, 2.0, 0.0, 2.0, 2.0, 0.0, -2.0,
    ];
    let floor = common::minimal(&q, Some(&[0, 1, 2, 0, 2, 3]));
    let gltf = dir.join("floor.gltf");
    std::fs::write(&gltf, floor.to_string()).unwrap();
    let baked = dir.join("floor.glb");
    let run = |args: &[&str]| {
        let o = common::lambert(args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[
        "bake",
        gltf.to_str().unwrap(),
        "-o",
        baked.to_str().unwrap(),
        "--sky",
        "uniform",
        "--sky-illuminance",
        "10000",
        "--quality",
        "draft",
        "-q",
    ]);
    let view = "-vta -vp 0 1 0 -vd 0 1 0 -vu 0 0 -1 -vh 180 -vv 180";
    let (hdr, exr) = (dir.join("up.hdr"), dir.join("up.exr"));
    for out in [&hdr, &exr] {
        run(&[
            "render",
            baked.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--view",
            view,
            "--width",
            "400",
            "--height",
            "400",
            "-q",
        ]);
    }
    let bytes = std::fs::read(&hdr).unwrap();
    let (w, h, header, pixels) = image::read_hdr(&hdr, &bytes).unwrap();
    assert_eq!((w, h), (400, 400));
    assert!(
        header.iter().any(|l| l.starts_with("VIEW= -vta")),
        "{header:?}"
    );
    assert!(
        header.iter().any(|l| l == "EXPOSURE=1.000000e+00"),
        "{header:?}"
    );
    let lum =
        |c: &[f32; 3]| lambert::math::luminance(DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64));
    let mut e = 0.0;
    for y in 0..h {
        for x in 0..w {
            let sx = 2.0 * (x as f64 + 0.5) / w as f64 - 1.0;
            let sy = 1.0 - 2.0 * (y as f64 + 0.5) / h as f64;
            let r = sx.hypot(sy);
            if r > 1.0 {
                continue;
            }
            let theta = r * std::f64::consts::FRAC_PI_2;
            let omega = theta.sin() * std::f64::consts::FRAC_PI_2 / r * 4.0 / (w * h) as f64;
            e += lum(&pixels[(y * w + x) as usize]) * theta.cos() * omega;
        }
    }
    assert!(
        (e / 10_000.0 - 1.0).abs() < 0.01,
        "E = {e} lux from the fisheye, pi L = 10000"
    );
    let layer = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |size, _| vec![[0f32; 3]; size.width() * size.height()],
        |px: &mut Vec<[f32; 3]>, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * 400 + pos.x()] = [r, g, b]
        },
    )
    .unwrap();
    let from_exr = &layer.layer_data.channel_data.pixels;
    let mean = |p: &[[f32; 3]]| p.iter().map(lum).sum::<f64>() / p.len() as f64;
    let (a, b) = (mean(&pixels), mean(from_exr));
    assert!((a / b - 1.0).abs() < 5e-3, "HDR {a} cd/m2, EXR {b} cd/m2");
}
