//! Patches and their adaptive elements.
//!
//! Every scene triangle gives one patch per side that takes part in lighting (a *face*): the
//! front, and the back too when its material is `doubleSided`. Each face is the root of a
//! quadtree of elements (4-to-1 midpoint subdivision); the leaves are the elements the solver
//! works on. Subdivision is uniform down to a base size, then adaptive where the light changes
//! fast (the pipeline marks elements with `refine`).
//!
//! Positions of subdivision points are computed from dyadic barycentric weights, so the same
//! point on an edge shared by two patches has bit-identical coordinates from either side; the
//! export uses that to close T-junctions.

use crate::math::{barycentric_point, triangle_area, triangle_normal, DVec2, DVec3, Rgb};
use crate::radiosity::scale::Scales;
use crate::scene::{Material, Scene};
use std::collections::HashMap;

/// Marks "none" in `u32` index fields.
pub const NONE: u32 = u32::MAX;

/// Which side of its triangle a face is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Side {
    /// The side the triangle's winding faces.
    Front,
    /// The other side (double-sided materials only).
    Back,
}

/// A patch: one lit side of one scene triangle.
#[derive(Debug, Clone)]
pub struct Face {
    /// The scene triangle it is a side of.
    pub triangle: u32,
    /// Which side: the front (the winding's) or the back.
    pub side: Side,
    /// Corners wound counter-clockwise seen from this side (the back reverses the triangle).
    pub corners: [DVec3; 3],
    /// Its normal on this side (unit).
    pub normal: DVec3,
    /// Its area, m2.
    pub area_m2: f64,
    /// Root node of this face's element quadtree.
    pub root: u32,
    /// Smoothing region: faces of one material joined across edges without a crease.
    pub region: u32,
    /// The length this side is meshed against, metres (`radiosity::scale`: the extent of what
    /// it sees).
    pub scale_m: f64,
}

/// A quadtree node. Children are four consecutive nodes.
#[derive(Debug, Clone)]
pub struct Node {
    /// The face it belongs to.
    pub face: u32,
    /// Barycentric `(u, v)` of the node's corners within its face.
    pub bary: [DVec2; 3],
    /// Its first child (four consecutive nodes), `NONE` for a leaf.
    pub first_child: u32,
    /// Index into [`Mesh::elements`] for a leaf, else `NONE`.
    pub element: u32,
    /// Subdivision level (0: the face's root).
    pub depth: u8,
}

/// A leaf of a face's quadtree: the unit of radiosity.
#[derive(Debug, Clone)]
pub struct Element {
    /// Its quadtree node.
    pub node: u32,
    /// Its face.
    pub face: u32,
    /// Corners, counter-clockwise from its face's side, metres.
    pub corners: [DVec3; 3],
    /// Its centroid, metres.
    pub centroid: DVec3,
    /// Its normal (unit).
    pub normal: DVec3,
    /// Its area, m2.
    pub area_m2: f64,
    /// Diffuse reflectance averaged over the element (texture included).
    pub reflectance: Rgb,
    /// Emitted luminance averaged over the element, cd/m2.
    pub emission: Rgb,
}

/// Steps of the grid `face_place` puts barycentric coordinates on: every quadtree corner,
/// edge midpoint and centroid down to depth 30 lies on it (denominators `3 * 2^d`), and it fits
/// a `u32`.
const PLACE_STEPS: f64 = 3.0 * (1u64 << 30) as f64;

/// Where a point of a face lies on it, as integers: its barycentric `(u, v)` on a grid of
/// `PLACE_STEPS`, rounded (the float error of a centroid, 1e-16, is far below a step, 3e-10).
/// The same point of two elements of one face gets one place; 8 bytes where a welded world
/// position took 24.
pub fn face_place(q: DVec2) -> [u32; 2] {
    let step = |t: f64| (t.clamp(0.0, 1.0) * PLACE_STEPS).round() as u32;
    [step(q.x), step(q.y)]
}

/// Mesh sizes for the base subdivision, as shares of each face's scale (`Face::scale_m`).
#[derive(Debug, Clone, Copy)]
pub struct MeshSettings {
    /// Longest element edge before adaptive refinement.
    pub max_edge_share: f64,
    /// No element's edge shorter than this (its area under half its square).
    pub min_edge_share: f64,
    /// Deepest subdivision level of any face.
    pub max_depth: u8,
    /// Edges whose faces' normals differ by more than this are creases, radians.
    pub crease_angle: f64,
}

/// All faces, quadtree nodes and elements of a scene.
#[derive(Debug, Clone)]
pub struct Mesh {
    /// Every face.
    pub faces: Vec<Face>,
    /// Every quadtree node.
    pub nodes: Vec<Node>,
    /// Every element, the unknowns of the solve.
    pub elements: Vec<Element>,
    /// Per scene triangle, its front and back face (`NONE` where that side does not take part).
    pub face_of_triangle: Vec<[u32; 2]>,
    /// Per scene triangle, the unit normal of its front (its winding's).
    pub triangle_normals: Vec<DVec3>,
    /// Smoothing regions.
    pub n_regions: u32,
    /// Grid for welding positions, metres.
    pub weld_m: f64,
    /// The welded edges (`Mesh::edge_key`) along contacts and shadow boundaries of the
    /// conforming split, which light may jump across: regions end at the ones that close, and
    /// the baked vertices on the two sides of every one stay apart (`radiosity::bake`).
    pub discontinuities: std::collections::HashSet<EdgeKey>,
    /// Per face, three per face in corner order: which side of the discontinuity lines through
    /// it the corner is on, as one label shared by every face of its region that reaches the
    /// corner without crossing one (`Mesh::side_of`).
    pub corner_sides: Vec<u32>,
}

/// An edge by its welded end points (`Mesh::weld_key`), the lesser first.
pub type EdgeKey = ([i64; 3], [i64; 3]);

/// Barycentric weights of the 7-point degree-3 triangle rule (Stroud T2:3-1): corners,
/// edge midpoints, centroid.
pub const SEVEN_POINT_WEIGHTS: [f64; 7] = [
    1.0 / 20.0,
    1.0 / 20.0,
    1.0 / 20.0,
    2.0 / 15.0,
    2.0 / 15.0,
    2.0 / 15.0,
    9.0 / 20.0,
];

impl Mesh {
    /// Build faces and the uniform base subdivision, each side of triangle `t` at the scale
    /// `scales.sides[t]`.
    // Long: faces and base elements built in one pass over the triangles' sides.
    pub fn build(
        scene: &Scene,
        settings: &MeshSettings,
        scales: &Scales,
        hidden: &[[bool; 2]],
        discontinuities: &[[DVec3; 2]],
    ) -> Mesh {
        let weld_m = 1e-7 * scales.stats.typical_m.max(f64::MIN_POSITIVE);
        let mut mesh = Mesh {
            faces: Vec::new(),
            nodes: Vec::new(),
            elements: Vec::new(),
            face_of_triangle: vec![[NONE, NONE]; scene.triangles.len()],
            triangle_normals: scene
                .triangles
                .iter()
                .map(|t| triangle_normal(t.positions[0], t.positions[1], t.positions[2]))
                .collect(),
            n_regions: 0,
            weld_m,
            discontinuities: Default::default(),
            corner_sides: Vec::new(),
        };
        for (t, tri) in scene.triangles.iter().enumerate() {
            let material = &scene.materials[tri.material.0 as usize];
            let p = tri.positions;
            let sides: &[Side] = if material.double_sided {
                &[Side::Front, Side::Back]
            } else {
                &[Side::Front]
            };
            for &side in sides {
                // A side no light reaches (under or inside other geometry) takes no part.
                if hidden.get(t).is_some_and(|h| h[side as usize]) {
                    continue;
                }
                let corners = match side {
                    Side::Front => p,
                    Side::Back => [p[0], p[2], p[1]],
                };
                let face = mesh.faces.len() as u32;
                mesh.nodes.push(Node {
                    face,
                    bary: [DVec2::ZERO, DVec2::X, DVec2::Y],
                    first_child: NONE,
                    element: NONE,
                    depth: 0,
                });
                mesh.faces.push(Face {
                    triangle: t as u32,
                    side,
                    corners,
                    normal: triangle_normal(corners[0], corners[1], corners[2]),
                    area_m2: triangle_area(corners[0], corners[1], corners[2]),
                    root: mesh.nodes.len() as u32 - 1,
                    region: NONE,
                    scale_m: scales.sides[t][side as usize],
                });
                mesh.face_of_triangle[t][side as usize] = face;
            }
        }
        // Base subdivision: split until the longest edge is short enough.
        let mut stack: Vec<u32> = mesh.faces.iter().map(|f| f.root).collect();
        while let Some(node) = stack.pop() {
            let corners = mesh.node_corners(node);
            let longest = (0..3)
                .map(|k| (corners[(k + 1) % 3] - corners[k]).length())
                .fold(0.0, f64::max);
            let area = triangle_area(corners[0], corners[1], corners[2]);
            let scale = mesh.faces[mesh.nodes[node as usize].face as usize].scale_m;
            if longest > settings.max_edge_share * scale
                && area / 4.0 >= min_area_m2(settings.min_edge_share, scale)
                && mesh.nodes[node as usize].depth < settings.max_depth
            {
                let first = mesh.split_node(node);
                stack.extend(first..first + 4);
            }
        }
        mesh.assign_regions(scene, settings.crease_angle, discontinuities);
        mesh.rebuild_elements(scene);
        mesh
    }

    /// World-space corners of a node.
    pub fn node_corners(&self, node: u32) -> [DVec3; 3] {
        let n = &self.nodes[node as usize];
        let face = &self.faces[n.face as usize];
        n.bary.map(|b| barycentric_point(&face.corners, b.x, b.y))
    }

    /// Split a leaf node in four; returns the first child's index.
    fn split_node(&mut self, node: u32) -> u32 {
        let n = self.nodes[node as usize].clone();
        let [a, b, c] = n.bary;
        let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
        let first = self.nodes.len() as u32;
        // Child order matches `locate`: corner a, corner b, corner c, centre.
        for bary in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [bc, ca, ab]] {
            self.nodes.push(Node {
                face: n.face,
                bary,
                first_child: NONE,
                element: NONE,
                depth: n.depth + 1,
            });
        }
        self.nodes[node as usize].first_child = first;
        first
    }

    /// Split the given elements in four each (adaptive refinement) and rebuild the element
    /// list. Element indices change.
    pub fn refine(&mut self, scene: &Scene, elements: &[u32]) {
        for &e in elements {
            let node = self.elements[e as usize].node;
            if self.nodes[node as usize].first_child == NONE {
                self.split_node(node);
            }
        }
        self.rebuild_elements(scene);
    }

    /// The leaf element of `face` containing the point at barycentric `(u, v)` of the face.
    pub fn locate(&self, face: u32, u: f64, v: f64) -> u32 {
        let mut node = self.faces[face as usize].root;
        // Barycentrics relative to the current node: (alpha, beta, gamma) for its corners.
        let (mut alpha, mut beta, mut gamma) = (1.0 - u - v, u, v);
        loop {
            let n = &self.nodes[node as usize];
            if n.first_child == NONE {
                return n.element;
            }
            // Children: [a, ab, ca], [ab, b, bc], [ca, bc, c], centre [bc, ca, ab].
            let (child, a2, b2, c2) = if alpha > 0.5 {
                (0, 2.0 * alpha - 1.0, 2.0 * beta, 2.0 * gamma)
            } else if beta > 0.5 {
                (1, 2.0 * alpha, 2.0 * beta - 1.0, 2.0 * gamma)
            } else if gamma > 0.5 {
                (2, 2.0 * alpha, 2.0 * beta, 2.0 * gamma - 1.0)
            } else {
                (3, 1.0 - 2.0 * alpha, 1.0 - 2.0 * beta, 1.0 - 2.0 * gamma)
            };
            node = n.first_child + child;
            alpha = a2;
            beta = b2;
            gamma = c2;
        }
    }

    /// Face hit by a ray whose direction had `cos` with the triangle's front normal: the front
    /// when the ray arrived against the normal. `NONE` when that side does not take part.
    #[inline]
    pub fn face_hit(&self, triangle: u32, direction_dot_normal: f64) -> u32 {
        let side = if direction_dot_normal < 0.0 { 0 } else { 1 };
        self.face_of_triangle[triangle as usize][side]
    }

    /// Face a ray travelling along `direction` meets on `triangle` (`NONE`: an unlit side).
    #[inline]
    pub fn face_seen(&self, triangle: u32, direction: DVec3) -> u32 {
        self.face_hit(
            triangle,
            direction.dot(self.triangle_normals[triangle as usize]),
        )
    }

    /// Element hit at Embree barycentrics `(u, v)` of `triangle` on `face`.
    #[inline]
    pub fn element_at_hit(&self, face: u32, u: f64, v: f64) -> u32 {
        match self.faces[face as usize].side {
            Side::Front => self.locate(face, u, v),
            // The back face lists corners (0, 2, 1).
            Side::Back => self.locate(face, v, u),
        }
    }

    /// Quantised position key for welding.
    #[inline]
    pub fn weld_key(&self, p: DVec3) -> [i64; 3] {
        (p / self.weld_m).round().as_i64vec3().to_array()
    }

    /// The edge `a`-`b` by its welded ends, whichever way it runs.
    pub fn edge_key(&self, a: DVec3, b: DVec3) -> EdgeKey {
        let (a, b) = (self.weld_key(a), self.weld_key(b));
        if a < b {
            (a, b)
        } else {
            (b, a)
        }
    }

    /// Join faces that share an edge, carry the same material and meet without a crease or a
    /// discontinuity (a contact or shadow line of the conforming split).
    /// Normals are compared regardless of the side labels, so inconsistent winding in the
    /// input does not split a smooth surface.
    // Long: one flood fill over welded edges whose stack, labels and normals share the loop.
    fn assign_regions(&mut self, scene: &Scene, crease_angle: f64, discontinuities: &[[DVec3; 2]]) {
        let apart: std::collections::HashSet<EdgeKey> = discontinuities
            .iter()
            .map(|&[a, b]| self.edge_key(a, b))
            .collect();
        let n = self.faces.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        // The faces' corners joined where two faces of a region meet across an edge that is no
        // discontinuity: a corner's root is its side (`corner_sides`).
        let mut corners: Vec<u32> = (0..3 * n as u32).collect();
        let cos_crease = crease_angle.cos();
        let mut edges: HashMap<EdgeKey, Vec<u32>> = HashMap::new();
        for (f, face) in self.faces.iter().enumerate() {
            for k in 0..3 {
                let key = self.edge_key(face.corners[k], face.corners[(k + 1) % 3]);
                edges.entry(key).or_default().push(f as u32);
            }
        }
        for (key, faces) in &edges {
            if apart.contains(key) {
                continue;
            }
            for i in 0..faces.len() {
                for j in i + 1..faces.len() {
                    let (fi, fj) = (
                        &self.faces[faces[i] as usize],
                        &self.faces[faces[j] as usize],
                    );
                    if fi.triangle == fj.triangle {
                        continue;
                    }
                    let same_material = scene.triangles[fi.triangle as usize].material
                        == scene.triangles[fj.triangle as usize].material;
                    if fi.normal.dot(fj.normal) >= cos_crease && same_material {
                        let (a, b) = (find(&mut parent, faces[i]), find(&mut parent, faces[j]));
                        if a != b {
                            parent[a as usize] = b;
                        }
                        for ci in 0..3 {
                            let at = self.weld_key(fi.corners[ci]);
                            if at != key.0 && at != key.1 {
                                continue;
                            }
                            for cj in (0..3).filter(|&c| self.weld_key(fj.corners[c]) == at) {
                                let a = find(&mut corners, 3 * faces[i] + ci as u32);
                                let b = find(&mut corners, 3 * faces[j] + cj as u32);
                                if a != b {
                                    corners[a as usize] = b;
                                }
                            }
                        }
                    }
                }
            }
        }
        let mut region_of_root: HashMap<u32, u32> = HashMap::new();
        for f in 0..n {
            let root = find(&mut parent, f as u32);
            let next = region_of_root.len() as u32;
            let region = *region_of_root.entry(root).or_insert(next);
            self.faces[f].region = region;
        }
        self.n_regions = region_of_root.len() as u32;
        self.discontinuities = apart;
        self.corner_sides = (0..3 * n as u32).map(|c| find(&mut corners, c)).collect();
    }

    /// The side label of the point at barycentric `q` of face `f` (in `[0, 3 F)` for a point on
    /// a face corner or on an edge that is no discontinuity, `3 F + f` otherwise): two element
    /// corners of one region at one place are one baked vertex when their labels agree, so that
    /// values never average across a contact or shadow line, whether or not it closes a region.
    /// Quadtree places are dyadic fractions of the face, exact in binary: the tests below are
    /// exact.
    pub fn side_of(&self, f: u32, q: DVec2) -> u32 {
        let own = 3 * self.faces.len() as u32 + f;
        let face = &self.faces[f as usize];
        let corner = match (q.x, q.y) {
            (u, v) if u == 0.0 && v == 0.0 => Some(0),
            (u, v) if u == 1.0 && v == 0.0 => Some(1),
            (u, v) if u == 0.0 && v == 1.0 => Some(2),
            _ => None,
        };
        if let Some(k) = corner {
            return self
                .corner_sides
                .get(3 * f as usize + k)
                .copied()
                .unwrap_or(own);
        }
        let edge = if q.y == 0.0 {
            0
        } else if q.x + q.y == 1.0 {
            1
        } else if q.x == 0.0 {
            2
        } else {
            return own;
        };
        let (a, b) = (face.corners[edge], face.corners[(edge + 1) % 3]);
        if self.discontinuities.contains(&self.edge_key(a, b)) {
            return own;
        }
        // Both faces across the edge were joined at its ends: the lesser end names the side.
        let lesser = if self.weld_key(a) < self.weld_key(b) {
            edge
        } else {
            (edge + 1) % 3
        };
        self.corner_sides
            .get(3 * f as usize + lesser)
            .copied()
            .unwrap_or(own)
    }

    /// Recollect the leaves into `elements`, with their geometry and averaged material.
    fn rebuild_elements(&mut self, scene: &Scene) {
        let mut elements = Vec::with_capacity(self.elements.len().max(self.faces.len()));
        let mut stack = Vec::new();
        for f in 0..self.faces.len() {
            stack.push(self.faces[f].root);
            while let Some(node) = stack.pop() {
                let first = self.nodes[node as usize].first_child;
                if first != NONE {
                    stack.extend((first..first + 4).rev());
                    continue;
                }
                let corners = self.node_corners(node);
                let face = &self.faces[f];
                let tri = &scene.triangles[face.triangle as usize];
                let material = &scene.materials[tri.material.0 as usize];
                let bary = self.nodes[node as usize].bary;
                let (reflectance, emission) =
                    element_material(scene, material, tri, face.side, &bary);
                self.nodes[node as usize].element = elements.len() as u32;
                elements.push(Element {
                    node,
                    face: f as u32,
                    corners,
                    centroid: (corners[0] + corners[1] + corners[2]) / 3.0,
                    normal: face.normal,
                    area_m2: triangle_area(corners[0], corners[1], corners[2]),
                    reflectance,
                    emission,
                });
            }
        }
        for node in &mut self.nodes {
            if node.first_child != NONE {
                node.element = NONE;
            }
        }
        self.elements = elements;
    }

    /// The 7 sample points of an element (corners, edge midpoints 01, 12, 20, centroid), each
    /// with its exact place on the element's face (`face_place`).
    pub fn seven_points(&self, element: u32) -> [(DVec3, [u32; 2]); 7] {
        let e = &self.elements[element as usize];
        let face = &self.faces[e.face as usize];
        let pts = crate::math::seven_points(&self.nodes[e.node as usize].bary);
        pts.map(|q| (barycentric_point(&face.corners, q.x, q.y), face_place(q)))
    }

    /// Radius of the element's bounding sphere about its centroid, metres.
    pub fn radius(&self, element: u32) -> f64 {
        let e = &self.elements[element as usize];
        e.corners
            .iter()
            .map(|c| (*c - e.centroid).length())
            .fold(0.0, f64::max)
    }

    /// Depth of an element in its face's quadtree.
    pub fn depth(&self, element: u32) -> u8 {
        self.nodes[self.elements[element as usize].node as usize].depth
    }

    /// Total area of all elements, m2.
    pub fn total_area_m2(&self) -> f64 {
        self.elements.iter().map(|e| e.area_m2).sum()
    }

    /// Per face, whether its material is glazing (faces do not change with refinement).
    pub fn glazing_faces(&self, scene: &Scene) -> Vec<bool> {
        self.faces
            .iter()
            .map(|f| scene.material_of(f.triangle as usize).transmission > 0.0)
            .collect()
    }
}

/// Reflectance and emission of an element: the material's factors times its textures averaged
/// at the element's 7 sample points (texture coordinates interpolated from the triangle).
fn element_material(
    scene: &Scene,
    material: &Material,
    tri: &crate::scene::Triangle,
    side: Side,
    bary: &[DVec2; 3],
) -> (Rgb, Rgb) {
    let average = |texture: Option<crate::scene::TextureRef>| -> Option<Rgb> {
        let t = texture?;
        let uvs = tri.uvs.get(t.tex_coord as usize)?;
        let image = scene.textures.get(t.texture)?;
        let pts = crate::math::seven_points(bary);
        let mut sum = Rgb::ZERO;
        for (q, w) in pts.iter().zip(SEVEN_POINT_WEIGHTS) {
            // Face barycentrics back to the triangle's own corner order.
            let (u, v) = match side {
                Side::Front => (q.x, q.y),
                Side::Back => (q.y, q.x),
            };
            let uv = uvs[0] * (1.0 - u - v) + uvs[1] * u + uvs[2] * v;
            sum += image.sample(uv) * w;
        }
        Some(sum)
    };
    let mut reflectance = material.reflectance;
    if let Some(t) = average(material.reflectance_texture) {
        reflectance *= t;
    }
    // A channel that reaches 1 would create light: it becomes the import's ceiling, 0.99 (as
    // a factor of 1 does there, with a warning). Values below 1 are kept as given, so that a
    // deliberate 0.999 (an integrating sphere's coating) is simulated, not silently lowered.
    reflectance = Rgb::new(
        clamp_reflectance(reflectance.x),
        clamp_reflectance(reflectance.y),
        clamp_reflectance(reflectance.z),
    );
    // Glazing returns the Fresnel reflection of the light that reaches it, as diffuse light
    // (its transmitted share leaves the scene; see daylight::glazing and radiosity::energy).
    if material.transmission > 0.0 {
        reflectance += Rgb::splat(material.glazing().diffuse_reflectance());
    }
    let mut emission = material.emission;
    if let Some(t) = average(material.emission_texture) {
        emission *= t;
    }
    (reflectance, emission)
}

/// The smallest element's area at `scale`: half the square of its shortest edge.
pub fn min_area_m2(min_edge_share: f64, scale_m: f64) -> f64 {
    0.5 * (min_edge_share * scale_m).powi(2)
}

fn clamp_reflectance(r: f64) -> f64 {
    if r >= 1.0 {
        crate::scene::MAX_REFLECTANCE
    } else {
        r.max(0.0)
    }
}
