//! The emitters' bounding-sphere tree: its build, and far groups summed as point sources (member
//! by member for a small group, by facing bins for a large one) or drawn from by power.

use super::emitter::{power_weight, NO_OUTLINE};
use super::light::{Bin, DirectLight, TreeNode};
use crate::math::{DVec3, Rgb};

/// A far group of at most this many members is summed member by member.
pub(super) const SMALL_GROUP: u32 = 8;

/// An emitter patch further than this many of its radii (and the receiver's) is a point
/// source: the point-to-point kernel's error against the contour integral is second order in
/// radius over distance (a disc of radius a seen on its axis from d: a^2 / d^2 against
/// a^2 / (a^2 + d^2)), (1/32)^2 = 0.1% of the patch's light here, high.
pub(super) const FAR_LEAF: f64 = 32.0;

/// Which of the 26 direction cones (the cube's faces, edges and corners seen from its centre)
/// unit normal `n` falls in: each component counts as -1, 0 or 1 about sin(22.5 degrees).
pub(super) fn facing_bin(n: DVec3) -> usize {
    const T: f64 = 0.382_683_432;
    let q = |c: f64| {
        if c > T {
            2
        } else if c < -T {
            0
        } else {
            1
        }
    };
    q(n.x) * 9 + q(n.y) * 3 + q(n.z)
}

impl DirectLight {
    /// Build the subtree over `order[start..end]`; returns its node index.
    // Long: one recursive split whose bounds, cones and power sums are built together.
    pub(super) fn build(&mut self, start: u32, end: u32) -> u32 {
        let slice = &mut self.order[start as usize..end as usize];
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for &e in slice.iter() {
            let em = &self.emitters[e as usize];
            if em.outline == NO_OUTLINE {
                for c in em.corners {
                    lo = lo.min(c);
                    hi = hi.max(c);
                }
            } else {
                let o = &self.outlines[em.outline as usize];
                lo = lo.min(o.lo);
                hi = hi.max(o.hi);
            }
        }
        let centre = (lo + hi) * 0.5;
        let radius = (hi - lo).length() * 0.5;
        let first_bin = self.bins.len() as u32;
        if end - start > SMALL_GROUP {
            let mut sums = [(Rgb::ZERO, 0.0, DVec3::ZERO, DVec3::ZERO); 27];
            for &e in slice.iter() {
                let em = &self.emitters[e as usize];
                let w = power_weight(em);
                let b = &mut sums[facing_bin(em.normal)];
                b.0 += em.luminance * em.area_m2;
                b.1 += w;
                b.2 += em.centroid * w;
                b.3 += em.normal * w;
            }
            for (power, w, c, n) in sums {
                if w > 0.0 {
                    self.bins.push(Bin {
                        power,
                        centroid: c / w,
                        normal: n.normalize_or_zero(),
                    });
                }
            }
        }
        let bins = (first_bin, self.bins.len() as u32);
        let index = self.nodes.len() as u32;
        self.nodes.push(TreeNode {
            centre,
            radius,
            start,
            end,
            left: u32::MAX,
            right: u32::MAX,
            bins,
        });
        if end - start > 1 {
            let axis = crate::math::longest_axis(hi - lo);
            let emitters = &self.emitters;
            slice.sort_unstable_by(|&a, &b| {
                emitters[a as usize].centroid[axis].total_cmp(&emitters[b as usize].centroid[axis])
            });
            let mid = start + (end - start) / 2;
            let left = self.build(start, mid);
            let right = self.build(mid, end);
            self.nodes[index as usize].left = left;
            self.nodes[index as usize].right = right;
        }
        index
    }

    /// Whether the group `nd`, `ratio` times its radius away, is summed as point sources
    /// (`group_sum`): a small one beyond `far_factor` radii, member by member; a large one by
    /// its facing bins beyond twice that, since one point per bin underestimates the mean of
    /// the members' 1 / r^2 (it is convex): about 0.6% of the conference room's direct light
    /// at `far_factor`, four times less at twice it. Between the two a large group is opened.
    pub(super) fn summable(&self, nd: &TreeNode, ratio: f64) -> bool {
        let far = self.settings.far_factor;
        if nd.large() {
            ratio > 2.0 * far
        } else {
            ratio > far
        }
    }

    /// `summable` at distance `sqrt(distance2)` against `radius`, without the square root (a
    /// point's cut asks it of every node it passes).
    #[inline]
    pub(super) fn summable_squared(&self, nd: &TreeNode, distance2: f64, radius: f64) -> bool {
        let far = self.settings.far_factor * if nd.large() { 2.0 } else { 1.0 };
        distance2 > (far * radius).powi(2)
    }

    /// A far group's light at `x` as point sources (`E = L A cos_e cos_x / r^2`): one per
    /// facing `Bin` of a large group, else one per member.
    pub(super) fn group_sum(&self, x: DVec3, n: DVec3, nd: &TreeNode) -> Rgb {
        if nd.large() {
            return self.bins[nd.bins.0 as usize..nd.bins.1 as usize]
                .iter()
                .map(|b| b.power * crate::math::kernel(x, n, b.centroid, b.normal))
                .sum();
        }
        self.order[nd.start as usize..nd.end as usize]
            .iter()
            .map(|&e| self.member_light(x, n, e))
            .sum()
    }

    /// A member of the large group `nd` drawn in proportion to its power among those that face
    /// `x`: a few redraws past members facing away. Without them a closed lamp bulb's shadow
    /// rays, one or two a point, all went to its far side half the time, and the visibility
    /// read 0 (the furnished office's direct light 1.9% low).
    pub(super) fn facing_member(&self, x: DVec3, n: DVec3, nd: &TreeNode, a: f64) -> u32 {
        let mut u = a;
        let mut e = self.member_by_power(nd, u);
        for _ in 0..8 {
            let em = &self.emitters[e as usize];
            if crate::math::kernel(x, n, em.centroid, em.normal) > 0.0 {
                break;
            }
            u = (u + 0.618_033_988_749_895).fract();
            e = self.member_by_power(nd, u);
        }
        e
    }

    /// The member of `nd` at `a` in [0, 1) of its members' cumulative power (bisection).
    pub(super) fn member_by_power(&self, nd: &TreeNode, a: f64) -> u32 {
        let (s, e) = (nd.start as usize, nd.end as usize);
        let prefix = &self.power_prefix;
        let target = prefix[s] + a * (prefix[e] - prefix[s]);
        let k = s + prefix[s + 1..=e].partition_point(|&c| c < target);
        self.order[k.min(e - 1)]
    }

    /// Emitter `e`'s light at `x` as a point source at its centroid, lux per channel.
    pub(super) fn member_light(&self, x: DVec3, n: DVec3, e: u32) -> Rgb {
        let em = &self.emitters[e as usize];
        em.luminance * (em.area_m2 * crate::math::kernel(x, n, em.centroid, em.normal))
    }

    /// The member of a far group at `a` in [0, 1) of its members' cumulative contribution to
    /// `x` (so a member hidden behind another, like the inside of a closed lamp bulb, is drawn
    /// only as often as it gives).
    pub(super) fn group_member(&self, x: DVec3, n: DVec3, nd: &TreeNode, a: f64) -> u32 {
        let members = &self.order[nd.start as usize..nd.end as usize];
        let contribution = |e: u32| self.member_light(x, n, e).element_sum();
        let total: f64 = members.iter().map(|&e| contribution(e)).sum();
        let target = a * total;
        let mut running = 0.0;
        for &e in members {
            running += contribution(e);
            if running >= target {
                return e;
            }
        }
        members[members.len() - 1]
    }
}
