//! Glazing: how much light a pane of clear glass lets through at each angle of incidence.
//!
//! A transmissive surface (`KHR_materials_transmission`) is taken as one pane: two parallel
//! air-glass interfaces with the multiple reflections between them summed, per polarisation,
//! from the Fresnel equations (Born and Wolf 1999, sec. 1.5; the sum `T = (1 - R) / (1 + R)`
//! for a non-absorbing slab, e.g. Hecht, *Optics*, sec. 4.6). Absorption in the glass is not
//! modelled from first principles: a stated normal transmittance scales the angular curve
//! instead, `tau(theta) = tau_n T(theta) / T(0)`, the usual treatment of clear glazing
//! (CIE 171:2006 5.10 uses the same idea).

/// Unpolarised Fresnel reflectance of a dielectric interface, from the incident cosine and
/// the relative index `eta = n_incident / n_transmitted` (Born and Wolf). 1 past the critical
/// angle.
pub fn fresnel_dielectric(cos_incident: f64, eta: f64) -> f64 {
    let (rs, rp) = fresnel_polarised(cos_incident, eta);
    0.5 * (rs + rp)
}

/// Fresnel reflectances `(R_s, R_p)` of the two polarisations.
fn fresnel_polarised(cos_incident: f64, eta: f64) -> (f64, f64) {
    let cos_i = cos_incident.clamp(0.0, 1.0);
    let sin_t2 = eta * eta * (1.0 - cos_i * cos_i);
    if sin_t2 >= 1.0 {
        return (1.0, 1.0);
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (rs * rs, rp * rp)
}

/// Transmittance of a non-absorbing pane of index `ior` in air at incident cosine `cos`:
/// each polarisation passes `(1 - R) / (1 + R)` after all inter-reflections, and unpolarised
/// light the mean of the two.
pub fn pane_transmittance(cos: f64, ior: f64) -> f64 {
    let (rs, rp) = fresnel_polarised(cos.abs(), 1.0 / ior.max(1.0));
    0.5 * ((1.0 - rs) / (1.0 + rs) + (1.0 - rp) / (1.0 + rp))
}

/// A glazing material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Glazing {
    /// `KHR_materials_transmission` factor: the share of light that is transmitted rather than
    /// diffused, before the Fresnel losses.
    pub factor: f64,
    /// Refractive index of the glass.
    pub ior: f64,
    /// A stated normal transmittance (from a datasheet), replacing `factor x T(0)`.
    pub normal_transmittance: Option<f64>,
}

impl Glazing {
    /// Transmittance at incident cosine `cos` (either side).
    pub fn transmittance(&self, cos: f64) -> f64 {
        let t = pane_transmittance(cos, self.ior);
        match self.normal_transmittance {
            Some(tau_n) => tau_n * t / pane_transmittance(1.0, self.ior),
            None => self.factor * t,
        }
    }

    /// Normal transmittance.
    pub fn normal(&self) -> f64 {
        self.transmittance(1.0)
    }

    /// Share of diffuse (cosine-distributed) light that the pane passes:
    /// `2 int_0^1 tau(mu) mu d mu`.
    pub fn diffuse_transmittance(&self) -> f64 {
        hemispherical(|mu| self.transmittance(mu))
    }

    /// Share of diffuse light the pane reflects, from the Fresnel equations of the clear pane
    /// (`factor` of it: the transmissive share of the material).
    pub fn diffuse_reflectance(&self) -> f64 {
        self.factor.clamp(0.0, 1.0) * hemispherical(|mu| 1.0 - pane_transmittance(mu, self.ior))
    }
}

/// `2 int_0^1 f(mu) mu d mu` by the midpoint rule: the cosine-weighted hemispherical mean.
fn hemispherical(f: impl Fn(f64) -> f64) -> f64 {
    let steps = 512;
    (0..steps)
        .map(|k| {
            let mu = (k as f64 + 0.5) / steps as f64;
            f(mu) * mu
        })
        .sum::<f64>()
        * 2.0
        / steps as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_at_normal_incidence_and_past_the_critical_angle() {
        // ((n - 1) / (n + 1))^2 = 0.04 for n = 1.5.
        assert!((fresnel_dielectric(1.0, 1.0 / 1.5) - 0.04).abs() < 1e-12);
        let cos = (1.0f64 - (1.0 / 1.5f64).powi(2)).sqrt() * 0.99;
        assert_eq!(fresnel_dielectric(cos, 1.5), 1.0);
    }

    #[test]
    fn pane_of_clear_glass() {
        // Normal incidence: R = 0.04, T = 0.96 / 1.04 = 0.923.
        assert!((pane_transmittance(1.0, 1.5) - 0.96 / 1.04).abs() < 1e-12);
        // Brewster's angle, tan = n: R_p = 0, so p passes whole and s at (1 - Rs) / (1 + Rs).
        let theta_b = 1.5f64.atan();
        let cos_b = theta_b.cos();
        let (rs, rp) = fresnel_polarised(cos_b, 1.0 / 1.5);
        assert!(rp < 1e-20);
        let expect = 0.5 * (1.0 + (1.0 - rs) / (1.0 + rs));
        assert!((pane_transmittance(cos_b, 1.5) - expect).abs() < 1e-12);
        // Falls monotonically to 0 at grazing incidence.
        let mut last = 1.0;
        for k in 0..=90 {
            let t = pane_transmittance((k as f64).to_radians().cos(), 1.5);
            assert!(t <= last + 1e-12, "{k}: {t}");
            last = t;
        }
        assert!(last < 1e-6);
        let stated = Glazing {
            factor: 1.0,
            ior: 1.5,
            normal_transmittance: Some(0.7),
        };
        assert!((stated.normal() - 0.7).abs() < 1e-12);
        // Diffuse light: a clear pane of index 1.5 reflects about 15% of it (Fresnel, both
        // faces and their inter-reflections), and without absorption passes the rest.
        let clear = Glazing {
            factor: 1.0,
            ior: 1.5,
            normal_transmittance: None,
        };
        let (t, r) = (clear.diffuse_transmittance(), clear.diffuse_reflectance());
        assert!((t + r - 1.0).abs() < 1e-9, "{t} + {r}");
        assert!(r > 0.1 && r < 0.2, "{r}");
        assert!(stated.diffuse_transmittance() < 0.7);
    }
}
