//! Cases of CIE 171:2006 ("Test cases to assess the accuracy of lighting computer programs")
//! and the integrating sphere, each against a reference computed here independently of
//! Lambert's own kernels.

mod common;
use common::one_reflection::{
    one_reflection_points, one_reflection_reference, one_reflection_room, screen,
};
use common::*;
use lambert::math::{luminance, DVec3, Rgb};
use lambert::pipeline::{run, BakeSettings, Quality, Silent};
use lambert::radiosity::sensors::Sensor;
use std::f64::consts::PI;

/// Reference: the defining integral E = int L(d) cos(th_x) cos(th_s) / r^2 dA over a
/// rectangle, L seen along unit d from the receiver, by the midpoint rule on an n x n grid
/// (n = 600: converged to 1e-5 here).
fn brute_force_illuminance(
    x: DVec3,
    n: DVec3,
    corner: DVec3,
    u: DVec3,
    v: DVec3,
    source_normal: DVec3,
    luminance: impl Fn(DVec3) -> f64,
) -> f64 {
    let steps = 600;
    let da = u.length() * v.length() / (steps * steps) as f64;
    let mut sum = 0.0;
    for i in 0..steps {
        for j in 0..steps {
            let y = corner
                + u * ((i as f64 + 0.5) / steps as f64)
                + v * ((j as f64 + 0.5) / steps as f64);
            let d = y - x;
            let r2 = d.length_squared();
            let cx = n.dot(d).max(0.0);
            let cs = (-source_normal.dot(d)).max(0.0);
            sum += luminance(d / r2.sqrt()) * cx * cs / (r2 * r2) * da;
        }
    }
    sum
}

#[test]
fn cie_171_5_3_direct_light_from_an_area_source() {
    // 5.3: a 1 x 1 m source of 1000 cd/m2 at the centre of the ceiling of a black 4 x 4 x 3 m
    // room. Illuminance at floor and wall points is E = pi L F; pointwise within 1%.
    let scene = cie_5_3_room();
    let mut v = Validation::new(
        "CIE 171 5.3, area source, black room (draft)",
        "E = pi L F, defining integral by 600 x 600 quadrature",
        "lux",
        0.01,
    );
    let bake = v.time(|| {
        run(
            &scene,
            &BakeSettings::preset(Quality::Draft),
            &[],
            0,
            &Silent,
        )
        .unwrap()
    });
    let mut sensors = Vec::new();
    for &(xx, zz) in &[(0.5, 0.5), (1.0, 2.0), (2.0, 2.0), (3.5, 1.0), (2.0, 3.9)] {
        sensors.push(Sensor {
            position: DVec3::new(xx, 0.0, zz),
            direction: DVec3::Y,
        });
    }
    for &(yy, zz) in &[(0.5, 2.0), (1.5, 2.0), (2.5, 1.0), (2.9, 3.5)] {
        sensors.push(Sensor {
            position: DVec3::new(0.0, yy, zz),
            direction: DVec3::X,
        });
    }
    let readings = v.time(|| readings(&bake, &bake.direct, &sensors, 256, 3));
    for (s, r) in sensors.iter().zip(&readings) {
        let expected = brute_force_illuminance(
            s.position,
            s.direction,
            DVec3::new(1.5, 3.0, 1.5),
            DVec3::X,
            DVec3::Z,
            -DVec3::Y,
            |_| 1000.0,
        );
        v.check(s.position, r.illuminance_lux, expected);
    }
    v.finish();
}

#[test]
fn integrating_sphere_has_uniform_inter_reflected_illuminance() {
    // Inside a sphere every element sees every other with F_ij = A_j / A (Howell), so the
    // inter-reflected illuminance is the same everywhere: E_ind = rho Phi / (A (1 - rho)),
    // whatever the direct light's pattern. Here a point source off centre.
    let rho = 0.8;
    let mut b = Builder::default();
    let wall = b.material(material("sphere", rho, 0.0, false));
    b.sphere(DVec3::ZERO, 1.0, 3, wall, true);
    let flux = 1000.0;
    b.light(lambert::scene::light::Light::Point {
        position: DVec3::new(0.3, -0.2, 0.1),
        intensity_cd: Rgb::splat(flux / (4.0 * PI)),
    });
    let scene = b.build();
    let mut settings = BakeSettings::preset(Quality::Medium);
    settings.solve.tolerance = 1e-7;
    let start = std::time::Instant::now();
    let bake = run(&scene, &settings, &[], 0, &Silent).unwrap();
    let seconds = start.elapsed().as_secs_f64();
    let area: f64 = bake.mesh.elements.iter().map(|e| e.area_m2).sum();
    let expected = rho * flux / (area * (1.0 - rho));
    // Area-weighted RMS deviation over elements, and the worst element.
    let (mut sq, mut worst) = (0.0, 0.0f64);
    for (i, e) in bake.mesh.elements.iter().enumerate() {
        let d = rel(luminance(bake.indirect_illuminance[i]), expected);
        sq += e.area_m2 * d * d;
        worst = worst.max(d);
    }
    let rms = (sq / area).sqrt();
    assert!(rms < 0.02, "RMS deviation {rms}");
    assert!(worst < 0.1, "worst element {worst}");
    validation_row(
        "Integrating sphere, rho 0.8, point source off centre (medium)",
        "E_ind = rho Phi / (A (1 - rho)) everywhere (F_ij = A_j / A)",
        &format!(
            "{} elements; {expected:.3} lux expected",
            bake.mesh.elements.len()
        ),
        &format!(
            "RMS {:.3}%, worst element {:.2}% (tolerance 2%, 10%)",
            100.0 * rms,
            100.0 * worst
        ),
        seconds,
    );
}

/// Daylight factors at floor points of the roof-opening room under a uniform sky.
fn roof_opening_daylight_factors(
    scene: &lambert::scene::Scene,
    points: &[(f64, f64)],
) -> (Vec<f64>, lambert::pipeline::report::Report) {
    roof_opening_daylight_factors_under(scene, points, lambert::daylight::sky::SkyModel::Uniform)
}

fn roof_opening_daylight_factors_under(
    scene: &lambert::scene::Scene,
    points: &[(f64, f64)],
    model: lambert::daylight::sky::SkyModel,
) -> (Vec<f64>, lambert::pipeline::report::Report) {
    let settings = BakeSettings::preset(Quality::Draft);
    let mut scene = scene.clone();
    scene.sky = Some(lambert::daylight::sky::Sky::new(model, 10_000.0, 0.0).unwrap());
    let bake = run(&scene, &settings, &[], 0, &Silent).unwrap();
    let sensors = floor_sensors(points);
    let direct = bake.direct.with_emitter_rays(4096);
    let readings = readings(&bake, &direct, &sensors, 256, 5);
    (
        readings
            .iter()
            .map(|r| 100.0 * r.illuminance_lux / 10_000.0)
            .collect(),
        bake.report,
    )
}

const ROOF_POINTS: [(f64, f64); 4] = [(2.0, 2.0), (1.0, 1.0), (3.5, 2.0), (0.5, 3.5)];

/// Illuminance at floor point `(x, z)` through the 1 x 1 m roof opening from a sky of
/// luminance `luminance(cos Z)` seen through it (times the opening's transmittance).
fn roof_illuminance(x: f64, z: f64, luminance: impl Fn(f64) -> f64) -> f64 {
    brute_force_illuminance(
        DVec3::new(x, 0.0, z),
        DVec3::Y,
        DVec3::new(1.5, 3.0, 1.5),
        DVec3::X,
        DVec3::Z,
        -DVec3::Y,
        |d| luminance(d.y),
    )
}

/// Sky component through the roof opening under a uniform sky of unit horizontal
/// illuminance (L = 1 / pi), with the opening's transmittance `tau(cos incidence)`: 100 x this
/// is the daylight factor.
fn roof_sky_component(x: f64, z: f64, tau: impl Fn(f64) -> f64) -> f64 {
    roof_illuminance(x, z, |c| tau(c) / PI)
}

#[test]
fn cie_171_5_9_sky_component_through_a_roof_opening() {
    // 5.9: under a uniform sky of horizontal illuminance E_h, a point inside receives E_h F,
    // F the form factor from the point to the opening: the daylight factor is 100 F exactly.
    // Reference: F by brute-force quadrature of the defining integral.
    let mut v = Validation::new(
        "CIE 171 5.9, roof opening, uniform sky (draft)",
        "DF = 100 F, F by 600 x 600 quadrature",
        "% DF",
        0.02,
    );
    let (dfs, report) =
        v.time(|| roof_opening_daylight_factors(&roof_opening_room(None), &ROOF_POINTS));
    for (&(x, z), df) in ROOF_POINTS.iter().zip(dfs) {
        v.check(
            format!("({x}, {z})"),
            df,
            100.0 * roof_sky_component(x, z, |_| 1.0),
        );
    }
    assert!(report.energy.relative_error < 0.005, "{:?}", report.energy);
    v.finish();
}

#[test]
fn cie_171_5_9_sky_component_under_the_overcast_sky_and_cie_sky_1() {
    // 5.9 under skies whose luminance depends on the zenith angle: the traditional CIE
    // overcast sky, L = Lz (1 + 2 cos Z) / 3 with Lz = 9 E_h / (7 pi) (Moon and Spencer), and
    // CIE standard general sky 1, L proportional to 1 + 4 exp(-0.7 / cos Z) (ISO 15469: no
    // indicatrix term, so the sun's place does not matter), normalised here by its own dome
    // quadrature. Reference: the sky component, int L cos / r^2 over the opening, by brute-
    // force quadrature with those formulas, written here, not Lambert's.
    let scene = roof_opening_room(None);
    let e_h = 10_000.0;
    let type1 = |cos_z: f64| 1.0 + 4.0 * (-0.7 / cos_z.max(1e-9)).exp();
    // E_h = Lz int phi(Z)/phi(0) cos Z d omega = 2 pi Lz int_0^1 phi(mu)/phi(1) mu d mu.
    let steps = 200_000;
    let integral: f64 = (0..steps)
        .map(|k| {
            let mu = (k as f64 + 0.5) / steps as f64;
            type1(mu) / type1(1.0) * mu
        })
        .sum::<f64>()
        / steps as f64
        * 2.0
        * PI;
    let lz_type1 = e_h / integral;
    let lz_overcast = 9.0 * e_h / (7.0 * PI);
    // Each sky with its luminance as a function of the zenith angle.
    type SkyCase = (lambert::daylight::sky::SkyModel, Box<dyn Fn(f64) -> f64>);
    let skies: [SkyCase; 2] = [
        (
            lambert::daylight::sky::SkyModel::CieOvercast,
            Box::new(move |cos_z| lz_overcast * (1.0 + 2.0 * cos_z) / 3.0),
        ),
        (
            lambert::daylight::sky::SkyModel::CieGeneral {
                sky_type: 1,
                sun_altitude_deg: 30.0,
                sun_azimuth_deg: 120.0,
            },
            Box::new(move |cos_z| lz_type1 * type1(cos_z) / type1(1.0)),
        ),
    ];
    for ((model, luminance), name) in skies.into_iter().zip(["CIE overcast", "CIE general sky 1"]) {
        let mut v = Validation::new(
            &format!("CIE 171 5.9, roof opening, {name} sky (draft)"),
            "sky component by 600 x 600 quadrature of the sky's formula",
            "% DF",
            0.02,
        );
        let (dfs, _) = v.time(|| roof_opening_daylight_factors_under(&scene, &ROOF_POINTS, model));
        for (&(x, z), df) in ROOF_POINTS.iter().zip(dfs) {
            let expected = 100.0 * roof_illuminance(x, z, &luminance) / e_h;
            v.check(format!("{model:?} ({x}, {z})"), df, expected);
        }
        v.finish();
    }
}

/// Transmittance of a non-absorbing pane from Snell's law and the Fresnel equations in their
/// angle form (Hecht, Optics, eqs. 4.42-4.43), summed over inter-reflections: written
/// independently of `lambert::daylight::glazing`.
fn pane_reference(cos_i: f64, n: f64) -> f64 {
    let ti = cos_i.clamp(0.0, 1.0).acos();
    if ti < 1e-9 {
        let r = ((n - 1.0) / (n + 1.0)).powi(2);
        return (1.0 - r) / (1.0 + r);
    }
    let tt = (ti.sin() / n).asin();
    let rs = ((ti - tt).sin() / (ti + tt).sin()).powi(2);
    let rp = ((ti - tt).tan() / (ti + tt).tan()).powi(2);
    0.5 * ((1.0 - rs) / (1.0 + rs) + (1.0 - rp) / (1.0 + rp))
}

#[test]
fn cie_171_5_10_sky_component_through_a_glazed_roof_opening() {
    // 5.10: the room of 5.9 with clear glass in the opening. The glass's transmittance
    // depends on the angle of incidence, so the sky component is int L tau(theta) cos / r^2,
    // not tau_n times 5.9's. Reference: the same quadrature with the Fresnel pane
    // transmittance of glass of index 1.5 (tau_n = 0.923), and with a stated normal
    // transmittance of 0.8 scaled by the same angular curve.
    let mut glass = material("glass", 0.9, 0.0, true);
    glass.transmission = 1.0;
    glass.ior = 1.5;
    let scene = roof_opening_room(Some(glass));
    let mut fresnel_case = Validation::new(
        "CIE 171 5.10, glazed roof opening, Fresnel pane n 1.5 (draft)",
        "quadrature with an independent Fresnel pane transmittance",
        "% DF",
        0.02,
    );
    let mut stated_case = Validation::new(
        "CIE 171 5.10, glazed roof opening, stated tau_n 0.8 (draft)",
        "the same quadrature, Fresnel curve scaled to 0.8",
        "% DF",
        0.02,
    );
    let (fresnel, _) = fresnel_case.time(|| roof_opening_daylight_factors(&scene, &ROOF_POINTS));
    let mut scene = scene;
    for m in &mut scene.materials {
        if m.transmission > 0.0 {
            m.normal_transmittance = Some(0.8);
        }
    }
    let (stated, _) = stated_case.time(|| roof_opening_daylight_factors(&scene, &ROOF_POINTS[..2]));
    for (k, &(x, z)) in ROOF_POINTS.iter().enumerate() {
        let open = 100.0 * roof_sky_component(x, z, |_| 1.0);
        let expected = 100.0 * roof_sky_component(x, z, |c| pane_reference(c, 1.5));
        let df = fresnel[k];
        fresnel_case.check(format!("({x}, {z})"), df, expected);
        // The glass takes its share: the open opening would give the clearly larger value.
        assert!(
            rel(df, open) > 0.05,
            "({x}, {z}): DF {df:.4}% vs open {open:.4}%"
        );
        if let Some(&df) = stated.get(k) {
            let expected = 100.0
                * roof_sky_component(x, z, |c| {
                    0.8 * pane_reference(c, 1.5) / pane_reference(1.0, 1.5)
                });
            stated_case.check(format!("({x}, {z})"), df, expected);
        }
    }
    fresnel_case.finish();
    stated_case.finish();
}

// 5.6 and 5.7 in form: the scene and reference are in tests/common/one_reflection.rs (the
// accuracy bench uses them too).

fn check_one_reflection(with_screen: bool) {
    let occluders: Vec<[DVec3; 4]> = if with_screen { vec![screen()] } else { vec![] };
    let points = one_reflection_points();
    let coarse = one_reflection_reference(&points, &occluders, 200);
    let fine = one_reflection_reference(&points, &occluders, 400);
    let sensors = sensors_at(&points);
    let name = if with_screen {
        "CIE 171 5.7 in form, one reflection past a screen (medium)"
    } else {
        "CIE 171 5.6 in form, one diffuse reflection (medium)"
    };
    let reference = "exact direct (contour integral, shadow by clipping) + one-bounce quadrature";
    // Issue 3: 1% pointwise on direct light, 2% on inter-reflected light. The reflected part
    // (Lambert's own split: direct from lights and emitters, reflected from elements) is held
    // to 2% by itself where it is more than a tenth of the total.
    let mut total = Validation::new(name, reference, "lux", 0.02);
    let mut reflected = Validation::new(
        &format!("{name}: reflected part"),
        "one-bounce quadrature (400 x 400, within 0.2% of 200 x 200)",
        "lux",
        0.02,
    );
    let mut settings = BakeSettings::preset(Quality::Medium);
    settings.solve.tolerance = 1e-7;
    // The reflected part's row counts no time of its own: the bake is timed in `total`.
    let bake = total.time(|| {
        run(
            &one_reflection_room(with_screen),
            &settings,
            &sensors,
            0,
            &Silent,
        )
        .unwrap()
    });
    for (((x, n), r), (c, f)) in points
        .iter()
        .zip(&bake.readings)
        .zip(coarse.iter().zip(&fine))
    {
        let (total_c, expected) = (c.0 + c.1, f.0 + f.1);
        assert!(
            rel(total_c, expected) < 0.002,
            "reference not converged at {x}: {total_c} vs {expected}"
        );
        println!(
            "{x} n {n}: lambert {:.2} lux (direct {:.2}, reflected {:.2}), \
             reference {expected:.2} lux ({:.2} + {:.2})",
            r.illuminance_lux, r.direct_lux, r.indirect_lux, f.0, f.1,
        );
        total.check(x, r.illuminance_lux, expected);
        assert!(
            (r.direct_lux - f.0).abs() <= 0.01 * f.0 + 1e-9,
            "{x}: direct {} vs {}",
            r.direct_lux,
            f.0
        );
        if f.1 > 0.1 * expected {
            reflected.check(x, r.indirect_lux, f.1);
        }
    }
    // CIE 171 5.4, flux conservation: what the source emits is absorbed or leaves.
    let e = &bake.report.energy;
    assert!(e.relative_error < 0.005, "{e:?}");
    total.finish();
    reflected.finish();
}

#[test]
fn cie_171_5_6_form_one_diffuse_reflection() {
    check_one_reflection(false);
}

#[test]
fn cie_171_5_7_form_one_reflection_with_an_internal_obstruction() {
    check_one_reflection(true);
}
