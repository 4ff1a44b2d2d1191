//! The checks a glTF passes before it is read: its limits, its header, version and references, the
//! gltf crate's validation, and what its node graph would instance.

use crate::error::Warning;
use gltf::mesh::Mode;

/// World coordinates beyond this many metres from the origin are refused: `f32` (Embree's
/// precision) resolves about 1 m there, and every value that feeds a ray must stay finite
/// through the bake's arithmetic (10,000 km; a building, a campus or a city fits many times).
pub const MAX_COORDINATE_M: f64 = 1e7;

/// Triangles a scene may instance in all, counted from the accessors before any is read: a
/// node graph that lists a child twice on each of 40 levels instances a mesh 2^40 times.
/// Fifty million is fifty times the largest scene measured on this machine (the office block,
/// 1.02 M triangles, 8 GB at medium).
pub const MAX_TRIANGLES: u64 = 50_000_000;

/// Nodes deeper than this under a root are refused (the traversal recurses once a level).
pub const MAX_NODE_DEPTH: usize = 1000;

/// Accessor elements at most (2^28): a sparse accessor without a buffer view declares its count
/// freely, and the crate allocates it whole.
pub const MAX_ACCESSOR_COUNT: usize = 1 << 28;

/// Light intensity (cd) or illuminance (lux) at most: the Sun gives about 1.3e5 lux, the
/// brightest lamps about 1e7 cd; past 1e15 a light's flux overflows `f32` outputs.
pub const MAX_LIGHT_VALUE: f64 = 1e15;

/// glTF 2.x only: `asset.version` "2.0" (any minor version reads as 2.0, glTF 2.0 3.2) and no
/// `minVersion` past 2.0.
pub(super) fn check_version(asset: &gltf::json::Asset) -> std::result::Result<(), String> {
    let major = |v: &str| v.split('.').next().and_then(|m| m.parse::<u32>().ok());
    if major(&asset.version) != Some(2) {
        return Err(format!(
            "asset.version is \"{}\": Lambert reads glTF 2.0 (convert a glTF 1.0 file with a tool such as gltf-pipeline)",
            asset.version
        ));
    }
    if let Some(min) = &asset.min_version {
        if min.as_str() != "2.0" {
            return Err(format!(
                "asset.minVersion is \"{min}\": Lambert reads glTF 2.0"
            ));
        }
    }
    Ok(())
}

/// Every mesh primitive's accessor and material indices in range, before the crate's
/// validation reads them unchecked.
pub(super) fn check_references(root: &gltf::json::Root) -> std::result::Result<(), String> {
    let (accessors, materials) = (root.accessors.len(), root.materials.len());
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let place = format!("meshes[{m}].primitives[{p}]");
            let attributes = primitive.attributes.iter().map(|(key, index)| {
                let name = match key {
                    gltf::json::validation::Checked::Valid(s) => s.to_string(),
                    gltf::json::validation::Checked::Invalid => "attribute".into(),
                };
                (format!("attributes.{name}"), index.value())
            });
            let targets = primitive
                .targets
                .iter()
                .flatten()
                .enumerate()
                .flat_map(|(t, target)| {
                    [
                        ("POSITION", &target.positions),
                        ("NORMAL", &target.normals),
                        ("TANGENT", &target.tangents),
                    ]
                    .into_iter()
                    .filter_map(move |(name, index)| {
                        index.map(|i| (format!("targets[{t}].{name}"), i.value()))
                    })
                });
            let indices = primitive
                .indices
                .map(|i| ("indices".to_string(), i.value()));
            for (what, index) in attributes.chain(targets).chain(indices) {
                if index >= accessors {
                    return Err(format!(
                        "{place}.{what}: accessor {index} does not exist (the file has {accessors})"
                    ));
                }
            }
            if let Some(material) = primitive.material.map(|i| i.value()) {
                if material >= materials {
                    return Err(format!(
                        "{place}.material: material {material} does not exist (the file has {materials})"
                    ));
                }
            }
        }
    }
    Ok(())
}

/// What the scene would instance, counted from the JSON before any data is read: node chains
/// deeper than `MAX_NODE_DEPTH`, more than `MAX_TRIANGLES` triangles in all, or an accessor of
/// more than `MAX_ACCESSOR_COUNT` elements are refused (the place and the message).
pub(super) fn check_budget(document: &gltf::Document) -> std::result::Result<(), (String, String)> {
    check_accessor_counts(document)?;
    let triangles = triangles_under(document)?;
    let roots = root_nodes(document);
    let total = roots
        .iter()
        .fold(0u64, |sum, &k| sum.saturating_add(triangles[k]));
    if total > MAX_TRIANGLES {
        return Err((
            "nodes".into(),
            format!(
                "the node graph instances {total} triangles, more than Lambert takes ({MAX_TRIANGLES}): are nodes listed as children more than once?"
            ),
        ));
    }
    Ok(())
}

/// Every accessor within `MAX_ACCESSOR_COUNT`, and its sparse values within its count.
fn check_accessor_counts(document: &gltf::Document) -> std::result::Result<(), (String, String)> {
    for accessor in document.accessors() {
        if accessor.count() > MAX_ACCESSOR_COUNT {
            return Err((
                format!("accessors[{}]", accessor.index()),
                format!(
                    "count {} is more than Lambert reads from one accessor ({MAX_ACCESSOR_COUNT})",
                    accessor.count()
                ),
            ));
        }
        if let Some(sparse) = accessor.sparse() {
            if sparse.count() > accessor.count() {
                return Err((
                    format!("accessors[{}].sparse", accessor.index()),
                    format!(
                        "{} sparse values for an accessor of {} elements",
                        sparse.count(),
                        accessor.count()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Per node, the triangles instanced under it, counted children first (an explicit stack:
/// the graph may be a deep chain or have cycles); a chain deeper than `MAX_NODE_DEPTH` or a
/// cycle is refused.
// Long: one explicit-stack walk of the node graph; its states, depths and counts share the loop.
fn triangles_under(document: &gltf::Document) -> std::result::Result<Vec<u64>, (String, String)> {
    let mesh_triangles: Vec<u64> = document
        .meshes()
        .map(|m| {
            m.primitives()
                .map(|p| {
                    let count = p
                        .indices()
                        .or_else(|| p.get(&gltf::Semantic::Positions))
                        .map_or(0, |a| a.count() as u64);
                    count / 3 + u64::from(!matches!(p.mode(), Mode::Triangles)) * count
                })
                .sum()
        })
        .collect();
    let n = document.nodes().len();
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let (mut triangles, mut depth) = (vec![0u64; n], vec![0usize; n]);
    let mut state = vec![0u8; n]; // 0 unseen, 1 on the stack, 2 done
    for start in 0..n {
        if state[start] != 0 {
            continue;
        }
        let mut stack = vec![(start, false)];
        while let Some((k, children_done)) = stack.pop() {
            if children_done {
                let node = &nodes[k];
                let mut t = node.mesh().map_or(0, |m| mesh_triangles[m.index()]);
                let mut d = 0;
                for c in node.children() {
                    t = t.saturating_add(triangles[c.index()]);
                    d = d.max(depth[c.index()] + 1);
                }
                triangles[k] = t;
                depth[k] = d;
                state[k] = 2;
                if d > MAX_NODE_DEPTH {
                    return Err((
                        format!("nodes[{k}]"),
                        format!("the node hierarchy is more than {MAX_NODE_DEPTH} levels deep"),
                    ));
                }
                continue;
            }
            if state[k] == 2 {
                continue;
            }
            state[k] = 1;
            stack.push((k, true));
            for c in nodes[k].children() {
                match state[c.index()] {
                    0 => stack.push((c.index(), false)),
                    1 => {
                        return Err((
                            format!("nodes[{k}]"),
                            "the node hierarchy has a cycle".into(),
                        ))
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(triangles)
}

/// The nodes the scene is walked from, by index, each as often as it is listed: the default
/// scene's, or the first scene's, or every node that is no other's child when the file has no
/// scene.
pub(super) fn root_nodes(document: &gltf::Document) -> Vec<usize> {
    match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => scene.nodes().map(|r| r.index()).collect(),
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for node in document.nodes() {
                for c in node.children() {
                    is_child[c.index()] = true;
                }
            }
            (0..is_child.len()).filter(|&k| !is_child[k]).collect()
        }
    }
}

/// The gltf crate subtracts header sizes without checking them; refuse short or inconsistent
/// GLB headers before it sees them.
pub(super) fn check_glb_header(bytes: &[u8]) -> std::result::Result<(), String> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    if bytes.len() < 20 {
        return Err(format!(
            "GLB file is {} bytes, shorter than its 20-byte headers",
            bytes.len()
        ));
    }
    let declared = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    if declared < 20 || declared > bytes.len() {
        return Err(format!(
            "GLB header declares {declared} bytes but the file has {}",
            bytes.len()
        ));
    }
    let json_len = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
    if 20 + json_len > declared {
        return Err(format!(
            "GLB JSON chunk of {json_len} bytes runs past the file"
        ));
    }
    Ok(())
}

/// The glTF crate's validation, except that a POSITION accessor without `min`/`max` (required
/// by the spec, but only a bounding box Lambert computes itself) is a warning, not a refusal.
pub(super) fn validate(
    document: &gltf::Document,
    warnings: &mut Vec<Warning>,
) -> std::result::Result<(), String> {
    use gltf::json::validation::{Error as V, Validate};
    let root = document.as_json();
    let mut errors: Vec<(String, V)> = Vec::new();
    root.validate(root, gltf::json::Path::new, &mut |path, error| {
        errors.push((path().to_string(), error))
    });
    let (bounds, fatal): (Vec<_>, Vec<_>) = errors.into_iter().partition(|(path, e)| {
        matches!(e, V::Missing)
            && path.contains("POSITION")
            && (path.ends_with(".min") || path.ends_with(".max"))
    });
    for (path, _) in bounds.iter().filter(|(p, _)| p.ends_with(".min")) {
        warnings.push(Warning::new(
            path.trim_end_matches(".min"),
            "POSITION has no min/max bounds (required by glTF 2.0); computed from the data",
        ));
    }
    if fatal.is_empty() {
        return Ok(());
    }
    let mut parts: Vec<String> = fatal
        .iter()
        .take(4)
        .map(|(p, e)| format!("{p}: {e}"))
        .collect();
    if fatal.len() > 4 {
        parts.push(format!("and {} more", fatal.len() - 4));
    }
    Err(format!("invalid glTF: {}", parts.join("; ")))
}

pub(super) fn describe_gltf_error(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Validation(errors) => {
            let mut parts: Vec<String> = errors
                .iter()
                .take(4)
                .map(|(p, err)| format!("{p}: {err}"))
                .collect();
            if errors.len() > 4 {
                parts.push(format!("and {} more", errors.len() - 4));
            }
            format!("invalid glTF: {}", parts.join("; "))
        }
        gltf::Error::Deserialize(e) => format!("malformed glTF JSON: {e}"),
        other => format!("cannot read glTF: {other}"),
    }
}
