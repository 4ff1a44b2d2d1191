//! Sensor grids generated from the model: horizontal work-plane grids over a named floor or a
//! rectangle, and vertical grids on named walls, spaced as EN 12464-1:2021 (sec. 4.4, Annex A)
//! prescribes: `p = 0.2 x 5^log10(d)` metres, `d` the longer side of the area, with at least
//! `d / p` points along each side, each at the centre of its cell.

use crate::error::{Error, Result};
use crate::math::DVec3;
use crate::radiosity::sensors::Sensor;
use crate::scene::Scene;
use std::path::Path;

/// Sensor points a grid may have.
const MAX_GRID_POINTS: f64 = 1e6;

/// Columns and rows of a grid of spacing `p` over `w` by `h` metres: counted in `f64` before
/// anything is allocated, so that a spacing of 0 or 1e-300 is refused, not overflowed.
fn grid_size(w: f64, h: f64, p: f64) -> std::result::Result<(usize, usize), String> {
    if !(p > 0.0 && p.is_finite()) {
        return Err(format!("spacing {p} must be a positive number of metres"));
    }
    let (columns, rows) = ((w / p).ceil().max(1.0), (h / p).ceil().max(1.0));
    if columns * rows > MAX_GRID_POINTS {
        return Err(format!(
            "spacing {p} m gives {columns:.0} x {rows:.0} points over {w:.2} x {h:.2} m, more than {MAX_GRID_POINTS:.0}; give a larger spacing"
        ));
    }
    Ok((columns as usize, rows as usize))
}

/// The grid spacing of EN 12464-1 for an area whose longer side is `d` metres (at most 10 m).
pub fn en12464_spacing(d: f64) -> f64 {
    (0.2 * 5f64.powf(d.max(1e-3).log10())).min(10.0)
}

/// The error for grid `name` of study `file`.
fn invalid_grid<'a>(file: &'a Path, name: &'a str) -> impl Fn(String) -> Error + 'a {
    move |message| Error::Invalid {
        path: file.to_path_buf(),
        place: format!("grid '{name}'"),
        message,
    }
}

/// The triangles of the node, mesh or material `surface`, or an error listing the names there
/// are (so that a typo is found at once).
fn named_triangles(
    scene: &Scene,
    surface: &str,
    invalid: &dyn Fn(String) -> Error,
) -> Result<Vec<usize>> {
    let named = scene.triangles_named(surface);
    if !named.is_empty() {
        return Ok(named);
    }
    let mut names: Vec<&str> = scene
        .node_names
        .iter()
        .chain(&scene.mesh_names)
        .map(String::as_str)
        .chain(scene.materials.iter().map(|m| m.name.as_str()))
        .collect();
    names.sort_unstable();
    names.dedup();
    let shown = names.len().min(24);
    Err(invalid(format!(
        "no node, mesh or material is called '{surface}' (there are: {}{})",
        names[..shown].join(", "),
        if names.len() > shown { ", ..." } else { "" }
    )))
}

/// Horizontal (work plane, facing up) or vertical (wall, facing into the room).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GridKind {
    /// A work plane, facing up.
    Horizontal,
    /// A wall grid, facing into the room.
    Vertical,
}

/// A regular grid of sensors over a plane; cells that fall off the surface (holes, an L-shaped
/// floor) have no sensor.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Grid {
    /// The grid's name.
    pub name: String,
    /// Horizontal or vertical.
    pub kind: GridKind,
    /// World position of the centre of cell (0, 0), metres.
    pub origin: [f64; 3],
    /// Unit directions of the grid's columns (u) and rows (v), as drawn: u to the right, v up
    /// the picture. v is +Y for walls; for floors it is model -Z (north when the north angle
    /// is 0), so a plan reads like a map.
    pub u: [f64; 3],
    /// The other direction of the grid's plane (unit).
    pub v: [f64; 3],
    /// Cells along u and v, and their size, metres.
    pub columns: usize,
    /// Points along `v`.
    pub rows: usize,
    /// Spacing along `u`, metres.
    pub spacing_u_m: f64,
    /// Spacing along `v`, metres.
    pub spacing_v_m: f64,
    /// Which cells have a sensor, as (column, row); `sensors[k]` is at `cells[k]`.
    pub cells: Vec<(usize, usize)>,
    /// The floor a horizontal grid lies over, seen from above (the border included), m2;
    /// `None` for a wall.
    pub floor_area_m2: Option<f64>,
    /// What it must reach (the study file's `targets`).
    pub targets: super::file::Targets,
    /// Its sensors, in row order.
    #[serde(skip)]
    pub sensors: Vec<Sensor>,
}

/// Where a horizontal grid lies.
pub enum Area<'a> {
    /// The up-facing triangles of a named node, mesh or material.
    Surface(&'a str),
    /// The rectangle `[min, max]` in model x and z, on the plane `y = floor`.
    Region {
        /// One corner, model x and z, metres.
        min: [f64; 2],
        /// The opposite corner.
        max: [f64; 2],
        /// The floor's height, metres.
        floor: f64,
    },
}

/// A work-plane grid as a study names it (`horizontal`'s parameters).
#[derive(Clone, Copy)]
pub struct HorizontalGrid<'a> {
    /// The grid's name.
    pub name: &'a str,
    /// The floor it lies over.
    pub area: &'a Area<'a>,
    /// Height above the floor, metres.
    pub height: f64,
    /// Band left out along the floor's edges, metres.
    pub border: f64,
    /// Point spacing, metres (default: EN 12464-1's for the floor's size).
    pub spacing: Option<f64>,
}

/// Grid over a floor, `height` above it, leaving out a band `border` wide along its edges.
///
/// # Errors
/// No such surface, no up-facing part, an area smaller than the border leaves, or a bad value;
/// the message names the study file and the grid.
// Long: the floor's outline, border, spacing and points laid out in order, each refusal naming the grid.
pub fn horizontal(scene: &Scene, spec: &HorizontalGrid, file: &Path) -> Result<Grid> {
    let HorizontalGrid {
        name,
        area,
        height,
        border,
        spacing,
    } = *spec;
    let invalid = invalid_grid(file, name);
    if !(height.is_finite() && border >= 0.0 && border.is_finite()) {
        return Err(invalid(format!(
            "height {height} and border {border} must be finite, border >= 0"
        )));
    }
    // The floor as triangles projected on x-z, each with its plane for the floor height.
    let floor = floor_triangles(scene, area, &invalid)?;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for t in &floor {
        for p in t {
            lo = [lo[0].min(p.x), lo[1].min(p.z)];
            hi = [hi[0].max(p.x), hi[1].max(p.z)];
        }
    }
    let (lx, lz) = (hi[0] - lo[0] - 2.0 * border, hi[1] - lo[1] - 2.0 * border);
    if !(lx > 0.0 && lz > 0.0) {
        return Err(invalid(format!(
            "the area is {:.2} x {:.2} m: nothing is left inside a {border} m border",
            hi[0] - lo[0],
            hi[1] - lo[1]
        )));
    }
    let p = spacing.unwrap_or_else(|| en12464_spacing(lx.max(lz)));
    if !(p > 0.0 && p.is_finite()) {
        return Err(invalid(format!("spacing {p} must be > 0")));
    }
    let (columns, rows) = grid_size(lx, lz, p).map_err(&invalid)?;
    let (su, sv) = (lx / columns as f64, lz / rows as f64);
    // Columns run along +x; rows run along -z (up the page of a plan).
    let x_of = |i: usize| lo[0] + border + (i as f64 + 0.5) * su;
    let z_of = |j: usize| hi[1] - border - (j as f64 + 0.5) * sv;
    let floor_y = |x: f64, z: f64| floor.iter().find_map(|t| height_in(t, x, z));
    let (mut cells, mut sensors) = (Vec::new(), Vec::new());
    for j in 0..rows {
        for i in 0..columns {
            let (x, z) = (x_of(i), z_of(j));
            let Some(y) = floor_y(x, z) else { continue };
            // The border band: the floor must reach `border` beyond the point every way.
            let inside = border == 0.0
                || [(border, 0.0), (-border, 0.0), (0.0, border), (0.0, -border)]
                    .iter()
                    .all(|(dx, dz)| floor_y(x + dx, z + dz).is_some());
            if !inside {
                continue;
            }
            cells.push((i, j));
            sensors.push(Sensor {
                position: DVec3::new(x, y + height, z),
                direction: DVec3::Y,
            });
        }
    }
    if sensors.is_empty() {
        return Err(invalid("no grid point falls on the floor".into()));
    }
    let origin = DVec3::new(x_of(0), sensors[0].position.y, z_of(0));
    Ok(Grid {
        name: name.into(),
        kind: GridKind::Horizontal,
        origin: origin.to_array(),
        u: [1.0, 0.0, 0.0],
        v: [0.0, 0.0, -1.0],
        columns,
        rows,
        spacing_u_m: su,
        spacing_v_m: sv,
        cells,
        floor_area_m2: Some(
            floor
                .iter()
                .map(|[a, b, c]| {
                    0.5 * ((b.x - a.x) * (c.z - a.z) - (c.x - a.x) * (b.z - a.z)).abs()
                })
                .sum(),
        ),
        targets: Default::default(),
        sensors,
    })
}

/// The triangles of a horizontal grid's floor: the up-facing ones of a named surface, or the
/// two of a region's rectangle.
fn floor_triangles(
    scene: &Scene,
    area: &Area,
    invalid: &dyn Fn(String) -> Error,
) -> Result<Vec<[DVec3; 3]>> {
    Ok(match area {
        Area::Surface(surface) => {
            let named = named_triangles(scene, surface, invalid)?;
            let up: Vec<[DVec3; 3]> = named
                .iter()
                .map(|&i| scene.triangles[i].positions)
                .filter(|[a, b, c]| {
                    let n = (*b - *a).cross(*c - *a).normalize_or_zero();
                    n.y.abs() > 0.9
                })
                .collect();
            if up.is_empty() {
                return Err(invalid(format!(
                    "'{surface}' has no horizontal triangles to lay a work plane over"
                )));
            }
            up
        }
        Area::Region { min, max, floor } => {
            if !(min[0] < max[0] && min[1] < max[1] && floor.is_finite()) {
                return Err(invalid(format!(
                    "region min {min:?} must be below max {max:?} in x and z"
                )));
            }
            let p = |x: f64, z: f64| DVec3::new(x, *floor, z);
            vec![
                [p(min[0], min[1]), p(max[0], min[1]), p(max[0], max[1])],
                [p(min[0], min[1]), p(max[0], max[1]), p(min[0], max[1])],
            ]
        }
    })
}

/// Height of triangle `t` above (x, z) if (x, z) falls inside its projection.
fn height_in(t: &[DVec3; 3], x: f64, z: f64) -> Option<f64> {
    let [a, b, c] = *t;
    let d = (b.x - a.x) * (c.z - a.z) - (c.x - a.x) * (b.z - a.z);
    if d.abs() < 1e-18 {
        return None;
    }
    let u = ((x - a.x) * (c.z - a.z) - (c.x - a.x) * (z - a.z)) / d;
    let v = ((b.x - a.x) * (z - a.z) - (x - a.x) * (b.z - a.z)) / d;
    let eps = -1e-9;
    (u >= eps && v >= eps && u + v <= 1.0 - eps).then_some(a.y + u * (b.y - a.y) + v * (c.y - a.y))
}

/// A wall's area-weighted centre and its horizontal unit normal into the room (toward the
/// model's centre unless `facing` says otherwise).
fn wall_plane(
    scene: &Scene,
    tris: &[[DVec3; 3]],
    surface: &str,
    facing: Option<DVec3>,
    invalid: &dyn Fn(String) -> Error,
) -> Result<(DVec3, DVec3)> {
    let mut normal = DVec3::ZERO;
    let mut centre = DVec3::ZERO;
    let mut area = 0.0;
    for [a, b, c] in tris {
        let cross = (*b - *a).cross(*c - *a);
        let n = cross.normalize_or_zero();
        // Orient every triangle's normal like the first's, whatever its winding.
        let n = if normal != DVec3::ZERO && n.dot(normal) < 0.0 {
            -n
        } else {
            n
        };
        normal += n * cross.length();
        centre += (*a + *b + *c) / 3.0 * cross.length();
        area += cross.length();
    }
    let mut n = normal.normalize_or_zero();
    centre /= area.max(f64::MIN_POSITIVE);
    if n == DVec3::ZERO || n.y.abs() > 0.1 {
        return Err(invalid(format!(
            "'{surface}' is not a vertical wall (mean normal {n:.2})"
        )));
    }
    n.y = 0.0;
    n = n.normalize();
    let inward = match facing {
        Some(f) => f.normalize_or_zero(),
        None => {
            let middle = (scene.bounds_min + scene.bounds_max) * 0.5;
            if (middle - centre).dot(n) >= 0.0 {
                n
            } else {
                -n
            }
        }
    };
    if inward.dot(n).abs() < 0.99 {
        return Err(invalid(format!(
            "facing {inward:.2} is not perpendicular to the wall (normal {n:.2})"
        )));
    }
    Ok((centre, if inward.dot(n) > 0.0 { n } else { -n }))
}

/// A wall grid as a study names it (`wall`'s parameters).
#[derive(Clone, Copy)]
pub struct WallGrid<'a> {
    /// The grid's name.
    pub name: &'a str,
    /// The wall's surface: a material or node name.
    pub surface: &'a str,
    /// The band covered, metres above the wall's foot (or above `floor`).
    pub zone: [f64; 2],
    /// The floor the zone is measured from, metres (default: the wall's foot).
    pub floor: Option<f64>,
    /// Distance in front of the wall, metres.
    pub offset: f64,
    /// Which way the grid faces (default: toward the model's centre).
    pub facing: Option<DVec3>,
    /// Point spacing, metres (default: EN 12464-1's for the wall's size).
    pub spacing: Option<f64>,
}

/// Grid on a named wall, covering the band `zone` (metres above the wall's foot, or above
/// `floor` when given), `offset` in front of it, facing into the room: toward the model's
/// centre unless `facing` says otherwise.
///
/// # Errors
/// No such surface, a surface that is not a vertical plane, or a zone that misses it.
// Long: the wall's plane, zone, facing, spacing and points laid out in order, each refusal naming the grid.
pub fn wall(scene: &Scene, spec: &WallGrid, file: &Path) -> Result<Grid> {
    let WallGrid {
        name,
        surface,
        zone,
        floor,
        offset,
        facing,
        spacing,
    } = *spec;
    let invalid = invalid_grid(file, name);
    let named = named_triangles(scene, surface, &invalid)?;
    let tris: Vec<[DVec3; 3]> = named
        .iter()
        .map(|&i| scene.triangles[i].positions)
        .collect();
    let (centre, n) = wall_plane(scene, &tris, surface, facing, &invalid)?;
    // u runs along the wall, left to right seen from the room; v is up.
    let u = DVec3::Y.cross(n).normalize();
    let (mut t0, mut t1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for t in &tris {
        for p in t {
            let s = (*p - centre).dot(u);
            t0 = t0.min(s);
            t1 = t1.max(s);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
    }
    let foot = floor.unwrap_or(y0);
    let (z0, z1) = ((foot + zone[0]).max(y0), (foot + zone[1]).min(y1));
    // Negated on purpose: NaN fails the comparison and is refused too (docs/decisions.md).
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(zone[0] < zone[1]) || z1 <= z0 {
        return Err(invalid(format!(
            "the zone {:.2} to {:.2} m above {foot:.2} m misses the wall ({y0:.2} to {y1:.2} m)",
            zone[0], zone[1]
        )));
    }
    let (w, h) = (t1 - t0, z1 - z0);
    let p = spacing.unwrap_or_else(|| en12464_spacing(w.max(h)));
    let (columns, rows) = grid_size(w, h, p).map_err(&invalid)?;
    let (su, sv) = (w / columns as f64, h / rows as f64);
    let plane_point = |i: usize, j: usize| {
        let s = t0 + (i as f64 + 0.5) * su;
        let y = z0 + (j as f64 + 0.5) * sv;
        DVec3::new(centre.x, y, centre.z) + u * s
    };
    // On the wall: inside some triangle in the wall's (u, y) coordinates.
    let on_wall = |q: DVec3| {
        tris.iter().any(|t| {
            let flat = t.map(|p| DVec3::new((p - centre).dot(u), 0.0, p.y));
            height_in(&flat, (q - centre).dot(u), q.y).is_some()
        })
    };
    let (mut cells, mut sensors) = (Vec::new(), Vec::new());
    for j in 0..rows {
        for i in 0..columns {
            let q = plane_point(i, j);
            if !on_wall(q) {
                continue;
            }
            // Onto the wall's own plane (centre's offset along n), then out by `offset`.
            let q = q + n * ((centre - q).dot(n) + offset);
            cells.push((i, j));
            sensors.push(Sensor {
                position: q,
                direction: n,
            });
        }
    }
    if sensors.is_empty() {
        return Err(invalid("no grid point falls on the wall".into()));
    }
    Ok(Grid {
        name: name.into(),
        kind: GridKind::Vertical,
        origin: (plane_point(0, 0) + n * ((centre - plane_point(0, 0)).dot(n) + offset)).to_array(),
        u: u.to_array(),
        v: [0.0, 1.0, 0.0],
        columns,
        rows,
        spacing_u_m: su,
        spacing_v_m: sv,
        cells,
        floor_area_m2: None,
        targets: Default::default(),
        sensors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn en12464_spacing_table() {
        // EN 12464-1 Table A.1 examples: 0.2 m at d = 1 m, 1 m at 10 m, 5 m at 100 m.
        assert!((en12464_spacing(1.0) - 0.2).abs() < 1e-12);
        assert!((en12464_spacing(10.0) - 1.0).abs() < 1e-12);
        assert!((en12464_spacing(100.0) - 5.0).abs() < 1e-12);
        assert!((en12464_spacing(5.0) - 0.2 * 5f64.powf(5f64.log10())).abs() < 1e-12);
        assert_eq!(en12464_spacing(1e6), 10.0);
    }

    #[test]
    fn region_grid() {
        let scene = Scene::default();
        let region = |max| Area::Region {
            min: [0.0, 0.0],
            max,
            floor: 0.0,
        };
        let (big, tiny) = (region([4.0, 3.0]), region([0.8, 3.0]));
        let desk = |name, area| HorizontalGrid {
            name,
            area,
            height: 0.8,
            border: 0.5,
            spacing: None,
        };
        let g = horizontal(&scene, &desk("desk", &big), Path::new("study.json")).unwrap();
        // 3 x 2 m inside the border: p = 0.2 x 5^log10(3) = 0.431 m, so 7 x 5 cells.
        assert_eq!((g.columns, g.rows), (7, 5));
        assert_eq!(g.sensors.len(), 35);
        for s in &g.sensors {
            assert!((s.position.y - 0.8).abs() < 1e-12);
            assert!(s.position.x > 0.5 && s.position.x < 3.5);
            assert!(s.position.z > 0.5 && s.position.z < 2.5);
        }
        assert!(horizontal(&scene, &desk("tiny", &tiny), Path::new("study.json")).is_err());
    }
}
