//! The radiosity core: one stage of the bake a module, each taking the previous stage's value
//! and returning a new one (`pipeline::run` strings them together). No file is touched here.
//!
//! - `conform`: scene triangles split along contacts; the sides no light reaches.
//! - `scale`: the length each side is meshed against, the extent of what it sees.
//! - `mesh`: patches (one lit side of a triangle) and their quadtrees of elements.
//! - `visibility`: the one Embree scene and its ray queries (the only module naming Embree).
//! - `direct`: direct light from lamps, emissive patches, the sky and the sun at any point
//!   (the emitter tree and its cut, coplanar outlines, where groups reach, the sky).
//! - `refine`: direct light at element sample points, refined where the per-vertex bake would
//!   interpolate it wrongly; element averages.
//! - `hierarchy`: clusters of elements and the transport operator `F` over them (hierarchical
//!   radiosity's links, pull and push).
//! - `kernel`: closed-form form-factor kernels (Lambert's contour integral, solid angles).
//! - `form_factor`: the links of `F` with visibility `H_ij`.
//! - `solve`: `(I - R F) L_r = b` by Gauss-Seidel or progressive refinement, and the block
//!   Gauss-Seidel for many right-hand sides at once.
//! - `energy`: where the light went (emitted, absorbed, escaped, lost on back faces).
//! - `bake`: elements to a crack-free per-vertex mesh.
//! - `sensors`: illuminance at points, exact direct plus gathered inter-reflection.
//! - `reuse`: nearby sensors sharing their gathers (irradiance caching).
//! - `viewer`: the bake's own error, the interpolated bake against exact point readings.

pub mod bake;
pub mod conform;
pub mod direct;
pub mod display;
pub mod energy;
pub mod form_factor;
pub mod groups;
pub mod hierarchy;
pub mod kernel;
pub mod mesh;
pub mod refine;
pub mod scale;
pub mod sensors;
pub mod solve;
pub mod viewer;
pub mod visibility;
