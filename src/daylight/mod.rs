//! Outdoor light as the core reads it: the sky's luminance (`sky`), the sun's place and disk
//! (`sun`), what a pane of glass passes (`glazing`) and a weather file's hourly records
//! (`weather`). Nothing here knows the mesh; the annual simulation built on a bake is
//! `crate::annual`.

pub mod glazing;
pub mod sky;
pub mod sun;
pub mod weather;
