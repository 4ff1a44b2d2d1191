//! A luminaire schedule (`lambert bake SCENE --luminaires SCHEDULE.json`): luminaires with
//! measured photometry placed by position and aim, beside whatever lights the glTF has
//! (docs/luminaires.md).
//!
//! ```json
//! {"luminaires": [
//!   {"file": "downlight.ies", "position": [2, 2.9, 2], "aim": [0, -1, 0], "spin": 0,
//!    "dimming": 1, "maintenance_factor": 0.8, "group": "downlights"}
//! ]}
//! ```
//!
//! `aim` is the photometric nadir (default straight down). The C0 plane at `spin` 0 is the
//! plane through the nadir and world +X (world -Z for a luminaire aimed along X);
//! `spin` turns it about the nadir, counter-clockwise seen from behind the luminaire (from
//! above, for one aimed down), as C angles turn.

use crate::error::{Error, Result};
use crate::math::{DVec3, Rgb};
use crate::scene::light::Light;
use crate::scene::photometry::{Photometry, PhotometryError};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Schedule {
    luminaires: Vec<Entry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    /// IES (`.ies`) or EULUMDAT (`.ldt`) file, relative to the schedule.
    file: String,
    position: [f64; 3],
    #[serde(default = "down")]
    aim: [f64; 3],
    /// Degrees.
    #[serde(default)]
    spin: f64,
    #[serde(default = "one")]
    dimming: f64,
    #[serde(default = "one")]
    maintenance_factor: f64,
    #[serde(default)]
    group: Option<String>,
}

fn down() -> [f64; 3] {
    [0.0, -1.0, 0.0]
}
fn one() -> f64 {
    1.0
}

/// Positions further than this from the origin are refused, metres (as the glTF import's).
const MAX_COORDINATE_M: f64 = 1e7;

/// A light with the name its light group takes (`Scene::push_light`).
pub type NamedLight = (Light, String);

/// The schedule's luminaires as lights with their names (`luminaires[K] FILE`), and the files
/// they read (for the outputs' check).
///
/// # Errors
/// An unreadable or malformed schedule, or photometry file, naming the entry and field.
// Long: one check per field of a schedule entry, each with its own error.
pub fn read(path: &Path) -> Result<(Vec<NamedLight>, Vec<PathBuf>)> {
    let invalid = |place: String, message: String| Error::Invalid {
        path: path.to_path_buf(),
        place,
        message,
    };
    let text = super::read_text(path)?;
    let schedule: Schedule = serde_json::from_str(&text)
        .map_err(|e| invalid(format!("line {}", e.line()), e.to_string()))?;
    let folder = path.parent().unwrap_or(Path::new("."));
    let mut lights = Vec::new();
    let mut files = vec![path.to_path_buf()];
    let mut read: HashMap<PathBuf, Arc<Photometry>> = HashMap::new();
    for (k, e) in schedule.luminaires.iter().enumerate() {
        let place = |field: &str| format!("luminaires[{k}].{field}");
        let position = DVec3::from_array(e.position);
        if !(position.is_finite() && position.abs().max_element() <= MAX_COORDINATE_M) {
            return Err(invalid(
                place("position"),
                format!("must be finite and within {MAX_COORDINATE_M:e} m of the origin"),
            ));
        }
        let Some(nadir) = DVec3::from_array(e.aim).try_normalize() else {
            return Err(invalid(
                place("aim"),
                "must be a non-zero, finite direction".into(),
            ));
        };
        if !e.spin.is_finite() {
            return Err(invalid(place("spin"), "must be a number of degrees".into()));
        }
        for (name, v) in [
            ("dimming", e.dimming),
            ("maintenance_factor", e.maintenance_factor),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(invalid(place(name), format!("must be in (0, 1], got {v}")));
            }
        }
        let file = folder.join(&e.file);
        let photometry = match read.get(&file) {
            Some(p) => Arc::clone(p),
            None => {
                let p = Arc::new(
                    read_photometry(&file)
                        .map_err(|err| invalid(place("file"), err.to_string()))?,
                );
                read.insert(file.clone(), Arc::clone(&p));
                files.push(file);
                p
            }
        };
        let c0 = spun_c0(nadir, e.spin);
        let factor = e.dimming * e.maintenance_factor * photometry.tilt_factor_aimed(nadir);
        lights.push((
            Light::Goniometric {
                position,
                nadir,
                c0,
                photometry,
                scale: Rgb::splat(factor),
                group: e.group.as_deref().map(Arc::from),
            },
            format!("luminaires[{k}] {}", e.file),
        ));
    }
    Ok((lights, files))
}

/// Read a photometric file: EULUMDAT for a `.ldt` name, IES LM-63 otherwise.
///
/// # Errors
/// An unreadable or malformed file, naming the line (0: the file as a whole).
pub fn read_photometry(path: &Path) -> std::result::Result<Photometry, PhotometryError> {
    let bytes = crate::cluster::read_at_root(|| std::fs::read(path).map_err(|e| e.to_string()))
        .map_err(|e| PhotometryError {
            file: path.to_path_buf(),
            line: 0,
            message: format!("cannot read: {e}"),
        })?;
    super::photometry::parse(&String::from_utf8_lossy(&bytes), path)
}

/// The C0 direction of a luminaire aimed along unit `nadir`, turned `spin_deg` about it:
/// world +X made perpendicular to the nadir (world -Z where the nadir is near X), then turned
/// counter-clockwise seen from -nadir (right-handed about -nadir).
pub fn spun_c0(nadir: DVec3, spin_deg: f64) -> DVec3 {
    let reference = if nadir.x.abs() < 0.9 {
        DVec3::X
    } else {
        DVec3::NEG_Z
    };
    let c0 = (reference - nadir * reference.dot(nadir)).normalize();
    let c90 = c0.cross(nadir);
    let s = spin_deg.to_radians();
    c0 * s.cos() + c90 * s.sin()
}
