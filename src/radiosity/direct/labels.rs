//! What the direct light is told apart by (`split`): each source's light group, and where a
//! sample's shares go.

use crate::math::Rgb;

/// Which light group each source belongs to (`radiosity::groups::LightGroup`, by index).
#[derive(Debug, Clone)]
pub struct GroupLabels {
    /// Groups.
    pub count: usize,
    /// Per `DirectLight::lights`, its group.
    pub light: Vec<u16>,
    /// Per mesh face, the group its emission belongs to (`u16::MAX`: it emits in none).
    pub face: Vec<u16>,
    /// The group the sky and ground belong to.
    pub daylight: Option<u16>,
}

/// The labels as the emitter tree reads them.
#[derive(Debug)]
pub(super) struct GroupSplit {
    pub(super) labels: GroupLabels,
    /// Per emitter, its group.
    pub(super) emitter: Vec<u16>,
    /// Per tree node and group (`count` a node), the share of the node's power, per channel.
    pub(super) node_share: Vec<Rgb>,
}

/// Where a sample's light is told apart by group.
pub struct Split<'a> {
    /// Per group, shadowed light, lux per channel (added to).
    pub lux: &'a mut [Rgb],
    /// Count the sky and the sun: false on a pane, which keeps only the light of inside
    /// sources (`refine::sample_point`).
    pub outside: bool,
}
