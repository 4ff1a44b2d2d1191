//! View-independent rendering of a bake: primary rays (Embree) find the surface, the baked
//! per-vertex luminance is interpolated across the triangle (Gouraud), nothing is re-solved.
//! With `--specular`, a recursive ray-traced pass adds mirror, glossy and transparent surfaces
//! on top, taking every diffuse hit's radiance from the bake (the two-pass method, Wallace,
//! Cohen, Greenberg 1987). Units: cd/m2 out, lux for the illuminance layer, metres for depth.

pub mod glare;
pub mod specular;

use crate::error::{Error, Result};
use crate::math::{hash_offset, r2_point, DVec3, Rgb};
use crate::radiosity::visibility::Visibility;
use crate::scene::light::Light;
use crate::scene::{Camera, Projection};
use rayon::prelude::*;

/// What the specular pass needs to know of a material.
#[derive(Debug, Clone)]
pub struct Surface {
    /// The material's name.
    pub name: String,
    /// Base colour (linear): the metal's reflectance and the glass's tint.
    pub base_color: Rgb,
    /// glTF `metallicFactor`.
    pub metallic: f64,
    /// glTF `roughnessFactor`: 0 a mirror, larger a wider glossy lobe.
    pub roughness: f64,
    /// `KHR_materials_transmission` factor: glazing.
    pub transmission: f64,
    /// Index of refraction.
    pub ior: f64,
    /// `KHR_materials_specular` factor: scales the dielectric reflection.
    pub specular: f64,
    /// Double-sided transmissive surfaces are thin sheets (no refraction offset).
    pub double_sided: bool,
}

impl Surface {
    /// Rougher than this, a surface is left to the radiosity (its gloss is too wide to matter).
    pub const MAX_GLOSSY_ROUGHNESS: f64 = 0.5;

    /// A plain diffuse surface (glTF's defaults for everything but metallic, which is 0).
    pub fn diffuse(name: &str) -> Surface {
        Surface {
            name: name.into(),
            base_color: Rgb::ONE,
            metallic: 0.0,
            roughness: 1.0,
            transmission: 0.0,
            ior: 1.5,
            specular: 1.0,
            double_sided: false,
        }
    }

    /// True when the specular pass adds anything here.
    pub fn is_specular(&self) -> bool {
        self.transmission > 0.0 || self.roughness < Self::MAX_GLOSSY_ROUGHNESS
    }
}

/// A baked scene ready to render: triangles with per-corner luminance and illuminance.
///
/// A double-sided surface is baked as two coincident triangles, one per side. Rays are traced
/// against copies pushed a hair (`1e-6` of the scene's size) along their own normals, so the
/// side facing the ray is always the nearer one; barycentric coordinates are unchanged.
pub struct RenderScene {
    /// Every triangle in world space, metres.
    pub triangles: Vec<[DVec3; 3]>,
    /// Each triangle's geometric normal (unit).
    pub normals: Vec<DVec3>,
    /// Exitant luminance at each corner, cd/m2.
    pub luminance: Vec<[Rgb; 3]>,
    /// Incident illuminance at each corner, lux.
    pub illuminance: Vec<[f64; 3]>,
    /// Each triangle's surface, an index into `surfaces`.
    pub surface_of: Vec<u32>,
    /// What the specular pass knows of each material.
    pub surfaces: Vec<Surface>,
    /// The file's cameras.
    pub cameras: Vec<Camera>,
    /// The punctual lights, for highlights and glare.
    pub lights: Vec<Light>,
    /// The scene's scale, metres (ray offsets follow it).
    pub diagonal: f64,
    /// The sky (and ground) the bake was lit by, which rays that leave the scene see; `None`:
    /// they see black.
    pub sky: Option<crate::daylight::sky::Sky>,
    /// Further per-corner quantities the bake carries (the year's metrics), for the viewer.
    pub channels: Vec<CornerChannel>,
}

/// One scalar per triangle corner beside the light (a component of a baked
/// `bake::VertexChannel`: daylight autonomy, a UDI band, annual exposure).
#[derive(Debug, Clone)]
pub struct CornerChannel {
    /// What it is (`daylight autonomy (300 lx)`, `UDI (100-300 lx)`).
    pub name: String,
    /// Its unit (`%`, `lx h`).
    pub unit: String,
    /// The range to show it over (`None`: the values').
    pub range: Option<[f64; 2]>,
    /// Its value at each corner of each triangle.
    pub values: Vec<[f32; 3]>,
}

impl CornerChannel {
    /// The name of component `k` of a channel described as `description`.
    pub fn component_name(description: &str, components: &[String], k: usize) -> String {
        if components.len() == 1 {
            description.to_string()
        } else {
            format!("{description}: {}", components[k])
        }
    }
}

impl RenderScene {
    /// Assemble from triangles; computes normals and the scene size.
    pub fn new(
        triangles: Vec<[DVec3; 3]>,
        corner_light: (Vec<[Rgb; 3]>, Vec<[f64; 3]>),
        surface_of: Vec<u32>,
        surfaces: Vec<Surface>,
        cameras: Vec<Camera>,
        lights: Vec<Light>,
    ) -> RenderScene {
        // Each corner's exitant luminance (cd/m2) and incident illuminance (lux).
        let (luminance, illuminance) = corner_light;
        let normals: Vec<DVec3> = triangles
            .iter()
            .map(|t| crate::math::triangle_normal(t[0], t[1], t[2]))
            .collect();
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for t in &triangles {
            for p in t {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
        }
        let diagonal = (hi - lo).length();
        RenderScene {
            triangles,
            normals,
            luminance,
            illuminance,
            surface_of,
            surfaces,
            cameras,
            lights,
            diagonal,
            sky: None,
            channels: Vec::new(),
        }
    }

    /// The luminance a ray that leaves the scene along unit `d` sees, cd/m2 (grey).
    pub fn background(&self, d: DVec3) -> Rgb {
        self.sky.map_or(Rgb::ZERO, |s| Rgb::splat(s.luminance(d)))
    }

    /// Each surface's area-weighted mean illuminance over its triangles (the corners' mean
    /// a triangle), lux, in surface order; surfaces without triangles left out.
    pub fn mean_illuminance_by_surface(&self) -> Vec<(String, f64)> {
        let mut sums = vec![(0.0f64, 0.0f64); self.surfaces.len()];
        for ((t, e), &s) in self
            .triangles
            .iter()
            .zip(&self.illuminance)
            .zip(&self.surface_of)
        {
            let area = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
            sums[s as usize].0 += area * (e[0] + e[1] + e[2]) / 3.0;
            sums[s as usize].1 += area;
        }
        self.surfaces
            .iter()
            .zip(sums)
            .filter(|(_, (_, a))| *a > 0.0)
            .map(|(s, (e, a))| (s.name.clone(), e / a))
            .collect()
    }

    /// Build from an in-memory bake of `scene`.
    pub fn from_bake(scene: &crate::scene::Scene, bake: &crate::pipeline::Bake) -> RenderScene {
        RenderScene::from_baked(scene, &bake.baked, bake.direct.sky())
    }

    /// Build from baked vertices `baked` of `scene`, lit by `sky`, with their channels.
    // Long: the baked groups' triangles, corners, channels and surfaces gathered in one pass.
    pub fn from_baked(
        scene: &crate::scene::Scene,
        baked: &crate::radiosity::bake::Baked,
        sky: Option<crate::daylight::sky::Sky>,
    ) -> RenderScene {
        let mut triangles = Vec::new();
        let mut luminance = Vec::new();
        let mut illuminance = Vec::new();
        let mut surface_of = Vec::new();
        let mut channels: Vec<CornerChannel> = baked
            .channels
            .iter()
            .flat_map(|c| {
                (0..c.components.len()).map(|k| CornerChannel {
                    name: CornerChannel::component_name(&c.description, &c.components, k),
                    unit: c.unit.clone(),
                    range: c.range,
                    values: Vec::new(),
                })
            })
            .collect();
        for (gi, g) in baked.groups.iter().enumerate() {
            let v = |i: u32| DVec3::from(g.positions[i as usize].map(|c| c as f64));
            let l = |i: u32| DVec3::from(g.luminance[i as usize].map(|c| c as f64));
            for t in g.indices.chunks_exact(3) {
                triangles.push([v(t[0]), v(t[1]), v(t[2])]);
                luminance.push([l(t[0]), l(t[1]), l(t[2])]);
                illuminance.push([0, 1, 2].map(|k| g.illuminance[t[k] as usize] as f64));
                surface_of.push(g.material);
                let mut out = channels.iter_mut();
                for c in &baked.channels {
                    let width = c.components.len();
                    for k in 0..width {
                        if let Some(o) = out.next() {
                            o.values
                                .push([0, 1, 2].map(|j| c.values[gi][t[j] as usize * width + k]));
                        }
                    }
                }
            }
        }
        let surfaces = scene
            .materials
            .iter()
            .map(|m| Surface {
                name: m.name.clone(),
                base_color: DVec3::new(
                    m.base_color_factor[0],
                    m.base_color_factor[1],
                    m.base_color_factor[2],
                ),
                metallic: m.metallic,
                roughness: m.roughness,
                transmission: m.transmission,
                ior: m.ior,
                specular: m.specular,
                double_sided: m.double_sided,
            })
            .collect();
        RenderScene {
            sky,
            channels,
            ..RenderScene::new(
                triangles,
                (luminance, illuminance),
                surface_of,
                surfaces,
                scene.cameras.clone(),
                scene.lights.clone(),
            )
        }
    }

    /// The Embree scene to render with: every triangle nudged along its normal (see above).
    ///
    /// # Errors
    /// Embree could not build the scene.
    pub fn visibility(&self, threads: usize) -> Result<Visibility> {
        let nudge = 1e-6 * self.diagonal;
        let moved: Vec<[DVec3; 3]> = self
            .triangles
            .iter()
            .zip(&self.normals)
            .map(|(t, n)| t.map(|p| p + *n * nudge))
            .collect();
        Visibility::new(&moved, self.diagonal, threads)
    }

    /// True when some surface needs the specular pass.
    pub fn has_specular(&self) -> bool {
        let mut used = vec![false; self.surfaces.len()];
        for &s in &self.surface_of {
            used[s as usize] = true;
        }
        self.surfaces
            .iter()
            .zip(used)
            .any(|(s, u)| u && s.is_specular())
    }
}

/// A camera ready to cast rays: orthonormal frame and projection.
#[derive(Debug, Clone)]
pub struct View {
    /// The eye, metres.
    pub position: DVec3,
    /// The line of sight (unit).
    pub forward: DVec3,
    /// Up in the picture (unit).
    pub up: DVec3,
    /// Right in the picture (unit).
    pub right: DVec3,
    /// The projection and its field of view.
    pub projection: Projection,
}

impl View {
    /// # Errors
    /// The camera's directions are degenerate or its field of view is not in (0, 180) degrees.
    pub fn new(camera: &Camera) -> Result<View> {
        let forward = camera.forward.normalize_or_zero();
        let right = forward.cross(camera.up).normalize_or_zero();
        if forward == DVec3::ZERO || right == DVec3::ZERO {
            return Err(Error::Setting {
                name: "camera",
                message: format!(
                    "camera '{}' has a degenerate direction or up vector",
                    camera.name
                ),
            });
        }
        if let Projection::Angular { fov } = camera.projection {
            if !(fov > 0.0 && fov <= 2.0 * std::f64::consts::PI) {
                return Err(Error::Setting {
                    name: "-vta",
                    message: format!(
                        "an angular fisheye's field must be in (0, 360] degrees, got {:.3}",
                        fov.to_degrees()
                    ),
                });
            }
        }
        if let Projection::Perspective { yfov } = camera.projection {
            if !(yfov > 0.0 && yfov < std::f64::consts::PI) {
                return Err(Error::Setting {
                    name: "--fov",
                    message: format!(
                        "field of view must be in (0, 180) degrees, got {:.3}",
                        yfov.to_degrees()
                    ),
                });
            }
        }
        Ok(View {
            position: camera.position,
            forward,
            up: right.cross(forward),
            right,
            projection: camera.projection,
        })
    }

    /// Ray through image-plane point `(sx, sy)` in [-1, 1]^2 (+y up), `aspect` = width / height;
    /// `None` outside a fisheye's circle.
    pub fn ray(&self, sx: f64, sy: f64, aspect: f64) -> Option<(DVec3, DVec3)> {
        let (x, y) = (sx * aspect, sy);
        let around = |theta: f64, r: f64| {
            // At angle `theta` from the line of sight, toward (x, y) in the image.
            let side = if r > 0.0 {
                (self.right * x + self.up * y) / r
            } else {
                DVec3::ZERO
            };
            (
                self.position,
                self.forward * theta.cos() + side * theta.sin(),
            )
        };
        match self.projection {
            Projection::Perspective { yfov } => {
                let h = (0.5 * yfov).tan();
                let d = self.forward + self.right * (x * h) + self.up * (y * h);
                Some((self.position, d.normalize()))
            }
            Projection::Orthographic { ymag } => Some((
                self.position + self.right * (x * ymag) + self.up * (y * ymag),
                self.forward,
            )),
            Projection::Angular { fov } => {
                let r = x.hypot(y);
                (r <= 1.0).then(|| around(r * 0.5 * fov, r))
            }
            Projection::Hemispherical => {
                let r = x.hypot(y);
                (r <= 1.0).then(|| around(r.asin(), r))
            }
        }
    }

    /// The view as Radiance's options (`-vt? -vp -vd -vu -vh -vv`), for a picture's `VIEW=`
    /// line, `aspect` = width / height.
    pub fn radiance(&self, aspect: f64) -> String {
        let v = |d: DVec3| format!("{} {} {}", d.x, d.y, d.z);
        let (kind, vh, vv) = match self.projection {
            Projection::Perspective { yfov } => {
                let h = (0.5 * yfov).tan();
                (
                    'v',
                    2.0 * (h * aspect).atan().to_degrees(),
                    yfov.to_degrees(),
                )
            }
            Projection::Orthographic { ymag } => ('l', 2.0 * ymag * aspect, 2.0 * ymag),
            Projection::Angular { fov } => ('a', fov.to_degrees() * aspect, fov.to_degrees()),
            Projection::Hemispherical => ('h', 180.0 * aspect, 180.0),
        };
        format!(
            "-vt{kind} -vp {} -vd {} -vu {} -vh {vh} -vv {vv} -vs 0 -vl 0",
            v(self.position),
            v(self.forward),
            v(self.up)
        )
    }
}

/// How to render.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct RenderSettings {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// Samples per pixel (stratified antialiasing).
    pub samples: u32,
    /// Trace mirror, glossy and glass reflection and refraction on top of the bake.
    pub specular: bool,
    /// Recursion limit of the specular pass.
    pub max_depth: u32,
    /// A path whose weight falls below this is not followed further.
    pub threshold: f64,
    /// Seed of the antialiasing and glossy samples.
    pub seed: u64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 960,
            height: 540,
            samples: 4,
            specular: false,
            max_depth: 8,
            threshold: 1e-3,
            seed: 7,
        }
    }
}

/// Counts of a render, for the report.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RenderStats {
    /// Rays from the camera.
    pub primary_rays: u64,
    /// Reflected and refracted rays of the specular pass.
    pub secondary_rays: u64,
    /// Shadow feelers toward the punctual lights.
    pub shadow_rays: u64,
    /// Wall seconds.
    pub seconds: f64,
    /// All rays over the wall time.
    pub rays_per_second: f64,
    /// Why there was no specular pass, when there was none.
    pub specular_skipped: Option<String>,
}

/// The rendered layers, row-major from the top-left pixel.
pub struct Rendered {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// Luminance reaching the camera, cd/m2, linear RGB.
    pub luminance: Vec<[f32; 3]>,
    /// Illuminance on the first surface seen, lux (0 where nothing is hit).
    pub illuminance: Vec<f32>,
    /// Distance to the first surface seen, metres (infinite where nothing is hit).
    pub depth: Vec<f32>,
    /// What the render cast and how long it took.
    pub stats: RenderStats,
}

/// Render `scene` from `view`.
// Long: one parallel pass over the rows whose samples, tone map and counts share each pixel.
pub fn render(
    scene: &RenderScene,
    vis: &Visibility,
    view: &View,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Rendered {
    let start = std::time::Instant::now();
    let (w, h) = (settings.width as usize, settings.height as usize);
    let aspect = w as f64 / h as f64;
    let specular = settings.specular && scene.has_specular();
    let tracer = specular::Tracer {
        scene,
        vis,
        max_depth: settings.max_depth,
        threshold: settings.threshold,
    };
    let samples = settings.samples.max(1);
    let done = std::sync::atomic::AtomicU64::new(0);
    // Per row: luminance, illuminance and depth per pixel, and the rays it cast.
    type Row = (Vec<[f32; 3]>, Vec<f32>, Vec<f32>, specular::Counts);
    let rows: Vec<Row> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut counts = specular::Counts::default();
            let mut lum = Vec::with_capacity(w);
            let mut ill = Vec::with_capacity(w);
            let mut dep = Vec::with_capacity(w);
            for x in 0..w {
                let rotation = hash_offset(settings.seed ^ ((y as u64) << 32) ^ x as u64);
                let (mut l, mut e, mut d) = (Rgb::ZERO, 0.0, f64::INFINITY);
                for s in 0..samples {
                    let (jx, jy) = if samples == 1 {
                        (0.5, 0.5)
                    } else {
                        r2_point(s, rotation)
                    };
                    let sx = 2.0 * (x as f64 + jx) / w as f64 - 1.0;
                    let sy = 1.0 - 2.0 * (y as f64 + jy) / h as f64;
                    let Some((origin, direction)) = view.ray(sx, sy, aspect) else {
                        continue;
                    };
                    counts.primary += 1;
                    let sample = tracer.primary(
                        origin,
                        direction,
                        specular,
                        (s as u64) ^ rotation.0.to_bits(),
                        &mut counts,
                    );
                    l += sample.luminance;
                    e += sample.illuminance;
                    d = d.min(sample.depth);
                }
                let k = 1.0 / samples as f64;
                lum.push((l * k).as_vec3().to_array());
                ill.push((e * k) as f32);
                dep.push(d as f32);
            }
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if n.is_multiple_of(16) {
                progress(n);
            }
            (lum, ill, dep, counts)
        })
        .collect();
    let mut out = Rendered {
        width: settings.width,
        height: settings.height,
        luminance: Vec::with_capacity(w * h),
        illuminance: Vec::with_capacity(w * h),
        depth: Vec::with_capacity(w * h),
        stats: RenderStats::default(),
    };
    let mut counts = specular::Counts::default();
    for (l, e, d, c) in rows {
        out.luminance.extend(l);
        out.illuminance.extend(e);
        out.depth.extend(d);
        counts.add(&c);
    }
    let seconds = start.elapsed().as_secs_f64();
    let rays = counts.primary + counts.secondary + counts.shadow;
    out.stats = RenderStats {
        primary_rays: counts.primary,
        secondary_rays: counts.secondary,
        shadow_rays: counts.shadow,
        seconds,
        rays_per_second: rays as f64 / seconds.max(1e-9),
        specular_skipped: if !settings.specular {
            Some("--specular not given: primary rays only".into())
        } else if !specular {
            Some("no material is glossy, metallic or transmissive: primary rays only".into())
        } else {
            None
        },
    };
    out
}
