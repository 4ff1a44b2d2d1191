//! A bake written as glTF: its meshes per material with their channels, cameras and lights, as
//! one `.glb` or a `.gltf` with its `.bin`.

use super::schema::{
    Extras, SourceMaterial, ASSET_EXTRAS, DAYLIGHT_FACTOR, DISPLAY_COLOR, GROUP_SUFFIX,
    ILLUMINANCE, LIGHT_GROUP, LUMINANCE, SOURCE_MATERIAL,
};
use crate::error::{Error, Result};
use crate::math::DVec3;
use crate::radiosity::bake::{display_colors, Baked};
use crate::scene::light::Light;
use crate::scene::{Camera, Projection, Scene};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The files of a bake at `path`, in the order they must be put in place: a `.glb` alone, or
/// a `.bin` and then the `.gltf` that names it.
pub struct BakedFiles {
    /// Each file's path and bytes, in the order they go in place.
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
pub(super) struct ChannelInfo {
    pub(super) attribute: String,
    pub(super) description: String,
    pub(super) unit: String,
    pub(super) components: Vec<String>,
    #[serde(default)]
    pub(super) range: Option<[f64; 2]>,
}

/// The glTF accessor type of `width` floats.
pub(super) fn float_type(width: usize) -> &'static str {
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
pub(in crate::io) fn package(
    path: &Path,
    mut document: Value,
    buffer: Vec<u8>,
) -> Result<BakedFiles> {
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
pub(super) fn buffer_names(path: &Path) -> Result<(PathBuf, Option<PathBuf>)> {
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
        if let Err(e) = crate::io::write_atomic(p, bytes) {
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
    pub fn stage(&self, outputs: &mut crate::io::Outputs) -> Result<()> {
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
pub(super) struct Builder {
    pub(super) buffer: Vec<u8>,
    pub(super) views: Vec<Value>,
    pub(super) accessors: Vec<Value>,
}

impl Builder {
    pub(super) fn push(&mut self, bytes: &[u8], target: u32) -> usize {
        while !self.buffer.len().is_multiple_of(4) {
            self.buffer.push(0);
        }
        let offset = self.buffer.len();
        self.buffer.extend_from_slice(bytes);
        self.views.push(
            json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target}),
        );
        self.views.len() - 1
    }

    pub(super) fn floats(
        &mut self,
        values: &[f32],
        width: usize,
        kind: &str,
        bounds: bool,
    ) -> usize {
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

    pub(super) fn indices(&mut self, values: &[u32]) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.push(&bytes, 34963);
        self.accessors
            .push(json!({"bufferView": view, "componentType": 5125, "count": values.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }
}

/// The glTF document and its binary buffer.
pub(super) fn document(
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
// Long: one glTF mesh, material and node per group, written field by field as the schema lists them.
pub(super) fn baked_meshes(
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
pub(super) fn frame_matrix(x: DVec3, y: DVec3, z: DVec3, origin: DVec3) -> [f64; 16] {
    [
        x.x, x.y, x.z, 0.0, y.x, y.y, y.z, 0.0, z.x, z.y, z.z, 0.0, origin.x, origin.y, origin.z,
        1.0,
    ]
}

/// The cameras, each with its node (a glTF camera looks along its node's -Z, +Y up).
pub(super) fn camera_nodes(cameras: &[Camera], nodes: &mut Vec<Value>) -> Vec<Value> {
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
// Long: one match over the light kinds, each written as KHR_lights_punctual spells it.
pub(super) fn light_nodes(scene: &Scene, nodes: &mut Vec<Value>) -> Vec<Value> {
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
