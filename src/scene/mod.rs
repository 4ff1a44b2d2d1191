//! The imported scene: world-space triangles, their materials and the punctual lights, in one
//! world frame (metres, right-handed, +Y up, node transforms applied) and photometric units.
//!
//! `io::gltf` builds it from a file; everything after import reads only this. `light.rs` holds
//! the punctual light sources.

pub mod light;
pub mod photometry;

use crate::daylight::glazing::Glazing;
use crate::math::{DVec2, DVec3, Rgb};
use light::Light;

/// The light group of the sky, the ground and the sun.
pub const DAYLIGHT: &str = "daylight";

/// Largest reflectance a clamped channel gets: a surface reflecting 1 or more would create
/// energy and stall the solvers.
pub const MAX_REFLECTANCE: f64 = 0.99;

/// Index of a material in [`Scene::materials`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MaterialId(pub u32);

/// A texture decoded to linear RGB (sRGB-encoded sources are linearised on import), sampled
/// with repeat wrapping and bilinear filtering.
#[derive(Debug, Clone)]
pub struct Texture {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// Row-major linear RGB texels.
    pub texels: Vec<[f32; 3]>,
}

impl Texture {
    /// Bilinear lookup at texture coordinate `uv` (glTF convention: origin top-left).
    pub fn sample(&self, uv: DVec2) -> Rgb {
        let (w, h) = (self.width as f64, self.height as f64);
        let x = uv.x * w - 0.5;
        let y = uv.y * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |ix: f64, iy: f64| {
            let ix = (ix as i64).rem_euclid(self.width as i64) as usize;
            let iy = (iy as i64).rem_euclid(self.height as i64) as usize;
            let t = self.texels[iy * self.width as usize + ix];
            DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64)
        };
        let top = texel(x0, y0) * (1.0 - fx) + texel(x0 + 1.0, y0) * fx;
        let bottom = texel(x0, y0 + 1.0) * (1.0 - fx) + texel(x0 + 1.0, y0 + 1.0) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// A texture reference of a material: which texture and which `TEXCOORD_n` set.
#[derive(Debug, Clone, Copy)]
pub struct TextureRef {
    /// Index into `Scene::textures`.
    pub texture: usize,
    /// The `TEXCOORD_n` set it reads.
    pub tex_coord: u32,
}

/// A surface material, reduced to what radiosity needs.
#[derive(Debug, Clone)]
pub struct Material {
    /// The glTF material's name (`materials[i]` when unnamed).
    pub name: String,
    /// Diffuse reflectance `baseColorFactor x (1 - metallic)`, each channel in [0, 1).
    pub reflectance: Rgb,
    /// The base colour texture, averaged per element.
    pub reflectance_texture: Option<TextureRef>,
    /// Emitted luminance, cd/m2 (`emissiveFactor x emissive_strength x emissive_scale`).
    pub emission: Rgb,
    /// The emissive texture, averaged per element.
    pub emission_texture: Option<TextureRef>,
    /// Both sides take part (glTF `doubleSided`); else the back is black and emits nothing.
    pub double_sided: bool,
    /// The input's `baseColorFactor`, kept for export.
    pub base_color_factor: [f64; 4],
    /// glTF `metallicFactor`, in [0, 1].
    pub metallic: f64,
    /// glTF `roughnessFactor`, for the specular pass.
    pub roughness: f64,
    /// `KHR_materials_transmission` factor (glass): see `daylight::glazing` for what is transported.
    pub transmission: f64,
    /// A stated normal transmittance of glazing (a datasheet value, set by a study), which
    /// scales the Fresnel pane curve instead of `transmission` (see `daylight::glazing`).
    pub normal_transmittance: Option<f64>,
    /// `KHR_materials_ior` (1.5 by default).
    pub ior: f64,
    /// `KHR_materials_specular` factor (1 by default).
    pub specular: f64,
}

impl Material {
    /// Whether it emits light.
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }

    /// The material as a pane of glazing: its transmission factor, index and stated normal
    /// transmittance (meaningful where `transmission > 0`).
    pub fn glazing(&self) -> Glazing {
        Glazing {
            factor: self.transmission,
            ior: self.ior,
            normal_transmittance: self.normal_transmittance,
        }
    }
}

/// Where a triangle came from, for messages and for export grouping.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Source {
    /// The glTF node it was instanced by.
    pub node: u32,
    /// The glTF mesh.
    pub mesh: u32,
    /// The primitive within the mesh.
    pub primitive: u32,
}

/// One world-space triangle, wound counter-clockwise seen from its front.
#[derive(Debug, Clone)]
pub struct Triangle {
    /// Corners in world space, metres, counter-clockwise seen from the front.
    pub positions: [DVec3; 3],
    /// Texture coordinates per `TEXCOORD_n` set the material uses (empty when untextured).
    pub uvs: Vec<[DVec2; 3]>,
    /// Its material, an index into `Scene::materials`.
    pub material: MaterialId,
    /// Where in the glTF it came from, for messages.
    pub source: Source,
}

/// How a camera projects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Vertical field of view, radians.
    Perspective {
        /// Vertical field of view, radians.
        yfov: f64,
    },
    /// Half the view's height, metres.
    Orthographic {
        /// Half the view's height, metres.
        ymag: f64,
    },
    /// Angular (equidistant) fisheye, Radiance's `-vta`: the distance from the image's
    /// centre is proportional to the angle from the line of sight; `fov` (radians) across the
    /// inscribed circle.
    Angular {
        /// Field of view across the inscribed circle, radians.
        fov: f64,
    },
    /// Hemispherical fisheye, Radiance's `-vth`: the distance from the centre is the sine of
    /// the angle from the line of sight (the hemisphere projected straight down: each pixel's
    /// solid angle times the cosine is the same).
    Hemispherical,
}

/// A camera in world space: it looks along `forward` with `up` up (glTF: the node's -Z and +Y).
#[derive(Debug, Clone)]
pub struct Camera {
    /// The glTF camera's or its node's name.
    pub name: String,
    /// The eye, metres.
    pub position: DVec3,
    /// The line of sight (unit).
    pub forward: DVec3,
    /// Up in the picture (unit, perpendicular to `forward`).
    pub up: DVec3,
    /// Perspective, orthographic or fisheye.
    pub projection: Projection,
}

/// A vertex is an outlier on an axis when the gap to the nearest other vertex is more than
/// this many times the extent of all the others.
const OUTLIER_GAP: f64 = 10.0;

/// Triangle corners that may be taken for outliers at either end of an axis: 8 (a stray vertex
/// shared by a few triangles), or 0.1% of a large scene's (a cluster of more is a part of the
/// scene, not a stray); in a small scene at most a twentieth of its corners (none below 20).
fn max_outliers(corners: usize) -> usize {
    (corners / 1000).max(8).min(corners / 20)
}

/// The imported scene.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// Every triangle in world space.
    pub triangles: Vec<Triangle>,
    /// The materials triangles refer to.
    pub materials: Vec<Material>,
    /// Textures the materials refer to, decoded.
    pub textures: Vec<Texture>,
    /// Point, spot, directional and goniometric lights.
    pub lights: Vec<Light>,
    /// The name of each light, beside `lights` (the glTF light's, else its node's; a schedule
    /// entry's file name; empty where there is none): what names its light group
    /// (`light_group`). Changed only together with `lights` (`push_light`, `retain_lights`).
    pub light_names: Vec<String>,
    /// The glTF's cameras, for rendering and the viewer.
    pub cameras: Vec<Camera>,
    /// Axis-aligned bounds of all triangles, metres.
    pub bounds_min: DVec3,
    /// The upper corner of those bounds.
    pub bounds_max: DVec3,
    /// The bounds of the scene's body: all vertices but a few far from the rest
    /// (`body_bounds`), metres; what the scene's scale (`diagonal`) is taken from.
    pub body_min: DVec3,
    /// The upper corner of the body's bounds.
    pub body_max: DVec3,
    /// Names of the glTF nodes and meshes (`nodes[i]`, `meshes[i]` when unnamed), indexed by
    /// `Source::node` and `Source::mesh`.
    pub node_names: Vec<String>,
    /// Names of the glTF meshes, likewise.
    pub mesh_names: Vec<String>,
    /// The daylight the scene is given: a sky (with its sun and ground) seen through its
    /// openings and glazing; `None` for electric light alone. Not read from a glTF: the
    /// command line or a study's case sets it.
    pub sky: Option<crate::daylight::sky::Sky>,
}

impl Scene {
    /// Length of the diagonal of the scene's body (`body_min`, `body_max`), metres: the scene's
    /// scale for offsets and sizes, which one stray vertex a kilometre off (common in CAD
    /// exports) does not stretch.
    pub fn diagonal(&self) -> f64 {
        (self.body_max - self.body_min).length()
    }

    /// Length of the diagonal of all the triangles' bounds, outliers and all, metres: no
    /// surface sees further.
    pub fn extent(&self) -> f64 {
        (self.bounds_max - self.bounds_min).length()
    }

    /// Recompute the bounds and the body's bounds from the triangles.
    pub fn update_bounds(&mut self) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for t in &self.triangles {
            for p in t.positions {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        self.bounds_min = lo;
        self.bounds_max = hi;
        (self.body_min, self.body_max) = self.body_bounds();
    }

    /// The bounds of the vertices without the outliers: on each axis, the sorted coordinates
    /// lose from either end the corners that a gap of more than `OUTLIER_GAP` times the
    /// scene's trimmed extent separates from the rest, a few (`max_outliers`) at most, so that
    /// a second building across a campus (many vertices) stays in the body while a stray point
    /// does not.
    fn body_bounds(&self) -> (DVec3, DVec3) {
        let n = self.triangles.len() * 3;
        let cut = max_outliers(n);
        if cut == 0 {
            return (self.bounds_min, self.bounds_max);
        }
        let last = n - 1;
        // Only the `cut + 1` smallest and largest coordinates are read: put them in order at
        // either end (selection, then a sort of the ends), not the whole axis (3 M corners on
        // the million-triangle block, twice an import).
        let sorted: Vec<Vec<f64>> = (0..3)
            .map(|axis| {
                let mut v: Vec<f64> = self
                    .triangles
                    .iter()
                    .flat_map(|t| t.positions.map(|p| p[axis]))
                    .collect();
                let top = last - cut;
                v.select_nth_unstable_by(top, f64::total_cmp);
                v[top + 1..].sort_unstable_by(f64::total_cmp);
                v[..top].select_nth_unstable_by(cut, f64::total_cmp);
                v[..cut].sort_unstable_by(f64::total_cmp);
                v
            })
            .collect();
        // The yardstick: the largest extent over the axes once `cut` corners are trimmed from
        // each end, so that a flat axis (a floor and a ceiling panel) is not read as a gap.
        let extent = sorted
            .iter()
            .map(|v| v[last - cut] - v[cut])
            .fold(0.0, f64::max);
        let (mut lo, mut hi) = (DVec3::ZERO, DVec3::ZERO);
        for (axis, v) in sorted.iter().enumerate() {
            // From each end, the most corners (up to `cut`) that a gap wider than
            // `OUTLIER_GAP` times the yardstick separates from the rest.
            let wide = |gap: f64| gap > OUTLIER_GAP * extent;
            let a = (1..=cut)
                .filter(|&k| wide(v[k] - v[k - 1]))
                .max()
                .unwrap_or(0);
            let b = last
                - (1..=cut)
                    .filter(|&k| wide(v[last + 1 - k] - v[last - k]))
                    .max()
                    .unwrap_or(0);
            lo[axis] = v[a];
            hi[axis] = v[b.max(a)];
        }
        (lo, hi)
    }

    /// Vertices outside the body's bounds by more than the body's diagonal: (triangle, corner).
    pub fn outliers(&self) -> Vec<(usize, usize)> {
        let margin = DVec3::splat(self.diagonal());
        let (lo, hi) = (self.body_min - margin, self.body_max + margin);
        let mut out = Vec::new();
        for (k, t) in self.triangles.iter().enumerate() {
            for (c, p) in t.positions.iter().enumerate() {
                if p.cmplt(lo).any() || p.cmpgt(hi).any() {
                    out.push((k, c));
                }
            }
        }
        out
    }

    /// Indices of the triangles whose node, mesh or material is called `name`.
    pub fn triangles_named(&self, name: &str) -> Vec<usize> {
        let is = |names: &[String], i: u32| names.get(i as usize).is_some_and(|n| n == name);
        (0..self.triangles.len())
            .filter(|&i| {
                let t = &self.triangles[i];
                is(&self.node_names, t.source.node)
                    || is(&self.mesh_names, t.source.mesh)
                    || self.materials[t.material.0 as usize].name == name
            })
            .collect()
    }

    /// The material of triangle `t`.
    pub fn material_of(&self, t: usize) -> &Material {
        &self.materials[self.triangles[t].material.0 as usize]
    }

    /// Per triangle, its pane (unit normal and glazing) if its material transmits.
    pub fn panes(&self) -> Vec<Option<(DVec3, Glazing)>> {
        self.triangles
            .iter()
            .map(|t| {
                let m = &self.materials[t.material.0 as usize];
                if m.transmission <= 0.0 {
                    return None;
                }
                let [a, b, c] = t.positions;
                Some(((b - a).cross(c - a).normalize_or_zero(), m.glazing()))
            })
            .collect()
    }

    /// The scene without its lamps and emissive surfaces: what daylight alone lights (a
    /// daylight factor is daylight alone).
    pub fn daylight_only(&self) -> Scene {
        let mut s = self.clone();
        s.lights.clear();
        s.light_names.clear();
        for m in &mut s.materials {
            m.emission = Rgb::ZERO;
            m.emission_texture = None;
        }
        s
    }

    /// Add a light and its name.
    pub fn push_light(&mut self, light: Light, name: String) {
        self.light_names.resize(self.lights.len(), String::new());
        self.lights.push(light);
        self.light_names.push(name);
    }

    /// Keep the lights (with their names) for which `keep` says so; it may change them.
    pub fn retain_lights(&mut self, mut keep: impl FnMut(&mut Light) -> bool) {
        self.light_names.resize(self.lights.len(), String::new());
        let mut names = std::mem::take(&mut self.light_names).into_iter();
        let mut kept_names = Vec::new();
        self.lights.retain_mut(|l| {
            let name = names.next().unwrap_or_default();
            let keep = keep(l);
            if keep {
                kept_names.push(name);
            }
            keep
        });
        self.light_names = kept_names;
    }

    /// The light group light `i` switches and dims with: a luminaire's named group, the
    /// sun's `DAYLIGHT`, else the light's own name (`light N`, counted from 1, without one).
    pub fn light_group(&self, i: usize) -> String {
        match &self.lights[i] {
            Light::Goniometric { group: Some(g), .. } => g.to_string(),
            Light::Directional { angular_radius, .. } if *angular_radius > 0.0 => DAYLIGHT.into(),
            _ => self.light_group_member(i),
        }
    }

    /// Light `i` as a member of its group: its name, else `light N` (counted from 1).
    pub fn light_group_member(&self, i: usize) -> String {
        match self.light_names.get(i) {
            Some(n) if !n.is_empty() => n.clone(),
            _ => format!("light {}", i + 1),
        }
    }

    /// The light group an emissive material switches with: its name (`material N` without
    /// one). A material and a light of the same name are one group.
    pub fn material_group(&self, m: usize) -> String {
        let name = &self.materials[m].name;
        if name.is_empty() {
            format!("material {m}")
        } else {
            name.clone()
        }
    }

    /// True when some triangle emits or some punctual light exists.
    pub fn has_light(&self) -> bool {
        !self.lights.is_empty()
            || self
                .triangles
                .iter()
                .any(|t| self.materials[t.material.0 as usize].is_emissive())
    }
}
