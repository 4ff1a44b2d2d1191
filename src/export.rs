//! The baked glTF: `.glb` or `.gltf` (with a `.bin` beside it), written to a temporary name
//! and renamed when complete, so that a failed run never leaves a half-written file.
//!
//! Per vertex: `POSITION`, `NORMAL`, `COLOR_0` (display colour in [0, 1], see
//! `bake::display_colors`), `_LUMINANCE` (linear RGB exitant luminance, cd/m2) and
//! `_ILLUMINANCE` (incident illuminance, lux; with a sky also `_DAYLIGHT_FACTOR`, percent). Materials keep their names and glTF parameters
//! (in `extras`) and become `KHR_materials_unlit` with a white base colour, so that any viewer
//! shows `COLOR_0` as it is. Written with `serde_json` rather than `gltf-json`'s builder types:
//! the document is small and flat, and the JSON reads the same as the spec.

use crate::bake::Baked;
use crate::error::{Error, Result};
use crate::scene::Scene;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The asset extras of a baked file: units, the tone map's exposure, the settings and the
/// solve's state, so that a reader knows what the numbers mean and how they were made.
pub fn extras(
    source: &str,
    settings: &crate::pipeline::BakeSettings,
    bake: &crate::pipeline::Bake,
    exposure: f64,
) -> Value {
    serde_json::json!({
        "lambert": {
            "units": {"POSITION": "m", "_LUMINANCE": "cd/m2 (linear Rec. 709 RGB, exitant)", "_ILLUMINANCE": "lx (incident, photometric)", "COLOR_0": "display colour in [0, 1]: Reinhard c/(1+c) of luminance x exposure"},
            "exposure_per_cd_m2": exposure,
            "source": source,
            "quality": settings.quality,
            "solver": settings.solver,
            "tolerance": settings.solve.tolerance,
            "residual": bake.solution.residual,
            "converged": bake.solution.converged,
            "iterations": bake.solution.iterations,
            "settings": serde_json::to_value(settings).unwrap_or_default(),
            "mean_illuminance_lux": bake.report.illuminance.mean_lux,
        }
    })
}

/// Write `baked` to `path` (`.glb`, or `.gltf` plus `.bin`). `extras` goes on the asset. With
/// `daylight_reference_lux` (the unobstructed horizontal illuminance of the sky) every vertex
/// also gets `_DAYLIGHT_FACTOR`, percent.
///
/// # Errors
/// The output cannot be written; nothing is left at `path` then.
pub fn write(
    path: &Path,
    scene: &Scene,
    baked: &Baked,
    colors: &[Vec<[f32; 3]>],
    extras: Value,
    daylight_reference_lux: Option<f64>,
) -> Result<()> {
    let binary = path
        .extension()
        .map(|e| e.eq_ignore_ascii_case("glb"))
        .unwrap_or(false);
    let bin_path = path.with_extension("bin");
    let bin_uri = bin_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "baked.bin".into());
    let (document, buffer) = document(
        scene,
        baked,
        colors,
        extras,
        if binary { None } else { Some(&bin_uri) },
        daylight_reference_lux,
    );
    let json = serde_json::to_vec(&document).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    if binary {
        write_atomic(path, &glb(&json, &buffer))
    } else {
        write_atomic(&bin_path, &buffer)?;
        write_atomic(path, &json).inspect_err(|_| {
            let _ = std::fs::remove_file(&bin_path);
        })
    }
}

/// Write `bytes` to a temporary file beside `path`, then rename it into place.
///
/// # Errors
/// Creating, writing or renaming failed; the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temporary_name(path);
    let result = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    result.map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.partial", std::process::id()))
}

fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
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

fn document(
    scene: &Scene,
    baked: &Baked,
    colors: &[Vec<[f32; 3]>],
    extras: Value,
    bin_uri: Option<&str>,
    daylight_reference_lux: Option<f64>,
) -> (Value, Vec<u8>) {
    let mut b = Builder {
        buffer: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut materials = Vec::new();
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
        materials.push(json!({
            "name": m.name,
            "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "extensions": {"KHR_materials_unlit": {}},
            "extras": {
                "lambert_source_material": {
                    "baseColorFactor": m.base_color_factor,
                    "metallicFactor": m.metallic,
                    "roughnessFactor": m.roughness,
                    "diffuse_reflectance": m.reflectance.to_array(),
                    "emitted_luminance_cd_m2": m.emission.to_array(),
                    "doubleSided": m.double_sided,
                    "transmission": m.transmission,
                    "ior": m.ior,
                    "specular": m.specular,
                }
            }
        }));
        let mut attributes = json!({"POSITION": position, "NORMAL": normal, "COLOR_0": color, "_LUMINANCE": luminance, "_ILLUMINANCE": illuminance});
        if let Some(df) = daylight {
            attributes["_DAYLIGHT_FACTOR"] = json!(df);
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
    // Cameras and lights come along, so that the baked file renders from the same views.
    let mut cameras = Vec::new();
    for c in &scene.cameras {
        let z = -c.forward.normalize();
        let x = c.up.cross(z).normalize_or_zero();
        let y = z.cross(x);
        let matrix = [
            x.x,
            x.y,
            x.z,
            0.0,
            y.x,
            y.y,
            y.z,
            0.0,
            z.x,
            z.y,
            z.z,
            0.0,
            c.position.x,
            c.position.y,
            c.position.z,
            1.0,
        ];
        let projection = match c.projection {
            crate::scene::Projection::Perspective { yfov } => {
                json!({"type": "perspective", "perspective": {"yfov": yfov, "znear": 1e-3}})
            }
            crate::scene::Projection::Orthographic { ymag } => {
                json!({"type": "orthographic", "orthographic": {"xmag": ymag, "ymag": ymag, "znear": 0.0, "zfar": 1e6}})
            }
        };
        cameras.push(projection);
        nodes.push(json!({"name": c.name, "camera": cameras.len() - 1, "matrix": matrix}));
    }
    let mut lights = Vec::new();
    for l in &scene.lights {
        let (kind, value, position, direction, cones) = match *l {
            crate::light::Light::Point {
                position,
                intensity_cd,
            } => (
                "point",
                intensity_cd,
                position,
                crate::math::DVec3::NEG_Z,
                None,
            ),
            crate::light::Light::Spot {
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
            crate::light::Light::Directional {
                direction,
                illuminance_lux,
                ..
            } => (
                "directional",
                illuminance_lux,
                crate::math::DVec3::ZERO,
                direction,
                None,
            ),
        };
        let intensity = value.max_element();
        let color = if intensity > 0.0 {
            value / intensity
        } else {
            crate::math::DVec3::ONE
        };
        let mut light = json!({"type": kind, "color": color.to_array(), "intensity": intensity});
        if let Some((inner, outer)) = cones {
            light["spot"] = json!({"innerConeAngle": inner, "outerConeAngle": outer});
        }
        lights.push(light);
        // The light shines along the node's -Z.
        let z = -direction.normalize();
        let helper = if z.y.abs() < 0.9 {
            crate::math::DVec3::Y
        } else {
            crate::math::DVec3::X
        };
        let x = helper.cross(z).normalize();
        let y = z.cross(x);
        let matrix = [
            x.x, x.y, x.z, 0.0, y.x, y.y, y.z, 0.0, z.x, z.y, z.z, 0.0, position.x, position.y,
            position.z, 1.0,
        ];
        nodes.push(json!({"name": format!("light{}", lights.len() - 1), "matrix": matrix, "extensions": {"KHR_lights_punctual": {"light": lights.len() - 1}}}));
    }
    let node_indices: Vec<usize> = (0..nodes.len()).collect();
    let mut buffer = json!({"byteLength": b.buffer.len()});
    if let Some(uri) = bin_uri {
        buffer["uri"] = json!(uri);
    }
    let doc = json!({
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
    let mut doc = doc;
    if !cameras.is_empty() {
        doc["cameras"] = json!(cameras);
    }
    if !lights.is_empty() {
        doc["extensions"] = json!({"KHR_lights_punctual": {"lights": lights}});
    }
    (doc, b.buffer)
}
