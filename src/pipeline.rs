//! The bake, stage by stage: visibility, mesh, direct light with adaptive refinement, form
//! factors, solve, per-vertex bake, sensors. Each stage takes the previous stage's value; the
//! report records its time and rays. No file is touched here.

use crate::bake::{self, Baked, ElementLight};
use crate::direct::{DirectLight, DirectSample, DirectSettings};
use crate::error::{Error, Result};
use crate::form_factor::{self, FormFactorSettings, FormFactors};
use crate::light::Light;
use crate::math::{hash_offset, luminance, DVec3, Rgb};
use crate::mesh::{Mesh, MeshSettings, NONE, SEVEN_POINT_WEIGHTS};
use crate::report::{Counts, EnergyBalance, MaterialIlluminance, Refinement, Report, Stage};
use crate::scene::Scene;
use crate::sensors::{self, Reading, Sensor};
use crate::solve::{self, Solution, SolveSettings, SolverKind, System};
use crate::visibility::Visibility;
use rayon::prelude::*;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::time::Instant;

/// Speed against accuracy, as one choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Quality {
    Draft,
    Medium,
    High,
}

/// Everything a bake needs to know besides the scene.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BakeSettings {
    pub quality: Quality,
    /// Longest base element edge as a share of the scene diagonal.
    pub base_edge_share: f64,
    /// Smallest element edge as a share of the scene diagonal.
    pub min_edge_share: f64,
    /// Adaptive refinement passes (each may split an element once more).
    pub refine_passes: u32,
    /// An element splits when linear interpolation of its corners misses its direct
    /// illuminance (at edge midpoints or centroid) by more than this share of its mean.
    pub refine_contrast: f64,
    /// Contrast below this share of the scene's mean direct illuminance never splits.
    pub refine_floor: f64,
    pub crease_angle_deg: f64,
    pub form_factors: FormFactorSettings,
    pub direct: DirectSettings,
    pub solver: SolverKind,
    pub solve: SolveSettings,
    /// Rays per sensor for the inter-reflected part.
    pub sensor_rays: u32,
    /// Shadow rays per near emissive patch for a sensor's direct light.
    pub sensor_emitter_rays: u32,
    /// A sky seen through openings (daylight), if any.
    pub sky: Option<crate::sky::Sky>,
}

impl BakeSettings {
    /// The preset of a quality level, with the default solver and tolerance.
    pub fn preset(quality: Quality) -> BakeSettings {
        let seed = 0x1A3B_E27;
        let (base, min, passes, contrast, rays, vis, exact, emitter, sensor) = match quality {
            Quality::Draft => (1.0 / 6.0, 1.0 / 200.0, 2, 0.25, 64, 4, 1.0 / 16.0, 8, 4096),
            Quality::Medium => (
                1.0 / 12.0,
                1.0 / 400.0,
                3,
                0.1,
                256,
                8,
                1.0 / 32.0,
                16,
                16384,
            ),
            Quality::High => (
                1.0 / 20.0,
                1.0 / 800.0,
                4,
                0.05,
                512,
                16,
                1.0 / 64.0,
                32,
                65536,
            ),
        };
        BakeSettings {
            quality,
            base_edge_share: base,
            min_edge_share: min,
            refine_passes: passes,
            refine_contrast: contrast,
            refine_floor: 0.05,
            crease_angle_deg: 30.0,
            form_factors: FormFactorSettings {
                rays_per_element: rays,
                visibility_rays: vis,
                exact_threshold: exact,
                near_factor: 1.5,
                seed,
            },
            direct: DirectSettings {
                emitter_rays: emitter,
                far_factor: 8.0,
                sky_rays: emitter * 32,
                seed,
            },
            solver: SolverKind::GaussSeidel,
            solve: SolveSettings {
                tolerance: 1e-4,
                max_iterations: 10_000,
            },
            sensor_rays: sensor,
            sensor_emitter_rays: sensor / 16,
            sky: None,
        }
    }

    /// Refuse settings that cannot work.
    ///
    /// # Errors
    /// A tolerance outside (0, 1), zero rays, or shares outside (0, 1].
    pub fn validate(&self) -> Result<()> {
        let t = self.solve.tolerance;
        if !(t > 0.0 && t < 1.0) {
            return Err(Error::Setting {
                name: "--tolerance",
                message: format!("must be in (0, 1), got {t}"),
            });
        }
        if self.form_factors.rays_per_element == 0
            || self.sensor_rays == 0
            || self.direct.emitter_rays == 0
        {
            return Err(Error::Setting {
                name: "rays",
                message: "ray counts must be at least 1".into(),
            });
        }
        for (name, v) in [
            ("base_edge_share", self.base_edge_share),
            ("min_edge_share", self.min_edge_share),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(Error::Setting {
                    name: "mesh",
                    message: format!("{name} must be in (0, 1], got {v}"),
                });
            }
        }
        Ok(())
    }
}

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
}

/// An observer that shows nothing.
pub struct Silent;
impl Observer for Silent {}

/// Everything the bake computed.
pub struct Bake {
    pub mesh: Mesh,
    pub visibility: Visibility,
    pub direct: DirectLight,
    /// Direct illuminance at each element's 7 sample points, lux per channel.
    pub direct_samples: Vec<[Rgb; 7]>,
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

struct Timer<'a> {
    observer: &'a dyn Observer,
    stages: Vec<Stage>,
    start: Instant,
}

impl<'a> Timer<'a> {
    fn stage<T>(&mut self, name: &str, total: u64, f: impl FnOnce() -> (T, u64)) -> T {
        self.observer.begin(name, total);
        let t0 = Instant::now();
        let (value, rays) = f();
        self.observer.end();
        self.stages.push(Stage {
            name: name.into(),
            seconds: t0.elapsed().as_secs_f64(),
            rays,
        });
        value
    }
}

/// Run the bake of `scene`.
///
/// # Errors
/// Invalid settings, or Embree could not build its scene.
pub fn run(
    scene: &Scene,
    settings: &BakeSettings,
    sensors_in: &[Sensor],
    threads: usize,
    observer: &dyn Observer,
) -> Result<Bake> {
    settings.validate()?;
    let mut timer = Timer {
        observer,
        stages: Vec::new(),
        start: Instant::now(),
    };
    let mut skipped = Vec::new();
    let diagonal = scene.diagonal();
    let triangles: Vec<[DVec3; 3]> = scene.triangles.iter().map(|t| t.positions).collect();

    let mut visibility = timer.stage("visibility: build Embree scene", 0, || {
        (Visibility::new(&triangles, diagonal, threads), 0)
    })?;
    let panes = glazing(scene);
    visibility.set_glazing(panes.clone());
    if !visibility.has_glazing() {
        skipped.push(
            "glazing: no transmissive material, shadow rays are plain occlusion tests".into(),
        );
    }

    let mesh_settings = MeshSettings {
        max_edge_m: settings.base_edge_share * diagonal,
        min_area_m2: (settings.min_edge_share * diagonal).powi(2) * 0.5,
        max_depth: 14,
        crease_angle: settings.crease_angle_deg.to_radians(),
    };
    let mut mesh = timer.stage("mesh: patches and base elements", 0, || {
        (Mesh::build(scene, &mesh_settings), 0)
    });
    let one_sided = mesh
        .face_of_triangle
        .iter()
        .filter(|f| f[1] == NONE)
        .count();
    if one_sided > 0 {
        skipped.push(format!(
            "{one_sided} back faces of one-sided triangles take no part (black, non-emitting)"
        ));
    }

    let mut direct = DirectLight::new(&mesh, &scene.lights, settings.direct).with_sky(settings.sky);
    if settings.sky.is_some() && visibility.has_glazing() {
        let portals: Vec<crate::direct::Portal> = panes
            .iter()
            .enumerate()
            .filter_map(|(i, pane)| {
                let (normal, _) = pane.as_ref()?;
                let [a, b, c] = triangles[i];
                Some(crate::direct::Portal {
                    corners: triangles[i],
                    normal: *normal,
                    area_m2: 0.5 * (b - a).cross(c - a).length(),
                    triangle: i as u32,
                })
            })
            .collect();
        if portals.len() <= crate::direct::MAX_PORTALS {
            direct = direct.with_portals(portals);
        } else {
            skipped.push(format!(
                "sky portals: {} glazing triangles (more than {}); sky light through them is found by hemisphere rays alone",
                portals.len(),
                crate::direct::MAX_PORTALS
            ));
        }
    }

    // Direct light at element sample points, refined where it changes fast.
    let mut cache: HashMap<(u32, [i64; 3]), DirectSample> = HashMap::new();
    let mut refinement = Refinement::default();
    let mut direct_rays = 0u64;
    let mut covered_points = 0u64;
    let mut noise_limited = 0usize;
    // Faces (patches) do not change with refinement, only their elements.
    let glazing_face = glazing_faces(scene, &mesh);
    let (direct_samples, full_samples) = timer.stage("direct light and adaptive refinement", 0, || {
        let mut floor = 0.0;
        let mut pass = 0;
        loop {
            let full = evaluate_direct(&mesh, &visibility, &direct, &glazing_face, &mut cache, &mut direct_rays, &mut covered_points);
            let samples: Vec<[Rgb; 7]> = full.iter().map(|s| s.map(|d| d.total())).collect();
            if pass == 0 {
                let area: f64 = mesh.total_area_m2();
                let mean: f64 = samples.iter().zip(&mesh.elements).map(|(s, e)| e.area_m2 * luminance(weighted(s))).sum::<f64>() / area.max(f64::MIN_POSITIVE);
                floor = settings.refine_floor * mean;
            }
            if pass >= settings.refine_passes {
                refinement.stopped_because = format!("all {pass} refinement passes done");
                break ((samples, full), direct_rays);
            }
            // Per element: does its light depart from linear interpolation by more than the
            // contrast allows, and by more than the sky estimate's noise explains?
            let verdicts: Vec<(bool, bool)> = (0..mesh.elements.len() as u32)
                .into_par_iter()
                .map(|e| {
                    let el = &mesh.elements[e as usize];
                    if el.area_m2 / 4.0 < mesh_settings.min_area_m2 || mesh.depth(e) >= mesh_settings.max_depth {
                        return (false, false);
                    }
                    let y: [f64; 7] = samples[e as usize].map(luminance);
                    let mean = luminance(weighted(&samples[e as usize]));
                    let error = interpolation_error(&y);
                    if error <= settings.refine_contrast * mean.max(floor) {
                        return (false, false);
                    }
                    // A midpoint test combines three samples (sd x sqrt(1.5)); a gap within 3
                    // sd of that is Monte Carlo noise, not an edge.
                    let variance = full[e as usize].iter().map(|s| s.sky_variance).sum::<f64>() / 7.0;
                    (true, error > 3.0 * (1.5 * variance).sqrt())
                })
                .collect();
            noise_limited += verdicts.iter().filter(|v| v.0 && !v.1).count();
            let split: Vec<u32> = (0..mesh.elements.len() as u32)
                .filter(|&e| verdicts[e as usize].1)
                .collect();
            refinement.split_per_pass.push(split.len());
            if split.is_empty() {
                refinement.stopped_because = format!("pass {}: linear interpolation misses no element's direct light by more than {:.0}%", pass + 1, settings.refine_contrast * 100.0);
                break ((samples, full), direct_rays);
            }
            mesh.refine(scene, &split);
            pass += 1;
        }
    });
    drop(cache);
    if noise_limited > 0 {
        skipped.push(format!(
            "refinement: {noise_limited} element splits not made because the sky estimate's noise (3 standard deviations) explains the contrast"
        ));
    }
    let mut warnings = Vec::new();
    if covered_points > 0 {
        warnings.push(crate::error::Warning::new(
            "direct light",
            format!("{covered_points} sample points lie on overlapping coplanar faces; the light there is counted on one of them"),
        ));
    }
    if refinement.split_per_pass.last() == Some(&0) {
        skipped.push(format!("refinement: {}", refinement.stopped_because));
    }
    // Element averages: the closed-form unshadowed average times the shadowed share the 7
    // samples see. Exact wherever nothing casts a shadow, whatever the element's size.
    let direct_illuminance: Vec<Rgb> = timer.stage("direct light: element averages", 0, || {
        (
            direct_averages(&mesh, &direct, &full_samples, &glazing_faces(scene, &mesh)),
            0,
        )
    });
    // Light from outside (sky, ground, sun) on each element, from the same samples as the
    // elements' averages: the scene's intake of it is what the energy balance counts as emitted.
    let external: Vec<Rgb> = full_samples
        .iter()
        .map(|s| weighted(&s.map(|d| d.sky + d.beam)))
        .collect();
    let sky_view: Vec<f32> = full_samples
        .iter()
        .map(|s| {
            s.iter()
                .zip(SEVEN_POINT_WEIGHTS)
                .map(|(d, w)| d.sky_view * w)
                .sum::<f64>() as f32
        })
        .collect();
    drop(full_samples);
    let n = mesh.elements.len();

    let form_factors = timer.stage("form factors", n as u64, || {
        let ff = form_factor::compute(
            &mesh,
            &visibility,
            &triangles,
            diagonal,
            &settings.form_factors,
            &|d| observer.advance(d),
        );
        let rays = ff.stats.hemisphere_rays + ff.stats.visibility_rays;
        (ff, rays)
    });
    if form_factors.stats.convex_scene {
        skipped.push("visibility rays between linked elements: the scene is convex, no surface can shadow another".into());
    }

    let areas: Vec<f64> = mesh.elements.iter().map(|e| e.area_m2).collect();
    let reflectance: Vec<Rgb> = mesh.elements.iter().map(|e| e.reflectance).collect();
    let source: Vec<Rgb> = direct_illuminance
        .iter()
        .zip(&reflectance)
        .map(|(e, r)| *r * *e / PI)
        .collect();
    let system = System {
        matrix: &form_factors.matrix,
        reflectance: &reflectance,
        source: &source,
        areas: &areas,
    };
    let solution = timer.stage("solve", 0, || {
        (solve::solve(&system, settings.solver, &settings.solve), 0)
    });
    if solution.converged {
        skipped.push(format!(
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
    let indirect_illuminance: Vec<Rgb> = (0..n)
        .into_par_iter()
        .map(|i| {
            let row = form_factors.matrix.outer_view(i).expect("row");
            let mut sum = Rgb::ZERO;
            for (&j, &f) in row.indices().iter().zip(row.data()) {
                sum += solution.reflected[j as usize] * f as f64;
            }
            sum * PI
        })
        .collect();

    let energy = timer.stage("energy balance", 0, || {
        energy_balance(
            &mesh,
            &visibility,
            &direct,
            &scene.lights,
            &form_factors,
            &direct_illuminance,
            &indirect_illuminance,
            &solution.reflected,
            &external,
            &|e: &crate::mesh::Element| {
                let t = scene.triangles[mesh.faces[e.face as usize].triangle as usize].material;
                let m = &scene.materials[t.0 as usize];
                if m.transmission > 0.0 {
                    crate::mesh::material_glazing(m).diffuse_transmittance()
                } else {
                    0.0
                }
            },
        )
    });

    let baked = timer.stage("bake: per-vertex light", 0, || {
        let material_of_face =
            |f: u32| scene.triangles[mesh.faces[f as usize].triangle as usize].material;
        let light = ElementLight {
            direct: &direct_samples,
            indirect: &indirect_illuminance,
        };
        (bake::bake(&mesh, &material_of_face, &light), 0)
    });

    let readings = if sensors_in.is_empty() {
        Vec::new()
    } else {
        timer.stage("sensors", sensors_in.len() as u64, || {
            sensors::gather(
                sensors_in,
                &mesh,
                &visibility,
                &direct.with_emitter_rays(settings.sensor_emitter_rays),
                &solution.reflected,
                settings.sensor_rays,
                settings.form_factors.seed,
            )
        })
    };

    // Summaries of the baked illuminance, as a viewer of the file would compute them.
    let mut by_material = Vec::new();
    let (mut area, mut integral, mut lo, mut hi) = (0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY);
    for g in &baked.groups {
        let s = bake::summarise(&g.positions, &g.illuminance, &g.indices);
        area += s.area_m2;
        integral += s.area_m2 * s.mean_lux;
        lo = lo.min(s.min_lux);
        hi = hi.max(s.max_lux);
        by_material.push(MaterialIlluminance {
            material: scene.materials[g.material as usize].name.clone(),
            summary: s,
        });
    }
    let counts = Counts {
        triangles: scene.triangles.len(),
        patches: mesh.faces.len(),
        elements: n,
        links: form_factors.stats.links,
        exact_links: form_factors.stats.exact_links,
        sampled_links: form_factors.stats.sampled_links,
        smoothing_regions: mesh.n_regions,
        punctual_lights: scene.lights.len(),
        emissive_patches: direct.emitters.len(),
        baked_vertices: baked.groups.iter().map(|g| g.positions.len()).sum(),
        baked_triangles: baked.groups.iter().map(|g| g.indices.len() / 3).sum(),
    };
    let total_seconds = timer.start.elapsed().as_secs_f64();
    let rays_total: u64 = timer.stages.iter().map(|s| s.rays).sum();
    let ray_seconds: f64 = timer
        .stages
        .iter()
        .filter(|s| s.rays > 0)
        .map(|s| s.seconds)
        .sum();
    let report = Report {
        lambert_version: env!("CARGO_PKG_VERSION").into(),
        settings: serde_json::to_value(settings).unwrap_or_default(),
        counts,
        stages: timer.stages,
        total_seconds,
        rays_total,
        rays_per_second: if ray_seconds > 0.0 {
            rays_total as f64 / ray_seconds
        } else {
            0.0
        },
        peak_memory_bytes: crate::report::peak_memory_bytes(),
        solver: Some(solution.clone()),
        energy,
        refinement,
        illuminance: bake::IlluminanceSummary {
            area_m2: area,
            mean_lux: if area > 0.0 { integral / area } else { 0.0 },
            min_lux: if lo.is_finite() { lo } else { 0.0 },
            max_lux: if hi.is_finite() { hi } else { 0.0 },
        },
        illuminance_by_material: by_material,
        sensors: sensors_in.len(),
        skipped,
        warning_count: warnings.len(),
        warnings,
        ..Default::default()
    };
    Ok(Bake {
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

/// Per face of `mesh`, whether its material is glazing.
pub fn glazing_faces(scene: &Scene, mesh: &Mesh) -> Vec<bool> {
    mesh.faces
        .iter()
        .map(|f| {
            scene.materials[scene.triangles[f.triangle as usize].material.0 as usize].transmission
                > 0.0
        })
        .collect()
}

/// Per scene triangle, its pane (unit normal and glazing) if its material transmits.
pub fn glazing(scene: &Scene) -> Vec<Option<(DVec3, crate::glazing::Glazing)>> {
    scene
        .triangles
        .iter()
        .map(|t| {
            let m = &scene.materials[t.material.0 as usize];
            if m.transmission <= 0.0 {
                return None;
            }
            let [a, b, c] = t.positions;
            Some((
                (b - a).cross(c - a).normalize_or_zero(),
                crate::mesh::material_glazing(m),
            ))
        })
        .collect()
}

/// How far the light inside an element departs from the linear interpolation of its corners,
/// which is what the per-vertex bake shows: the largest gap at the edge midpoints and the
/// centroid. Smooth gradients cost nothing; shadow edges and the falloff near sources split.
fn interpolation_error(y: &[f64; 7]) -> f64 {
    let mid = |a: usize, b: usize, m: usize| (y[m] - 0.5 * (y[a] + y[b])).abs();
    mid(0, 1, 3)
        .max(mid(1, 2, 4))
        .max(mid(2, 0, 5))
        .max((y[6] - (y[0] + y[1] + y[2]) / 3.0).abs())
}

/// Element-average direct illuminance (see the comment at the call).
fn direct_averages(
    mesh: &Mesh,
    direct: &DirectLight,
    full_samples: &[[DirectSample; 7]],
    glazing_face: &[bool],
) -> Vec<Rgb> {
    (0..mesh.elements.len())
        .into_par_iter()
        .map(|i| {
            let e = &mesh.elements[i];
            let occluded = weighted(&full_samples[i].map(|s| s.occluded));
            let unoccluded = luminance(weighted(&full_samples[i].map(|s| s.unoccluded)));
            // The sky has no closed form through openings: its 7-point average stands.
            let sky = weighted(&full_samples[i].map(|s| s.sky));
            // Panes keep only the light of inside sources (see `evaluate_direct`): their
            // 7-point average, without the closed form, which would count the sun again.
            if unoccluded <= 0.0 || glazing_face[e.face as usize] {
                return occluded + sky;
            }
            direct.unoccluded_average(&e.corners, e.normal) * (luminance(occluded) / unoccluded)
                + sky
        })
        .collect()
}

/// 7-point average of an element's samples.
fn weighted(samples: &[Rgb; 7]) -> Rgb {
    samples
        .iter()
        .zip(SEVEN_POINT_WEIGHTS)
        .map(|(s, w)| *s * w)
        .sum()
}

/// Direct illuminance at the 7 points of every element, reusing points already evaluated
/// (shared corners, and the points refinement keeps).
fn evaluate_direct(
    mesh: &Mesh,
    vis: &Visibility,
    direct: &DirectLight,
    glazing_face: &[bool],
    cache: &mut HashMap<(u32, [i64; 3]), DirectSample>,
    rays: &mut u64,
    covered_points: &mut u64,
) -> Vec<[DirectSample; 7]> {
    let points: Vec<[DVec3; 7]> = (0..mesh.elements.len() as u32)
        .map(|e| mesh.seven_points(e))
        .collect();
    let mut missing: Vec<(u32, [i64; 3], DVec3)> = Vec::new();
    let mut queued: std::collections::HashSet<(u32, [i64; 3])> = std::collections::HashSet::new();
    for (e, pts) in points.iter().enumerate() {
        let face = mesh.elements[e].face;
        for &p in pts {
            let key = (face, mesh.weld_key(p));
            if !cache.contains_key(&key) && queued.insert(key) {
                missing.push((face, key.1, p));
            }
        }
    }
    let values: Vec<(DirectSample, u64, bool)> = missing
        .par_iter()
        .map(|&(face, key, p)| {
            // Sample a hair inside the face: on an edge shared with an emitter the point form
            // factor jumps (0 on the edge, its limit just inside), and the limit is what the
            // surface receives.
            let f = &mesh.faces[face as usize];
            let centre = (f.corners[0] + f.corners[1] + f.corners[2]) / 3.0;
            let p = p + (centre - p) * 1e-6;
            let hash = ((face as u64) << 32)
                ^ (key[0] as u64).wrapping_mul(31)
                ^ (key[1] as u64).wrapping_mul(1_000_003)
                ^ (key[2] as u64).wrapping_mul(998_244_353);
            let n = f.normal;
            // Overlapping coplanar faces: if another surface facing the same way lies on this
            // point (a ray dropped onto it meets the other first), light that lands here lands
            // on that one; counting it on both would create energy.
            let inside = p + (centre - p) * 1e-4;
            let drop_from = vis.offset(inside, n);
            if let Some(hit) = vis.intersect(drop_from, -n) {
                let other = hit.triangle != f.triangle;
                if other && hit.distance < 3.0 * vis.epsilon_at(inside) {
                    let front =
                        &mesh.faces[mesh.face_of_triangle[hit.triangle as usize][0] as usize];
                    if mesh.face_hit(hit.triangle, (-n).dot(front.normal)) != NONE {
                        return (DirectSample::default(), 1, true);
                    }
                }
            }
            let (mut sample, r) = direct.sample(vis, p, n, hash);
            if glazing_face[face as usize] {
                // Outside light at a pane is what the pane passes (counted where it lands
                // inside) or sends back outside: none of it stays in the scene here.
                sample.occluded -= sample.beam;
                sample.unoccluded = sample.occluded;
                sample.beam = Rgb::ZERO;
                sample.sky = Rgb::ZERO;
                sample.sky_view = 0.0;
                sample.sky_variance = 0.0;
            }
            (sample, r + 1, false)
        })
        .collect();
    for ((face, key, _), (value, r, covered)) in missing.into_iter().zip(values) {
        cache.insert((face, key), value);
        *rays += r;
        if covered {
            *covered_points += 1;
        }
    }
    points
        .iter()
        .enumerate()
        .map(|(e, pts)| {
            let face = mesh.elements[e].face;
            pts.map(|p| cache[&(face, mesh.weld_key(p))])
        })
        .collect()
}

/// Where the light went. Flux leaving element `i` is `pi A_i L_i`; the share of it that no
/// element receives, `1 - sum_j F_ij`, is split into "escaped" and "back faces" as the
/// element's rays found them. Punctual lights' escape is estimated by rays from the light.
///
/// Light from outside (sky, ground, sun: `external` per element) counts as emitted where the
/// scene takes it in. A glazing element of transmission `t` passes the share `t` of what
/// reaches it: of outside light that share is counted where it lands inside, and of inside
/// light it leaves the scene (escaped).
#[allow(clippy::too_many_arguments)]
fn energy_balance(
    mesh: &Mesh,
    vis: &Visibility,
    direct: &DirectLight,
    lights: &[Light],
    ff: &FormFactors,
    direct_illuminance: &[Rgb],
    indirect_illuminance: &[Rgb],
    reflected: &[Rgb],
    external: &[Rgb],
    transmission_of: &(dyn Fn(&crate::mesh::Element) -> f64 + Sync),
) -> (EnergyBalance, u64) {
    let mut rays = 0u64;
    let mut emitted = luminance(direct.emitter_flux());
    let (mut direct_escaped, mut direct_back) = (0.0, 0.0);
    let (mut escaped, mut back) = (0.0, 0.0);
    let (mut received, mut absorbed, mut reflected_lm) = (0.0, 0.0, 0.0);
    for (i, e) in mesh.elements.iter().enumerate() {
        let row_sum: f64 = ff
            .matrix
            .outer_view(i)
            .map(|r| r.data().iter().map(|&f| f as f64).sum())
            .unwrap_or(0.0);
        let loss = (1.0 - row_sum).max(0.0);
        let (esc, bk) = (ff.escape[i] as f64, ff.back[i] as f64);
        let (esc_share, back_share) = if esc + bk > 0.0 {
            (esc / (esc + bk), bk / (esc + bk))
        } else {
            (1.0, 0.0)
        };
        let emitted_here = PI * e.area_m2 * luminance(e.emission);
        direct_escaped += emitted_here * loss * esc_share;
        direct_back += emitted_here * loss * back_share;
        let reflected_here = PI * e.area_m2 * luminance(reflected[i]);
        escaped += reflected_here * loss * esc_share;
        back += reflected_here * loss * back_share;
        let t = transmission_of(e);
        let outside = luminance(external[i]);
        let e_rgb = direct_illuminance[i] + indirect_illuminance[i];
        let e_total = luminance(e_rgb);
        let inside_direct = luminance(direct_illuminance[i]) - outside;
        emitted += e.area_m2 * (1.0 - t) * outside;
        received += e.area_m2 * ((1.0 - t) * outside + inside_direct);
        escaped += e.area_m2 * t * (e_total - outside);
        let kept = (Rgb::splat(1.0 - t) - e.reflectance).max(Rgb::ZERO);
        absorbed += e.area_m2 * luminance(kept * e_rgb);
        reflected_lm += e.area_m2 * luminance(e.reflectance * e_rgb);
    }
    // Point and spot lights: their flux, and the share of it rays from the light lose.
    for light in lights {
        let Some(flux) = light.emitted_flux() else {
            continue;
        };
        let flux = luminance(flux);
        emitted += flux;
        let (esc_share, back_share, r) = punctual_losses(mesh, vis, light);
        rays += r;
        direct_escaped += flux * esc_share;
        direct_back += flux * back_share;
    }
    let lost = escaped + back + direct_escaped + direct_back;
    let relative = |x: f64| if emitted > 0.0 { x / emitted } else { 0.0 };
    (
        EnergyBalance {
            emitted_lm: emitted,
            direct_received_lm: received,
            absorbed_lm: absorbed,
            reflected_lm,
            escaped_lm: escaped + direct_escaped,
            back_faces_lm: back + direct_back,
            relative_error: relative((emitted - absorbed - lost).abs()),
            direct_relative_error: relative(
                (emitted - received - direct_escaped - direct_back).abs(),
            ),
            back_face_share: relative(back + direct_back),
        },
        rays,
    )
}

/// Share of a point or spot light's flux that leaves the scene, and that reaches the back of
/// one-sided surfaces, from rays distributed like the light's intensity.
fn punctual_losses(mesh: &Mesh, vis: &Visibility, light: &Light) -> (f64, f64, u64) {
    let (position, spot) = match *light {
        Light::Point { position, .. } => (position, None),
        Light::Spot {
            position,
            direction,
            inner_cone,
            outer_cone,
            ..
        } => (position, Some((direction, inner_cone, outer_cone))),
        Light::Directional { .. } => return (0.0, 0.0, 0),
    };
    let count = 65_536u32;
    let rotation = hash_offset(0xFEED);
    let (mut total, mut escaped, mut back) = (0.0, 0.0, 0.0);
    for k in 0..count {
        let (a, b) = crate::math::r2_point(k, rotation);
        // Uniform direction on the sphere (Archimedes: z uniform in [-1, 1]).
        let z = 1.0 - 2.0 * a;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * b;
        let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
        let weight = match spot {
            Some((axis, inner, outer)) => crate::light::spot_falloff(d.dot(axis), inner, outer),
            None => 1.0,
        };
        if weight <= 0.0 {
            continue;
        }
        total += weight;
        match vis.intersect(position, d) {
            None => escaped += weight,
            Some(hit) => {
                let front = &mesh.faces[mesh.face_of_triangle[hit.triangle as usize][0] as usize];
                if mesh.face_hit(hit.triangle, d.dot(front.normal)) == NONE {
                    back += weight;
                }
            }
        }
    }
    if total > 0.0 {
        (escaped / total, back / total, count as u64)
    } else {
        (0.0, 0.0, count as u64)
    }
}
