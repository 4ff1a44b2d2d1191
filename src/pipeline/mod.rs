//! The bake, stage by stage: visibility, mesh, direct light with adaptive refinement, element
//! averages, form factors, solve, energy balance, per-vertex bake, sensors. Each stage is one
//! function of the radiosity core (`crate::radiosity`) taking the previous stage's value; `run`
//! is their list, and records each stage's time and rays in the report. No file is touched
//! here.

pub mod memory;
pub mod report;
pub mod settings;

pub use settings::{BakeSettings, Quality};

use crate::daylight::glazing::Glazing;
use crate::error::{Result, Warning};
use crate::math::{DVec3, Rgb};
use crate::radiosity::bake::{self, Baked, ElementLight};
use crate::radiosity::conform::{self, ConformStats};
use crate::radiosity::direct::{DirectLight, Portal, MAX_PORTALS};
use crate::radiosity::energy::{self, EnergyBalance};
use crate::radiosity::form_factor::{self, FormFactors};
use crate::radiosity::groups;
use crate::radiosity::mesh::{Element, Mesh, MeshSettings, NONE};
use crate::radiosity::refine::{self, RefineSettings, Refined, Refinement};
use crate::radiosity::scale::{self, ScaleStats, Scales};
use crate::radiosity::sensors::{self, Reading, Sensor};
use crate::radiosity::solve::{self, Solution, SolverKind, System};
use crate::radiosity::viewer::{self, ViewerError};
use crate::radiosity::visibility::Visibility;
use crate::scene::Scene;
use rayon::prelude::*;
use report::{Counts, MaterialIlluminance, Report, Stage};
use std::f64::consts::PI;
use std::time::Instant;

/// Progress of long stages, for a front end to show. All methods have empty defaults.
pub trait Observer: Sync {
    /// A stage starts; `total` units of work (0 when unknown).
    fn begin(&self, _stage: &str, _total: u64) {}
    /// `done` units of the current stage are finished.
    fn advance(&self, _done: u64) {}
    /// The current stage is finished.
    fn end(&self) {}
    /// A line worth keeping on screen (which of several runs this is).
    fn note(&self, _text: &str) {}
    /// A warning, as soon as it is known: a run that then fails has said why it might.
    fn warn(&self, _warning: &crate::error::Warning) {}
    /// Whether a preview of the current state is wanted now (`--preview-every`); asked
    /// after the direct light and after each step of the solve.
    fn preview_due(&self) -> bool {
        false
    }
    /// The current state, baked per vertex, when `preview_due` said so.
    fn preview(&self, _preview: &Preview) {}
}

/// A bake's state before it is done, for a front end to write or show: the meshed scene and
/// its per-vertex light so far.
pub struct Preview<'a> {
    pub scene: &'a Scene,
    pub baked: &'a Baked,
    /// What the light so far is: "direct light only", "solve: sweep 3, residual 2.1e-2".
    pub state: String,
    /// The solve's relative residual so far (1 before it starts).
    pub residual: f64,
    /// Sweeps or shots so far.
    pub iterations: u64,
}

/// An observer that shows nothing.
pub struct Silent;
impl Observer for Silent {}

/// Everything the bake computed.
pub struct Bake {
    /// The scene as meshed: the input's triangles split along contacts (`radiosity::conform`);
    /// the mesh's triangle indices refer to it.
    pub scene: Scene,
    pub mesh: Mesh,
    pub visibility: Visibility,
    pub direct: DirectLight,
    /// Direct illuminance at each element's 7 sample points, lux per channel.
    pub direct_samples: refine::SampleTotals,
    /// Element-average direct illuminance, lux per channel.
    pub direct_illuminance: Vec<Rgb>,
    /// Element-average inter-reflected illuminance, lux per channel.
    pub indirect_illuminance: Vec<Rgb>,
    /// Element-average cosine-weighted share of the hemisphere that sees the sky (through
    /// openings or glazing); all 0 without a sky. Near 1: an outside face.
    pub sky_view: Vec<f32>,
    pub form_factors: FormFactors,
    pub solution: Solution,
    pub baked: Baked,
    pub readings: Vec<Reading>,
    pub report: Report,
}

/// Run the bake of `scene`, with `sensors` read off the solution.
///
/// # Errors
/// Invalid settings, or Embree could not build its scene.
pub fn run(
    scene: &Scene,
    settings: &BakeSettings,
    sensors: &[Sensor],
    threads: usize,
    observer: &dyn Observer,
) -> Result<Bake> {
    settings.validate()?;
    let budget = memory::Budget::new(settings.max_memory_bytes);
    let triangles_in = scene.triangles.len();
    let mut run = Run {
        observer,
        stages: Vec::new(),
        start: Instant::now(),
        skipped: Vec::new(),
        warnings: Vec::new(),
    };
    let diagonal = scene.diagonal();
    let (input_visibility, input_scales) = run.scales(scene, settings, diagonal, threads)?;
    let conform::Conformed {
        scene: conformed,
        covered,
        coincident,
        discontinuities,
        origin,
        stats: mut conform_stats,
    } = run.conform(scene, settings, &input_scales, &input_visibility);
    drop(input_visibility);
    let scales = input_scales.inherited(&origin);
    drop(origin);
    let memory_conformed = memory::resident_bytes();
    // Ray offsets and tolerances from here on follow the rooms, not the extent: a stray
    // vertex 1 km away made every offset 2 mm (`Visibility::epsilon_at`).
    let length = scales.stats.typical_m;
    let scene = &conformed;
    let triangles = scene_triangles(scene);

    let panes = scene.panes();
    let mut visibility = run.visibility(&panes, &triangles, length, threads)?;
    let hidden = run.hidden_sides(scene, &visibility, &covered, settings, &mut conform_stats);
    // A triangle covered across a gap only (not by a surface in its plane) stays an occluder.
    let occluders: Vec<bool> = (0..triangles.len())
        .map(|i| {
            covered.get(i).is_some_and(|c| c[0] || c[1])
                && !coincident.get(i).copied().unwrap_or(false)
        })
        .collect();
    if let Some(v) = run.without_hidden(
        scene, &panes, &triangles, &hidden, &occluders, length, threads,
    )? {
        visibility = v;
    }
    let (mut mesh, mesh_settings) = run.mesh(scene, settings, &scales, &hidden, &discontinuities);
    // Rays per element the form factors will cast on average: what sets each element's share
    // of links.
    let rays_per_element =
        memory::RAYS_PER_BASE_RAY * settings.form_factors.rays_per_element as f64;
    let max_elements = budget.max_elements(rays_per_element);
    budget.check(
        "mesh",
        (mesh.elements.len() as f64 * memory::per_element_bytes(rays_per_element)) as u64,
        format!(
            "{} base elements before refinement, at most {max_elements} fit",
            mesh.elements.len()
        ),
    )?;
    let direct = run.direct_light(scene, &mesh, &visibility, &panes, &triangles, settings);
    // Faces (patches) do not change with refinement, only their elements.
    let glazing_face = mesh.glazing_faces(scene);
    let refined = run.refine(
        &mut mesh,
        scene,
        &visibility,
        &direct,
        &glazing_face,
        settings,
        &mesh_settings,
        max_elements,
    );
    let Refined {
        samples: direct_samples,
        full: full_samples,
        refinement,
        ..
    } = refined;
    let direct_illuminance = run.element_averages(&mesh, &direct, &full_samples, &glazing_face);
    if observer.preview_due() {
        preview(
            observer,
            scene,
            &mesh,
            &direct_samples,
            &vec![Rgb::ZERO; mesh.elements.len()],
            "direct light only: inter-reflection still to come".into(),
            1.0,
            0,
        );
    }
    let external = refine::external_light(&full_samples);
    let sky_view = refine::sky_view(&full_samples);
    drop(full_samples);
    let ray_budget = form_factor::ray_budget(&mesh, &direct_illuminance, &settings.form_factors);
    let rays: u64 = ray_budget.iter().map(|&r| r as u64).sum();
    let links = (memory::LINKS_PER_RAY * rays as f64) as u64;
    budget.check(
        "form factors",
        links * memory::LINK_BYTES,
        format!(
            "{} elements casting {rays} hemisphere rays, about {links} links",
            mesh.elements.len()
        ),
    )?;
    let memory_before_links = (memory::resident_bytes(), memory::peak_bytes());
    let form_factors = run.form_factors(
        &mesh,
        &visibility,
        &ray_budget,
        &direct_illuminance,
        settings,
    );
    drop(ray_budget);
    let memory_after_links = memory::peak_bytes();
    let memory = report::Memory {
        budget_bytes: budget.limit_bytes,
        per_element_bytes: memory_before_links.1.saturating_sub(memory_conformed) as f64
            / mesh.elements.len().max(1) as f64,
        per_link_bytes: if memory_after_links > memory_before_links.1 {
            memory_after_links.saturating_sub(memory_before_links.0) as f64
                / form_factors.stats.links.max(1) as f64
        } else {
            0.0
        },
        held_bytes_per_link: form_factors.transport.held_bytes() as f64
            / form_factors.stats.links.max(1) as f64,
        links_per_ray: form_factors.stats.links as f64
            / form_factors.stats.hemisphere_rays.max(1) as f64,
    };
    let solution = run.solve(
        scene,
        &mesh,
        &form_factors,
        &direct_illuminance,
        &direct_samples,
        settings,
    );
    let indirect_illuminance = indirect_illuminance(&form_factors, &solution.reflected);
    let energy = run.energy_balance(
        scene,
        &mesh,
        &visibility,
        &direct,
        &form_factors,
        [&direct_illuminance, &indirect_illuminance, &external],
        &solution,
    );
    let mut baked = run.bake(scene, &mesh, &direct_samples, &indirect_illuminance);
    let light_groups = run.light_groups(
        &mut baked,
        &groups::Inputs {
            scene,
            mesh: &mesh,
            visibility: &visibility,
            whole: &direct,
            glazing_face: &glazing_face,
            whole_samples: &direct_samples,
            whole_averages: &direct_illuminance,
            direct_settings: settings.direct,
            sky: settings.sky,
            transport: &form_factors.transport,
            tolerance: settings.solve.tolerance,
        },
        settings,
    );
    let sensor_direct = direct.with_emitter_rays(settings.sensor_emitter_rays);
    let lighting = sensors::Lighting {
        mesh: &mesh,
        visibility: &visibility,
        direct: &sensor_direct,
        reflected: &solution.reflected,
        final_gather: (settings.final_gather.near > 0.0).then_some(sensors::FinalGather {
            direct: &direct,
            direct_average: &direct_illuminance,
            indirect_average: &indirect_illuminance,
            rays: settings.final_gather.rays,
            near: settings.final_gather.near,
            share: settings.final_gather.share,
            skip_face: &glazing_face,
        }),
    };
    let (readings, sensors_gathered) = run.sensors(sensors, &lighting, settings);
    finite_results(scene, &baked, &readings)?;
    let viewer_error = run.viewer_error(&lighting, &baked, settings);
    run.warn_about_the_solve(&energy, &solution, settings);
    let mut report = run.report(
        scene,
        settings,
        Summary {
            mesh: &mesh,
            direct: &direct,
            form_factors: &form_factors,
            solution: &solution,
            baked: &baked,
            energy,
            refinement,
            sensors: sensors.len(),
            sensors_gathered,
            viewer_error,
            conform: conform_stats,
            scale: scales.stats.clone(),
            memory,
            input_triangles: triangles_in,
        },
    );
    report.light_groups = light_groups;
    Ok(Bake {
        scene: conformed,
        mesh,
        visibility,
        direct,
        direct_samples,
        direct_illuminance,
        indirect_illuminance,
        sky_view,
        form_factors,
        solution,
        baked,
        readings,
        report,
    })
}

/// A result with a non-finite value is a failed run, not an output: the first such baked
/// vertex (with the glTF primitive it belongs to) or sensor is named.
fn finite_results(
    scene: &Scene,
    baked: &crate::radiosity::bake::Baked,
    readings: &[sensors::Reading],
) -> Result<()> {
    for group in &baked.groups {
        let bad = group
            .illuminance
            .iter()
            .position(|v| !v.is_finite())
            .or_else(|| {
                group
                    .luminance
                    .iter()
                    .position(|c| !c.iter().all(|v| v.is_finite()))
            });
        if let Some(v) = bad {
            let material = scene
                .materials
                .get(group.material as usize)
                .map_or("?", |m| m.name.as_str());
            return Err(crate::error::Error::NotFinite {
                place: format!(
                    "baked vertex {v} of material '{material}' at {:?} m",
                    group.positions[v]
                ),
            });
        }
    }
    if let Some(k) = readings.iter().position(|r| {
        !(r.illuminance_lux.is_finite() && r.direct_lux.is_finite() && r.indirect_lux.is_finite())
    }) {
        return Err(crate::error::Error::NotFinite {
            place: format!("sensor {} (line order of the points)", k + 1),
        });
    }
    Ok(())
}

/// A bake in progress: the stages done so far with their times and rays, and what was skipped
/// or warned about on the way.
struct Run<'a> {
    observer: &'a dyn Observer,
    stages: Vec<Stage>,
    start: Instant,
    skipped: Vec<String>,
    warnings: Vec<Warning>,
}

/// What the report sums up, besides the settings and the scene.
struct Summary<'a> {
    mesh: &'a Mesh,
    direct: &'a DirectLight,
    form_factors: &'a FormFactors,
    solution: &'a Solution,
    baked: &'a Baked,
    energy: EnergyBalance,
    refinement: Refinement,
    sensors: usize,
    sensors_gathered: usize,
    viewer_error: Option<ViewerError>,
    conform: ConformStats,
    scale: ScaleStats,
    memory: report::Memory,
    input_triangles: usize,
}

impl Run<'_> {
    /// Time one stage (`f` returns its value and the rays it cast).
    fn stage<T>(&mut self, name: &str, total: u64, f: impl FnOnce() -> (T, u64)) -> T {
        self.observer.begin(name, total);
        let t0 = Instant::now();
        let embree0 = crate::radiosity::visibility::embree_seconds();
        let (value, rays) = f();
        self.observer.end();
        self.stages.push(Stage {
            name: name.into(),
            seconds: t0.elapsed().as_secs_f64(),
            rays,
            memory_bytes: memory::resident_bytes(),
            peak_bytes: memory::peak_bytes(),
            embree_seconds: crate::radiosity::visibility::embree_seconds() - embree0,
        });
        value
    }

    /// The Embree scene of the input and the length each of its sides is meshed against (the
    /// extent of what it sees), for the conforming split and the mesh.
    fn scales(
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
    fn conform(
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
    fn hidden_sides(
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
    #[allow(clippy::too_many_arguments)]
    fn without_hidden(
        &mut self,
        scene: &Scene,
        panes: &[Option<(DVec3, Glazing)>],
        triangles: &[[DVec3; 3]],
        hidden: &[[bool; 2]],
        occluders: &[bool],
        diagonal: f64,
        threads: usize,
    ) -> Result<Option<Visibility>> {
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
            (Visibility::new(&kept, diagonal, threads), 0)
        })?;
        visibility.set_glazing(panes.to_vec());
        Ok(Some(visibility))
    }

    /// One Embree scene for every query of the bake; glazing triangles attenuate rays.
    fn visibility(
        &mut self,
        panes: &[Option<(DVec3, Glazing)>],
        triangles: &[[DVec3; 3]],
        diagonal: f64,
        threads: usize,
    ) -> Result<Visibility> {
        let mut visibility = self.stage("visibility: build Embree scene", 0, || {
            (Visibility::new(triangles, diagonal, threads), 0)
        })?;
        visibility.set_glazing(panes.to_vec());
        if !visibility.has_glazing() {
            self.skipped.push(
                "glazing: no transmissive material, shadow rays are plain occlusion tests".into(),
            );
        }
        Ok(visibility)
    }

    /// Patches (lit sides of triangles) and their base elements, each sized against what it
    /// sees (`scales`).
    fn mesh(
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

    /// The light sources: lamps and emissive patches, the sky, and glazing as sky portals.
    fn direct_light(
        &mut self,
        scene: &Scene,
        mesh: &Mesh,
        visibility: &Visibility,
        panes: &[Option<(DVec3, Glazing)>],
        triangles: &[[DVec3; 3]],
        settings: &BakeSettings,
    ) -> DirectLight {
        let (lo, hi) = triangles.iter().flatten().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let direct = DirectLight::new(mesh, &scene.lights, settings.direct).with_sky(settings.sky);
        let direct = self.stage("direct light: where emitter groups reach", 0, || {
            let direct = direct.with_reach(visibility, lo, hi);
            let rays = direct.reach_summary().rays;
            (direct, rays)
        });
        let (outlines, pieces) = direct.outline_summary();
        if outlines > 0 {
            self.skipped.push(format!(
                "direct light: {pieces} coplanar emissive patches are {outlines} sources, each integrated over its outline rather than piece by piece"
            ));
        }
        let reach = direct.reach_summary();
        if reach.groups > 0 {
            self.skipped.push(format!(
                "direct light: {} emitter groups are not opened where their light cannot reach ({} rays found where it can, {:.1} MB)",
                reach.groups,
                reach.rays,
                reach.bytes as f64 / 1e6
            ));
        }
        if settings.sky.is_none() || !visibility.has_glazing() {
            return direct;
        }
        let portals: Vec<Portal> = panes
            .iter()
            .enumerate()
            .filter_map(|(i, pane)| {
                let (normal, _) = pane.as_ref()?;
                let [a, b, c] = triangles[i];
                Some(Portal {
                    corners: triangles[i],
                    normal: *normal,
                    area_m2: 0.5 * (b - a).cross(c - a).length(),
                    triangle: i as u32,
                })
            })
            .collect();
        if portals.len() <= MAX_PORTALS {
            return direct.with_portals(portals);
        }
        self.skipped.push(format!(
            "sky portals: {} glazing triangles (more than {}); sky light through them is found by hemisphere rays alone",
            portals.len(),
            MAX_PORTALS
        ));
        direct
    }

    /// Direct light at element sample points, refined where it changes fast.
    #[allow(clippy::too_many_arguments)]
    fn refine(
        &mut self,
        mesh: &mut Mesh,
        scene: &Scene,
        visibility: &Visibility,
        direct: &DirectLight,
        glazing_face: &[bool],
        settings: &BakeSettings,
        mesh_settings: &MeshSettings,
        max_elements: usize,
    ) -> Refined {
        let refine_settings = RefineSettings {
            max_elements,
            passes: settings.refine_passes,
            contrast: settings.refine_contrast,
            floor: settings.refine_floor,
            min_edge_share: mesh_settings.min_edge_share,
            max_depth: mesh_settings.max_depth,
        };
        let refined = self.stage("direct light and adaptive refinement", 0, || {
            let r = refine::refine(
                mesh,
                scene,
                visibility,
                direct,
                glazing_face,
                &refine_settings,
            );
            let rays = r.rays;
            (r, rays)
        });
        if refined.refinement.memory_limited {
            self.warnings.push(Warning::new(
                "refinement",
                format!(
                    "stopped early by the memory budget: {} (the mesh is coarser than the quality asks)",
                    refined.refinement.stopped_because
                ),
            ));
        }
        if refined.noise_limited > 0 {
            self.skipped.push(format!(
                "refinement: {} element splits not made because the sky estimate's noise (3 standard deviations) explains the contrast",
                refined.noise_limited
            ));
        }
        if refined.covered_points > 0 {
            self.warnings.push(Warning::new(
                "direct light",
                format!("{} sample points lie on overlapping coplanar faces; the light there is counted on one of them", refined.covered_points),
            ));
        }
        if refined.refinement.split_per_pass.last() == Some(&0) {
            self.skipped.push(format!(
                "refinement: {}",
                refined.refinement.stopped_because
            ));
        }
        refined
    }

    /// Element averages of the direct light: the closed-form unshadowed average times the
    /// shadowed share the 7 samples see. Exact wherever nothing casts a shadow, whatever the
    /// element's size.
    fn element_averages(
        &mut self,
        mesh: &Mesh,
        direct: &DirectLight,
        full_samples: &refine::DirectPoints,
        glazing_face: &[bool],
    ) -> Vec<Rgb> {
        self.stage("direct light: element averages", 0, || {
            (
                refine::direct_averages(mesh, direct, full_samples, glazing_face),
                0,
            )
        })
    }

    /// The links of `F` with visibility.
    fn form_factors(
        &mut self,
        mesh: &Mesh,
        visibility: &Visibility,
        ray_budget: &[u32],
        direct_illuminance: &[Rgb],
        settings: &BakeSettings,
    ) -> FormFactors {
        let observer = self.observer;
        let n = mesh.elements.len();
        let form_factors = self.stage("form factors", n as u64, || {
            let ff = form_factor::compute(
                mesh,
                visibility,
                ray_budget,
                direct_illuminance,
                &settings.form_factors,
                &|d| observer.advance(d),
            );
            let rays = ff.stats.hemisphere_rays;
            (ff, rays)
        });
        form_factors
    }

    /// `(I - R F) L_r = b` with the direct light as the first bounce, `b = R E_direct / pi`.
    fn solve(
        &mut self,
        scene: &Scene,
        mesh: &Mesh,
        form_factors: &FormFactors,
        direct_illuminance: &[Rgb],
        direct_samples: &refine::SampleTotals,
        settings: &BakeSettings,
    ) -> Solution {
        let areas: Vec<f64> = mesh.elements.iter().map(|e| e.area_m2).collect();
        let reflectance: Vec<Rgb> = mesh.elements.iter().map(|e| e.reflectance).collect();
        let source: Vec<Rgb> = direct_illuminance
            .iter()
            .zip(&reflectance)
            .map(|(e, r)| *r * *e / PI)
            .collect();
        let system = System {
            transport: &form_factors.transport,
            reflectance: &reflectance,
            source: &source,
            areas: &areas,
        };
        let observer = self.observer;
        let solution = self.stage("solve", 0, || {
            let mut progress = |reflected: &[Rgb], step: u64, residual: f64| {
                if observer.preview_due() {
                    let indirect = indirect_illuminance(form_factors, reflected);
                    let state = format!(
                        "solve: {} {step}, residual {residual:.1e}",
                        if settings.solver == SolverKind::GaussSeidel {
                            "sweep"
                        } else {
                            "shot"
                        }
                    );
                    preview(
                        observer,
                        scene,
                        mesh,
                        direct_samples,
                        &indirect,
                        state,
                        residual,
                        step,
                    );
                }
            };
            let solution =
                solve::solve_with(&system, settings.solver, &settings.solve, &mut progress);
            (solution, 0)
        });
        if solution.converged {
            self.skipped.push(format!(
                "solver stopped after {} {}: residual {:.2e} met the tolerance {:.1e}",
                solution.iterations,
                if settings.solver == SolverKind::GaussSeidel {
                    "sweeps"
                } else {
                    "shots"
                },
                solution.residual,
                settings.solve.tolerance
            ));
        }
        solution
    }

    /// Where the light went; `light` is the element-average direct, inter-reflected and
    /// outside illuminance.
    #[allow(clippy::too_many_arguments)]
    fn energy_balance(
        &mut self,
        scene: &Scene,
        mesh: &Mesh,
        visibility: &Visibility,
        direct: &DirectLight,
        form_factors: &FormFactors,
        light: [&[Rgb]; 3],
        solution: &Solution,
    ) -> EnergyBalance {
        let [direct_illuminance, indirect_illuminance, external] = light;
        self.stage("energy balance", 0, || {
            energy::energy_balance(
                mesh,
                visibility,
                direct,
                &scene.lights,
                form_factors,
                direct_illuminance,
                indirect_illuminance,
                &solution.reflected,
                external,
                &|e: &Element| {
                    let m = scene.material_of(mesh.faces[e.face as usize].triangle as usize);
                    if m.transmission > 0.0 {
                        m.glazing().diffuse_transmittance()
                    } else {
                        0.0
                    }
                },
            )
        })
    }

    /// Elements to per-vertex light.
    fn bake(
        &mut self,
        scene: &Scene,
        mesh: &Mesh,
        direct_samples: &refine::SampleTotals,
        indirect_illuminance: &[Rgb],
    ) -> Baked {
        self.stage("bake: per-vertex light", 0, || {
            (
                bake_vertices(scene, mesh, direct_samples, indirect_illuminance, None),
                0,
            )
        })
    }

    /// Each light group solved apart and baked on the same vertices, its parts kept in
    /// `baked` for `lambert relight` (`radiosity::groups`); what each group holds, for the
    /// report. Skipped (and said so) with fewer than two groups or more than `MAX_GROUPS`.
    fn light_groups(
        &mut self,
        baked: &mut Baked,
        inputs: &groups::Inputs,
        settings: &BakeSettings,
    ) -> Vec<report::LightGroupReport> {
        let scene = inputs.scene;
        let found = groups::of(scene, settings.sky.is_some());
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
        let solved = self.stage("light groups: direct light and solve", 0, || {
            let s = groups::solve(&found, inputs);
            let rays = s.rays;
            (s, rays)
        });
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

    /// Illuminance at the sensors: exact direct light with the sensors' larger ray budget,
    /// plus what their hemispheres gather of the solution (shared between nearby sensors
    /// within the settings' accuracy); and how many sensors gathered.
    fn sensors(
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
    fn viewer_error(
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
    fn warn_about_the_solve(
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
    fn report(self, scene: &Scene, settings: &BakeSettings, s: Summary) -> Report {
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
            settings: serde_json::to_value(settings).unwrap_or_default(),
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

/// Bake the state so far per vertex and hand it to `observer`.
#[allow(clippy::too_many_arguments)]
fn preview(
    observer: &dyn Observer,
    scene: &Scene,
    mesh: &Mesh,
    direct_samples: &refine::SampleTotals,
    indirect: &[Rgb],
    state: String,
    residual: f64,
    iterations: u64,
) {
    let baked = bake_vertices(scene, mesh, direct_samples, indirect, None);
    observer.preview(&Preview {
        scene,
        baked: &baked,
        state,
        residual,
        iterations,
    });
}

/// Share of the stages' thread time (wall time times rayon's threads) inside Embree queries.
fn embree_share(stages: &[Stage]) -> f64 {
    let thread_seconds: f64 =
        stages.iter().map(|s| s.seconds).sum::<f64>() * rayon::current_num_threads() as f64;
    let embree: f64 = stages.iter().map(|s| s.embree_seconds).sum();
    if thread_seconds > 0.0 {
        (embree / thread_seconds).min(1.0)
    } else {
        0.0
    }
}

/// Elements to per-vertex light (`radiosity::bake`): exact direct light at the vertices,
/// `indirect` per element averaged.
fn bake_vertices(
    scene: &Scene,
    mesh: &Mesh,
    direct_samples: &refine::SampleTotals,
    indirect: &[Rgb],
    emitting: Option<&[bool]>,
) -> Baked {
    let light = ElementLight {
        direct: direct_samples,
        indirect,
        emitting,
    };
    bake::bake(mesh, &|f| material_of_face(scene, mesh, f), &light)
}

/// The material of mesh face `f`, which decides the baked group it goes to.
fn material_of_face(scene: &Scene, mesh: &Mesh, f: u32) -> crate::scene::MaterialId {
    scene.triangles[mesh.faces[f as usize].triangle as usize].material
}

/// Where each vertex of `bake.baked` takes its light from (`radiosity::bake::Stencil`): other
/// light on the bake's elements bakes onto the same vertices through it.
pub fn vertex_stencil(bake: &Bake) -> bake::Stencil {
    bake::stencil(&bake.mesh, &|f| {
        material_of_face(&bake.scene, &bake.mesh, f)
    })
}

/// The world-space corners of every triangle, as Embree takes them.
fn scene_triangles(scene: &Scene) -> Vec<[DVec3; 3]> {
    scene.triangles.iter().map(|t| t.positions).collect()
}

/// Element-average inter-reflected illuminance, lux per channel: `E_i = pi sum_j F_ij L_r,j`
/// over the reflected radiance `reflected` (the solution's, or a preview's so far).
fn indirect_illuminance(form_factors: &FormFactors, reflected: &[Rgb]) -> Vec<Rgb> {
    let mut e = form_factors.transport.apply(reflected);
    e.par_iter_mut().for_each(|v| *v *= PI);
    e
}
