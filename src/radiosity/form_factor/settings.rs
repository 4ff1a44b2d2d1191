//! What the form factors trade time for accuracy by.

/// Settings that trade time for accuracy.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct FormFactorSettings {
    /// Cosine-distributed rays cast from each element.
    pub rays_per_element: u32,
    /// A cluster links to what is further than its radius over this share (the refinement
    /// oracle of `radiosity::hierarchy`): smaller is finer, 0 links element to element only.
    pub link_share: f64,
    /// Seed of every sample sequence.
    pub seed: u64,
}
