//! A baked glTF read back for rendering, glare and relighting: its triangles with their channels,
//! cameras and lights.

use super::schema::{SourceMaterial, ASSET_EXTRAS, ILLUMINANCE, LUMINANCE, SOURCE_MATERIAL};
use super::write::{float_type, ChannelInfo};
use crate::error::{Error, Result};
use crate::math::{DVec3, Rgb};
use crate::render::{RenderScene, Surface};
use serde_json::Value;
use std::path::Path;

/// Read a baked glTF written by `lambert bake` as a scene to render, or `None` when the file
/// has no baked light (`_LUMINANCE`), so that the caller can bake it first. Cameras and lights
/// come from importing the same file as a scene.
///
/// # Errors
/// The file cannot be read or its baked attributes are malformed.
// Long: the baked file's parts (Lambert's import, the crate's, materials, channels, triangles, sky) read in order into one scene.
pub fn read(path: &Path) -> Result<Option<RenderScene>> {
    // Lambert's own import first: it refuses what would make the gltf crate panic (and contains
    // what it does not know of), so the crate's own import below only sees files it can read.
    let imported = crate::io::gltf::import(
        path,
        &crate::io::gltf::ImportOptions {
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
    let mut surfaces = surfaces(&document);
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
    let infos = channel_infos(&asset_extras, path)?;
    let mut triangles = BakedTriangles {
        channels: infos
            .iter()
            .flat_map(|c| c.components.iter().map(|_| Vec::new()))
            .collect(),
        ..Default::default()
    };
    let file = BakedFile {
        path,
        buffers: &buffers,
        infos: &infos,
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
            triangles.read_primitive(&file, &mesh, &p, &world, surface)?;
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
    let channels = corner_channels(&infos, triangles.channels);
    Ok(Some(RenderScene {
        sky,
        channels,
        ..RenderScene::new(
            triangles.positions,
            (triangles.luminance, triangles.illuminance),
            triangles.surface_of,
            surfaces,
            cameras,
            lights,
        )
    }))
}

/// Each material as a surface to render, from the source parameters the bake kept.
fn surfaces(document: &gltf::Document) -> Vec<Surface> {
    document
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
        .collect()
}

/// Further per-vertex channels (the year's metrics), as the asset's extras describe them; one
/// that is described but malformed is refused when it is read, one of more than 4 components
/// here.
fn channel_infos(asset_extras: &Value, path: &Path) -> Result<Vec<ChannelInfo>> {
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
    Ok(infos)
}

/// The channels' components as the renderer and the viewer take them: one per component,
/// each with its values at the triangles' corners.
fn corner_channels(
    infos: &[ChannelInfo],
    values: Vec<Vec<[f32; 3]>>,
) -> Vec<crate::render::CornerChannel> {
    let mut values = values.into_iter();
    infos
        .iter()
        .flat_map(|c| (0..c.components.len()).map(|k| (c, k)).collect::<Vec<_>>())
        .map(|(c, k)| crate::render::CornerChannel {
            name: crate::render::CornerChannel::component_name(&c.description, &c.components, k),
            unit: c.unit.clone(),
            range: c.range,
            values: values.next().unwrap_or_default(),
        })
        .collect()
}

/// The glTF semantic of one of our per-vertex attributes (`_NAME` is application-specific).
pub(super) fn semantic(attribute: &str) -> gltf::Semantic {
    gltf::Semantic::Extras(attribute.trim_start_matches('_').into())
}

/// The baked file being read: its path (for errors), its buffers, and its further channels.
pub(super) struct BakedFile<'a> {
    pub(super) path: &'a Path,
    pub(super) buffers: &'a [gltf::buffer::Data],
    pub(super) infos: &'a [ChannelInfo],
}

/// Baked triangles in world space, with their corners' light and their surface.
#[derive(Default)]
pub(super) struct BakedTriangles {
    pub(super) positions: Vec<[DVec3; 3]>,
    pub(super) luminance: Vec<[Rgb; 3]>,
    pub(super) illuminance: Vec<[f64; 3]>,
    pub(super) surface_of: Vec<u32>,
    /// Per component of each described channel, per triangle, its corners' values.
    pub(super) channels: Vec<Vec<[f32; 3]>>,
}

impl BakedTriangles {
    /// Append the triangles of one primitive (with the channels `file.infos` describes).
    // Long: every attribute of a primitive checked and read in order, each with its own error.
    pub(super) fn read_primitive(
        &mut self,
        file: &BakedFile,
        mesh: &gltf::Mesh,
        p: &gltf::Primitive,
        world: &glam::DMat4,
        surface: u32,
    ) -> Result<()> {
        let (path, buffers, infos) = (file.path, file.buffers, file.infos);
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
pub(super) fn read_floats(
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
