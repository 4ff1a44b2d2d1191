//! The mesh follows the rooms, not the scene's extent (`radiosity::scale`): a room is meshed
//! alike alone and among copies of itself, and a stray vertex far away changes nothing. Under
//! the old rule (element sizes as shares of the bounding-box diagonal) three rooms in a row had
//! a third fewer elements per room, and a triangle 1 km away left a room of a few dozen.

mod common;
use common::*;
use lambert::math::DVec3;
use lambert::radiosity::sensors::{Reading, Sensor};
use lambert::Scene;

/// `n` copies of `room` along x, `step` metres apart (its emitters are surfaces, so copying
/// the triangles copies the light).
fn row_of(room: &Scene, n: usize, step: f64) -> Scene {
    assert!(room.lights.is_empty(), "a room lit by surfaces only");
    let mut s = room.clone();
    s.triangles.clear();
    for k in 0..n {
        let offset = DVec3::new(k as f64 * step, 0.0, 0.0);
        s.triangles.extend(room.triangles.iter().map(|t| {
            let mut t = t.clone();
            t.positions = t.positions.map(|p| p + offset);
            t
        }));
    }
    s.update_bounds();
    s
}

/// The floor's centre and a point on the desk of the furnished office copy `k`, facing up.
fn sensors_in(k: usize, step: f64) -> Vec<Sensor> {
    let x = k as f64 * step;
    sensors_at(&[
        (DVec3::new(x + 2.3, 0.0, 1.5), DVec3::Y),
        (DVec3::new(x + 2.0, 0.74, 3.0), DVec3::Y),
    ])
}

/// Each reading of `got` within 3% of the one of `want` at the same place (`want` repeats
/// when it is shorter: the same sensors in several rooms). The readings' own noise is under
/// 1% at draft (the final gather's standard error).
fn same_light(got: &[Reading], want: &[Reading], what: &str) {
    for (k, r) in got.iter().enumerate() {
        let a = &want[k % want.len()];
        let e = r.illuminance_lux / a.illuminance_lux - 1.0;
        assert!(
            e.abs() < 0.03,
            "sensor {k}: {:.1} lux {what}, {:.1} without",
            r.illuminance_lux,
            a.illuminance_lux
        );
    }
}

#[test]
fn a_room_is_meshed_alike_alone_and_in_a_row_of_rooms() {
    let room = furnished_office();
    let step = 5.1;
    let alone = bake_draft(&room, &sensors_in(0, step));
    let row = bake_draft(
        &row_of(&room, 3, step),
        &[sensors_in(0, step), sensors_in(2, step)].concat(),
    );
    let per_room = row.mesh.elements.len() as f64 / 3.0;
    let one = alone.mesh.elements.len() as f64;
    assert!(
        (per_room / one - 1.0).abs() < 0.05,
        "{per_room:.0} elements per room in a row of three, {one:.0} alone"
    );
    // The same light in the first and the last room of the row as alone.
    same_light(&row.readings, &alone.readings, "in the row");
    let typical = (row.report.scale.typical_m, alone.report.scale.typical_m);
    assert!(
        (typical.0 / typical.1 - 1.0).abs() < 0.05,
        "typical scale {:.2} m in the row, {:.2} m alone",
        typical.0,
        typical.1
    );
}

#[test]
fn a_stray_triangle_far_away_does_not_coarsen_the_room() {
    // A CAD export's stray triangle 1 km off (issue 13): the bounding box grows 200-fold.
    let room = furnished_office();
    let mut stray = room.clone();
    let far = DVec3::new(1000.0, 0.0, 0.0);
    let mut t = room.triangles[0].clone();
    t.positions = [far, far + DVec3::X * 0.1, far + DVec3::Z * 0.1];
    stray.triangles.push(t);
    stray.update_bounds();
    assert!(stray.extent() > 100.0 * room.extent());
    // The body, and so the scene's scale, is the room's: the stray triangle is an outlier.
    assert_eq!(stray.diagonal(), room.diagonal());
    assert_eq!(stray.outliers().len(), 3);
    let sensors = sensors_in(0, 0.0);
    let (a, b) = (bake_draft(&room, &sensors), bake_draft(&stray, &sensors));
    let (na, nb) = (a.mesh.elements.len() as f64, b.mesh.elements.len() as f64);
    assert!(
        (nb / na - 1.0).abs() < 0.05,
        "{nb:.0} elements with the stray triangle, {na:.0} without"
    );
    same_light(&b.readings, &a.readings, "with the stray triangle");
    // The stray triangle's two sides see nothing; they do not count in the typical scale.
    assert_eq!(
        b.report.scale.open_sides,
        a.report.scale.open_sides + 2,
        "{:?}",
        b.report.scale
    );
}
