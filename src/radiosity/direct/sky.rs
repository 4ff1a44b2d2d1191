//! Sky and ground light through openings and glazing portals, by multiple importance sampling,
//! and the sky's coefficients per Tregenza patch.

use super::light::{At, DirectLight, DirectSample};
use crate::daylight::sky::Sky;
use crate::math::{barycentric_point, hash_offset, r2_point, triangle_sample, DVec3, Rgb};
use crate::radiosity::kernel::point_to_polygon;
use crate::radiosity::visibility::Visibility;
use std::f64::consts::PI;

impl DirectLight {
    /// The sky's part of `sample` alone (its `sky`, `sky_view` and `sky_variance`; nothing
    /// without a sky), and the rays cast.
    pub fn sky_sample(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        key: u64,
    ) -> (DirectSample, u64) {
        let mut total = DirectSample::default();
        let Some(sky) = self.sky else {
            return (total, 0);
        };
        let at = At {
            vis,
            x,
            n,
            origin: vis.offset(x, n),
            key,
        };
        let (e, view, variance, rays) = self.sky_light(at, &sky);
        total.sky = Rgb::splat(e);
        total.sky_view = view;
        total.sky_variance = variance;
        (total, rays)
    }

    /// Sky light at `x` (facing `n`, shadow rays from `origin`): illuminance, the share of
    /// the hemisphere the sky is seen through, the estimate's variance and the rays cast.
    pub(super) fn sky_light(&self, at: At, sky: &Sky) -> (f64, f64, f64, u64) {
        // Per technique: the sum and sum of squares of its samples, for the variance of its
        // mean (a sample is the visitor's weight times the sample count).
        let mut sums: Vec<(f64, f64, u32)> = Vec::new();
        let mut e = 0.0;
        let (view, rays) = self.sky_samples(at, &mut |t, count, d, w| {
            if sums.len() <= t {
                sums.resize(t + 1, (0.0, 0.0, count));
            }
            let value = w * sky.luminance(d);
            let sample = value * count as f64;
            sums[t].0 += sample;
            sums[t].1 += sample * sample;
            sums[t].2 = count;
            e += value;
        });
        let variance = sums
            .iter()
            .map(|&(sum, sum2, count)| {
                let c = count.max(1) as f64;
                let mean = sum / c;
                (sum2 / c - mean * mean).max(0.0) / c
            })
            .sum();
        (e, view, variance, rays)
    }

    /// Sky light at `x` (facing `n`, `at = (x, n)`) binned by direction: adds to `out[bin(d)]`
    /// the weight of every sample
    /// toward `d`, so that `sum_k out[k] L_k` estimates the illuminance from a sky of
    /// luminance `L_k` in bin `k` (the daylight coefficients of Tregenza and Waters 1983, from
    /// the same unbiased samples as `sky_light`). Returns the rays cast.
    pub fn sky_coefficients(
        &self,
        vis: &Visibility,
        at: (DVec3, DVec3),
        key: u64,
        bin: &dyn Fn(DVec3) -> usize,
        out: &mut [f64],
    ) -> u64 {
        let (x, n) = at;
        let at = At {
            vis,
            x,
            n,
            origin: vis.offset(x, n),
            key,
        };
        let (_, rays) = self.sky_samples(at, &mut |_, _, d, w| {
            out[bin(d)] += w;
        });
        rays
    }

    /// Visit the sky samples at `x`: `visit(technique, samples of that technique, d, w)` for
    /// each direction `d` that leaves the scene, where `sum w L(d)` over all visits estimates
    /// the illuminance from a sky of luminance `L` (w includes the transmittance of glazing on
    /// the way). Returns the cosine-weighted share of the hemisphere that sees out, and the
    /// rays cast.
    ///
    /// Cosine-distributed rays find every opening; with portals (glazing triangles) each pane
    /// is also sampled by area, and the two techniques are combined by multiple importance
    /// sampling with the balance heuristic (Veach and Guibas 1995): a direction through pane
    /// `P` weighs `N_t p_t / (N_h p_h + N_P p_P)` in technique `t`, with `p_h = cos / pi` and
    /// `p_P = r^2 / (|cos_P| A_P)` in solid angle. Unbiased either way; area samples win where
    /// a window is seen whole, cosine rays where blinds or reveals hide most of it.
    // Long: the two techniques of one multiple-importance estimate share its counts and weights.
    pub(super) fn sky_samples(
        &self,
        at: At,
        visit: &mut dyn FnMut(usize, u32, DVec3, f64),
    ) -> (f64, u64) {
        let At {
            vis,
            x,
            n,
            origin,
            key,
        } = at;
        let n_h = if self.portals.is_empty() {
            self.settings.sky_rays
        } else {
            self.settings.sky_rays / 4
        }
        .max(16);
        let counts = self.portal_counts(x, n);
        let portal_pdf = |i: usize, d: DVec3, r: f64| self.portal_pdf(i, d, r);
        let (mut view, mut rays) = (0.0, n_h as u64);
        let rotation = hash_offset(self.settings.seed ^ key.rotate_left(17) ^ 0x5C1E5);
        for k in 0..n_h {
            let (a, b) = r2_point(k, rotation);
            let d = crate::math::cosine_direction(n, a, b);
            let (tau, pane) = vis.escape(origin, d);
            if tau <= 0.0 {
                continue;
            }
            let weight = match pane.and_then(|(t, r)| self.portal_of.get(&t).map(|&i| (i, r))) {
                None => 1.0,
                Some((i, r)) => {
                    let p_h = n.dot(d).max(0.0) / PI;
                    let q = counts[i] as f64 * portal_pdf(i, d, r);
                    if q > 0.0 {
                        n_h as f64 * p_h / (n_h as f64 * p_h + q)
                    } else {
                        1.0
                    }
                }
            };
            // f / p_h = L tau pi for cosine-distributed directions.
            visit(0, n_h, d, weight * PI * tau / n_h as f64);
            view += weight / n_h as f64;
        }
        for (i, portal) in self.portals.iter().enumerate() {
            let count = counts[i];
            if count == 0 {
                continue;
            }
            rays += count as u64;
            let rotation =
                hash_offset(self.settings.seed ^ key.wrapping_mul(0x9E37_79B9) ^ (i as u64) << 40);
            for k in 0..count {
                let (a, b) = r2_point(k, rotation);
                let (u, v) = triangle_sample(a, b);
                let y = barycentric_point(&portal.corners, u, v);
                let to = y - origin;
                let r = to.length();
                let d = to / r.max(f64::MIN_POSITIVE);
                let cos_x = n.dot(d);
                if cos_x <= 0.0 {
                    continue;
                }
                let (tau, pane) = vis.escape(origin, d);
                if tau <= 0.0 || pane.map(|(t, _)| t) != Some(portal.triangle) {
                    continue;
                }
                let p_p = portal_pdf(i, d, r);
                if p_p <= 0.0 {
                    continue;
                }
                let q = count as f64 * p_p;
                let weight = q / (n_h as f64 * cos_x / PI + q);
                visit(1 + i, count, d, weight * tau * cos_x / p_p / count as f64);
                view += weight * cos_x / PI / p_p / count as f64;
            }
        }
        (view, rays)
    }

    /// Which portals face `x` (normal `n`), with their sample counts: more for a pane that
    /// fills much of the view.
    fn portal_counts(&self, x: DVec3, n: DVec3) -> Vec<u32> {
        self.portals
            .iter()
            .map(|p| {
                let f = point_to_polygon(x, n, &p.corners);
                if f <= 0.0 {
                    0
                } else if f > 0.05 {
                    4 * self.settings.emitter_rays.max(1)
                } else {
                    self.settings.emitter_rays.max(1)
                }
            })
            .collect()
    }

    /// Solid-angle density of area sampling of portal `i` along `d`, hit at distance `r`.
    fn portal_pdf(&self, i: usize, d: DVec3, r: f64) -> f64 {
        let p = &self.portals[i];
        let cos_p = p.normal.dot(d).abs();
        if cos_p <= 1e-12 || p.area_m2 <= 0.0 {
            0.0
        } else {
            r * r / (cos_p * p.area_m2)
        }
    }
}
