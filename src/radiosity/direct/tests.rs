//! The direct light against closed forms and finer quadratures.

use crate::math::{r2_point, DVec3, Rgb};
use crate::radiosity::kernel::{area_to_polygon, point_to_front_polygon};
use crate::radiosity::visibility::Visibility;
use std::f64::consts::PI;

use super::average::receiver_form_factor;
use super::coplanar::join_coplanar;
use super::emitter::{Emitter, NO_OUTLINE};
use super::light::{DirectLight, DirectSettings};

fn emitter(corners: [DVec3; 3]) -> Emitter {
    let normal = crate::math::triangle_normal(corners[0], corners[1], corners[2]);
    Emitter {
        corners,
        normal,
        centroid: (corners[0] + corners[1] + corners[2]) / 3.0,
        area_m2: crate::math::triangle_area(corners[0], corners[1], corners[2]),
        luminance: Rgb::ONE,
        outline: NO_OUTLINE,
        face: 0,
    }
}

/// Half the diagonal of the emitter's bounding box, as the emitter tree's leaves take it.
fn em_radius(em: &Emitter) -> f64 {
    let lo = em.corners[0].min(em.corners[1]).min(em.corners[2]);
    let hi = em.corners[0].max(em.corners[1]).max(em.corners[2]);
    (hi - lo).length() * 0.5
}

/// A receiver triangle of half-size `r` around `c`, in the plane of normal `n`.
fn receiver(c: DVec3, n: DVec3, r: f64) -> [DVec3; 3] {
    let (t1, t2) = crate::math::tangent_frame(n);
    let mut t = [
        c + t1 * r,
        c + (t1 * -0.5 + t2 * 0.866) * r,
        c + (t1 * -0.5 - t2 * 0.866) * r,
    ];
    if crate::math::triangle_normal(t[0], t[1], t[2]).dot(n) < 0.0 {
        t.swap(1, 2);
    }
    t
}

/// The receiver's mean form factor by the chosen rule against the midpoint rule over 4^6
/// sub-triangles (the inner integral exact in both: Lambert's contour integral), for small
/// and large receivers over, beside and under the edge of a large and a small emitter:
/// within 0.05%, or no worse than the rule before d13797e (levels by the distance
/// between centroids over both radii alone; a large receiver close under a small emitter
/// needs more points than either gives).
#[test]
fn receiver_rule_matches_a_fine_quadrature() {
    // Facing down, a 2 m triangle in the plane z = 0.
    let big = emitter([
        DVec3::new(-1.0, -1.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(1.0, -1.0, 0.0),
    ]);
    let small = emitter([
        DVec3::new(-0.05, -0.05, 0.0),
        DVec3::new(0.05, 0.05, 0.0),
        DVec3::new(0.05, -0.05, 0.0),
    ]);
    assert!(big.normal.z < 0.0 && small.normal.z < 0.0);
    let up = DVec3::Z;
    let cases = [
        // (emitter, receiver centre, receiver normal, receiver half-size)
        (&big, DVec3::new(0.3, -0.3, -0.05), up, 0.01),
        (&big, DVec3::new(0.3, -0.3, -0.02), up, 0.01),
        (&big, DVec3::new(1.1, 0.0, -0.05), up, 0.01),
        (&big, DVec3::new(1.02, 0.0, -0.02), -DVec3::X, 0.01),
        (&big, DVec3::new(0.3, -0.3, -0.5), up, 0.3),
        (&small, DVec3::new(0.0, 0.0, -0.3), up, 0.5),
        (&small, DVec3::new(0.2, 0.0, -0.05), up, 0.02),
        (&small, DVec3::new(0.06, -0.02, -0.01), -DVec3::X, 0.005),
    ];
    for (em, c, n, r) in cases {
        let corners = receiver(c, n, r);
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        let radius = corners
            .iter()
            .map(|k| (*k - centroid).length())
            .fold(0.0, f64::max);
        let gap =
            (crate::math::closest_point_on_triangle(centroid, &em.corners) - centroid).length();
        let rule =
            receiver_form_factor(&corners, centroid, radius, (em, em_radius(em)), gap, |p| {
                point_to_front_polygon(p, n, &em.corners, em.normal)
            });
        let fine = area_to_polygon(&corners, n, &em.corners, em.normal, 6);
        let separation = (em.centroid - centroid).length() / (radius + em_radius(em));
        let before = match separation {
            s if s > 6.0 => 0,
            s if s > 3.0 => 1,
            s if s > 1.5 => 2,
            _ => 3,
        };
        let old = area_to_polygon(&corners, n, &em.corners, em.normal, before);
        let error = (rule / fine - 1.0).abs();
        let old_error = (old / fine - 1.0).abs();
        eprintln!("centre {c} r {r}: F {fine:.6}, error {error:.2e}, before {old_error:.2e}");
        assert!(fine > 1e-4, "a case that sees the emitter: {fine}");
        assert!(
            error < 5e-4 || error <= old_error * 1.01,
            "centre {c}, r {r}: {rule} against {fine} ({old} before)"
        );
    }
}

/// The two triangles of the axis-aligned quad spanning `lo`-`hi` (flat in one axis).
fn quad(lo: DVec3, hi: DVec3) -> [[DVec3; 3]; 2] {
    let flat = (0..3).find(|&k| lo[k] == hi[k]).expect("a flat quad");
    let (u, v) = ((flat + 1) % 3, (flat + 2) % 3);
    let corner = |a: bool, b: bool| {
        let mut p = lo;
        p[u] = if a { hi[u] } else { lo[u] };
        p[v] = if b { hi[v] } else { lo[v] };
        p
    };
    let (p00, p10, p11, p01) = (
        corner(false, false),
        corner(true, false),
        corner(true, true),
        corner(false, true),
    );
    [[p00, p10, p11], [p00, p11, p01]]
}

/// A 2 m box at `x0` in x, its six walls; `open_east` leaves out the wall at `x0 + 2`.
fn room(x0: f64, open_east: bool) -> Vec<[DVec3; 3]> {
    let (lo, hi) = (DVec3::new(x0, 0.0, 0.0), DVec3::new(x0 + 2.0, 2.0, 2.0));
    let mut t = Vec::new();
    for k in 0..3 {
        for side in [lo[k], hi[k]] {
            if k == 0 && side == hi[0] && open_east {
                continue;
            }
            let (mut a, mut b) = (lo, hi);
            a[k] = side;
            b[k] = side;
            t.extend(quad(a, b));
        }
    }
    t
}

/// Two 2 m rooms 0.5 m apart, the first lit by a ceiling of 128 small downward patches:
/// closed, the second room's points cut no group of the first's (no shadow ray, nothing
/// shadowed, the unshadowed light still summed), and the first room's points read exactly
/// what they read without reaches; with both facing walls left out, every point of the
/// second room that sees the light reads exactly what it read without them.
#[test]
// Long: one two-room scene built and checked end to end.
fn reach_culls_groups_behind_walls_and_nothing_they_light() {
    let settings = DirectSettings {
        emitter_rays: 16,
        far_factor: 8.0,
        sky_rays: 0,
        seed: 7,
    };
    let mut emitters = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            let (x, z) = (0.2 + 0.2 * i as f64, 0.2 + 0.2 * j as f64);
            let [a, b] = quad(DVec3::new(x, 1.95, z), DVec3::new(x + 0.1, 1.95, z + 0.1));
            for t in [a, b] {
                let e = emitter(t);
                // Face down.
                emitters.push(if e.normal.y < 0.0 {
                    e
                } else {
                    emitter([t[0], t[2], t[1]])
                });
            }
        }
    }
    assert_eq!(emitters.len(), 128);
    let floor_points: Vec<DVec3> = (0..40)
        .map(|k| {
            let (a, b) = r2_point(k, (0.3, 0.6));
            DVec3::new(0.05 + 1.9 * a, 0.0, 0.05 + 1.9 * b)
        })
        .collect();
    for open in [false, true] {
        let mut triangles = room(0.0, open);
        triangles.extend(room(2.5, false).into_iter().filter(|t| {
            // The second room's west wall goes with the first room's east wall.
            !(open && t.iter().all(|p| p.x == 2.5))
        }));
        triangles.extend(emitters.iter().map(|e| e.corners));
        let vis = Visibility::new(&triangles, 5.0, 1).unwrap();
        let plain = DirectLight::from_emitters(emitters.clone(), &[], settings);
        let culling = DirectLight::from_emitters(emitters.clone(), &[], settings).with_reach(
            &vis,
            DVec3::ZERO,
            DVec3::new(4.5, 2.0, 2.0),
        );
        assert_eq!(culling.reach_summary().groups, 7); // 4 shot, 2 + 1 united
        for (k, p) in floor_points.iter().enumerate() {
            let key = k as u64;
            let (a, ra) = plain.sample(&vis, *p, DVec3::Y, key);
            let (b, rb) = culling.sample(&vis, *p, DVec3::Y, key);
            assert!(a.occluded.x > 0.0);
            assert_eq!((a, ra), (b, rb), "first room, {p}");
            let q = *p + DVec3::new(2.5, 0.0, 0.0);
            let (a, ra) = plain.sample(&vis, q, DVec3::Y, key);
            let (b, rb) = culling.sample(&vis, q, DVec3::Y, key);
            if open {
                if a.occluded.x > 0.0 {
                    assert_eq!((a, ra), (b, rb), "second room, open, {q}");
                }
            } else {
                assert!(ra > 0 && a.occluded == Rgb::ZERO, "{q}");
                assert_eq!((b.occluded, rb), (Rgb::ZERO, 0), "second room, closed, {q}");
                let sum = culling.group_sum(q, DVec3::Y, &culling.nodes[0]);
                assert_eq!(b.unoccluded, sum);
                // The root's sum by facing bins, near (2.5 m against a 1.1 m radius):
                // within 10% of the exact unshadowed light.
                assert!((b.unoccluded.x / a.unoccluded.x - 1.0).abs() < 0.1, "{q}");
            }
        }
        if open {
            let lit = floor_points
                .iter()
                .filter(|p| {
                    let q = **p + DVec3::new(2.5, 0.0, 0.0);
                    plain.sample(&vis, q, DVec3::Y, 0).0.occluded.x > 0.0
                })
                .count();
            assert!(lit > 10, "{lit} of 40 points of the open second room lit");
        }
    }
}

/// A 2 m by 1 m downward panel cut into 64 triangles joins into one emitter over its
/// outline (24 edges), with the same flux. From points below it, against the exact sum of
/// the pieces' contour integrals: the outline's unshadowed light to 1e-6 (they differ in
/// rounding only), the pieces through the tree within 1% (far pieces and groups are point
/// sources there); element averages within 0.5% of the pieces' by 4^4-point quadrature;
/// the shadowed light (a plate hanging under part of the panel) within 2% of the pieces'
/// on average over the points (different rays).
#[test]
// Long: one panel scene built and checked end to end, pieces against outline.
fn coplanar_pieces_join_into_one_outline_with_the_same_light() {
    let mut pieces = Vec::new();
    for i in 0..8 {
        for j in 0..4 {
            let (x, z) = (0.25 * i as f64, 0.25 * j as f64);
            let [a, b] = quad(DVec3::new(x, 2.0, z), DVec3::new(x + 0.25, 2.0, z + 0.25));
            for t in [a, b] {
                let e = emitter(t);
                let e = if e.normal.y < 0.0 {
                    e
                } else {
                    emitter([t[0], t[2], t[1]])
                };
                pieces.push((0u32, e));
            }
        }
    }
    let plain: Vec<Emitter> = pieces.iter().map(|p| p.1.clone()).collect();
    let (joined, outlines) = join_coplanar(pieces);
    assert_eq!((joined.len(), outlines.len()), (1, 1));
    assert_eq!(outlines[0].edge_count(), 24);
    let settings = DirectSettings {
        emitter_rays: 16,
        far_factor: 8.0,
        sky_rays: 0,
        seed: 3,
    };
    let one = DirectLight::assemble(joined, outlines, &[], settings);
    let many = DirectLight::from_emitters(plain.clone(), &[], settings);
    assert!((one.emitter_flux().x / many.emitter_flux().x - 1.0).abs() < 1e-12);
    let mut triangles: Vec<[DVec3; 3]> = plain.iter().map(|e| e.corners).collect();
    triangles.extend(quad(DVec3::new(0.2, 1.5, 0.2), DVec3::new(0.9, 1.5, 0.7)));
    let vis = Visibility::new(&triangles, 3.0, 1).unwrap();
    let (mut shadowed_one, mut shadowed_many) = (0.0, 0.0);
    for k in 0..64 {
        let (a, b) = r2_point(k, (0.2, 0.4));
        let x = DVec3::new(-0.5 + 3.0 * a, 0.0, -0.5 + 2.0 * b);
        let n = if k % 4 == 0 {
            DVec3::new(0.6, 0.8, 0.0)
        } else {
            DVec3::Y
        };
        let (s1, _) = one.sample(&vis, x, n, k as u64);
        let (s2, _) = many.sample(&vis, x, n, k as u64);
        let exact: f64 = plain
            .iter()
            .map(|e| PI * point_to_front_polygon(x, n, &e.corners, e.normal))
            .sum();
        assert!(exact > 0.0);
        assert!(
            (s1.unoccluded.x - exact).abs() <= 1e-6 * exact,
            "{x}: outline {} against {exact}",
            s1.unoccluded.x
        );
        assert!(
            (s2.unoccluded.x - exact).abs() <= 1e-2 * exact,
            "{x}: pieces {} against {exact}",
            s2.unoccluded.x
        );
        shadowed_one += s1.occluded.x;
        shadowed_many += s2.occluded.x;
        let r = receiver(x, n, 0.2);
        let fine: f64 = plain
            .iter()
            .map(|e| PI * area_to_polygon(&r, n, &e.corners, e.normal, 4))
            .sum();
        let average = one.unoccluded_average(&r, n).x;
        assert!(
            (average - fine).abs() <= 5e-3 * fine,
            "{x}: average {average} against {fine}"
        );
    }
    assert!(
        (shadowed_one / shadowed_many - 1.0).abs() < 0.02,
        "{shadowed_one} against {shadowed_many}"
    );
}

/// The light told apart by group (`split`): 200 small downward panels under a 10 m ceiling
/// (near ones sampled as patches, far ones as groups of the tree, the smallest pooled), in
/// two interleaved groups, and a point light in a third, over a floor with a plate hanging
/// above part of it. At every point the split sample is the plain sample (the same rays and
/// value), the groups add up to its shadowed light to 1e-12, and each group's share, summed
/// over 64 points, is within 3% of what that group's sources alone give (other rays: its
/// own cut, so noise of a few percent).
#[test]
// Long: one scene, three groups, checked point by point and in sum.
fn the_light_split_by_group_adds_up_and_matches_each_group_alone() {
    use super::labels::{GroupLabels, Split};
    use crate::scene::light::Light;
    let mut emitters = Vec::new();
    for i in 0..20 {
        for j in 0..5 {
            let (x, z) = (0.5 * i as f64, 0.5 * j as f64);
            let [a, _] = quad(DVec3::new(x, 3.0, z), DVec3::new(x + 0.2, 3.0, z + 0.2));
            for t in [a, [a[0], a[2], a[1]]] {
                let e = emitter(t);
                if e.normal.y < 0.0 {
                    emitters.push(e);
                }
            }
        }
    }
    for (k, e) in emitters.iter_mut().enumerate() {
        e.face = k as u32;
    }
    let lamp = Light::Point {
        position: DVec3::new(7.0, 2.0, 1.0),
        intensity_cd: Rgb::new(30.0, 20.0, 10.0),
    };
    let settings = DirectSettings {
        emitter_rays: 8,
        far_factor: 8.0,
        sky_rays: 0,
        seed: 5,
    };
    let group_of = |face: usize| (face % 2) as u16;
    let labels = GroupLabels {
        count: 3,
        light: vec![2],
        face: (0..emitters.len()).map(group_of).collect(),
        daylight: None,
    };
    let whole = DirectLight::from_emitters(emitters.clone(), std::slice::from_ref(&lamp), settings)
        .with_groups(labels);
    let alone = |g: u16| {
        let mine: Vec<Emitter> = emitters
            .iter()
            .filter(|e| group_of(e.face as usize) == g)
            .cloned()
            .collect();
        DirectLight::from_emitters(mine, &[], settings)
    };
    let (even, odd) = (alone(0), alone(1));
    let lamp_alone = DirectLight::lights_only(std::slice::from_ref(&lamp), settings);
    let mut triangles: Vec<[DVec3; 3]> = emitters.iter().map(|e| e.corners).collect();
    triangles.extend(quad(DVec3::new(1.0, 1.5, 0.2), DVec3::new(4.0, 1.5, 1.6)));
    let vis = Visibility::new(&triangles, 12.0, 1).unwrap();
    let (mut split_sum, mut alone_sum) = ([Rgb::ZERO; 3], [Rgb::ZERO; 3]);
    for k in 0..64 {
        let (a, b) = r2_point(k, (0.1, 0.7));
        let x = DVec3::new(10.0 * a, 0.0, 2.5 * b);
        let key = k as u64;
        let mut lux = [Rgb::ZERO; 3];
        let mut split = Split {
            lux: &mut lux,
            outside: true,
        };
        let (s, rays) = whole.sample_split(&vis, x, DVec3::Y, key, Some(&mut split));
        assert_eq!((s, rays), whole.sample(&vis, x, DVec3::Y, key), "{x}");
        let sum: Rgb = lux.iter().copied().sum();
        assert!(
            (sum - s.occluded).abs().max_element() <= 1e-12 * s.occluded.max_element().max(1.0),
            "{x}: groups {sum} against {}",
            s.occluded
        );
        for (g, d) in [&even, &odd, &lamp_alone].iter().enumerate() {
            split_sum[g] += lux[g];
            alone_sum[g] += d.sample(&vis, x, DVec3::Y, key).0.occluded;
        }
    }
    for g in 0..3 {
        let (s, a) = (split_sum[g].y, alone_sum[g].y);
        assert!(a > 0.0, "group {g} lights nothing");
        assert!(
            (s / a - 1.0).abs() < 0.03,
            "group {g}: told apart {s}, alone {a}"
        );
    }
}
