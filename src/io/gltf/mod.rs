//! glTF 2.0 import (`.gltf` with external or embedded buffers, and `.glb`): the node hierarchy
//! with its transforms, triangles (lists, strips, fans; indexed or not), materials and
//! `KHR_lights_punctual` lights, into one world-space [`Scene`].
//!
//! Every accessor is bounds-checked before it is read, and every position is checked to be
//! finite, so that a bad file gives an [`Error`] naming the glTF path instead of a panic.

mod check;
mod cleanup;
mod files;
mod importer;
mod lights;
mod materials;

pub use check::{
    MAX_ACCESSOR_COUNT, MAX_COORDINATE_M, MAX_LIGHT_VALUE, MAX_NODE_DEPTH, MAX_TRIANGLES,
};
pub use cleanup::SPECK_SHARE;
pub use files::files_of;
pub use importer::{ImportOptions, DEFAULT_REFLECTANCE};
pub use materials::srgb_to_linear;

use crate::error::{Error, Result, Warning};
use crate::scene::Scene;
use check::{
    check_budget, check_glb_header, check_references, check_version, describe_gltf_error, validate,
};
use cleanup::{remove_duplicates, remove_specks, warn_about_outliers};
use files::load_buffers;
use importer::Importer;
use std::collections::HashMap;
use std::path::Path;

/// The imported scene and what import had to say about the file.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The scene in world space, metres and photometric units.
    pub scene: Scene,
    /// What import had to say about the file.
    pub warnings: Vec<Warning>,
}

/// Read a `.gltf` or `.glb` file.
///
/// # Errors
/// A missing or unreadable file or buffer, malformed JSON or GLB, a failed glTF validation, an
/// accessor that reaches past its buffer, an index past the vertex count, or a non-finite
/// position: each names the file and the glTF path. An empty scene or one without any light
/// source is refused too.
pub fn import(path: &Path, options: &ImportOptions) -> Result<Imported> {
    if !(options.emissive_scale.is_finite() && options.emissive_scale >= 0.0) {
        return Err(Error::Setting {
            name: "--emissive-scale",
            message: format!(
                "must be a finite number >= 0, got {}",
                options.emissive_scale
            ),
        });
    }
    let bytes = super::read_input(path)?;
    import_bytes(&bytes, path, options)
}

/// `import` of a file's `bytes` already read (`path` names it in errors and is where its
/// external buffers and images are looked for): the fuzz targets' entry.
///
/// # Errors
/// As `import`.
// Long: the import's checks, read and cleanup in the order that keeps the gltf crates from panicking.
pub fn import_bytes(bytes: &[u8], path: &Path, options: &ImportOptions) -> Result<Imported> {
    let gltf_error = |message: String| Error::Gltf {
        path: path.to_path_buf(),
        message,
    };
    check_glb_header(bytes).map_err(gltf_error)?;
    let gltf = contained(path, "parsing", || {
        gltf::Gltf::from_slice_without_validation(bytes)
            .map_err(|e| gltf_error(describe_gltf_error(&e)))
    })?;
    check_version(&gltf.document.as_json().asset).map_err(gltf_error)?;
    check_references(gltf.document.as_json()).map_err(gltf_error)?;
    let mut early_warnings = Vec::new();
    contained(path, "validation", || {
        validate(&gltf.document, &mut early_warnings).map_err(gltf_error)
    })?;
    check_budget(&gltf.document).map_err(|(place, message)| Error::Invalid {
        path: path.to_path_buf(),
        place,
        message,
    })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let buffers = contained(path, "loading buffers", || load_buffers(path, &base, &gltf))?;
    let mut importer = Importer {
        path: path.to_path_buf(),
        document: &gltf.document,
        buffers: &buffers,
        options,
        scene: Scene::default(),
        warnings: early_warnings,
        default_material: None,
        texture_of_image: HashMap::new(),
    };
    contained(path, "reading", || {
        importer.materials(&base)?;
        importer.traverse()
    })?;
    let Importer {
        mut scene,
        warnings,
        ..
    } = importer;
    let warnings: Vec<Warning> = warnings;
    scene.update_bounds();
    scene.node_names = gltf
        .document
        .nodes()
        .map(|n| {
            n.name()
                .map(str::to_owned)
                .unwrap_or_else(|| format!("nodes[{}]", n.index()))
        })
        .collect();
    scene.mesh_names = gltf
        .document
        .meshes()
        .map(|m| {
            m.name()
                .map(str::to_owned)
                .unwrap_or_else(|| format!("meshes[{}]", m.index()))
        })
        .collect();
    let mut warnings = warnings;
    warn_about_outliers(&scene, &mut warnings);
    remove_duplicates(&mut scene, &mut warnings);
    remove_specks(&mut scene, &mut warnings);
    // Checked after every removal: a file of degenerate, repeated or speck triangles is empty.
    // A run that fails here says what import dropped on the way (its warnings are not
    // printed otherwise): a light skipped for a negative intensity explains "no light".
    let why = || {
        if warnings.is_empty() {
            return String::new();
        }
        let mut listed: Vec<String> = warnings.iter().take(3).map(|w| w.to_string()).collect();
        if warnings.len() > 3 {
            listed.push(format!("and {} more warnings", warnings.len() - 3));
        }
        format!("; import warned: {}", listed.join("; "))
    };
    if scene.triangles.is_empty() {
        return Err(Error::EmptyScene {
            path: path.to_path_buf(),
            why: why(),
        });
    }
    if options.require_light && !scene.has_light() {
        return Err(Error::NoLight {
            path: path.to_path_buf(),
            why: why(),
        });
    }
    Ok(Imported { scene, warnings })
}

/// Run `f`, turning a panic inside the gltf crates into an error naming the file: they index
/// and unwrap on inputs their validation does not catch (gltf-json 1.4's primitive hook reads
/// `accessors[POSITION]` before checking it is in range). The checks before each call refuse
/// every such input found (`check_references`, `Importer::check_accessor`); this is the boundary for the ones
/// not yet found, and the panic's own text (a crate's internals) is not shown.
fn contained<T>(path: &Path, stage: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
    crate::error::quiet_panics(f).unwrap_or_else(|| {
        Err(Error::Gltf {
            path: path.to_path_buf(),
            message: format!(
                "the glTF library failed while {stage} this file (an inconsistency Lambert's checks do not name yet); check it with the Khronos glTF validator"
            ),
        })
    })
}
