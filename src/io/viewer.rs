//! `lambert view`: a baked file as one self-contained HTML page (`viewer.html`, plain WebGL2,
//! no library): orbit, pan and zoom, the glTF's cameras as bookmarks, display colour or false
//! colour of illuminance or luminance (linear or log, with a legend) or of any further channel
//! the bake carries (the year's daylight autonomy, UDI bands, exposure), and a click reads the
//! surface's values, interpolated from the triangle's corners as the bake stores them. The bake is embedded (base64 float arrays): the page fetches nothing, so it
//! opens from `file://` and can be mailed.
//!
//! Plain WebGL2 rather than three.js: the page draws one unlit triangle list with per-vertex
//! values and reads a clicked point; three.js (about 600 KB minified) would be most of the
//! page and a pinned npm dependency for CI to install, for nothing the page needs.

use crate::math::luminance;
use crate::render::RenderScene;
use crate::scene::Projection;
use serde_json::json;

const TEMPLATE: &str = include_str!("viewer.html");

/// A study's sensor points shown over the model (a grid and its readings): coloured on the
/// surfaces' scale when the model shows the same quantity, and read on a click.
#[derive(Debug, Clone)]
pub struct Overlay {
    /// Its name, as the page lists it.
    pub name: String,
    /// The name of the page's field its values are of (`illuminance`), and their unit.
    pub field: String,
    /// The unit of its values.
    pub unit: String,
    /// Its points, metres.
    pub points: Vec<[f64; 3]>,
    /// Its values.
    pub values: Vec<f64>,
}

/// The page of `scene`, titled `title`.
pub fn page(scene: &RenderScene, title: &str) -> String {
    page_with(scene, title, &[])
}

/// The page of `scene`, titled `title`, with `overlays` of sensor points.
// Long: the page's parts (the bake's buffers, cameras, channels, overlays) written in the order the page reads them.
pub fn page_with(scene: &RenderScene, title: &str, overlays: &[Overlay]) -> String {
    let n = scene.triangles.len();
    let (mut positions, mut lux, mut lum) = (
        Vec::with_capacity(9 * n),
        Vec::with_capacity(3 * n),
        Vec::with_capacity(3 * n),
    );
    for (t, (l, e)) in scene
        .triangles
        .iter()
        .zip(scene.luminance.iter().zip(&scene.illuminance))
    {
        for k in 0..3 {
            positions.extend(t[k].to_array().map(|v| v as f32));
            lux.push(e[k] as f32);
            lum.push(luminance(l[k]) as f32);
        }
    }
    // Display colour: the bake's COLOR_0, sRGB-encoded for the canvas.
    let exposure = crate::radiosity::bake::display_exposure(lum.iter().map(|&y| y as f64));
    let colour: Vec<f32> = scene
        .luminance
        .iter()
        .flat_map(|l| l.iter().copied())
        .flat_map(|c| {
            c.to_array().map(|v| {
                super::image::srgb_encode(crate::radiosity::bake::display_value(v, exposure)) as f32
            })
        })
        .collect();
    let bytes =
        |v: &[f32]| super::base64(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for t in &scene.triangles {
        for p in t {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let cameras: Vec<_> = scene
        .cameras
        .iter()
        .filter_map(|c| match c.projection {
            Projection::Perspective { yfov } => Some(json!({
                "name": c.name, "position": c.position.to_array(), "forward": c.forward.to_array(), "yfov": yfov
            })),
            _ => None,
        })
        .collect();
    let mut fields = vec![
        json!({"name": "illuminance", "unit": "lx", "values": bytes(&lux), "range": null}),
        json!({"name": "luminance", "unit": "cd/m2", "values": bytes(&lum), "range": null}),
    ];
    for c in &scene.channels {
        let values: Vec<f32> = c.values.iter().flatten().copied().collect();
        fields.push(
            json!({"name": c.name, "unit": c.unit, "values": bytes(&values), "range": c.range}),
        );
    }
    let overlays: Vec<_> = overlays
        .iter()
        .map(|o| {
            json!({
                "name": o.name, "field": o.field, "unit": o.unit,
                "points": bytes(&o.points.iter().flat_map(|p| p.map(|v| v as f32)).collect::<Vec<f32>>()),
                "values": bytes(&o.values.iter().map(|&v| v as f32).collect::<Vec<f32>>()),
            })
        })
        .collect();
    let data = json!({
        "positions": bytes(&positions),
        "fields": fields,
        "overlays": overlays,
        "colour": bytes(&colour),
        "bounds": [lo, hi],
        "cameras": cameras,
    });
    let safe_title = title
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    TEMPLATE
        .replace("__TITLE__", &safe_title)
        // Inside a script: no "</" may end it early (a camera's name).
        .replace("__DATA__", &data.to_string().replace("</", "<\\/"))
}
