//! Image output: OpenEXR with scene-referred luminance (cd/m2) and optional illuminance (lux)
//! and depth (m) layers; PNG tone-mapped for display; false colour with a legend and its units
//! drawn in, as lighting designers know it from Radiance's `falsecolor`.
//!
//! Tone mapping (documented, so that a PNG can be read back to luminance): each channel is
//! multiplied by `2^EV` (`--exposure EV`; `auto` picks `EV = log2(0.18 / L_avg)` with `L_avg`
//! the log-average luminance, Reinhard et al. 2002), mapped by `c / (1 + c)`, and sRGB encoded.

use crate::error::{Error, Result};
use crate::math::{luminance, DVec3};
use std::path::Path;

/// An 8-bit sRGB image, row-major from the top left.
pub struct Pixels {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// The pixels, row by row from the top.
    pub rgb: Vec<[u8; 3]>,
}

/// IEC 61966-2-1 sRGB encoding of a linear value in [0, 1].
pub fn srgb_encode(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The exposure `auto` picks: log2(0.18 / log-average luminance).
pub fn auto_exposure(luminance_rgb: &[[f32; 3]]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for c in luminance_rgb {
        let y = luminance(DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64));
        if y > 0.0 {
            sum += (y + 1e-9).ln();
            n += 1;
        }
    }
    if n == 0 {
        return 0.0;
    }
    (0.18 / (sum / n as f64).exp()).log2()
}

/// Display value in [0, 1] of one linear channel under exposure `ev`, before sRGB encoding.
pub fn tone(value: f64, ev: f64) -> f64 {
    let c = value.max(0.0) * ev.exp2();
    c / (1.0 + c)
}

/// Tone-map luminance to display pixels.
pub fn tone_map(width: u32, height: u32, luminance_rgb: &[[f32; 3]], ev: f64) -> Pixels {
    let rgb = luminance_rgb
        .iter()
        .map(|c| c.map(|v| (srgb_encode(tone(v as f64, ev)) * 255.0).round() as u8))
        .collect();
    Pixels { width, height, rgb }
}

/// A false-colour scale.
#[derive(Debug, Clone, Copy)]
pub struct Scale {
    /// The value at the bottom of the scale.
    pub min: f64,
    /// The value at the top.
    pub max: f64,
    /// A logarithmic scale.
    pub log: bool,
}

impl Scale {
    /// Parse `MIN:MAX` or `MIN:MAX:log`.
    ///
    /// # Errors
    /// Not two numbers with MIN < MAX (and MIN > 0 for a log scale).
    pub fn parse(text: &str) -> Result<Scale> {
        let bad = |m: String| Error::Setting {
            name: "--scale",
            message: m,
        };
        let parts: Vec<&str> = text.split(':').collect();
        if parts.len() < 2 || parts.len() > 3 {
            return Err(bad(format!("expected MIN:MAX[:log], got '{text}'")));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("'{s}' is not a number")))
        };
        let (min, max) = (num(parts[0])?, num(parts[1])?);
        let log = match parts.get(2) {
            None => false,
            Some(&"log") => true,
            Some(other) => return Err(bad(format!("'{other}' is not 'log'"))),
        };
        if !(min.is_finite() && max.is_finite() && min < max) || (log && min <= 0.0) {
            return Err(bad(format!(
                "need MIN < MAX{}, got {min}:{max}",
                if log { " and MIN > 0" } else { "" }
            )));
        }
        Ok(Scale { min, max, log })
    }

    /// Position of `value` on the scale, in [0, 1].
    pub fn position(&self, value: f64) -> f64 {
        let t = if self.log {
            (value.max(self.min * 1e-3).ln() - self.min.ln()) / (self.max.ln() - self.min.ln())
        } else {
            (value - self.min) / (self.max - self.min)
        };
        t.clamp(0.0, 1.0)
    }

    fn value_at(&self, t: f64) -> f64 {
        if self.log {
            (self.min.ln() + t * (self.max.ln() - self.min.ln())).exp()
        } else {
            self.min + t * (self.max - self.min)
        }
    }
}

/// The palette: dark blue, blue, cyan, green, yellow, red, magenta (low to high), as Radiance's
/// `falsecolor` orders its hues.
pub fn palette(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 7] = [
        [0.0, 0.0, 0.35],
        [0.0, 0.2, 1.0],
        [0.0, 0.85, 1.0],
        [0.1, 0.9, 0.1],
        [1.0, 0.95, 0.0],
        [1.0, 0.15, 0.0],
        [0.9, 0.0, 0.9],
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let c = [0, 1, 2].map(|k| STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f);
    c.map(|v| (v * 255.0).round() as u8)
}

/// False-colour image of `values` with a legend bar on the right labelled in `unit`.
pub fn false_color(width: u32, height: u32, values: &[f64], scale: &Scale, unit: &str) -> Pixels {
    let legend = (width / 6).max(60);
    let total = width + legend;
    let mut rgb = vec![[0u8; 3]; (total * height) as usize];
    for y in 0..height {
        for x in 0..width {
            rgb[(y * total + x) as usize] =
                palette(scale.position(values[(y * width + x) as usize]));
        }
    }
    let mut px = Pixels {
        width: total,
        height,
        rgb,
    };
    // The bar: top is MAX, bottom MIN; ticks and labels at 6 levels.
    let (top, bottom) = (24u32, height.saturating_sub(12));
    let bar_x = width + 6;
    let bar_w = (legend / 4).max(10);
    if bottom > top + 10 {
        for y in top..bottom {
            let t = 1.0 - (y - top) as f64 / (bottom - top - 1) as f64;
            for x in bar_x..bar_x + bar_w {
                px.set(x, y, palette(t));
            }
        }
        for k in 0..6 {
            let t = k as f64 / 5.0;
            let y = bottom - 1 - ((bottom - top - 1) as f64 * t) as u32;
            let label = format_value(scale.value_at(t));
            for x in bar_x + bar_w..bar_x + bar_w + 3 {
                px.set(x, y, [255, 255, 255]);
            }
            px.text(
                bar_x + bar_w + 5,
                y.saturating_sub(3),
                &label,
                [255, 255, 255],
            );
        }
    }
    px.text(width + 4, 6, unit, [255, 255, 255]);
    px
}

fn format_value(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 10_000.0 || v.abs() < 0.01 {
        format!("{v:.1e}")
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

impl Pixels {
    /// Set one pixel (ignored outside the image).
    pub fn set(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.width && y < self.height {
            self.rgb[(y * self.width + x) as usize] = c;
        }
    }

    /// Draw `text` with the built-in 5 x 7 font, top-left at `(x, y)`.
    pub fn text(&mut self, x: u32, y: u32, text: &str, color: [u8; 3]) {
        for (i, ch) in text.chars().enumerate() {
            let rows = glyph(ch);
            for (r, bits) in rows.iter().enumerate() {
                for c in 0..5 {
                    if bits & (0b10000 >> c) != 0 {
                        self.set(x + 6 * i as u32 + c, y + r as u32, color);
                    }
                }
            }
        }
    }

    /// Write as PNG.
    ///
    /// # Errors
    /// Encoding or writing failed; nothing is left at `path`.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        super::write_atomic(path, &self.png(path)?)
    }

    /// The picture as PNG bytes (`path` names it in an error).
    ///
    /// # Errors
    /// Encoding failed.
    pub fn png(&self, path: &Path) -> Result<Vec<u8>> {
        let mut bytes = Vec::new();
        let flat: Vec<u8> = self.rgb.iter().flatten().copied().collect();
        image::codecs::png::PngEncoder::new(&mut bytes)
            .write_image(
                &flat,
                self.width,
                self.height,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| Error::Io {
                path: path.to_path_buf(),
                source: std::io::Error::other(e),
            })?;
        Ok(bytes)
    }
}

use image::ImageEncoder;

/// 5 x 7 bitmap glyphs for legends and plots: digits, signs, lower-case letters, a few capitals.
// Long: a table: one 5 x 7 bitmap per character.
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        '/' => [0x01, 0x01, 0x02, 0x04, 0x08, 0x10, 0x10],
        'e' => [0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E],
        'l' => [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'u' => [0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D],
        'x' => [0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11],
        'c' => [0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E],
        'd' => [0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F],
        'm' => [0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11],
        'o' => [0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E],
        'g' => [0x00, 0x00, 0x0F, 0x11, 0x0F, 0x01, 0x0E],
        'a' => [0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F],
        'b' => [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E],
        'f' => [0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08],
        'h' => [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11],
        'i' => [0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E],
        'j' => [0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0C],
        'k' => [0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12],
        'n' => [0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11],
        'p' => [0x00, 0x00, 0x1E, 0x11, 0x1E, 0x10, 0x10],
        'q' => [0x00, 0x00, 0x0D, 0x13, 0x0F, 0x01, 0x01],
        'r' => [0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10],
        's' => [0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E],
        't' => [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06],
        'v' => [0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'w' => [0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A],
        'y' => [0x00, 0x00, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        'z' => [0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        ':' => [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        ',' => [0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08],
        '_' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F],
        '=' => [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00],
        '<' => [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02],
        '>' => [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08],
        _ => [0; 7],
    }
}

/// An OpenEXR file's bytes: `R`, `G`, `B` luminance in cd/m2, and when given, `illuminance`
/// (lux) and `Z` (metres) channels, all 32-bit float.
///
/// # Errors
/// Encoding failed (`path` names the image in the error).
pub fn exr(
    path: &Path,
    width: u32,
    height: u32,
    luminance_rgb: &[[f32; 3]],
    illuminance: Option<&[f32]>,
    depth: Option<&[f32]>,
) -> crate::error::Result<Vec<u8>> {
    use exr::prelude::*;
    let (w, h) = (width as usize, height as usize);
    let channel = |name: &str, data: Vec<f32>| AnyChannel::new(name, FlatSamples::F32(data));
    let mut list = vec![
        channel("B", luminance_rgb.iter().map(|c| c[2]).collect()),
        channel("G", luminance_rgb.iter().map(|c| c[1]).collect()),
        channel("R", luminance_rgb.iter().map(|c| c[0]).collect()),
    ];
    if let Some(e) = illuminance {
        list.push(channel("illuminance", e.to_vec()));
    }
    if let Some(z) = depth {
        list.push(channel(
            "Z",
            z.iter()
                .map(|&d| if d.is_finite() { d } else { f32::MAX })
                .collect(),
        ));
    }
    let channels = AnyChannels::sort(list.into());
    let mut attributes = LayerAttributes::named("lambert");
    // What the numbers mean: R, G, B of 1 is 1 cd/m2 (OpenEXR's whiteLuminance) in linear
    // Rec. 709 primaries with a D65 white, and the units of every channel.
    attributes.white_luminance = Some(1.0);
    attributes.other.insert(
        Text::from("units"),
        AttributeValue::Text(Text::from(
            "R, G, B: luminance cd/m2 (linear Rec. 709); illuminance: lux; Z: metres",
        )),
    );
    let layer = Layer::new((w, h), attributes, Encoding::SMALL_LOSSLESS, channels);
    let mut image = Image::from_layer(layer);
    image.attributes.chromaticities = Some(exr::meta::attribute::Chromaticities {
        red: Vec2(0.64, 0.33),
        green: Vec2(0.30, 0.60),
        blue: Vec2(0.15, 0.06),
        white: Vec2(0.3127, 0.3290),
    });
    // Encoded in memory, then written like every other output (temporary name, rename).
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write()
        .to_buffered(&mut bytes)
        .map_err(|e| crate::error::Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })?;
    Ok(bytes.into_inner())
}

/// Radiance's luminous efficacy of its "white" watt, lm/W: a Radiance pixel of value 1 is
/// 179 cd/m2 (its tools multiply by it to give photometric units).
pub const RADIANCE_EFFICACY: f64 = 179.0;

/// Rec. 709 primaries and D65 white, as a Radiance `PRIMARIES=` line gives them.
const REC709_PRIMARIES: &str = "0.6400 0.3300 0.3000 0.6000 0.1500 0.0600 0.3127 0.3290";

/// A Radiance RGBE picture (`.hdr`) of `luminance_rgb` (cd/m2 per channel, rows from the top):
/// pixels in Radiance's units (cd/m2 / 179, `RADIANCE_EFFICACY`), with the Rec. 709
/// `PRIMARIES`, `EXPOSURE=1` and, when given, the `VIEW` line (`-vt.. -vp .. -vd .. -vu ..
/// -vh .. -vv ..`) in its header, so that `getinfo`, `pvalue`, `ximage` and `evalglare` read it.
/// Scanlines are flat (not run-length encoded), which every Radiance reader takes.
pub fn hdr(width: u32, height: u32, luminance_rgb: &[[f32; 3]], view: Option<&str>) -> Vec<u8> {
    let mut out = String::from("#?RADIANCE\n");
    out.push_str(concat!(
        "SOFTWARE= Lambert ",
        env!("CARGO_PKG_VERSION"),
        "\n"
    ));
    if let Some(v) = view {
        out.push_str(&format!("VIEW= {v}\n"));
    }
    out.push_str(&format!("PRIMARIES= {REC709_PRIMARIES}\n"));
    out.push_str("EXPOSURE=1.000000e+00\nFORMAT=32-bit_rle_rgbe\n\n");
    out.push_str(&format!("-Y {height} +X {width}\n"));
    let mut bytes = out.into_bytes();
    bytes.reserve(4 * luminance_rgb.len());
    for c in luminance_rgb {
        bytes.extend_from_slice(&rgbe(c.map(|v| v as f64 / RADIANCE_EFFICACY)));
    }
    bytes
}

/// One pixel as RGBE: a shared exponent and three 8-bit mantissas (Ward, Graphics Gems II,
/// "Real pixels"); negative and non-finite values are 0.
fn rgbe(c: [f64; 3]) -> [u8; 4] {
    let c = c.map(|v| if v.is_finite() { v.max(0.0) } else { 0.0 });
    let max = c[0].max(c[1]).max(c[2]);
    if max < 1e-32 {
        return [0; 4];
    }
    // max = m 2^e with m in [0.5, 1).
    let e = max.log2().floor() as i32 + 1;
    let scale = 256.0 / 2f64.powi(e);
    let m = c.map(|v| (v * scale).min(255.0) as u8);
    [m[0], m[1], m[2], (e + 128).clamp(0, 255) as u8]
}

/// A Radiance picture read back: width, height, header lines, and luminance per pixel
/// (cd/m2 per channel, rows from the top).
pub type HdrPicture = (u32, u32, Vec<String>, Vec<[f32; 3]>);

/// A Radiance picture read back: its width, height, header lines and pixels in cd/m2 (Radiance
/// units times 179, divided by the header's `EXPOSURE`), rows from the top. Flat and
/// run-length-encoded scanlines; `-Y H +X W` orientation only.
///
/// # Errors
/// Not a Radiance picture, another orientation, or truncated (naming `path`).
pub fn read_hdr(path: &Path, bytes: &[u8]) -> crate::error::Result<HdrPicture> {
    let bad = |message: String| crate::error::Error::Invalid {
        path: path.to_path_buf(),
        place: "Radiance picture".into(),
        message,
    };
    let (header, w, h, at) = hdr_header(bytes, &bad)?;
    let exposure: f64 = header
        .iter()
        .filter_map(|l| l.strip_prefix("EXPOSURE="))
        .filter_map(|v| v.trim().parse::<f64>().ok())
        .product();
    let mut pixels = Vec::with_capacity((w * h) as usize);
    let data = &bytes[at..];
    let mut p = 0usize;
    for _ in 0..h {
        for [r, g, b, e] in scanline(data, &mut p, w, &bad)? {
            let f = if e == 0 {
                0.0
            } else {
                2f64.powi(e as i32 - 136) * RADIANCE_EFFICACY / exposure
            };
            pixels.push([r, g, b].map(|m| ((m as f64 + 0.5) * f) as f32));
        }
    }
    Ok((w, h, header, pixels))
}

/// A Radiance picture's header lines, its width and height (only `-Y H +X W`) and where its
/// pixels start.
fn hdr_header(
    bytes: &[u8],
    bad: &dyn Fn(String) -> crate::error::Error,
) -> crate::error::Result<(Vec<String>, u32, u32, usize)> {
    let mut at = 0;
    let mut line = || -> Option<String> {
        let end = bytes[at..].iter().position(|&b| b == b'\n')? + at;
        let text = String::from_utf8_lossy(&bytes[at..end]).into_owned();
        at = end + 1;
        Some(text)
    };
    let mut header = Vec::new();
    loop {
        let l = line().ok_or_else(|| bad("the header does not end".into()))?;
        if l.is_empty() {
            break;
        }
        header.push(l);
    }
    if !header.first().is_some_and(|h| h.starts_with("#?")) {
        return Err(bad("no #? magic line".into()));
    }
    let size = line().ok_or_else(|| bad("no resolution line".into()))?;
    let parts: Vec<&str> = size.split_whitespace().collect();
    let (h, w) = match parts.as_slice() {
        ["-Y", h, "+X", w] => (h.parse::<u32>().ok(), w.parse::<u32>().ok()),
        _ => (None, None),
    };
    let (Some(h), Some(w)) = (h, w) else {
        return Err(bad(format!("resolution '{size}': only -Y H +X W is read")));
    };
    if w as u64 * h as u64 > 1 << 28 {
        return Err(bad(format!("{w} x {h} pixels is too large")));
    }
    Ok((header, w, h, at))
}

/// One scanline of `w` RGBE pixels from `data` at `p` (moved past it): run-length encoded
/// (the new format) or flat.
fn scanline(
    data: &[u8],
    p: &mut usize,
    w: u32,
    bad: &dyn Fn(String) -> crate::error::Error,
) -> crate::error::Result<Vec<[u8; 4]>> {
    let truncated = || bad("the pixels end early".into());
    let start = data.get(*p..*p + 4).ok_or_else(truncated)?;
    let rle = (8..0x8000).contains(&w)
        && start[0] == 2
        && start[1] == 2
        && start[2] & 0x80 == 0
        && ((start[2] as u32) << 8 | start[3] as u32) == w;
    let mut row = vec![[0u8; 4]; w as usize];
    if !rle {
        for px in row.iter_mut() {
            px.copy_from_slice(data.get(*p..*p + 4).ok_or_else(truncated)?);
            *p += 4;
        }
        return Ok(row);
    }
    *p += 4;
    for ch in 0..4 {
        let mut x = 0usize;
        while x < w as usize {
            let n = *data.get(*p).ok_or_else(truncated)? as usize;
            *p += 1;
            if n > 128 {
                let v = *data.get(*p).ok_or_else(truncated)?;
                *p += 1;
                for _ in 0..n - 128 {
                    *row.get_mut(x)
                        .ok_or_else(|| bad("a run passes the scanline".into()))?
                        .get_mut(ch)
                        .unwrap() = v;
                    x += 1;
                }
            } else {
                for _ in 0..n {
                    let v = *data.get(*p).ok_or_else(truncated)?;
                    *p += 1;
                    row.get_mut(x)
                        .ok_or_else(|| bad("a run passes the scanline".into()))?[ch] = v;
                    x += 1;
                }
            }
        }
    }
    Ok(row)
}
