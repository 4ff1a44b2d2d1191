//! `KHR_lights_punctual` lights and luminaires named by `extras.photometry`.

use super::check::{MAX_COORDINATE_M, MAX_LIGHT_VALUE};
use super::importer::Importer;
use crate::error::Result;
use crate::math::{DMat4, DVec3, Rgb};
use crate::scene::light::Light;
use std::path::Path;

/// A light node's photometry and what multiplies it (`Importer::luminaire`).
pub(super) struct Luminaire {
    pub(super) photometry: std::sync::Arc<crate::scene::photometry::Photometry>,
    /// Dimming times maintenance factor.
    pub(super) factor: f64,
    /// Per channel, replacing colour and factors (a baked file's).
    pub(super) scale: Option<Rgb>,
    pub(super) group: Option<std::sync::Arc<str>>,
}

impl Importer<'_> {
    /// A light node's photometry, from `extras.photometry` on the node (or on the light): an
    /// IES or EULUMDAT file relative to the glTF, with optional `dimming` and
    /// `maintenance_factor` (each in (0, 1]), `group` (a name), and `scale` (per channel, as
    /// `lambert bake` writes it: replaces colour and factors).
    // Long: one check per field of a light's extras.photometry, each with its own warning.
    pub(super) fn luminaire(
        &mut self,
        node: &gltf::Node,
        light: &gltf::khr_lights_punctual::Light,
        place: &str,
    ) -> Result<Option<Luminaire>> {
        let parse = |raw: &Option<Box<serde_json::value::RawValue>>| {
            raw.as_ref()
                .and_then(|r| serde_json::from_str::<serde_json::Value>(r.get()).ok())
                .filter(|v| v.get("photometry").is_some())
        };
        let (extras, where_) = match (parse(node.extras()), parse(light.extras())) {
            (Some(e), _) => (e, format!("{place}.extras")),
            (None, Some(e)) => (
                e,
                format!(
                    "{place}.KHR_lights_punctual.light[{}].extras",
                    light.index()
                ),
            ),
            (None, None) => return Ok(None),
        };
        let Some(file) = extras["photometry"].as_str() else {
            return Err(self.invalid(
                format!("{where_}.photometry"),
                "must be a file name (a string)",
            ));
        };
        let folder = self.path.parent().unwrap_or(Path::new("."));
        let path = folder.join(file);
        // A baked file carries its luminaires' photometry (`photometry_text`), so that it
        // keeps them wherever it is moved; the file named is then only their name.
        let photometry = match extras.get("photometry_text").and_then(|t| t.as_str()) {
            Some(text) => crate::io::photometry::parse(text, &path),
            None => crate::io::luminaires::read_photometry(&path),
        }
        .map_err(|e| self.invalid(format!("{where_}.photometry"), e.to_string()))?;
        let mut factor = 1.0;
        for key in ["dimming", "maintenance_factor"] {
            if let Some(v) = extras.get(key) {
                match v.as_f64() {
                    Some(f) if f > 0.0 && f <= 1.0 => factor *= f,
                    _ => {
                        return Err(self.invalid(
                            format!("{where_}.{key}"),
                            format!("must be a number in (0, 1], got {v}"),
                        ))
                    }
                }
            }
        }
        let scale = match extras.get("scale") {
            None => None,
            Some(v) => {
                let c: Option<Vec<f64>> = v
                    .as_array()
                    .map(|a| a.iter().filter_map(|x| x.as_f64()).collect());
                match c {
                    Some(c) if c.len() == 3 && c.iter().all(|x| x.is_finite() && *x >= 0.0) => {
                        Some(Rgb::new(c[0], c[1], c[2]))
                    }
                    _ => {
                        return Err(
                            self.invalid(format!("{where_}.scale"), "must be three numbers >= 0")
                        )
                    }
                }
            }
        };
        let group = match extras.get("group") {
            None => None,
            Some(g) => match g.as_str() {
                Some(name) => Some(std::sync::Arc::from(name)),
                None => {
                    return Err(self.invalid(format!("{where_}.group"), "must be a name (a string)"))
                }
            },
        };
        Ok(Some(Luminaire {
            photometry: std::sync::Arc::new(photometry),
            factor,
            scale,
            group,
        }))
    }

    /// A `KHR_lights_punctual` light of a node, as Lambert's: a goniometric light when
    /// `luminaire` gives it photometry; skipped with a warning where it cannot be one.
    pub(super) fn light(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        world_from_node: &DMat4,
        place: &str,
        luminaire: Option<Luminaire>,
        name: String,
    ) {
        let place = format!("{place}.KHR_lights_punctual.light[{}]", light.index());
        let Some(color) = self.light_color(light, &place) else {
            return;
        };
        let value = color * light.intensity() as f64;
        let (position, direction) = light_frame(world_from_node);
        if position.abs().max_element() > MAX_COORDINATE_M {
            self.warn(
                place,
                format!(
                    "light at {position:?} m is further than {MAX_COORDINATE_M:.0e} m from the origin; light skipped"
                ),
            );
            return;
        }
        if let Some(l) = luminaire {
            if matches!(light.kind(), gltf::khr_lights_punctual::Kind::Directional) {
                self.warn(
                    &place,
                    "a directional light cannot carry photometry; photometry ignored",
                );
            } else {
                if let Some(goniometric) = self.goniometric(light, l, world_from_node, place, color)
                {
                    self.scene.push_light(goniometric, name);
                }
                return;
            }
        }
        let light = self.punctual(light, &place, position, direction, value);
        if direction == DVec3::ZERO && !matches!(light, Light::Point { .. }) {
            self.warn(
                place,
                "light direction is degenerate (singular transform); light skipped",
            );
            return;
        }
        self.scene.push_light(light, name);
    }

    /// The light's colour, if its colour and intensity can be taken: finite, not negative,
    /// within `MAX_LIGHT_VALUE` (else a warning, and `None`).
    fn light_color(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        place: &str,
    ) -> Option<Rgb> {
        let color = light.color();
        let color = Rgb::new(color[0] as f64, color[1] as f64, color[2] as f64);
        let intensity = light.intensity() as f64;
        if !(intensity.is_finite()
            && intensity >= 0.0
            && color.is_finite()
            && color.min_element() >= 0.0)
        {
            self.warn(
                place,
                "light intensity or colour is negative or not finite; light skipped",
            );
            return None;
        }
        if light.range().is_some() {
            self.warn(
                place,
                "light range is ignored: light follows the inverse-square law to any distance",
            );
        }
        if (color * intensity).max_element() > MAX_LIGHT_VALUE {
            self.warn(
                place,
                format!(
                    "light intensity {intensity:.3e} is more than {MAX_LIGHT_VALUE:.0e} (cd or lux); light skipped"
                ),
            );
            return None;
        }
        Some(color)
    }

    /// A point or spot light with photometry, aimed along the node's -Z with C0 along its
    /// +X; `None` (with a warning) when the node's frame is degenerate.
    fn goniometric(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        l: Luminaire,
        world_from_node: &DMat4,
        place: String,
        color: Rgb,
    ) -> Option<Light> {
        let (position, nadir) = light_frame(world_from_node);
        let c0 = world_from_node.transform_vector3(DVec3::X);
        let c0 = (c0 - nadir * c0.dot(nadir)).normalize_or_zero();
        if nadir == DVec3::ZERO || c0 == DVec3::ZERO {
            self.warn(
                place,
                "luminaire frame is degenerate (singular transform); light skipped",
            );
            return None;
        }
        let scale = l
            .scale
            .unwrap_or(color * (l.factor * l.photometry.tilt_factor_aimed(nadir)));
        if matches!(light.kind(), gltf::khr_lights_punctual::Kind::Spot { .. }) {
            self.warn(
                &place,
                "a spot light with photometry: the cone is ignored, the photometry rules",
            );
        }
        Some(Light::Goniometric {
            position,
            nadir,
            c0,
            photometry: l.photometry,
            scale,
            group: l.group,
        })
    }

    /// A point, spot or directional light of `value` (cd or lux per channel); a spot's cone
    /// angles outside glTF's range are clamped into it, with a warning.
    fn punctual(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        place: &str,
        position: DVec3,
        direction: DVec3,
        value: Rgb,
    ) -> Light {
        match light.kind() {
            gltf::khr_lights_punctual::Kind::Point => Light::Point {
                position,
                intensity_cd: value,
            },
            gltf::khr_lights_punctual::Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                // glTF 2.0 (KHR_lights_punctual): 0 <= inner < outer <= pi/2.
                let (inner, outer) = (inner_cone_angle as f64, outer_cone_angle as f64);
                let outer_cone = outer.clamp(1e-6, std::f64::consts::FRAC_PI_2);
                let inner_cone = inner.clamp(0.0, outer_cone);
                if !(0.0 <= inner && inner < outer && outer <= std::f64::consts::FRAC_PI_2) {
                    self.warn(
                        place,
                        format!(
                            "spot cone angles inner {inner} and outer {outer} rad break 0 <= inner < outer <= pi/2; taken as {inner_cone} and {outer_cone}"
                        ),
                    );
                }
                Light::Spot {
                    position,
                    direction,
                    intensity_cd: value,
                    inner_cone,
                    outer_cone,
                }
            }
            gltf::khr_lights_punctual::Kind::Directional => Light::Directional {
                direction,
                illuminance_lux: value,
                angular_radius: 0.0,
            },
        }
    }
}

/// A light node's world position and the direction it points (its -Z; zero when the
/// transform is singular).
fn light_frame(world_from_node: &DMat4) -> (DVec3, DVec3) {
    let position = world_from_node.transform_point3(DVec3::ZERO);
    let direction = world_from_node
        .transform_vector3(DVec3::NEG_Z)
        .normalize_or_zero();
    (position, direction)
}
