//! glTF 2.0 import (`.gltf` with external or embedded buffers, and `.glb`): the node hierarchy
//! with its transforms, triangles (lists, strips, fans; indexed or not), materials and
//! `KHR_lights_punctual` lights, into one world-space [`Scene`].
//!
//! Every accessor is bounds-checked before it is read, and every position is checked to be
//! finite, so that a bad file gives an [`Error`] naming the glTF path instead of a panic.

use crate::error::{Error, Result, Warning};
use crate::math::{triangle_area, DMat4, DVec2, DVec3, Rgb};
use crate::scene::light::Light;
use crate::scene::{
    Camera, Material, MaterialId, Projection, Scene, Source, Texture, TextureRef, Triangle,
    MAX_REFLECTANCE,
};
use gltf::mesh::Mode;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Diffuse reflectance given to primitives without a material. The glTF default material is
/// metallic (it would reflect nothing diffusely), which is never what an architectural model
/// without materials means.
pub const DEFAULT_REFLECTANCE: f64 = 0.5;

/// World coordinates beyond this many metres from the origin are refused: `f32` (Embree's
/// precision) resolves about 1 m there, and every value that feeds a ray must stay finite
/// through the bake's arithmetic (10,000 km; a building, a campus or a city fits many times).
pub const MAX_COORDINATE_M: f64 = 1e7;

/// Triangles a scene may instance in all, counted from the accessors before any is read: a
/// node graph that lists a child twice on each of 40 levels instances a mesh 2^40 times.
/// Fifty million is fifty times the largest scene measured on this machine (the office block,
/// 1.02 M triangles, 8 GB at medium).
pub const MAX_TRIANGLES: u64 = 50_000_000;

/// Nodes deeper than this under a root are refused (the traversal recurses once a level).
pub const MAX_NODE_DEPTH: usize = 1000;

/// Accessor elements at most (2^28): a sparse accessor without a buffer view declares its count
/// freely, and the crate allocates it whole.
pub const MAX_ACCESSOR_COUNT: usize = 1 << 28;

/// Light intensity (cd) or illuminance (lux) at most: the Sun gives about 1.3e5 lux, the
/// brightest lamps about 1e7 cd; past 1e15 a light's flux overflows `f32` outputs.
pub const MAX_LIGHT_VALUE: f64 = 1e15;

/// How to read the file.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// Multiplies emission, for files authored in other units (Radiance W/sr/m2: 179).
    pub emissive_scale: f64,
    /// Treat every material as `doubleSided`.
    pub two_sided: bool,
    /// Refuse a scene without any light source (off when a sky will light it).
    pub require_light: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            emissive_scale: 1.0,
            two_sided: false,
            require_light: true,
        }
    }
}

/// The imported scene and what import had to say about the file.
#[derive(Debug, Clone)]
pub struct Imported {
    pub scene: Scene,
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

/// glTF 2.x only: `asset.version` "2.0" (any minor version reads as 2.0, glTF 2.0 3.2) and no
/// `minVersion` past 2.0.
fn check_version(asset: &gltf::json::Asset) -> std::result::Result<(), String> {
    let major = |v: &str| v.split('.').next().and_then(|m| m.parse::<u32>().ok());
    if major(&asset.version) != Some(2) {
        return Err(format!(
            "asset.version is \"{}\": Lambert reads glTF 2.0 (convert a glTF 1.0 file with a tool such as gltf-pipeline)",
            asset.version
        ));
    }
    if let Some(min) = &asset.min_version {
        if min.as_str() != "2.0" {
            return Err(format!(
                "asset.minVersion is \"{min}\": Lambert reads glTF 2.0"
            ));
        }
    }
    Ok(())
}

/// Every mesh primitive's accessor and material indices in range, before the crate's
/// validation reads them unchecked.
fn check_references(root: &gltf::json::Root) -> std::result::Result<(), String> {
    let (accessors, materials) = (root.accessors.len(), root.materials.len());
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let place = format!("meshes[{m}].primitives[{p}]");
            let attributes = primitive.attributes.iter().map(|(key, index)| {
                let name = match key {
                    gltf::json::validation::Checked::Valid(s) => s.to_string(),
                    gltf::json::validation::Checked::Invalid => "attribute".into(),
                };
                (format!("attributes.{name}"), index.value())
            });
            let targets = primitive
                .targets
                .iter()
                .flatten()
                .enumerate()
                .flat_map(|(t, target)| {
                    [
                        ("POSITION", &target.positions),
                        ("NORMAL", &target.normals),
                        ("TANGENT", &target.tangents),
                    ]
                    .into_iter()
                    .filter_map(move |(name, index)| {
                        index.map(|i| (format!("targets[{t}].{name}"), i.value()))
                    })
                });
            let indices = primitive
                .indices
                .map(|i| ("indices".to_string(), i.value()));
            for (what, index) in attributes.chain(targets).chain(indices) {
                if index >= accessors {
                    return Err(format!(
                        "{place}.{what}: accessor {index} does not exist (the file has {accessors})"
                    ));
                }
            }
            if let Some(material) = primitive.material.map(|i| i.value()) {
                if material >= materials {
                    return Err(format!(
                        "{place}.material: material {material} does not exist (the file has {materials})"
                    ));
                }
            }
        }
    }
    Ok(())
}

/// What the scene would instance, counted from the JSON before any data is read: node chains
/// deeper than `MAX_NODE_DEPTH`, more than `MAX_TRIANGLES` triangles in all, or an accessor of
/// more than `MAX_ACCESSOR_COUNT` elements are refused (the place and the message).
fn check_budget(document: &gltf::Document) -> std::result::Result<(), (String, String)> {
    for accessor in document.accessors() {
        if accessor.count() > MAX_ACCESSOR_COUNT {
            return Err((
                format!("accessors[{}]", accessor.index()),
                format!(
                    "count {} is more than Lambert reads from one accessor ({MAX_ACCESSOR_COUNT})",
                    accessor.count()
                ),
            ));
        }
        if let Some(sparse) = accessor.sparse() {
            if sparse.count() > accessor.count() {
                return Err((
                    format!("accessors[{}].sparse", accessor.index()),
                    format!(
                        "{} sparse values for an accessor of {} elements",
                        sparse.count(),
                        accessor.count()
                    ),
                ));
            }
        }
    }
    let mesh_triangles: Vec<u64> = document
        .meshes()
        .map(|m| {
            m.primitives()
                .map(|p| {
                    let count = p
                        .indices()
                        .or_else(|| p.get(&gltf::Semantic::Positions))
                        .map_or(0, |a| a.count() as u64);
                    count / 3 + u64::from(!matches!(p.mode(), Mode::Triangles)) * count
                })
                .sum()
        })
        .collect();
    // Per node, the triangles under it and its depth, children first (an explicit stack: the
    // graph may be a deep chain or have cycles, which the traversal refuses later).
    let n = document.nodes().len();
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let (mut triangles, mut depth) = (vec![0u64; n], vec![0usize; n]);
    let mut state = vec![0u8; n]; // 0 unseen, 1 on the stack, 2 done
    for start in 0..n {
        if state[start] != 0 {
            continue;
        }
        let mut stack = vec![(start, false)];
        while let Some((k, children_done)) = stack.pop() {
            if children_done {
                let node = &nodes[k];
                let mut t = node.mesh().map_or(0, |m| mesh_triangles[m.index()]);
                let mut d = 0;
                for c in node.children() {
                    t = t.saturating_add(triangles[c.index()]);
                    d = d.max(depth[c.index()] + 1);
                }
                triangles[k] = t;
                depth[k] = d;
                state[k] = 2;
                if d > MAX_NODE_DEPTH {
                    return Err((
                        format!("nodes[{k}]"),
                        format!("the node hierarchy is more than {MAX_NODE_DEPTH} levels deep"),
                    ));
                }
                continue;
            }
            if state[k] == 2 {
                continue;
            }
            state[k] = 1;
            stack.push((k, true));
            for c in nodes[k].children() {
                match state[c.index()] {
                    0 => stack.push((c.index(), false)),
                    1 => {
                        return Err((
                            format!("nodes[{k}]"),
                            "the node hierarchy has a cycle".into(),
                        ))
                    }
                    _ => {}
                }
            }
        }
    }
    let roots = root_nodes(document);
    let total = roots
        .iter()
        .fold(0u64, |sum, &k| sum.saturating_add(triangles[k]));
    if total > MAX_TRIANGLES {
        return Err((
            "nodes".into(),
            format!(
                "the node graph instances {total} triangles, more than Lambert takes ({MAX_TRIANGLES}): are nodes listed as children more than once?"
            ),
        ));
    }
    Ok(())
}

/// The nodes the scene is walked from, by index, each as often as it is listed: the default
/// scene's, or the first scene's, or every node that is no other's child when the file has no
/// scene.
fn root_nodes(document: &gltf::Document) -> Vec<usize> {
    match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => scene.nodes().map(|r| r.index()).collect(),
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for node in document.nodes() {
                for c in node.children() {
                    is_child[c.index()] = true;
                }
            }
            (0..is_child.len()).filter(|&k| !is_child[k]).collect()
        }
    }
}

/// The files a glTF at `path` consists of: itself, the buffer and image files it names (not
/// `data:` URIs) and its luminaires' photometry files, as far as its JSON can be read; what
/// no output may overwrite.
///
/// Under MPI only rank 0 reads the file again: only it checks the outputs (`io::Outputs`).
pub fn files_of(path: &Path) -> Vec<PathBuf> {
    let mut files = vec![path.to_path_buf()];
    if !crate::cluster::is_root() {
        return files;
    }
    let Ok(bytes) = std::fs::read(path) else {
        return files;
    };
    let json = if bytes.starts_with(b"glTF") && bytes.len() >= 20 {
        let length = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
        bytes.get(20..20usize.saturating_add(length)).unwrap_or(&[])
    } else {
        &bytes[..]
    };
    let Ok(document) = serde_json::from_slice::<serde_json::Value>(json) else {
        return files;
    };
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    for list in ["buffers", "images"] {
        for item in document[list].as_array().into_iter().flatten() {
            if let Some(uri) = item["uri"].as_str().filter(|u| !u.starts_with("data:")) {
                files.push(base.join(percent_decode(uri)));
            }
        }
    }
    // Luminaires' photometry files (`extras.photometry` on nodes and lights).
    let lights = &document["extensions"]["KHR_lights_punctual"]["lights"];
    for item in document["nodes"]
        .as_array()
        .into_iter()
        .flatten()
        .chain(lights.as_array().into_iter().flatten())
    {
        if let Some(file) = item["extras"]["photometry"].as_str() {
            files.push(base.join(file));
        }
    }
    files
}

/// The gltf crate subtracts header sizes without checking them; refuse short or inconsistent
/// GLB headers before it sees them.
fn check_glb_header(bytes: &[u8]) -> std::result::Result<(), String> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    if bytes.len() < 20 {
        return Err(format!(
            "GLB file is {} bytes, shorter than its 20-byte headers",
            bytes.len()
        ));
    }
    let declared = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    if declared < 20 || declared > bytes.len() {
        return Err(format!(
            "GLB header declares {declared} bytes but the file has {}",
            bytes.len()
        ));
    }
    let json_len = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
    if 20 + json_len > declared {
        return Err(format!(
            "GLB JSON chunk of {json_len} bytes runs past the file"
        ));
    }
    Ok(())
}

/// The glTF crate's validation, except that a POSITION accessor without `min`/`max` (required
/// by the spec, but only a bounding box Lambert computes itself) is a warning, not a refusal.
fn validate(
    document: &gltf::Document,
    warnings: &mut Vec<Warning>,
) -> std::result::Result<(), String> {
    use gltf::json::validation::{Error as V, Validate};
    let root = document.as_json();
    let mut errors: Vec<(String, V)> = Vec::new();
    root.validate(root, gltf::json::Path::new, &mut |path, error| {
        errors.push((path().to_string(), error))
    });
    let (bounds, fatal): (Vec<_>, Vec<_>) = errors.into_iter().partition(|(path, e)| {
        matches!(e, V::Missing)
            && path.contains("POSITION")
            && (path.ends_with(".min") || path.ends_with(".max"))
    });
    for (path, _) in bounds.iter().filter(|(p, _)| p.ends_with(".min")) {
        warnings.push(Warning::new(
            path.trim_end_matches(".min"),
            "POSITION has no min/max bounds (required by glTF 2.0); computed from the data",
        ));
    }
    if fatal.is_empty() {
        return Ok(());
    }
    let mut parts: Vec<String> = fatal
        .iter()
        .take(4)
        .map(|(p, e)| format!("{p}: {e}"))
        .collect();
    if fatal.len() > 4 {
        parts.push(format!("and {} more", fatal.len() - 4));
    }
    Err(format!("invalid glTF: {}", parts.join("; ")))
}

fn describe_gltf_error(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Validation(errors) => {
            let mut parts: Vec<String> = errors
                .iter()
                .take(4)
                .map(|(p, err)| format!("{p}: {err}"))
                .collect();
            if errors.len() > 4 {
                parts.push(format!("and {} more", errors.len() - 4));
            }
            format!("invalid glTF: {}", parts.join("; "))
        }
        gltf::Error::Deserialize(e) => format!("malformed glTF JSON: {e}"),
        other => format!("cannot read glTF: {other}"),
    }
}

/// The buffers' bytes: the GLB's binary chunk, `data:` URIs, and files beside the glTF (read by
/// rank 0 alone under MPI, `io::read_input`), each at least its declared length and padded to
/// a multiple of 4 bytes (as accessors' alignment expects; the gltf crate does the same).
fn load_buffers(path: &Path, base: &Path, gltf: &gltf::Gltf) -> Result<Vec<gltf::buffer::Data>> {
    let mut buffers = Vec::new();
    for buffer in gltf.document.buffers() {
        let place = format!("buffers[{}]", buffer.index());
        let invalid = |message: String| Error::Invalid {
            path: path.to_path_buf(),
            place: place.clone(),
            message,
        };
        let mut data = match buffer.source() {
            gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => {
                let file = base.join(percent_decode(uri));
                read_referenced(&file).map_err(|e| {
                    invalid(match e {
                        Referenced::Missing => {
                            format!("buffer file '{}' is missing", file.display())
                        }
                        Referenced::Unreadable(text) => {
                            format!("cannot read buffer file '{}': {text}", file.display())
                        }
                    })
                })?
            }
            source => {
                gltf::buffer::Data::from_source_and_blob(source, None, &mut gltf.blob.clone())
                    .map_err(|e| invalid(format!("cannot load buffer data: {e}")))?
                    .0
            }
        };
        if data.len() < buffer.length() {
            return Err(invalid(format!(
                "buffer declares {} bytes but its data has {}",
                buffer.length(),
                data.len()
            )));
        }
        data.resize(data.len().next_multiple_of(4), 0);
        buffers.push(gltf::buffer::Data(data));
    }
    Ok(buffers)
}

/// Why a file a glTF names could not be read.
enum Referenced {
    /// Missing, or not a regular file (a device such as /dev/zero, or a folder, would be read
    /// without end).
    Missing,
    Unreadable(String),
}

/// A file a glTF names (a buffer or an image), read by rank 0 alone under MPI.
fn read_referenced(file: &Path) -> std::result::Result<Vec<u8>, Referenced> {
    const MISSING: &str = "\u{0}missing";
    crate::cluster::read_at_root(|| {
        if !file.is_file() {
            return Err(MISSING.into());
        }
        std::fs::read(file).map_err(|e| e.to_string())
    })
    .map_err(|text| match text.as_str() {
        MISSING => Referenced::Missing,
        _ => Referenced::Unreadable(text),
    })
}

fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        // From the bytes, not a slice of the string: "%é" would cut a character in two.
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(hi), Some(lo)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((hi * 16 + lo) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A light node's photometry and what multiplies it (`Importer::luminaire`).
struct Luminaire {
    photometry: std::sync::Arc<crate::scene::photometry::Photometry>,
    /// Dimming times maintenance factor.
    factor: f64,
    /// Per channel, replacing colour and factors (a baked file's).
    scale: Option<Rgb>,
    group: Option<std::sync::Arc<str>>,
}

struct Importer<'a> {
    path: PathBuf,
    document: &'a gltf::Document,
    buffers: &'a [gltf::buffer::Data],
    options: &'a ImportOptions,
    scene: Scene,
    warnings: Vec<Warning>,
    default_material: Option<MaterialId>,
    texture_of_image: HashMap<usize, usize>,
}

impl<'a> Importer<'a> {
    fn invalid(&self, place: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Invalid {
            path: self.path.clone(),
            place: place.into(),
            message: message.into(),
        }
    }

    fn warn(&mut self, place: impl Into<String>, message: impl Into<String>) {
        self.warnings.push(Warning::new(place, message));
    }

    /// Convert every material; textures are decoded only when a material uses them. (About 100
    /// lines: the glTF fields of a material one after another, each with its own warning.)
    fn materials(&mut self, base: &Path) -> Result<()> {
        for material in self.document.materials() {
            let place = format!("materials[{}]", material.index().unwrap_or(0));
            let pbr = material.pbr_metallic_roughness();
            let factor = pbr.base_color_factor();
            let metallic_factor = pbr.metallic_factor();
            if !(0.0..=1.0).contains(&metallic_factor) {
                self.warn(
                    &place,
                    format!(
                        "metallicFactor {metallic_factor} is outside [0, 1] (glTF 2.0); clamped"
                    ),
                );
            }
            let metallic = metallic_factor.clamp(0.0, 1.0) as f64;
            let mut reflectance =
                Rgb::new(factor[0] as f64, factor[1] as f64, factor[2] as f64) * (1.0 - metallic);
            if !reflectance.is_finite() || reflectance.min_element() < 0.0 {
                self.warn(&place, format!("baseColorFactor {factor:?} has negative or non-finite channels; clamped to [0, 1)"));
                reflectance = reflectance.max(Rgb::ZERO);
                if !reflectance.is_finite() {
                    reflectance = Rgb::ZERO;
                }
            }
            let transmission = material
                .transmission()
                .map(|t| t.transmission_factor() as f64)
                .unwrap_or(0.0);
            if transmission > 0.0 {
                // A pane: what it transmits is not diffused. Light through it from the sky,
                // the sun and light sources is transported (daylight::glazing); inter-reflected light
                // that reaches it leaves the solve there.
                reflectance *= 1.0 - transmission.min(1.0);
                self.warn(
                    &place,
                    format!("KHR_materials_transmission {transmission}: glazing; direct light, sky and sun pass it with the Fresnel transmittance of a pane; of inter-reflected light it returns the Fresnel share (about 15% at index 1.5) diffusely and lets the rest out"),
                );
            }
            if reflectance.max_element() >= 1.0 {
                self.warn(
                    &place,
                    format!(
                        "diffuse reflectance {:.4} {:.4} {:.4} reaches 1 (a surface that creates energy); clamped to {MAX_REFLECTANCE}",
                        reflectance.x, reflectance.y, reflectance.z
                    ),
                );
                reflectance = reflectance.min(Rgb::splat(MAX_REFLECTANCE));
            }
            let strength = material.emissive_strength().unwrap_or(1.0) as f64;
            let e = material.emissive_factor();
            let mut emission = Rgb::new(e[0] as f64, e[1] as f64, e[2] as f64)
                * strength
                * self.options.emissive_scale;
            if !emission.is_finite() || emission.min_element() < 0.0 {
                self.warn(
                    &place,
                    format!("emission {emission:?} is negative or not finite; set to 0"),
                );
                emission = Rgb::ZERO;
            }
            if emission.max_element() > MAX_LIGHT_VALUE {
                self.warn(
                    &place,
                    format!(
                        "emitted luminance {:.3e} cd/m2 is more than {MAX_LIGHT_VALUE:.0e} (the Sun's disc is 1.6e9); set to 0",
                        emission.max_element()
                    ),
                );
                emission = Rgb::ZERO;
            }
            let reflectance_texture = match pbr.base_color_texture() {
                Some(info) => self.texture(
                    base,
                    &info,
                    &format!("{place}.pbrMetallicRoughness.baseColorTexture"),
                )?,
                None => None,
            };
            let emission_texture = match material.emissive_texture() {
                Some(info) => self.texture(base, &info, &format!("{place}.emissiveTexture"))?,
                None => None,
            };
            self.scene.materials.push(Material {
                name: material
                    .name()
                    .map(str::to_owned)
                    .unwrap_or_else(|| place.clone()),
                reflectance,
                reflectance_texture,
                emission,
                emission_texture,
                double_sided: material.double_sided() || self.options.two_sided,
                base_color_factor: factor.map(|c| c as f64),
                metallic,
                roughness: pbr.roughness_factor() as f64,
                transmission,
                normal_transmittance: None,
                ior: material.ior().unwrap_or(1.5) as f64,
                specular: material
                    .specular()
                    .map(|s| s.specular_factor() as f64)
                    .unwrap_or(1.0),
            });
        }
        Ok(())
    }

    /// The texture a material uses, its image decoded once. An image that cannot be read or
    /// decoded is an error naming it: its colours set a reflectance or an emission, which Lambert
    /// does not guess.
    fn texture(
        &mut self,
        base: &Path,
        info: &gltf::texture::Info,
        place: &str,
    ) -> Result<Option<TextureRef>> {
        if info.texture_transform().is_some() {
            self.warn(place, "KHR_texture_transform is ignored");
        }
        let image = info.texture().source();
        let image_index = image.index();
        if let Some(&texture) = self.texture_of_image.get(&image_index) {
            return Ok(Some(TextureRef {
                texture,
                tex_coord: info.tex_coord(),
            }));
        }
        let image_place = format!("images[{image_index}]");
        let data = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                let file = base.join(percent_decode(uri));
                let bytes = read_referenced(&file).map_err(|e| {
                    self.invalid(
                        &image_place,
                        match e {
                            Referenced::Missing => format!(
                                "'{}' (used by {place}) is missing or not a regular file",
                                file.display()
                            ),
                            Referenced::Unreadable(text) => format!(
                                "cannot read '{}' (used by {place}): {text}",
                                file.display()
                            ),
                        },
                    )
                })?;
                image_data(&bytes)
            }
            source => gltf::image::Data::from_source(source, Some(base), self.buffers)
                .map_err(|e| e.to_string()),
        }
        .map_err(|e| {
            self.invalid(
                &image_place,
                format!("cannot be decoded ({e}); {place} uses it"),
            )
        })?;
        let Some(texture) = decode_srgb(&data) else {
            self.warn(
                place,
                format!(
                    "image format {:?} is not supported; texture ignored",
                    data.format
                ),
            );
            return Ok(None);
        };
        self.scene.textures.push(texture);
        let index = self.scene.textures.len() - 1;
        self.texture_of_image.insert(image_index, index);
        Ok(Some(TextureRef {
            texture: index,
            tex_coord: info.tex_coord(),
        }))
    }

    fn default_material(&mut self) -> MaterialId {
        if let Some(id) = self.default_material {
            return id;
        }
        self.scene.materials.push(Material {
            name: "lambert_default".into(),
            reflectance: Rgb::splat(DEFAULT_REFLECTANCE),
            reflectance_texture: None,
            emission: Rgb::ZERO,
            emission_texture: None,
            double_sided: self.options.two_sided,
            base_color_factor: [1.0; 4],
            metallic: 0.0,
            roughness: 1.0,
            transmission: 0.0,
            normal_transmittance: None,
            ior: 1.5,
            specular: 1.0,
        });
        let id = MaterialId(self.scene.materials.len() as u32 - 1);
        self.default_material = Some(id);
        id
    }

    /// Walk the default scene (or the first, or every root node when the file has no scene).
    fn traverse(&mut self) -> Result<()> {
        let nodes: Vec<gltf::Node> = self.document.nodes().collect();
        let mut on_path = vec![false; nodes.len()];
        for k in root_nodes(self.document) {
            self.node(&nodes[k], DMat4::IDENTITY, &mut on_path)?;
        }
        Ok(())
    }

    fn node(&mut self, node: &gltf::Node, parent: DMat4, on_path: &mut Vec<bool>) -> Result<()> {
        let place = format!("nodes[{}]", node.index());
        if on_path[node.index()] {
            return Err(self.invalid(place, "the node hierarchy has a cycle"));
        }
        on_path[node.index()] = true;
        let local = glam::Mat4::from_cols_array_2d(&node.transform().matrix()).as_dmat4();
        let world_from_node = parent * local;
        if !world_from_node.is_finite() {
            return Err(self.invalid(place, "the node transform is not finite"));
        }
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                self.primitive(node.index(), &mesh, &primitive, &world_from_node)?;
            }
        }
        if let Some(light) = node.light() {
            let luminaire = self.luminaire(node, &light, &place)?;
            let name = light.name().or(node.name()).unwrap_or("").to_string();
            self.light(&light, &world_from_node, &place, luminaire, name);
        }
        if let Some(camera) = node.camera() {
            let projection = match camera.projection() {
                gltf::camera::Projection::Perspective(p) => Projection::Perspective {
                    yfov: p.yfov() as f64,
                },
                gltf::camera::Projection::Orthographic(o) => Projection::Orthographic {
                    ymag: o.ymag() as f64,
                },
            };
            let forward = world_from_node
                .transform_vector3(DVec3::NEG_Z)
                .normalize_or_zero();
            let up = world_from_node
                .transform_vector3(DVec3::Y)
                .normalize_or_zero();
            if forward == DVec3::ZERO || up == DVec3::ZERO {
                self.warn(&place, "camera transform is singular; camera skipped");
            } else {
                self.scene.cameras.push(Camera {
                    name: camera
                        .name()
                        .or(node.name())
                        .map(str::to_owned)
                        .unwrap_or_else(|| format!("camera{}", self.scene.cameras.len())),
                    position: world_from_node.transform_point3(DVec3::ZERO),
                    forward,
                    up,
                    projection,
                });
            }
        }
        for child in node.children() {
            self.node(&child, world_from_node, on_path)?;
        }
        on_path[node.index()] = false;
        Ok(())
    }

    /// A light node's photometry, from `extras.photometry` on the node (or on the light): an
    /// IES or EULUMDAT file relative to the glTF, with optional `dimming` and
    /// `maintenance_factor` (each in (0, 1]), `group` (a name), and `scale` (per channel, as
    /// `lambert bake` writes it: replaces colour and factors).
    fn luminaire(
        &mut self,
        node: &gltf::Node,
        light: &gltf::khr_lights_punctual::Light,
        place: &str,
    ) -> Result<Option<Luminaire>> {
        let parse = |raw: &Option<Box<serde_json::value::RawValue>>| {
            raw.as_ref()
                .and_then(|r| serde_json::from_str::<serde_json::Value>(r.get()).ok())
                .filter(|v| v.get("photometry").is_some())
        };
        let (extras, where_) = match (parse(node.extras()), parse(light.extras())) {
            (Some(e), _) => (e, format!("{place}.extras")),
            (None, Some(e)) => (
                e,
                format!(
                    "{place}.KHR_lights_punctual.light[{}].extras",
                    light.index()
                ),
            ),
            (None, None) => return Ok(None),
        };
        let Some(file) = extras["photometry"].as_str() else {
            return Err(self.invalid(
                format!("{where_}.photometry"),
                "must be a file name (a string)",
            ));
        };
        let folder = self.path.parent().unwrap_or(Path::new("."));
        let path = folder.join(file);
        // A baked file carries its luminaires' photometry (`photometry_text`), so that it
        // keeps them wherever it is moved; the file named is then only their name.
        let photometry = match extras.get("photometry_text").and_then(|t| t.as_str()) {
            Some(text) => crate::scene::photometry::Photometry::parse(text, &path),
            None => super::luminaires::read_photometry(&path),
        }
        .map_err(|e| self.invalid(format!("{where_}.photometry"), e.to_string()))?;
        let mut factor = 1.0;
        for key in ["dimming", "maintenance_factor"] {
            if let Some(v) = extras.get(key) {
                match v.as_f64() {
                    Some(f) if f > 0.0 && f <= 1.0 => factor *= f,
                    _ => {
                        return Err(self.invalid(
                            format!("{where_}.{key}"),
                            format!("must be a number in (0, 1], got {v}"),
                        ))
                    }
                }
            }
        }
        let scale = match extras.get("scale") {
            None => None,
            Some(v) => {
                let c: Option<Vec<f64>> = v
                    .as_array()
                    .map(|a| a.iter().filter_map(|x| x.as_f64()).collect());
                match c {
                    Some(c) if c.len() == 3 && c.iter().all(|x| x.is_finite() && *x >= 0.0) => {
                        Some(Rgb::new(c[0], c[1], c[2]))
                    }
                    _ => {
                        return Err(
                            self.invalid(format!("{where_}.scale"), "must be three numbers >= 0")
                        )
                    }
                }
            }
        };
        let group = match extras.get("group") {
            None => None,
            Some(g) => match g.as_str() {
                Some(name) => Some(std::sync::Arc::from(name)),
                None => {
                    return Err(self.invalid(format!("{where_}.group"), "must be a name (a string)"))
                }
            },
        };
        Ok(Some(Luminaire {
            photometry: std::sync::Arc::new(photometry),
            factor,
            scale,
            group,
        }))
    }

    fn light(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        world_from_node: &DMat4,
        place: &str,
        luminaire: Option<Luminaire>,
        name: String,
    ) {
        let color = light.color();
        let color = Rgb::new(color[0] as f64, color[1] as f64, color[2] as f64);
        let intensity = light.intensity() as f64;
        let place = format!("{place}.KHR_lights_punctual.light[{}]", light.index());
        if !(intensity.is_finite()
            && intensity >= 0.0
            && color.is_finite()
            && color.min_element() >= 0.0)
        {
            self.warn(
                place,
                "light intensity or colour is negative or not finite; light skipped",
            );
            return;
        }
        if light.range().is_some() {
            self.warn(
                &place,
                "light range is ignored: light follows the inverse-square law to any distance",
            );
        }
        if (color * intensity).max_element() > MAX_LIGHT_VALUE {
            self.warn(
                place,
                format!(
                    "light intensity {intensity:.3e} is more than {MAX_LIGHT_VALUE:.0e} (cd or lux); light skipped"
                ),
            );
            return;
        }
        let position = world_from_node.transform_point3(DVec3::ZERO);
        if position.abs().max_element() > MAX_COORDINATE_M {
            self.warn(
                place,
                format!(
                    "light at {position:?} m is further than {MAX_COORDINATE_M:.0e} m from the origin; light skipped"
                ),
            );
            return;
        }
        let direction = world_from_node
            .transform_vector3(DVec3::NEG_Z)
            .normalize_or_zero();
        let value = color * intensity;
        if let Some(l) = luminaire {
            if matches!(light.kind(), gltf::khr_lights_punctual::Kind::Directional) {
                self.warn(
                    &place,
                    "a directional light cannot carry photometry; photometry ignored",
                );
            } else {
                let nadir = direction;
                let c0 = world_from_node.transform_vector3(DVec3::X);
                let c0 = (c0 - nadir * c0.dot(nadir)).normalize_or_zero();
                if nadir == DVec3::ZERO || c0 == DVec3::ZERO {
                    self.warn(
                        place,
                        "luminaire frame is degenerate (singular transform); light skipped",
                    );
                    return;
                }
                let scale = l
                    .scale
                    .unwrap_or(color * (l.factor * l.photometry.tilt_factor_aimed(nadir)));
                if matches!(light.kind(), gltf::khr_lights_punctual::Kind::Spot { .. }) {
                    self.warn(
                        &place,
                        "a spot light with photometry: the cone is ignored, the photometry rules",
                    );
                }
                self.scene.push_light(
                    Light::Goniometric {
                        position,
                        nadir,
                        c0,
                        photometry: l.photometry,
                        scale,
                        group: l.group,
                    },
                    name,
                );
                return;
            }
        }
        let light = match light.kind() {
            gltf::khr_lights_punctual::Kind::Point => Light::Point {
                position,
                intensity_cd: value,
            },
            gltf::khr_lights_punctual::Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                // glTF 2.0 (KHR_lights_punctual): 0 <= inner < outer <= pi/2.
                let (inner, outer) = (inner_cone_angle as f64, outer_cone_angle as f64);
                let outer_cone = outer.clamp(1e-6, std::f64::consts::FRAC_PI_2);
                let inner_cone = inner.clamp(0.0, outer_cone);
                if !(0.0 <= inner && inner < outer && outer <= std::f64::consts::FRAC_PI_2) {
                    self.warn(
                        &place,
                        format!(
                            "spot cone angles inner {inner} and outer {outer} rad break 0 <= inner < outer <= pi/2; taken as {inner_cone} and {outer_cone}"
                        ),
                    );
                }
                Light::Spot {
                    position,
                    direction,
                    intensity_cd: value,
                    inner_cone,
                    outer_cone,
                }
            }
            gltf::khr_lights_punctual::Kind::Directional => Light::Directional {
                direction,
                illuminance_lux: value,
                angular_radius: 0.0,
            },
        };
        if direction == DVec3::ZERO && !matches!(light, Light::Point { .. }) {
            self.warn(
                place,
                "light direction is degenerate (singular transform); light skipped",
            );
            return;
        }
        self.scene.push_light(light, name);
    }

    /// Check that `accessor` has one of the component types and the element type the glTF
    /// specification allows for its use (3.7.2.1: the crate's readers assume them and panic on
    /// others), and that it lies inside its buffer view and buffer.
    fn check_accessor(
        &self,
        accessor: &gltf::Accessor,
        place: &str,
        types: &[gltf::accessor::DataType],
        dimensions: gltf::accessor::Dimensions,
    ) -> Result<()> {
        if !(types.contains(&accessor.data_type()) && accessor.dimensions() == dimensions) {
            let allowed: Vec<String> = types.iter().map(|t| format!("{t:?}")).collect();
            return Err(self.invalid(
                place,
                format!(
                    "accessors[{}] is {:?} {:?}; glTF 2.0 requires {dimensions:?} of {}",
                    accessor.index(),
                    accessor.dimensions(),
                    accessor.data_type(),
                    allowed.join(" or ")
                ),
            ));
        }
        let Some(view) = accessor.view() else {
            if accessor.sparse().is_some() {
                return Ok(());
            }
            return Err(self.invalid(
                place,
                format!("accessors[{}] has no bufferView", accessor.index()),
            ));
        };
        let element = accessor.size();
        let stride = view.stride().unwrap_or(element).max(element);
        let count = accessor.count();
        let needed = if count == 0 {
            0
        } else {
            accessor.offset() + stride * (count - 1) + element
        };
        if needed > view.length() {
            return Err(self.invalid(
                place,
                format!(
                    "accessors[{}] needs {needed} bytes of bufferViews[{}] but the view has {}",
                    accessor.index(),
                    view.index(),
                    view.length()
                ),
            ));
        }
        let buffer_len = self
            .buffers
            .get(view.buffer().index())
            .map(|b| b.len())
            .unwrap_or(0);
        if view.offset() + view.length() > buffer_len {
            return Err(self.invalid(
                place,
                format!(
                    "bufferViews[{}] reaches byte {} of buffers[{}], which has {buffer_len}",
                    view.index(),
                    view.offset() + view.length(),
                    view.buffer().index()
                ),
            ));
        }
        Ok(())
    }

    /// One primitive's triangles into the scene, in world space (points and lines are skipped
    /// with a warning, as are degenerate triangles).
    fn primitive(
        &mut self,
        node_index: usize,
        mesh: &gltf::Mesh,
        primitive: &gltf::Primitive,
        world_from_node: &DMat4,
    ) -> Result<()> {
        let place = format!("meshes[{}].primitives[{}]", mesh.index(), primitive.index());
        let mode = primitive.mode();
        if matches!(
            mode,
            Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
        ) {
            self.warn(
                &place,
                format!("{mode:?} primitive skipped: only triangles take part in lighting"),
            );
            return Ok(());
        }
        let Some(position_accessor) = primitive.get(&gltf::Semantic::Positions) else {
            self.warn(&place, "primitive without POSITION skipped");
            return Ok(());
        };
        use gltf::accessor::{DataType, Dimensions};
        let position_place = format!("{place}.attributes.POSITION");
        self.check_accessor(
            &position_accessor,
            &position_place,
            &[DataType::F32],
            Dimensions::Vec3,
        )?;
        if let Some(indices) = primitive.indices() {
            let indices_place = format!("{place}.indices");
            self.check_accessor(
                &indices,
                &indices_place,
                &[DataType::U8, DataType::U16, DataType::U32],
                Dimensions::Scalar,
            )?;
        }
        let material = match primitive.material().index() {
            Some(i) => MaterialId(i as u32),
            None => {
                let id = self.default_material();
                self.warn(
                    &place,
                    format!("no material: diffuse grey of reflectance {DEFAULT_REFLECTANCE} used"),
                );
                id
            }
        };
        let (positions, indices) = self.vertices(primitive, &position_accessor, &place)?;
        let uv_sets = self.uv_sets(primitive, material, positions.len(), &place)?;
        let world: Vec<DVec3> = positions
            .iter()
            .map(|p| {
                world_from_node.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            })
            .collect();
        if let Some(far) = world
            .iter()
            .position(|p| p.abs().max_element() > MAX_COORDINATE_M)
        {
            return Err(self.invalid(
                format!("{place}.attributes.POSITION"),
                format!(
                    "vertex {far} lies at {:?} m in the world (node {node_index}), further than {MAX_COORDINATE_M:.0e} m from the origin",
                    world[far]
                ),
            ));
        }
        let source = Source {
            node: node_index as u32,
            mesh: mesh.index() as u32,
            primitive: primitive.index() as u32,
        };
        // A mirroring transform reverses the winding (glTF 2.0, 3.7.4).
        let flip = world_from_node.determinant() < 0.0;
        let corners = triangle_corners(mode, &indices);
        self.push_triangles(corners, flip, &world, &uv_sets, material, source, &place);
        Ok(())
    }

    /// The positions (all finite, as many as declared) and the indices (all in range; the
    /// vertices in order when the primitive has none).
    fn vertices(
        &self,
        primitive: &gltf::Primitive,
        position_accessor: &gltf::Accessor,
        place: &str,
    ) -> Result<(Vec<[f32; 3]>, Vec<u32>)> {
        let buffers = self.buffers;
        let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let positions: Vec<[f32; 3]> = reader
            .read_positions()
            .map(|it| it.collect())
            .ok_or_else(|| self.invalid(place, "POSITION cannot be read"))?;
        if positions.len() != position_accessor.count() {
            return Err(self.invalid(
                format!("{place}.attributes.POSITION"),
                format!(
                    "read {} positions of the {} declared",
                    positions.len(),
                    position_accessor.count()
                ),
            ));
        }
        if let Some(bad) = positions
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(self.invalid(
                format!("{place}.attributes.POSITION"),
                format!(
                    "vertex {bad} has a non-finite coordinate {:?}",
                    positions[bad]
                ),
            ));
        }
        let vertex_count = positions.len();
        let indices: Vec<u32> = match reader.read_indices() {
            Some(it) => it.into_u32().collect(),
            None => (0..vertex_count as u32).collect(),
        };
        if let Some(bad) = indices.iter().position(|&i| i as usize >= vertex_count) {
            return Err(self.invalid(
                format!("{place}.indices"),
                format!(
                    "index {bad} is {}, past the {vertex_count} vertices",
                    indices[bad]
                ),
            ));
        }
        Ok((positions, indices))
    }

    /// The texture coordinate sets the material's textures need, `TEXCOORD_0` up to the highest
    /// used; a missing or short set reads (0, 0) everywhere, with a warning if a texture uses it.
    fn uv_sets(
        &mut self,
        primitive: &gltf::Primitive,
        material: MaterialId,
        vertex_count: usize,
        place: &str,
    ) -> Result<Vec<Vec<[f32; 2]>>> {
        let mat = &self.scene.materials[material.0 as usize];
        let needed_sets: Vec<u32> = [mat.reflectance_texture, mat.emission_texture]
            .iter()
            .flatten()
            .map(|t| t.tex_coord)
            .collect();
        let Some(max_set) = needed_sets.iter().copied().max() else {
            return Ok(Vec::new());
        };
        let buffers = self.buffers;
        let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let mut uv_sets: Vec<Vec<[f32; 2]>> = Vec::new();
        for set in 0..=max_set {
            let uvs: Option<Vec<[f32; 2]>> = match primitive.get(&gltf::Semantic::TexCoords(set)) {
                Some(acc) => {
                    use gltf::accessor::{DataType, Dimensions};
                    let uv_place = format!("{place}.attributes.TEXCOORD_{set}");
                    self.check_accessor(
                        &acc,
                        &uv_place,
                        &[DataType::F32, DataType::U8, DataType::U16],
                        Dimensions::Vec2,
                    )?;
                    reader.read_tex_coords(set).map(|t| t.into_f32().collect())
                }
                None => None,
            };
            match uvs {
                Some(uvs) if uvs.len() == vertex_count => uv_sets.push(uvs),
                _ => {
                    if needed_sets.contains(&set) {
                        self.warn(
                            place,
                            format!("TEXCOORD_{set} is missing; its texture reads its first texel"),
                        );
                    }
                    uv_sets.push(vec![[0.0, 0.0]; vertex_count]);
                }
            }
        }
        Ok(uv_sets)
    }

    /// The triangles of `corners` (indices into `world`), wound the other way with `flip`;
    /// degenerate ones are counted and skipped.
    #[allow(clippy::too_many_arguments)]
    fn push_triangles(
        &mut self,
        corners: Vec<[u32; 3]>,
        flip: bool,
        world: &[DVec3],
        uv_sets: &[Vec<[f32; 2]>],
        material: MaterialId,
        source: Source,
        place: &str,
    ) {
        let mut degenerate = 0usize;
        for mut c in corners {
            if flip {
                c.swap(1, 2);
            }
            let p = [
                world[c[0] as usize],
                world[c[1] as usize],
                world[c[2] as usize],
            ];
            let longest = (p[1] - p[0])
                .length()
                .max((p[2] - p[1]).length())
                .max((p[0] - p[2]).length());
            let area = triangle_area(p[0], p[1], p[2]);
            // Relative test: collinear or repeated corners, whatever the model's scale.
            if !(area > 1e-10 * longest * longest) {
                degenerate += 1;
                continue;
            }
            let uvs = uv_sets
                .iter()
                .map(|set| {
                    c.map(|i| DVec2::new(set[i as usize][0] as f64, set[i as usize][1] as f64))
                })
                .collect();
            self.scene.triangles.push(Triangle {
                positions: p,
                uvs,
                material,
                source,
            });
        }
        if degenerate > 0 {
            self.warn(
                place,
                format!("{degenerate} degenerate (zero-area) triangles skipped"),
            );
        }
    }
}

/// Drop triangles that repeat another one exactly (same corners, same facing): light would
/// land on both copies where only one surface exists. Back-to-back pairs (opposite facing)
/// are two surfaces and stay.
fn remove_duplicates(scene: &mut Scene, warnings: &mut Vec<Warning>) {
    let weld = 1e-7 * scene.diagonal().max(f64::MIN_POSITIVE);
    let key = |p: DVec3| (p / weld).round().as_i64vec3().to_array();
    let mut seen: HashMap<[[i64; 3]; 3], usize> = HashMap::new();
    let mut removed: HashMap<(u32, u32), usize> = HashMap::new();
    let before = scene.triangles.len();
    let mut kept = Vec::with_capacity(before);
    for t in scene.triangles.drain(..) {
        let k = t.positions.map(key);
        // Rotate so the smallest corner leads: one key per cyclic order (same facing).
        let lead = (0..3).min_by_key(|&i| k[i]).unwrap_or(0);
        let canonical = [k[lead], k[(lead + 1) % 3], k[(lead + 2) % 3]];
        if seen.insert(canonical, kept.len()).is_some() {
            *removed
                .entry((t.source.mesh, t.source.primitive))
                .or_default() += 1;
            continue;
        }
        kept.push(t);
    }
    scene.triangles = kept;
    let mut places: Vec<_> = removed.into_iter().collect();
    places.sort();
    for ((mesh, primitive), count) in places {
        warnings.push(Warning::new(
            format!("meshes[{mesh}].primitives[{primitive}]"),
            format!("{count} triangles repeat another triangle exactly (same corners, same facing) and were removed"),
        ));
    }
}

/// A triangle whose longest edge is under this share of the scene's diagonal is a speck.
pub const SPECK_SHARE: f64 = 1e-5;

/// Name the vertices far outside the scene's body (`Scene::outliers`), a warning per glTF
/// primitive: the scale the bake takes (element sizes, ray offsets, the speck limit) follows the
/// body, but the stray triangles stay in the scene, and are most often an export's mistake.
fn warn_about_outliers(scene: &Scene, warnings: &mut Vec<Warning>) {
    let mut by_primitive: std::collections::BTreeMap<(u32, u32), (usize, DVec3)> =
        std::collections::BTreeMap::new();
    for (t, c) in scene.outliers() {
        let tri = &scene.triangles[t];
        let entry = by_primitive
            .entry((tri.source.mesh, tri.source.primitive))
            .or_insert((0, tri.positions[c]));
        entry.0 += 1;
    }
    for ((mesh, primitive), (count, first)) in by_primitive {
        warnings.push(Warning::new(
            format!("meshes[{mesh}].primitives[{primitive}]"),
            format!(
                "{count} triangle corners lie far outside the rest of the scene (the first at {:.3}, {:.3}, {:.3} m; the rest spans {:.3} to {:.3} m): a stray vertex? Sizes follow the rest (diagonal {:.2} m)",
                first.x,
                first.y,
                first.z,
                scene.body_min,
                scene.body_max,
                scene.diagonal()
            ),
        ));
    }
}

/// Drop specks: triangles whose longest edge is under `SPECK_SHARE` of the scene's diagonal
/// (0.1 mm in a 10 m room), a thousandth of the smallest element any quality makes. No mesh can
/// resolve them and their area is nothing, but each costs what any triangle costs in every
/// stage, and clusters of them make the contact search quadratic: the shared conference room
/// holds 179,200 (54% of its triangles), collapsed into a few spots of a few centimetres, and
/// its draft bake spent over 8 minutes finding their contacts with one another. The warning
/// names each primitive, how many were dropped and their area.
fn remove_specks(scene: &mut Scene, warnings: &mut Vec<Warning>) {
    let limit = SPECK_SHARE * scene.diagonal();
    let mut removed: HashMap<(u32, u32), (usize, f64)> = HashMap::new();
    scene.triangles.retain(|t| {
        let p = t.positions;
        let longest = (0..3)
            .map(|k| (p[(k + 1) % 3] - p[k]).length())
            .fold(0.0, f64::max);
        if longest >= limit {
            return true;
        }
        let r = removed
            .entry((t.source.mesh, t.source.primitive))
            .or_default();
        r.0 += 1;
        r.1 += triangle_area(p[0], p[1], p[2]);
        false
    });
    if removed.is_empty() {
        return;
    }
    scene.update_bounds();
    let mut places: Vec<_> = removed.into_iter().collect();
    places.sort_by_key(|p| p.0);
    for ((mesh, primitive), (count, area)) in places {
        warnings.push(Warning::new(
            format!("meshes[{mesh}].primitives[{primitive}]"),
            format!(
                "{count} triangles smaller than {:.2} mm (longest edge under {SPECK_SHARE:e} of the scene's diagonal; {:.3} mm2 in all) were left out: no mesh can resolve them",
                limit * 1e3,
                area * 1e6
            ),
        ));
    }
}

/// Vertex index triples of a triangle primitive, following the glTF 2.0 topology rules.
fn triangle_corners(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
            .map(|i| {
                // p_i = {v_i, v_(i + (1 + i % 2)), v_(i + (2 - i % 2))}
                [indices[i], indices[i + 1 + i % 2], indices[i + 2 - i % 2]]
            })
            .collect(),
        Mode::TriangleFan => (0..indices.len().saturating_sub(2))
            .map(|i| [indices[i + 1], indices[i + 2], indices[0]])
            .collect(),
        _ => indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
    }
}

/// An image file's pixels, as the gltf crate gives them (PNG or JPEG, told by its first bytes).
fn image_data(bytes: &[u8]) -> std::result::Result<gltf::image::Data, String> {
    use gltf::image::Format;
    use image::DynamicImage as D;
    let image = image::load_from_memory(bytes).map_err(|e| e.to_string())?;
    let format = match &image {
        D::ImageLuma8(_) => Format::R8,
        D::ImageLumaA8(_) => Format::R8G8,
        D::ImageRgb8(_) => Format::R8G8B8,
        D::ImageRgba8(_) => Format::R8G8B8A8,
        D::ImageLuma16(_) => Format::R16,
        D::ImageLumaA16(_) => Format::R16G16,
        D::ImageRgb16(_) => Format::R16G16B16,
        D::ImageRgba16(_) => Format::R16G16B16A16,
        D::ImageRgb32F(_) => Format::R32G32B32FLOAT,
        D::ImageRgba32F(_) => Format::R32G32B32A32FLOAT,
        other => return Err(format!("pixel layout {:?} is not supported", other.color())),
    };
    let (width, height) = (image.width(), image.height());
    Ok(gltf::image::Data {
        pixels: image.into_bytes(),
        format,
        width,
        height,
    })
}

/// Decode 8- and 16-bit images as sRGB to linear RGB.
fn decode_srgb(data: &gltf::image::Data) -> Option<Texture> {
    use gltf::image::Format;
    let (channels, wide) = match data.format {
        Format::R8 => (1, false),
        Format::R8G8 => (2, false),
        Format::R8G8B8 => (3, false),
        Format::R8G8B8A8 => (4, false),
        Format::R16 => (1, true),
        Format::R16G16 => (2, true),
        Format::R16G16B16 => (3, true),
        Format::R16G16B16A16 => (4, true),
        _ => return None,
    };
    let bytes_per = if wide { 2 } else { 1 };
    let texel_bytes = channels * bytes_per;
    let n = data.width as usize * data.height as usize;
    if data.pixels.len() < n * texel_bytes || n == 0 {
        return None;
    }
    let read = |texel: usize, c: usize| -> f64 {
        let o = texel * texel_bytes + c * bytes_per;
        if wide {
            u16::from_le_bytes([data.pixels[o], data.pixels[o + 1]]) as f64 / 65535.0
        } else {
            data.pixels[o] as f64 / 255.0
        }
    };
    let texels = (0..n)
        .map(|t| {
            let rgb = match channels {
                1 | 2 => [read(t, 0); 3],
                _ => [read(t, 0), read(t, 1), read(t, 2)],
            };
            rgb.map(|v| srgb_to_linear(v) as f32)
        })
        .collect();
    Some(Texture {
        width: data.width,
        height: data.height,
        texels,
    })
}

/// IEC 61966-2-1 sRGB decoding.
pub fn srgb_to_linear(v: f64) -> f64 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_and_fan_topology_follow_the_spec() {
        assert_eq!(
            triangle_corners(Mode::TriangleStrip, &[0, 1, 2, 3]),
            vec![[0, 1, 2], [1, 3, 2]]
        );
        assert_eq!(
            triangle_corners(Mode::TriangleFan, &[0, 1, 2, 3]),
            vec![[1, 2, 0], [2, 3, 0]]
        );
    }

    #[test]
    fn srgb_endpoints() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-12);
        assert!((srgb_to_linear(0.5) - 0.214).abs() < 1e-3);
    }
}
