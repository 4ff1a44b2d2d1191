//! Sensors that share their inter-reflected light (`radiosity::sensors::reuse`: Ward, Rubinstein and
//! Clear 1988's irradiance caching, with a least-squares gradient fit): against the furnace's
//! closed form, across a wall that no light crosses, against each sensor's own gather, and for
//! any thread count.

mod common;
use common::*;
use lambert::math::DVec3;
use lambert::pipeline::{Bake, BakeSettings, Quality, Silent};
use lambert::radiosity::sensors::{gather_with, Lighting, Readings, Sensor};
use lambert::scene::light::Light;
use std::f64::consts::PI;

fn bake(scene: &lambert::Scene) -> Bake {
    let mut settings = BakeSettings::preset(Quality::Draft);
    settings.solve.tolerance = 1e-6;
    lambert::pipeline::run(scene, &settings, &[], 0, &Silent).expect("bake")
}

/// Readings off a bake, with the sensors' budget of shadow rays (as `pipeline::run` reads
/// them) and without the final gather.
fn read(b: &Bake, sensors: &[Sensor], seed: u64, reuse: f64) -> Readings {
    let draft = BakeSettings::preset(Quality::Draft);
    let direct = b.direct.with_emitter_rays(draft.sensor_emitter_rays);
    let lighting = Lighting {
        mesh: &b.mesh,
        visibility: &b.visibility,
        direct: &direct,
        reflected: &b.solution.reflected,
        final_gather: None,
        key: 0,
    };
    gather_with(sensors, &lighting, draft.sensor_rays, seed, reuse)
}

/// Each sensor's own reading with other rays than `read(.., seed, 0.0)` casts: every sample
/// pattern is keyed by the sensor's index as well as the seed, so the sensors are read in
/// reverse order.
fn read_again(b: &Bake, sensors: &[Sensor], seed: u64) -> Vec<f64> {
    let reversed: Vec<Sensor> = sensors.iter().rev().copied().collect();
    let mut lux: Vec<f64> = read(b, &reversed, seed, 0.0)
        .values
        .iter()
        .map(|v| v.illuminance_lux)
        .collect();
    lux.reverse();
    lux
}

/// Illuminance at `sensors`, lux: each sensor's own gather, its own gather with other rays,
/// and shared at accuracy 0.2 (most sensors sharing).
fn own_again_and_shared(b: &Bake, sensors: &[Sensor]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let own = read(b, sensors, 11, 0.0);
    assert_eq!(own.gathered, sensors.len());
    let shared = read(b, sensors, 11, 0.2);
    assert_most_shared(&shared);
    let lux = |r: &Readings| r.values.iter().map(|v| v.illuminance_lux).collect();
    (lux(&own), read_again(b, sensors, 12), lux(&shared))
}

/// Most sensors took their light from others' gathers: the test tests sharing.
fn assert_most_shared(r: &Readings) {
    assert!(
        r.gathered * 2 < r.values.len(),
        "{} of {} sensors gathered: too little was shared",
        r.gathered,
        r.values.len()
    );
}

fn rms(pairs: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (a, b) in pairs {
        sum += (a - b).powi(2);
        n += 1;
    }
    (sum / n.max(1) as f64).sqrt()
}

/// Work-plane sensors facing up on an `nx` by `nz` lattice over `[x0, x1] x [z0, z1]`.
fn plane(y: f64, (x0, x1, nx): (f64, f64, usize), (z0, z1, nz): (f64, f64, usize)) -> Vec<Sensor> {
    let mut s = Vec::new();
    for i in 0..nx {
        for k in 0..nz {
            s.push(Sensor {
                position: DVec3::new(
                    x0 + (x1 - x0) * (i as f64 + 0.5) / nx as f64,
                    y,
                    z0 + (z1 - z0) * (k as f64 + 0.5) / nz as f64,
                ),
                direction: DVec3::Y,
            });
        }
    }
    s
}

#[test]
fn shared_readings_in_the_furnace_are_the_closed_form() {
    // Furnace: a closed 2 m box of reflectance 0.5 and emission 0.5 has L = 1 cd/m2 on every
    // surface, of which 0.5 is reflected, so a point inside facing anywhere gathers
    // E_ind = pi * 0.5 lux. Sensors on a lattice facing the six axes share their gathers; every
    // reading, shared or not, must be that (the solve converged to 1e-6).
    let b = bake(&uniform_box(2.0, 0.5, 0.5));
    let mut sensors = Vec::new();
    for d in [
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ] {
        for s in plane(0.7, (0.2, 1.8, 30), (0.2, 1.8, 30)) {
            sensors.push(Sensor {
                position: s.position,
                direction: d,
            });
        }
    }
    let r = read(&b, &sensors, 7, 0.2);
    assert_most_shared(&r);
    for (s, reading) in sensors.iter().zip(&r.values) {
        assert!(
            rel(reading.indirect_lux, 0.5 * PI) < 1e-3,
            "{s:?}: {} lux, closed form {}",
            reading.indirect_lux,
            0.5 * PI
        );
    }
}

#[test]
fn shared_light_never_crosses_a_wall() {
    // A light-tight box 10 cm tall standing in a lit room, the work plane passing through it:
    // nothing reaches the inside, so every reading there is 0 lux exactly, while sensors
    // outside beside it see its low walls in a thin band over their horizon only, and share
    // gathers whose reach (a fifth of their rays' harmonic mean distance, over 0.2 m here)
    // spans the wall. Only the visibility test between a sensor and a record keeps the
    // light out (without it, sensors inside read the room's light).
    let mut builder = Builder::default();
    let wall = builder.material(material("wall", 0.6, 0.0, false));
    builder.closed_box(DVec3::ZERO, DVec3::new(4.0, 3.0, 4.0), [wall; 6]);
    let (lo, hi) = (DVec3::new(1.5, 0.75, 1.5), DVec3::new(2.0, 0.85, 2.0));
    builder.closed_box(lo, hi, [wall; 6]);
    builder.light(Light::Point {
        position: DVec3::new(2.6, 2.5, 2.2),
        intensity_cd: lambert::math::Rgb::splat(300.0),
    });
    let b = bake(&builder.build());
    let inside = |p: DVec3| p.cmpgt(lo).all() && p.cmplt(hi).all();
    let sensors: Vec<Sensor> = plane(0.8, (1.0, 2.5, 60), (1.0, 2.5, 60))
        .into_iter()
        .filter(|s| (s.position.x - 1.5).abs() > 0.005 && (s.position.x - 2.0).abs() > 0.005)
        .filter(|s| (s.position.z - 1.5).abs() > 0.005 && (s.position.z - 2.0).abs() > 0.005)
        .collect();
    let r = read(&b, &sensors, 3, 0.2);
    assert_most_shared(&r);
    let (mut dark, mut lit) = (0, 0);
    for (s, reading) in sensors.iter().zip(&r.values) {
        if inside(s.position) {
            assert_eq!(
                reading.illuminance_lux, 0.0,
                "inside the box at {s:?}: {reading:?}"
            );
            dark += 1;
        } else {
            assert!(
                reading.indirect_lux > 1.0,
                "in the room at {s:?}: {reading:?}"
            );
            lit += 1;
        }
    }
    assert!(dark > 100 && lit > 100, "{dark} inside, {lit} outside");
}

#[test]
fn shared_readings_are_as_close_to_the_truth_as_a_sensors_own_gather() {
    // The simple room's work plane, 2,400 sensors: shared readings differ from each sensor's
    // own gather by no more than a second gather with other rays does (two own gathers
    // differ by sqrt(2) times one's noise; measured: shared readings are nearer the truth
    // than one gather, docs/benchmarks.md). Sensors far apart share nothing and read exactly
    // their own gathers.
    let imported = lambert::import(
        std::path::Path::new("models/simple_room.gltf"),
        &Default::default(),
    )
    .expect("models/simple_room.gltf");
    let b = bake(&imported.scene);
    let sensors = plane(0.8, (0.1, 4.9, 60), (0.1, 3.9, 40));
    let (own, other, shared) = own_again_and_shared(&b, &sensors);
    let noise = rms(own.iter().copied().zip(other.iter().copied()));
    let shared_off = rms(own.iter().copied().zip(shared.iter().copied()));
    assert!(
        shared_off <= noise,
        "shared readings are {shared_off} lux RMS from own gathers; a second gather {noise}"
    );
    let mean = own.iter().sum::<f64>() / own.len() as f64;
    assert!(
        noise / mean < 0.05,
        "the gathers' noise {noise} lux of {mean}"
    );

    let corners = plane(0.8, (0.1, 4.9, 2), (0.1, 3.9, 2));
    let alone = read(&b, &corners, 11, 0.2);
    let exact = read(&b, &corners, 11, 0.0);
    assert_eq!(alone.gathered, corners.len());
    for (a, e) in alone.values.iter().zip(&exact.values) {
        assert_eq!(a.illuminance_lux, e.illuminance_lux);
    }
}

#[test]
fn shared_daylight_stays_within_twice_a_gathers_noise() {
    // Sky light is shared with the inter-reflected light (the sun and lamps are not): the
    // side office under the CIE overcast sky, 2,000 work-plane sensors from the window to
    // the back wall, where sky light falls from about 2,700 to 30 lux. Against each sensor's
    // own gather, shared readings may differ by at most twice what a second gather with other
    // rays does (on 10,000 random sensors against a reference of four gathers: shared 0.40%
    // RMS of the mean, own 0.31%, docs/benchmarks.md).
    use lambert::daylight::sky::{Sky, SkyModel};
    let imported = lambert::import(
        std::path::Path::new("models/side_office.gltf"),
        &lambert::io::gltf::ImportOptions {
            require_light: false,
            ..Default::default()
        },
    )
    .expect("models/side_office.gltf");
    let settings = BakeSettings::preset(Quality::Draft);
    let mut scene = imported.scene.daylight_only();
    scene.sky = Some(Sky::new(SkyModel::CieOvercast, 10_000.0, 0.2).unwrap());
    let b = lambert::pipeline::run(&scene, &settings, &[], 0, &Silent).expect("bake");
    let sensors = plane(0.8, (0.3, 3.7, 25), (0.3, 5.7, 80));
    let (own, other, shared) = own_again_and_shared(&b, &sensors);
    // Relative differences: the sky's light spans two decades across the room.
    let relative = |a: &[f64], b: &[f64]| {
        (a.iter()
            .zip(b)
            .map(|(x, y)| ((x - y) / y).powi(2))
            .sum::<f64>()
            / a.len() as f64)
            .sqrt()
    };
    let noise = relative(&other, &own);
    let shared_off = relative(&shared, &own);
    // Measured: 0.45% against a second gather's 0.30%, that is about 0.38% from the truth
    // against one gather's 0.21%: the sky's fall-off is fitted to second order, not removed,
    // and within 0.3 m of the window's jambs it bends faster than that. Less close than an
    // own gather, by a margin this bounds.
    assert!(
        shared_off <= 2.0 * noise,
        "shared readings are {shared_off} RMS from own gathers; a second gather {noise}"
    );
    assert!(noise < 0.01, "the gathers' noise {noise}");
}

#[test]
fn shared_readings_do_not_depend_on_the_thread_count() {
    // Which sensors gather is decided round by round from the sensors' positions and the
    // records' values, never by which thread finished first.
    let b = bake(&point_source_cube(2.0, 0.5, 1000.0));
    let sensors = plane(0.6, (0.1, 1.9, 30), (0.1, 1.9, 30));
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
            .install(|| read(&b, &sensors, 5, 0.2))
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one.gathered, two.gathered);
    assert!(one.gathered < sensors.len());
    for (a, b) in one.values.iter().zip(&two.values) {
        assert_eq!(a.illuminance_lux.to_bits(), b.illuminance_lux.to_bits());
    }
}
