//! Coplanar pieces of one emitting surface as one source: their outline.
//!
//! The conforming split cuts an emissive surface along every contact and hard shadow line (the
//! conference room's luminous ceiling, one quad, became 212 patches), and the direct light then
//! took Lambert's contour integral over each piece that lay near a point: about 40 a point. The
//! point-to-polygon form factor is a sum over the polygon's edges (`F = 1/(2 pi) sum_i beta_i
//! n . (r_i x r_i+1) / |r_i x r_i+1|`), so over pieces that share edges the shared edges cancel
//! and the union's form factor is the sum over its outline alone, whatever its shape (non-convex,
//! with holes, in several parts).
//!
//! Where the receiver's tangent plane cuts the pieces, each clipped piece gains a chord along
//! the line where that plane meets the pieces' plane. A chord's term is the signed angle it
//! subtends about the receiver's normal, so the chords' terms telescope: each outline edge that
//! crosses the line contributes plus or minus the polar angle of its crossing point (minus where
//! the outline leaves the front half-space, plus where it enters). The angles are measured from
//! the direction toward that line, so they lie within a quarter turn of it and never wrap.

use crate::math::{DVec3, WordMap};
use crate::radiosity::kernel::edge_angle;
use std::f64::consts::PI;

/// Pieces of one plane, wound counter-clockwise seen from the side they light.
#[derive(Debug, Clone)]
pub struct Outline {
    /// Unit normal of the lit side, and the plane's offset along it (`normal . y = offset`).
    pub normal: DVec3,
    /// Its plane's offset along the normal, metres.
    pub offset: f64,
    /// Directed edges not shared with another piece.
    edges: Vec<[DVec3; 2]>,
    pieces: Vec<[DVec3; 3]>,
    /// Each piece's centroid, its bounding radius squared about it, and its area (m2): what
    /// a far piece's solid angle is taken from (`Outline::sampler`).
    far: Vec<(DVec3, f64, f64)>,
    /// Running sum of the pieces' areas, from 0.
    area_prefix: Vec<f64>,
    /// Area of all pieces, m2.
    pub area_m2: f64,
    /// Area-weighted centroid, and the corners' bounding box.
    pub centroid: DVec3,
    /// Lower corner of its bounds.
    pub lo: DVec3,
    /// Upper corner of its bounds.
    pub hi: DVec3,
}

impl Outline {
    /// The outline of `pieces` (at least one, all in the plane through their first corner with
    /// unit normal `normal`): their edges less those a neighbour runs the other way. Edges that
    /// meet a neighbour's at a T-junction do not cancel; they cost time, not accuracy (collinear
    /// pieces of one edge sum to the edge's term).
    pub fn new(pieces: Vec<[DVec3; 3]>, normal: DVec3) -> Outline {
        let key = |p: DVec3| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        // Directed edge by its ends' bits: the order it was met in, and the edge.
        type Edges = WordMap<([u64; 3], [u64; 3]), (usize, [DVec3; 2])>;
        let mut open: Edges = WordMap::default();
        let mut order = 0usize;
        for t in &pieces {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a == b {
                    continue;
                }
                if open.remove(&(key(b), key(a))).is_none() {
                    open.insert((key(a), key(b)), (order, [a, b]));
                    order += 1;
                }
            }
        }
        // In the order they were met: the same pieces give the same sum to the last bit.
        let mut edges: Vec<(usize, [DVec3; 2])> = open.into_values().collect();
        edges.sort_unstable_by_key(|e| e.0);
        let mut area_prefix = Vec::with_capacity(pieces.len() + 1);
        area_prefix.push(0.0);
        let (mut area, mut moment) = (0.0, DVec3::ZERO);
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let mut far = Vec::with_capacity(pieces.len());
        for t in &pieces {
            let a = crate::math::triangle_area(t[0], t[1], t[2]);
            let c = (t[0] + t[1] + t[2]) / 3.0;
            let r2 = t
                .iter()
                .map(|p| (*p - c).length_squared())
                .fold(0.0, f64::max);
            far.push((c, r2, a));
            area += a;
            moment += (t[0] + t[1] + t[2]) * (a / 3.0);
            area_prefix.push(area);
            for c in t {
                lo = lo.min(*c);
                hi = hi.max(*c);
            }
        }
        Outline {
            normal,
            offset: normal.dot(pieces[0][0]),
            edges: edges.into_iter().map(|e| e.1).collect(),
            pieces,
            far,
            area_prefix,
            area_m2: area,
            centroid: if area > 0.0 {
                moment / area
            } else {
                (lo + hi) * 0.5
            },
            lo,
            hi,
        }
    }

    /// Edges in the outline.
    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }

    /// Pieces joined.
    pub fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    /// True when `x` is in front of the plane by more than `kernel::IN_PLANE_SHARE` of
    /// its distance to the far corner of the pieces' box (as `kernel::in_front`).
    pub fn in_front(&self, x: DVec3) -> bool {
        let height = self.normal.dot(x) - self.offset;
        let far2 = (self.lo - x)
            .abs()
            .max((self.hi - x).abs())
            .length_squared();
        crate::radiosity::kernel::clear_of_plane(height, far2)
    }

    /// Point form factor from `x` (unit normal `n`) to the union of the pieces, 0 when `x` is
    /// not in front of them: Lambert's contour integral over the outline, clipped a hair
    /// above the tangent plane (as `kernel::point_to_polygon`).
    pub fn form_factor(&self, x: DVec3, n: DVec3) -> f64 {
        if !self.in_front(x) {
            return 0.0;
        }
        let far = (self.lo - x).abs().max((self.hi - x).abs()).length();
        let lift = 1e-9 * far;
        // Toward the line where the lifted tangent plane meets the pieces' plane, within the
        // tangent plane: the pieces' normal less its part along `n`, reversed (`x` is in
        // front, so the plane lies the other way).
        let toward = -(self.normal - n * self.normal.dot(n));
        let frame = (toward.length() > 1e-12).then(|| {
            let t = toward.normalize();
            (t, n.cross(t))
        });
        let polar = |c: DVec3| {
            frame.map_or(0.0, |(t, b)| {
                let r = c - x;
                b.dot(r).atan2(t.dot(r))
            })
        };
        let mut sum = 0.0;
        for &[a, b] in &self.edges {
            let da = n.dot(a - x) - lift;
            let db = n.dot(b - x) - lift;
            if da < 0.0 && db < 0.0 {
                continue;
            }
            let (mut p, mut q) = (a, b);
            if da < 0.0 {
                p = a + (b - a) * (da / (da - db));
                sum += polar(p); // enters the front half-space: a chord ends here
            } else if db < 0.0 {
                q = a + (b - a) * (da / (da - db));
                sum -= polar(q); // leaves it: a chord starts here
            }
            let (r0, r1) = (p - x, q - x);
            let cross = r0.cross(r1);
            let cross_len = cross.length();
            if cross_len > 1e-300 {
                sum += edge_angle(cross_len, r0.dot(r1)) * n.dot(cross) / cross_len;
            }
        }
        (sum / (2.0 * PI)).abs()
    }

    /// A point of the union from a point `(a, b)` of the unit square, uniform by area: a piece
    /// by `a` among the running areas, `a` stretched over that piece's share, then the
    /// square-root warp within it (stratification carries over).
    pub fn point(&self, a: f64, b: f64) -> DVec3 {
        let (k, _, a) = draw(&self.area_prefix, a);
        self.point_in(k, a, b)
    }

    /// A point uniform by area in piece `k` (the square-root warp).
    fn point_in(&self, k: usize, a: f64, b: f64) -> DVec3 {
        let (u, v) = crate::math::triangle_sample(a, b);
        crate::math::barycentric_point(&self.pieces[k], u, v)
    }

    /// Draws of points for shadow rays from `x`: a piece in proportion to the solid angle it
    /// subtends at `x` (Van Oosterom and Strackee's closed form), then, for a piece that
    /// subtends `ARVO_SOLID_ANGLE` or more, a direction uniform in its solid angle (Arvo 1995,
    /// `math::SphericalTriangle`, set up here), else a point uniform by its area (nearly the
    /// same for a small piece, where the construction loses precision). A ray's weight over
    /// its density is then about the cosine at the receiver times the pieces' solid angle,
    /// never large. Uniform points by area put a few of 1,024 rays into the part of a 38 m2
    /// luminous ceiling that lights a point 0.3 m below it, and pieces drawn by the light at
    /// their centroids, uniform by area within, missed that a long sliver along the ceiling's
    /// edge lights a wall point beside it from its near end (the conference room's wall under
    /// that edge read 30% low at 1,024 rays against 262,144).
    ///
    /// A piece further than `FAR_PIECE` times its radius is weighed by its projected area over
    /// the distance squared (`A |cos| / d^2`, within a few percent of the closed form there):
    /// the weights only choose where rays go, and the density each ray is weighed by is the
    /// one it was drawn with, so the estimate is unchanged in expectation. Such a piece
    /// subtends under 0.02 sr, below `ARVO_SOLID_ANGLE`, and is drawn by area either way. The
    /// closed form for every piece was 10.5% of the conference room's samples in its first
    /// 55 s (by `perf`), its luminous ceiling's 256-piece outlines seen from every point, and
    /// 6.4% with far pieces weighed so (with `sampler` itself 2.0% and 2.9%): about 3% of the
    /// direct light's time, below what paired runs of the whole bake resolve (`farm-bench -n
    /// 2`: wall A/B 1.01, pairs 0.97 and 1.05); sensors 1.34% RMS against Mitsuba (1.37%).
    pub fn sampler(&self, x: DVec3) -> OutlineSampler {
        let solid: Vec<f64> = self
            .pieces
            .iter()
            .zip(&self.far)
            .map(|(t, &(c, r2, a))| {
                let d = c - x;
                let d2 = d.length_squared();
                if d2 > FAR_PIECE * FAR_PIECE * r2 {
                    a * self.normal.dot(d).abs() / (d2 * d2.sqrt())
                } else {
                    crate::radiosity::kernel::triangle_solid_angle(x, t)
                }
            })
            .collect();
        let mut cdf = Vec::with_capacity(self.pieces.len() + 1);
        cdf.push(0.0);
        let mut running = 0.0;
        for w in &solid {
            running += w;
            cdf.push(running);
        }
        // Negated on purpose: NaN fails the comparison and is refused too (docs/decisions.md).
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let by_area = !(running > 0.0);
        if by_area {
            // Seen edge-on from here.
            cdf.clone_from(&self.area_prefix);
        }
        let spherical = self
            .pieces
            .iter()
            .zip(&solid)
            .map(|(t, &w)| {
                if !by_area && w >= ARVO_SOLID_ANGLE {
                    crate::math::SphericalTriangle::new(x, t)
                } else {
                    None
                }
            })
            .collect();
        OutlineSampler {
            cdf,
            solid,
            spherical,
            x,
        }
    }

    /// The point of draw `(a, b)` from `sampler`, and its density (per m2 of the pieces).
    pub fn point_from(&self, sampler: &OutlineSampler, a: f64, b: f64) -> (DVec3, f64) {
        let (k, chosen, a) = draw(&sampler.cdf, a);
        if let Some(d) = sampler.spherical[k].and_then(|st| st.direction(a, b)) {
            let x = sampler.x;
            let facing = self.normal.dot(d);
            let distance = (self.offset - self.normal.dot(x)) / facing;
            if facing < 0.0 && distance > 0.0 && distance.is_finite() {
                // Per steradian `chosen / omega`; per m2 that times cos / r^2 there.
                let density = chosen / sampler.solid[k] * -facing / (distance * distance);
                return (x + d * distance, density);
            }
        }
        let area = self.area_prefix[k + 1] - self.area_prefix[k];
        (self.point_in(k, a, b), chosen / area.max(f64::MIN_POSITIVE))
    }

    /// Distance from `x` to the union's nearest point.
    pub fn gap(&self, x: DVec3) -> f64 {
        self.pieces
            .iter()
            .map(|t| (crate::math::closest_point_on_triangle(x, t) - x).length_squared())
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }
}

/// The piece at `a` in [0, 1) of the running weights `cdf` (from 0, one more than the
/// pieces), its probability, and `a` stretched over its share (so that stratification carries
/// over into the piece).
fn draw(cdf: &[f64], a: f64) -> (usize, f64, f64) {
    let total = cdf[cdf.len() - 1];
    let target = a * total;
    let k = cdf[1..].partition_point(|&s| s < target).min(cdf.len() - 2);
    let (c0, c1) = (cdf[k], cdf[k + 1]);
    let a = if c1 > c0 {
        ((target - c0) / (c1 - c0)).clamp(0.0, 1.0)
    } else {
        a
    };
    (k, (c1 - c0) / total, a)
}

/// A piece that subtends at least this solid angle (sr) at the receiver is sampled by
/// direction, a smaller one by area (`Outline::sampler`).
pub const ARVO_SOLID_ANGLE: f64 = 0.05;

/// Beyond this many of its bounding radii a piece's solid angle is taken as its projected area
/// over the distance squared (`Outline::sampler`): at most 1.3 r^2 / (8 r)^2 = 0.02 sr there.
const FAR_PIECE: f64 = 8.0;

/// A receiver's draw weights over an outline's pieces (`Outline::sampler`).
pub struct OutlineSampler {
    cdf: Vec<f64>,
    /// Each piece's solid angle at `x`, sr.
    solid: Vec<f64>,
    /// Each piece set up for directions, where it subtends `ARVO_SOLID_ANGLE` or more.
    spherical: Vec<Option<crate::math::SphericalTriangle>>,
    x: DVec3,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{hash_offset, r2_point};
    use crate::radiosity::kernel::point_to_front_polygon;

    /// A 2 m by 1 m panel at height 2, facing down, as 2 x 8 x 4 triangles, and a strip beside
    /// it whose long edge meets three of the panel's short ones (T-junctions).
    fn panel() -> Vec<[DVec3; 3]> {
        let mut t = Vec::new();
        let p = |x: f64, z: f64| DVec3::new(x, 2.0, z);
        for i in 0..8 {
            for j in 0..4 {
                let (x0, z0) = (0.25 * i as f64, 0.25 * j as f64);
                let (x1, z1) = (x0 + 0.25, z0 + 0.25);
                // Counter-clockwise seen from below (normal -y).
                t.push([p(x0, z0), p(x1, z0), p(x1, z1)]);
                t.push([p(x0, z0), p(x1, z1), p(x0, z1)]);
            }
        }
        t.push([p(0.0, 1.0), p(2.0, 1.0), p(2.0, 1.5)]);
        t.push([p(0.0, 1.0), p(2.0, 1.5), p(0.0, 1.5)]);
        t
    }

    #[test]
    fn shared_edges_cancel_and_the_rest_stay() {
        let o = Outline::new(panel(), -DVec3::Y);
        for t in panel() {
            let n = crate::math::triangle_normal(t[0], t[1], t[2]);
            assert!((n + DVec3::Y).length() < 1e-12, "{n}");
        }
        // The panel's 24 outer edges; the strip's long edge does not meet the panel's 8 edges
        // along z = 1 end to end, so both stay; the strip's other 3.
        assert_eq!(o.edge_count(), 24 + 1 + 3);
        assert!((o.area_m2 - 3.0).abs() < 1e-12);
        assert!((o.centroid - DVec3::new(1.0, 2.0, 0.75)).length() < 1e-12);
    }

    /// The union's form factor equals the sum of its pieces' (each by
    /// `kernel::point_to_polygon`) to 1e-6 of it, from points below, beside and level with
    /// the panel, facing every way, so that the tangent plane cuts the panel in many of them.
    /// The pieces' chords go through `edge_angle` (within 3e-8 rad an edge) and the outline's
    /// crossings through `atan2`: the two differ by about 1e-8 of the form factor.
    #[test]
    fn the_outline_integral_is_the_sum_over_the_pieces() {
        let pieces = panel();
        let o = Outline::new(pieces.clone(), -DVec3::Y);
        let mut cut = 0;
        for k in 0..400 {
            let (a, b) = r2_point(k, (0.1, 0.7));
            let (c, d) = hash_offset(k as u64 + 11);
            let x = DVec3::new(-1.0 + 4.0 * a, 0.2 + 1.79 * c, -1.0 + 3.5 * b);
            let n = crate::math::cosine_direction(DVec3::new(d - 0.5, 1.0, 0.3 - d), c, d);
            let n = if k % 3 == 0 { -n } else { n };
            let sum: f64 = pieces
                .iter()
                .map(|t| point_to_front_polygon(x, n, &t[..], -DVec3::Y))
                .sum();
            let whole = o.form_factor(x, n);
            if pieces.iter().any(|t| {
                let s: Vec<bool> = t.iter().map(|p| n.dot(*p - x) > 0.0).collect();
                s.iter().any(|&v| v) && s.iter().any(|&v| !v)
            }) {
                cut += 1;
            }
            assert!(
                (whole - sum).abs() <= 1e-6 * sum.max(1e-2),
                "x {x} n {n}: outline {whole}, pieces {sum}"
            );
        }
        assert!(cut > 100, "only {cut} of 400 cases cut the panel");
        // Above the panel (behind it) nothing.
        assert_eq!(o.form_factor(DVec3::new(1.0, 2.5, 0.5), -DVec3::Y), 0.0);
    }

    /// The sampler's points weighted by the kernel over their density estimate the form
    /// factor (`F = 1/pi int cos cos / r^2 dA`) within 1% at 4,096 draws, from a point close
    /// under the panel and one beside it whose tangent plane cuts it.
    #[test]
    fn sampled_points_over_their_density_estimate_the_form_factor() {
        let o = Outline::new(panel(), -DVec3::Y);
        for (x, n) in [
            (DVec3::new(0.3, 1.7, 0.2), DVec3::Y),
            (DVec3::new(1.0, 1.5, 0.5), DVec3::new(0.8, 0.6, 0.0)),
        ] {
            let sampler = o.sampler(x);
            let count = 4096;
            let mut sum = 0.0;
            for k in 0..count {
                let (a, b) = r2_point(k, (0.4, 0.1));
                let (y, density) = o.point_from(&sampler, a, b);
                sum += crate::math::kernel(x, n, y, o.normal) / density;
            }
            let estimate = sum / count as f64 / PI;
            let exact = o.form_factor(x, n);
            assert!(
                (estimate / exact - 1.0).abs() < 0.01,
                "{x}: {estimate} against {exact}"
            );
        }
    }

    #[test]
    fn points_are_uniform_over_the_union() {
        let o = Outline::new(panel(), -DVec3::Y);
        let count = 20_000;
        let mut mean = DVec3::ZERO;
        let mut strip = 0;
        for k in 0..count {
            let (a, b) = r2_point(k, (0.3, 0.9));
            let p = o.point(a, b);
            assert!((p.y - 2.0).abs() < 1e-12 && p.x >= -1e-12 && p.x <= 2.0 + 1e-12);
            mean += p / count as f64;
            if p.z > 1.0 {
                strip += 1;
            }
        }
        assert!((mean - o.centroid).length() < 2e-3, "{mean}");
        // The strip holds a third of the area.
        assert!((strip as f64 / count as f64 - 1.0 / 3.0).abs() < 2e-3);
        assert!((o.gap(DVec3::new(1.0, 1.0, 0.5)) - 1.0).abs() < 1e-12);
        assert!((o.gap(DVec3::new(3.0, 2.0, 0.5)) - 1.0).abs() < 1e-12);
    }
    /// Directions uniform in a triangle's solid angle: the mean cosine to a receiver's normal
    /// times the solid angle (Van Oosterom and Strackee) is the projected solid angle, pi times
    /// the point form factor (Lambert's contour integral), within 0.5% at 16,384 draws, for a
    /// near, a far and an oblique triangle and one whose edge lies in the receiver's plane (a
    /// wall point under a ceiling panel that meets the wall); every direction meets the
    /// triangle.
    #[test]
    // Long: one triangle's directions binned and checked against the solid angle of each bin.
    fn spherical_triangle_directions_are_uniform_in_solid_angle() {
        let x = DVec3::ZERO;
        for (t, n) in [
            (
                [
                    DVec3::new(-0.5, 0.3, -0.4),
                    DVec3::new(0.6, 0.3, -0.2),
                    DVec3::new(0.1, 0.3, 0.7),
                ],
                DVec3::Y,
            ),
            (
                [
                    DVec3::new(2.0, 5.0, 1.0),
                    DVec3::new(2.5, 5.0, 1.0),
                    DVec3::new(2.0, 5.2, 1.6),
                ],
                DVec3::Y,
            ),
            (
                [
                    DVec3::new(3.0, 0.1, -1.0),
                    DVec3::new(3.0, 1.5, -1.0),
                    DVec3::new(3.2, 0.2, 2.0),
                ],
                DVec3::Y,
            ),
            (
                [
                    DVec3::new(0.0, 0.2, -3.0),
                    DVec3::new(0.0, 0.2, 3.0),
                    DVec3::new(-2.0, 0.2, 0.5),
                ],
                -DVec3::X,
            ),
        ] {
            let count = 16_384;
            let mut sum = 0.0;
            let normal = crate::math::triangle_normal(t[0], t[1], t[2]);
            for k in 0..count {
                let (u1, u2) = r2_point(k, (0.2, 0.5));
                let d = crate::math::SphericalTriangle::new(x, &t)
                    .and_then(|st| st.direction(u1, u2))
                    .unwrap();
                sum += n.dot(d).max(0.0);
                let s = normal.dot(t[0] - x) / normal.dot(d);
                let p = x + d * s;
                let (v0, v1, v2) = (t[1] - t[0], t[2] - t[0], p - t[0]);
                let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
                let (d20, d21) = (v2.dot(v0), v2.dot(v1));
                let den = d00 * d11 - d01 * d01;
                let v = (d11 * d20 - d01 * d21) / den;
                let w = (d00 * d21 - d01 * d20) / den;
                assert!(
                    s > 0.0 && v > -1e-9 && w > -1e-9 && v + w < 1.0 + 1e-9,
                    "{p}"
                );
            }
            let omega = crate::radiosity::kernel::triangle_solid_angle(x, &t);
            let projected = omega * sum / count as f64;
            let exact =
                std::f64::consts::PI * crate::radiosity::kernel::point_to_polygon(x, n, &t[..]);
            assert!(
                (projected / exact - 1.0).abs() < 5e-3,
                "{projected} against {exact}"
            );
        }
    }
}
