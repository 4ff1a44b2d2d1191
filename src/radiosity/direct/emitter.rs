//! An emissive face as a source: one lit side of a scene triangle (or coplanar pieces joined
//! into an outline) with its mean emitted luminance.

use crate::math::{DVec3, Rgb};

/// An emissive face: one side of a scene triangle with its mean emitted luminance.
#[derive(Debug, Clone)]
pub struct Emitter {
    /// The triangle, or for an outline the first of its pieces.
    pub corners: [DVec3; 3],
    /// Its normal (unit).
    pub normal: DVec3,
    /// Its centroid.
    pub centroid: DVec3,
    /// Its area, m2.
    pub area_m2: f64,
    /// Mean emitted luminance, cd/m2.
    pub luminance: Rgb,
    /// Index into `DirectLight::outlines` when this emitter is coplanar pieces joined
    /// (`radiosity::outline`), else `NO_OUTLINE`.
    pub outline: u32,
    /// The mesh face it is (an outline's first piece's; its pieces share a region, so a
    /// material): whose light group its light is (`GroupLabels`).
    pub face: u32,
}

/// `Emitter::outline` of a single triangle.
pub const NO_OUTLINE: u32 = u32::MAX;

/// An emitter's power summed over the channels (`L A`): what a member is drawn by.
pub(super) fn power_weight(em: &Emitter) -> f64 {
    (em.luminance * em.area_m2).element_sum()
}
