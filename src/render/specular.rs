//! The ray-traced pass of the renderer, after the seed's recursive ray tracing: at a surface
//! that is metallic, glossy or transparent, follow the ideal reflection (and refraction by
//! Snell's law, `v_t = (eta_r cos(th_e) - cos(th_t)) n - eta_r v_e`, with total internal
//! reflection past the critical angle), weighted by Fresnel's equations; sample the glossy lobe
//! for rough surfaces; cast shadow feelers toward punctual lights for highlights. Every diffuse
//! contribution comes from the bake. A recursion limit and a weight threshold end each path.

use super::{RenderScene, Surface};
use crate::daylight::glazing::fresnel_dielectric;
use crate::math::{hash_offset, tangent_frame, DVec3, Rgb};
use crate::radiosity::visibility::Visibility;
use crate::scene::light::Light;
use std::f64::consts::PI;

/// What one camera sample sees.
pub struct Sample {
    /// Luminance reaching the camera, cd/m2.
    pub luminance: Rgb,
    /// Illuminance on the first surface seen, lux.
    pub illuminance: f64,
    /// Distance to the first surface seen, metres.
    pub depth: f64,
}

/// Ray counts.
#[derive(Debug, Default, Clone, Copy)]
pub struct Counts {
    /// Rays from the camera.
    pub primary: u64,
    /// Reflected and refracted rays.
    pub secondary: u64,
    /// Shadow feelers toward the punctual lights.
    pub shadow: u64,
}

impl Counts {
    /// Add `o`'s counts to these.
    pub fn add(&mut self, o: &Counts) {
        self.primary += o.primary;
        self.secondary += o.secondary;
        self.shadow += o.shadow;
    }
}

/// Refracted direction by the seed's formula, for unit `v_e` pointing from the surface toward
/// the viewer, unit `n` on the viewer's side and `eta_r = n_e / n_t`; `None` under total
/// internal reflection.
pub fn refract(v_e: DVec3, n: DVec3, eta_r: f64) -> Option<DVec3> {
    let cos_e = n.dot(v_e);
    let sin_t2 = eta_r * eta_r * (1.0 - cos_e * cos_e);
    if sin_t2 > 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    Some(((eta_r * cos_e - cos_t) * n - eta_r * v_e).normalize())
}

/// Mirror direction of `d` (travelling toward the surface) about `n`.
#[inline]
pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - 2.0 * d.dot(n) * n
}

/// Phong-lobe exponent matching a GGX-style roughness (`alpha = roughness^2`, Walter et al. 2007:
/// `n = 2 / alpha^2 - 2`).
fn phong_exponent(roughness: f64) -> f64 {
    let alpha = (roughness * roughness).max(1e-4);
    (2.0 / (alpha * alpha) - 2.0).max(1.0)
}

/// The specular pass over a baked scene: mirror, glossy and glass paths on top of the bake's diffuse light.
pub struct Tracer<'a> {
    /// The baked scene.
    pub scene: &'a RenderScene,
    /// Its Embree scene.
    pub vis: &'a Visibility,
    /// Recursion limit.
    pub max_depth: u32,
    /// A path whose weight falls below this is not followed further.
    pub threshold: f64,
}

impl Tracer<'_> {
    /// The camera ray: what it sees, its first surface's illuminance and distance.
    pub fn primary(
        &self,
        origin: DVec3,
        direction: DVec3,
        specular: bool,
        key: u64,
        counts: &mut Counts,
    ) -> Sample {
        let Some(hit) = self.vis.intersect(origin, direction) else {
            return Sample {
                luminance: self.scene.background(direction),
                illuminance: 0.0,
                depth: f64::INFINITY,
            };
        };
        let (t, u, v) = self.resolve(
            hit.triangle as usize,
            origin + direction * hit.distance,
            direction,
            hit.u,
            hit.v,
        );
        let illuminance = t
            .map(|t| self.interpolate_illuminance(t, u, v))
            .unwrap_or(0.0);
        let luminance = if specular {
            self.shade(
                origin,
                direction,
                Some(hit),
                Branch {
                    depth: 0,
                    weight: 1.0,
                    key,
                },
                counts,
            )
        } else {
            t.map(|t| self.interpolate(t, u, v)).unwrap_or(Rgb::ZERO)
        };
        Sample {
            luminance,
            illuminance,
            depth: hit.distance,
        }
    }

    /// The hit triangle when the ray meets its baked (front) side; `None` for the back of a
    /// one-sided surface, which is black.
    fn resolve(
        &self,
        t: usize,
        _p: DVec3,
        direction: DVec3,
        u: f64,
        v: f64,
    ) -> (Option<usize>, f64, f64) {
        if self.scene.normals[t].dot(direction) < 0.0 {
            (Some(t), u, v)
        } else {
            (None, u, v)
        }
    }

    fn interpolate(&self, t: usize, u: f64, v: f64) -> Rgb {
        let l = &self.scene.luminance[t];
        l[0] * (1.0 - u - v) + l[1] * u + l[2] * v
    }

    fn interpolate_illuminance(&self, t: usize, u: f64, v: f64) -> f64 {
        let e = &self.scene.illuminance[t];
        e[0] * (1.0 - u - v) + e[1] * u + e[2] * v
    }

    /// Radiance along the ray, with the specular pass.
    fn shade(
        &self,
        origin: DVec3,
        direction: DVec3,
        known: Option<crate::radiosity::visibility::Hit>,
        branch: Branch,
        counts: &mut Counts,
    ) -> Rgb {
        let Branch { depth, weight, key } = branch;
        let hit = match known {
            Some(h) => h,
            None => {
                counts.secondary += 1;
                match self.vis.intersect(origin, direction) {
                    Some(h) => h,
                    None => return self.scene.background(direction),
                }
            }
        };
        let p = origin + direction * hit.distance;
        let t_hit = hit.triangle as usize;
        let surface = &self.scene.surfaces[self.scene.surface_of[t_hit] as usize];
        let geometric = self.scene.normals[t_hit];
        let entering = geometric.dot(direction) < 0.0;
        let (t, u, v) = self.resolve(t_hit, p, direction, hit.u, hit.v);
        let diffuse = t.map(|t| self.interpolate(t, u, v)).unwrap_or(Rgb::ZERO);
        if !surface.is_specular() || depth >= self.max_depth || weight < self.threshold {
            return diffuse;
        }
        // Normal on the viewer's side, and the view vector of the seed (toward the viewer).
        let n = if entering { geometric } else { -geometric };
        let v_e = -direction;
        let at = SpecularHit {
            p,
            n,
            direction,
            v_e,
            cos_e: n.dot(v_e).max(0.0),
            entering,
            diffuse,
            depth,
            weight,
            key,
        };
        if surface.transmission > 0.0 {
            self.glass(&at, surface, counts)
        } else {
            self.opaque(&at, surface, counts)
        }
    }

    /// Glass: Fresnel-weighted reflection and refraction (Snell's law; none past the critical
    /// angle), outside-in when the ray meets the front of a closed (one-sided) surface; a
    /// double-sided sheet is thin (no offset, no bending).
    fn glass(&self, at: &SpecularHit, surface: &Surface, counts: &mut Counts) -> Rgb {
        let (p, n, direction) = (at.p, at.n, at.direction);
        let ior = surface.ior.max(1.0);
        let eta_r = if surface.double_sided || at.entering {
            1.0 / ior
        } else {
            ior
        };
        let fresnel = if surface.double_sided {
            fresnel_dielectric(at.cos_e, 1.0 / ior)
        } else {
            fresnel_dielectric(at.cos_e, eta_r)
        };
        let reflected_dir = reflect(direction, n);
        let reflected = self.shade(
            self.vis.offset(p, n),
            reflected_dir,
            None,
            at.next(fresnel),
            counts,
        );
        let transmitted_dir = if surface.double_sided {
            Some(direction) // a thin sheet: no offset, no bending
        } else {
            refract(at.v_e, n, eta_r)
        };
        let transmitted = match transmitted_dir {
            Some(d) => {
                let tint = surface.base_color * surface.transmission;
                tint * self.shade(
                    self.vis.offset(p, -n),
                    d,
                    None,
                    at.next(1.0 - fresnel),
                    counts,
                )
            }
            None => Rgb::ZERO, // total internal reflection: all of it is in `fresnel`
        };
        at.diffuse * (1.0 - fresnel) + reflected * fresnel + transmitted * (1.0 - fresnel)
    }

    /// Opaque: a metal reflects with its base colour (Schlick's F0), a dielectric coat with its
    /// Fresnel reflectance (ior, specular factor); the bake supplies the diffuse part. Rough
    /// surfaces sample their glossy lobe and add the punctual lights' highlights.
    fn opaque(&self, at: &SpecularHit, surface: &Surface, counts: &mut Counts) -> Rgb {
        let (p, n, direction, cos_e) = (at.p, at.n, at.direction, at.cos_e);
        let f_dielectric = fresnel_dielectric(cos_e, 1.0 / surface.ior.max(1.0))
            * surface.specular.clamp(0.0, 1.0);
        let schlick = |f0: Rgb| f0 + (Rgb::ONE - f0) * (1.0 - cos_e).powi(5);
        let f = schlick(surface.base_color) * surface.metallic
            + Rgb::splat(f_dielectric * (1.0 - surface.metallic));
        let f_weight = f.max_element();
        let mirror = reflect(direction, n);
        let lobe_dir = if surface.roughness < 0.02 {
            mirror
        } else {
            // Sample the glossy lobe around the mirror direction (cos^n lobe); below the surface
            // it folds back to the mirror direction.
            let exponent = phong_exponent(surface.roughness);
            let (a, b) = hash_offset(
                at.key.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (at.depth as u64) << 56 ^ 1,
            );
            let cos_t = a.powf(1.0 / (exponent + 1.0));
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let phi = 2.0 * PI * b;
            let (tx, ty) = tangent_frame(mirror);
            let d =
                (tx * (sin_t * phi.cos()) + ty * (sin_t * phi.sin()) + mirror * cos_t).normalize();
            if d.dot(n) > 0.0 {
                d
            } else {
                mirror
            }
        };
        let reflected = self.shade(
            self.vis.offset(p, n),
            lobe_dir,
            None,
            at.next(f_weight),
            counts,
        );
        let highlight = if surface.roughness >= 0.02 {
            self.highlight(at, phong_exponent(surface.roughness), f, counts)
        } else {
            Rgb::ZERO
        };
        at.diffuse * (Rgb::ONE - f).max(Rgb::ZERO) + reflected * f + highlight
    }

    /// Shadow feelers toward the punctual lights: a normalised Blinn-Phong highlight of
    /// `exponent`, weighted by the Fresnel reflectance `f`.
    fn highlight(&self, at: &SpecularHit, exponent: f64, f: Rgb, counts: &mut Counts) -> Rgb {
        let (p, n) = (at.p, at.n);
        let mut highlight = Rgb::ZERO;
        for light in &self.scene.lights {
            let Some(arrival) = light.arrival(p, n) else {
                continue;
            };
            counts.shadow += 1;
            let origin = self.vis.offset(p, n);
            let blocked = match light {
                Light::Directional { .. } => {
                    self.vis
                        .occluded_ray(origin, arrival.to_light, f64::INFINITY)
                }
                _ => self
                    .vis
                    .occluded(origin, p + arrival.to_light * arrival.distance),
            };
            if blocked {
                continue;
            }
            let half = (arrival.to_light + at.v_e).normalize_or_zero();
            let brdf = (exponent + 2.0) / (2.0 * PI) * n.dot(half).max(0.0).powf(exponent);
            highlight += arrival.illuminance_lux * f * brdf;
        }
        highlight
    }
}

/// Where a ray meets a specular surface, and what it carries there.
struct SpecularHit {
    p: DVec3,
    /// Geometric normal on the viewer's side.
    n: DVec3,
    direction: DVec3,
    /// Toward the viewer (the seed's `v_e`).
    v_e: DVec3,
    cos_e: f64,
    /// The ray meets the surface's front.
    entering: bool,
    /// The bake's radiance there.
    diffuse: Rgb,
    depth: u32,
    weight: f64,
    key: u64,
}

impl SpecularHit {
    /// The branch a secondary ray from here continues, carrying `share` of this one's weight.
    fn next(&self, share: f64) -> Branch {
        Branch {
            depth: self.depth + 1,
            weight: self.weight * share,
            key: self.key,
        }
    }
}

/// Where a path is: its bounces so far, its weight in the pixel, and the key its random
/// numbers are drawn from.
#[derive(Clone, Copy)]
struct Branch {
    depth: u32,
    weight: f64,
    key: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snell_law_holds() {
        // 30 degrees in air into glass (1.5): sin(t) = sin(30) / 1.5.
        let th = 30f64.to_radians();
        let v_e = DVec3::new(-th.sin(), th.cos(), 0.0);
        let t = refract(v_e, DVec3::Y, 1.0 / 1.5).unwrap();
        let sin_t = t.x.abs();
        assert!((sin_t - th.sin() / 1.5).abs() < 1e-12);
        assert!(
            t.y < 0.0 && t.x > 0.0,
            "bends forward into the surface: {t}"
        );
    }
}
