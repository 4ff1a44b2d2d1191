//! What the fuzz targets (`fuzz/`, cargo-fuzz) and the corpus replay (`tests/fuzz_corpus.rs`)
//! run on arbitrary bytes: one reader of each input kind, and the promise each keeps. A reader
//! may refuse the bytes with an error; it may not panic, abort, allocate without bound or hang,
//! and what it accepts must be safe for what follows: every value that reaches a ray is finite
//! and within `gltf::MAX_COORDINATE_M` (Embree aborts on a non-finite ray), every sensor
//! direction a unit vector. A broken promise panics here, which the fuzzer reports as a crash.

use crate::error::Result;
use crate::io::gltf::{ImportOptions, MAX_COORDINATE_M};
use crate::scene::light::Light;
use std::path::Path;

/// The kinds of input file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// A `.gltf` or `.glb` scene (by its first bytes), imported.
    Gltf,
    /// A sensor points file.
    Points,
    /// A study file (JSON with comments), parsed into its schema.
    Study,
    /// An EnergyPlus weather file.
    Epw,
    /// An IES LM-63 photometric file.
    Ies,
    /// A EULUMDAT photometric file.
    Ldt,
}

impl Input {
    /// Every kind, with the folder its corpus lives in under `tests/fuzz/`.
    pub const ALL: [(Input, &'static str); 6] = [
        (Input::Gltf, "gltf"),
        (Input::Points, "points"),
        (Input::Study, "study"),
        (Input::Epw, "epw"),
        (Input::Ies, "ies"),
        (Input::Ldt, "ldt"),
    ];
}

/// Read `bytes` as `input`, then check the promise on what was accepted (a panic if broken).
///
/// # Errors
/// The reader's refusal, as a user would see it.
pub fn read(input: Input, bytes: &[u8]) -> Result<()> {
    match input {
        Input::Gltf => read_gltf(bytes),
        Input::Points => read_points(bytes),
        Input::Study => read_study(bytes),
        Input::Epw => {
            let text = String::from_utf8_lossy(bytes);
            let weather = crate::io::epw::parse_epw(&text, Path::new("fuzz.epw"))?;
            assert!(!weather.hours.is_empty());
            Ok(())
        }
        Input::Ies | Input::Ldt => read_photometry(input, bytes),
    }
}

/// A glTF's every vertex and light within `MAX_COORDINATE_M` and finite, and its materials.
fn read_gltf(bytes: &[u8]) -> Result<()> {
    let name = if bytes.starts_with(b"glTF") {
        "fuzz.glb"
    } else {
        "fuzz.gltf"
    };
    let options = ImportOptions {
        require_light: false,
        ..Default::default()
    };
    let imported = crate::io::gltf::import_bytes(bytes, Path::new(name), &options)?;
    let inside = |p: crate::math::DVec3| p.is_finite() && p.abs().max_element() <= MAX_COORDINATE_M;
    for t in &imported.scene.triangles {
        assert!(
            t.positions.iter().all(|&p| inside(p)),
            "vertex {:?}",
            t.positions
        );
    }
    for l in &imported.scene.lights {
        let (position, direction, value) = match *l {
            Light::Point {
                position,
                intensity_cd,
            } => (position, crate::math::DVec3::Z, intensity_cd),
            Light::Spot {
                position,
                direction,
                intensity_cd,
                ..
            } => (position, direction, intensity_cd),
            Light::Directional {
                direction,
                illuminance_lux,
                ..
            } => (crate::math::DVec3::ZERO, direction, illuminance_lux),
            Light::Goniometric {
                position,
                nadir,
                scale,
                ..
            } => (position, nadir, scale),
        };
        assert!(
            inside(position) && direction.is_finite() && value.is_finite(),
            "{l:?}"
        );
    }
    for m in &imported.scene.materials {
        assert!(
            m.emission.is_finite() && m.reflectance.is_finite(),
            "{}",
            m.name
        );
    }
    Ok(())
}

/// A points file's sensors inside the world and facing unit directions.
fn read_points(bytes: &[u8]) -> Result<()> {
    let text = String::from_utf8_lossy(bytes);
    for s in crate::io::points::parse(&text, Path::new("fuzz.pts"))? {
        assert!(s.position.is_finite() && s.position.abs().max_element() <= MAX_COORDINATE_M);
        assert!(
            (s.direction.length() - 1.0).abs() < 1e-9,
            "{:?}",
            s.direction
        );
    }
    Ok(())
}

/// A study file read as `lambert study` reads it.
fn read_study(bytes: &[u8]) -> Result<()> {
    let text = String::from_utf8_lossy(bytes);
    let path = Path::new("fuzz.json");
    let value = serde_json::from_str(&crate::study::file::strip_comments(&text)).map_err(|e| {
        crate::error::Error::Invalid {
            path: path.to_path_buf(),
            place: format!("line {} column {}", e.line(), e.column()),
            message: e.to_string(),
        }
    })?;
    crate::study::file::parse(value, path)?;
    Ok(())
}

/// A photometric file's flux and intensities finite and not negative.
fn read_photometry(input: Input, bytes: &[u8]) -> Result<()> {
    let text = String::from_utf8_lossy(bytes);
    let refused = |e: crate::scene::photometry::PhotometryError| crate::error::Error::Invalid {
        path: e.file.clone(),
        place: format!("line {}", e.line),
        message: e.message,
    };
    let p = if input == Input::Ies {
        crate::io::photometry::parse_ies(&text, Path::new("fuzz.ies"))
    } else {
        crate::io::photometry::parse_ldt(&text, Path::new("fuzz.ldt"))
    }
    .map_err(refused)?;
    // What reaches the direct light: finite, non-negative intensities everywhere.
    assert!(p.flux.is_finite() && p.flux >= 0.0, "flux {}", p.flux);
    for k in 0..64 {
        let (g, c) = (k as f64 * 2.9, k as f64 * 5.7);
        let i = p.intensity(g, c);
        assert!(i.is_finite() && i >= 0.0, "I({g}, {c}) = {i}");
    }
    Ok(())
}
