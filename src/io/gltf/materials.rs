//! glTF materials as Lambert's: diffuse reflectance, emission, textures (decoded sRGB, averaged per
//! element later).

use super::check::MAX_LIGHT_VALUE;
use super::files::{percent_decode, read_referenced, Referenced};
use super::importer::{Importer, DEFAULT_REFLECTANCE};
use crate::error::Result;
use crate::math::Rgb;
use crate::scene::{Material, MaterialId, Texture, TextureRef, MAX_REFLECTANCE};
use std::path::Path;

/// An image file's pixels, as the gltf crate gives them (PNG or JPEG, told by its first bytes).
pub(super) fn image_data(bytes: &[u8]) -> std::result::Result<gltf::image::Data, String> {
    use gltf::image::Format;
    use image::DynamicImage as D;
    let image = image::load_from_memory(bytes).map_err(|e| e.to_string())?;
    let format = match &image {
        D::ImageLuma8(_) => Format::R8,
        D::ImageLumaA8(_) => Format::R8G8,
        D::ImageRgb8(_) => Format::R8G8B8,
        D::ImageRgba8(_) => Format::R8G8B8A8,
        D::ImageLuma16(_) => Format::R16,
        D::ImageLumaA16(_) => Format::R16G16,
        D::ImageRgb16(_) => Format::R16G16B16,
        D::ImageRgba16(_) => Format::R16G16B16A16,
        D::ImageRgb32F(_) => Format::R32G32B32FLOAT,
        D::ImageRgba32F(_) => Format::R32G32B32A32FLOAT,
        other => return Err(format!("pixel layout {:?} is not supported", other.color())),
    };
    let (width, height) = (image.width(), image.height());
    Ok(gltf::image::Data {
        pixels: image.into_bytes(),
        format,
        width,
        height,
    })
}

/// Decode 8- and 16-bit images as sRGB to linear RGB.
pub(super) fn decode_srgb(data: &gltf::image::Data) -> Option<Texture> {
    use gltf::image::Format;
    let (channels, wide) = match data.format {
        Format::R8 => (1, false),
        Format::R8G8 => (2, false),
        Format::R8G8B8 => (3, false),
        Format::R8G8B8A8 => (4, false),
        Format::R16 => (1, true),
        Format::R16G16 => (2, true),
        Format::R16G16B16 => (3, true),
        Format::R16G16B16A16 => (4, true),
        _ => return None,
    };
    let bytes_per = if wide { 2 } else { 1 };
    let texel_bytes = channels * bytes_per;
    let n = data.width as usize * data.height as usize;
    if data.pixels.len() < n * texel_bytes || n == 0 {
        return None;
    }
    let read = |texel: usize, c: usize| -> f64 {
        let o = texel * texel_bytes + c * bytes_per;
        if wide {
            u16::from_le_bytes([data.pixels[o], data.pixels[o + 1]]) as f64 / 65535.0
        } else {
            data.pixels[o] as f64 / 255.0
        }
    };
    let texels = (0..n)
        .map(|t| {
            let rgb = match channels {
                1 | 2 => [read(t, 0); 3],
                _ => [read(t, 0), read(t, 1), read(t, 2)],
            };
            rgb.map(|v| srgb_to_linear(v) as f32)
        })
        .collect();
    Some(Texture {
        width: data.width,
        height: data.height,
        texels,
    })
}

/// IEC 61966-2-1 sRGB decoding.
pub fn srgb_to_linear(v: f64) -> f64 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

impl Importer<'_> {
    /// Convert every material; textures are decoded only when a material uses them.
    pub(super) fn materials(&mut self, base: &Path) -> Result<()> {
        for material in self.document.materials() {
            let place = format!("materials[{}]", material.index().unwrap_or(0));
            let pbr = material.pbr_metallic_roughness();
            let factor = pbr.base_color_factor();
            let (reflectance, metallic, transmission) = self.reflectance(&material, &place);
            let emission = self.emission(&material, &place);
            let reflectance_texture = match pbr.base_color_texture() {
                Some(info) => self.texture(
                    base,
                    &info,
                    &format!("{place}.pbrMetallicRoughness.baseColorTexture"),
                )?,
                None => None,
            };
            let emission_texture = match material.emissive_texture() {
                Some(info) => self.texture(base, &info, &format!("{place}.emissiveTexture"))?,
                None => None,
            };
            self.scene.materials.push(Material {
                name: material
                    .name()
                    .map(str::to_owned)
                    .unwrap_or_else(|| place.clone()),
                reflectance,
                reflectance_texture,
                emission,
                emission_texture,
                double_sided: material.double_sided() || self.options.two_sided,
                base_color_factor: factor.map(|c| c as f64),
                metallic,
                roughness: pbr.roughness_factor() as f64,
                transmission,
                normal_transmittance: None,
                ior: material.ior().unwrap_or(1.5) as f64,
                specular: material
                    .specular()
                    .map(|s| s.specular_factor() as f64)
                    .unwrap_or(1.0),
            });
        }
        Ok(())
    }

    /// A material's diffuse reflectance (the base colour less what is metallic and what a
    /// pane transmits, below 1), its metallic factor and its transmission, each field outside
    /// glTF's range clamped with a warning.
    fn reflectance(&mut self, material: &gltf::Material, place: &str) -> (Rgb, f64, f64) {
        let pbr = material.pbr_metallic_roughness();
        let factor = pbr.base_color_factor();
        let metallic_factor = pbr.metallic_factor();
        if !(0.0..=1.0).contains(&metallic_factor) {
            self.warn(
                place,
                format!("metallicFactor {metallic_factor} is outside [0, 1] (glTF 2.0); clamped"),
            );
        }
        let metallic = metallic_factor.clamp(0.0, 1.0) as f64;
        let mut reflectance =
            Rgb::new(factor[0] as f64, factor[1] as f64, factor[2] as f64) * (1.0 - metallic);
        if !reflectance.is_finite() || reflectance.min_element() < 0.0 {
            self.warn(place, format!("baseColorFactor {factor:?} has negative or non-finite channels; clamped to [0, 1)"));
            reflectance = reflectance.max(Rgb::ZERO);
            if !reflectance.is_finite() {
                reflectance = Rgb::ZERO;
            }
        }
        let transmission = material
            .transmission()
            .map(|t| t.transmission_factor() as f64)
            .unwrap_or(0.0);
        if transmission > 0.0 {
            // A pane: what it transmits is not diffused. Light through it from the sky, the
            // sun and light sources is transported (daylight::glazing); inter-reflected light
            // that reaches it leaves the solve there.
            reflectance *= 1.0 - transmission.min(1.0);
            self.warn(
                place,
                format!("KHR_materials_transmission {transmission}: glazing; direct light, sky and sun pass it with the Fresnel transmittance of a pane; of inter-reflected light it returns the Fresnel share (about 15% at index 1.5) diffusely and lets the rest out"),
            );
        }
        if reflectance.max_element() >= 1.0 {
            self.warn(
                place,
                format!(
                    "diffuse reflectance {:.4} {:.4} {:.4} reaches 1 (a surface that creates energy); clamped to {MAX_REFLECTANCE}",
                    reflectance.x, reflectance.y, reflectance.z
                ),
            );
            reflectance = reflectance.min(Rgb::splat(MAX_REFLECTANCE));
        }
        (reflectance, metallic, transmission)
    }

    /// A material's emitted luminance, cd/m2: its emissive factor times its strength and the
    /// import's scale; 0 (with a warning) when negative, not finite or past `MAX_LIGHT_VALUE`.
    fn emission(&mut self, material: &gltf::Material, place: &str) -> Rgb {
        let strength = material.emissive_strength().unwrap_or(1.0) as f64;
        let e = material.emissive_factor();
        let mut emission = Rgb::new(e[0] as f64, e[1] as f64, e[2] as f64)
            * strength
            * self.options.emissive_scale;
        if !emission.is_finite() || emission.min_element() < 0.0 {
            self.warn(
                place,
                format!("emission {emission:?} is negative or not finite; set to 0"),
            );
            emission = Rgb::ZERO;
        }
        if emission.max_element() > MAX_LIGHT_VALUE {
            self.warn(
                place,
                format!(
                    "emitted luminance {:.3e} cd/m2 is more than {MAX_LIGHT_VALUE:.0e} (the Sun's disc is 1.6e9); set to 0",
                    emission.max_element()
                ),
            );
            emission = Rgb::ZERO;
        }
        emission
    }

    /// The texture a material uses, its image decoded once. An image that cannot be read or
    /// decoded is an error naming it: its colours set a reflectance or an emission, which Lambert
    /// does not guess.
    // Long: a texture's image found, read and decoded once, each way of failing named.
    pub(super) fn texture(
        &mut self,
        base: &Path,
        info: &gltf::texture::Info,
        place: &str,
    ) -> Result<Option<TextureRef>> {
        if info.texture_transform().is_some() {
            self.warn(place, "KHR_texture_transform is ignored");
        }
        let image = info.texture().source();
        let image_index = image.index();
        if let Some(&texture) = self.texture_of_image.get(&image_index) {
            return Ok(Some(TextureRef {
                texture,
                tex_coord: info.tex_coord(),
            }));
        }
        let image_place = format!("images[{image_index}]");
        let data = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                let file = base.join(percent_decode(uri));
                let bytes = read_referenced(&file).map_err(|e| {
                    self.invalid(
                        &image_place,
                        match e {
                            Referenced::Missing => format!(
                                "'{}' (used by {place}) is missing or not a regular file",
                                file.display()
                            ),
                            Referenced::Unreadable(text) => format!(
                                "cannot read '{}' (used by {place}): {text}",
                                file.display()
                            ),
                        },
                    )
                })?;
                image_data(&bytes)
            }
            source => gltf::image::Data::from_source(source, Some(base), self.buffers)
                .map_err(|e| e.to_string()),
        }
        .map_err(|e| {
            self.invalid(
                &image_place,
                format!("cannot be decoded ({e}); {place} uses it"),
            )
        })?;
        let Some(texture) = decode_srgb(&data) else {
            self.warn(
                place,
                format!(
                    "image format {:?} is not supported; texture ignored",
                    data.format
                ),
            );
            return Ok(None);
        };
        self.scene.textures.push(texture);
        let index = self.scene.textures.len() - 1;
        self.texture_of_image.insert(image_index, index);
        Ok(Some(TextureRef {
            texture: index,
            tex_coord: info.tex_coord(),
        }))
    }

    pub(super) fn default_material(&mut self) -> MaterialId {
        if let Some(id) = self.default_material {
            return id;
        }
        self.scene.materials.push(Material {
            name: "lambert_default".into(),
            reflectance: Rgb::splat(DEFAULT_REFLECTANCE),
            reflectance_texture: None,
            emission: Rgb::ZERO,
            emission_texture: None,
            double_sided: self.options.two_sided,
            base_color_factor: [1.0; 4],
            metallic: 0.0,
            roughness: 1.0,
            transmission: 0.0,
            normal_transmittance: None,
            ior: 1.5,
            specular: 1.0,
        });
        let id = MaterialId(self.scene.materials.len() as u32 - 1);
        self.default_material = Some(id);
        id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_endpoints() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-12);
        assert!((srgb_to_linear(0.5) - 0.214).abs() < 1e-3);
    }
}
