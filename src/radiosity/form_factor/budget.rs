//! Hemisphere rays per element: the base, more for emitters, and in proportion to first-bounce
//! flux for bright elements (power-proportional shooting).

use super::settings::FormFactorSettings;
use crate::math::{luminance, Rgb};
use crate::radiosity::mesh::Mesh;
use std::f64::consts::PI;

/// How many times more hemisphere rays an emissive element casts.
pub const EMITTER_RAY_FACTOR: u32 = 16;

/// Hemisphere rays of every element: `rays_per_element`, `EMITTER_RAY_FACTOR` times that for
/// emitters, and for an element whose first-bounce flux (`first_bounce_power`) is more than
/// twice the mean element's, rays in proportion to it (each then carries at most twice the flux
/// of an average base ray), at most 16 times the base. The rays the power asks for add up to
/// half the base rays at most.
pub fn ray_budget(
    mesh: &Mesh,
    direct_illuminance: &[Rgb],
    settings: &FormFactorSettings,
) -> Vec<u32> {
    let power = first_bounce_power(mesh, direct_illuminance);
    let base = settings.rays_per_element.max(1);
    let total: f64 = power.iter().sum();
    let quantum = 2.0 * total / (base as f64 * power.len().max(1) as f64);
    mesh.elements
        .iter()
        .zip(power)
        .map(|(e, p)| {
            let own = if e.emission.max_element() > 0.0 {
                base * EMITTER_RAY_FACTOR
            } else {
                base
            };
            let by_power = if quantum > 0.0 && p.is_finite() {
                (p / quantum).ceil().min(base as f64 * 16.0) as u32
            } else {
                0
            };
            own.max(by_power)
        })
        .collect()
}

/// Each element's first-bounce flux, lm: what it emits and reflects of its direct light,
/// `A (pi L_em + R E_direct)` (photometric).
pub(super) fn first_bounce_power(mesh: &Mesh, direct_illuminance: &[Rgb]) -> Vec<f64> {
    mesh.elements
        .iter()
        .zip(direct_illuminance)
        .map(|(e, d)| luminance(e.emission * PI + e.reflectance * *d) * e.area_m2)
        .collect()
}
