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
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct GlareTerm {
    /// The luminaire (its photometry file), or why it has no term.
    pub luminaire: String,
    /// Where it is, metres.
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
    /// Background luminance about the line of sight, cd/m2.
    pub background_cd_m2: f64,
    /// Each luminaire's term.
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
// Long: the background and each luminaire's term (luminance, solid angle, position index) in the order CIE 117 defines them.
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

/// One glare source of a fisheye picture: a connected patch of pixels over the threshold.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GlareSource {
    /// Solid-angle-weighted mean luminance, cd/m2.
    pub luminance_cd_m2: f64,
    /// Its solid angle, sr.
    pub solid_angle_sr: f64,
    /// Its centre's angle from the line of sight, degrees.
    pub angle_deg: f64,
    /// Guth position index at its centre.
    pub position_index: f64,
    /// Pixels in it.
    pub pixels: usize,
}

/// Daylight glare probability of an angular fisheye picture.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Dgp {
    /// Vertical illuminance at the eye (on a plane facing the line of sight), lux.
    pub eye_illuminance_lux: f64,
    /// Luminance above which a pixel belongs to a glare source, cd/m2.
    pub threshold_cd_m2: f64,
    /// Mean luminance over the picture's circle (the task luminance without a task area).
    pub mean_cd_m2: f64,
    /// Each glare source.
    pub sources: Vec<GlareSource>,
    /// Wienold and Christoffersen's DGP, in [0, 1] (values over 1 are clipped).
    pub dgp: f64,
}

/// What makes a pixel glare: a fixed luminance, or a factor on the picture's mean.
#[derive(Debug, Clone, Copy)]
pub enum Threshold {
    /// A luminance, cd/m2.
    Luminance(f64),
    /// A factor on the picture's mean luminance.
    TimesMean(f64),
}

/// The daylight glare probability (Wienold and Christoffersen 2006):
/// `DGP = 5.87e-5 E_v + 9.18e-2 log10(1 + sum L_s^2 omega_s / (E_v^1.87 P_s^2)) + 0.16`, of a
/// `width` x `height` angular fisheye picture (`fov` radians across its inscribed circle, the
/// line of sight at its centre, up at its top; luminance per channel, cd/m2, rows from the
/// top). `E_v` is `sum L cos(theta) omega` over the pixels; the sources are the 4-connected
/// patches of pixels over the threshold, each with its mean luminance, solid angle and the
/// Guth position index at its centre (below the line of sight as its mirror image above it, as
/// for the UGR).
pub fn dgp(width: u32, height: u32, pixels: &[[f32; 3]], fov: f64, threshold: Threshold) -> Dgp {
    let (w, h) = (width as usize, height as usize);
    let seen = seen_pixels(w, h, pixels, fov);
    let mean = seen.sum / seen.omega.max(f64::MIN_POSITIVE);
    let limit = match threshold {
        Threshold::Luminance(v) => v,
        Threshold::TimesMean(k) => k * mean,
    };
    let sources = glare_sources(&seen.pixels, w, h, limit);
    let e_v = seen.eye_illuminance;
    let glare: f64 = sources
        .iter()
        .map(|s| s.luminance_cd_m2.powi(2) * s.solid_angle_sr / s.position_index.powi(2))
        .sum();
    let dgp = if e_v > 0.0 {
        5.87e-5 * e_v + 9.18e-2 * (1.0 + glare / e_v.powf(1.87)).log10() + 0.16
    } else {
        0.0
    };
    Dgp {
        eye_illuminance_lux: e_v,
        threshold_cd_m2: limit,
        mean_cd_m2: mean,
        sources,
        dgp: dgp.min(1.0),
    }
}

/// A fisheye pixel inside the image circle: its view-frame direction (x right, y up, z along
/// the line of sight), its solid angle (the equidistant projection's Jacobian at its
/// centre), sr, and its luminance, cd/m2.
type SeenPixel = Option<(DVec3, f64, f64)>;

/// What the eye sees of a fisheye picture: each pixel, the eye illuminance, and the luminance
/// and solid angle summed over the image circle.
struct Seen {
    pixels: Vec<SeenPixel>,
    eye_illuminance: f64,
    sum: f64,
    omega: f64,
}

/// Each pixel of a `w` x `h` angular fisheye of `fov` radians, as the eye sees it.
fn seen_pixels(w: usize, h: usize, pixels: &[[f32; 3]], fov: f64) -> Seen {
    let aspect = w as f64 / h as f64;
    let mut dir = vec![None; w * h];
    let (mut e_v, mut sum, mut omega_all) = (0.0, 0.0, 0.0);
    for y in 0..h {
        for x in 0..w {
            let sx = (2.0 * (x as f64 + 0.5) / w as f64 - 1.0) * aspect;
            let sy = 1.0 - 2.0 * (y as f64 + 0.5) / h as f64;
            let r = sx.hypot(sy);
            if r > 1.0 {
                continue;
            }
            let theta = r * 0.5 * fov;
            let jac = if r > 0.0 { theta.sin() / r } else { 0.5 * fov };
            let omega = jac * 0.5 * fov * 4.0 * aspect / (w * h) as f64;
            let (c, s) = (theta.cos(), theta.sin());
            let d = if r > 0.0 {
                DVec3::new(s * sx / r, s * sy / r, c)
            } else {
                DVec3::Z
            };
            let p = pixels[y * w + x];
            let l = luminance(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            dir[y * w + x] = Some((d, omega, l));
            if c > 0.0 {
                e_v += l * c * omega;
            }
            sum += l * omega;
            omega_all += omega;
        }
    }
    Seen {
        pixels: dir,
        eye_illuminance: e_v,
        sum,
        omega: omega_all,
    }
}

/// The 4-connected patches of pixels over `limit`, cd/m2, each a glare source.
fn glare_sources(dir: &[SeenPixel], w: usize, h: usize, limit: f64) -> Vec<GlareSource> {
    let mut seen = vec![false; w * h];
    let mut sources = Vec::new();
    for start in 0..w * h {
        if seen[start] || !dir[start].is_some_and(|(_, _, l)| l > limit) {
            continue;
        }
        let (mut stack, mut lw, mut om, mut centre, mut count) =
            (vec![start], 0.0, 0.0, DVec3::ZERO, 0usize);
        seen[start] = true;
        while let Some(k) = stack.pop() {
            let (d, o, l) = dir[k].expect("a glare pixel");
            lw += l * o;
            om += o;
            centre += d * o;
            count += 1;
            let (x, y) = (k % w, k / w);
            let mut near = Vec::with_capacity(4);
            if x > 0 {
                near.push(k - 1);
            }
            if x + 1 < w {
                near.push(k + 1);
            }
            if y > 0 {
                near.push(k - w);
            }
            if y + 1 < h {
                near.push(k + w);
            }
            for n in near {
                if !seen[n] && dir[n].is_some_and(|(_, _, l)| l > limit) {
                    seen[n] = true;
                    stack.push(n);
                }
            }
        }
        let c = centre.normalize_or_zero();
        let sigma = c.z.clamp(-1.0, 1.0).acos().to_degrees();
        let tau = c.x.abs().atan2(c.y.abs()).to_degrees();
        sources.push(GlareSource {
            luminance_cd_m2: lw / om,
            solid_angle_sr: om,
            angle_deg: sigma,
            position_index: guth_position_index(sigma, tau),
            pixels: count,
        });
    }
    sources
}

#[cfg(test)]
mod dgp_tests {
    use super::*;

    #[test]
    // Long: one synthetic fisheye built and checked against the closed form.
    fn one_disc_source_against_the_formula() {
        // A synthetic angular fisheye (180 degrees, 1001 x 1001 px): a uniform background of
        // 100 cd/m2 and a disc of 20,000 cd/m2 and 5 degrees' radius, 20 degrees above the
        // line of sight. Exact: E_v = pi L_b + (L_s - L_b) int_disc cos(theta) d(omega) (the
        // disc's cosine integral by a fine quadrature), omega_s = 2 pi (1 - cos 5 deg), P the
        // Guth index at (20 deg, tau 0); DGP by Wienold and Christoffersen's formula.
        let n = 1001usize;
        let (lb, ls, radius, above) =
            (100.0f64, 20_000.0f64, 5f64.to_radians(), 20f64.to_radians());
        let centre = DVec3::new(0.0, above.sin(), above.cos());
        let mut pixels = vec![[0f32; 3]; n * n];
        for y in 0..n {
            for x in 0..n {
                let sx = 2.0 * (x as f64 + 0.5) / n as f64 - 1.0;
                let sy = 1.0 - 2.0 * (y as f64 + 0.5) / n as f64;
                let r = sx.hypot(sy);
                let theta = r * std::f64::consts::FRAC_PI_2;
                let d = if r > 0.0 {
                    DVec3::new(theta.sin() * sx / r, theta.sin() * sy / r, theta.cos())
                } else {
                    DVec3::Z
                };
                let l = if d.dot(centre) >= radius.cos() {
                    ls
                } else {
                    lb
                };
                pixels[y * n + x] = [l as f32; 3];
            }
        }
        let got = dgp(
            n as u32,
            n as u32,
            &pixels,
            std::f64::consts::PI,
            Threshold::TimesMean(5.0),
        );
        // int over the disc of cos(theta) d(omega), in the disc's own polar frame.
        let (mut cos_integral, steps) = (0.0, 400);
        for i in 0..steps {
            let a = (i as f64 + 0.5) / steps as f64 * radius;
            for j in 0..steps {
                let phi = (j as f64 + 0.5) / steps as f64 * 2.0 * std::f64::consts::PI;
                let (t1, t2) = (DVec3::X, centre.cross(DVec3::X));
                let d = centre * a.cos() + (t1 * phi.cos() + t2 * phi.sin()) * a.sin();
                cos_integral += d.z
                    * a.sin()
                    * (radius / steps as f64)
                    * (2.0 * std::f64::consts::PI / steps as f64);
            }
        }
        let e_v = std::f64::consts::PI * lb + (ls - lb) * cos_integral;
        let omega = 2.0 * std::f64::consts::PI * (1.0 - radius.cos());
        let p = guth_position_index(20.0, 0.0);
        let want = 5.87e-5 * e_v
            + 9.18e-2 * (1.0 + ls * ls * omega / (e_v.powf(1.87) * p * p)).log10()
            + 0.16;
        assert_eq!(got.sources.len(), 1, "{:?}", got.sources);
        let s = &got.sources[0];
        assert!(
            (got.eye_illuminance_lux / e_v - 1.0).abs() < 5e-3,
            "E_v {} against {e_v}",
            got.eye_illuminance_lux
        );
        assert!(
            (s.solid_angle_sr / omega - 1.0).abs() < 0.02,
            "omega {} against {omega}",
            s.solid_angle_sr
        );
        assert!((s.luminance_cd_m2 / ls - 1.0).abs() < 1e-6);
        assert!((s.angle_deg - 20.0).abs() < 0.2, "{}", s.angle_deg);
        assert!(
            (got.dgp - want).abs() < 2e-3,
            "DGP {} against {want}",
            got.dgp
        );
    }
}
