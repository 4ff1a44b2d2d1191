//! The baked glTF, written and read back: this module owns its schema.
//!
//! A `.glb`, or a `.gltf` with a `.bin` beside it. Per vertex: `POSITION`, `NORMAL`, `COLOR_0`
//! (display colour in [0, 1], see `bake::display_colors`), `_LUMINANCE` (linear RGB exitant
//! luminance, cd/m2) and `_ILLUMINANCE` (incident illuminance, lux; with a sky also
//! `_DAYLIGHT_FACTOR`, percent). Materials keep their names, with their source parameters in
//! `extras.lambert_source_material`, and become `KHR_materials_unlit` with a white base colour,
//! so that any viewer shows `COLOR_0` as it is. The asset's `extras.lambert` say the units, the
//! settings and the solve's state. Cameras and lights come along, so that the file renders from
//! the same views.
//!
//! Written with `serde_json` rather than `gltf-json`'s builder types: the document is small
//! and flat, and the JSON reads the same as the spec. Read back with the `gltf` crate.

mod read;
mod schema;
mod write;

pub use read::read;
pub use schema::{
    Extras, SourceMaterial, ASSET_EXTRAS, DAYLIGHT_AUTONOMY, DAYLIGHT_FACTOR, DIRECT_SUN_HOURS,
    DISPLAY_COLOR, GROUP_SUFFIX, ILLUMINANCE, LIGHT_GROUP, LUMINANCE, LUX_HOURS, SOURCE_MATERIAL,
    UDI,
};
pub(super) use write::package;
pub use write::{encode, write, BakedFiles};
