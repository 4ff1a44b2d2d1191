//! Closed-form unshadowed element averages of the direct light: the receiver's quadrature
//! around the exact inner integral, at the coarsest level that keeps its error small.

use super::emitter::Emitter;
use super::light::DirectLight;
use super::tree::FAR_LEAF;
use crate::math::{DVec3, Rgb};
use crate::radiosity::kernel::triangle_solid_angle;
use crate::scene::light::Light;
use std::f64::consts::PI;

/// The mean point form factor from the receiver triangle `corners` (unit normal `n`, centroid
/// and bounding radius) to emitter `em` (its leaf's radius `em_radius`): the midpoint rule
/// over `4^level` sub-triangles of the receiver around the exact inner integral
/// (`area_to_polygon`). The level is the coarser of two that each keep the rule's error
/// small: by the distance between centroids against both radii (6, 3 and 1.5 of them for
/// levels 0 to 2), and by the receiver's gap to the emitter's nearest point against its own
/// radius (24, 12 and 6), since the point form factor changes across the receiver on the
/// scale of that gap, whatever the emitter's size: a small element beside a large lamp panel
/// needs a few points, not 64. With the first alone the conference room spent 21 s of its
/// 125 s bake here, 2.4 million pairs at 64 points.
///
/// `inner` is the point form factor to the emitter (0 behind it), `gap` the receiver
/// centroid's distance to the emitter's nearest point.
pub(super) fn receiver_form_factor(
    corners: &[DVec3; 3],
    centroid: DVec3,
    radius: f64,
    emitter: (&Emitter, f64),
    gap: f64,
    inner: impl Fn(DVec3) -> f64,
) -> f64 {
    // The emitter and its bounding radius.
    let (em, em_radius) = emitter;
    let level = |separation: f64, step: f64| {
        if separation > 4.0 * step {
            0
        } else if separation > 2.0 * step {
            1
        } else if separation > step {
            2
        } else {
            3
        }
    };
    let apart = (em.centroid - centroid).length() / (radius + em_radius).max(f64::MIN_POSITIVE);
    let beside = gap / radius.max(f64::MIN_POSITIVE);
    let level = level(apart, 1.5).min(level(beside, 6.0));
    crate::radiosity::kernel::mean_over_receiver(corners, level, inner)
}

impl DirectLight {
    /// Unshadowed direct illuminance averaged over the triangle `corners` (unit normal `n`), lux
    /// per channel, from closed forms where they exist: the solid angle a triangle subtends at a
    /// point light (Van Oosterom and Strackee 1983, `int cos/r^2 dA = Omega`), the cosine law for
    /// directional light, and area-to-polygon form factors (contour integral inside, quadrature
    /// over the receiver) for emissive patches. Spot lights use the 7-point rule.
    // Long: one match over the source kinds, each with its closed form or quadrature.
    pub fn unoccluded_average(&self, corners: &[DVec3; 3], n: DVec3) -> Rgb {
        let area = crate::math::triangle_area(corners[0], corners[1], corners[2]);
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        let mut total = Rgb::ZERO;
        for light in &self.lights {
            match *light {
                Light::Point {
                    position,
                    intensity_cd,
                } => {
                    if n.dot(position - centroid) > 0.0 && area > 0.0 {
                        total += intensity_cd * (triangle_solid_angle(position, corners) / area);
                    }
                }
                Light::Directional {
                    direction,
                    illuminance_lux,
                    ..
                } => {
                    total += illuminance_lux * n.dot(-direction).max(0.0);
                }
                Light::Spot { .. } | Light::Goniometric { .. } => {
                    let points = crate::math::seven_points(corners);
                    for (p, w) in points
                        .iter()
                        .zip(crate::radiosity::mesh::SEVEN_POINT_WEIGHTS)
                    {
                        if let Some(a) = light.arrival(*p, n) {
                            total += a.illuminance_lux * w;
                        }
                    }
                }
            }
        }
        if self.nodes.is_empty() {
            return total;
        }
        let radius = corners
            .iter()
            .map(|c| (*c - centroid).length())
            .fold(0.0, f64::max);
        let cell = self.reach_cell(centroid);
        let mut stack = vec![0u32];
        while let Some(node) = stack.pop() {
            let nd = &self.nodes[node as usize];
            let distance = (nd.centre - centroid).length();
            if nd.left == u32::MAX {
                let e = self.order[nd.start as usize];
                let em = &self.emitters[e as usize];
                let separation =
                    (em.centroid - centroid).length() / (radius + nd.radius).max(f64::MIN_POSITIVE);
                if separation > FAR_LEAF {
                    // Far: point to point between the two centroids (see `emitter_light`).
                    total += self.member_light(centroid, n, e);
                    continue;
                }
                let gap = self.emitter_gap(em, centroid);
                let f =
                    receiver_form_factor(corners, centroid, radius, (em, nd.radius), gap, |p| {
                        self.emitter_form_factor(em, p, n)
                    });
                total += em.luminance * (PI * f);
            } else if self.summable(nd, distance / (nd.radius + radius))
                || self.unreached(node, cell)
            {
                total += self.group_sum(centroid, n, nd);
            } else {
                stack.push(nd.left);
                stack.push(nd.right);
            }
        }
        total
    }
}
