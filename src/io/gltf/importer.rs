//! The walk of a glTF's node hierarchy into world-space triangles: transforms, instances, every
//! accessor checked before it is read.

use super::check::{root_nodes, MAX_COORDINATE_M};
use crate::error::{Error, Result, Warning};
use crate::math::{triangle_area, DMat4, DVec2, DVec3};
use crate::scene::{Camera, MaterialId, Projection, Scene, Source, Triangle};
use gltf::mesh::Mode;
use std::collections::HashMap;
use std::path::PathBuf;

/// Diffuse reflectance given to primitives without a material. The glTF default material is
/// metallic (it would reflect nothing diffusely), which is never what an architectural model
/// without materials means.
pub const DEFAULT_REFLECTANCE: f64 = 0.5;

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

/// A glTF being read into a [`Scene`]: its document and buffers, what is read so far, and
/// what was warned about on the way.
pub(super) struct Importer<'a> {
    pub(super) path: PathBuf,
    pub(super) document: &'a gltf::Document,
    pub(super) buffers: &'a [gltf::buffer::Data],
    pub(super) options: &'a ImportOptions,
    pub(super) scene: Scene,
    pub(super) warnings: Vec<Warning>,
    pub(super) default_material: Option<MaterialId>,
    pub(super) texture_of_image: HashMap<usize, usize>,
}

/// A primitive's vertices in world space with their texture coordinate sets, and the
/// material and source its triangles take.
pub(super) struct PrimitiveVertices<'a> {
    pub(super) world: &'a [DVec3],
    pub(super) uv_sets: &'a [Vec<[f32; 2]>],
    pub(super) material: MaterialId,
    pub(super) source: Source,
}

/// Vertex index triples of a triangle primitive, following the glTF 2.0 topology rules.
pub(super) fn triangle_corners(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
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

impl Importer<'_> {
    pub(super) fn invalid(&self, place: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Invalid {
            path: self.path.clone(),
            place: place.into(),
            message: message.into(),
        }
    }

    pub(super) fn warn(&mut self, place: impl Into<String>, message: impl Into<String>) {
        self.warnings.push(Warning::new(place, message));
    }

    /// Walk the default scene (or the first, or every root node when the file has no scene).
    pub(super) fn traverse(&mut self) -> Result<()> {
        let nodes: Vec<gltf::Node> = self.document.nodes().collect();
        let mut on_path = vec![false; nodes.len()];
        for k in root_nodes(self.document) {
            self.node(&nodes[k], DMat4::IDENTITY, &mut on_path)?;
        }
        Ok(())
    }

    // Long: a node's transform, camera, light and mesh read in order, with the checks each needs.
    pub(super) fn node(
        &mut self,
        node: &gltf::Node,
        parent: DMat4,
        on_path: &mut Vec<bool>,
    ) -> Result<()> {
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

    /// Check that `accessor` has one of the component types and the element type the glTF
    /// specification allows for its use (3.7.2.1: the crate's readers assume them and panic on
    /// others), and that it lies inside its buffer view and buffer.
    // Long: one check per rule of the glTF specification for an accessor, each with its own error.
    pub(super) fn check_accessor(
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
    // Long: a primitive's mode, accessors, material and vertices read in order, each refusal naming its glTF path.
    pub(super) fn primitive(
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
        let vertices = PrimitiveVertices {
            world: &world,
            uv_sets: &uv_sets,
            material,
            source,
        };
        self.push_triangles(corners, flip, &vertices, &place);
        Ok(())
    }

    /// The positions (all finite, as many as declared) and the indices (all in range; the
    /// vertices in order when the primitive has none).
    pub(super) fn vertices(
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
    pub(super) fn uv_sets(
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
    pub(super) fn push_triangles(
        &mut self,
        corners: Vec<[u32; 3]>,
        flip: bool,
        of: &PrimitiveVertices,
        place: &str,
    ) {
        let (world, uv_sets, material, source) = (of.world, of.uv_sets, of.material, of.source);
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
            // Negated on purpose: NaN fails the comparison and is refused too (docs/decisions.md).
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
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
}
