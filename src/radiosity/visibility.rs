//! The Embree scene and its ray queries: the only module that touches Embree, and the only
//! unsafe-adjacent code (the `embree3` crate wraps the FFI; no `unsafe` here).
//!
//! One triangle geometry over every scene triangle (world space, `f32`), built once and
//! committed, then queried read-only from all rayon threads (`embree3::Scene` is `Send + Sync`).
//! Ray origins are pushed off their surface by an offset relative to the scene's scale and to
//! the coordinate's magnitude, so that a 1 mm model and a 10 km model both avoid self-hits.

use crate::daylight::glazing::Glazing;
use crate::error::{Error, Result};
use crate::math::DVec3;
use embree3::{
    BufferUsage, BuildQuality, Device, Format, GeometryKind, IntersectContext, Ray, Ray8, RayHit,
    Scene, ValidMask, ValidMaskN,
};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// One Embree query in this many is timed (`embree_seconds`): timing every one would cost
/// about a tenth of a ray's time.
const TIMED_EVERY: u32 = 64;

/// Nanoseconds of the timed queries, process-wide.
static TIMED_NANOS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static QUERIES: Cell<u32> = const { Cell::new(0) };
}

/// CPU seconds spent inside Embree's ray queries by this process so far, estimated from one
/// query in `TIMED_EVERY` (summed over threads; several bakes at once in one process, as in the
/// test harness, share it).
pub fn embree_seconds() -> f64 {
    TIMED_NANOS.load(Ordering::Relaxed) as f64 * TIMED_EVERY as f64 * 1e-9
}

/// Run one Embree query, timing one in `TIMED_EVERY` per thread.
#[inline]
fn query<T>(f: impl FnOnce() -> T) -> T {
    let k = QUERIES.with(|q| {
        let k = q.get().wrapping_add(1);
        q.set(k);
        k
    });
    if !k.is_multiple_of(TIMED_EVERY) {
        return f();
    }
    let t0 = Instant::now();
    let value = f();
    TIMED_NANOS.fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
    value
}

/// A ray's first hit.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Index of the scene triangle that was hit.
    pub triangle: u32,
    /// Barycentric coordinates of corners 1 and 2 of that triangle.
    pub u: f64,
    /// Second barycentric coordinate of the hit.
    pub v: f64,
    /// Distance along the (unit) ray, metres.
    pub distance: f64,
}

/// The committed Embree scene.
pub struct Visibility {
    // Field order matters for drop: the scene before the device it came from.
    scene: Scene<'static>,
    _device: Device,
    /// The scene diagonal it was built for, metres.
    diagonal: f64,
    /// Offset scale, metres: a fixed share of the scene diagonal.
    epsilon: f64,
    /// Per scene triangle, the pane it is (unit normal and glazing) if it transmits; empty
    /// when nothing in the scene does, and then every query is a plain occlusion test.
    panes: Vec<Option<(DVec3, Glazing)>>,
}

/// An 8-lane validity mask on a 32-byte boundary: Embree loads it with 256-bit aligned loads
/// (`ValidMaskN` alone is aligned to 16 bytes, enough for 4 lanes only, and 8 lanes read
/// from it crashed).
#[repr(C, align(32))]
struct Lanes8(ValidMaskN<8>);

/// A ray crossing at most this many panes is taken as blocked (a runaway stack of glass).
const MAX_PANES: u32 = 16;

impl Visibility {
    /// Build the Embree scene over `triangles` (world-space corners). `threads` limits Embree's
    /// build threads (0: all).
    ///
    /// # Errors
    /// Embree's device or scene creation failed (unsupported CPU, out of memory).
    // Long: the Embree device, geometry and buffers are set up in the order Embree's API requires.
    pub fn new(triangles: &[[DVec3; 3]], diagonal: f64, threads: usize) -> Result<Visibility> {
        let errors: Arc<Mutex<Vec<String>>> = Arc::default();
        let config = embree3::Config {
            threads: threads as u32,
            report_errors: false,
            ..Default::default()
        };
        let device = Device::with_config(config)
            .map_err(|e| Error::Embree(format!("cannot create device: {e}")))?;
        {
            let errors = Arc::clone(&errors);
            device.set_error_function(move |code, message| {
                errors
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push(format!("{code}: {message}"));
            });
        }
        let embree_error = |what: &str| {
            let list = errors.lock().unwrap_or_else(|p| p.into_inner());
            Error::Embree(format!("{what}: {}", list.join("; ")))
        };
        if triangles.is_empty() {
            return Err(Error::Embree("no triangles to build a scene from".into()));
        }
        let mut geometry = device
            .create_geometry(GeometryKind::TRIANGLE)
            .map_err(|e| Error::Embree(format!("cannot create geometry: {e}")))?;
        {
            let mut vertices = geometry
                .set_new_buffer::<[f32; 3]>(
                    BufferUsage::VERTEX,
                    0,
                    Format::FLOAT3,
                    12,
                    triangles.len() * 3,
                )
                .map_err(|e| Error::Embree(format!("cannot allocate vertices: {e}")))?;
            for (i, t) in triangles.iter().enumerate() {
                for k in 0..3 {
                    vertices[3 * i + k] = t[k].as_vec3().to_array();
                }
            }
        }
        {
            let mut indices = geometry
                .set_new_buffer::<[u32; 3]>(
                    BufferUsage::INDEX,
                    0,
                    Format::UINT3,
                    12,
                    triangles.len(),
                )
                .map_err(|e| Error::Embree(format!("cannot allocate indices: {e}")))?;
            for i in 0..triangles.len() {
                let b = 3 * i as u32;
                indices[i] = [b, b + 1, b + 2];
            }
        }
        // The spatial-split builder: a few milliseconds more to build, and every stage's rays
        // faster (the Radiance office at medium: Embree's time for the form factors' 21.3 M
        // rays 6.3 s against 8.5 s at the default quality, direct light 3.3 s against 3.7 s,
        // summed over threads; the same sensors within 0.05%).
        geometry.set_build_quality(BuildQuality::HIGH);
        let geometry = geometry.commit();
        let mut scene = device
            .create_scene()
            .map_err(|e| Error::Embree(format!("cannot create scene: {e}")))?;
        scene.set_build_quality(BuildQuality::HIGH);
        scene.attach_geometry(&geometry);
        scene.commit();
        if !errors.lock().unwrap_or_else(|p| p.into_inner()).is_empty() {
            return Err(embree_error("scene build failed"));
        }
        Ok(Visibility {
            scene,
            _device: device,
            diagonal,
            epsilon: 1e-6 * diagonal.max(f64::MIN_POSITIVE),
            panes: Vec::new(),
        })
    }

    /// The scene diagonal it was built for, metres.
    pub fn diagonal(&self) -> f64 {
        self.diagonal
    }

    /// Offset distance for a ray leaving `p`, metres: relative to the scene's scale and to the
    /// `f32` resolution at `p`'s coordinates.
    #[inline]
    pub fn epsilon_at(&self, p: DVec3) -> f64 {
        2.0 * self.epsilon + 4e-7 * p.abs().max_element()
    }

    /// `p` pushed off its surface along unit normal `n` (toward the side being lit or seen).
    #[inline]
    pub fn offset(&self, p: DVec3, n: DVec3) -> DVec3 {
        p + n * self.epsilon_at(p)
    }

    /// Declare which triangles (by scene index) are glazing, with their unit normals: rays
    /// through them are attenuated by the pane's transmittance instead of stopped.
    pub fn set_glazing(&mut self, panes: Vec<Option<(DVec3, Glazing)>>) {
        self.panes = if panes.iter().any(Option::is_some) {
            panes
        } else {
            Vec::new()
        };
    }

    /// True when some triangle transmits light.
    pub fn has_glazing(&self) -> bool {
        !self.panes.is_empty()
    }

    /// Closest hit along unit `direction` from `origin` (already offset), if any.
    pub fn intersect(&self, origin: DVec3, direction: DVec3) -> Option<Hit> {
        self.intersect_within(origin, direction, f64::INFINITY)
    }

    /// Closest hit within `max_distance`.
    fn intersect_within(&self, origin: DVec3, direction: DVec3, max_distance: f64) -> Option<Hit> {
        let mut ctx = IntersectContext::incoherent();
        let far = if max_distance.is_finite() {
            max_distance as f32
        } else {
            f32::INFINITY
        };
        let ray = Ray::segment(
            origin.as_vec3().to_array(),
            direction.as_vec3().to_array(),
            0.0,
            far,
        );
        let mut ray_hit = RayHit::from(ray);
        query(|| self.scene.intersect(&mut ctx, &mut ray_hit));
        if !ray_hit.hit.is_valid() {
            return None;
        }
        Some(Hit {
            triangle: ray_hit.hit.primID,
            u: ray_hit.hit.u as f64,
            v: ray_hit.hit.v as f64,
            distance: ray_hit.ray.tfar as f64,
        })
    }

    /// True when something blocks the open segment from `from` to `to` (both on or near
    /// surfaces: both ends are shortened by the offset so the end surfaces do not count).
    pub fn occluded(&self, from: DVec3, to: DVec3) -> bool {
        self.open_segment(from, to)
            .is_some_and(|(d, length)| self.occluded_ray(from, d, length))
    }

    /// Unit direction and length of the segment `from`-`to` shortened at both ends by the
    /// offset, or `None` when nothing of it is left.
    fn open_segment(&self, from: DVec3, to: DVec3) -> Option<(DVec3, f64)> {
        let d = to - from;
        let length = d.length();
        let shorten = self.epsilon_at(to) + self.epsilon_at(from);
        (length > shorten).then(|| (d / length, length - shorten))
    }

    /// True when something lies along unit `direction` from `origin` within `max_distance`
    /// (`f64::INFINITY` for lights at infinity).
    pub fn occluded_ray(&self, origin: DVec3, direction: DVec3, max_distance: f64) -> bool {
        let mut ctx = IntersectContext::incoherent();
        let far = if max_distance.is_finite() {
            max_distance as f32
        } else {
            f32::INFINITY
        };
        let mut ray = Ray::segment(
            origin.as_vec3().to_array(),
            direction.as_vec3().to_array(),
            0.0,
            far,
        );
        query(|| self.scene.occluded(&mut ctx, &mut ray))
    }

    /// Share of light that passes along unit `direction` from `origin` within `max_distance`
    /// (`f64::INFINITY`: out of the scene): 1 when nothing is in the way, 0 when something
    /// opaque is, and the product of the panes' transmittances at their angles of incidence
    /// when only glazing is.
    pub fn transmittance_ray(&self, origin: DVec3, direction: DVec3, max_distance: f64) -> f64 {
        self.walk(origin, direction, max_distance).0
    }

    /// Share of light that leaves the scene along unit `direction` from `origin`, and the
    /// first pane it crosses (scene triangle index and distance from `origin`), if any.
    pub fn escape(&self, origin: DVec3, direction: DVec3) -> (f64, Option<(u32, f64)>) {
        self.walk(origin, direction, f64::INFINITY)
    }

    /// Distance along unit `direction` from `origin` to the first opaque surface, through any
    /// panes (`f64::INFINITY` when the ray leaves the scene): how far light can go that way.
    pub fn opaque_distance(&self, origin: DVec3, direction: DVec3) -> f64 {
        let mut travelled = 0.0;
        for _ in 0..MAX_PANES {
            let from = origin + direction * travelled;
            let Some(hit) = self.intersect(from, direction) else {
                return f64::INFINITY;
            };
            travelled += hit.distance;
            if !matches!(self.panes.get(hit.triangle as usize), Some(Some(_))) {
                return travelled;
            }
            travelled += self.epsilon_at(from + direction * hit.distance);
        }
        travelled
    }

    /// Follow a ray through the panes it meets within `max_distance`: the transmittance and
    /// the first pane crossed. Without glazing, one occlusion query.
    fn walk(
        &self,
        origin: DVec3,
        direction: DVec3,
        max_distance: f64,
    ) -> (f64, Option<(u32, f64)>) {
        if self.panes.is_empty() {
            let blocked = self.occluded_ray(origin, direction, max_distance);
            return (if blocked { 0.0 } else { 1.0 }, None);
        }
        let (mut travelled, mut tau, mut first) = (0.0, 1.0, None);
        for _ in 0..MAX_PANES {
            let from = origin + direction * travelled;
            let Some(hit) = self.intersect_within(from, direction, max_distance - travelled) else {
                return (tau, first);
            };
            let Some(Some((normal, glazing))) = self.panes.get(hit.triangle as usize) else {
                return (0.0, first);
            };
            first = first.or(Some((hit.triangle, travelled + hit.distance)));
            tau *= glazing.transmittance(direction.dot(*normal));
            travelled += hit.distance + self.epsilon_at(from + direction * hit.distance);
            if tau <= 0.0 {
                return (0.0, first);
            }
            if travelled >= max_distance {
                return (tau, first);
            }
        }
        (0.0, first)
    }

    /// `transmittance(from, to)` for each of `targets`, into `out`: without glazing, in packets
    /// of 8 rays (Embree's `rtcOccluded8`), which share the origin and so traverse the tree
    /// together; with glazing, one walk each.
    pub fn transmittance_many(&self, from: DVec3, targets: &[DVec3], out: &mut [f64]) {
        debug_assert_eq!(targets.len(), out.len());
        if !self.panes.is_empty() {
            for (t, o) in targets.iter().zip(out.iter_mut()) {
                *o = self.transmittance(from, *t);
            }
            return;
        }
        let origin = from.as_vec3().to_array();
        for (chunk, result) in targets.chunks(8).zip(out.chunks_mut(8)) {
            let mut ray = Ray8::empty();
            let mut valid = Lanes8(ValidMaskN::<8>::new([ValidMask::Invalid; 8]));
            for (k, t) in chunk.iter().enumerate() {
                match self.open_segment(from, *t) {
                    Some((d, length)) => {
                        let d = d.as_vec3();
                        ray.org_x[k] = origin[0];
                        ray.org_y[k] = origin[1];
                        ray.org_z[k] = origin[2];
                        ray.dir_x[k] = d.x;
                        ray.dir_y[k] = d.y;
                        ray.dir_z[k] = d.z;
                        ray.tnear[k] = 0.0;
                        ray.tfar[k] = length as f32;
                        ray.mask[k] = u32::MAX;
                        valid.0.lanes_mut()[k] = ValidMask::Valid;
                    }
                    // Nothing of the segment is left: nothing can block it.
                    None => ray.tfar[k] = f32::INFINITY,
                }
            }
            let mut ctx = IntersectContext::coherent();
            query(|| self.scene.occluded8(&mut ctx, &mut ray, &valid.0));
            for (k, o) in result.iter_mut().enumerate() {
                // Embree sets an occluded ray's `tfar` to minus infinity.
                *o = if ray.tfar[k] == f32::NEG_INFINITY {
                    0.0
                } else {
                    1.0
                };
            }
        }
    }

    /// Share of light that passes along the open segment from `from` to `to` (shortened at
    /// both ends like `occluded`).
    pub fn transmittance(&self, from: DVec3, to: DVec3) -> f64 {
        self.open_segment(from, to)
            .map_or(1.0, |(d, length)| self.transmittance_ray(from, d, length))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(y: f64) -> Vec<[DVec3; 3]> {
        let a = DVec3::new(-1.0, y, -1.0);
        let b = DVec3::new(1.0, y, -1.0);
        let c = DVec3::new(1.0, y, 1.0);
        let d = DVec3::new(-1.0, y, 1.0);
        vec![[a, b, c], [a, c, d]]
    }

    #[test]
    fn hits_and_occlusion() {
        let vis = Visibility::new(&quad(1.0), 3.0, 1).unwrap();
        let hit = vis.intersect(DVec3::ZERO, DVec3::Y).unwrap();
        assert!((hit.distance - 1.0).abs() < 1e-6);
        assert!(vis.intersect(DVec3::ZERO, -DVec3::Y).is_none());
        assert!(vis.occluded(DVec3::ZERO, DVec3::new(0.0, 2.0, 0.0)));
        assert!(!vis.occluded(DVec3::ZERO, DVec3::new(0.0, 0.5, 0.0)));
        // A segment ending on the blocker itself is not blocked by it.
        assert!(!vis.occluded(DVec3::ZERO, DVec3::new(0.2, 1.0, 0.1)));
    }

    #[test]
    fn offsets_scale_with_the_model() {
        for scale in [1e-3, 1.0, 1e4] {
            let tris: Vec<[DVec3; 3]> = quad(1.0).iter().map(|t| t.map(|p| p * scale)).collect();
            let vis = Visibility::new(&tris, 3.0 * scale, 1).unwrap();
            let on_surface = DVec3::new(0.3, 1.0, 0.2) * scale;
            // Leaving the surface upward must not hit the surface itself.
            assert!(
                vis.intersect(vis.offset(on_surface, DVec3::Y), DVec3::Y)
                    .is_none(),
                "scale {scale}"
            );
            assert!(
                vis.intersect(vis.offset(on_surface, -DVec3::Y), -DVec3::Y)
                    .is_none(),
                "scale {scale}"
            );
        }
    }

    /// Packets of 8 read what single rays read: 21 targets (two full packets and a part), on
    /// both sides of a quad, one of them the origin itself (nothing left of the segment).
    #[test]
    fn packets_read_as_single_rays() {
        let vis = Visibility::new(&quad(1.0), 3.0, 1).unwrap();
        let from = DVec3::new(0.1, 0.0, -0.2);
        let targets: Vec<DVec3> = (0..21)
            .map(|k| {
                let t = k as f64 / 20.0;
                if k == 7 {
                    from
                } else {
                    DVec3::new(-1.5 + 3.0 * t, 0.4 + 1.5 * (k % 3) as f64 * 0.5, 0.5 - t)
                }
            })
            .collect();
        let mut many = vec![0.5; targets.len()];
        vis.transmittance_many(from, &targets, &mut many);
        let single: Vec<f64> = targets
            .iter()
            .map(|t| vis.transmittance(from, *t))
            .collect();
        assert_eq!(many, single);
        assert!(single.contains(&0.0) && single.contains(&1.0));
    }
}
