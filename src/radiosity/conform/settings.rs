//! What the conforming split is asked to do, and what it did.

/// What the conforming split did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ConformStats {
    /// Gaps below this are contacts, metres.
    pub tolerance_m: f64,
    /// Contact segments found on receivers (both ways for a mutual contact).
    pub contact_segments: usize,
    /// Hard shadow boundaries of point-like lights put into the mesh.
    pub shadow_segments: usize,
    /// Input triangles split, and the triangles they became.
    pub triangles_split: usize,
    /// Pieces they became.
    pub pieces: usize,
    /// Triangles whose split failed (degenerate input): kept whole.
    pub failures: usize,
    /// Triangle sides left out of the mesh because no light reaches them.
    pub hidden_sides: usize,
}

/// When a contact splits a triangle.
#[derive(Debug, Clone, Copy)]
pub struct ConformSettings {
    /// Gaps narrower than this are contacts, metres.
    pub tolerance_m: f64,
    /// Only triangles with an edge longer than this are split: a smaller one is about one
    /// element anyway, and its straddling error as small as it is.
    pub min_receiver_edge_m: f64,
    /// Contact segments shorter than this are ignored (a leg's tip on a floor), metres.
    pub min_segment_m: f64,
    /// Spacing of the points put inside a split triangle so that its pieces are compact (the
    /// base element size), metres.
    pub grid_spacing_m: f64,
}
