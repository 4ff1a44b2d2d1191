//! The bake, stage by stage: visibility, mesh, direct light with adaptive refinement, element
//! averages, form factors, solve, energy balance, per-vertex bake, sensors. Each stage is one
//! function of the radiosity core (`crate::radiosity`) taking the previous stage's value; `run`
//! is their list, and records each stage's time and rays in the report. No file is touched
//! here.

mod geometry;
mod light;
pub mod memory;
mod observer;
mod outputs;
pub mod report;
pub mod settings;
mod stage;
mod vertices;

pub use observer::{Observer, Preview, Silent};
pub use settings::{BakeSettings, Choices, Quality};

use crate::error::Result;
use crate::math::Rgb;
use crate::radiosity::bake::Baked;
use crate::radiosity::direct::DirectLight;
use crate::radiosity::form_factor::FormFactors;
use crate::radiosity::mesh::Mesh;
use crate::radiosity::sensors::{self, Reading, Sensor};
use crate::radiosity::solve::Solution;
use crate::radiosity::visibility::Visibility;
use crate::radiosity::{bake, refine};
use crate::scene::Scene;
use geometry::Geometry;
use light::indirect_illuminance;
use report::Report;
use stage::{Run, Summary};
use vertices::material_of_face;

/// Everything the bake computed.
pub struct Bake {
    /// The scene as meshed: the input's triangles split along contacts (`radiosity::conform`);
    /// the mesh's triangle indices refer to it.
    pub scene: Scene,
    /// Faces, their quadtrees and the elements the solve is over, as refined.
    pub mesh: Mesh,
    /// The Embree scene of the meshed scene (without the sides no light reaches).
    pub visibility: Visibility,
    /// The light sources: lamps, emissive patches, the sky with its portals.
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
    /// The transport operator `F` with visibility, as links between clusters.
    pub form_factors: FormFactors,
    /// Reflected radiance per element, cd/m2 per channel, and how the solve converged.
    pub solution: Solution,
    /// Per-vertex luminance and illuminance, grouped by material (and by light group).
    pub baked: Baked,
    /// Where the display mesh's added vertices came from (`radiosity::display`).
    pub lineage: crate::radiosity::display::Lineage,
    /// The sensors' readings, in the order of the sensors given.
    pub readings: Vec<Reading>,
    /// Counts, stage times, rays, memory, energy balance, viewer error and warnings.
    pub report: Report,
}

/// Run the bake of `scene`, with `sensors` read off the solution.
///
/// # Errors
/// Invalid settings, or Embree could not build its scene.
// Long: the bake's phases in order; what is left is handing each its inputs and building Bake.
pub fn run(
    scene: &Scene,
    settings: &BakeSettings,
    sensors: &[Sensor],
    threads: usize,
    observer: &dyn Observer,
) -> Result<Bake> {
    settings.validate()?;
    let scene_in_triangles = scene.triangles.len();
    let budget = memory::Budget::new(settings.max_memory_bytes);
    let mut run = Run::new(observer);
    let mut geometry = run.geometry(scene, settings, threads)?;
    let lit = run.direct(&mut geometry, settings, &budget)?;
    let (form_factors, memory) = run.transport(&geometry, &lit, settings, &budget)?;
    let g = &geometry;
    let (scene, mesh) = (&g.scene, &g.mesh);
    let solution = run.solve(g, &lit, &form_factors, settings);
    let indirect_illuminance = indirect_illuminance(&form_factors, &solution.reflected);
    let energy = run.energy_balance(g, &lit, &form_factors, &indirect_illuminance, &solution);
    let (mut baked, footings) = run.bake(scene, mesh, &lit.direct_samples, &indirect_illuminance);
    let light_groups = run.light_groups(
        &mut baked,
        &lit.group_inputs(g, &form_factors, &indirect_illuminance, settings),
        settings,
    );
    let reader = lit.display_reader(g, &solution.reflected, &indirect_illuminance, settings);
    let (display, lineage) = run.display(&mut baked, footings, &reader, settings, &budget);
    let sensor_direct = lit.direct.with_emitter_rays(settings.sensor_emitter_rays);
    let lighting = lit.lighting(
        g,
        &sensor_direct,
        &solution.reflected,
        &indirect_illuminance,
        settings,
    );
    let (readings, sensors_gathered) = run.sensors(sensors, &lighting, settings);
    finite_results(scene, &baked, &readings)?;
    let viewer_error = run.viewer_error(&lighting, &baked, settings);
    run.warn_about_the_solve(&energy, &solution, settings);
    let mut report = run.report(
        scene,
        settings,
        Summary {
            mesh,
            direct: &lit.direct,
            form_factors: &form_factors,
            solution: &solution,
            baked: &baked,
            energy,
            refinement: lit.refinement,
            sensors: sensors.len(),
            sensors_gathered,
            viewer_error,
            conform: g.conform_stats.clone(),
            scale: g.scales.stats.clone(),
            memory,
            input_triangles: scene_in_triangles,
        },
    );
    report.light_groups = light_groups;
    report.display = Some(display);
    let Geometry {
        scene,
        mesh,
        visibility,
        ..
    } = geometry;
    Ok(Bake {
        scene,
        mesh,
        visibility,
        direct: lit.direct,
        direct_samples: lit.direct_samples,
        direct_illuminance: lit.direct_illuminance,
        indirect_illuminance,
        sky_view: lit.sky_view,
        form_factors,
        solution,
        baked,
        lineage,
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

/// Where each vertex of `bake.baked` takes its light from (`radiosity::bake::Stencil`): other
/// light on the bake's elements bakes onto the same vertices through it.
pub fn vertex_stencil(bake: &Bake) -> bake::Stencil {
    let mut stencil = bake::stencil(&bake.mesh, &|f| {
        material_of_face(&bake.scene, &bake.mesh, f)
    });
    crate::radiosity::display::extend(&mut stencil, &bake.lineage);
    stencil
}
