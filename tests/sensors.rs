//! Sensors that share their inter-reflected light (`radiosity::reuse`: Ward, Rubinstein and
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

fn lighting(b: &Bake) -> Lighting<'_> {
    Lighting {
        mesh: &b.mesh,
        visibility: &b.visibility,
        direct: &b.direct,
        reflected: &b.solution.reflected,
        final_gather: None,
    }
}

fn read(b: &Bake, sensors: &[Sensor], seed: u64, reuse: f64) -> Readings {
    gather_with(sensors, &lighting(b), 4096, seed, reuse)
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
    assert!(
        r.gathered * 2 < sensors.len(),
        "{} of {} sensors gathered: too little was shared",
        r.gathered,
        sensors.len()
    );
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
    assert!(
        r.gathered * 2 < sensors.len(),
        "{} of {} sensors gathered",
        r.gathered,
        sensors.len()
    );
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
    let own = read(&b, &sensors, 11, 0.0);
    let other = read(&b, &sensors, 12, 0.0);
    let shared = read(&b, &sensors, 11, 0.2);
    assert_eq!(own.gathered, sensors.len());
    assert!(shared.gathered * 2 < sensors.len(), "{}", shared.gathered);
    let lux = |r: &Readings| {
        r.values
            .iter()
            .map(|v| v.illuminance_lux)
            .collect::<Vec<_>>()
    };
    let (own, other, shared) = (lux(&own), lux(&other), lux(&shared));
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
