//! Direct illuminance from every light source at a point: punctual lights with one shadow ray
//! each, and emissive patches as area sources.
//!
//! An emissive patch close to the receiver gets the exact differential-area-to-polygon form
//! factor (`E = pi L F`, Lambert's contour integral) times its fractional visibility from
//! stratified shadow rays. Emitters far from the receiver, against their size, are grouped in a
//! bounding-sphere tree and summed as point sources (`E = L A cos_e cos_x / r^2`), with a few
//! shadow rays for the group: the cost per receiver grows with the log of the emitter count, not
//! the count.

//!
//! - `light`: `DirectLight` and its queries at a point; `emitter`: an emissive face.
//! - `tree`: the emitters' bounding-sphere tree and far groups summed as point sources.
//! - `cut`: a point's cut through the tree and its shadow rays.
//! - `average`: closed-form unshadowed element averages.
//! - `sky`: the sky through openings and glazing portals; sky coefficients per patch.
//! - `coplanar`, `outline`: coplanar emitting pieces as one source over their outline.
//! - `reach`, `grid`: where large groups' light can reach, on a grid of cells.
//! - `split`, `labels`: the light told apart by light group in the same pass.

mod average;
mod coplanar;
mod cut;
mod emitter;
mod grid;
mod labels;
mod light;
mod outline;
mod reach;
mod sky;
mod split;
#[cfg(test)]
mod tests;
mod tree;

pub use coplanar::join_coplanar;
pub use cut::CUT_BUDGET;
pub use emitter::{Emitter, NO_OUTLINE};
pub use labels::{GroupLabels, Split};
pub use light::{DirectLight, DirectSample, DirectSettings, Portal, MAX_PORTALS};
pub use reach::ReachSummary;
