//! Sky luminance distributions around the scene (+Y up) and the ground below the horizon:
//! uniform, the traditional CIE overcast sky, the 15 CIE standard general skies and the Perez
//! all-weather sky, each scaled to a stated unobstructed horizontal illuminance.
//!
//! Directions are in the model frame. Sun azimuths here are *model* azimuths, measured from
//! -Z toward +X; a study turns true azimuths into model ones with its north angle
//! (`sun::model_direction`).

use crate::math::DVec3;
use std::f64::consts::PI;

/// Which sky luminance distribution.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SkyModel {
    /// The same luminance in every direction.
    Uniform,
    /// The traditional CIE overcast sky (Moon and Spencer 1942): `L = Lz (1 + 2 cos Z) / 3`.
    CieOvercast,
    /// One of the 15 CIE standard general skies (ISO 15469 / CIE S 011), relative to a sun at
    /// `sun_altitude_deg` above the horizon and `sun_azimuth_deg` (model azimuth, from -Z
    /// toward +X). The sky only: the sun's beam is a separate directional source.
    CieGeneral {
        /// 1 to 15 (ISO 15469's table).
        sky_type: u8,
        /// The sun's altitude, degrees.
        sun_altitude_deg: f64,
        /// The sun's model azimuth, degrees from -Z toward +X.
        sun_azimuth_deg: f64,
    },
    /// The Perez all-weather sky (Perez, Seals and Michalsky 1993) of clearness `epsilon` and
    /// brightness `delta` (see `PerezSky`), for a sun at the given altitude and model azimuth.
    Perez {
        /// Sky clearness.
        epsilon: f64,
        /// Sky brightness.
        delta: f64,
        /// The sun's altitude, degrees.
        sun_altitude_deg: f64,
        /// The sun's model azimuth, degrees from -Z toward +X.
        sun_azimuth_deg: f64,
    },
}

/// `int f(d) cos Z d omega` over the upper hemisphere (+Y up), by the midpoint rule on `nz`
/// zenith by `na` azimuth cells.
pub fn dome_integral(f: impl Fn(DVec3) -> f64, nz: usize, na: usize) -> f64 {
    let (dz, da) = (PI / 2.0 / nz as f64, 2.0 * PI / na as f64);
    let mut sum = 0.0;
    for i in 0..nz {
        let z = (i as f64 + 0.5) * dz;
        for j in 0..na {
            let phi = (j as f64 + 0.5) * da;
            let d = DVec3::new(z.sin() * phi.sin(), z.cos(), -z.sin() * phi.cos());
            sum += f(d) * z.cos() * z.sin() * dz * da;
        }
    }
    sum
}

/// Gradation `(a, b)` and indicatrix `(c, d, e)` of the 15 CIE standard general skies
/// (ISO 15469:2004 Table 1; Darula and Kittler 2002).
pub const CIE_GENERAL_SKIES: [(f64, f64, f64, f64, f64); 15] = [
    (4.0, -0.70, 0.0, -1.0, 0.00),
    (4.0, -0.70, 2.0, -1.5, 0.15),
    (1.1, -0.80, 0.0, -1.0, 0.00),
    (1.1, -0.80, 2.0, -1.5, 0.15),
    (0.0, -1.00, 0.0, -1.0, 0.00),
    (0.0, -1.00, 2.0, -1.5, 0.15),
    (0.0, -1.00, 5.0, -2.5, 0.30),
    (0.0, -1.00, 10.0, -3.0, 0.45),
    (-1.0, -0.55, 2.0, -1.5, 0.15),
    (-1.0, -0.55, 5.0, -2.5, 0.30),
    (-1.0, -0.55, 10.0, -3.0, 0.45),
    (-1.0, -0.32, 10.0, -3.0, 0.45),
    (-1.0, -0.32, 16.0, -3.0, 0.30),
    (-1.0, -0.15, 16.0, -3.0, 0.30),
    (-1.0, -0.15, 24.0, -2.8, 0.15),
];

/// Perez, Seals and Michalsky (1993), "All-weather model for sky luminance distribution",
/// Solar Energy 50(3) 235-245, Table 1 (with the 1993 erratum): for each of the 8 clearness
/// bins, `x1..x4` for each of `a, b, c, d, e`, with `x = x1 + x2 Z + Delta (x3 + x4 Z)` (bin 1
/// has its own forms for `c` and `d`, see `perez_coefficients`).
const PEREZ_TABLE: [[[f64; 4]; 5]; 8] = [
    [
        [1.3525, -0.2576, -0.2690, -1.4366],
        [-0.7670, 0.0007, 1.2734, -0.1233],
        [2.8000, 0.6004, 1.2375, 1.0000],
        [1.8734, 0.6297, 0.9738, 0.2809],
        [0.0356, -0.1246, -0.5718, 0.9938],
    ],
    [
        [-1.2219, -0.7730, 1.4148, 1.1016],
        [-0.2054, 0.0367, -3.9128, 0.9156],
        [6.9750, 0.1774, 6.4477, -0.1239],
        [-1.5798, -0.5081, -1.7812, 0.1080],
        [0.2624, 0.0672, -0.2190, -0.4285],
    ],
    [
        [-1.1000, -0.2515, 0.8952, 0.0156],
        [0.2782, -0.1812, -4.5000, 1.1766],
        [24.7219, -13.0812, -37.7000, 34.8438],
        [-5.0000, 1.5218, 3.9229, -2.6204],
        [-0.0156, 0.1597, 0.4199, -0.5562],
    ],
    [
        [-0.5484, -0.6654, -0.2672, 0.7117],
        [0.7234, -0.6219, -5.6812, 2.6297],
        [33.3389, -18.3000, -62.2500, 52.0781],
        [-3.5000, 0.0016, 1.1477, 0.1062],
        [0.4659, -0.3296, -0.0876, -0.0329],
    ],
    [
        [-0.6000, -0.3566, -2.5000, 2.3250],
        [0.2937, 0.0496, -5.6812, 1.8415],
        [21.0000, -4.7656, -21.5906, 7.2492],
        [-3.5000, -0.1554, 1.4062, 0.3988],
        [0.0032, 0.0766, -0.0656, -0.1294],
    ],
    [
        [-1.0156, -0.3670, 1.0078, 1.4051],
        [0.2875, -0.5328, -3.8500, 3.3750],
        [14.0000, -0.9999, -7.1406, 7.5469],
        [-3.4000, -0.1078, -1.0750, 1.5702],
        [-0.0672, 0.4016, 0.3017, -0.4844],
    ],
    [
        [-1.0000, 0.0211, 0.5025, -0.5119],
        [-0.3000, 0.1922, 0.7023, -1.6317],
        [19.0000, -5.0000, 1.2438, -1.9094],
        [-4.0000, 0.0250, 0.3844, 0.2656],
        [1.0468, -0.3788, -2.4517, 1.4656],
    ],
    [
        [-1.0500, 0.0289, 0.4260, 0.3590],
        [-0.3250, 0.1156, 0.7781, 0.0025],
        [31.0625, -14.5000, -46.1148, 55.3750],
        [-7.2312, 0.4050, 13.3500, 0.6234],
        [1.5000, -0.6426, 1.8564, 0.5636],
    ],
];

/// Upper bounds of the 8 clearness bins (Perez et al. 1990, Table 1).
const PEREZ_BINS: [f64; 7] = [1.065, 1.230, 1.500, 1.950, 2.800, 4.500, 6.200];

fn perez_bin(epsilon: f64) -> usize {
    PEREZ_BINS.iter().take_while(|&&b| epsilon >= b).count()
}

/// Coefficients `a..e` of the Perez sky for clearness `epsilon`, brightness `delta` and sun
/// zenith `z` (radians).
pub fn perez_coefficients(epsilon: f64, delta: f64, z: f64) -> [f64; 5] {
    let bin = perez_bin(epsilon);
    // Overcast-side bins with very dark skies fall outside the fitted data; the brightness
    // is held at 0.2 there, as Perez's own code and Radiance's gendaylit do.
    let delta = if epsilon > 1.065 && epsilon < 2.8 {
        delta.max(0.2)
    } else {
        delta
    };
    let x = &PEREZ_TABLE[bin];
    let linear = |k: usize| x[k][0] + x[k][1] * z + delta * (x[k][2] + x[k][3] * z);
    if bin == 0 {
        [
            linear(0),
            linear(1),
            (delta * (x[2][0] + x[2][1] * z)).powf(x[2][2]).exp() - x[2][3],
            -(delta * (x[3][0] + x[3][1] * z)).exp() + x[3][2] + delta * x[3][3],
            linear(4),
        ]
    } else {
        [linear(0), linear(1), linear(2), linear(3), linear(4)]
    }
}

/// Direct and diffuse daylight for the Perez sky, from measured or stated components.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PerezSky {
    /// Sky clearness epsilon (1 overcast to about 12 very clear).
    pub epsilon: f64,
    /// Sky brightness Delta.
    pub delta: f64,
    /// Diffuse horizontal illuminance, lux.
    pub diffuse_horizontal_lux: f64,
    /// Direct normal illuminance (the sun's beam), lux.
    pub direct_normal_lux: f64,
}

/// Whether the two components are irradiance (W/m2, converted with the Perez et al. 1990
/// luminous efficacy models) or already illuminance (lux).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Radiometry {
    /// W/m2.
    Irradiance,
    /// Lux.
    Illuminance,
}

const SOLAR_CONSTANT_W: f64 = 1367.0;
const SOLAR_CONSTANT_LUX: f64 = 127_500.0;

/// Perez et al. (1990) Table 4: diffuse and direct luminous efficacy per clearness bin, lm/W:
/// `K = a + b W + c cos Z + d ln Delta` (diffuse), `a + b W + c exp(5.73 Z - 5) + d Delta`
/// (direct, `DIRECT_EFFICACY`).
const DIFFUSE_EFFICACY: [[f64; 4]; 8] = [
    [97.24, -0.46, 12.00, -8.91],
    [107.22, 1.15, 0.59, -3.95],
    [104.97, 2.96, -5.53, -8.77],
    [102.39, 5.59, -13.95, -13.90],
    [100.71, 5.94, -22.75, -23.74],
    [106.42, 3.83, -36.15, -28.83],
    [141.88, 1.90, -53.24, -14.03],
    [152.23, 0.35, -45.27, -7.98],
];
const DIRECT_EFFICACY: [[f64; 4]; 8] = [
    [57.20, -4.55, -2.98, 117.12],
    [98.99, -3.46, -1.21, 12.38],
    [109.83, -4.90, -1.71, -8.81],
    [110.34, -5.84, -1.99, -4.56],
    [106.36, -3.97, -1.75, -6.16],
    [107.19, -1.25, -1.51, -26.73],
    [105.75, 0.77, -1.26, -34.44],
    [101.18, 1.58, -1.10, -8.29],
];

impl PerezSky {
    /// From direct normal and diffuse horizontal irradiance (W/m2) or illuminance (lux) at sun
    /// zenith `zenith_deg`, on day `day_of_year` (for the extraterrestrial irradiance) with
    /// dew point `dew_point_c` (for the atmosphere's precipitable water, Perez et al. 1990).
    ///
    /// # Errors
    /// Negative or non-finite inputs, a sun below the horizon, or no diffuse light.
    // Long: one match over the sky models, each arm a published formula with its normalisation.
    pub fn new(
        direct_normal: f64,
        diffuse_horizontal: f64,
        unit: Radiometry,
        zenith_deg: f64,
        day_of_year: u32,
        dew_point_c: f64,
    ) -> Result<PerezSky, String> {
        if !(direct_normal >= 0.0 && direct_normal.is_finite()) {
            return Err(format!("direct normal {direct_normal} must be >= 0"));
        }
        if !(diffuse_horizontal > 0.0 && diffuse_horizontal.is_finite()) {
            return Err(format!(
                "diffuse horizontal {diffuse_horizontal} must be > 0 (the Perez sky needs diffuse light)"
            ));
        }
        if !(0.0..90.0).contains(&zenith_deg) {
            return Err(format!(
                "sun zenith {zenith_deg} degrees: the sun is not above the horizon"
            ));
        }
        let z = zenith_deg.to_radians();
        let z3 = 1.041 * z.powi(3);
        // Kasten's (1966) relative optical air mass, as in Perez et al. (1990).
        let air_mass = 1.0 / (z.cos() + 0.15 * (93.885 - zenith_deg).powf(-1.253));
        let day_angle = 2.0 * PI * (day_of_year.max(1) as f64 - 1.0) / 365.0;
        // Spencer's (1971) eccentricity correction (R0 / R)^2.
        let eccentricity = 1.00011
            + 0.034221 * day_angle.cos()
            + 0.00128 * day_angle.sin()
            + 0.000719 * (2.0 * day_angle).cos()
            + 0.000077 * (2.0 * day_angle).sin();
        let water_cm = (0.07 * dew_point_c - 0.075).exp();
        let indices = |ib: f64, id: f64| {
            let epsilon = (((id + ib) / id + z3) / (1.0 + z3)).clamp(1.0, 12.0);
            let delta = (id * air_mass / (SOLAR_CONSTANT_W * eccentricity)).clamp(0.01, 0.6);
            (epsilon, delta)
        };
        let efficacies = |epsilon: f64, delta: f64| {
            let bin = perez_bin(epsilon);
            let [a, b, c, d] = DIFFUSE_EFFICACY[bin];
            let kd = a + b * water_cm + c * z.cos() + d * delta.ln();
            let [a, b, c, d] = DIRECT_EFFICACY[bin];
            let kb = (a + b * water_cm + c * (5.73 * z - 5.0).exp() + d * delta).max(0.0);
            (kd, kb)
        };
        let (ib, id, lb, ld) = match unit {
            Radiometry::Irradiance => {
                let (epsilon, delta) = indices(direct_normal, diffuse_horizontal);
                let (kd, kb) = efficacies(epsilon, delta);
                (
                    direct_normal,
                    diffuse_horizontal,
                    direct_normal * kb,
                    diffuse_horizontal * kd,
                )
            }
            Radiometry::Illuminance => {
                // Fixed point: the efficacies depend on the indices the irradiances give.
                let (mut ib, mut id) = (
                    direct_normal * SOLAR_CONSTANT_W / SOLAR_CONSTANT_LUX,
                    diffuse_horizontal * SOLAR_CONSTANT_W / SOLAR_CONSTANT_LUX,
                );
                for _ in 0..50 {
                    let (epsilon, delta) = indices(ib, id);
                    let (kd, kb) = efficacies(epsilon, delta);
                    let next_id = diffuse_horizontal / kd.max(1.0);
                    let next_ib = if kb < 0.1 { 0.0 } else { direct_normal / kb };
                    let done = (next_id - id).abs() < 1e-6 * id
                        && (next_ib - ib).abs() <= 1e-6 * ib.max(1.0);
                    (ib, id) = (next_ib, next_id);
                    if done {
                        break;
                    }
                }
                (ib, id, direct_normal, diffuse_horizontal)
            }
        };
        let (epsilon, delta) = indices(ib, id);
        Ok(PerezSky {
            epsilon,
            delta,
            diffuse_horizontal_lux: ld,
            direct_normal_lux: lb,
        })
    }
}

/// A sky dome around the scene (+Y up) and the ground below the horizon, scaled to a given
/// unobstructed horizontal illuminance. It lights the interior through openings in the
/// geometry: every ray that leaves the scene sees it.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Sky {
    /// The sky's luminance distribution.
    pub model: SkyModel,
    /// Unobstructed horizontal illuminance from the sky, lux.
    pub horizontal_illuminance_lux: f64,
    /// Reflectance of the ground below the horizon (lit by the sky alone).
    pub ground_reflectance: f64,
    /// Zenith luminance per lux of horizontal illuminance, 1/sr.
    zenith_per_lux: f64,
    /// Illuminance on the ground outside, lux: the sky's, plus the sun's when it shines.
    pub ground_illuminance_lux: f64,
}

impl Sky {
    /// A sky normalised to `horizontal_illuminance_lux`.
    ///
    /// # Errors
    /// A general sky type outside 1..=15 or a sun below the horizon.
    pub fn new(
        model: SkyModel,
        horizontal_illuminance_lux: f64,
        ground_reflectance: f64,
    ) -> Result<Sky, String> {
        if let SkyModel::CieGeneral { sky_type, .. } = model {
            if !(1..=15).contains(&sky_type) {
                return Err(format!(
                    "CIE general sky type must be 1 to 15, got {sky_type}"
                ));
            }
        }
        if let SkyModel::CieGeneral {
            sun_altitude_deg, ..
        }
        | SkyModel::Perez {
            sun_altitude_deg, ..
        } = model
        {
            if !(0.0..=90.0).contains(&sun_altitude_deg) {
                return Err(format!(
                    "sun altitude must be 0 to 90 degrees, got {sun_altitude_deg}"
                ));
            }
        }
        if let SkyModel::Perez { epsilon, delta, .. } = model {
            if !(epsilon >= 1.0 && epsilon.is_finite() && delta > 0.0 && delta.is_finite()) {
                return Err(format!(
                    "Perez sky clearness must be >= 1 and brightness > 0, got {epsilon} and {delta}"
                ));
            }
        }
        if !(horizontal_illuminance_lux >= 0.0 && horizontal_illuminance_lux.is_finite()) {
            return Err(format!(
                "sky horizontal illuminance must be a finite number >= 0 lux, got {horizontal_illuminance_lux}"
            ));
        }
        if !(0.0..1.0).contains(&ground_reflectance) {
            return Err(format!(
                "ground reflectance must be in [0, 1), got {ground_reflectance}"
            ));
        }
        let mut sky = Sky {
            model,
            horizontal_illuminance_lux,
            ground_reflectance,
            zenith_per_lux: 1.0,
            ground_illuminance_lux: horizontal_illuminance_lux,
        };
        // E_h = Lz int relative(Z, chi) cos Z d omega.
        let e = dome_integral(|d| sky.relative(d), 180, 360);
        sky.zenith_per_lux = 1.0 / e;
        Ok(sky)
    }

    /// The sky a baked file's settings record (`settings.sky`, as `Sky` serialises), or
    /// `None` when they hold none or it does not make a sky.
    pub fn from_settings(v: &serde_json::Value) -> Option<Sky> {
        let model: SkyModel = serde_json::from_value(v.get("model")?.clone()).ok()?;
        let e = v.get("horizontal_illuminance_lux")?.as_f64()?;
        let rho = v.get("ground_reflectance")?.as_f64()?;
        let sky = Sky::new(model, e, rho).ok()?;
        let ground = v
            .get("ground_illuminance_lux")
            .and_then(|g| g.as_f64())
            .unwrap_or(e);
        Some(sky.with_sun_on_ground(ground - e))
    }

    /// The same sky with the sun's beam, `sun_horizontal_lux` on a horizontal plane, also
    /// lighting the ground below the horizon.
    pub fn with_sun_on_ground(mut self, sun_horizontal_lux: f64) -> Sky {
        self.ground_illuminance_lux = self.horizontal_illuminance_lux + sun_horizontal_lux.max(0.0);
        self
    }

    /// Unit direction toward the sun of a general sky (model frame), if it has one.
    pub fn sun_direction(&self) -> Option<DVec3> {
        match self.model {
            SkyModel::CieGeneral {
                sun_altitude_deg,
                sun_azimuth_deg,
                ..
            }
            | SkyModel::Perez {
                sun_altitude_deg,
                sun_azimuth_deg,
                ..
            } => Some(crate::daylight::sun::model_direction(
                sun_altitude_deg,
                sun_azimuth_deg,
                0.0,
            )),
            _ => None,
        }
    }

    /// The relative luminance distribution of `model` alone, not normalised (no dome
    /// integral): for callers that normalise a discretised sky themselves.
    pub fn shape(model: SkyModel) -> Sky {
        Sky {
            model,
            horizontal_illuminance_lux: 1.0,
            ground_reflectance: 0.0,
            zenith_per_lux: 1.0,
            ground_illuminance_lux: 0.0,
        }
    }

    /// Sky luminance relative to the zenith along unit `d` (above the horizon).
    pub fn relative(&self, d: DVec3) -> f64 {
        let cos_zenith = d.y.clamp(0.0, 1.0);
        match self.model {
            SkyModel::Uniform => 1.0,
            SkyModel::CieOvercast => (1.0 + 2.0 * cos_zenith) / 3.0,
            SkyModel::CieGeneral { sky_type, .. } => {
                let (a, b, c, dd, e) = CIE_GENERAL_SKIES[(sky_type - 1) as usize];
                let sun = self.sun_direction().unwrap_or(DVec3::Y);
                // Gradation phi(Z) = 1 + a exp(b / cos Z) (1 at the horizon), indicatrix
                // f(chi) = 1 + c (exp(d chi) - exp(d pi / 2)) + e cos^2 chi.
                let gradation = |cos_z: f64| {
                    if cos_z <= 1e-9 {
                        1.0
                    } else {
                        1.0 + a * (b / cos_z).exp()
                    }
                };
                let indicatrix = |chi: f64| {
                    1.0 + c * ((dd * chi).exp() - (dd * PI / 2.0).exp()) + e * chi.cos().powi(2)
                };
                let chi = d.dot(sun).clamp(-1.0, 1.0).acos();
                let sun_zenith = sun.y.clamp(-1.0, 1.0).acos();
                indicatrix(chi) * gradation(cos_zenith) / (indicatrix(sun_zenith) * gradation(1.0))
            }
            SkyModel::Perez {
                epsilon,
                delta,
                sun_altitude_deg,
                ..
            } => {
                let sun = self.sun_direction().unwrap_or(DVec3::Y);
                let z = (90.0 - sun_altitude_deg).to_radians();
                let [a, b, c, dd, e] = perez_coefficients(epsilon, delta, z);
                let lv = |cos_z: f64, gamma: f64| {
                    let gradation = if cos_z <= 1e-9 {
                        1.0
                    } else {
                        1.0 + a * (b / cos_z).exp()
                    };
                    gradation * (1.0 + c * (dd * gamma).exp() + e * gamma.cos().powi(2))
                };
                let gamma = d.dot(sun).clamp(-1.0, 1.0).acos();
                // Relative to the zenith; the model can dip below zero in corners of its
                // parameter space (as Radiance's gendaylit also finds): no negative light.
                (lv(cos_zenith, gamma) / lv(1.0, z)).max(0.0)
            }
        }
    }

    /// Luminance seen along unit direction `d` (pointing away from the scene), cd/m2. Above the
    /// horizon the sky, normalised so that its horizontal illuminance is the stated one; below
    /// it the ground, a Lambertian plane of reflectance `rho_g` lit by the sky (and the sun,
    /// see `with_sun_on_ground`): `rho_g E_ground / pi`.
    pub fn luminance(&self, d: DVec3) -> f64 {
        let e = self.horizontal_illuminance_lux;
        if d.y <= 0.0 {
            return self.ground_reflectance * self.ground_illuminance_lux / PI;
        }
        e * self.zenith_per_lux * self.relative(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// E_h = int L cos(Z) d omega over the dome, on a finer grid than `Sky::new` uses.
    fn horizontal(sky: &Sky) -> f64 {
        dome_integral(|d| sky.luminance(d), 400, 720)
    }

    #[test]
    fn skies_integrate_to_their_horizontal_illuminance() {
        let mut models = vec![SkyModel::Uniform, SkyModel::CieOvercast];
        for sky_type in 1..=15 {
            models.push(SkyModel::CieGeneral {
                sky_type,
                sun_altitude_deg: 35.0,
                sun_azimuth_deg: 200.0,
            });
        }
        for (epsilon, delta) in [
            (1.0, 0.1),
            (1.1, 0.25),
            (1.8, 0.3),
            (3.0, 0.2),
            (5.0, 0.15),
            (8.0, 0.1),
        ] {
            models.push(SkyModel::Perez {
                epsilon,
                delta,
                sun_altitude_deg: 40.0,
                sun_azimuth_deg: 150.0,
            });
        }
        for model in models {
            let sky = Sky::new(model, 10_000.0, 0.2).unwrap();
            let e = horizontal(&sky);
            assert!((e - 10_000.0).abs() < 2e-3 * 10_000.0, "{model:?}: {e}");
        }
        // Overcast: the zenith is three times as bright as the horizon, and Moon and Spencer's
        // normalisation holds in closed form, Lz = 9 E_h / (7 pi).
        let sky = Sky::new(SkyModel::CieOvercast, 1.0, 0.0).unwrap();
        assert!(
            (sky.luminance(DVec3::Y) / sky.luminance(DVec3::new(1.0, 1e-12, 0.0)) - 3.0).abs()
                < 1e-9
        );
        assert!((sky.luminance(DVec3::Y) - 9.0 / (7.0 * PI)).abs() < 1e-4 * 9.0 / (7.0 * PI));
    }

    #[test]
    fn cie_general_skies() {
        let general = |t: u8, alt: f64, az: f64| {
            Sky::new(
                SkyModel::CieGeneral {
                    sky_type: t,
                    sun_altitude_deg: alt,
                    sun_azimuth_deg: az,
                },
                10_000.0,
                0.0,
            )
            .unwrap()
        };
        // Type 5 has a = c = e = 0: the uniform sky.
        let t5 = general(5, 40.0, 120.0);
        for d in [
            DVec3::Y,
            DVec3::new(0.6, 0.8, 0.0),
            DVec3::new(-0.3, 0.2, 0.9).normalize(),
        ] {
            assert!((t5.luminance(d) - 10_000.0 / PI).abs() < 1e-3 * 10_000.0 / PI);
        }
        // Type 1: horizon / zenith = 1 / (1 + 4 exp(-0.7)), whatever the sun.
        let t1 = general(1, 30.0, 0.0);
        let ratio = t1.luminance(DVec3::new(1.0, 1e-9, 0.0)) / t1.luminance(DVec3::Y);
        assert!(
            (ratio - 1.0 / (1.0 + 4.0 * (-0.7f64).exp())).abs() < 1e-6,
            "{ratio}"
        );
        // The sun due east at 45 degrees; a clear sky (type 12) is brightest around it.
        let t12 = general(12, 45.0, 90.0);
        let sun = t12.sun_direction().unwrap();
        assert!(
            sun.x > 0.7 && (sun.y - 45f64.to_radians().sin()).abs() < 1e-12,
            "{sun}"
        );
        let away = DVec3::new(-sun.x, sun.y, -sun.z);
        assert!(t12.luminance(sun) > 5.0 * t12.luminance(away));
        assert!(Sky::new(
            SkyModel::CieGeneral {
                sky_type: 16,
                sun_altitude_deg: 10.0,
                sun_azimuth_deg: 0.0
            },
            1.0,
            0.0
        )
        .is_err());
    }

    #[test]
    fn perez_sky() {
        // Clear (epsilon 8, bin 8): brightest around the sun, darker opposite it.
        let clear = Sky::new(
            SkyModel::Perez {
                epsilon: 8.0,
                delta: 0.12,
                sun_altitude_deg: 40.0,
                sun_azimuth_deg: 90.0,
            },
            15_000.0,
            0.2,
        )
        .unwrap();
        let sun = clear.sun_direction().unwrap();
        let away = DVec3::new(-sun.x, sun.y, -sun.z);
        assert!(clear.luminance(sun) > 5.0 * clear.luminance(away));
        // Overcast (epsilon 1): the zenith is brighter than the horizon, and the sun's side
        // barely differs from the other.
        let overcast = Sky::new(
            SkyModel::Perez {
                epsilon: 1.0,
                delta: 0.2,
                sun_altitude_deg: 40.0,
                sun_azimuth_deg: 90.0,
            },
            15_000.0,
            0.2,
        )
        .unwrap();
        let horizon = overcast.luminance(DVec3::new(0.0, 1e-6, 1.0));
        assert!(overcast.luminance(DVec3::Y) > 1.5 * horizon);
        let (s, a) = (
            overcast.luminance(DVec3::new(0.7, 0.3, 0.0).normalize()),
            overcast.luminance(DVec3::new(-0.7, 0.3, 0.0).normalize()),
        );
        assert!(s / a < 1.5 && s / a > 0.9, "{s} {a}");
    }

    #[test]
    fn perez_components_round_trip() {
        // Irradiance in (W/m2): the illuminances the efficacy models give, fed back as
        // illuminance, must recover the same sky indices.
        let from_w = PerezSky::new(600.0, 120.0, Radiometry::Irradiance, 40.0, 172, 10.0).unwrap();
        assert!(from_w.epsilon > 4.0 && from_w.epsilon < 6.0, "{from_w:?}");
        // Efficacies in the published range (diffuse about 120 lm/W, beam about 100).
        let kd = from_w.diffuse_horizontal_lux / 120.0;
        let kb = from_w.direct_normal_lux / 600.0;
        assert!(
            (100.0..150.0).contains(&kd) && (80.0..120.0).contains(&kb),
            "{kd} {kb}"
        );
        let from_lux = PerezSky::new(
            from_w.direct_normal_lux,
            from_w.diffuse_horizontal_lux,
            Radiometry::Illuminance,
            40.0,
            172,
            10.0,
        )
        .unwrap();
        assert!((from_lux.epsilon - from_w.epsilon).abs() < 1e-3 * from_w.epsilon);
        assert!((from_lux.delta - from_w.delta).abs() < 1e-3 * from_w.delta);
        assert!(PerezSky::new(100.0, 0.0, Radiometry::Irradiance, 40.0, 172, 10.0).is_err());
        assert!(PerezSky::new(100.0, 50.0, Radiometry::Irradiance, 95.0, 172, 10.0).is_err());
    }
}
