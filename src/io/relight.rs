//! A baked file relit: its light groups' parts (`_LUMINANCE_G<k>`, `_ILLUMINANCE_G<k>`, see
//! `io::baked`) recombined with new factors, without solving anything.
//!
//! The radiosity solution is linear in the sources (`radiosity::groups`), so the light of the
//! groups dimmed by `f_g` is `sum_g f_g L_g` at every vertex. The file is rewritten in place:
//! the same document and buffer with `_LUMINANCE`, `_ILLUMINANCE`, `_DAYLIGHT_FACTOR` and
//! `COLOR_0` recomputed (the display colours as a bake makes them, `bake::display_colors`),
//! each light's intensity and each emissive material's emission scaled by its group's factor,
//! and the factors, the mean illuminance
//! and the exposure in the asset's extras. Factors apply to the light as baked: relighting a
//! relit file starts again from the bake, not from its last factors.

use super::baked::{
    package, BakedFiles, ASSET_EXTRAS, DAYLIGHT_FACTOR, DISPLAY_COLOR, ILLUMINANCE, LIGHT_GROUP,
    LUMINANCE, SOURCE_MATERIAL,
};
use crate::error::{Error, Result};
use crate::radiosity::bake::{display_colors, Baked, BakedGroup};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// What a relight did: each group's factor, and the new mean illuminance.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Relit {
    /// Every group of the file with the factor it got (1 unless named).
    pub factors: Vec<(String, f64)>,
    /// Area-weighted mean illuminance over the baked surfaces, lux.
    pub mean_illuminance_lux: f64,
    /// Vertices relit.
    pub vertices: usize,
}

/// The baked file at `input` relit by `factors` (group name to factor, at least 0; groups not
/// named keep 1), as the files for `output`.
///
/// # Errors
/// The file cannot be read, is not a Lambert bake with light groups, or is malformed (naming the
/// accessor); a factor names no group of the file, or is negative or not finite.
pub fn relight(
    input: &Path,
    output: &Path,
    factors: &BTreeMap<String, f64>,
) -> Result<(BakedFiles, Relit)> {
    let (mut doc, mut bin) = read_document(input)?;
    let groups = group_list(&doc, input)?;
    let factor = group_factors(input, &groups, factors)?;
    let reference = doc["asset"]["extras"][ASSET_EXTRAS]["daylight_reference_lux"].as_f64();
    // Per primitive: its light recombined, written over the old values; kept as a `Baked` for
    // the summary and the display colours.
    let mut baked = Baked::default();
    let mut color_accessors = Vec::new();
    let relighting = Relighting {
        input,
        doc: &doc,
        groups: &groups,
        factor: &factor,
        reference,
    };
    let meshes = doc["meshes"].as_array().cloned().unwrap_or_default();
    for (m, mesh) in meshes.iter().enumerate() {
        for (p, prim) in mesh["primitives"]
            .as_array()
            .cloned()
            .unwrap_or_default()
            .iter()
            .enumerate()
        {
            let (color, group) = relighting.primitive(m, p, prim, &mut bin)?;
            color_accessors.push(color);
            baked.groups.push(group);
        }
    }
    let (colors, exposure) = display_colors(&baked);
    for (k, c) in color_accessors.iter().zip(&colors) {
        let flat: Vec<f32> = c.iter().flatten().copied().collect();
        write_floats(&doc, &mut bin, *k, &flat);
    }
    let mean = baked.summary().mean_lux;
    let extras = &mut doc["asset"]["extras"][ASSET_EXTRAS];
    extras["exposure_per_cd_m2"] = json!(exposure);
    extras["mean_illuminance_lux"] = json!(mean);
    if let Some(list) = extras["light_groups"].as_array_mut() {
        for (g, f) in list.iter_mut().zip(&factor) {
            g["factor"] = json!(f);
        }
    }
    relight_lights(&mut doc, &groups, &factor);
    let relit = Relit {
        factors: groups.iter().map(|g| g.0.clone()).zip(factor).collect(),
        mean_illuminance_lux: mean,
        vertices: baked.groups.iter().map(|g| g.positions.len()).sum(),
    };
    Ok((package(output, doc, bin)?, relit))
}

/// Each group's factor, in the file's order of groups: as named in `factors` (each name a
/// group of the file, each factor from 0 to 1e6), else 1.
fn group_factors(
    input: &Path,
    groups: &[(String, String, String)],
    factors: &BTreeMap<String, f64>,
) -> Result<Vec<f64>> {
    let invalid = |place: String, message: String| Error::Invalid {
        path: input.to_path_buf(),
        place,
        message,
    };
    let names = || {
        groups
            .iter()
            .map(|g| g.0.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (name, &f) in factors {
        if !groups.iter().any(|g| &g.0 == name) {
            return Err(invalid(
                format!("--group {name}"),
                format!(
                    "no light group of this name (the file's groups: {})",
                    names()
                ),
            ));
        }
        if !(f.is_finite() && (0.0..=1e6).contains(&f)) {
            return Err(invalid(
                format!("--group {name}"),
                format!("the factor must be a number from 0 to 1e6, got {f}"),
            ));
        }
    }
    Ok(groups
        .iter()
        .map(|g| factors.get(&g.0).copied().unwrap_or(1.0))
        .collect())
}

/// A baked file being relit: its document, its light groups (name, luminance and
/// illuminance attributes) and each group's factor.
struct Relighting<'a> {
    input: &'a Path,
    doc: &'a Value,
    groups: &'a [(String, String, String)],
    factor: &'a [f64],
    /// The daylight factors' reference illuminance, lux, if the bake had a sky.
    reference: Option<f64>,
}

impl Relighting<'_> {
    fn invalid(&self, place: String, message: String) -> Error {
        Error::Invalid {
            path: self.input.to_path_buf(),
            place,
            message,
        }
    }

    /// Accessor `k` of the primitive's attribute `a`, read as `width` floats a vertex.
    fn accessor(
        &self,
        attrs: &Value,
        place: &dyn Fn(&str) -> String,
        a: &str,
        width: usize,
        bin: &[u8],
    ) -> Result<(usize, Vec<f32>)> {
        let k = attrs[a]
            .as_u64()
            .map(|v| v as usize)
            .ok_or_else(|| self.invalid(place(a), "missing".into()))?;
        let values = read_floats(self.doc, bin, k, width)
            .map_err(|why| self.invalid(format!("{} (accessor {k})", place(a)), why))?;
        Ok((k, values))
    }

    /// Primitive `p` of mesh `m` relit in `bin`: every group's light times its factor, summed
    /// (and the daylight factors again, if it has them), written over its luminance,
    /// illuminance and daylight factor; the accessor of its display colours, to be written
    /// once all are known, and its light as a baked group.
    // Long: a primitive's attributes checked, recombined and written over in order, each refusal naming its accessor.
    fn primitive(
        &self,
        m: usize,
        p: usize,
        prim: &Value,
        bin: &mut [u8],
    ) -> Result<(usize, BakedGroup)> {
        let attrs = &prim["attributes"];
        let place = |a: &str| format!("meshes[{m}].primitives[{p}].attributes.{a}");
        let (_, positions) = self.accessor(attrs, &place, "POSITION", 3, bin)?;
        let count = positions.len() / 3;
        let (luminance, illuminance) = self.recombined(attrs, &place, count, bin)?;
        // Every attribute written over must hold one value a vertex.
        let sized = |a: &str, width: usize, bin: &[u8]| -> Result<usize> {
            let (k, values) = self.accessor(attrs, &place, a, width, bin)?;
            if values.len() != width * count {
                return Err(self.invalid(
                    place(a),
                    format!("holds {} values for {count} vertices", values.len() / width),
                ));
            }
            Ok(k)
        };
        let lk = sized(LUMINANCE, 3, bin)?;
        let ek = sized(ILLUMINANCE, 1, bin)?;
        let color = sized(DISPLAY_COLOR, 3, bin)?;
        write_floats(self.doc, bin, lk, &luminance);
        write_floats(self.doc, bin, ek, &illuminance);
        if attrs.get(DAYLIGHT_FACTOR).is_some() {
            let dk = sized(DAYLIGHT_FACTOR, 1, bin)?;
            let Some(reference) = self.reference.filter(|r| *r > 0.0) else {
                return Err(self.invalid(
                    "asset.extras.lambert.daylight_reference_lux".into(),
                    "missing: the daylight factors cannot be recomputed".into(),
                ));
            };
            let df: Vec<f32> = illuminance
                .iter()
                .map(|e| (100.0 * *e as f64 / reference) as f32)
                .collect();
            write_floats(self.doc, bin, dk, &df);
        }
        let indices = read_indices(self.doc, bin, prim["indices"].as_u64().unwrap_or(u64::MAX))
            .map_err(|why| self.invalid(format!("meshes[{m}].primitives[{p}].indices"), why))?;
        if indices.iter().any(|&i| i as usize >= count) {
            return Err(self.invalid(
                format!("meshes[{m}].primitives[{p}].indices"),
                format!("an index past the {count} vertices"),
            ));
        }
        let group = BakedGroup {
            positions: positions
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
            luminance: luminance
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
            illuminance,
            indices,
            ..Default::default()
        };
        Ok((color, group))
    }

    /// The primitive's luminance and illuminance: each group's times its factor, summed over
    /// the groups, none below 0.
    fn recombined(
        &self,
        attrs: &Value,
        place: &dyn Fn(&str) -> String,
        count: usize,
        bin: &[u8],
    ) -> Result<(Vec<f32>, Vec<f32>)> {
        let mut luminance = vec![0.0f32; 3 * count];
        let mut illuminance = vec![0.0f32; count];
        for (g, (_, l_name, e_name)) in self.groups.iter().enumerate() {
            let (_, l) = self.accessor(attrs, place, l_name, 3, bin)?;
            let (_, e) = self.accessor(attrs, place, e_name, 1, bin)?;
            if l.len() != 3 * count || e.len() != count {
                return Err(self.invalid(
                    place(l_name),
                    format!("holds {} values for {count} vertices", e.len()),
                ));
            }
            let f = self.factor[g] as f32;
            for (o, v) in luminance.iter_mut().zip(&l) {
                *o += f * v;
            }
            for (o, v) in illuminance.iter_mut().zip(&e) {
                *o += f * v;
            }
        }
        // One group taken alone may dip a hair below zero where the others' sampling noise
        // exceeds its light (its part is the whole's less theirs): no light is negative.
        luminance.iter_mut().for_each(|v| *v = v.max(0.0));
        illuminance.iter_mut().for_each(|v| *v = v.max(0.0));
        Ok((luminance, illuminance))
    }
}

/// The light groups of the baked file at `path` with the factors it was last relit by (1 as
/// baked).
///
/// # Errors
/// As `relight`.
pub fn groups(path: &Path) -> Result<Vec<(String, f64)>> {
    let (doc, _) = read_document(path)?;
    group_list(&doc, path)?;
    Ok(doc["asset"]["extras"][ASSET_EXTRAS]["light_groups"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|g| Some((g["name"].as_str()?.to_string(), g["factor"].as_f64()?)))
        .collect())
}

/// Each group's name and the attributes holding its part of the luminance and illuminance.
fn group_list(doc: &Value, path: &Path) -> Result<Vec<(String, String, String)>> {
    let groups: Vec<(String, String, String)> = doc["asset"]["extras"][ASSET_EXTRAS]
        ["light_groups"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|g| {
                    Some((
                        g["name"].as_str()?.to_string(),
                        g["luminance"].as_str()?.to_string(),
                        g["illuminance"].as_str()?.to_string(),
                    ))
                })
                .collect()
        })
        .unwrap_or_default();
    if groups.is_empty() {
        return Err(Error::Invalid {
            path: path.to_path_buf(),
            place: "asset.extras.lambert.light_groups".into(),
            message: "this file keeps no light groups to relight: bake it with two light groups or more, without --no-light-groups".into(),
        });
    }
    Ok(groups)
}

/// Each light node's light scaled by its group's factor, from its intensity as baked (and a
/// luminaire's `scale`, which a new import of the file reads); so too each emissive material's
/// emission in its source parameters.
fn relight_lights(doc: &mut Value, groups: &[(String, String, String)], factor: &[f64]) {
    let group_factor = |name: &str| groups.iter().position(|x| x.0 == name).map(|g| factor[g]);
    if let Some(materials) = doc["materials"].as_array_mut() {
        for m in materials {
            let Some(f) = m["extras"][LIGHT_GROUP].as_str().and_then(group_factor) else {
                continue;
            };
            if let Some(e) = m["extras"]["lambert_baked_emission"].as_array() {
                let scaled: Vec<f64> = e.iter().filter_map(Value::as_f64).map(|v| v * f).collect();
                if m["extras"][SOURCE_MATERIAL].is_object() {
                    m["extras"][SOURCE_MATERIAL]["emitted_luminance_cd_m2"] = json!(scaled);
                }
            }
        }
    }
    let nodes = doc["nodes"].as_array().cloned().unwrap_or_default();
    for (n, node) in nodes.iter().enumerate() {
        let Some(group) = node["extras"][LIGHT_GROUP].as_str() else {
            continue;
        };
        let Some(g) = groups.iter().position(|x| x.0 == group) else {
            continue;
        };
        let f = factor[g];
        if let Some(l) = node["extensions"]["KHR_lights_punctual"]["light"].as_u64() {
            let light = doc
                .pointer_mut(&format!("/extensions/KHR_lights_punctual/lights/{l}"))
                .filter(|v| v.is_object());
            if let Some(light) = light {
                if let Some(i) = light["extras"]["lambert_baked_intensity"].as_f64() {
                    light["intensity"] = json!(i * f);
                }
            }
        }
        if let Some(s) = node["extras"]["lambert_baked_scale"].as_array() {
            let scaled: Vec<f64> = s.iter().filter_map(Value::as_f64).map(|v| v * f).collect();
            doc["nodes"][n]["extras"]["scale"] = json!(scaled);
        }
    }
}

/// The JSON document and binary buffer of a `.glb`, or of a `.gltf` and the `.bin` beside it
/// that its first buffer names.
fn read_document(path: &Path) -> Result<(Value, Vec<u8>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let bad = |message: String| Error::Invalid {
        path: path.to_path_buf(),
        place: "file".into(),
        message,
    };
    let json_error = |e: serde_json::Error| bad(format!("the JSON does not parse: {e}"));
    if bytes.starts_with(b"glTF") {
        let word = |at: usize| -> Option<u32> {
            Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
        };
        let json_len = word(12).ok_or_else(|| bad("truncated GLB header".into()))? as usize;
        let json = bytes
            .get(20..20 + json_len)
            .ok_or_else(|| bad("the GLB's JSON chunk runs past the file".into()))?;
        let doc: Value = serde_json::from_slice(json).map_err(json_error)?;
        let at = 20 + json_len;
        let bin_len = word(at).unwrap_or(0) as usize;
        let bin = bytes
            .get(at + 8..at + 8 + bin_len)
            .ok_or_else(|| bad("the GLB's binary chunk runs past the file".into()))?
            .to_vec();
        return Ok((doc, bin));
    }
    let doc: Value = serde_json::from_slice(&bytes).map_err(json_error)?;
    let uri = doc["buffers"][0]["uri"]
        .as_str()
        .filter(|u| !u.contains(':') && !u.starts_with('/'))
        .ok_or_else(|| bad("its buffer is not a file beside it".into()))?;
    let bin_path = path.parent().unwrap_or(Path::new(".")).join(uri);
    let bin = std::fs::read(&bin_path).map_err(|e| Error::Io {
        path: bin_path,
        source: e,
    })?;
    Ok((doc, bin))
}

/// Where accessor `k`'s tightly packed values lie in the buffer: (offset, count of scalars).
fn span(
    doc: &Value,
    bin_len: usize,
    k: usize,
    width: usize,
    size: usize,
) -> std::result::Result<(usize, usize), String> {
    let a = &doc["accessors"][k];
    let count = a["count"].as_u64().ok_or("no count")? as usize;
    let view = &doc["bufferViews"][a["bufferView"].as_u64().ok_or("no buffer view")? as usize];
    if view["byteStride"]
        .as_u64()
        .is_some_and(|s| s as usize != width * size)
    {
        return Err("interleaved (a byte stride); Lambert writes packed values".into());
    }
    let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize
        + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    let scalars = count.checked_mul(width).ok_or("count too large")?;
    let end = scalars
        .checked_mul(size)
        .and_then(|b| b.checked_add(offset))
        .ok_or("count too large")?;
    let view_end = view["byteOffset"].as_u64().unwrap_or(0) as usize
        + view["byteLength"].as_u64().unwrap_or(0) as usize;
    if end > bin_len || end > view_end {
        return Err(format!(
            "runs past its buffer view or the buffer ({end} bytes)"
        ));
    }
    Ok((offset, scalars))
}

fn read_floats(
    doc: &Value,
    bin: &[u8],
    k: usize,
    width: usize,
) -> std::result::Result<Vec<f32>, String> {
    if doc["accessors"][k]["componentType"].as_u64() != Some(5126) {
        return Err("not 32-bit floats".into());
    }
    let (offset, n) = span(doc, bin.len(), k, width, 4)?;
    Ok(bin[offset..offset + 4 * n]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// Values over accessor `k` (read before with the same width, so its span is known good).
fn write_floats(doc: &Value, bin: &mut [u8], k: usize, values: &[f32]) {
    let width = match doc["accessors"][k]["type"].as_str() {
        Some("VEC3") => 3,
        _ => 1,
    };
    if let Ok((offset, n)) = span(doc, bin.len(), k, width, 4) {
        for (dst, v) in bin[offset..offset + 4 * n].chunks_exact_mut(4).zip(values) {
            dst.copy_from_slice(&v.to_le_bytes());
        }
    }
}

fn read_indices(doc: &Value, bin: &[u8], k: u64) -> std::result::Result<Vec<u32>, String> {
    let k = k as usize;
    let size = match doc["accessors"][k]["componentType"].as_u64() {
        Some(5125) => 4,
        Some(5123) => 2,
        Some(5121) => 1,
        _ => return Err("missing, or not unsigned integers".into()),
    };
    let (offset, n) = span(doc, bin.len(), k, 1, size)?;
    Ok(bin[offset..offset + size * n]
        .chunks_exact(size)
        .map(|b| match size {
            4 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            2 => u16::from_le_bytes([b[0], b[1]]) as u32,
            _ => b[0] as u32,
        })
        .collect())
}
