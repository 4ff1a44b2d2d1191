//! Vectors, colours, triangle helpers and the deterministic sample sequences every stage shares.
//!
//! Geometry is `f64` (`DVec3`) in world metres; Embree gets `f32` copies. Colours are linear
//! Rec. 709 RGB in `DVec3` (`Rgb`), one photometric quantity per channel.

pub use glam::{DMat4, DVec2, DVec3, Vec3};

/// Linear Rec. 709 RGB triple of one photometric quantity (cd/m2, lux, ...).
pub type Rgb = DVec3;

/// Photometric value of a linear Rec. 709 RGB triple: `Y = 0.2126 R + 0.7152 G + 0.0722 B`.
#[inline]
pub fn luminance(c: Rgb) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Area of triangle `abc`, m2.
#[inline]
pub fn triangle_area(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    0.5 * (b - a).cross(c - a).length()
}

/// Unit normal of triangle `abc` by its winding (counter-clockwise seen from the front), or
/// zero for a degenerate triangle.
#[inline]
pub fn triangle_normal(a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    (b - a).cross(c - a).normalize_or_zero()
}

/// The axis (0, 1, 2 for x, y, z) along which `extent` is largest, x before y before z on ties:
/// where a median split of a box cuts.
#[inline]
pub fn longest_axis(extent: DVec3) -> usize {
    if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    }
}

/// A spherical triangle seen from a point, set up for directions uniform in its solid angle
/// (Arvo 1995, "Stratified sampling of spherical triangles"): its corners as unit vectors, the
/// angle at the first and the solid angle. The set-up (three arc cosines) is paid once per
/// triangle and point, each direction after it costs a sine and cosine and two square roots.
#[derive(Debug, Clone, Copy)]
pub struct SphericalTriangle {
    a: DVec3,
    b: DVec3,
    c: DVec3,
    alpha: f64,
    area: f64,
}

impl SphericalTriangle {
    /// Triangle `t` seen from `x`, or `None` edge-on. The construction loses precision as the
    /// solid angle shrinks (it is the angles' sum less pi): for a small one, sample its area.
    pub fn new(x: DVec3, t: &[DVec3; 3]) -> Option<SphericalTriangle> {
        let a = (t[0] - x).normalize_or_zero();
        let b = (t[1] - x).normalize_or_zero();
        let c = (t[2] - x).normalize_or_zero();
        // The angle at a corner: between the great circles to the two others.
        let corner = |p: DVec3, q: DVec3, r: DVec3| {
            let (m, n) = (p.cross(q), p.cross(r));
            let (lm, ln) = (m.length(), n.length());
            if lm < 1e-12 || ln < 1e-12 {
                return None;
            }
            Some((m.dot(n) / (lm * ln)).clamp(-1.0, 1.0).acos())
        };
        let alpha = corner(a, b, c)?;
        let area = alpha + corner(b, c, a)? + corner(c, a, b)? - std::f64::consts::PI;
        (area > 0.0).then_some(SphericalTriangle {
            a,
            b,
            c,
            alpha,
            area,
        })
    }

    /// The direction of a point `(u1, u2)` of the unit square.
    pub fn direction(&self, u1: f64, u2: f64) -> Option<DVec3> {
        let (a, b, c, alpha) = (self.a, self.b, self.c, self.alpha);
        // The sub-triangle of area u1 * area: its third corner on the arc from a to c.
        let (s, tc) = (u1 * self.area - alpha).sin_cos();
        let (sin_a, cos_a) = alpha.sin_cos();
        let u = tc - cos_a;
        let v = s + sin_a * a.dot(b);
        let q = (((v * tc - u * s) * cos_a - v) / ((v * s + u * tc) * sin_a)).clamp(-1.0, 1.0);
        let along = (c - a * c.dot(a)).normalize_or_zero();
        let c_hat = a * q + along * (1.0 - q * q).max(0.0).sqrt();
        // Then uniform in the cosine from b along the arc to that corner.
        let z = 1.0 - u2 * (1.0 - c_hat.dot(b));
        let toward = (c_hat - b * c_hat.dot(b)).normalize_or_zero();
        let d = b * z + toward * (1.0 - z * z).max(0.0).sqrt();
        (d.is_finite() && d.length_squared() > 0.5).then(|| d.normalize())
    }
}

/// The point of triangle `t` nearest to `p`, by the Voronoi regions of its corners, edges and
/// face (Ericson 2005, "Real-Time Collision Detection", sec. 5.1.5).
pub fn closest_point_on_triangle(p: DVec3, t: &[DVec3; 3]) -> DVec3 {
    let (a, b, c) = (t[0], t[1], t[2]);
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denominator = va + vb + vc;
    if denominator.abs() <= f64::MIN_POSITIVE {
        return a; // degenerate triangle
    }
    a + ab * (vb / denominator) + ac * (vc / denominator)
}

/// Point of triangle `abc` at barycentric coordinates `(1 - u - v, u, v)`.
#[inline]
pub fn barycentric_point(tri: &[DVec3; 3], u: f64, v: f64) -> DVec3 {
    tri[0] * (1.0 - u - v) + tri[1] * u + tri[2] * v
}

/// Point-to-point form-factor kernel without the 1/pi: `cos(th_x) cos(th_y) / r^2` for unit
/// normals `nx` at `x` and `ny` at `y`, zero when either faces away (Lambert's cosine law at
/// both ends, inverse-square law between).
#[inline]
pub fn kernel(x: DVec3, nx: DVec3, y: DVec3, ny: DVec3) -> f64 {
    let d = y - x;
    let r2 = d.length_squared();
    nx.dot(d).max(0.0) * (-ny.dot(d)).max(0.0) / (r2 * r2).max(f64::MIN_POSITIVE)
}

/// The 7 points of the degree-3 triangle rule (Stroud T2:3-1) for corners `c`: the corners,
/// the edge midpoints (01, 12, 20) and the centroid. Works for positions and barycentrics.
#[inline]
pub fn seven_points<T>(c: &[T; 3]) -> [T; 7]
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
{
    [
        c[0],
        c[1],
        c[2],
        (c[0] + c[1]) * 0.5,
        (c[1] + c[2]) * 0.5,
        (c[2] + c[0]) * 0.5,
        (c[0] + c[1] + c[2]) * (1.0 / 3.0),
    ]
}

/// Orthonormal tangent frame `(t, b)` around unit `n` (Duff et al. 2017, "Building an
/// Orthonormal Basis, Revisited").
#[inline]
pub fn tangent_frame(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0_f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Cosine-weighted direction on the hemisphere around `n` from a point of the unit square
/// (Malley's method: uniform disk point by Shirley and Chiu's concentric map, lifted).
#[inline]
pub fn cosine_direction(n: DVec3, u1: f64, u2: f64) -> DVec3 {
    let (dx, dy) = concentric_disk(u1, u2);
    let dz = (1.0 - dx * dx - dy * dy).max(0.0).sqrt();
    let (t, b) = tangent_frame(n);
    (t * dx + b * dy + n * dz).normalize()
}

/// Shirley and Chiu (1997) concentric map of the unit square onto the unit disk.
#[inline]
fn concentric_disk(u1: f64, u2: f64) -> (f64, f64) {
    let a = 2.0 * u1 - 1.0;
    let b = 2.0 * u2 - 1.0;
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) = if a.abs() > b.abs() {
        (a, std::f64::consts::FRAC_PI_4 * (b / a))
    } else {
        (
            b,
            std::f64::consts::FRAC_PI_2 - std::f64::consts::FRAC_PI_4 * (a / b),
        )
    };
    (r * phi.cos(), r * phi.sin())
}

/// Uniform point on a triangle from a point of the unit square, as barycentric `(u, v)` for
/// corners 1 and 2 (the square-root warp, Turk 1990).
#[inline]
pub fn triangle_sample(u1: f64, u2: f64) -> (f64, f64) {
    let s = u1.sqrt();
    (s * (1.0 - u2), s * u2)
}

/// Point `i` of the 2D R2 low-discrepancy sequence (Roberts 2018), shifted by `offset` modulo
/// 1 (Cranley-Patterson rotation) so that neighbouring users are decorrelated yet reproducible.
#[inline]
pub fn r2_point(i: u32, offset: (f64, f64)) -> (f64, f64) {
    const G: f64 = 1.324_717_957_244_746; // plastic number
    const A1: f64 = 1.0 / G;
    const A2: f64 = 1.0 / (G * G);
    let i = i as f64 + 0.5;
    ((offset.0 + A1 * i).fract(), (offset.1 + A2 * i).fract())
}

/// Deterministic hash of an integer key to a point of the unit square, for rotations.
#[inline]
pub fn hash_offset(key: u64) -> (f64, f64) {
    // SplitMix64 finaliser, twice.
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    let a = mix(key);
    let b = mix(a);
    (
        (a >> 11) as f64 / (1u64 << 53) as f64,
        (b >> 11) as f64 / (1u64 << 53) as f64,
    )
}

/// Gauss-Legendre nodes and weights on [0, 1] (weights sum to 1), `n` of them: exact for
/// polynomials of degree `2n - 1`. Newton's method on the Legendre polynomial from the
/// Chebyshev-like first guesses (Numerical Recipes 4.6).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let n = n.max(1);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut derivative = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let (p, q) = if n == 1 { (x, 1.0) } else { (p1, p0) };
            derivative = n as f64 * (x * p - q) / (x * x - 1.0);
            if n == 1 {
                derivative = 1.0;
            }
            let step = p / derivative;
            x -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * derivative * derivative);
        out.push((0.5 * (1.0 - x), 0.5 * w));
    }
    out.reverse();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [1usize, 2, 5, 16] {
            let rule = gauss_legendre(n);
            assert!((rule.iter().map(|r| r.1).sum::<f64>() - 1.0).abs() < 1e-13);
            // int_0^1 x^k dx = 1 / (k + 1), exact up to degree 2n - 1.
            for k in 0..2 * n {
                let q: f64 = rule.iter().map(|&(x, w)| w * x.powi(k as i32)).sum();
                assert!(
                    (q - 1.0 / (k as f64 + 1.0)).abs() < 1e-12,
                    "n {n} k {k}: {q}"
                );
            }
        }
    }

    #[test]
    fn tangent_frame_is_orthonormal() {
        for n in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(0.3, -0.5, 0.8).normalize(),
        ] {
            let (t, b) = tangent_frame(n);
            assert!(t.dot(b).abs() < 1e-12 && t.dot(n).abs() < 1e-12 && b.dot(n).abs() < 1e-12);
            assert!((t.length() - 1.0).abs() < 1e-12 && (b.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn cosine_directions_have_mean_cosine_two_thirds() {
        // E[cos] under the cosine density on the hemisphere is 2/3.
        let n = DVec3::new(0.0, 1.0, 0.0);
        let count = 4096;
        let mean: f64 = (0..count)
            .map(|i| {
                let (a, b) = r2_point(i, (0.1, 0.7));
                cosine_direction(n, a, b).dot(n)
            })
            .sum::<f64>()
            / count as f64;
        assert!((mean - 2.0 / 3.0).abs() < 2e-3, "{mean}");
    }
}

/// A hasher for the program's own keys (welded positions, indices): one multiply and rotate per
/// word, the scheme of Firefox's FxHash. The standard SipHash defends against keys chosen to
/// collide, which quantised positions are not, and was 4% of the Radiance office's bake in
/// the refinement's point cache alone.
#[derive(Debug, Default, Clone, Copy)]
pub struct WordHasher(u64);

impl WordHasher {
    #[inline]
    fn add(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

impl std::hash::Hasher for WordHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(word));
        }
    }
    fn write_u32(&mut self, i: u32) {
        self.add(i as u64);
    }
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    fn write_i64(&mut self, i: i64) {
        self.add(i as u64);
    }
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
    fn finish(&self) -> u64 {
        // hashbrown takes the bucket from the low bits and a tag from the top seven: fold the
        // well-mixed high half down.
        self.0 ^ (self.0 >> 32)
    }
}

/// A `HashMap` keyed by the program's own values (`WordHasher`).
pub type WordMap<K, V> = std::collections::HashMap<K, V, std::hash::BuildHasherDefault<WordHasher>>;
