//! A triangle's plane as a 2D frame: where its contacts are found and it is re-triangulated.

use crate::math::{DVec2, DVec3};

/// One receiver triangle's frame: origin at its first corner, `e1` along its first edge, `e2`
/// in its plane with `e1 x e2` its normal.
pub(super) struct Frame {
    pub(super) origin: DVec3,
    pub(super) e1: DVec3,
    pub(super) e2: DVec3,
    pub(super) normal: DVec3,
    /// The corners in the frame.
    pub(super) corners: [DVec2; 3],
}

impl Frame {
    pub(super) fn of(p: &[DVec3; 3]) -> Option<Frame> {
        let normal = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let e1 = (p[1] - p[0]).normalize_or_zero();
        if normal == DVec3::ZERO || e1 == DVec3::ZERO {
            return None;
        }
        let e2 = normal.cross(e1);
        let mut f = Frame {
            origin: p[0],
            e1,
            e2,
            normal,
            corners: [DVec2::ZERO; 3],
        };
        f.corners = p.map(|q| f.local(q));
        Some(f)
    }

    pub(super) fn local(&self, q: DVec3) -> DVec2 {
        let d = q - self.origin;
        DVec2::new(d.dot(self.e1), d.dot(self.e2))
    }

    pub(super) fn world(&self, q: DVec2) -> DVec3 {
        self.origin + self.e1 * q.x + self.e2 * q.y
    }

    /// Barycentric coordinates (of corners 1 and 2) of a point of the plane.
    pub(super) fn barycentric(&self, q: DVec2) -> (f64, f64) {
        let [a, b, c] = self.corners;
        let (v0, v1, v2) = (b - a, c - a, q - a);
        let d = v0.x * v1.y - v1.x * v0.y;
        let u = (v2.x * v1.y - v1.x * v2.y) / d;
        let v = (v0.x * v2.y - v2.x * v0.y) / d;
        (u, v)
    }
}
