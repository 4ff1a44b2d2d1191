//! Lambert: a radiosity-first lighting simulator for architecture.
//!
//! glTF in (`scene::gltf::import`), a physically based photometric solve in the middle
//! (`pipeline::run`: visibility, adaptive mesh, direct light, form factors, solve, bake), baked
//! glTF, sensor illuminance and a report out (`export`, `sensors`, `report`). Units: metres,
//! cd/m2, lux, cd, lm; linear Rec. 709 RGB per channel. See `docs/ARCHITECTURE.md`.

pub mod annual;
pub mod bake;
pub mod direct;
pub mod error;
pub mod export;
pub mod form_factor;
pub mod glazing;
pub mod light;
pub mod math;
pub mod mesh;
pub mod pipeline;
pub mod render;
pub mod report;
pub mod scene;
pub mod sensors;
pub mod sky;
pub mod solve;
pub mod study;
pub mod sun;
pub mod visibility;
pub mod weather;

pub use error::{Error, Result, Warning};
pub use pipeline::{run, Bake, BakeSettings, Observer, Quality, Silent};
pub use scene::gltf::{import, ImportOptions, Imported};
pub use scene::Scene;
