//! Radiance's view options (`-vt? -vp -vd -vu -vh -vv`, as `rpict`, `rvu` and `.vf` files give
//! them), read into a camera.
//!
//! Radiance's defaults hold for what is not given: `-vtv -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 45
//! -vv 45` (Radiance models are Z-up; a Lambert scene is Y-up, so a view for it names its up).
//! Types: `v` perspective, `l` parallel (`-vh`, `-vv` in metres), `a` angular fisheye, `h`
//! hemispherical fisheye. The view shift and lift (`-vs`, `-vl`), fore and aft clipping
//! (`-vo`, `-va`) and the cylindrical and stereographic types are refused, not ignored.

use crate::error::{Error, Result};
use crate::math::DVec3;
use crate::scene::{Camera, Projection};
use std::path::Path;

/// A Radiance view: the camera and its horizontal and vertical sizes (degrees, or metres for
/// a parallel view), which set the picture's aspect.
#[derive(Debug, Clone)]
pub struct View {
    /// The camera it describes.
    pub camera: Camera,
    /// Horizontal view size (`-vh`).
    pub horizontal: f64,
    /// Vertical view size (`-vv`).
    pub vertical: f64,
}

impl View {
    /// Width over height of the picture this view fills.
    pub fn aspect(&self) -> f64 {
        match self.camera.projection {
            Projection::Perspective { .. } => {
                (0.5 * self.horizontal.to_radians()).tan()
                    / (0.5 * self.vertical.to_radians()).tan()
            }
            _ => self.horizontal / self.vertical,
        }
    }

    /// The largest picture of this view's aspect within `width` x `height` pixels (as
    /// `rpict` fits `-x` and `-y`).
    pub fn fit(&self, width: u32, height: u32) -> (u32, u32) {
        let a = self.aspect();
        if width as f64 / height as f64 > a {
            (((height as f64 * a).round() as u32).max(1), height)
        } else {
            (width, ((width as f64 / a).round() as u32).max(1))
        }
    }
}

/// The view of options `text` (a `.vf` file's contents, or a command line's view options;
/// words that are not view options, such as a leading `rvu` or `rpict`, are skipped).
///
/// # Errors
/// A malformed or unsupported option, naming it.
pub fn parse(text: &str) -> std::result::Result<View, String> {
    let words: Vec<&str> = text.split_whitespace().collect();
    let o = options(&words)?;
    if o.vd.try_normalize().is_none() || o.vd.cross(o.vu).try_normalize().is_none() {
        return Err("-vd must be a direction and -vu not along it".into());
    }
    Ok(View {
        camera: Camera {
            name: "Radiance view".into(),
            position: o.vp,
            forward: o.vd.normalize(),
            up: o.vu,
            projection: projection(o.kind, o.vh, o.vv)?,
        },
        horizontal: o.vh,
        vertical: o.vv,
    })
}

/// The view options as given, with Radiance's defaults for those not given.
struct Options {
    /// The view type's letter (`-vtv`: v).
    kind: char,
    vp: DVec3,
    vd: DVec3,
    vu: DVec3,
    /// Horizontal and vertical view sizes, degrees (metres for `-vtl`).
    vh: f64,
    vv: f64,
}

/// The view options among `words`, each checked.
// Long: one match arm per Radiance view option.
fn options(words: &[&str]) -> std::result::Result<Options, String> {
    let (mut kind, mut vp, mut vd, mut vu) = ('v', DVec3::ZERO, DVec3::Y, DVec3::Z);
    let (mut vh, mut vv) = (45.0, 45.0);
    let mut k = 0;
    let number = |k: usize, what: &str| -> std::result::Result<f64, String> {
        words
            .get(k)
            .and_then(|w| w.parse::<f64>().ok())
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{what} needs a number"))
    };
    while k < words.len() {
        let w = words[k];
        let triple = |k: usize| -> std::result::Result<DVec3, String> {
            Ok(DVec3::new(
                number(k + 1, w)?,
                number(k + 2, w)?,
                number(k + 3, w)?,
            ))
        };
        match w {
            "-vtv" | "-vtl" | "-vta" | "-vth" => kind = w.as_bytes()[3] as char,
            "-vtc" | "-vts" | "-vtp" => {
                return Err(format!(
                    "{w}: only the v, l, a and h view types are rendered"
                ))
            }
            "-vp" | "-vd" | "-vu" => {
                let v = triple(k)?;
                match w {
                    "-vp" => vp = v,
                    "-vd" => vd = v,
                    _ => vu = v,
                }
                k += 3;
            }
            "-vh" | "-vv" => {
                let v = number(k + 1, w)?;
                if w == "-vh" {
                    vh = v
                } else {
                    vv = v
                }
                k += 1;
            }
            "-vs" | "-vl" | "-vo" | "-va" => {
                if number(k + 1, w)? != 0.0 {
                    return Err(format!(
                        "{w}: view shift, lift and clipping are not rendered"
                    ));
                }
                k += 1;
            }
            "-vf" => return Err("-vf: give the view file with --vf".into()),
            _ if w.starts_with("-v") => {
                return Err(format!("{w}: not a view option Lambert reads"))
            }
            _ => {}
        }
        k += 1;
    }
    Ok(Options {
        kind,
        vp,
        vd,
        vu,
        vh,
        vv,
    })
}

/// The projection of view type `kind` with view sizes `vh` and `vv`, each within what the
/// type allows.
fn projection(kind: char, vh: f64, vv: f64) -> std::result::Result<Projection, String> {
    let limit = match kind {
        'v' => 180.0,
        'l' => f64::INFINITY,
        'a' => 360.0,
        _ => 180.0,
    };
    for (name, v) in [("-vh", vh), ("-vv", vv)] {
        if !(v > 0.0 && (v < limit || (kind != 'v' && v <= limit))) {
            return Err(format!("{name} {v} must be in (0, {limit})"));
        }
    }
    Ok(match kind {
        'v' => Projection::Perspective {
            yfov: vv.to_radians(),
        },
        'l' => Projection::Orthographic { ymag: 0.5 * vv },
        'a' => Projection::Angular {
            fov: vv.to_radians(),
        },
        _ => {
            if vv != 180.0 {
                return Err(format!(
                    "-vth with -vv {vv}: a hemispherical view spans 180 degrees"
                ));
            }
            Projection::Hemispherical
        }
    })
}

/// The view in the Radiance view file at `path` (`.vf`).
///
/// # Errors
/// The file cannot be read, or its view is malformed (naming the file).
pub fn read_view_file(path: &Path) -> Result<View> {
    let text = super::read_text(path)?;
    parse(&text).map_err(|message| Error::Invalid {
        path: path.to_path_buf(),
        place: "view".into(),
        message,
    })
}
