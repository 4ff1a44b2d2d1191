//! Element light to per-vertex light, for the bake and for its previews.

use crate::math::Rgb;
use crate::radiosity::bake::{self, Baked, ElementLight};
use crate::radiosity::mesh::Mesh;
use crate::radiosity::refine;
use crate::scene::Scene;

/// Elements to per-vertex light (`radiosity::bake`): exact direct light at the vertices,
/// `indirect` per element averaged.
pub(super) fn bake_vertices(
    scene: &Scene,
    mesh: &Mesh,
    direct_samples: &refine::SampleTotals,
    indirect: &[Rgb],
    emitting: Option<&[bool]>,
) -> Baked {
    bake_with_footings(scene, mesh, direct_samples, indirect, emitting).0
}

/// `bake_vertices`, with what each vertex stands on (`radiosity::bake::Footings`), which the
/// display mesh reads on.
pub(super) fn bake_with_footings(
    scene: &Scene,
    mesh: &Mesh,
    direct_samples: &refine::SampleTotals,
    indirect: &[Rgb],
    emitting: Option<&[bool]>,
) -> (Baked, bake::Footings) {
    let light = ElementLight {
        direct: direct_samples,
        indirect,
        emitting,
    };
    bake::bake(mesh, &|f| material_of_face(scene, mesh, f), &light)
}

/// The material of mesh face `f`, which decides the baked group it goes to.
pub(super) fn material_of_face(scene: &Scene, mesh: &Mesh, f: u32) -> crate::scene::MaterialId {
    scene.triangles[mesh.faces[f as usize].triangle as usize].material
}
