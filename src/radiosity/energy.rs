//! Where the light went: the energy balance of a solved bake, in lumen (photometric `Y` of each
//! RGB flux). Emitted light (emissive patches, point and spot lights, and outside light where
//! the scene takes it in) must equal what surfaces absorb plus what escapes the scene plus what
//! reaches the backs of one-sided surfaces; the relative gap is the bake's energy error.

use crate::math::{hash_offset, luminance, DVec3, Rgb};
use crate::radiosity::direct::DirectLight;
use crate::radiosity::form_factor::FormFactors;
use crate::radiosity::mesh::{Element, Mesh, NONE};
use crate::radiosity::visibility::Visibility;
use crate::scene::light::Light;
use serde::Serialize;
use std::f64::consts::PI;

/// Where the light went, in lumen (photometric `Y` of each RGB flux).
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize)]
pub struct EnergyBalance {
    /// Emissive patches and point/spot lights, plus what the scene takes in of outside light
    /// (sky, ground, sun and glTF directional lights) where it lands.
    pub emitted_lm: f64,
    /// Direct light that arrived on lit faces.
    pub direct_received_lm: f64,
    /// Absorbed, lm.
    pub absorbed_lm: f64,
    /// Reflected, lm.
    pub reflected_lm: f64,
    /// Light that left the scene.
    pub escaped_lm: f64,
    /// Light that reached the back of one-sided surfaces (absorbed there, black).
    pub back_faces_lm: f64,
    /// `|emitted - (absorbed + escaped + back)| / emitted`.
    pub relative_error: f64,
    /// `|emitted - (direct received + direct escaped + direct on backs)| / emitted`: the
    /// consistency of the direct stage alone.
    pub direct_relative_error: f64,
    /// Share of the emitted flux that reached the back of one-sided surfaces.
    pub back_face_share: f64,
}

/// What the energy balance is drawn up from: the mesh with its transport and sources, and
/// each element's light.
#[derive(Clone, Copy)]
pub struct Balance<'a> {
    /// The mesh.
    pub mesh: &'a Mesh,
    /// Its Embree scene.
    pub vis: &'a Visibility,
    /// The sources.
    pub direct: &'a DirectLight,
    /// Point and spot lights, whose flux rays from the light follow.
    pub lights: &'a [Light],
    /// The transport operator, with each element's escaped and back-face shares.
    pub ff: &'a FormFactors,
    /// Element-average direct and inter-reflected illuminance, lux per channel.
    pub direct_illuminance: &'a [Rgb],
    /// Element-average inter-reflected illuminance, lux per channel.
    pub indirect_illuminance: &'a [Rgb],
    /// Reflected radiance per element, cd/m2 per channel (the solution).
    pub reflected: &'a [Rgb],
    /// Light from outside (sky, ground, sun) per element, lux per channel.
    pub external: &'a [Rgb],
}

/// Where the light went. Flux leaving element `i` is `pi A_i L_i`; the share of it that no
/// element receives, `1 - sum_j F_ij`, is split into "escaped" and "back faces" as the
/// element's rays found them. Punctual lights' escape is estimated by rays from the light.
///
/// Light from outside (sky, ground, sun: `Balance::external` per element) counts as emitted where the
/// scene takes it in. A glazing element of transmission `t` passes the share `t` of what
/// reaches it: of outside light that share is counted where it lands inside, and of inside
/// light it leaves the scene (escaped).
// Long: one pass over the elements whose terms (escaped, back faces, absorbed, received) share each element's light.
pub fn energy_balance(
    b: &Balance,
    transmission_of: &(dyn Fn(&Element) -> f64 + Sync),
) -> (EnergyBalance, u64) {
    let Balance {
        mesh,
        vis,
        direct,
        lights,
        ff,
        direct_illuminance,
        indirect_illuminance,
        reflected,
        external,
    } = *b;
    let mut rays = 0u64;
    let mut emitted = luminance(direct.emitter_flux());
    let (mut direct_escaped, mut direct_back) = (0.0, 0.0);
    let (mut escaped, mut back) = (0.0, 0.0);
    let (mut received, mut absorbed, mut reflected_lm) = (0.0, 0.0, 0.0);
    let row_sums = ff.transport.row_sums();
    for (i, e) in mesh.elements.iter().enumerate() {
        let row_sum = row_sums[i];
        let loss = (1.0 - row_sum).max(0.0);
        let (esc, bk) = (ff.escape[i] as f64, ff.back[i] as f64);
        let (esc_share, back_share) = if esc + bk > 0.0 {
            (esc / (esc + bk), bk / (esc + bk))
        } else {
            (1.0, 0.0)
        };
        let emitted_here = PI * e.area_m2 * luminance(e.emission);
        direct_escaped += emitted_here * loss * esc_share;
        direct_back += emitted_here * loss * back_share;
        let reflected_here = PI * e.area_m2 * luminance(reflected[i]);
        escaped += reflected_here * loss * esc_share;
        back += reflected_here * loss * back_share;
        let t = transmission_of(e);
        let outside = luminance(external[i]);
        let e_rgb = direct_illuminance[i] + indirect_illuminance[i];
        let e_total = luminance(e_rgb);
        let inside_direct = luminance(direct_illuminance[i]) - outside;
        emitted += e.area_m2 * (1.0 - t) * outside;
        received += e.area_m2 * ((1.0 - t) * outside + inside_direct);
        escaped += e.area_m2 * t * (e_total - outside);
        let kept = (Rgb::splat(1.0 - t) - e.reflectance).max(Rgb::ZERO);
        absorbed += e.area_m2 * luminance(kept * e_rgb);
        reflected_lm += e.area_m2 * luminance(e.reflectance * e_rgb);
    }
    // Point and spot lights: their flux, and the share of it rays from the light lose.
    for light in lights {
        let Some(flux) = light.emitted_flux() else {
            continue;
        };
        let flux = luminance(flux);
        emitted += flux;
        let (esc_share, back_share, r) = punctual_losses(mesh, vis, light);
        rays += r;
        direct_escaped += flux * esc_share;
        direct_back += flux * back_share;
    }
    let lost = escaped + back + direct_escaped + direct_back;
    let relative = |x: f64| if emitted > 0.0 { x / emitted } else { 0.0 };
    (
        EnergyBalance {
            emitted_lm: emitted,
            direct_received_lm: received,
            absorbed_lm: absorbed,
            reflected_lm,
            escaped_lm: escaped + direct_escaped,
            back_faces_lm: back + direct_back,
            relative_error: relative((emitted - absorbed - lost).abs()),
            direct_relative_error: relative(
                (emitted - received - direct_escaped - direct_back).abs(),
            ),
            back_face_share: relative(back + direct_back),
        },
        rays,
    )
}

/// Share of a point or spot light's flux that leaves the scene, and that reaches the back of
/// one-sided surfaces, from rays distributed like the light's intensity.
fn punctual_losses(mesh: &Mesh, vis: &Visibility, light: &Light) -> (f64, f64, u64) {
    let (position, spot) = match *light {
        Light::Point { position, .. } => (position, None),
        Light::Spot {
            position,
            direction,
            inner_cone,
            outer_cone,
            ..
        } => (position, Some((direction, inner_cone, outer_cone))),
        Light::Goniometric { position, .. } => (position, None),
        Light::Directional { .. } => return (0.0, 0.0, 0),
    };
    let count = 65_536u32;
    let rotation = hash_offset(0xFEED);
    let (mut total, mut escaped, mut back) = (0.0, 0.0, 0.0);
    for k in 0..count {
        let (a, b) = crate::math::r2_point(k, rotation);
        // Uniform direction on the sphere (Archimedes: z uniform in [-1, 1]).
        let z = 1.0 - 2.0 * a;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * b;
        let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
        let weight = match spot {
            Some((axis, inner, outer)) => {
                crate::scene::light::spot_falloff(d.dot(axis), inner, outer)
            }
            None => light.intensity_toward(d).unwrap_or(1.0),
        };
        if weight <= 0.0 {
            continue;
        }
        total += weight;
        match vis.intersect(position, d) {
            None => escaped += weight,
            Some(hit) => {
                if mesh.face_seen(hit.triangle, d) == NONE {
                    back += weight;
                }
            }
        }
    }
    if total > 0.0 {
        (escaped / total, back / total, count as u64)
    } else {
        (0.0, 0.0, count as u64)
    }
}
