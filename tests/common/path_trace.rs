//! A reference written apart from `src/`: Monte Carlo path tracing of a scene of Lambertian
//! triangles (Kajiya 1986), for irradiance where no closed form exists (a narrow gap).
//!
//! Light from emitting triangles is sampled at every point of a path (next-event estimation:
//! a point on the emitters by area, a shadow ray): `E_dir(p)`. The path leaves the sensor in a
//! cosine-distributed direction; at each hit `p` it adds `rho/pi E_dir(p)`, and goes on with
//! probability `rho` (Russian roulette with the throughput kept at 1: unbiased for Lambertian
//! surfaces) in a new cosine-distributed direction, so that
//! `E(x) = E_dir(x) + pi L_in(x)` per path. Emission met by a path is not added (the
//! next-event samples hold it). A hit on the back of a one-sided surface ends the path (it
//! absorbs, as Lambert treats it). Photometric values use Rec. 709 luminance weights.

use lambert::math::DVec3;
use lambert::scene::Scene;

/// A small, fast generator (SplitMix64), so that the reference needs nothing of `src/`.
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn photometric(c: lambert::math::Rgb) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// A cosine-distributed direction about unit `n` (Malley's method).
fn cosine(n: DVec3, r: &mut Random) -> DVec3 {
    let (a, b) = (r.next(), r.next());
    let (radius, phi) = (a.sqrt(), 2.0 * std::f64::consts::PI * b);
    let t = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let u = n.cross(t).normalize();
    let v = n.cross(u);
    (u * (radius * phi.cos()) + v * (radius * phi.sin()) + n * (1.0 - a).max(0.0).sqrt())
        .normalize()
}

/// The nearest triangle the ray meets (Moller and Trumbore 1997): its index, distance and
/// geometric normal.
fn nearest(scene: &Scene, o: DVec3, d: DVec3) -> Option<(usize, f64, DVec3)> {
    let mut best: Option<(usize, f64, DVec3)> = None;
    for (i, t) in scene.triangles.iter().enumerate() {
        let [a, b, c] = t.positions;
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-14 {
            continue;
        }
        let s = o - a;
        let u = s.dot(p) / det;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let dist = e2.dot(q) / det;
        if dist > 1e-9 && best.is_none_or(|(_, bd, _)| dist < bd) {
            best = Some((i, dist, e1.cross(e2).normalize()));
        }
    }
    best
}

/// The emitting triangles: index, area, and the running total of the areas.
fn emitters(scene: &Scene) -> Vec<(usize, f64, f64)> {
    let mut total = 0.0;
    let mut out = Vec::new();
    for (i, t) in scene.triangles.iter().enumerate() {
        if photometric(scene.materials[t.material.0 as usize].emission) > 0.0 {
            let [a, b, c] = t.positions;
            let area = 0.5 * (b - a).cross(c - a).length();
            total += area;
            out.push((i, area, total));
        }
    }
    out
}

/// One next-event sample of the direct irradiance at `p` on a surface facing `s`, lux.
fn direct(scene: &Scene, lights: &[(usize, f64, f64)], p: DVec3, s: DVec3, r: &mut Random) -> f64 {
    let Some(&(_, _, total)) = lights.last() else {
        return 0.0;
    };
    let pick = r.next() * total;
    let k = lights.partition_point(|l| l.2 < pick).min(lights.len() - 1);
    let tri = &scene.triangles[lights[k].0];
    let [a, b, c] = tri.positions;
    let (mut u, mut v) = (r.next(), r.next());
    if u + v > 1.0 {
        (u, v) = (1.0 - u, 1.0 - v);
    }
    let q = a + (b - a) * u + (c - a) * v;
    let nq = (b - a).cross(c - a).normalize();
    let w = q - p;
    let d = w.length();
    let w = w / d;
    let (cos_p, cos_q) = (s.dot(w), -nq.dot(w));
    if cos_p <= 0.0 || cos_q <= 0.0 {
        return 0.0;
    }
    let origin = p + s * 1e-7;
    if let Some((i, dist, _)) = nearest(scene, origin, w) {
        if i != lights[k].0 && dist < d - 1e-6 {
            return 0.0;
        }
    }
    let le = photometric(scene.materials[tri.material.0 as usize].emission);
    le * cos_p * cos_q * total / (d * d)
}

/// Irradiance at `x` on a surface facing unit `n`, lux, from `paths` paths, and its standard
/// error.
pub fn irradiance(scene: &Scene, x: DVec3, n: DVec3, paths: u32, seed: u64) -> (f64, f64) {
    let mut r = Random(seed ^ 0x5EED);
    let lights = emitters(scene);
    let (mut sum, mut squares) = (0.0, 0.0);
    let pi = std::f64::consts::PI;
    for _ in 0..paths {
        let mut origin = x + n * 1e-7;
        let mut dir = cosine(n, &mut r);
        let at_x = direct(scene, &lights, x, n, &mut r);
        let mut radiance = 0.0;
        for _bounce in 0..64 {
            let Some((i, dist, normal)) = nearest(scene, origin, dir) else {
                break;
            };
            let tri = &scene.triangles[i];
            let m = &scene.materials[tri.material.0 as usize];
            let front = normal.dot(dir) < 0.0;
            if !front && !m.double_sided {
                break;
            }
            let side = if front { normal } else { -normal };
            let rho = photometric(m.reflectance);
            if rho <= 0.0 {
                break;
            }
            let hit = origin + dir * dist;
            radiance += rho / pi * direct(scene, &lights, hit, side, &mut r);
            if r.next() >= rho {
                break;
            }
            origin = hit + side * 1e-7;
            dir = cosine(side, &mut r);
        }
        let e = at_x + pi * radiance;
        sum += e;
        squares += e * e;
    }
    let n_paths = paths.max(1) as f64;
    let mean = sum / n_paths;
    let variance = (squares / n_paths - mean * mean).max(0.0);
    (mean, (variance / n_paths).sqrt())
}
