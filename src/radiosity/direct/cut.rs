//! A point's cut through the emitter tree: exact point-to-polygon form factors near, point
//! sources far, and shadow rays spread over the cut's entries within `CUT_BUDGET` times the
//! emitter rays, the small entries sharing a pool drawn by their light.

use super::emitter::NO_OUTLINE;
use super::labels::Split;
use super::light::{At, DirectLight, DirectSample};
use super::tree::FAR_LEAF;
use crate::math::{hash_offset, r2_point, DVec3, Rgb};
use std::f64::consts::PI;

/// Shadow rays toward all emissive patches together, per point, in units of
/// `DirectSettings::emitter_rays`: what one large near patch gets alone
/// (`DirectLight::emitter_light`).
pub const CUT_BUDGET: u32 = 4;

/// One entry of a point's cut through the emitter tree: a near patch (`leaf`) or a far group,
/// its unshadowed light at the point (lux per channel), that light summed over the channels
/// (the weight shadow rays follow) and the most rays it may get.
pub(super) struct CutEntry {
    pub(super) node: u32,
    pub(super) leaf: bool,
    pub(super) unoccluded: Rgb,
    pub(super) weight: f64,
    pub(super) cap: u32,
    /// A near patch's point-to-polygon form factor (0 for a group).
    pub(super) f: f64,
}

impl CutEntry {
    fn new(node: u32, leaf: bool, unoccluded: Rgb, cap: u32, f: f64) -> CutEntry {
        CutEntry {
            node,
            leaf,
            unoccluded,
            weight: unoccluded.element_sum(),
            cap,
            f,
        }
    }
}

impl DirectLight {
    /// The light of every emissive patch at `x`, with a number of shadow rays that does not grow
    /// with the number of patches: the cut of lightcuts (Walter et al. 2005), its shadow rays
    /// importance-sampled.
    ///
    /// The emitter tree gives a cut: near patches with their exact point-to-polygon form factor,
    /// far groups as point sources (member by member, or a large group by its facing bins).
    /// Shadow rays then follow the entries' share of that unshadowed light: `CUT_BUDGET` times
    /// `emitter_rays` in all; an entry with half a ray's share or more gets its rounded share (at
    /// most what it got alone before: `emitter_rays`, four times that for a patch filling much
    /// of the view, half for a group), and the rest, each below half a ray, share a pool of rays
    /// drawn in proportion to their light, weighted by `ray_weight`, whose visible share of the
    /// sampled light scales the pool's unshadowed light (`pool_light`, a ratio estimate like the
    /// counted entries', exact where nothing occludes). A counted entry's visibility is the ratio estimate (the
    /// kernel-weighted hits over the weights): steadier than the unbiased one, which with one or
    /// two rays a patch made the bake's direct light noisy enough to refine 5% more elements
    /// and raise the conference room's sensor error from 2.34% to 2.65% RMS; its bias (the
    /// conference's direct light 0.2% low, by the energy balance) is the smaller evil. A point
    /// near one large lamp casts what it did
    /// before; a point under a ceiling of 1,000 small ones casts about `CUT_BUDGET *
    /// emitter_rays`. Measured in docs/benchmarks.md (the Radiance office, the conference room).
    // Long: the cut through the light tree and the shadow rays spread over it share the point's running sums.
    pub(super) fn emitter_light(
        &self,
        at: At,
        mut split: Option<&mut Split>,
    ) -> (DirectSample, u64) {
        let At { x, n, .. } = at;
        let er = self.settings.emitter_rays.max(1);
        let mut cut: Vec<CutEntry> = Vec::new();
        // Groups whose light cannot reach `x` (`reach`): unshadowed light only.
        let mut unreached = Rgb::ZERO;
        let cell = self.reach_cell(x);
        let mut stack = vec![0u32];
        while let Some(node) = stack.pop() {
            let nd = &self.nodes[node as usize];
            if nd.left == u32::MAX {
                let e = self.order[nd.start as usize];
                let em = &self.emitters[e as usize];
                let distance2 = (nd.centre - x).length_squared();
                let f = if distance2 > (FAR_LEAF * nd.radius).powi(2) {
                    // Far: the patch as a point source (0.1% of its light high at FAR_LEAF
                    // radii) instead of the contour integral,
                    // which in a building was most of the cut's cost, for the lamps of the
                    // other rooms.
                    em.area_m2 * crate::math::kernel(x, n, em.centroid, em.normal) / PI
                } else {
                    // Behind the emitter: 0, it sends nothing this way.
                    self.emitter_form_factor(em, x, n)
                };
                if f <= 0.0 {
                    continue;
                }
                // Emitters that fill much of the view get more rays: their penumbrae are wide.
                let cap = if f > 0.05 { 4 * er } else { er };
                cut.push(CutEntry::new(node, true, em.luminance * (PI * f), cap, f));
            } else if self.unreached(node, cell) {
                // Before the distance test: a far group behind walls would still draw rays.
                unreached += self.group_sum(x, n, nd);
            } else if self.summable_squared(nd, (nd.centre - x).length_squared(), nd.radius) {
                let sum = self.group_sum(x, n, nd);
                cut.push(CutEntry::new(node, false, sum, (er / 2).max(1), 0.0));
            } else {
                stack.push(nd.left);
                stack.push(nd.right);
            }
        }
        cut.retain(|c| c.weight > 0.0);
        let total_weight: f64 = cut.iter().map(|c| c.weight).sum();
        let mut out = DirectSample {
            unoccluded: unreached,
            ..DirectSample::default()
        };
        if total_weight <= 0.0 {
            return (out, 0);
        }
        let budget = (CUT_BUDGET * er) as f64;
        let mut rays = 0u64;
        let mut pool: Vec<usize> = Vec::new();
        for (i, c) in cut.iter().enumerate() {
            out.unoccluded += c.unoccluded;
            let share = budget * c.weight / total_weight;
            if share < 0.5 {
                pool.push(i);
                continue;
            }
            let count = (share.round() as u32).clamp(1, c.cap);
            let nd = &self.nodes[c.node as usize];
            let (h, r) = if c.leaf {
                let e = self.order[nd.start as usize];
                (self.leaf_visibility(at, e, count), count as u64)
            } else {
                self.group_visibility(at, c, count)
            };
            out.occluded += c.unoccluded * h;
            if let Some(s) = split.as_deref_mut() {
                self.split_entry(s, c.node, c.leaf, c.unoccluded * h);
            }
            rays += r;
        }
        if !pool.is_empty() {
            let (r, occluded) = self.pool_light(at, (&cut, &pool), budget / total_weight, split);
            out.occluded += occluded;
            rays += r;
        }
        (out, rays)
    }

    /// The pooled entries of a cut (each below half a ray's share): rays drawn in proportion to
    /// their unshadowed light (`rays_per_weight` rays per unit of it, at least one); their
    /// shadowed light is their unshadowed light times the visible share of what the rays
    /// sampled (a ratio estimate, exact where nothing occludes), each entry's told apart into
    /// `split` when given.
    // Long: the pooled entries' cumulative weights, draws and ratio estimate share one set of sums.
    pub(super) fn pool_light(
        &self,
        at: At,
        (cut, pool): (&[CutEntry], &[usize]),
        rays_per_weight: f64,
        split: Option<&mut Split>,
    ) -> (u64, Rgb) {
        let At {
            vis,
            x,
            n,
            origin,
            key,
        } = at;
        let mut cumulative = Vec::with_capacity(pool.len());
        let mut running = 0.0;
        for &i in pool {
            running += cut[i].weight;
            cumulative.push(running);
        }
        let count = ((rays_per_weight * running).round() as u32).max(1);
        let rotation = hash_offset(self.settings.seed ^ key.wrapping_mul(0x9E37_79B9) ^ 0x9001);
        // A ratio estimate: the pool's unshadowed light (known) times the visible share of the
        // light the rays sampled. The plain estimate (each visible hit's light over its
        // probability) carried the noise of the kernel weights even with nothing in the way
        // (the furnace read L within 0.53% of 1, not 1e-6). The ratio is exact where nothing
        // occludes and consistent elsewhere; its bias is of order 1 / rays: the office's
        // direct flux 0.07% lower than the plain estimate's. A control variate (the known
        // light less the blocked light the rays estimate) was tried: the kernel weights do not
        // average to exactly 1 over a group drawn by power, and the office's direct flux came
        // out 0.86% above what the lamps emit.
        let mut seen = Rgb::ZERO;
        let mut sampled = Rgb::ZERO;
        let mut cast = 0u64;
        for k in 0..count {
            let (a, b) = r2_point(k, rotation);
            let m = cumulative
                .partition_point(|&c| c < a * running)
                .min(pool.len() - 1);
            let c = &cut[pool[m]];
            let nd = &self.nodes[c.node as usize];
            let e = if c.leaf {
                self.order[nd.start as usize]
            } else if nd.large() {
                self.member_by_power(nd, b)
            } else {
                self.group_member(x, n, nd, b)
            };
            let em = &self.emitters[e as usize];
            let (p1, p2) = hash_offset(rotation.0.to_bits() ^ (k as u64).wrapping_mul(0x2545_F491));
            let y = self.emitter_point(em, p1, p2);
            let w = self.ray_weight(x, n, c, e, y);
            if w <= 0.0 {
                continue; // faces away: sends nothing to x, no ray needed
            }
            cast += 1;
            let tau = vis.transmittance(origin, vis.offset(y, em.normal));
            let light = c.unoccluded * (w / c.weight);
            seen += light * tau;
            sampled += light;
        }
        let unshadowed: Rgb = pool.iter().map(|&i| cut[i].unoccluded).sum();
        let share = |s: f64, t: f64| if t > 0.0 { s / t } else { 0.0 };
        let visible = Rgb::new(
            share(seen.x, sampled.x),
            share(seen.y, sampled.y),
            share(seen.z, sampled.z),
        );
        if let Some(s) = split {
            for &i in pool {
                self.split_entry(s, cut[i].node, cut[i].leaf, cut[i].unoccluded * visible);
            }
        }
        (cast, unshadowed * visible)
    }

    /// Visibility of one emitter from `x`: `count` stratified shadow rays, weighted by the
    /// point-to-point kernel so that the share matches the form factor it multiplies.
    pub(super) fn leaf_visibility(&self, at: At, e: u32, count: u32) -> f64 {
        let At {
            vis,
            x,
            n,
            origin,
            key,
        } = at;
        let em = &self.emitters[e as usize];
        let rotation =
            hash_offset(self.settings.seed ^ key.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ e as u64);
        let (mut visible, mut weight, mut open) = (0.0, 0.0, 0u32);
        // An outline's points by its pieces' solid angles at `x` (`Outline::sampler`), each
        // weighted over its density; a triangle's uniformly.
        let outline = (em.outline != NO_OUTLINE).then(|| {
            let o = &self.outlines[em.outline as usize];
            (o, o.sampler(x))
        });
        // Every ray is cast: stopping early when the first few agree misjudges penumbrae, and
        // the noise that leaves makes refinement split more than it saves. All from one
        // origin, so in packets of 8 (`Visibility::transmittance_many`), on the stack.
        for first in (0..count).step_by(8) {
            let lanes = (count - first).min(8) as usize;
            let (mut targets, mut weights, mut taus) = ([DVec3::ZERO; 8], [0.0; 8], [0.0; 8]);
            for lane in 0..lanes {
                let (a, b) = r2_point(first + lane as u32, rotation);
                let (y, density) = match &outline {
                    Some((o, sampler)) => o.point_from(sampler, a, b),
                    None => (self.emitter_point(em, a, b), 1.0),
                };
                weights[lane] = crate::math::kernel(x, n, y, em.normal) / density;
                targets[lane] = vis.offset(y, em.normal);
            }
            vis.transmittance_many(origin, &targets[..lanes], &mut taus[..lanes]);
            for (w, tau) in weights[..lanes].iter().zip(&taus[..lanes]) {
                weight += w;
                visible += w * tau;
                if *tau > 0.0 {
                    open += 1;
                }
            }
        }
        if weight > 0.0 {
            visible / weight
        } else {
            open as f64 / count as f64
        }
    }

    /// The weight of a shadow ray toward `y` on member `e` of cut entry `c`, drawn as that
    /// entry draws (a patch's points uniformly, a large group's members by power, a small
    /// group's by contribution), that makes the weighted visibility an unbiased estimate of
    /// the entry's visible share of its light: the kernel over its mean for a patch (pi F / A),
    /// the member's kernel times the group's power over its light for a large group, 1 for a
    /// small one.
    pub(super) fn ray_weight(&self, x: DVec3, n: DVec3, c: &CutEntry, e: u32, y: DVec3) -> f64 {
        let em = &self.emitters[e as usize];
        if c.leaf {
            return crate::math::kernel(x, n, y, em.normal) * em.area_m2 / (PI * c.f);
        }
        let nd = &self.nodes[c.node as usize];
        if nd.large() {
            let power = self.power_prefix[nd.end as usize] - self.power_prefix[nd.start as usize];
            crate::math::kernel(x, n, em.centroid, em.normal) * power / c.weight
        } else {
            1.0
        }
    }

    /// Visibility of a far group from `x`, and the rays cast: `count` draws of members, a
    /// large group's by power among those facing `x` (`facing_member`; the hits weighted by
    /// `ray_weight` over the weights' sum), a small group's in proportion to their
    /// contribution.
    pub(super) fn group_visibility(&self, at: At, c: &CutEntry, count: u32) -> (f64, u64) {
        let At {
            vis,
            x,
            n,
            origin,
            key,
        } = at;
        let nd = &self.nodes[c.node as usize];
        if nd.large() {
            let rotation = hash_offset(self.settings.seed ^ key ^ ((nd.start as u64) << 32));
            let (mut open, mut weight, mut cast) = (0.0, 0.0, 0u64);
            for k in 0..count {
                let (a, b) = r2_point(k, rotation);
                let e = self.facing_member(x, n, nd, a);
                let em = &self.emitters[e as usize];
                let y = self.emitter_point(em, b, (a * 7.0 + b * 3.0).fract());
                let w = self.ray_weight(x, n, c, e, y);
                if w > 0.0 {
                    open += w * vis.transmittance(origin, vis.offset(y, em.normal));
                    weight += w;
                    cast += 1;
                }
            }
            let h = if weight > 0.0 { open / weight } else { 0.0 };
            return (h, cast);
        }
        let members = &self.order[nd.start as usize..nd.end as usize];
        let mut cumulative: Vec<f64> = Vec::with_capacity(members.len());
        let mut running = 0.0;
        for &e in members {
            running += self.member_light(x, n, e).element_sum();
            cumulative.push(running);
        }
        if running <= 0.0 {
            return (0.0, 0);
        }
        let rotation = hash_offset(self.settings.seed ^ key ^ ((nd.start as u64) << 32));
        let mut open = 0.0;
        for k in 0..count {
            let (a, b) = r2_point(k, rotation);
            let target = a * running;
            let m = cumulative
                .partition_point(|&c| c < target)
                .min(members.len() - 1);
            let em = &self.emitters[members[m] as usize];
            let y = self.emitter_point(em, b, (a * 7.0 + b * 3.0).fract());
            open += vis.transmittance(origin, vis.offset(y, em.normal));
        }
        (open / count as f64, count as u64)
    }
}
