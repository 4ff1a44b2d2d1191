//! Closed-form kernels of the form factor: Lambert's contour integral from a point to a polygon
//! (clipped to the point's front half-space), its quadrature over a receiving triangle, and a
//! triangle's solid angle. The direct light, the outlines and the tests read them.

use crate::math::DVec3;
use std::f64::consts::PI;

/// Differential-area-to-polygon form factor from a point `x` with unit normal `n` to a planar
/// convex polygon, by Lambert's contour integral (Baum, Rushmeier, Winget 1989):
/// `F = 1/(2 pi) sum_k beta_k n . (R_k x R_k+1) / |R_k x R_k+1|`, with `R_k = v_k - x` and
/// `beta_k` the angle between `R_k` and `R_k+1`. The polygon is first clipped to the
/// half-space in front of `x` so the integrand `cos(theta_x)` is never negative; without
/// that, polygons crossing the receiver's plane would subtract.
pub fn point_to_polygon(x: DVec3, n: DVec3, polygon: &[DVec3]) -> f64 {
    // Clip against a plane a hair above the tangent plane: a polygon lying in the receiver's
    // own plane (within rounding) must count as unseen, not as the whole hemisphere.
    let scale2 = polygon
        .iter()
        .map(|v| (*v - x).length_squared())
        .fold(0.0, f64::max);
    let lift = 1e-9 * scale2.sqrt();
    // Clipping a convex polygon by a plane adds at most one vertex; triangles (the hot path)
    // stay on the stack.
    let mut stack_buffer = [DVec3::ZERO; 8];
    let mut heap_buffer = Vec::new();
    let clipped: &mut [DVec3] = if polygon.len() < 8 {
        &mut stack_buffer
    } else {
        heap_buffer.resize(polygon.len() + 1, DVec3::ZERO);
        &mut heap_buffer
    };
    let mut count = 0;
    let len = polygon.len();
    for k in 0..len {
        let a = polygon[k];
        let b = polygon[(k + 1) % len];
        let da = n.dot(a - x) - lift;
        let db = n.dot(b - x) - lift;
        if da >= 0.0 {
            clipped[count] = a;
            count += 1;
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            clipped[count] = a + (b - a) * t;
            count += 1;
        }
    }
    if count < 3 {
        return 0.0;
    }
    let mut sum = 0.0;
    for k in 0..count {
        let r0 = clipped[k] - x;
        let r1 = clipped[(k + 1) % count] - x;
        let cross = r0.cross(r1);
        let cross_len = cross.length();
        if cross_len <= 1e-300 {
            continue;
        }
        let beta = edge_angle(cross_len, r0.dot(r1));
        sum += beta * n.dot(cross) / cross_len;
    }
    (sum / (2.0 * PI)).abs()
}

/// Solid angle subtended by triangle `t` at `x`, steradians (Van Oosterom and Strackee 1983).
pub fn triangle_solid_angle(x: DVec3, t: &[DVec3; 3]) -> f64 {
    let (a, b, c) = (t[0] - x, t[1] - x, t[2] - x);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let numerator = a.dot(b.cross(c)).abs();
    let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * edge_angle(numerator, denominator)
}

/// The angle between two vectors from `|a x b|` (`y`, not negative) and `a . b` (`x`), in
/// [0, pi]: `y.atan2(x)` to within 3e-8 rad, about three times faster (Lambert's contour
/// integral takes one per edge, and it was an eighth of a bake's time in the libm call).
/// Hastings' minimax polynomial for atan on [0, 1] (Abramowitz and Stegun 4.4.49, error at
/// most 2e-8), reflected to the octant.
#[inline]
pub fn edge_angle(y: f64, x: f64) -> f64 {
    let ax = x.abs();
    let (lo, hi) = if ax < y { (ax, y) } else { (y, ax) };
    if hi == 0.0 {
        return 0.0;
    }
    let t = lo / hi;
    let s = t * t;
    let mut a = t
        * (1.0
            + s * (-0.333_331_452_8
                + s * (0.199_935_508_5
                    + s * (-0.142_088_994_4
                        + s * (0.106_562_639_3
                            + s * (-0.075_289_640_0
                                + s * (0.042_909_613_8
                                    + s * (-0.016_165_736_7 + s * 0.002_866_225_7))))))));
    if ax < y {
        a = std::f64::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    a
}

/// Area-to-polygon form factor from triangle `receiver` (unit normal `n`) to the convex
/// polygon `source` facing it, by the midpoint rule over `4^level` equal sub-triangles of the
/// receiver with the exact inner integral. Points behind the source's front see nothing.
pub fn area_to_polygon(
    receiver: &[DVec3; 3],
    n: DVec3,
    source: &[DVec3],
    source_normal: DVec3,
    level: u32,
) -> f64 {
    mean_over_receiver(receiver, level, |x| {
        point_to_front_polygon(x, n, source, source_normal)
    })
}

/// The midpoint rule over the `4^level` sub-triangles of `receiver` (`subtriangle_centroids`):
/// the mean of `f` at their centroids.
pub fn mean_over_receiver(receiver: &[DVec3; 3], level: u32, f: impl Fn(DVec3) -> f64) -> f64 {
    let mut points = Vec::with_capacity(1 << (2 * level));
    subtriangle_centroids(receiver, level, &mut points);
    points.iter().map(|&x| f(x)).sum::<f64>() / points.len() as f64
}

/// `point_to_polygon` where `x` is in front of `polygon` (unit normal `polygon_normal`,
/// `in_front`), else 0: the polygon sends nothing backwards.
#[inline]
pub fn point_to_front_polygon(x: DVec3, n: DVec3, polygon: &[DVec3], polygon_normal: DVec3) -> f64 {
    if in_front(polygon_normal, polygon[0], x, polygon) {
        point_to_polygon(x, n, polygon)
    } else {
        0.0
    }
}

/// A point nearer a polygon's plane than this share of its distance to the polygon's corners
/// is in the plane: it sees none of it. Ray hit points carry `f32` rounding, about 1e-7 of
/// their coordinates: with 1e-9, a gather ray's hit on the lower face of the conference room's
/// double-sided luminous ceiling, 3e-8 m above the plane, saw the upper face's light as the
/// whole hemisphere (pi times its luminance, counted where no light arrives).
pub const IN_PLANE_SHARE: f64 = 1e-6;

/// True when `x` is in front of the plane of `polygon` (through `origin`, unit normal `n`) by
/// more than `IN_PLANE_SHARE` of its distance to the corners: a point in the plane sees none
/// of it.
#[inline]
pub fn in_front(n: DVec3, origin: DVec3, x: DVec3, polygon: &[DVec3]) -> bool {
    let scale2 = polygon
        .iter()
        .map(|v| (*v - x).length_squared())
        .fold(0.0, f64::max);
    clear_of_plane(n.dot(x - origin), scale2)
}

/// A point at signed `height` over a plane, `scale2` the squared distance to the farthest of
/// what it looks at in the plane, is in front of it by more than `IN_PLANE_SHARE` of that.
#[inline]
pub fn clear_of_plane(height: f64, scale2: f64) -> bool {
    height > 0.0 && height * height > IN_PLANE_SHARE * IN_PLANE_SHARE * scale2
}

/// Centroids of the `4^level` sub-triangles of the midpoint subdivision of `t`.
pub fn subtriangle_centroids(t: &[DVec3; 3], level: u32, out: &mut Vec<DVec3>) {
    if level == 0 {
        out.push((t[0] + t[1] + t[2]) / 3.0);
        return;
    }
    let (ab, bc, ca) = (
        (t[0] + t[1]) * 0.5,
        (t[1] + t[2]) * 0.5,
        (t[2] + t[0]) * 0.5,
    );
    for child in [[t[0], ab, ca], [ab, t[1], bc], [ca, bc, t[2]], [bc, ca, ab]] {
        subtriangle_centroids(&child, level - 1, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(z: f64) -> [[DVec3; 3]; 2] {
        let (a, b, c, d) = (
            DVec3::new(0.0, 0.0, z),
            DVec3::new(1.0, 0.0, z),
            DVec3::new(1.0, 1.0, z),
            DVec3::new(0.0, 1.0, z),
        );
        [[a, b, c], [a, c, d]]
    }

    #[test]
    fn point_under_coaxial_square() {
        // Differential area to a parallel square centred above it: closed form
        // F = (2/pi) [ X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + Y/sqrt(1+Y^2) atan(X/sqrt(1+Y^2)) ]
        // with X = Y = a/(2h) for each quarter, times 4 quarters / 4 (Howell C-11 quarters).
        let h = 1.0;
        let poly = [
            DVec3::new(-0.5, -0.5, h),
            DVec3::new(0.5, -0.5, h),
            DVec3::new(0.5, 0.5, h),
            DVec3::new(-0.5, 0.5, h),
        ];
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &poly);
        // Corner-of-rectangle factor (Howell B-5): a = b = 0.5, c = 1 -> four of them.
        let (x, y) = (0.5 / h, 0.5 / h);
        let quarter = (1.0 / (2.0 * PI))
            * (x / (1.0 + x * x).sqrt() * (y / (1.0 + x * x).sqrt()).atan()
                + y / (1.0 + y * y).sqrt() * (x / (1.0 + y * y).sqrt()).atan());
        // Within the edge angle's polynomial (3e-8 rad per edge, four edges over 2 pi).
        assert!((f - 4.0 * quarter).abs() < 2e-8, "{f} vs {}", 4.0 * quarter);
    }

    #[test]
    fn clipping_keeps_only_the_front_half() {
        // A vertical square straddling the receiver's plane counts only above it: exactly half
        // of the factor of the same square lifted to sit wholly above (by symmetry).
        let poly = [
            DVec3::new(-0.5, 1.0, -0.5),
            DVec3::new(0.5, 1.0, -0.5),
            DVec3::new(0.5, 1.0, 0.5),
            DVec3::new(-0.5, 1.0, 0.5),
        ];
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &poly);
        assert!(f > 0.0);
        let upper = [
            DVec3::new(-0.5, 1.0, 0.0),
            DVec3::new(0.5, 1.0, 0.0),
            DVec3::new(0.5, 1.0, 0.5),
            DVec3::new(-0.5, 1.0, 0.5),
        ];
        assert!((f - point_to_polygon(DVec3::ZERO, DVec3::Z, &upper)).abs() < 1e-12);
    }

    #[test]
    fn parallel_unit_squares_match_the_closed_form() {
        // Howell C-11: unit squares facing at distance 1, F = 0.199825.
        let bottom = square(0.0);
        let top = square(1.0);
        let mut f = 0.0;
        for r in &bottom {
            for s in &top {
                let src: Vec<DVec3> = vec![s[0], s[2], s[1]];
                f += area_to_polygon(r, DVec3::Z, &src, -DVec3::Z, 4) * 0.5;
            }
        }
        assert!((f - 0.199825).abs() / 0.199825 < 0.005, "{f}");
    }

    #[test]
    fn edge_angle_matches_atan2() {
        // Against the library's atan2 over every octant and down to tiny angles: within the
        // polynomial's stated 2e-8 rad (and a little rounding).
        let mut worst = 0.0f64;
        for i in 0..=20_000 {
            let phi = PI * i as f64 / 20_000.0;
            for r in [1e-6, 1.0, 3e5] {
                let (y, x) = (r * phi.sin().abs(), r * phi.cos());
                worst = worst.max((edge_angle(y, x) - y.atan2(x)).abs());
            }
        }
        for k in 0..60 {
            let y = 10f64.powi(-k / 4);
            worst = worst.max((edge_angle(y, 1.0) - y.atan2(1.0)).abs() / y.clamp(1e-300, 1.0));
            worst = worst.max((edge_angle(y, -1.0) - y.atan2(-1.0)).abs());
        }
        assert_eq!(edge_angle(0.0, 0.0), 0.0);
        assert!(worst < 3e-8, "worst {worst}");
    }
}
