//! The files a glTF names: its buffers (external, embedded or `data:` URIs) and what no output may
//! overwrite.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The files a glTF at `path` consists of: itself, the buffer and image files it names (not
/// `data:` URIs) and its luminaires' photometry files, as far as its JSON can be read; what
/// no output may overwrite.
///
/// Under MPI only rank 0 reads the file again: only it checks the outputs (`io::Outputs`).
pub fn files_of(path: &Path) -> Vec<PathBuf> {
    let mut files = vec![path.to_path_buf()];
    if !crate::cluster::is_root() {
        return files;
    }
    let Ok(bytes) = std::fs::read(path) else {
        return files;
    };
    let json = if bytes.starts_with(b"glTF") && bytes.len() >= 20 {
        let length = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
        bytes.get(20..20usize.saturating_add(length)).unwrap_or(&[])
    } else {
        &bytes[..]
    };
    let Ok(document) = serde_json::from_slice::<serde_json::Value>(json) else {
        return files;
    };
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    for list in ["buffers", "images"] {
        for item in document[list].as_array().into_iter().flatten() {
            if let Some(uri) = item["uri"].as_str().filter(|u| !u.starts_with("data:")) {
                files.push(base.join(percent_decode(uri)));
            }
        }
    }
    // Luminaires' photometry files (`extras.photometry` on nodes and lights).
    let lights = &document["extensions"]["KHR_lights_punctual"]["lights"];
    for item in document["nodes"]
        .as_array()
        .into_iter()
        .flatten()
        .chain(lights.as_array().into_iter().flatten())
    {
        if let Some(file) = item["extras"]["photometry"].as_str() {
            files.push(base.join(file));
        }
    }
    files
}

/// The buffers' bytes: the GLB's binary chunk, `data:` URIs, and files beside the glTF (read by
/// rank 0 alone under MPI, `io::read_input`), each at least its declared length and padded to
/// a multiple of 4 bytes (as accessors' alignment expects; the gltf crate does the same).
pub(super) fn load_buffers(
    path: &Path,
    base: &Path,
    gltf: &gltf::Gltf,
) -> Result<Vec<gltf::buffer::Data>> {
    let mut buffers = Vec::new();
    for buffer in gltf.document.buffers() {
        let place = format!("buffers[{}]", buffer.index());
        let invalid = |message: String| Error::Invalid {
            path: path.to_path_buf(),
            place: place.clone(),
            message,
        };
        let mut data = match buffer.source() {
            gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => {
                let file = base.join(percent_decode(uri));
                read_referenced(&file).map_err(|e| {
                    invalid(match e {
                        Referenced::Missing => {
                            format!("buffer file '{}' is missing", file.display())
                        }
                        Referenced::Unreadable(text) => {
                            format!("cannot read buffer file '{}': {text}", file.display())
                        }
                    })
                })?
            }
            source => {
                gltf::buffer::Data::from_source_and_blob(source, None, &mut gltf.blob.clone())
                    .map_err(|e| invalid(format!("cannot load buffer data: {e}")))?
                    .0
            }
        };
        if data.len() < buffer.length() {
            return Err(invalid(format!(
                "buffer declares {} bytes but its data has {}",
                buffer.length(),
                data.len()
            )));
        }
        data.resize(data.len().next_multiple_of(4), 0);
        buffers.push(gltf::buffer::Data(data));
    }
    Ok(buffers)
}

/// Why a file a glTF names could not be read.
pub(super) enum Referenced {
    /// Missing, or not a regular file (a device such as /dev/zero, or a folder, would be read
    /// without end).
    Missing,
    Unreadable(String),
}

/// A file a glTF names (a buffer or an image), read by rank 0 alone under MPI.
pub(super) fn read_referenced(file: &Path) -> std::result::Result<Vec<u8>, Referenced> {
    const MISSING: &str = "\u{0}missing";
    crate::cluster::read_at_root(|| {
        if !file.is_file() {
            return Err(MISSING.into());
        }
        std::fs::read(file).map_err(|e| e.to_string())
    })
    .map_err(|text| match text.as_str() {
        MISSING => Referenced::Missing,
        _ => Referenced::Unreadable(text),
    })
}

pub(super) fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        // From the bytes, not a slice of the string: "%é" would cut a character in two.
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(hi), Some(lo)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((hi * 16 + lo) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
