//! Discomfort glare from luminaires: the Unified Glare Rating (CIE 117-1995) at an observer,
//!
//! `UGR = 8 log10(0.25 / L_b * sum(L^2 omega / p^2))`,
//!
//! with, for each luminaire the observer sees unblocked in front of it: `L` its luminance toward
//! the eye (its intensity toward the eye over its luminous area projected that way), `omega`
//! that area's solid angle at the eye, and `p` the Guth position index. `L_b` is the background
//! luminance, the indirect illuminance at the eye over pi: here the mean of the bake's
//! luminance over cosine-distributed rays around the line of sight (the luminaires themselves
//! are points, not geometry, so every ray sees the room).

use crate::math::{cosine_direction, luminance, r2_point, DVec3};
use crate::radiosity::visibility::Visibility;
use crate::render::RenderScene;
use crate::scene::light::Light;

/// One luminaire's part of the rating.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GlareTerm {
    /// The luminaire (its photometry file), or why it has no term.
    pub luminaire: String,
    pub position_m: [f64; 3],
    /// Luminance toward the eye, cd/m2.
    pub luminance_cd_m2: f64,
    /// Solid angle at the eye, sr.
    pub solid_angle_sr: f64,
    /// Guth position index.
    pub position_index: f64,
    /// `L^2 omega / p^2`.
    pub term: f64,
    /// Why the luminaire adds nothing (behind the observer, blocked, no luminous area), if so.
    pub left_out: Option<String>,
}

/// The rating at one observer.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Ugr {
    pub background_cd_m2: f64,
    pub terms: Vec<GlareTerm>,
    /// `None` when no luminaire adds a term (no glare from luminaires).
    pub ugr: Option<f64>,
}

/// The Guth position index of a source at `sigma_deg` from the line of sight, in the plane
/// at `tau_deg` from the vertical through it (the Luckiesh-Guth data as fitted in CIE 117 and
/// used by Radiance's `evalglare`).
pub fn guth_position_index(sigma_deg: f64, tau_deg: f64) -> f64 {
    let (s, t) = (sigma_deg, tau_deg);
    ((35.2 - 0.31889 * t - 1.22 * (-2.0 * t / 9.0).exp()) * 1e-3 * s
        + (21.0 + 0.26667 * t - 0.002963 * t * t) * 1e-5 * s * s)
        .exp()
}

/// The projected luminous area of a goniometric light toward unit `toward` (from the
/// luminaire), m2: its opening's bottom and, with a height, its sides.
fn projected_area(light: &Light, toward: DVec3) -> f64 {
    let Light::Goniometric {
        nadir,
        c0,
        ref photometry,
        ..
    } = *light
    else {
        return 0.0;
    };
    let [along, across, height] = photometry.opening_m;
    let c90 = c0.cross(nadir);
    if along < 0.0 || across < 0.0 {
        let d = along.abs().max(across.abs());
        let bottom = std::f64::consts::PI * d * d / 4.0 * toward.dot(nadir).max(0.0);
        // A cylinder's side seen across: diameter times height times the sine.
        let side = d * height.abs() * (1.0 - toward.dot(nadir).powi(2)).max(0.0).sqrt();
        return bottom + side;
    }
    along * across * toward.dot(nadir).max(0.0)
        + across * height.abs() * toward.dot(c0).abs()
        + along * height.abs() * toward.dot(c90).abs()
}

/// The UGR at `eye` looking along unit `view` with `up` (world up, made perpendicular), from
/// the goniometric lights of `scene`; `rays` for the background.
pub fn ugr(
    scene: &RenderScene,
    vis: &Visibility,
    eye: DVec3,
    view: DVec3,
    up: DVec3,
    rays: u32,
) -> Ugr {
    let view = view.normalize();
    let up = (up - view * up.dot(view)).normalize();
    let right = view.cross(up);
    // Background: the mean luminance over cosine-weighted rays about the line of sight.
    let (mut sum, mut count) = (0.0, 0u32);
    for k in 0..rays.max(1) {
        let (a, b) = r2_point(k, (0.5, 0.5));
        let d = cosine_direction(view, a, b);
        count += 1;
        if let Some(hit) = vis.intersect(eye, d) {
            let t = hit.triangle as usize;
            let l = scene.luminance[t];
            let w = 1.0 - hit.u - hit.v;
            sum += luminance(l[0] * w + l[1] * hit.u + l[2] * hit.v);
        }
    }
    let background = sum / count as f64;
    let mut terms = Vec::new();
    for light in &scene.lights {
        let Light::Goniometric {
            position,
            ref photometry,
            scale,
            ..
        } = *light
        else {
            continue;
        };
        let mut term = GlareTerm {
            luminaire: photometry.file.display().to_string(),
            position_m: position.to_array(),
            luminance_cd_m2: 0.0,
            solid_angle_sr: 0.0,
            position_index: 0.0,
            term: 0.0,
            left_out: None,
        };
        let offset = position - eye;
        let distance = offset.length();
        let s = offset / distance;
        let forward = s.dot(view);
        let area = projected_area(light, -s);
        term.left_out = if forward <= 0.0 {
            Some("behind the observer".into())
        } else if area <= 0.0 {
            Some("no luminous area toward the eye (the file gives no opening)".into())
        } else if vis.occluded(eye, position) {
            Some("hidden from the eye".into())
        } else {
            None
        };
        if term.left_out.is_none() {
            let intensity = light.intensity_toward(-offset).unwrap_or(0.0) * luminance(scale);
            term.luminance_cd_m2 = intensity / area;
            term.solid_angle_sr = area / (distance * distance);
            let sigma = forward.clamp(-1.0, 1.0).acos().to_degrees();
            // The plane through the line of sight and the source, from the vertical; sources
            // below the line of sight are taken as their mirror image above it.
            let (h, t) = (s.dot(up).abs(), s.dot(right).abs());
            let tau = t.atan2(h).to_degrees();
            term.position_index = guth_position_index(sigma, tau);
            term.term =
                term.luminance_cd_m2.powi(2) * term.solid_angle_sr / term.position_index.powi(2);
        }
        terms.push(term);
    }
    let total: f64 = terms.iter().map(|t| t.term).sum();
    let ugr = (total > 0.0 && background > 0.0).then(|| 8.0 * (0.25 / background * total).log10());
    Ugr {
        background_cd_m2: background,
        terms,
        ugr,
    }
}
