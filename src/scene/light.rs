//! Punctual light sources from `KHR_lights_punctual`, in world space and photometric units:
//! point and spot lights in candela, directional lights in lux.
//!
//! Emissive surfaces are not here: they are patches of the scene (see `radiosity::direct`).

use crate::math::{DVec3, Rgb};
use crate::scene::photometry::Photometry;
use std::f64::consts::PI;
use std::sync::Arc;

/// A punctual light. Colour times intensity per channel (the glTF convention), so the
/// photometric intensity is `luminance(intensity_cd)`.
#[derive(Debug, Clone)]
pub enum Light {
    /// Isotropic point source at `position`, intensity in cd.
    Point {
        /// Where it is, metres.
        position: DVec3,
        /// Intensity, cd per channel.
        intensity_cd: Rgb,
    },
    /// Spot light: `intensity_cd` inside `inner_cone` (radians from `direction`), falling to
    /// zero at `outer_cone` with the smooth square law `KHR_lights_punctual` recommends.
    Spot {
        /// Where it is, metres.
        position: DVec3,
        /// The cone's axis (unit).
        direction: DVec3,
        /// Intensity on the axis, cd per channel.
        intensity_cd: Rgb,
        /// Full intensity within this angle of the axis, radians.
        inner_cone: f64,
        /// No light beyond this angle, radians.
        outer_cone: f64,
    },
    /// Parallel light travelling along `direction`; `illuminance_lux` on a plane facing it.
    /// `angular_radius` (radians) is the source's half-angle as seen from the scene: 0 for a
    /// glTF directional light, the sun's 0.27 degrees for the sun, which gives shadows their
    /// penumbra.
    Directional {
        /// The way the light travels (unit).
        direction: DVec3,
        /// Illuminance on a plane facing it, lux per channel.
        illuminance_lux: Rgb,
        /// The source's half-angle, radians.
        angular_radius: f64,
    },
    /// A luminaire with measured photometry (`scene::photometry`) at `position`: `nadir`
    /// (unit) is the photometric nadir, gamma 0; `c0` (unit, perpendicular to it) the C0
    /// plane; C angles turn counter-clockwise seen from above (from -nadir). The table's
    /// intensity times `scale` per channel (colour, dimming, maintenance and tilt factors).
    Goniometric {
        /// Where it is, metres.
        position: DVec3,
        /// The photometric nadir, gamma 0 (unit).
        nadir: DVec3,
        /// The C0 plane's direction (unit, perpendicular to `nadir`).
        c0: DVec3,
        /// The candela table.
        photometry: Arc<Photometry>,
        /// What multiplies the table, per channel.
        scale: Rgb,
        /// The light group it switches and dims with, if named.
        group: Option<Arc<str>>,
    },
}

/// Within this many times its luminous opening's largest size, a goniometric light is an area
/// source (`Light::near_field`). The photometrists' five-times rule holds straight below an
/// opening but not at grazing light: a 0.6 m Lambertian square 0.5 m over the floor reads
/// 2.1% low as a point source at 5.6 sizes and 81 degrees from nadir (`tests/luminaires.rs`).
/// At ten sizes the point source is within 1% there too.
pub const NEAR_FIELD: f64 = 10.0;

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
    /// The light dimmed (or brightened) by `factor`: its intensity, illuminance or scale.
    pub fn scale_by(&mut self, factor: f64) {
        match self {
            Light::Point { intensity_cd, .. } | Light::Spot { intensity_cd, .. } => {
                *intensity_cd *= factor
            }
            Light::Directional {
                illuminance_lux, ..
            } => *illuminance_lux *= factor,
            Light::Goniometric { scale, .. } => *scale *= factor,
        }
    }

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
                ..
            } => {
                let to_light = -direction;
                let cos = n.dot(to_light);
                (cos > 0.0).then(|| Arrival {
                    illuminance_lux: illuminance_lux * cos,
                    to_light,
                    distance: f64::INFINITY,
                })
            }
            Light::Goniometric {
                position, scale, ..
            } => {
                let intensity = self.intensity_toward(x - position)?;
                point_arrival(x, n, position, scale, intensity)
            }
        }
    }

    /// A goniometric light's table intensity toward `offset` from it (before `scale`), cd;
    /// `None` for other lights or a zero offset.
    pub fn intensity_toward(&self, offset: DVec3) -> Option<f64> {
        let Light::Goniometric {
            nadir,
            c0,
            ref photometry,
            ..
        } = *self
        else {
            return None;
        };
        let d = offset.try_normalize()?;
        let gamma = d.dot(nadir).clamp(-1.0, 1.0).acos().to_degrees();
        let c90 = c0.cross(nadir);
        let c = d.dot(c90).atan2(d.dot(c0)).to_degrees();
        Some(photometry.intensity(gamma, c))
    }

    /// Near a goniometric light whose file gives a luminous opening (within `NEAR_FIELD` times
    /// its largest size), its light at `x` (unit normal `n`) as from about `count` points
    /// over the opening (a product Gauss-Legendre rule, `m x m` with `m = sqrt(count)` up to
    /// 32; polar for a round opening): the table distributed uniformly over the area, which
    /// is the luminance `I / A_proj` that Radiance's `ies2rad` gives an emitting polygon. What
    /// each point delivers before its shadow test; `None` where the point source stands (far,
    /// no opening, not goniometric).
    pub fn near_field(&self, x: DVec3, n: DVec3, count: u32) -> Option<Vec<Arrival>> {
        let Light::Goniometric {
            position,
            nadir,
            c0,
            ref photometry,
            scale,
            ..
        } = *self
        else {
            return None;
        };
        let [along, across, _] = photometry.opening_m;
        let size = along.abs().max(across.abs());
        if size <= 0.0 || (x - position).length() >= NEAR_FIELD * size {
            return None;
        }
        let c90 = c0.cross(nadir);
        let m = ((count.max(1) as f64).sqrt() as usize).clamp(1, 32);
        let rule = crate::math::gauss_legendre(m);
        let round = along < 0.0 || across < 0.0;
        let mut out = Vec::with_capacity(m * m);
        for &(u, wu) in &rule {
            for (j, &(v, wv)) in rule.iter().enumerate() {
                let (y, w) = if round {
                    // Uniform over the disk: Gauss in r^2, and m equal steps around (the
                    // periodic trapezoid rule).
                    let (r, phi) = (
                        0.5 * size * u.sqrt(),
                        2.0 * PI * (j as f64 + 0.5) / m as f64,
                    );
                    (
                        position + (c0 * phi.cos() + c90 * phi.sin()) * r,
                        wu / m as f64,
                    )
                } else {
                    let y = position + c0 * (along * (u - 0.5)) + c90 * (across * (v - 0.5));
                    (y, wu * wv)
                };
                let Some(i) = self.intensity_toward(x - y) else {
                    continue;
                };
                if let Some(a) = point_arrival(x, n, y, scale, i * w) {
                    out.push(a);
                }
            }
        }
        Some(out)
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
            Light::Goniometric {
                ref photometry,
                scale,
                ..
            } => Some(scale * photometry.flux),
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
