//! The geometry stages: the input's scales, the conforming split along contacts, the sides no
//! light reaches, the Embree scene and the mesh.

use super::memory;
use super::settings::BakeSettings;
use super::stage::Run;
use crate::daylight::glazing::Glazing;
use crate::error::{Result, Warning};
use crate::math::DVec3;
use crate::radiosity::conform::{self, ConformStats};
use crate::radiosity::mesh::{Mesh, MeshSettings, NONE};
use crate::radiosity::scale;
use crate::radiosity::scale::Scales;
use crate::radiosity::visibility::Visibility;
use crate::scene::Scene;

/// The world-space corners of every triangle, as Embree takes them.
pub(super) fn scene_triangles(scene: &Scene) -> Vec<[DVec3; 3]> {
    scene.triangles.iter().map(|t| t.positions).collect()
}

/// The scene as the bake meshes it: the input conformed along its contacts, its Embree scene
/// (without the sides no light reaches) and its patches with their base elements.
pub(super) struct Geometry {
    /// The conformed scene: the mesh's triangle indices refer to it.
    pub(super) scene: Scene,
    pub(super) scales: Scales,
    pub(super) conform_stats: ConformStats,
    /// Each triangle's glazing (outward normal and pane), if it is glazing.
    pub(super) panes: Vec<Option<(DVec3, Glazing)>>,
    pub(super) triangles: Vec<[DVec3; 3]>,
    pub(super) visibility: Visibility,
    pub(super) mesh: Mesh,
    pub(super) mesh_settings: MeshSettings,
    /// Resident bytes once the input is conformed: what the per-element memory is measured
    /// from.
    pub(super) memory_conformed: u64,
}

/// What an Embree scene is built from: the triangles with their panes, at the length the
/// ray offsets follow, for `threads` workers.
pub(super) struct Embree<'a> {
    pub(super) triangles: &'a [[DVec3; 3]],
    pub(super) panes: &'a [Option<(DVec3, Glazing)>],
    pub(super) length: f64,
    pub(super) threads: usize,
}

impl Run<'_> {
    /// The geometry stages in their order: scales, conforming split, Embree scene, hidden sides,
    /// mesh.
    pub(super) fn geometry(
        &mut self,
        scene: &Scene,
        settings: &BakeSettings,
        threads: usize,
    ) -> Result<Geometry> {
        let diagonal = scene.diagonal();
        let (input_visibility, input_scales) = self.scales(scene, settings, diagonal, threads)?;
        let conform::Conformed {
            scene,
            covered,
            coincident,
            discontinuities,
            origin,
            stats: mut conform_stats,
        } = self.conform(scene, settings, &input_scales, &input_visibility);
        drop(input_visibility);
        let scales = input_scales.inherited(&origin);
        drop(origin);
        let memory_conformed = memory::resident_bytes();
        // Ray offsets and tolerances from here on follow the rooms, not the extent: a stray
        // vertex 1 km away made every offset 2 mm (`Visibility::epsilon_at`).
        let length = scales.stats.typical_m;
        let triangles = scene_triangles(&scene);
        let panes = scene.panes();
        let embree = Embree {
            triangles: &triangles,
            panes: &panes,
            length,
            threads,
        };
        let mut visibility = self.visibility(&embree)?;
        let hidden = self.hidden_sides(&scene, &visibility, &covered, settings, &mut conform_stats);
        // A triangle covered across a gap only (not by a surface in its plane) stays an occluder.
        let occluders: Vec<bool> = (0..triangles.len())
            .map(|i| {
                covered.get(i).is_some_and(|c| c[0] || c[1])
                    && !coincident.get(i).copied().unwrap_or(false)
            })
            .collect();
        if let Some(v) = self.without_hidden(&scene, &embree, &hidden, &occluders)? {
            visibility = v;
        }
        let (mesh, mesh_settings) = self.mesh(&scene, settings, &scales, &hidden, &discontinuities);
        Ok(Geometry {
            scene,
            scales,
            conform_stats,
            panes,
            triangles,
            visibility,
            mesh,
            mesh_settings,
            memory_conformed,
        })
    }

    /// The Embree scene of the input and the length each of its sides is meshed against (the
    /// extent of what it sees), for the conforming split and the mesh.
    pub(super) fn scales(
        &mut self,
        scene: &Scene,
        settings: &BakeSettings,
        diagonal: f64,
        threads: usize,
    ) -> Result<(Visibility, Scales)> {
        let visibility = self.stage("scale: build Embree scene of the input", 0, || {
            (
                Visibility::new(&scene_triangles(scene), diagonal, threads),
                0,
            )
        })?;
        let scales = self.stage("scale: what each surface sees", 0, || {
            let s = scale::measure(scene, &visibility, settings.form_factors.seed);
            let rays = s.stats.rays;
            (s, rays)
        });
        Ok((visibility, scales))
    }

    /// The scene split along its contacts (gaps under the tolerance), so that no element will
    /// straddle the line where surfaces meet. The tolerances are shares of the scene's typical
    /// scale (its rooms, not its extent).
    pub(super) fn conform(
        &mut self,
        scene: &Scene,
        settings: &BakeSettings,
        scales: &Scales,
        visibility: &Visibility,
    ) -> conform::Conformed {
        if settings.contact_tolerance_share <= 0.0 {
            self.skipped
                .push("conforming split: off (contact tolerance 0)".into());
            return conform::Conformed {
                scene: scene.clone(),
                covered: Vec::new(),
                coincident: Vec::new(),
                discontinuities: Vec::new(),
                origin: (0..scene.triangles.len() as u32).collect(),
                stats: ConformStats::default(),
            };
        }
        let typical = scales.stats.typical_m;
        let tolerance = settings.contact_tolerance_share * typical;
        let conform_settings = conform::ConformSettings {
            tolerance_m: tolerance,
            min_receiver_edge_m: 0.5 * settings.base_edge_share * typical,
            min_segment_m: settings.min_edge_share * typical,
            grid_spacing_m: settings.base_edge_share * typical,
        };
        let shadows = if scene.lights.is_empty() {
            Vec::new()
        } else {
            self.stage("conform: shadow boundaries", 0, || {
                (
                    conform::shadow_segments(scene, visibility, &conform_settings),
                    0,
                )
            })
        };
        let conformed = self.stage("conform: split along contacts", 0, || {
            (conform::conform(scene, &conform_settings, &shadows), 0)
        });
        let stats = &conformed.stats;
        if stats.triangles_split == 0 {
            self.skipped.push(format!(
                "conforming split: no surface touches or pierces another (tolerance {tolerance:.2e} m)"
            ));
        }
        if stats.failures > 0 {
            self.warnings.push(Warning::new(
                "conform",
                format!(
                    "{} triangles could not be split along their contacts (degenerate) and were kept whole",
                    stats.failures
                ),
            ));
        }
        conformed
    }

    /// Sides of triangles no light reaches (under or inside other geometry): they take no part.
    pub(super) fn hidden_sides(
        &mut self,
        scene: &Scene,
        visibility: &Visibility,
        covered: &[[bool; 2]],
        settings: &BakeSettings,
        stats: &mut ConformStats,
    ) -> Vec<[bool; 2]> {
        if settings.contact_tolerance_share <= 0.0 {
            return Vec::new();
        }
        let hidden = self.stage("conform: hidden sides", 0, || {
            let h = conform::hidden_sides(scene, visibility, covered, settings.form_factors.seed);
            (h, 0)
        });
        stats.hidden_sides = hidden.iter().map(|h| h[0] as usize + h[1] as usize).sum();
        if stats.hidden_sides > 0 {
            self.skipped.push(format!(
                "{} triangle sides under or inside other geometry take no part (no light reaches them)",
                stats.hidden_sides
            ));
        }
        hidden
    }

    /// The Embree scene again, without the triangles no light reaches on any lit side (so that
    /// a ray meets the picture, not the wall it covers, wherever the two coincide), except the
    /// `occluders` (covered only across a gap: they still stop light); `None` when no triangle
    /// is left out. Hidden triangles become points, which no ray meets, so that triangle
    /// indices stay.
    pub(super) fn without_hidden(
        &mut self,
        scene: &Scene,
        e: &Embree,
        hidden: &[[bool; 2]],
        occluders: &[bool],
    ) -> Result<Option<Visibility>> {
        let (panes, triangles) = (e.panes, e.triangles);
        let whole = |i: usize| {
            let h = hidden.get(i).copied().unwrap_or([false; 2]);
            h[0] && (h[1] || !scene.material_of(i).double_sided)
                && !occluders.get(i).copied().unwrap_or(false)
        };
        if !(0..triangles.len()).any(whole) {
            return Ok(None);
        }
        let kept: Vec<[DVec3; 3]> = triangles
            .iter()
            .enumerate()
            .map(|(i, t)| if whole(i) { [t[0]; 3] } else { *t })
            .collect();
        let mut visibility = self.stage("visibility: without hidden triangles", 0, || {
            (Visibility::new(&kept, e.length, e.threads), 0)
        })?;
        visibility.set_glazing(panes.to_vec());
        Ok(Some(visibility))
    }

    /// One Embree scene for every query of the bake; glazing triangles attenuate rays.
    pub(super) fn visibility(&mut self, e: &Embree) -> Result<Visibility> {
        let mut visibility = self.stage("visibility: build Embree scene", 0, || {
            (Visibility::new(e.triangles, e.length, e.threads), 0)
        })?;
        visibility.set_glazing(e.panes.to_vec());
        if !visibility.has_glazing() {
            self.skipped.push(
                "glazing: no transmissive material, shadow rays are plain occlusion tests".into(),
            );
        }
        Ok(visibility)
    }

    /// Patches (lit sides of triangles) and their base elements, each sized against what it
    /// sees (`scales`).
    pub(super) fn mesh(
        &mut self,
        scene: &Scene,
        settings: &BakeSettings,
        scales: &Scales,
        hidden: &[[bool; 2]],
        discontinuities: &[[DVec3; 2]],
    ) -> (Mesh, MeshSettings) {
        let mesh_settings = MeshSettings {
            max_edge_share: settings.base_edge_share,
            min_edge_share: settings.min_edge_share,
            max_depth: 14,
            crease_angle: settings.crease_angle_deg.to_radians(),
        };
        let mesh = self.stage("mesh: patches and base elements", 0, || {
            (
                Mesh::build(scene, &mesh_settings, scales, hidden, discontinuities),
                0,
            )
        });
        let one_sided = mesh
            .face_of_triangle
            .iter()
            .filter(|f| f[1] == NONE)
            .count();
        if one_sided > 0 {
            self.skipped.push(format!(
                "{one_sided} back faces of one-sided triangles take no part (black, non-emitting)"
            ));
        }
        (mesh, mesh_settings)
    }
}
