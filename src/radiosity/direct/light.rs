//! `DirectLight`, all sources of direct light in a scene, with its parts' types: how it is made
//! (from a mesh's emissive faces and the punctual lights, or one light group's), and its queries
//! at a point (`illuminance`, `sample`, `source_sample`).

use super::coplanar::join_coplanar;
use super::emitter::{power_weight, Emitter, NO_OUTLINE};
use super::grid::{Grid, Reach};
use super::labels::{GroupSplit, Split};
use super::outline::Outline;
use crate::daylight::sky::Sky;
use crate::math::{barycentric_point, hash_offset, r2_point, triangle_sample, DVec3, Rgb};
use crate::radiosity::kernel::point_to_front_polygon;
use crate::radiosity::mesh::Mesh;
use crate::radiosity::visibility::Visibility;
use crate::scene::light::Light;
use std::f64::consts::PI;
use std::sync::Arc;

/// Direct illuminance at a point, lux per channel: with shadows, and as if nothing blocked.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DirectSample {
    /// Shadowed light from the sources, lux per channel.
    pub occluded: Rgb,
    /// Unshadowed light from the sources, lux per channel.
    pub unoccluded: Rgb,
    /// Sky and ground light through openings (rays that leave the scene), lux per channel.
    pub sky: Rgb,
    /// The part of `occluded` from directional lights (the sun), lux per channel.
    pub beam: Rgb,
    /// Cosine-weighted share of the hemisphere from which sky or ground reaches the point
    /// (through openings or glazing), in [0, 1]; 0 without a sky.
    pub sky_view: f64,
    /// Variance of the Monte Carlo estimate of `sky` (photometric, lux^2): refinement must not
    /// chase noise.
    pub sky_variance: f64,
}

impl DirectSample {
    /// Everything that arrives: shadowed light from sources plus the sky.
    pub fn total(&self) -> Rgb {
        self.occluded + self.sky
    }
}

/// A point the direct light is found at: its place `x` and normal `n`, the origin its shadow
/// rays leave from (`Visibility::offset`), and the key its random numbers are drawn from.
#[derive(Clone, Copy)]
pub(super) struct At<'a> {
    pub(super) vis: &'a Visibility,
    pub(super) x: DVec3,
    pub(super) n: DVec3,
    pub(super) origin: DVec3,
    pub(super) key: u64,
}

#[derive(Debug, Clone)]
pub(super) struct TreeNode {
    pub(super) centre: DVec3,
    pub(super) radius: f64,
    /// Range of `order` this node covers.
    pub(super) start: u32,
    pub(super) end: u32,
    /// Children, or `u32::MAX` for a leaf.
    pub(super) left: u32,
    pub(super) right: u32,
    /// Range of `DirectLight::bins` summing this node's members by facing (empty for a node
    /// of at most `SMALL_GROUP` members, which is summed member by member).
    pub(super) bins: (u32, u32),
}

impl TreeNode {
    /// Whether the group is summed by its facing bins (and its members drawn by power).
    pub(super) fn large(&self) -> bool {
        self.bins.1 > self.bins.0
    }
}

/// The members of a large far group that face alike (their normals in one of 26 direction
/// cones, `facing_bin`), summed as one oriented point source: their power (sum of `L A`, cd
/// per channel), power-weighted centroid and mean normal. Seen from beyond `far_factor` (8)
/// times the group's radius, the first-order errors of position and orientation cancel about
/// the centroid and the mean normal; what is left is of the order of (radius / distance)^2 and
/// of the cone's spread squared. A fluorescent tube's facets face every way around its axis,
/// so one normal per group would not do; summing member by member cost about 700 kernels a
/// point on the Radiance office (724 emissive patches, nearly all in far groups).
#[derive(Debug, Clone, Copy)]
pub(super) struct Bin {
    pub(super) power: Rgb,
    pub(super) centroid: DVec3,
    pub(super) normal: DVec3,
}

/// Settings for direct light.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct DirectSettings {
    /// Shadow rays toward an emissive patch that subtends little of the hemisphere.
    pub emitter_rays: u32,
    /// An emitter group further than this many times its radius is summed as point sources.
    pub far_factor: f64,
    /// Cosine-distributed rays per point toward the sky (when there is one).
    pub sky_rays: u32,
    /// Seed of the sample sequences.
    pub seed: u64,
}

/// A glazing triangle that sky light enters through: sampled like an area source, so that
/// a room lit by its windows needs few rays per point (sky "portals").
#[derive(Debug, Clone)]
pub struct Portal {
    /// The pane's corners.
    pub corners: [DVec3; 3],
    /// Its outward normal (unit).
    pub normal: DVec3,
    /// Its area, m2.
    pub area_m2: f64,
    /// Scene triangle index (what `Visibility::escape` reports as the first pane).
    pub triangle: u32,
}

/// Above this many glazing triangles, sky light is found by hemisphere rays alone: sampling
/// every pane from every point would cost more than it saves.
pub const MAX_PORTALS: usize = 256;

/// Where each large group's light reaches (`reach::Reach`), per tree node; `None` for a node
/// too small to keep one or whose reach would be too large.
#[derive(Debug, Default)]
pub(super) struct Reaches {
    pub(super) grid: Option<Grid>,
    pub(super) node: Vec<Option<Reach>>,
    /// Rays shot to find them.
    pub(super) rays: u64,
}

/// All sources of direct light in a scene.
pub struct DirectLight {
    /// Point, spot, directional and goniometric lights.
    pub lights: Vec<Light>,
    /// Emissive patches.
    pub emitters: Vec<Emitter>,
    pub(super) order: Vec<u32>,
    /// Prefix sums of the members' power (summed over channels) along `order`: a member of a
    /// node drawn in proportion to its power by bisection.
    pub(super) power_prefix: Vec<f64>,
    pub(super) nodes: Vec<TreeNode>,
    pub(super) bins: Vec<Bin>,
    pub(super) settings: DirectSettings,
    pub(super) sky: Option<Sky>,
    pub(super) portals: Vec<Portal>,
    /// Scene triangle index to portal index.
    pub(super) portal_of: std::collections::HashMap<u32, usize>,
    pub(super) reaches: Arc<Reaches>,
    /// Coplanar emitting pieces joined (`Emitter::outline`).
    pub(super) outlines: Arc<Vec<Outline>>,
    /// The light groups its samples tell apart (`with_groups`), if any.
    pub(super) groups: Option<Arc<GroupSplit>>,
}

impl DirectLight {
    /// Add a sky seen through openings.
    pub fn with_sky(mut self, sky: Option<Sky>) -> DirectLight {
        self.sky = sky;
        self
    }

    /// The sky, if the scene has one.
    pub fn sky(&self) -> Option<Sky> {
        self.sky
    }

    /// The glazing triangles the sky is sampled through (`with_portals`).
    pub fn portals(&self) -> &[Portal] {
        &self.portals
    }

    /// Sample sky light through these glazing triangles as area sources; hemisphere rays then
    /// count only the light that leaves through no glass (unglazed openings).
    pub fn with_portals(mut self, portals: Vec<Portal>) -> DirectLight {
        self.portal_of = portals
            .iter()
            .enumerate()
            .map(|(i, p)| (p.triangle, i))
            .collect();
        self.portals = portals;
        self
    }

    /// Gather the emissive faces of `mesh` (emission averaged over each face's elements) and
    /// the punctual lights.
    pub fn new(mesh: &Mesh, lights: &[Light], settings: DirectSettings) -> DirectLight {
        DirectLight::new_where(mesh, lights, settings, &|_| true)
    }

    /// `new` with only the faces for which `emits` (by face index) says so emitting: one light
    /// group's sources (`radiosity::groups`).
    pub fn new_where(
        mesh: &Mesh,
        lights: &[Light],
        settings: DirectSettings,
        emits: &(dyn Fn(u32) -> bool + Sync),
    ) -> DirectLight {
        let mut sum = vec![Rgb::ZERO; mesh.faces.len()];
        for e in &mesh.elements {
            sum[e.face as usize] += e.emission * e.area_m2;
        }
        let pieces: Vec<(u32, Emitter)> = mesh
            .faces
            .iter()
            .zip(&sum)
            .enumerate()
            .filter(|(k, (f, s))| s.max_element() > 0.0 && f.area_m2 > 0.0 && emits(*k as u32))
            .map(|(k, (f, s))| {
                (
                    f.region,
                    Emitter {
                        corners: f.corners,
                        normal: f.normal,
                        centroid: (f.corners[0] + f.corners[1] + f.corners[2]) / 3.0,
                        area_m2: f.area_m2,
                        luminance: *s / f.area_m2,
                        outline: NO_OUTLINE,
                        face: k as u32,
                    },
                )
            })
            .collect();
        let (emitters, outlines) = join_coplanar(pieces);
        DirectLight::assemble(emitters, outlines, lights, settings)
    }

    /// Emissive pieces joined into outlines (`join_coplanar`), and the pieces they hold.
    pub fn outline_summary(&self) -> (usize, usize) {
        (
            self.outlines.len(),
            self.outlines.iter().map(Outline::piece_count).sum(),
        )
    }

    /// A point of emitter `em` from a point `(a, b)` of the unit square, uniform by area.
    #[inline]
    pub(super) fn emitter_point(&self, em: &Emitter, a: f64, b: f64) -> DVec3 {
        if em.outline == NO_OUTLINE {
            let (u, v) = triangle_sample(a, b);
            barycentric_point(&em.corners, u, v)
        } else {
            self.outlines[em.outline as usize].point(a, b)
        }
    }

    /// Exact point form factor from `x` (unit normal `n`) to emitter `em`, 0 behind it.
    #[inline]
    pub(super) fn emitter_form_factor(&self, em: &Emitter, x: DVec3, n: DVec3) -> f64 {
        if em.outline != NO_OUTLINE {
            return self.outlines[em.outline as usize].form_factor(x, n);
        }
        point_to_front_polygon(x, n, &em.corners, em.normal)
    }

    /// Distance from `x` to emitter `em`'s nearest point.
    pub(super) fn emitter_gap(&self, em: &Emitter, x: DVec3) -> f64 {
        if em.outline == NO_OUTLINE {
            (crate::math::closest_point_on_triangle(x, &em.corners) - x).length()
        } else {
            self.outlines[em.outline as usize].gap(x)
        }
    }

    /// The emissive triangles `emitters` (the tree built over them) and the punctual lights.
    pub fn from_emitters(
        emitters: Vec<Emitter>,
        lights: &[Light],
        settings: DirectSettings,
    ) -> DirectLight {
        DirectLight::assemble(emitters, Vec::new(), lights, settings)
    }

    pub(super) fn assemble(
        emitters: Vec<Emitter>,
        outlines: Vec<Outline>,
        lights: &[Light],
        settings: DirectSettings,
    ) -> DirectLight {
        let mut direct = DirectLight {
            lights: lights.to_vec(),
            order: (0..emitters.len() as u32).collect(),
            power_prefix: Vec::new(),
            emitters,
            nodes: Vec::new(),
            bins: Vec::new(),
            settings,
            sky: None,
            portals: Vec::new(),
            portal_of: Default::default(),
            reaches: Arc::default(),
            outlines: Arc::new(outlines),
            groups: None,
        };
        if !direct.emitters.is_empty() {
            direct.build(0, direct.emitters.len() as u32);
        }
        let mut running = 0.0;
        direct.power_prefix = std::iter::once(0.0)
            .chain(direct.order.iter().map(|&e| {
                running += power_weight(&direct.emitters[e as usize]);
                running
            }))
            .collect();
        direct
    }

    /// Punctual and directional lights alone, no emissive faces (the sun of an annual hour:
    /// nothing to gather from the mesh).
    pub fn lights_only(lights: &[Light], settings: DirectSettings) -> DirectLight {
        DirectLight {
            lights: lights.to_vec(),
            emitters: Vec::new(),
            order: Vec::new(),
            power_prefix: Vec::new(),
            nodes: Vec::new(),
            bins: Vec::new(),
            settings,
            sky: None,
            portals: Vec::new(),
            portal_of: Default::default(),
            reaches: Arc::default(),
            outlines: Arc::default(),
            groups: None,
        }
    }

    /// The same sources with `emitter_rays` shadow rays per near emissive patch: sensors are
    /// few and each value is a deliverable, so they afford many more than the bake's points.
    pub fn with_emitter_rays(&self, emitter_rays: u32) -> DirectLight {
        DirectLight {
            lights: self.lights.clone(),
            emitters: self.emitters.clone(),
            order: self.order.clone(),
            power_prefix: self.power_prefix.clone(),
            nodes: self.nodes.clone(),
            bins: self.bins.clone(),
            settings: DirectSettings {
                emitter_rays,
                sky_rays: self.settings.sky_rays
                    * (emitter_rays / self.settings.emitter_rays.max(1)).max(1),
                ..self.settings
            },
            sky: self.sky,
            portals: self.portals.clone(),
            portal_of: self.portal_of.clone(),
            reaches: Arc::clone(&self.reaches),
            outlines: Arc::clone(&self.outlines),
            groups: self.groups.clone(),
        }
    }

    /// True when nothing emits.
    pub fn is_empty(&self) -> bool {
        self.lights.is_empty() && self.emitters.is_empty()
    }

    /// Direct illuminance at `x` on a surface (or sensor) facing unit `n`, lux per channel, and
    /// the number of shadow rays cast. `key` decorrelates sample patterns between points.
    pub fn illuminance(&self, vis: &Visibility, x: DVec3, n: DVec3, key: u64) -> (Rgb, u64) {
        let (sample, rays) = self.sample(vis, x, n, key);
        (sample.total(), rays)
    }

    /// Direct illuminance at `x` with and without shadows, and the shadow rays cast.
    pub fn sample(&self, vis: &Visibility, x: DVec3, n: DVec3, key: u64) -> (DirectSample, u64) {
        self.sample_split(vis, x, n, key, None)
    }

    /// `sample`, its shadowed light also told apart by light group into `split` (with
    /// `with_groups`; `split::Split`): the same rays and the same value.
    pub fn sample_split(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        key: u64,
        mut split: Option<&mut Split>,
    ) -> (DirectSample, u64) {
        let (mut total, sky_rays) = self.sky_sample(vis, x, n, key);
        if let Some(s) = split.as_deref_mut().filter(|s| s.outside) {
            self.split_sky(s, total.sky);
        }
        let (sources, rays) = self.source_sample(vis, x, n, key, split);
        total.occluded = sources.occluded;
        total.unoccluded = sources.unoccluded;
        total.beam = sources.beam;
        (total, sky_rays + rays)
    }

    /// The sources' part of `sample` alone (lights, the sun and emissive surfaces: `occluded`,
    /// `unoccluded` and `beam`), and the rays cast; told apart by group into `split` when
    /// given.
    // Long: one match over the source kinds, each with its own sampling.
    pub fn source_sample(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        key: u64,
        mut split: Option<&mut Split>,
    ) -> (DirectSample, u64) {
        let mut total = DirectSample::default();
        let mut rays = 0u64;
        let origin = vis.offset(x, n);
        for (i, light) in self.lights.iter().enumerate() {
            // A luminaire's opening near the point: one shadow ray to each part of it.
            if let Some(parts) = light.near_field(x, n, self.settings.emitter_rays) {
                for a in parts {
                    rays += 1;
                    let tau = vis.transmittance(origin, x + a.to_light * a.distance);
                    total.unoccluded += a.illuminance_lux;
                    total.occluded += a.illuminance_lux * tau;
                    if let Some(s) = split.as_deref_mut() {
                        self.split_light(s, i, a.illuminance_lux * tau);
                    }
                }
                continue;
            }
            let Some(arrival) = light.arrival(x, n) else {
                continue;
            };
            let tau = match *light {
                // The sun's disk: shadow rays spread over its cone, so shadows have their
                // penumbra (0.5 degrees across: 9 mm at a metre).
                Light::Directional { angular_radius, .. } if angular_radius > 0.0 => {
                    let count = self.settings.emitter_rays.max(1);
                    let rotation = hash_offset(self.settings.seed ^ key ^ 0x5A11);
                    let (t1, t2) = crate::math::tangent_frame(arrival.to_light);
                    let mut sum = 0.0;
                    for k in 0..count {
                        let (a, b) = r2_point(k, rotation);
                        // Uniform over the disk, in the small-angle limit.
                        let (r, phi) = (angular_radius * a.sqrt(), 2.0 * PI * b);
                        let d = (arrival.to_light + t1 * (r * phi.cos()) + t2 * (r * phi.sin()))
                            .normalize();
                        sum += vis.transmittance_ray(origin, d, f64::INFINITY);
                    }
                    rays += count as u64;
                    sum / count as f64
                }
                _ => {
                    rays += 1;
                    if arrival.distance.is_finite() {
                        vis.transmittance(origin, x + arrival.to_light * arrival.distance)
                    } else {
                        vis.transmittance_ray(origin, arrival.to_light, f64::INFINITY)
                    }
                }
            };
            total.unoccluded += arrival.illuminance_lux;
            total.occluded += arrival.illuminance_lux * tau;
            let beam = matches!(light, Light::Directional { .. });
            if beam {
                total.beam += arrival.illuminance_lux * tau;
            }
            if let Some(s) = split.as_deref_mut().filter(|s| s.outside || !beam) {
                self.split_light(s, i, arrival.illuminance_lux * tau);
            }
        }
        if !self.nodes.is_empty() {
            let at = At {
                vis,
                x,
                n,
                origin,
                key,
            };
            let (value, r) = self.emitter_light(at, split);
            total.occluded += value.occluded;
            total.unoccluded += value.unoccluded;
            rays += r;
        }
        (total, rays)
    }

    /// Luminous flux the emissive patches emit, lm per channel (`Phi = pi L A`).
    pub fn emitter_flux(&self) -> Rgb {
        self.emitters
            .iter()
            .map(|e| e.luminance * (PI * e.area_m2))
            .sum()
    }
}
