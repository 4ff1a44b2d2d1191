//! Hierarchical radiosity's clusters and the transport operator over them.
//!
//! Light between two regions far apart, against their sizes, varies little across either of
//! them: one link between the two regions carries it as well as a link between every pair of
//! their elements (Hanrahan, Salzman and Aupperle 1991, "A rapid hierarchical radiosity
//! algorithm"). Above the elements (the leaves) sits a binary tree of clusters (Smits, Arvo
//! and Greenberg 1994, "A clustering algorithm for radiosity in complex environments"), so that
//! a group of small elements, a table top split into a hundred pieces or a wall split along
//! every contact, links to what is far from it with one link.
//!
//! Each cluster holds elements that face about the same way (`NORMAL_CONE`) and lie together
//! (a Morton-ordered bounding-volume tree within each of the `NORMAL_CELLS` cells of the sphere
//! of directions). Irradiance depends on a receiver's orientation, and a cluster of parts that
//! face apart (a chair) has no one irradiance to share: such parts are not clustered together.
//!
//! The operator (`Transport`) stores links between nodes at any level, `G_pq` per square metre
//! of receiver and of source, and a scale `s_l` per leaf (`form_factor`'s balancing). Applied to
//! leaf radiances `x` it is
//!
//! `(F x)_l = s_l sum_{p ancestor of l, or l} sum_q G_pq P_q`, `P_q = sum_{h leaf under q} s_h A_h x_h`:
//!
//! a pull (the sources' flux summed up the tree), one product with the links, and a push
//! (each receiver's gathered light summed down to its leaves). With `G` symmetric, reciprocity
//! `A_l F_lh = A_h F_hl` holds for every pair of leaves, whatever the levels of their links.

use crate::math::DVec3;
use crate::radiosity::mesh::{Mesh, NONE};
use rayon::prelude::*;
use sprs::CsMatI;
use std::ops::{Add, Mul};

/// Cells per cube face edge in the binning of normals: elements in different cells are never
/// clustered (a cell spans about 90 / 6 = 15 degrees).
pub const NORMAL_CELLS: u32 = 6;

/// A cluster whose elements' normals stray further than this from their mean (cosine) does not
/// receive as one: its parts do not share an irradiance.
pub const NORMAL_CONE: f64 = 0.94; // cos 20 degrees

/// The cluster tree over a mesh's elements. Nodes `0..leaves` are the elements; clusters
/// follow, each after its parent (so a pass in descending order sums up the tree and one in
/// ascending order sums down it).
#[derive(Debug, Clone)]
pub struct Hierarchy {
    /// Elements (the first nodes).
    pub leaves: usize,
    /// Per node, its cluster (`NONE` for a root).
    pub parent: Vec<u32>,
    /// Each node's area, m2.
    pub area_m2: Vec<f64>,
    /// Centre and radius of the box around the node's elements, m.
    pub center: Vec<DVec3>,
    /// Each node's bounding radius, metres.
    pub radius: Vec<f64>,
    /// The node's elements face the same way within `NORMAL_CONE`.
    pub coherent: Vec<bool>,
    /// Per leaf, its place in the tree's order (normal cell, then Morton code): leaves near in
    /// it share most of their clusters.
    pub rank: Vec<u32>,
}

/// Each element's key, sorted: its cell of the sphere of normals, then the Morton code of its
/// centroid in the elements' bounds, then its index.
fn sorted_keys(mesh: &Mesh) -> Vec<(u32, u64, u32)> {
    let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
    for e in &mesh.elements {
        lo = lo.min(e.centroid);
        hi = hi.max(e.centroid);
    }
    let extent = (hi - lo).max(DVec3::splat(f64::MIN_POSITIVE));
    let mut keyed: Vec<(u32, u64, u32)> = mesh
        .elements
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let q = (e.centroid - lo) / extent * ((1u64 << 21) - 1) as f64;
            (normal_cell(e.normal), morton(q), i as u32)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed
}

/// Every node's parent (`NONE` for a root), elements first, then the clusters in creation
/// order (parents first), each a range of `keyed` within one normal cell: a range splits at
/// the first Morton bit its ends differ in (Karras 2012), or in the middle where the codes
/// are equal.
fn parents(keyed: &[(u32, u64, u32)]) -> Vec<u32> {
    let n = keyed.len();
    let mut parent = vec![NONE; n];
    let mut clusters = 0usize;
    let mut cluster_parent: Vec<u32> = Vec::new();
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n && keyed[end].0 == keyed[start].0 {
            end += 1;
        }
        let mut stack = vec![(start, end, NONE)];
        while let Some((a, b, up)) = stack.pop() {
            if b - a == 1 {
                parent[keyed[a].2 as usize] = up;
                continue;
            }
            let id = (n + clusters) as u32;
            clusters += 1;
            cluster_parent.push(up);
            let split = split_point(&keyed[a..b]) + a;
            stack.push((a, split, id));
            stack.push((split, b, id));
        }
        start = end;
    }
    parent.extend(cluster_parent);
    parent
}

impl Hierarchy {
    /// The tree over `mesh`'s elements.
    pub fn build(mesh: &Mesh) -> Hierarchy {
        let n = mesh.elements.len();
        let keyed = sorted_keys(mesh);
        let parent = parents(&keyed);
        let mut rank = vec![0u32; n];
        for (place, k) in keyed.iter().enumerate() {
            rank[k.2 as usize] = place as u32;
        }
        let total = parent.len();
        let mut area_m2 = vec![0.0; total];
        let mut normal = vec![DVec3::ZERO; total];
        let mut lo = vec![DVec3::splat(f64::MAX); total];
        let mut hi = vec![DVec3::splat(f64::MIN); total];
        for (i, e) in mesh.elements.iter().enumerate() {
            area_m2[i] = e.area_m2;
            normal[i] = e.normal * e.area_m2;
            for c in &e.corners {
                lo[i] = lo[i].min(*c);
                hi[i] = hi[i].max(*c);
            }
        }
        for node in upward(n, total) {
            let up = parent[node];
            if up != NONE {
                let up = up as usize;
                area_m2[up] += area_m2[node];
                normal[up] = normal[up] + normal[node];
                lo[up] = lo[up].min(lo[node]);
                hi[up] = hi[up].max(hi[node]);
            }
        }
        let mut center: Vec<DVec3> = (0..total).map(|k| (lo[k] + hi[k]) * 0.5).collect();
        let mut radius: Vec<f64> = (0..total).map(|k| (hi[k] - lo[k]).length() * 0.5).collect();
        // Leaves keep the element's own centroid and radius, as the form factors measure them.
        for (i, e) in mesh.elements.iter().enumerate() {
            center[i] = e.centroid;
            radius[i] = mesh.radius(i as u32);
        }
        let mean: Vec<DVec3> = normal.iter().map(|v| v.normalize_or_zero()).collect();
        let mut cone = vec![1.0f64; total];
        for (i, e) in mesh.elements.iter().enumerate() {
            let mut up = parent[i];
            while up != NONE {
                let c = &mut cone[up as usize];
                *c = c.min(e.normal.dot(mean[up as usize]));
                up = parent[up as usize];
            }
        }
        let coherent = cone.iter().map(|&c| c >= NORMAL_CONE).collect();
        Hierarchy {
            leaves: n,
            parent,
            area_m2,
            center,
            radius,
            coherent,
            rank,
        }
    }

    /// Every node, leaves and clusters.
    pub fn len(&self) -> usize {
        self.parent.len()
    }

    /// Whether there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.parent.is_empty()
    }

    /// Every node in an order that visits each before its cluster: the leaves, then the
    /// clusters from the last (clusters follow their parents).
    pub fn upward(&self) -> impl Iterator<Item = usize> {
        upward(self.leaves, self.len())
    }

    /// Every leaf's clusters from its root down to it, flat (the refinement follows them for
    /// every pair of elements, so they are walked once here, not once per pair).
    pub fn chains(&self) -> Chains {
        let mut start = Vec::with_capacity(self.leaves + 1);
        let mut nodes = Vec::new();
        start.push(0u32);
        for l in 0..self.leaves as u32 {
            let from = nodes.len();
            nodes.extend(self.ancestors(l));
            nodes[from..].reverse();
            start.push(nodes.len() as u32);
        }
        Chains { start, nodes }
    }

    /// `node` and its clusters up to the root.
    pub fn ancestors(&self, node: u32) -> impl Iterator<Item = u32> + '_ {
        std::iter::successors(Some(node), |&k| {
            let up = self.parent[k as usize];
            (up != NONE).then_some(up)
        })
    }
}

fn upward(leaves: usize, total: usize) -> impl Iterator<Item = usize> {
    (0..leaves).chain((leaves..total).rev())
}

/// Each leaf's chain of clusters, root first (`Hierarchy::chains`).
pub struct Chains {
    start: Vec<u32>,
    nodes: Vec<u32>,
}

impl Chains {
    /// Leaf `leaf`'s root, its clusters down, and the leaf itself last.
    #[inline]
    pub fn of(&self, leaf: u32) -> &[u32] {
        let l = leaf as usize;
        &self.nodes[self.start[l] as usize..self.start[l + 1] as usize]
    }
}

/// The cell of the sphere of directions a normal falls in: a cube face and a cell of it.
fn normal_cell(n: DVec3) -> u32 {
    let a = n.abs();
    let (face, u, v) = if a.x >= a.y && a.x >= a.z {
        (if n.x > 0.0 { 0 } else { 1 }, n.y / a.x, n.z / a.x)
    } else if a.y >= a.z {
        (if n.y > 0.0 { 2 } else { 3 }, n.x / a.y, n.z / a.y)
    } else {
        (
            if n.z > 0.0 { 4 } else { 5 },
            n.x / a.z.max(f64::MIN_POSITIVE),
            n.y / a.z.max(f64::MIN_POSITIVE),
        )
    };
    let cell = |t: f64| (((t + 1.0) * 0.5 * NORMAL_CELLS as f64) as u32).min(NORMAL_CELLS - 1);
    (face * NORMAL_CELLS + cell(u)) * NORMAL_CELLS + cell(v)
}

/// Interleave the low 21 bits of each coordinate.
fn morton(q: DVec3) -> u64 {
    fn spread(x: u64) -> u64 {
        let mut x = x & 0x1F_FFFF;
        x = (x | x << 32) & 0x1F_0000_0000_FFFF;
        x = (x | x << 16) & 0x1F_0000_FF00_00FF;
        x = (x | x << 8) & 0x100F_00F0_0F00_F00F;
        x = (x | x << 4) & 0x10C3_0C30_C30C_30C3;
        (x | x << 2) & 0x1249_2492_4924_9249
    }
    spread(q.x as u64) | spread(q.y as u64) << 1 | spread(q.z as u64) << 2
}

/// Where to split a sorted run of codes (length 2 or more): after the last code that shares the
/// first code's highest bit that differs between the two ends.
fn split_point(run: &[(u32, u64, u32)]) -> usize {
    let (first, last) = (run[0].1, run[run.len() - 1].1);
    if first == last {
        return run.len() / 2;
    }
    let bit = 63 - (first ^ last).leading_zeros();
    let mask = !0u64 << bit;
    let prefix = first & mask;
    // The first code whose bits from `bit` up differ from the first's.
    run.partition_point(|c| c.1 & mask == prefix)
        .clamp(1, run.len() - 1)
}

/// The transport operator `F` over the cluster tree (see the module's documentation).
#[derive(Debug, Clone)]
pub struct Transport {
    /// The cluster tree the links are between.
    pub hierarchy: Hierarchy,
    /// `G_pq`, 1/m2 per m2: rows and columns over every node, symmetric.
    pub links: CsMatI<f32, u32>,
    /// Per leaf, the balancing scale `s_l`.
    pub scale: Vec<f32>,
}

impl Transport {
    /// Leaves (elements).
    pub fn len(&self) -> usize {
        self.hierarchy.leaves
    }

    /// Whether there are no elements.
    pub fn is_empty(&self) -> bool {
        self.hierarchy.leaves == 0
    }

    /// Stored links (each pair of nodes counts twice, once per direction).
    pub fn links(&self) -> u64 {
        self.links.nnz() as u64
    }

    /// Bytes the operator holds: its links (column and value, 8 bytes each), their row
    /// pointers, the tree's arrays per node and the leaves' scales. What the solve keeps, unlike
    /// the peak of building it.
    pub fn held_bytes(&self) -> u64 {
        let h = &self.hierarchy;
        let per_node = std::mem::size_of::<u32>() // parent
            + std::mem::size_of::<f64>() * 2 // area, radius
            + std::mem::size_of::<DVec3>() // centre
            + std::mem::size_of::<bool>(); // coherent
        let links = self.links.nnz() * (std::mem::size_of::<u32>() + std::mem::size_of::<f32>());
        let rows = (self.links.rows() + 1) * std::mem::size_of::<u32>();
        let leaves = h.leaves * (std::mem::size_of::<u32>() + std::mem::size_of::<f32>()); // rank, scale
        (links + rows + h.len() * per_node + leaves) as u64
    }

    /// `P_q` at every node: `s_h A_h x_h` summed up the tree.
    pub fn pull<T>(&self, x: &[T]) -> Vec<T>
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T> + Send + Sync,
    {
        let h = &self.hierarchy;
        let mut p = vec![T::default(); h.len()];
        for (l, v) in x.iter().enumerate() {
            p[l] = *v * (self.scale[l] as f64 * h.area_m2[l]);
        }
        for node in h.upward() {
            let up = h.parent[node];
            if up != NONE {
                p[up as usize] = p[up as usize] + p[node];
            }
        }
        p
    }

    /// `sum_q G_pq P_q` for node `p`.
    #[inline]
    pub fn gather<T>(&self, p: usize, pulled: &[T]) -> T
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T>,
    {
        let row = self.links.outer_view(p).expect("row in range");
        let mut sum = T::default();
        for (&q, &g) in row.indices().iter().zip(row.data()) {
            sum = sum + pulled[q as usize] * g as f64;
        }
        sum
    }

    /// Leaf `l`'s own row with the leaves' current values `x` (Gauss-Seidel) and the clusters'
    /// `pulled` values: `sum_q G_lq P_q`.
    #[inline]
    pub fn gather_current<T>(&self, l: usize, x: &[T], pulled: &[T]) -> T
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T>,
    {
        let n = self.hierarchy.leaves;
        let row = self.links.outer_view(l).expect("row in range");
        let mut sum = T::default();
        for (&q, &g) in row.indices().iter().zip(row.data()) {
            let q = q as usize;
            let value = if q < n {
                x[q] * (self.scale[q] as f64 * self.hierarchy.area_m2[q])
            } else {
                pulled[q]
            };
            sum = sum + value * g as f64;
        }
        sum
    }

    /// Per-node values summed down the tree to the leaves: each leaf gets its own and every
    /// cluster's above it (the push of hierarchical radiosity).
    pub fn push<T>(&self, mut node: Vec<T>) -> Vec<T>
    where
        T: Copy + Add<Output = T>,
    {
        let h = &self.hierarchy;
        let n = h.leaves;
        // Clusters come after their parents: one ascending pass sums down among them.
        for c in n..h.len() {
            let up = h.parent[c];
            if up != NONE {
                node[c] = node[c] + node[up as usize];
            }
        }
        for l in 0..n {
            let up = h.parent[l];
            if up != NONE {
                node[l] = node[l] + node[up as usize];
            }
        }
        node.truncate(n);
        node
    }

    /// What each leaf inherits from its clusters' links: `sum_{p cluster above l} sum_q G_pq P_q`
    /// (without the leaf's own row and its scale).
    pub fn inherited<T>(&self, pulled: &[T]) -> Vec<T>
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T> + Send + Sync,
    {
        let h = &self.hierarchy;
        let n = h.leaves;
        let node: Vec<T> = (0..h.len())
            .into_par_iter()
            .map(|p| {
                if p < n {
                    T::default()
                } else {
                    self.gather(p, pulled)
                }
            })
            .collect();
        self.push(node)
    }

    /// `F x` for leaf values `x`.
    pub fn apply<T>(&self, x: &[T]) -> Vec<T>
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T> + Send + Sync,
    {
        let pulled = self.pull(x);
        let inherited = self.inherited(&pulled);
        inherited
            .into_par_iter()
            .enumerate()
            .map(|(l, above)| (above + self.gather(l, &pulled)) * self.scale[l] as f64)
            .collect()
    }

    /// `pull` of `columns` interleaved columns (`x[l * columns + m]`) into `pulled`, one row of
    /// `columns` per node.
    pub fn pull_columns(&self, x: &[f32], columns: usize, pulled: &mut [f32]) {
        let h = &self.hierarchy;
        let n = h.leaves;
        for l in 0..n {
            let w = (self.scale[l] as f64 * h.area_m2[l]) as f32;
            for m in 0..columns {
                pulled[l * columns + m] = w * x[l * columns + m];
            }
        }
        pulled[n * columns..].iter_mut().for_each(|v| *v = 0.0);
        for node in h.upward() {
            let up = h.parent[node];
            if up != NONE {
                // A leaf's cluster comes after it, a cluster's before it.
                let up = up as usize * columns;
                for m in 0..columns {
                    let v = pulled[node * columns + m];
                    pulled[up + m] += v;
                }
            }
        }
    }

    /// The clusters' rows over `pulled` (`pull_columns`), summed down the tree: row `c` of
    /// `down` is what cluster `leaves + c` and every cluster above it gather.
    pub fn cluster_rows_down(&self, pulled: &[f32], columns: usize, down: &mut [f32]) {
        let h = &self.hierarchy;
        let n = h.leaves;
        down.par_chunks_mut(columns)
            .enumerate()
            .for_each(|(c, out)| {
                out.iter_mut().for_each(|v| *v = 0.0);
                let row = self.links.outer_view(n + c).expect("row");
                for (&q, &g) in row.indices().iter().zip(row.data()) {
                    let q = q as usize * columns;
                    for (o, v) in out.iter_mut().zip(&pulled[q..q + columns]) {
                        *o += g * v;
                    }
                }
            });
        for c in 0..h.len() - n {
            let up = h.parent[n + c];
            if up != NONE {
                let (lo, hi) = down.split_at_mut(c * columns);
                let up = (up as usize - n) * columns;
                for m in 0..columns {
                    hi[m] += lo[up + m];
                }
            }
        }
    }

    /// `F x` for `columns` interleaved columns of leaf values (`x[l * columns + m]`), in `f32`.
    pub fn apply_columns(&self, x: &[f32], columns: usize) -> Vec<f32> {
        let h = &self.hierarchy;
        let n = h.leaves;
        let mut pulled = vec![0.0f32; h.len() * columns];
        self.pull_columns(x, columns, &mut pulled);
        let mut down = vec![0.0f32; (h.len() - n) * columns];
        self.cluster_rows_down(&pulled, columns, &mut down);
        let mut y = vec![0.0f32; n * columns];
        y.par_chunks_mut(columns).enumerate().for_each(|(l, out)| {
            let up = h.parent[l];
            if up != NONE {
                let up = (up as usize - n) * columns;
                out.copy_from_slice(&down[up..up + columns]);
            }
            let row = self.links.outer_view(l).expect("row in range");
            for (&q, &g) in row.indices().iter().zip(row.data()) {
                let q = q as usize * columns;
                for (o, v) in out.iter_mut().zip(&pulled[q..q + columns]) {
                    *o += g * v;
                }
            }
            let s = self.scale[l];
            out.iter_mut().for_each(|v| *v *= s);
        });
        y
    }

    /// Each leaf's row sum `sum_h F_lh` (1 in a closed room).
    pub fn row_sums(&self) -> Vec<f64> {
        self.apply(&vec![1.0f64; self.len()])
    }

    /// The leaf-level matrix this operator equals, `F_lh` in `f32` (for tests and small
    /// scenes: it has up to `leaves^2` entries, one product per column).
    pub fn expand(&self) -> CsMatI<f32, u32> {
        let n = self.len();
        let mut tri = sprs::TriMatI::<f32, u32>::new((n, n));
        for h in 0..n {
            let mut unit = vec![0.0f64; n];
            unit[h] = 1.0;
            for (l, f) in self.apply(&unit).into_iter().enumerate() {
                if f != 0.0 {
                    tri.add_triplet(l, h, f as f32);
                }
            }
        }
        tri.to_csr()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_the_axes() {
        assert_eq!(morton(DVec3::new(1.0, 0.0, 0.0)), 0b001);
        assert_eq!(morton(DVec3::new(0.0, 1.0, 0.0)), 0b010);
        assert_eq!(morton(DVec3::new(0.0, 0.0, 1.0)), 0b100);
        assert_eq!(morton(DVec3::new(3.0, 0.0, 0.0)), 0b001_001);
        let top = ((1u64 << 21) - 1) as f64;
        assert_eq!(morton(DVec3::splat(top)), (1u64 << 63) - 1);
    }

    #[test]
    fn a_split_keeps_both_sides_non_empty_and_ordered() {
        let run =
            |codes: &[u64]| -> Vec<(u32, u64, u32)> { codes.iter().map(|&c| (0, c, 0)).collect() };
        // Codes 0b000, 0b001 | 0b100, 0b101: the highest differing bit (2) splits them 2 + 2.
        assert_eq!(split_point(&run(&[0, 1, 4, 5])), 2);
        // Equal codes: the middle.
        assert_eq!(split_point(&run(&[7, 7, 7])), 1);
        // One code apart from the rest at the top.
        assert_eq!(split_point(&run(&[1, 2, 3, 64])), 3);
    }

    #[test]
    fn normals_a_cell_apart_are_told_apart() {
        assert_ne!(normal_cell(DVec3::Y), normal_cell(-DVec3::Y));
        assert_ne!(normal_cell(DVec3::Y), normal_cell(DVec3::X));
        let tilted = DVec3::new(0.0, 1.0, 0.02).normalize();
        assert_eq!(normal_cell(DVec3::Y), normal_cell(tilted));
        // Every cell index is in range.
        for k in 0..1000 {
            let t = k as f64 * 0.37;
            let n = DVec3::new(t.sin() * t.cos(), t.cos(), (2.0 * t).sin()).normalize();
            assert!(normal_cell(n) < 6 * NORMAL_CELLS * NORMAL_CELLS);
        }
    }
}
