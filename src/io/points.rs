//! Points files and sensor CSV: one sensor a line, `x y z dx dy dz` (position in world metres,
//! then the direction the sensor faces), as Radiance's `rtrace -I` reads it; `#` starts a
//! comment; commas may separate the numbers. The CSV answers line by line in the same order,
//! with a header, `illuminance_lux` first.

use crate::error::{Error, Result};
use crate::math::DVec3;
use crate::radiosity::sensors::{Reading, Sensor};
use std::path::Path;

/// Parse a points file.
///
/// # Errors
/// The file cannot be read, a line does not hold six finite numbers, or a direction is zero.
pub fn read(path: &Path) -> Result<Vec<Sensor>> {
    parse(&super::read_text(path)?, path)
}

/// Parse a points file's text (`path` names it in errors).
///
/// # Errors
/// As `read`, but for reading.
pub fn parse(text: &str, path: &Path) -> Result<Vec<Sensor>> {
    let mut sensors = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let bad = |message: String| Error::Points {
            path: path.to_path_buf(),
            line: n + 1,
            message,
        };
        let values: Vec<f64> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse::<f64>()
                    .map_err(|_| bad(format!("'{s}' is not a number")))
            })
            .collect::<Result<_>>()?;
        if values.len() != 6 {
            return Err(bad(format!(
                "expected 6 numbers (x y z dx dy dz), found {}",
                values.len()
            )));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(bad("a value is not finite".into()));
        }
        let position = DVec3::new(values[0], values[1], values[2]);
        let limit = crate::io::gltf::MAX_COORDINATE_M;
        if position.abs().max_element() > limit {
            return Err(bad(format!(
                "the position is further than {limit:.0e} m from the origin"
            )));
        }
        let direction = DVec3::new(values[3], values[4], values[5]);
        // Scaled by its largest component before its length is taken: (0, 1e200, 1e200)
        // squared overflows, and a tiny direction underflows, though both have a direction.
        let largest = direction.abs().max_element();
        if largest == 0.0 {
            return Err(bad("the direction is zero".into()));
        }
        sensors.push(Sensor {
            position,
            direction: (direction / largest).normalize(),
        });
    }
    if sensors.is_empty() {
        return Err(Error::Points {
            path: path.to_path_buf(),
            line: text.lines().count(),
            message: "the file has no sensor points (x y z dx dy dz a line)".into(),
        });
    }
    Ok(sensors)
}

/// CSV of the readings, one line per sensor in input order, `illuminance_lux` first. With a
/// sky, a last column gives the daylight factor: illuminance over the unobstructed horizontal
/// illuminance `horizontal_lux`, in percent.
pub fn to_csv(sensors: &[Sensor], readings: &[Reading], horizontal_lux: Option<f64>) -> String {
    let mut out = String::from("illuminance_lux,direct_lux,indirect_lux,x,y,z,dx,dy,dz");
    if horizontal_lux.is_some() {
        out.push_str(",daylight_factor_percent");
    }
    out.push('\n');
    for (s, r) in sensors.iter().zip(readings) {
        out.push_str(&format!(
            "{:.6},{:.6},{:.6},{},{},{},{},{},{}",
            r.illuminance_lux,
            r.direct_lux,
            r.indirect_lux,
            s.position.x,
            s.position.y,
            s.position.z,
            s.direction.x,
            s.direction.y,
            s.direction.z
        ));
        if let Some(e) = horizontal_lux {
            out.push_str(&format!(",{:.4}", 100.0 * r.illuminance_lux / e));
        }
        out.push('\n');
    }
    out
}
