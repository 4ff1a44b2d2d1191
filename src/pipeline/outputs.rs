//! The output stages: the per-vertex bake, each light group's share, the sensors, the viewer's
//! error estimate, the warnings about the solve, and the report.

use super::report::{Counts, MaterialIlluminance, Report, Stage};
use super::settings::BakeSettings;
use super::stage::{Run, Summary};
use super::vertices::{bake_vertices, bake_with_footings};
use super::{memory, report};
use crate::error::Warning;
use crate::math::Rgb;
use crate::radiosity::bake::{self, Baked};
use crate::radiosity::display::{self, DisplayReport};
use crate::radiosity::energy::EnergyBalance;
use crate::radiosity::mesh::Mesh;
use crate::radiosity::sensors::{self, Reading, Sensor};
use crate::radiosity::solve::Solution;
use crate::radiosity::viewer::{self, ViewerError};
use crate::radiosity::{groups, refine};
use crate::scene::Scene;

/// Share of the stages' thread time (wall time times rayon's threads) inside Embree queries.
pub(super) fn embree_share(stages: &[Stage]) -> f64 {
    let thread_seconds: f64 =
        stages.iter().map(|s| s.seconds).sum::<f64>() * rayon::current_num_threads() as f64;
    let embree: f64 = stages.iter().map(|s| s.embree_seconds).sum();
    if thread_seconds > 0.0 {
        (embree / thread_seconds).min(1.0)
    } else {
        0.0
    }
}

impl Run<'_> {
    /// Elements to per-vertex light, and what each vertex stands on.
    pub(super) fn bake(
        &mut self,
        scene: &Scene,
        mesh: &Mesh,
        direct_samples: &refine::SampleTotals,
        indirect_illuminance: &[Rgb],
    ) -> (Baked, bake::Footings) {
        self.stage("bake: per-vertex light", 0, || {
            (
                bake_with_footings(scene, mesh, direct_samples, indirect_illuminance, None),
                0,
            )
        })
    }

    /// The display mesh: every vertex read, the triangles refined where interpolation misses
    /// the readings (`radiosity::display`), and the light groups' shares scaled to them.
    pub(super) fn display(
        &mut self,
        baked: &mut Baked,
        footings: bake::Footings,
        reader: &display::Reader,
        settings: &BakeSettings,
        budget: &memory::Budget,
    ) -> (DisplayReport, display::Lineage) {
        let wanted = self.display_fits(baked, settings.display, budget);
        let (report, lineage) = self.stage("display: vertex readings and refinement", 0, || {
            let (report, lineage) = display::refine(baked, footings, reader, &wanted);
            let rays = report.rays;
            ((report, lineage), rays)
        });
        if !settings.display.read {
            self.skipped.push(
                "display readings: not asked for; the vertices carry the element solution's light (--display-tolerance or --vertex-budget reads them and refines the baked triangles)"
                    .into(),
            );
        }
        if report.unread_vertices > 0 {
            self.skipped.push(format!(
                "display readings: {} of {} vertices keep the element solution's light (on glazing, or covered by a coplanar surface)",
                report.unread_vertices, report.vertices
            ));
        }
        (report, lineage)
    }

    /// Each light group solved apart and baked on the same vertices, its parts kept in
    /// `baked` for `lambert relight` (`radiosity::groups`); what each group holds, for the
    /// report. Skipped (and said so) with fewer than two groups or more than `MAX_GROUPS`.
    // Long: the groups found, solved and baked, with the skip or warning each outcome reports.
    pub(super) fn light_groups(
        &mut self,
        baked: &mut Baked,
        inputs: &groups::Inputs,
        settings: &BakeSettings,
    ) -> Vec<report::LightGroupReport> {
        let scene = inputs.scene;
        let found = groups::of(scene, scene.sky.is_some());
        let names = |g: &groups::LightGroup| report::LightGroupReport {
            name: g.name.clone(),
            lights: g
                .lights
                .iter()
                .map(|&i| scene.light_group_member(i))
                .collect(),
            materials: g
                .materials
                .iter()
                .map(|&m| scene.materials[m as usize].name.clone())
                .collect(),
            daylight: g.daylight,
            mean_illuminance_lux: None,
        };
        let mut reports: Vec<report::LightGroupReport> = found.iter().map(names).collect();
        if !settings.light_groups {
            self.skipped.push(
                "light groups: not solved apart (--no-light-groups); the file cannot be relit"
                    .into(),
            );
            return reports;
        }
        if found.len() < 2 {
            self.skipped.push(format!(
                "light groups: the scene has {} ({}); relighting it is a scale of the whole, so none is solved apart",
                found.len(),
                found.iter().map(|g| g.name.as_str()).collect::<Vec<_>>().join(", ")
            ));
            return reports;
        }
        if found.len() > groups::MAX_GROUPS {
            self.skipped.push(format!(
                "light groups: {} groups, more than {}; none is solved apart and the file cannot be relit (name luminaire groups to join them)",
                found.len(),
                groups::MAX_GROUPS
            ));
            return reports;
        }
        let solved = self.stage("light groups: solve", 0, || {
            (groups::solve(&found, inputs), 0)
        });
        let Some(solved) = solved else {
            self.skipped.push(
                "light groups: the direct light was not told apart by group; none is solved apart and the file cannot be relit"
                    .into(),
            );
            return reports;
        };
        if !solved.converged {
            self.warnings.push(Warning::new(
                "light groups",
                format!(
                    "the groups' solve stopped after {} sweeps before its tolerance",
                    solved.sweeps
                ),
            ));
        }
        self.stage("light groups: bake", 0, || {
            for light in &solved.lights {
                let part = bake_vertices(
                    scene,
                    inputs.mesh,
                    &light.samples,
                    &light.indirect,
                    Some(&light.emitting),
                );
                for (whole, part) in baked.groups.iter_mut().zip(part.groups) {
                    whole.shares.push(bake::GroupShare {
                        luminance: part.luminance,
                        illuminance: part.illuminance,
                    });
                }
            }
            ((), 0)
        });
        baked.light_groups = found.iter().map(|g| g.name.clone()).collect();
        for (r, light) in reports.iter_mut().zip(&solved.lights) {
            r.mean_illuminance_lux = Some(light.mean_lux);
        }
        reports
    }

    /// The display settings that fit the memory budget: the vertex budget lowered to what fits
    /// (warned), the readings left out when not even the element mesh's vertices fit.
    fn display_fits(
        &mut self,
        baked: &Baked,
        asked: display::DisplaySettings,
        budget: &memory::Budget,
    ) -> display::DisplaySettings {
        let mut fits = asked;
        if !asked.read {
            return fits;
        }
        let vertices: usize = baked.groups.iter().map(|g| g.positions.len()).sum();
        let room = budget.max_display_vertices();
        let wanted = (vertices as f64 * asked.vertex_budget).ceil() as usize;
        if room < vertices {
            fits.read = false;
            self.warnings.push(Warning::new(
                "display",
                format!(
                    "the memory budget holds {room} display vertices, fewer than the element mesh's {vertices}: the vertices carry the element solution's light, unread"
                ),
            ));
        } else if room < wanted {
            fits.vertex_budget = room as f64 / vertices.max(1) as f64;
            self.warnings.push(Warning::new(
                "display",
                format!(
                    "the memory budget holds {room} display vertices: the vertex budget is {:.2} times the element mesh's, not {:.2}",
                    fits.vertex_budget, asked.vertex_budget
                ),
            ));
        }
        fits
    }

    /// Illuminance at the sensors: exact direct light with the sensors' larger ray budget,
    /// plus what their hemispheres gather of the solution (shared between nearby sensors
    /// within the settings' accuracy); and how many sensors gathered.
    pub(super) fn sensors(
        &mut self,
        sensors: &[Sensor],
        lighting: &sensors::Lighting,
        settings: &BakeSettings,
    ) -> (Vec<Reading>, usize) {
        if sensors.is_empty() {
            return (Vec::new(), 0);
        }
        let r = self.stage("sensors", sensors.len() as u64, || {
            let r = sensors::gather_with(
                sensors,
                lighting,
                settings.sensor_rays,
                settings.form_factors.seed,
                settings.sensor_reuse,
            );
            let rays = r.rays;
            (r, rays)
        });
        if r.gathered < sensors.len() {
            self.skipped.push(format!(
                "sensor gathers: {} of {} sensors took their inter-reflected light from nearby \
                 sensors' gathers (Ward's accuracy {}; --sensor-reuse 0 gathers at each)",
                sensors.len() - r.gathered,
                sensors.len(),
                settings.sensor_reuse
            ));
        }
        (r.values, r.gathered)
    }

    /// The bake's viewer error: the interpolated baked illuminance against exact readings at
    /// random surface points, with the sensors' ray budget.
    pub(super) fn viewer_error(
        &mut self,
        lighting: &sensors::Lighting,
        baked: &Baked,
        settings: &BakeSettings,
    ) -> Option<ViewerError> {
        if settings.viewer_points == 0 {
            self.skipped
                .push("viewer error: not measured (--viewer-points 0)".into());
            return None;
        }
        let solved = viewer::Solved {
            lighting: *lighting,
            baked,
            rays: settings.sensor_rays,
            seed: settings.form_factors.seed,
        };
        Some(self.stage("viewer error", 0, || {
            viewer::measure(&solved, settings.viewer_points)
        }))
    }

    /// Warnings a user must see about the result: light lost on the backs of one-sided
    /// surfaces (inconsistent winding), and a solve that stopped short of its tolerance.
    pub(super) fn warn_about_the_solve(
        &mut self,
        energy: &EnergyBalance,
        solution: &Solution,
        settings: &BakeSettings,
    ) {
        if energy.back_face_share > 0.01 {
            self.warnings.push(Warning::new(
                "energy",
                format!(
                    "{:.1}% of the emitted flux reached the back of one-sided surfaces and was lost there; if the model's winding is inconsistent, bake with --two-sided",
                    energy.back_face_share * 100.0
                ),
            ));
        }
        if !solution.converged {
            self.warnings.push(Warning::new(
                "solve",
                format!(
                    "the solver stopped after {} iterations at residual {:.3e}, above the tolerance {:.1e}",
                    solution.iterations, solution.residual, settings.solve.tolerance
                ),
            ));
        }
    }

    /// The report: counts, stage times, rays, energy, the baked illuminance as a viewer of the
    /// file would compute it, and what was skipped and warned about.
    // Long: one report field a line, in the order the report lists them.
    pub(super) fn report(self, scene: &Scene, settings: &BakeSettings, s: Summary) -> Report {
        let luminaires = report::LuminaireReport::of(&scene.lights);
        let by_material: Vec<MaterialIlluminance> = s
            .baked
            .groups
            .iter()
            .map(|g| MaterialIlluminance {
                material: scene.materials[g.material as usize].name.clone(),
                summary: bake::summarise(&g.positions, &g.illuminance, &g.indices),
            })
            .collect();
        let summaries: Vec<_> = by_material.iter().map(|m| m.summary.clone()).collect();
        let counts = Counts {
            triangles: s.input_triangles,
            meshed_triangles: scene.triangles.len(),
            patches: s.mesh.faces.len(),
            elements: s.mesh.elements.len(),
            links: s.form_factors.stats.links,
            cluster_links: s.form_factors.stats.cluster_links,
            clusters: s.form_factors.stats.clusters,
            receiving_clusters: s.form_factors.stats.receiving_clusters,
            sampled_links: s.form_factors.stats.sampled_links,
            smoothing_regions: s.mesh.n_regions,
            punctual_lights: scene.lights.len(),
            emissive_patches: s.direct.emitters.len(),
            baked_vertices: s.baked.groups.iter().map(|g| g.positions.len()).sum(),
            baked_triangles: s.baked.groups.iter().map(|g| g.indices.len() / 3).sum(),
        };
        let total_seconds = self.start.elapsed().as_secs_f64();
        let embree_share = embree_share(&self.stages);
        let rays_total: u64 = self.stages.iter().map(|s| s.rays).sum();
        let ray_seconds: f64 = self
            .stages
            .iter()
            .filter(|s| s.rays > 0)
            .map(|s| s.seconds)
            .sum();
        Report {
            lambert_version: env!("CARGO_PKG_VERSION").into(),
            settings: settings.recorded(scene.sky.as_ref()),
            counts,
            stages: self.stages,
            total_seconds,
            rays_total,
            rays_per_second: if ray_seconds > 0.0 {
                rays_total as f64 / ray_seconds
            } else {
                0.0
            },
            embree_share,
            peak_memory_bytes: memory::peak_bytes(),
            memory: s.memory,
            solver: Some(s.solution.clone()),
            energy: s.energy,
            refinement: s.refinement,
            illuminance: bake::combine(&summaries),
            illuminance_by_material: by_material,
            viewer_error: s.viewer_error,
            conform: s.conform,
            scale: s.scale,
            sensors: s.sensors,
            sensors_gathered: s.sensors_gathered,
            luminaire_watts: (!luminaires.is_empty())
                .then(|| luminaires.iter().map(|l| l.watts).sum::<Option<f64>>())
                .flatten(),
            luminaires,
            skipped: self.skipped,
            warning_count: self.warnings.len(),
            warnings: self.warnings,
            ..Default::default()
        }
    }
}
