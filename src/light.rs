//! Punctual light sources from `KHR_lights_punctual`, in world space and photometric units:
//! point and spot lights in candela, directional lights in lux.
//!
//! Emissive surfaces are not here: they are patches of the scene (see `direct.rs`).

use crate::math::{DVec3, Rgb};
use std::f64::consts::PI;

/// A punctual light. Colour times intensity per channel (the glTF convention), so the
/// photometric intensity is `luminance(intensity_cd)`.
#[derive(Debug, Clone)]
pub enum Light {
    /// Isotropic point source at `position`, intensity in cd.
    Point { position: DVec3, intensity_cd: Rgb },
    /// Spot light: `intensity_cd` inside `inner_cone` (radians from `direction`), falling to
    /// zero at `outer_cone` with the smooth square law `KHR_lights_punctual` recommends.
    Spot {
        position: DVec3,
        direction: DVec3,
        intensity_cd: Rgb,
        inner_cone: f64,
        outer_cone: f64,
    },
    /// Parallel light travelling along `direction`; `illuminance_lux` on a plane facing it.
    Directional {
        direction: DVec3,
        illuminance_lux: Rgb,
    },
}

/// Which sky luminance distribution.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SkyModel {
    /// The same luminance in every direction.
    Uniform,
    /// The traditional CIE overcast sky (Moon and Spencer 1942): `L = Lz (1 + 2 cos Z) / 3`.
    CieOvercast,
    /// One of the 15 CIE standard general skies (ISO 15469 / CIE S 011), relative to a sun at
    /// `sun_altitude_deg` above the horizon and `sun_azimuth_deg` from north toward east.
    /// Model frame: +Y up, north -Z, east +X. The sky only: the sun's beam is not included.
    CieGeneral {
        sky_type: u8,
        sun_altitude_deg: f64,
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

/// A sky dome around the scene (+Y up) and the ground below the horizon, scaled to a given
/// unobstructed horizontal illuminance. It lights the interior through openings in the
/// geometry: every ray that leaves the scene sees it.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Sky {
    pub model: SkyModel,
    /// Unobstructed horizontal illuminance from the sky, lux.
    pub horizontal_illuminance_lux: f64,
    /// Reflectance of the ground below the horizon (lit by the sky alone).
    pub ground_reflectance: f64,
    /// Zenith luminance per lux of horizontal illuminance, 1/sr.
    zenith_per_lux: f64,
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
        if let SkyModel::CieGeneral {
            sky_type,
            sun_altitude_deg,
            ..
        } = model
        {
            if !(1..=15).contains(&sky_type) {
                return Err(format!(
                    "CIE general sky type must be 1 to 15, got {sky_type}"
                ));
            }
            if !(0.0..=90.0).contains(&sun_altitude_deg) {
                return Err(format!(
                    "sun altitude must be 0 to 90 degrees, got {sun_altitude_deg}"
                ));
            }
        }
        let mut sky = Sky {
            model,
            horizontal_illuminance_lux,
            ground_reflectance,
            zenith_per_lux: 1.0,
        };
        // E_h = Lz int relative(Z, chi) cos Z d omega.
        let e = dome_integral(|d| sky.relative(d), 180, 360);
        sky.zenith_per_lux = 1.0 / e;
        Ok(sky)
    }

    /// Unit direction toward the sun of a general sky (model frame), if it has one.
    pub fn sun_direction(&self) -> Option<DVec3> {
        match self.model {
            SkyModel::CieGeneral {
                sun_altitude_deg,
                sun_azimuth_deg,
                ..
            } => {
                let (h, a) = (sun_altitude_deg.to_radians(), sun_azimuth_deg.to_radians());
                Some(DVec3::new(a.sin() * h.cos(), h.sin(), -a.cos() * h.cos()))
            }
            _ => None,
        }
    }

    /// Sky luminance relative to the zenith along unit `d` (above the horizon).
    fn relative(&self, d: DVec3) -> f64 {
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
        }
    }

    /// Luminance seen along unit direction `d` (pointing away from the scene), cd/m2. Above the
    /// horizon the sky, normalised so that its horizontal illuminance is the stated one; below
    /// it the ground, a Lambertian plane of reflectance `rho_g` lit by that illuminance:
    /// `rho_g E_h / pi`.
    pub fn luminance(&self, d: DVec3) -> f64 {
        let e = self.horizontal_illuminance_lux;
        if d.y <= 0.0 {
            return self.ground_reflectance * e / PI;
        }
        e * self.zenith_per_lux * self.relative(d)
    }
}

/// What a light delivers to a receiving point before the shadow test.
pub struct Arrival {
    /// Illuminance on the receiver if unoccluded, lux.
    pub illuminance_lux: Rgb,
    /// Unit direction from the receiver toward the light.
    pub to_light: DVec3,
    /// Distance to the light, metres (infinite for directional lights).
    pub distance: f64,
}

impl Light {
    /// Unoccluded illuminance at `x` on a surface with unit normal `n` (inverse-square law and
    /// Lambert's cosine law), or `None` when the light cannot reach that side.
    pub fn arrival(&self, x: DVec3, n: DVec3) -> Option<Arrival> {
        match *self {
            Light::Point {
                position,
                intensity_cd,
            } => point_arrival(x, n, position, intensity_cd, 1.0),
            Light::Spot {
                position,
                direction,
                intensity_cd,
                inner_cone,
                outer_cone,
            } => {
                let d = (x - position).normalize_or_zero();
                let falloff = spot_falloff(d.dot(direction), inner_cone, outer_cone);
                if falloff <= 0.0 {
                    return None;
                }
                point_arrival(x, n, position, intensity_cd, falloff)
            }
            Light::Directional {
                direction,
                illuminance_lux,
            } => {
                let to_light = -direction;
                let cos = n.dot(to_light);
                (cos > 0.0).then(|| Arrival {
                    illuminance_lux: illuminance_lux * cos,
                    to_light,
                    distance: f64::INFINITY,
                })
            }
        }
    }

    /// Luminous flux the light emits into all directions, lm per channel (directional lights
    /// have none of their own: `None`).
    pub fn emitted_flux(&self) -> Option<Rgb> {
        match *self {
            Light::Point { intensity_cd, .. } => Some(intensity_cd * 4.0 * PI),
            Light::Spot {
                intensity_cd,
                inner_cone,
                outer_cone,
                ..
            } => {
                // Phi = 2 pi I int_0^pi f(theta) sin(theta) dtheta, by the midpoint rule in cos.
                let steps = 4096;
                let mut sum = 0.0;
                for k in 0..steps {
                    let cos = 1.0 - 2.0 * (k as f64 + 0.5) / steps as f64;
                    sum += spot_falloff(cos, inner_cone, outer_cone);
                }
                Some(intensity_cd * 2.0 * PI * sum * 2.0 / steps as f64)
            }
            Light::Directional { .. } => None,
        }
    }
}

fn point_arrival(
    x: DVec3,
    n: DVec3,
    position: DVec3,
    intensity_cd: Rgb,
    falloff: f64,
) -> Option<Arrival> {
    let offset = position - x;
    let distance2 = offset.length_squared();
    if distance2 <= 0.0 {
        return None;
    }
    let distance = distance2.sqrt();
    let to_light = offset / distance;
    let cos = n.dot(to_light);
    (cos > 0.0).then(|| Arrival {
        // E = I cos(theta) / r^2
        illuminance_lux: intensity_cd * (falloff * cos / distance2),
        to_light,
        distance,
    })
}

/// Angular falloff of a `KHR_lights_punctual` spot light at `cos_angle` from its axis: 1 inside
/// the inner cone, 0 outside the outer, and the spec's squared linear ramp in cosine between.
pub fn spot_falloff(cos_angle: f64, inner_cone: f64, outer_cone: f64) -> f64 {
    let (cos_outer, cos_inner) = (outer_cone.cos(), inner_cone.cos());
    if cos_angle >= cos_inner {
        return 1.0;
    }
    if cos_angle <= cos_outer {
        return 0.0;
    }
    let t = (cos_angle - cos_outer) / (cos_inner - cos_outer).max(1e-12);
    t * t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_inverse_square() {
        let light = Light::Point {
            position: DVec3::new(0.0, 2.0, 0.0),
            intensity_cd: Rgb::splat(100.0),
        };
        let a = light.arrival(DVec3::ZERO, DVec3::Y).unwrap();
        assert!((a.illuminance_lux.x - 25.0).abs() < 1e-12);
        assert!(light.arrival(DVec3::ZERO, -DVec3::Y).is_none());
        assert!((light.emitted_flux().unwrap().x - 400.0 * PI).abs() < 1e-9);
    }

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
    fn spot_flux_of_a_hard_cone() {
        // inner == outer: a hard cone of half-angle a has Phi = 2 pi I (1 - cos a).
        let a: f64 = 0.5;
        let light = Light::Spot {
            position: DVec3::ZERO,
            direction: -DVec3::Y,
            intensity_cd: Rgb::ONE,
            inner_cone: a,
            outer_cone: a,
        };
        let phi = light.emitted_flux().unwrap().x;
        assert!((phi - 2.0 * PI * (1.0 - a.cos())).abs() < 2e-3, "{phi}");
    }
}
