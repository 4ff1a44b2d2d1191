//! baseColorTexture averaged over each element (sRGB decoded): a quad whose texture is black on
//! its left half and white on its right half.

mod common;

use lambert::math::DVec3;
use serde_json::json;

#[test]
fn base_color_texture_is_averaged_per_element() {
    // A 64 x 64 texture: sRGB 0 for u < 0.5, sRGB 255 (linear 1) for u >= 0.5.
    let (w, h) = (64u32, 64u32);
    let mut pixels = Vec::new();
    for _y in 0..h {
        for x in 0..w {
            let v = if x < w / 2 { 0u8 } else { 255u8 };
            pixels.extend_from_slice(&[v, v, v]);
        }
    }
    let mut png = Vec::new();
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&pixels, w, h, image::ExtendedColorType::Rgb8)
        .unwrap();
    // A 1 x 1 m quad in the floor plane facing up, uv = (x, z), and an emissive panel above it.
    let positions: [f32; 12] = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0];
    let uvs: [f32; 8] = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0];
    let indices: [u32; 6] = [0, 1, 2, 0, 2, 3];
    let panel: [f32; 9] = [0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0];
    let mut blob: Vec<u8> = Vec::new();
    for v in positions.iter().chain(&uvs).chain(&panel) {
        blob.extend(v.to_le_bytes());
    }
    let idx_offset = blob.len();
    for i in indices {
        blob.extend(i.to_le_bytes());
    }
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"mesh": 1}],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 3, "material": 0}]},
            {"primitives": [{"attributes": {"POSITION": 2}, "material": 1}]}
        ],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0, "baseColorTexture": {"index": 0}}},
            {"emissiveFactor": [1.0, 1.0, 1.0]}
        ],
        "textures": [{"source": 0}],
        "images": [{"uri": format!("data:image/png;base64,{}", common::base64(&png))}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 0.0, 1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 1.0, 0.0], "max": [1.0, 1.0, 1.0]},
            {"bufferView": 3, "componentType": 5125, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 32},
            {"buffer": 0, "byteOffset": 80, "byteLength": 36},
            {"buffer": 0, "byteOffset": idx_offset, "byteLength": 24}
        ],
        "buffers": [{"byteLength": blob.len(), "uri": format!("data:application/octet-stream;base64,{}", common::base64(&blob))}]
    });
    let dir = std::env::temp_dir().join(format!("lambert-texture-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("textured.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let imported = lambert::import(&path, &Default::default()).expect("textured scene");
    assert!(imported.warnings.is_empty(), "{:?}", imported.warnings);
    // Every side at the scene's diagonal, elements of 0.2 m at most.
    let scales = lambert::radiosity::scale::Scales::uniform(&imported.scene);
    let d = scales.stats.diagonal_m;
    let mesh = lambert::radiosity::mesh::Mesh::build(
        &imported.scene,
        &lambert::radiosity::mesh::MeshSettings {
            max_edge_share: 0.2 / d,
            min_edge_share: 1.4e-3 / d,
            max_depth: 8,
            crease_angle: 0.5,
        },
        &scales,
        &[],
        &[],
    );
    let floor: Vec<&lambert::radiosity::mesh::Element> = mesh
        .elements
        .iter()
        .filter(|e| e.normal.dot(DVec3::Y) > 0.9)
        .collect();
    assert!(floor.len() > 16);
    let (mut left, mut right) = (0, 0);
    for e in floor {
        let x = e.centroid.x;
        let (lo, hi) = e
            .corners
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                (lo.min(c.x), hi.max(c.x))
            });
        // Elements on the texture's border blend with the opposite edge (repeat wrapping, the
        // glTF default sampler, with bilinear filtering): leave them out.
        if lo < 1e-9 || hi > 1.0 - 1e-9 {
            continue;
        }
        if hi <= 0.5 - 1e-9 {
            assert!(
                e.reflectance.x < 1e-3,
                "left element at x {x}: {}",
                e.reflectance.x
            );
            left += 1;
        } else if lo >= 0.5 + 1e-9 {
            assert!(
                (e.reflectance.x - 0.8).abs() < 1e-3,
                "right element at x {x}: {}",
                e.reflectance.x
            );
            right += 1;
        } else {
            assert!(
                e.reflectance.x > 0.0 && e.reflectance.x < 0.8,
                "straddling element: {}",
                e.reflectance.x
            );
        }
    }
    assert!(left > 0 && right > 0, "left {left}, right {right}");
}
