//! Form factors `F_ij` between elements, with fractional visibility `H_ij`, as links between
//! elements and clusters of them (`radiosity::hierarchy`), memory linear in the number of
//! elements.
//!
//! Each receiving element `i` casts `rays_per_element` rays from stratified points with a
//! cosine-weighted distribution (Malley's method): the share of rays that land on element `j`
//! estimates `F_ij H_ij` directly and costs the same whatever the scene's size, and the rays
//! also say which elements `i` can see at all. Elements facing away from each other are never
//! linked: no ray connects them. Until 036b2df, pairs that took a large share or lay close
//! got an "exact" value instead (a quadrature of Lambert's contour integral times `H_ij` from
//! visibility rays between the two). On the shared scenes' sensors against Mitsuba that made
//! the bake worse, not better: the Radiance office at medium's mesh read 0.67% RMS with every
//! pair from the rays at 128 of them, 1.14% with the 3.9 M exact pairs at 256, and 8.7% (7%
//! low) with more exact pairs; their visibility rays were not the fault (`H_ij = 1` read the
//! same). The fault was not found; the path was removed (036b2df).
//!
//! Reciprocity `A_i F_ij = A_j F_ji` is then imposed by averaging the two estimates of each
//! pair, weighted by their inverse variances (rays over area), which also lowers their noise;
//! a row that would sum past 1 (closure) is scaled back.
//!
//! Rays go by power as well as by element (`ray_budget`): an element that will send out much
//! light (a ceiling spot above a lamp, an emitter) casts rays in proportion to its
//! first-bounce flux. A sampled link carries `pi L_j` per ray hit, and one hit of a small bright
//! element by a small receiver's few rays makes a splotch of several times the receiver's true
//! light (measured: +74 lux on a 96 lux floor element beside a wall in `models/simple_room`).
//! With the bright element's own rays many, its side of the pair holds nearly all the
//! weight, and each of its hits carries a bounded quantum of flux (power-proportional shooting:
//! Shirley 1990; Neumann et al. 1994, "A new stochastic radiosity method for highly complex
//! scenes"; Bekaert 1999, ch. 5).

//!
//! - `links`: `compute`, the links between elements and clusters, and their settings and stats.
//! - `rays`: each element's rays and the rows of what they hit.
//! - `balance`: reciprocity and closure imposed together.
//! - `budget`: hemisphere rays per element (`ray_budget`).
//!
//! The closed-form kernels are `radiosity::kernel`.

mod balance;
mod budget;
mod links;
mod rays;
mod settings;

pub use budget::ray_budget;
pub use links::{compute, FormFactorStats, FormFactors};
pub use settings::FormFactorSettings;
