//! The sky of Tregenza (1987) in 145 patches: eight altitude bands of 12 degrees (30, 30, 24,
//! 24, 18, 12 and 6 patches, and the polar cap above 84 degrees), plus one more source for the
//! ground below the horizon. Model frame: +Y up, azimuth from -Z toward +X.

use crate::math::DVec3;
use std::f64::consts::PI;

/// Patches per altitude band of 12 degrees (Tregenza 1987), the last the polar cap above 84.
const BAND_COUNTS: [usize; 8] = [30, 30, 24, 24, 18, 12, 6, 1];
/// Sky patches; index `GROUND` is the ground.
pub const SKY_PATCHES: usize = 145;
/// Index of the ground among the sources.
pub const GROUND: usize = 145;
/// Sky patches and the ground.
pub const PATCHES: usize = 146;

/// One sky patch, in the model frame (+Y up, azimuth from -Z toward +X).
#[derive(Debug, Clone, Copy)]
pub struct Patch {
    /// Direction of the patch's centre (unit, model frame).
    pub centre: DVec3,
    /// `int cos Z d omega` over the patch, sr: its share of horizontal illuminance per cd/m2.
    pub cos_weight: f64,
}

fn band_of(altitude: f64) -> usize {
    ((altitude.to_degrees() / 12.0).floor().max(0.0) as usize).min(7)
}

/// Tregenza's 145 patches.
pub fn patches() -> Vec<Patch> {
    let mut out = Vec::with_capacity(SKY_PATCHES);
    for (b, &count) in BAND_COUNTS.iter().enumerate() {
        let lo = (12.0 * b as f64).to_radians();
        let hi = if b == 7 {
            PI / 2.0
        } else {
            (12.0 * (b + 1) as f64).to_radians()
        };
        let width = 2.0 * PI / count as f64;
        let centre_alt = if b == 7 { PI / 2.0 } else { 0.5 * (lo + hi) };
        for k in 0..count {
            let az = (k as f64 + 0.5) * width;
            out.push(Patch {
                centre: DVec3::new(
                    az.sin() * centre_alt.cos(),
                    centre_alt.sin(),
                    -az.cos() * centre_alt.cos(),
                ),
                cos_weight: width * (hi.sin().powi(2) - lo.sin().powi(2)) / 2.0,
            });
        }
    }
    out
}

/// The patch a unit direction looks into (model frame): `GROUND` below the horizon.
pub fn patch_of(d: DVec3) -> usize {
    if d.y <= 0.0 {
        return GROUND;
    }
    let band = band_of(d.y.clamp(0.0, 1.0).asin());
    let start: usize = BAND_COUNTS[..band].iter().sum();
    let count = BAND_COUNTS[band];
    let az = d.x.atan2(-d.z).rem_euclid(2.0 * PI);
    start + ((az / (2.0 * PI) * count as f64) as usize).min(count - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tregenza_patches_tile_the_dome() {
        let p = patches();
        assert_eq!(p.len(), SKY_PATCHES);
        // The cosine weights sum to pi (a uniform sky of 1 cd/m2 gives pi lux).
        let sum: f64 = p.iter().map(|q| q.cos_weight).sum();
        assert!((sum - PI).abs() < 1e-12, "{sum}");
        // Every centre falls in its own patch, and directions go where they belong.
        for (k, q) in p.iter().enumerate() {
            assert_eq!(patch_of(q.centre), k);
        }
        assert_eq!(patch_of(DVec3::new(0.0, -0.3, 1.0).normalize()), GROUND);
        assert_eq!(patch_of(DVec3::Y), 144);
        assert_eq!(patch_of(DVec3::new(0.0, 0.01, -1.0).normalize()), 0);
    }
}
