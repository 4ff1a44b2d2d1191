//! The direct light told apart by light group in the pass that finds it: as a point's sources
//! are summed, each one's shadowed light is also added to its group's share, with the same rays
//! and the same random numbers, so that the light groups (`radiosity::groups`) need no
//! direct-light pass of their own and their shares add up to the point's light.
//!
//! A punctual light, the sun and a near emissive patch belong to one group each. A far group
//! of the emitter tree, summed as one source with one visibility, is shared out by its
//! members' power per channel: exact where its members are of one group (as a room's lamps of
//! one kind are), and where they are not, its members' visibility is taken as the group's, the
//! approximation the tree makes for the whole as well.

use super::labels::{GroupLabels, GroupSplit, Split};
use super::light::DirectLight;
use crate::math::Rgb;
use std::sync::Arc;

impl DirectLight {
    /// The same sources, their light told apart by `labels` when sampled with `Split`.
    pub fn with_groups(mut self, labels: GroupLabels) -> DirectLight {
        let count = labels.count;
        let emitter: Vec<u16> = self
            .emitters
            .iter()
            .map(|em| {
                labels
                    .face
                    .get(em.face as usize)
                    .copied()
                    .unwrap_or(u16::MAX)
            })
            .collect();
        let mut node_share = vec![Rgb::ZERO; self.nodes.len() * count];
        for (k, nd) in self.nodes.iter().enumerate() {
            let shares = &mut node_share[k * count..(k + 1) * count];
            let mut total = Rgb::ZERO;
            for &e in &self.order[nd.start as usize..nd.end as usize] {
                let em = &self.emitters[e as usize];
                let power = em.luminance * em.area_m2;
                total += power;
                if let Some(s) = shares.get_mut(emitter[e as usize] as usize) {
                    *s += power;
                }
            }
            let ratio = |p: f64, t: f64| if t > 0.0 { p / t } else { 0.0 };
            for s in shares.iter_mut() {
                *s = Rgb::new(
                    ratio(s.x, total.x),
                    ratio(s.y, total.y),
                    ratio(s.z, total.z),
                );
            }
        }
        self.groups = Some(Arc::new(GroupSplit {
            labels,
            emitter,
            node_share,
        }));
        self
    }

    /// Light groups its samples tell apart (0: none, `with_groups` not called).
    pub fn group_count(&self) -> usize {
        self.groups.as_ref().map_or(0, |g| g.labels.count)
    }

    /// Add the shadowed light `light` of cut entry `node` (a near patch when `leaf`) to its
    /// group, or a far group's to its members' groups by their power.
    pub(super) fn split_entry(&self, split: &mut Split, node: u32, leaf: bool, light: Rgb) {
        let Some(g) = &self.groups else {
            return;
        };
        let nd = &self.nodes[node as usize];
        if leaf {
            let e = self.order[nd.start as usize];
            if let Some(s) = split.lux.get_mut(g.emitter[e as usize] as usize) {
                *s += light;
            }
            return;
        }
        let count = g.labels.count;
        let shares = &g.node_share[node as usize * count..(node as usize + 1) * count];
        for (s, share) in split.lux.iter_mut().zip(shares) {
            *s += light * *share;
        }
    }

    /// Add punctual light `i`'s shadowed light to its group.
    pub(super) fn split_light(&self, split: &mut Split, i: usize, light: Rgb) {
        if let Some(g) = &self.groups {
            if let Some(s) = split.lux.get_mut(g.labels.light[i] as usize) {
                *s += light;
            }
        }
    }

    /// Add the sky's light to the daylight group.
    pub(super) fn split_sky(&self, split: &mut Split, light: Rgb) {
        if let Some(d) = self.groups.as_ref().and_then(|g| g.labels.daylight) {
            if let Some(s) = split.lux.get_mut(d as usize) {
                *s += light;
            }
        }
    }
}
