//! Photometric files read into a [`Photometry`]: IES LM-63 and EULUMDAT, each number checked and
//! a malformed file refused naming its line. The table and its interpolation are the scene's
//! (`scene::photometry`); reading the file from disk is `io::luminaires::read_photometry`.

mod fields;
mod ies;
mod ldt;

pub use ies::parse_ies;
pub use ldt::parse_ldt;

use crate::scene::photometry::{Photometry, PhotometryError};
use std::path::Path;

/// Parse the text of a photometric file read from `path`: EULUMDAT for a `.ldt` name, IES
/// LM-63 otherwise (`io::luminaires::read_photometry` reads the file).
///
/// # Errors
/// A malformed file, naming the line.
pub fn parse(text: &str, path: &Path) -> Result<Photometry, PhotometryError> {
    let ldt = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ldt"));
    if ldt {
        ldt::parse_ldt(text, path)
    } else {
        ies::parse_ies(text, path)
    }
}

#[cfg(test)]
#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A type C file with axial symmetry, `I(gamma) = 1000 cos(gamma)` below the horizon.
    fn cosine_ies() -> String {
        let angles: Vec<String> = (0..=18).map(|k| format!("{}", 5 * k)).collect();
        let values: Vec<String> = (0..=18)
            .map(|k| {
                format!(
                    "{:.6}",
                    1000.0 * (5.0 * k as f64).to_radians().cos().max(0.0)
                )
            })
            .collect();
        format!(
            "IESNA:LM-63-2002\n[TEST] cosine\n[MANUFAC] Lambert\nTILT=NONE\n1 -1 1 19 1 1 2 0 0 0\n1 1 40\n{}\n0\n{}\n",
            angles.join(" "),
            values.join(" ")
        )
    }

    #[test]
    fn a_cosine_distribution_reads_back_and_integrates_to_pi_i0() {
        let p = parse_ies(&cosine_ies(), Path::new("cos.ies")).unwrap();
        for g in [0.0, 12.5, 33.0, 61.0, 89.0] {
            let want = 1000.0 * f64::to_radians(g).cos();
            for c in [0.0, 47.0, 200.0] {
                assert!((p.intensity(g, c) - want).abs() < 5e-4 * 1000.0, "{g} {c}");
            }
        }
        assert_eq!(p.intensity(120.0, 0.0), 0.0);
        // A Lambertian downlight: Phi = pi I0.
        assert!(
            (p.flux_lm() / (PI * 1000.0) - 1.0).abs() < 2e-3,
            "{}",
            p.flux_lm()
        );
        assert_eq!(p.watts, Some(40.0));
        assert_eq!(p.label, "Lambert");
    }

    #[test]
    fn quadrant_and_bilateral_tables_are_mirrored() {
        // I = 100 + C (degrees) over 0..90, quadrant symmetry: I(C) = I(180 - C) = I(180 + C).
        let text = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 4 1 2 0 0 0\n1 1 0\n0 90\n0 30 60 90\n100 100 130 130 160 160 190 190\n";
        let p = parse_ies(text, Path::new("q.ies")).unwrap();
        for (c, want) in [
            (30.0, 130.0),
            (150.0, 130.0),
            (210.0, 130.0),
            (330.0, 130.0),
            (90.0, 190.0),
            (270.0, 190.0),
        ] {
            assert!(
                (p.intensity(0.0, c) - want).abs() < 1e-9,
                "C {c}: {}",
                p.intensity(0.0, c)
            );
        }
    }

    #[test]
    fn factors_and_tilt_apply() {
        let text = "IESNA:LM-63-1995\nTILT=INCLUDE\n1\n3\n0 45 90\n1 0.9 0.5\n2 1000 2 2 1 1 2 0.6 0.6 0\n0.5 0.8 30\n0 90\n0\n100 50\n";
        let p = parse_ies(text, Path::new("t.ies")).unwrap();
        // 100 x multiplier 2 x ballast 0.5 x ballast-lamp factor 0.8 (1995 revision).
        assert!((p.intensity(0.0, 0.0) - 80.0).abs() < 1e-9);
        assert!((p.tilt_factor(22.5) - 0.95).abs() < 1e-12);
        assert_eq!(p.lamp_lumens, Some(2000.0));
    }

    /// A EULUMDAT file with axial symmetry: one plane, `I = 500, 250` cd/klm at 0 and 90
    /// degrees, 2,000 lm of lamps.
    fn axial_ldt() -> Vec<String> {
        let mut l: Vec<String> = [
            "maker", "1", "1", "1", "0", "2", "90", "r", "name", "n", "f", "d",
        ]
        .map(String::from)
        .to_vec();
        l.extend(
            [
                "600", "600", "80", "500", "500", "10", "10", "10", "10", "100", "80", "1", "0",
                "1",
            ]
            .map(String::from),
        );
        l.extend(["2", "LED", "2000", "4000", "90", "30"].map(String::from));
        l.extend((0..10).map(|_| "0.5".to_string()));
        l.extend(["0", "0", "90", "500", "250"].map(String::from));
        l
    }

    #[test]
    fn a_eulumdat_file_reads_in_cd_per_klm_of_its_lamps() {
        let p = parse_ldt(&axial_ldt().join("\n"), Path::new("a.ldt")).unwrap();
        assert!((p.intensity(0.0, 123.0) - 1000.0).abs() < 1e-9);
        assert!((p.intensity(90.0, 0.0) - 500.0).abs() < 1e-9);
        assert_eq!(p.watts, Some(30.0));
        assert_eq!(p.lamp_lumens, Some(2000.0));
        assert!((p.opening_m[0] - 0.5).abs() < 1e-12);
        let mut bad = axial_ldt();
        bad[23] = "abc".into();
        let e = parse_ldt(&bad.join("\n"), Path::new("a.ldt")).unwrap_err();
        assert_eq!(e.line, 24, "{e}");
        assert!(
            e.to_string().starts_with("a.ldt:24: conversion factor"),
            "{e}"
        );
        let short = axial_ldt()[..40].join("\n");
        let e = parse_ldt(&short, Path::new("a.ldt")).unwrap_err();
        assert!(e.message.contains("ends before line"), "{e}");
    }

    #[test]
    fn malformed_files_name_the_line() {
        let cases = [
            ("IESNA:LM-63-2002\n[TEST]\n", 2, "no TILT"),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 0\n0 x\n0\n1 1\n",
                5,
                "'x' is not a number",
            ),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 0\n0 90\n0\n1\n",
                7,
                "ends before a candela value",
            ),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 2 2 0 0 0\n1 1 0\n0 90\n0\n1 1\n",
                3,
                "type B",
            ),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 0\n90 0\n0\n1 1\n",
                5,
                "must increase",
            ),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 0\n0 90\n0\n1 -1\n",
                7,
                "negative",
            ),
            ("IESNA:LM-63-2002\nTILT=lamp.tlt\n", 2, "tilt file"),
        ];
        for (text, line, says) in cases {
            let e = parse_ies(text, Path::new("bad.ies")).unwrap_err();
            assert_eq!(e.line, line, "{e}");
            assert!(e.message.contains(says), "{e}");
            assert!(
                e.to_string().starts_with(&format!("bad.ies:{line}: ")),
                "{e}"
            );
        }
    }
}
