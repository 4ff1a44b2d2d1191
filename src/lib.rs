//! Lambert: a radiosity-first lighting simulator for architecture.
//!
//! glTF in (`io::gltf::import`), a physically based photometric solve in the middle
//! (`pipeline::run`: visibility, adaptive mesh, direct light, form factors, solve, bake), baked
//! glTF, sensor illuminance and a report out (`io`, `job`). Units: metres, cd/m2, lux, cd, lm;
//! linear Rec. 709 RGB per channel. See `docs/ARCHITECTURE.md` for the map:
//!
//! - `scene`: the imported scene and its light sources; `math`, `error`: the ground floor.
//! - `daylight`: the sky, the sun, glazing and weather records, which the core reads.
//! - `radiosity`: the core, one stage a module (mesh, visibility, direct light, refinement,
//!   form factors, solve, energy balance, bake, sensors).
//! - `pipeline`: the bake as the list of those stages, its settings and its report.
//! - `annual`: a weather year by daylight coefficients on a finished bake.
//! - `io`: every file format, read and written: glTF in, the baked glTF both ways, images,
//!   points and CSV, EPW, atomic output.
//! - `render`: view-independent images of a bake, with the specular pass.
//! - `study`: daylight and museum studies; `job`: the bake and render commands as library calls.
//! - `cluster`: the processes a run is spread over (one, or MPI ranks with feature `mpi`).

#![warn(missing_docs)]

pub mod annual;
pub mod cluster;
pub mod daylight;
pub mod error;
pub mod fuzz;
pub mod io;
pub mod job;
pub mod math;
pub mod pipeline;
pub mod radiosity;
pub mod render;
pub mod scene;
pub mod study;

pub use error::{Error, Result, Warning};
pub use io::gltf::{import, ImportOptions, Imported};
pub use pipeline::{run, Bake, BakeSettings, Observer, Quality, Silent};
pub use scene::Scene;
