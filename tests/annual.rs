//! Annual daylight by daylight coefficients against the point-in-time engine: an hour of the
//! annual run must give what a bake of that hour's Perez sky and sun gives (the engine that is
//! validated against CIE 171 5.9/5.10, Mitsuba 3 and Radiance), to within the discretisation
//! the method makes (145 sky patches of uniform luminance, the sun's reflected light from its
//! bin's mean direction, the photometric bounce).

mod common;
use common::*;
use lambert::annual::{self, AnnualSettings};
use lambert::daylight::sky::{PerezSky, Radiometry, Sky, SkyModel};
use lambert::daylight::sun::{self, Atmosphere, LocalTime, Site};
use lambert::daylight::weather::{Hour, Weather};
use lambert::math::{DVec3, Rgb};
use lambert::pipeline::{run, BakeSettings, Quality, Silent};
use lambert::radiosity::sensors::Sensor;
use lambert::scene::light::Light;

const SITE: Site = Site {
    latitude_deg: 52.37,
    longitude_deg: 4.9,
    time_zone_hours: 1.0,
};

/// Three days of synthetic weather (equinox, solstices): a clear-ish sky whenever the sun is
/// up, direct normal 5 W/m2 per degree of altitude up to 700, diffuse 80 W/m2.
fn weather() -> Weather {
    let mut hours = Vec::new();
    for (month, day) in [(3, 21), (6, 21), (12, 21)] {
        for hour in 1..=24 {
            let p = sun::position(
                &SITE,
                &LocalTime {
                    year: 2001,
                    month,
                    day,
                    hours: hour as f64 - 0.5,
                },
                &Atmosphere::default(),
            );
            let up = p.altitude_deg > 0.0;
            hours.push(Hour {
                year: 2001,
                month,
                day,
                hour,
                dew_point_c: 8.0,
                global_horizontal: 0.0,
                direct_normal: if up {
                    (5.0 * p.altitude_deg).min(700.0)
                } else {
                    0.0
                },
                diffuse_horizontal: if up { 80.0 } else { 0.0 },
            });
        }
    }
    Weather {
        place: "synthetic".into(),
        latitude_deg: SITE.latitude_deg,
        longitude_deg: SITE.longitude_deg,
        time_zone_hours: SITE.time_zone_hours,
        hours,
    }
}

fn office() -> lambert::Scene {
    let mut imported = lambert::import(
        std::path::Path::new("models/side_office.gltf"),
        &Default::default(),
    )
    .expect("side office");
    imported.scene.lights.clear();
    imported.scene
}

fn sensors() -> Vec<Sensor> {
    // The work plane at 0.8 m from the window (south, z = 6) to the back, and one on the
    // east wall.
    let mut s: Vec<Sensor> = [(2.0, 5.2), (1.0, 4.0), (3.0, 3.0), (2.0, 1.5), (2.0, 0.6)]
        .iter()
        .map(|&(x, z)| Sensor {
            position: DVec3::new(x, 0.8, z),
            direction: DVec3::Y,
        })
        .collect();
    s.push(Sensor {
        position: DVec3::new(4.0, 1.5, 3.0),
        direction: -DVec3::X,
    });
    s
}

#[test]
fn an_annual_hour_matches_a_bake_of_that_hour() {
    check_hours_against_bakes(office(), "grey");
}

#[test]
fn an_annual_hour_matches_a_bake_of_that_hour_in_a_coloured_room() {
    // Walls of a warm colour (0.75, 0.5, 0.3): both bounce each colour channel with its own
    // reflectance. Measured: within 1.8% (3.5% low when the annual solve used the photometric
    // reflectance alone).
    let mut scene = office();
    for m in &mut scene.materials {
        if m.name == "wall" {
            m.reflectance = Rgb::new(0.75, 0.5, 0.3);
        }
    }
    check_hours_against_bakes(scene, "coloured walls");
}

fn check_hours_against_bakes(mut scene: lambert::Scene, label: &str) {
    let sensors = sensors();
    let weather = weather();
    let (north, ground) = (0.0, 0.2);
    let settings = BakeSettings::preset(Quality::Medium);
    scene.sky = Some(Sky::new(SkyModel::CieOvercast, 10_000.0, ground).unwrap());
    let bake = run(&scene, &settings, &[], 0, &Silent).unwrap();
    let glazing = bake.mesh.glazing_faces(&bake.scene);
    let mut annual_settings =
        AnnualSettings::new(SITE, north, ground, &settings, Default::default());
    annual_settings.tolerance = 1e-5;
    let mut v = Validation::new(
        &format!("Annual daylight coefficients vs a bake of the same hour (side office, {label}, medium, 3 hours)"),
        "point-in-time bake of the hour's Perez sky and sun",
        "lux",
        0.03,
    );
    let a = v.time(|| annual::simulate(&bake, &glazing, &sensors, &weather, &annual_settings));
    assert_eq!(a.records(), 72);
    assert!(a.stats.solve_converged);
    println!("{:?}", a.stats);
    // Dark hours are dark; daylit ones are not.
    for (h, state) in a.hours.iter().enumerate() {
        for s in 0..sensors.len() {
            let v = a.at(s)[h];
            assert!(v.is_finite() && v >= 0.0);
            if !state.daylit {
                assert_eq!(v, 0.0);
            }
        }
    }
    // Measured: within 1.7% at every sensor and hour. Hours: March 21 at 12:30 (sun through the south window), June 21 at 08:30 (sun low in
    // the east, not through the window), December 21 at 12:30 (low winter sun deep into the
    // room).
    for (day_index, hour) in [(0usize, 13u32), (1, 9), (2, 13)] {
        let h = day_index * 24 + hour as usize - 1;
        let rec = weather.hours[h];
        let state = a.hours[h];
        assert!(state.daylit);
        let p = sun::position(
            &SITE,
            &LocalTime {
                year: 2001,
                month: rec.month,
                day: rec.day,
                hours: rec.mid_hours(),
            },
            &Atmosphere::default(),
        );
        let doy = sun::day_of_year(2001, rec.month, rec.day);
        let perez = PerezSky::new(
            rec.direct_normal,
            rec.diffuse_horizontal,
            Radiometry::Irradiance,
            90.0 - p.altitude_deg,
            doy,
            rec.dew_point_c,
        )
        .unwrap();
        let to_sun = sun::model_direction(p.altitude_deg, p.azimuth_deg, north);
        let sky = Sky::new(
            SkyModel::Perez {
                epsilon: perez.epsilon,
                delta: perez.delta,
                sun_altitude_deg: p.altitude_deg,
                sun_azimuth_deg: p.azimuth_deg + north,
            },
            perez.diffuse_horizontal_lux,
            ground,
        )
        .unwrap()
        .with_sun_on_ground(perez.direct_normal_lux * to_sun.y);
        let mut lit = scene.clone();
        lit.lights.push(Light::Directional {
            direction: -to_sun,
            illuminance_lux: Rgb::splat(perez.direct_normal_lux),
            angular_radius: sun::SUN_ANGULAR_RADIUS_DEG.to_radians(),
        });
        lit.sky = Some(sky);
        let reference = run(&lit, &settings, &sensors, 0, &Silent).unwrap();
        for (k, r) in reference.readings.iter().enumerate() {
            let annual_value = a.at(k)[h] as f64;
            let sun_value = a.sun_at(k)[h] as f64;
            println!(
                "{}/{} {:.1} h, sensor {k}: annual {annual_value:.1} lux (sun {sun_value:.1}), bake {:.1} lux",
                rec.month,
                rec.day,
                rec.mid_hours(),
                r.illuminance_lux
            );
            v.check(
                format!("{}/{} {} h sensor {k}", rec.month, rec.day, rec.mid_hours()),
                annual_value,
                r.illuminance_lux,
            );
        }
    }
    v.finish();
}

#[test]
fn sky_coefficients_of_the_roof_opening_room_give_cie_171_5_9() {
    // CIE 171 5.9 by daylight coefficients: in the black room with a 1 x 1 m roof opening, a
    // floor point under a sky of the same luminance L in every patch receives L sum_p C_p, and
    // its daylight factor is 100 F, F the form factor to the opening (Lambert's contour
    // integral, written in tests/common). The ground is hidden from the floor: its
    // coefficient is 0.
    let mut scene = roof_opening_room(None);
    let settings = BakeSettings::preset(Quality::Medium);
    scene.sky = Some(Sky::new(SkyModel::Uniform, 10_000.0, 0.2).unwrap());
    let bake = run(&scene, &settings, &[], 0, &Silent).unwrap();
    let glazing = bake.mesh.glazing_faces(&bake.scene);
    let points = [(2.0, 2.0), (1.0, 1.0), (3.5, 2.0), (0.5, 3.5)];
    let sensors = floor_sensors(&points);
    let mut annual_settings = AnnualSettings::new(SITE, 0.0, 0.2, &settings, Default::default());
    annual_settings.tolerance = 1e-6;
    let mut v = Validation::new(
        "CIE 171 5.9 by daylight coefficients: uniform sky on the 145 patches (medium)",
        "DF = 100 F, F by the contour integral",
        "% DF",
        0.02,
    );
    let c = v.time(|| annual::coefficients(&bake, &glazing, &sensors, &[], &annual_settings));
    let opening = [
        DVec3::new(1.5, 3.0, 1.5),
        DVec3::new(2.5, 3.0, 1.5),
        DVec3::new(2.5, 3.0, 2.5),
        DVec3::new(1.5, 3.0, 2.5),
    ];
    for ((x, z), coefficients) in points.iter().zip(&c.per_sensor) {
        assert_eq!(coefficients[annual::GROUND], 0.0, "the ground is hidden");
        let df =
            100.0 * coefficients[..annual::SKY_PATCHES].iter().sum::<f64>() / std::f64::consts::PI;
        let f = contour_factor(DVec3::new(*x, 0.0, *z), DVec3::Y, &opening);
        v.check(format!("({x}, {z})"), df, 100.0 * f);
    }
    v.finish();
}
