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

use crate::error::{Error, Result};
use crate::math::{DVec3, Rgb};
use crate::pipeline::{Bake, BakeSettings, Preview, Quality};
use crate::radiosity::bake::{display_colors, Baked};
use crate::radiosity::solve::SolverKind;
use crate::render::{RenderScene, Surface};
use crate::scene::light::Light;
use crate::scene::{Camera, Material, Projection, Scene};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Linear RGB exitant luminance per vertex, cd/m2 (float VEC3).
pub const LUMINANCE: &str = "_LUMINANCE";
/// Incident illuminance per vertex, lux (float SCALAR).
pub const ILLUMINANCE: &str = "_ILLUMINANCE";
/// Daylight factor per vertex, percent (float SCALAR), with a sky.
pub const DAYLIGHT_FACTOR: &str = "_DAYLIGHT_FACTOR";
/// Prefix of a light group's part of `_LUMINANCE` and `_ILLUMINANCE` (`_LUMINANCE_G0`, ...),
/// named in the asset's `extras.lambert.light_groups`.
pub const GROUP_SUFFIX: &str = "_G";
/// Key of a light node's light group in its `extras`.
pub const LIGHT_GROUP: &str = "lambert_group";
/// The year's metrics per vertex (studies with a year, `annual::surfaces`), each described in
/// the asset's `extras.lambert.channels` with its unit and threshold: daylight autonomy,
/// percent of occupied hours (float SCALAR); the four UDI bands, percent (float VEC4); exposure,
/// lux hours (float SCALAR); occupied hours of direct sun over the ASE threshold (float SCALAR).
pub const DAYLIGHT_AUTONOMY: &str = "_DAYLIGHT_AUTONOMY";
pub const UDI: &str = "_UDI";
pub const LUX_HOURS: &str = "_LUX_HOURS";
pub const DIRECT_SUN_HOURS: &str = "_DIRECT_SUN_HOURS";
/// Tone-mapped display colour in [0, 1] (float VEC3).
pub const DISPLAY_COLOR: &str = "COLOR_0";
/// Key of a material's source parameters in its `extras`.
pub const SOURCE_MATERIAL: &str = "lambert_source_material";
/// Key of the bake's description in the asset's `extras`.
pub const ASSET_EXTRAS: &str = "lambert";

/// The asset extras of a baked file: units, the settings and the solve's state, so that a
/// reader knows what the numbers mean and how they were made (`write` adds the display
/// colours' exposure, `exposure_per_cd_m2`).
#[derive(Debug, Clone, Serialize)]
pub struct Extras {
    pub units: Value,
    /// The scene the bake was made from.
    pub source: String,
    pub quality: Quality,
    pub solver: SolverKind,
    pub tolerance: f64,
    pub residual: f64,
    pub converged: bool,
    pub iterations: u64,
    pub settings: Value,
    pub mean_illuminance_lux: f64,
    /// The study case this bake is (studies only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub study_case: Option<String>,
    /// `_DAYLIGHT_FACTOR` per lux of `_ILLUMINANCE` (studies only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub daylight_factor_percent_per_lux: Option<f64>,
    /// A preview written while the bake runs (`--preview-every`): what its light is so far.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preview: Option<String>,
    /// The year the per-vertex annual channels were computed over: weather, thresholds,
    /// method (studies with a year only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub annual: Option<Value>,
}

impl Extras {
    /// The extras of `bake`, made with `settings` from the scene at `source`.
    pub fn new(source: &str, settings: &BakeSettings, bake: &Bake) -> Extras {
        Extras {
            residual: bake.solution.residual,
            converged: bake.solution.converged,
            iterations: bake.solution.iterations,
            mean_illuminance_lux: bake.report.illuminance.mean_lux,
            ..Extras::new_unsolved(source, settings)
        }
    }

    /// The extras of a preview of a bake still running.
    pub fn preview(source: &str, settings: &BakeSettings, preview: &Preview) -> Extras {
        Extras {
            residual: preview.residual,
            converged: false,
            iterations: preview.iterations,
            mean_illuminance_lux: preview.baked.summary().mean_lux,
            preview: Some(preview.state.clone()),
            ..Extras::new_unsolved(source, settings)
        }
    }

    /// The units and settings, before any solve.
    fn new_unsolved(source: &str, settings: &BakeSettings) -> Extras {
        Extras {
            units: json!({
                "POSITION": "m",
                LUMINANCE: "cd/m2 (linear Rec. 709 RGB, exitant)",
                ILLUMINANCE: "lx (incident, photometric)",
                DISPLAY_COLOR: "display colour in [0, 1]: Reinhard c/(1+c) of luminance x exposure",
            }),
            source: source.into(),
            quality: settings.quality,
            solver: settings.solver,
            tolerance: settings.solve.tolerance,
            residual: 1.0,
            converged: false,
            iterations: 0,
            settings: serde_json::to_value(settings).unwrap_or_default(),
            mean_illuminance_lux: 0.0,
            study_case: None,
            daylight_factor_percent_per_lux: None,
            preview: None,
            annual: None,
        }
    }
}

/// A material's source parameters, kept in its `extras` for the specular pass of a render.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct SourceMaterial {
    #[serde(rename = "baseColorFactor")]
    pub base_color_factor: [f64; 4],
    #[serde(rename = "metallicFactor")]
    pub metallic: f64,
    #[serde(rename = "roughnessFactor")]
    pub roughness: f64,
    pub diffuse_reflectance: [f64; 3],
    pub emitted_luminance_cd_m2: [f64; 3],
    #[serde(rename = "doubleSided")]
    pub double_sided: bool,
    pub transmission: f64,
    pub ior: f64,
    pub specular: f64,
}

impl Default for SourceMaterial {
    /// glTF's defaults, but for metallic, which is 0 (a diffuse surface).
    fn default() -> SourceMaterial {
        SourceMaterial {
            base_color_factor: [1.0; 4],
            metallic: 0.0,
            roughness: 1.0,
            diffuse_reflectance: [0.0; 3],
            emitted_luminance_cd_m2: [0.0; 3],
            double_sided: false,
            transmission: 0.0,
            ior: 1.5,
            specular: 1.0,
        }
    }
}

impl SourceMaterial {
    fn of(m: &Material) -> SourceMaterial {
        SourceMaterial {
            base_color_factor: m.base_color_factor,
            metallic: m.metallic,
            roughness: m.roughness,
            diffuse_reflectance: m.reflectance.to_array(),
            emitted_luminance_cd_m2: m.emission.to_array(),
            double_sided: m.double_sided,
            transmission: m.transmission,
            ior: m.ior,
            specular: m.specular,
        }
    }

    fn surface(&self, name: &str) -> Surface {
        let c = self.base_color_factor;
        Surface {
            name: name.into(),
            base_color: DVec3::new(c[0], c[1], c[2]),
            metallic: self.metallic,
            roughness: self.roughness,
            transmission: self.transmission,
            ior: self.ior,
            specular: self.specular,
            double_sided: self.double_sided,
        }
    }
}

/// The files of a bake at `path`, in the order they must be put in place: a `.glb` alone, or
/// a `.bin` and then the `.gltf` that names it.
pub struct BakedFiles {
    pub files: Vec<(PathBuf, Vec<u8>)>,
    /// For a `.gltf` that replaces an earlier bake: the `.bin` the earlier one named, to be
    /// removed once the new `.gltf` is in place.
    pub replaced_bin: Option<PathBuf>,
}

/// The bake of `scene` as the files for `path` (`.glb`, or `.gltf` plus `.bin`), with its
/// display colours (`bake::display_colors`) and `extras` and their exposure on the asset. With
/// `daylight_reference_lux` (the unobstructed horizontal illuminance of the sky) every vertex
/// also gets `_DAYLIGHT_FACTOR`, percent.
///
/// A `.gltf`'s buffer gets a name that no file has yet (`NAME.bin`, else `NAME.1.bin`, ...),
/// so that while the new `.bin` and `.gltf` are renamed into place one after the other, the
/// earlier `.gltf` still reads its own `.bin`: no reader sees an old file with a new buffer.
///
/// # Errors
/// The document cannot be serialised, or no free buffer name is left.
pub fn encode(
    path: &Path,
    scene: &Scene,
    baked: &Baked,
    extras: &Extras,
    daylight_reference_lux: Option<f64>,
) -> Result<BakedFiles> {
    let (colors, exposure) = display_colors(baked);
    let mut extras = serde_json::to_value(extras).unwrap_or_default();
    extras["exposure_per_cd_m2"] = json!(exposure);
    if let Some(e) = daylight_reference_lux.filter(|e| *e > 0.0) {
        extras["daylight_reference_lux"] = json!(e);
    }
    if !baked.light_groups.is_empty() {
        extras["light_groups"] = json!(baked
            .light_groups
            .iter()
            .enumerate()
            .map(|(k, name)| json!({
                "name": name,
                "factor": 1.0,
                "luminance": format!("{LUMINANCE}{GROUP_SUFFIX}{k}"),
                "illuminance": format!("{ILLUMINANCE}{GROUP_SUFFIX}{k}"),
            }))
            .collect::<Vec<_>>());
    }
    for c in &baked.channels {
        extras["units"][c.attribute.as_str()] = json!(c.unit);
    }
    if !baked.channels.is_empty() {
        extras["channels"] = json!(baked
            .channels
            .iter()
            .map(|c| ChannelInfo {
                attribute: c.attribute.clone(),
                description: c.description.clone(),
                unit: c.unit.clone(),
                components: c.components.clone(),
                range: c.range,
            })
            .collect::<Vec<_>>());
    }
    let extras = json!({ ASSET_EXTRAS: extras });
    let (document, buffer) = document(scene, baked, &colors, extras, daylight_reference_lux);
    package(path, document, buffer)
}

/// How the asset's `extras.lambert.channels` describe a further per-vertex attribute
/// (`bake::VertexChannel`).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct ChannelInfo {
    attribute: String,
    description: String,
    unit: String,
    components: Vec<String>,
    #[serde(default)]
    range: Option<[f64; 2]>,
}

/// The glTF accessor type of `width` floats.
fn float_type(width: usize) -> &'static str {
    match width {
        1 => "SCALAR",
        2 => "VEC2",
        3 => "VEC3",
        _ => "VEC4",
    }
}

/// The files of the glTF `document` with its binary `buffer`, for `path`: one `.glb`, or a
/// `.bin` under a free name (`buffer_names`) and the `.gltf` naming it.
///
/// # Errors
/// The document cannot be serialised, or no free buffer name is left.
pub(super) fn package(path: &Path, mut document: Value, buffer: Vec<u8>) -> Result<BakedFiles> {
    let binary = path
        .extension()
        .map(|e| e.eq_ignore_ascii_case("glb"))
        .unwrap_or(false);
    let (bin_path, replaced_bin) = if binary {
        (PathBuf::new(), None)
    } else {
        buffer_names(path)?
    };
    if binary {
        if let Some(b) = document["buffers"][0].as_object_mut() {
            b.remove("uri");
        }
    } else {
        let uri = bin_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "baked.bin".into());
        document["buffers"][0]["uri"] = json!(uri);
    }
    let json = serde_json::to_vec(&document).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    let files = if binary {
        vec![(path.to_path_buf(), glb(&json, &buffer))]
    } else {
        vec![(bin_path, buffer), (path.to_path_buf(), json)]
    };
    Ok(BakedFiles {
        files,
        replaced_bin,
    })
}

/// A free name for the buffer of the `.gltf` at `path`, and the buffer of the earlier bake
/// there (when `path` holds a Lambert bake whose buffer has one of these names).
fn buffer_names(path: &Path) -> Result<(PathBuf, Option<PathBuf>)> {
    let stem = path
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "baked".into());
    let folder = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let name = |k: u32| {
        if k == 0 {
            format!("{stem}.bin")
        } else {
            format!("{stem}.{k}.bin")
        }
    };
    let ours = |uri: &str| (0..1000).any(|k| uri == name(k));
    let replaced = std::fs::read(path)
        .ok()
        .and_then(|b| serde_json::from_slice::<Value>(&b).ok())
        .filter(|d| d["asset"]["extras"].get(ASSET_EXTRAS).is_some())
        .and_then(|d| d["buffers"][0]["uri"].as_str().map(str::to_owned))
        .filter(|u| ours(u))
        .map(|u| folder.join(u));
    let free = (0..1000)
        .map(|k| folder.join(name(k)))
        .find(|p| std::fs::symlink_metadata(p).is_err())
        .ok_or_else(|| Error::Unusable {
            path: path.to_path_buf(),
            message: format!("no free name for its buffer: {stem}.bin to {stem}.999.bin all exist"),
        })?;
    Ok((free, replaced))
}

/// Write the bake to `path` at once (`encode`; a preview while the bake runs): each file
/// atomically, the `.bin` before its `.gltf`, then the earlier bake's buffer removed.
///
/// # Errors
/// The output cannot be written; the files of this write are removed then.
pub fn write(
    path: &Path,
    scene: &Scene,
    baked: &Baked,
    extras: &Extras,
    daylight_reference_lux: Option<f64>,
) -> Result<()> {
    let encoded = encode(path, scene, baked, extras, daylight_reference_lux)?;
    let mut written: Vec<&Path> = Vec::new();
    for (p, bytes) in &encoded.files {
        if let Err(e) = super::write_atomic(p, bytes) {
            for w in written {
                let _ = std::fs::remove_file(w);
            }
            return Err(e);
        }
        written.push(p);
    }
    encoded.remove_replaced();
    Ok(())
}

impl BakedFiles {
    /// Remove the earlier bake's buffer (`replaced_bin`), once the new files are in place.
    pub fn remove_replaced(&self) {
        if let Some(old) = &self.replaced_bin {
            if self.files.iter().all(|(p, _)| p != old) {
                let _ = std::fs::remove_file(old);
            }
        }
    }

    /// Stage every file in `outputs`, in order.
    ///
    /// # Errors
    /// As `Outputs::stage`.
    pub fn stage(&self, outputs: &mut super::Outputs) -> Result<()> {
        for (p, bytes) in &self.files {
            outputs.stage(p, bytes)?;
        }
        Ok(())
    }
}

pub(super) fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let json_padded = json.len().div_ceil(4) * 4;
    let bin_padded = bin.len().div_ceil(4) * 4;
    let total = 12 + 8 + json_padded + 8 + bin_padded;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_padded as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.resize(out.len() + json_padded - json.len(), b' ');
    out.extend_from_slice(&(bin_padded as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out.resize(out.len() + bin_padded - bin.len(), 0);
    out
}

/// The binary buffer with its views and accessors, as they are appended.
struct Builder {
    buffer: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn push(&mut self, bytes: &[u8], target: u32) -> usize {
        while self.buffer.len() % 4 != 0 {
            self.buffer.push(0);
        }
        let offset = self.buffer.len();
        self.buffer.extend_from_slice(bytes);
        self.views.push(
            json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target}),
        );
        self.views.len() - 1
    }

    fn floats(&mut self, values: &[f32], width: usize, kind: &str, bounds: bool) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.push(&bytes, 34962);
        let mut accessor = json!({"bufferView": view, "componentType": 5126, "count": values.len() / width, "type": kind});
        if bounds {
            let mut lo = vec![f32::INFINITY; width];
            let mut hi = vec![f32::NEG_INFINITY; width];
            for chunk in values.chunks_exact(width) {
                for k in 0..width {
                    lo[k] = lo[k].min(chunk[k]);
                    hi[k] = hi[k].max(chunk[k]);
                }
            }
            accessor["min"] = json!(lo);
            accessor["max"] = json!(hi);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn indices(&mut self, values: &[u32]) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.push(&bytes, 34963);
        self.accessors
            .push(json!({"bufferView": view, "componentType": 5125, "count": values.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }
}

/// The glTF document and its binary buffer.
fn document(
    scene: &Scene,
    baked: &Baked,
    colors: &[Vec<[f32; 3]>],
    extras: Value,
    daylight_reference_lux: Option<f64>,
) -> (Value, Vec<u8>) {
    let mut b = Builder {
        buffer: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let (meshes, materials, mut nodes) =
        baked_meshes(&mut b, scene, baked, colors, daylight_reference_lux);
    let cameras = camera_nodes(&scene.cameras, &mut nodes);
    let lights = light_nodes(scene, &mut nodes);
    let node_indices: Vec<usize> = (0..nodes.len()).collect();
    let buffer = json!({"byteLength": b.buffer.len()});
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": concat!("Lambert ", env!("CARGO_PKG_VERSION")), "extras": extras},
        "extensionsUsed": if lights.is_empty() { json!(["KHR_materials_unlit"]) } else { json!(["KHR_materials_unlit", "KHR_lights_punctual"]) },
        "scene": 0,
        "scenes": [{"nodes": node_indices}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [buffer],
    });
    if !cameras.is_empty() {
        doc["cameras"] = json!(cameras);
    }
    if !lights.is_empty() {
        doc["extensions"] = json!({"KHR_lights_punctual": {"lights": lights}});
    }
    (doc, b.buffer)
}

/// One mesh, unlit material and node per baked group (a smoothing region's material).
fn baked_meshes(
    b: &mut Builder,
    scene: &Scene,
    baked: &Baked,
    colors: &[Vec<[f32; 3]>],
    daylight_reference_lux: Option<f64>,
) -> (Vec<Value>, Vec<Value>, Vec<Value>) {
    let (mut meshes, mut materials, mut nodes) = (Vec::new(), Vec::new(), Vec::new());
    for (g, group) in baked.groups.iter().enumerate() {
        if group.indices.is_empty() {
            continue;
        }
        let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let position = b.floats(&flat(&group.positions), 3, "VEC3", true);
        let normal = b.floats(&flat(&group.normals), 3, "VEC3", false);
        let color = b.floats(&flat(&colors[g]), 3, "VEC3", false);
        let luminance = b.floats(&flat(&group.luminance), 3, "VEC3", false);
        let illuminance = b.floats(&group.illuminance, 1, "SCALAR", false);
        let daylight = daylight_reference_lux.filter(|e| *e > 0.0).map(|e| {
            let df: Vec<f32> = group
                .illuminance
                .iter()
                .map(|v| (100.0 * *v as f64 / e) as f32)
                .collect();
            b.floats(&df, 1, "SCALAR", false)
        });
        let indices = b.indices(&group.indices);
        let m = &scene.materials[group.material as usize];
        let mut extras = json!({ SOURCE_MATERIAL: SourceMaterial::of(m) });
        if m.is_emissive() {
            // Its light group, and its emission as baked, for `lambert relight` to scale.
            extras[LIGHT_GROUP] = json!(scene.material_group(group.material as usize));
            extras["lambert_baked_emission"] = json!(m.emission.to_array());
        }
        materials.push(json!({
            "name": m.name,
            "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "extensions": {"KHR_materials_unlit": {}},
            "extras": extras
        }));
        let mut attributes = json!({"POSITION": position, "NORMAL": normal, DISPLAY_COLOR: color, LUMINANCE: luminance, ILLUMINANCE: illuminance});
        if let Some(df) = daylight {
            attributes[DAYLIGHT_FACTOR] = json!(df);
        }
        for c in &baked.channels {
            let width = c.components.len();
            attributes[c.attribute.as_str()] =
                json!(b.floats(&c.values[g], width, float_type(width), false));
        }
        for (k, share) in group.shares.iter().enumerate() {
            attributes[format!("{LUMINANCE}{GROUP_SUFFIX}{k}")] =
                json!(b.floats(&flat(&share.luminance), 3, "VEC3", false));
            attributes[format!("{ILLUMINANCE}{GROUP_SUFFIX}{k}")] =
                json!(b.floats(&share.illuminance, 1, "SCALAR", false));
        }
        meshes.push(json!({
            "name": m.name,
            "primitives": [{
                "attributes": attributes,
                "indices": indices,
                "material": materials.len() - 1,
                "mode": 4
            }]
        }));
        nodes.push(json!({"name": m.name, "mesh": meshes.len() - 1}));
    }
    (meshes, materials, nodes)
}

/// Column-major glTF matrix of a frame with axes `x, y, z` at `origin`.
fn frame_matrix(x: DVec3, y: DVec3, z: DVec3, origin: DVec3) -> [f64; 16] {
    [
        x.x, x.y, x.z, 0.0, y.x, y.y, y.z, 0.0, z.x, z.y, z.z, 0.0, origin.x, origin.y, origin.z,
        1.0,
    ]
}

/// The cameras, each with its node (a glTF camera looks along its node's -Z, +Y up).
fn camera_nodes(cameras: &[Camera], nodes: &mut Vec<Value>) -> Vec<Value> {
    let mut out = Vec::new();
    for c in cameras {
        let z = -c.forward.normalize();
        let x = c.up.cross(z).normalize_or_zero();
        let y = z.cross(x);
        let projection = match c.projection {
            Projection::Perspective { yfov } => {
                json!({"type": "perspective", "perspective": {"yfov": yfov, "znear": 1e-3}})
            }
            Projection::Orthographic { ymag } => {
                json!({"type": "orthographic", "orthographic": {"xmag": ymag, "ymag": ymag, "znear": 0.0, "zfar": 1e6}})
            }
            // glTF has no fisheye camera.
            Projection::Angular { .. } | Projection::Hemispherical => continue,
        };
        out.push(projection);
        nodes.push(json!({"name": c.name, "camera": out.len() - 1, "matrix": frame_matrix(x, y, z, c.position)}));
    }
    out
}

/// The punctual lights as `KHR_lights_punctual`, each with its node (shining along -Z).
fn light_nodes(scene: &Scene, nodes: &mut Vec<Value>) -> Vec<Value> {
    let mut out = Vec::new();
    for (i, l) in scene.lights.iter().enumerate() {
        let (kind, value, position, direction, cones) = match *l {
            Light::Point {
                position,
                intensity_cd,
            } => ("point", intensity_cd, position, DVec3::NEG_Z, None),
            Light::Spot {
                position,
                direction,
                intensity_cd,
                inner_cone,
                outer_cone,
            } => (
                "spot",
                intensity_cd,
                position,
                direction,
                Some((inner_cone, outer_cone)),
            ),
            Light::Directional {
                direction,
                illuminance_lux,
                ..
            } => ("directional", illuminance_lux, DVec3::ZERO, direction, None),
            // A viewer without the photometry sees a point light of the same flux.
            Light::Goniometric {
                position,
                nadir,
                ref photometry,
                scale,
                ..
            } => (
                "point",
                scale * (photometry.flux / (4.0 * std::f64::consts::PI)),
                position,
                nadir,
                None,
            ),
        };
        let intensity = value.max_element();
        let color = if intensity > 0.0 {
            value / intensity
        } else {
            DVec3::ONE
        };
        // As baked, for `lambert relight` to scale by its group's factor.
        let mut light = json!({"name": scene.light_group_member(i), "type": kind, "color": color.to_array(), "intensity": intensity, "extras": {"lambert_baked_intensity": intensity}});
        if let Some((inner, outer)) = cones {
            light["spot"] = json!({"innerConeAngle": inner, "outerConeAngle": outer});
        }
        out.push(light);
        let z = -direction.normalize();
        let x = match l {
            // The node's +X is the C0 plane, as the import reads it.
            Light::Goniometric { c0, .. } => *c0,
            _ => {
                let helper = if z.y.abs() < 0.9 { DVec3::Y } else { DVec3::X };
                helper.cross(z).normalize()
            }
        };
        let y = z.cross(x);
        let mut node = json!({"name": format!("light{}", out.len() - 1), "matrix": frame_matrix(x, y, z, position), "extensions": {"KHR_lights_punctual": {"light": out.len() - 1}}, "extras": {LIGHT_GROUP: scene.light_group(i)}});
        if let Light::Goniometric {
            photometry,
            scale,
            group,
            ..
        } = l
        {
            let file = std::fs::canonicalize(&photometry.file).unwrap_or(photometry.file.clone());
            node["extras"]["photometry"] = json!(file.display().to_string());
            // The table itself too: a baked file moved to another machine keeps its
            // luminaires (the import reads `photometry_text` before the file named).
            node["extras"]["photometry_text"] = json!(photometry.text.as_ref());
            node["extras"]["scale"] = json!(scale.to_array());
            node["extras"]["lambert_baked_scale"] = json!(scale.to_array());
            if let Some(g) = group {
                node["extras"]["group"] = json!(g.as_ref());
            }
        }
        nodes.push(node);
    }
    out
}

/// Read a baked glTF written by `lambert bake` as a scene to render, or `None` when the file
/// has no baked light (`_LUMINANCE`), so that the caller can bake it first. Cameras and lights
/// come from importing the same file as a scene.
///
/// # Errors
/// The file cannot be read or its baked attributes are malformed.
pub fn read(path: &Path) -> Result<Option<RenderScene>> {
    // Lambert's own import first: it refuses what would make the gltf crate panic (and contains
    // what it does not know of), so the crate's own import below only sees files it can read.
    let imported = super::gltf::import(
        path,
        &super::gltf::ImportOptions {
            require_light: false,
            ..Default::default()
        },
    )?;
    let crate_import = crate::error::quiet_panics(|| gltf::import(path)).ok_or_else(|| Error::Gltf {
        path: path.to_path_buf(),
        message: "the glTF library failed while reading this file; check it with the Khronos glTF validator".into(),
    })?;
    let (document, buffers, _) = crate_import.map_err(|e| Error::Gltf {
        path: path.to_path_buf(),
        message: format!("cannot read glTF: {e}"),
    })?;
    let luminance_semantic = semantic(LUMINANCE);
    let baked = document
        .meshes()
        .any(|m| m.primitives().any(|p| p.get(&luminance_semantic).is_some()));
    if !baked {
        return Ok(None);
    }
    let (cameras, lights) = (imported.scene.cameras, imported.scene.lights);
    let mut surfaces: Vec<Surface> = document
        .materials()
        .map(|m| {
            let source = m
                .extras()
                .as_ref()
                .and_then(|x| serde_json::from_str::<Value>(x.get()).ok())
                .and_then(|v| v.get(SOURCE_MATERIAL).cloned())
                .and_then(|v| serde_json::from_value::<SourceMaterial>(v).ok())
                .unwrap_or_default();
            source.surface(m.name().unwrap_or(""))
        })
        .collect();
    let default_surface = surfaces.len() as u32;
    surfaces.push(Surface::diffuse("default"));
    let asset_extras = document
        .as_json()
        .asset
        .extras
        .as_ref()
        .and_then(|x| serde_json::from_str::<Value>(x.get()).ok())
        .map(|v| v[ASSET_EXTRAS].clone())
        .unwrap_or(Value::Null);
    // Further per-vertex channels (the year's metrics), as the extras describe them; one
    // that is described but malformed is refused below, one of more than 4 components here.
    let infos: Vec<ChannelInfo> = asset_extras
        .get("channels")
        .and_then(|c| serde_json::from_value(c.clone()).ok())
        .unwrap_or_default();
    if let Some((k, c)) = infos
        .iter()
        .enumerate()
        .find(|(_, c)| !(1..=4).contains(&c.components.len()))
    {
        return Err(Error::Invalid {
            path: path.to_path_buf(),
            place: format!("asset.extras.{ASSET_EXTRAS}.channels[{k}]"),
            message: format!(
                "{} has {} components; 1 to 4 are allowed",
                c.attribute,
                c.components.len()
            ),
        });
    }
    let mut triangles = BakedTriangles {
        channels: infos
            .iter()
            .flat_map(|c| c.components.iter().map(|_| Vec::new()))
            .collect(),
        ..Default::default()
    };
    for node in document.nodes() {
        let Some(mesh) = node.mesh() else { continue };
        let world = glam::Mat4::from_cols_array_2d(&node.transform().matrix()).as_dmat4();
        for p in mesh.primitives() {
            let surface = p
                .material()
                .index()
                .map(|i| i as u32)
                .unwrap_or(default_surface);
            triangles.read_primitive(path, &buffers, &mesh, &p, &world, surface, &infos)?;
        }
    }
    if triangles.positions.is_empty() {
        return Err(Error::EmptyScene {
            path: path.to_path_buf(),
            why: String::new(),
        });
    }
    // The sky the bake was lit by, for the rays that leave the scene.
    let sky = crate::daylight::sky::Sky::from_settings(&asset_extras["settings"]["sky"]);
    let mut values = triangles.channels.into_iter();
    let channels = infos
        .iter()
        .flat_map(|c| (0..c.components.len()).map(|k| (c, k)).collect::<Vec<_>>())
        .map(|(c, k)| crate::render::CornerChannel {
            name: crate::render::CornerChannel::component_name(&c.description, &c.components, k),
            unit: c.unit.clone(),
            range: c.range,
            values: values.next().unwrap_or_default(),
        })
        .collect();
    Ok(Some(RenderScene {
        sky,
        channels,
        ..RenderScene::new(
            triangles.positions,
            triangles.luminance,
            triangles.illuminance,
            triangles.surface_of,
            surfaces,
            cameras,
            lights,
        )
    }))
}

/// The glTF semantic of one of our per-vertex attributes (`_NAME` is application-specific).
fn semantic(attribute: &str) -> gltf::Semantic {
    gltf::Semantic::Extras(attribute.trim_start_matches('_').into())
}

/// Baked triangles in world space, with their corners' light and their surface.
#[derive(Default)]
struct BakedTriangles {
    positions: Vec<[DVec3; 3]>,
    luminance: Vec<[Rgb; 3]>,
    illuminance: Vec<[f64; 3]>,
    surface_of: Vec<u32>,
    /// Per component of each described channel, per triangle, its corners' values.
    channels: Vec<Vec<[f32; 3]>>,
}

impl BakedTriangles {
    /// Append the triangles of one primitive (with the channels `infos` describes).
    #[allow(clippy::too_many_arguments)]
    fn read_primitive(
        &mut self,
        path: &Path,
        buffers: &[gltf::buffer::Data],
        mesh: &gltf::Mesh,
        p: &gltf::Primitive,
        world: &glam::DMat4,
        surface: u32,
        infos: &[ChannelInfo],
    ) -> Result<()> {
        let place = format!("meshes[{}].primitives[{}]", mesh.index(), p.index());
        let bad = |place: String, message: String| Error::Invalid {
            path: path.to_path_buf(),
            place,
            message,
        };
        let reader = p.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let positions: Vec<DVec3> = reader
            .read_positions()
            .ok_or_else(|| bad(place.clone(), "no POSITION".into()))?
            .map(|q| world.transform_point3(DVec3::new(q[0] as f64, q[1] as f64, q[2] as f64)))
            .collect();
        let lum = read_floats(buffers, p, &semantic(LUMINANCE), 3).ok_or_else(|| {
            bad(
                place.clone(),
                format!("{LUMINANCE} is missing or unreadable (expected float VEC3)"),
            )
        })?;
        let ill = read_floats(buffers, p, &semantic(ILLUMINANCE), 1)
            .unwrap_or_else(|| vec![0.0; positions.len()]);
        if lum.len() != 3 * positions.len() || ill.len() != positions.len() {
            return Err(bad(
                place,
                "baked attributes do not match the vertex count".into(),
            ));
        }
        let indices: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..positions.len() as u32).collect(),
        };
        if indices.iter().any(|&i| i as usize >= positions.len()) {
            return Err(bad(
                format!("{place}.indices"),
                "an index is past the vertex count".into(),
            ));
        }
        // A described channel is on every baked primitive, with one value per vertex and
        // component.
        let mut channel_values = Vec::with_capacity(infos.len());
        for c in infos {
            let width = c.components.len();
            let v = read_floats(buffers, p, &semantic(&c.attribute), width)
                .filter(|v| v.len() == width * positions.len())
                .ok_or_else(|| {
                    bad(
                        format!("{place}.attributes.{}", c.attribute),
                        format!(
                            "missing, unreadable or of the wrong size (expected float {} per vertex, as asset.extras.{ASSET_EXTRAS}.channels says)",
                            float_type(width)
                        ),
                    )
                })?;
            channel_values.push((width, v));
        }
        for t in indices.chunks_exact(3) {
            let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
            let mut out = self.channels.iter_mut();
            for (width, v) in &channel_values {
                for k in 0..*width {
                    if let Some(o) = out.next() {
                        o.push([a, b, c].map(|i| v[i * width + k] as f32));
                    }
                }
            }
            self.positions
                .push([positions[a], positions[b], positions[c]]);
            let l = |i: usize| DVec3::new(lum[3 * i], lum[3 * i + 1], lum[3 * i + 2]);
            self.luminance.push([l(a), l(b), l(c)]);
            self.illuminance.push([ill[a], ill[b], ill[c]]);
            self.surface_of.push(surface);
        }
        Ok(())
    }
}

/// A float attribute of `width` components, read through its buffer view (any stride).
fn read_floats(
    buffers: &[gltf::buffer::Data],
    p: &gltf::Primitive,
    semantic: &gltf::Semantic,
    width: usize,
) -> Option<Vec<f64>> {
    let accessor = p.get(semantic)?;
    let view = accessor.view()?;
    let data = &buffers.get(view.buffer().index())?.0;
    let stride = view.stride().unwrap_or(4 * width);
    let start = view.offset() + accessor.offset();
    let mut out = Vec::with_capacity(accessor.count() * width);
    for i in 0..accessor.count() {
        for c in 0..width {
            let o = start + i * stride + 4 * c;
            out.push(f32::from_le_bytes(data.get(o..o + 4)?.try_into().ok()?) as f64);
        }
    }
    Some(out)
}
