//! A study's cases side by side over the ranks of an MPI run (cargo feature `mpi`).
//!
//! The cases of a study are independent bakes of one scene. Inside a bake the ranks split its
//! rows (`cluster::map_rows`), but some of a bake is repeated on every rank (the links, the
//! solve), so that split stops paying at a few ranks. Cases do not share that limit: with `P`
//! ranks and `C` cases, the ranks form `min(P, C)` parts of consecutive ranks
//! (`cluster::in_parts`), case `i` runs on part `i mod parts`, and inside a part its ranks split
//! the bake's rows as before. A case's outcome does not depend on the ranks that made it (see
//! `cluster`), so the files are the single process's, byte for byte.
//!
//! Each part's first rank sends its cases to rank 0 (the run's writer) as bytes: the case's
//! report, viewer page and warnings as JSON (serde_json's `float_roundtrip` reads every number
//! back to the same bits), then its files as they were staged. Rank 0 stages them in case order.

use super::report::CaseReport;
use crate::cluster;
use crate::error::{Error, Result, Warning};
use crate::io::{Captured, OutputDir};
use std::path::{Path, PathBuf};

/// What a case leaves for the report beside its files.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct CaseDone {
    /// The case's report.
    pub report: CaseReport,
    /// The bake as a viewer page, for the HTML report.
    pub viewer: Option<String>,
    /// The case's warnings, each named by the case.
    pub warnings: Vec<Warning>,
}

/// How many parts the ranks form for `cases` cases: one (the whole run together) for a single
/// process or fewer than two cases.
pub fn parts_for(cases: usize) -> usize {
    if cases < 2 {
        1
    } else {
        cases.min(cluster::size())
    }
}

/// Run the cases `apart` (the study's indices, in order) over `parts` parts of the ranks:
/// `run(k, out)` makes case `k` and stages its files in `out`. At rank 0 the outcomes of all of
/// them, in order, with their files staged in `out`; empty on the other ranks. Every rank calls
/// it at the same point.
///
/// # Errors
/// A case failed on some rank (every rank returns the lowest failing rank's error), or a file
/// cannot be staged at rank 0.
pub fn run_apart(
    parts: usize,
    apart: &[usize],
    out: &mut OutputDir,
    study_path: &Path,
    run: impl Fn(usize, &mut OutputDir) -> Result<CaseDone>,
) -> Result<Vec<(usize, CaseDone)>> {
    let ranks = cluster::size();
    let leader = |i: usize| cluster::share_of(i % parts, parts, ranks).start;
    let me = cluster::rank();
    let made = cluster::in_parts(parts, |part| -> Result<Vec<Vec<u8>>> {
        let mut made = Vec::new();
        for (i, &k) in apart.iter().enumerate().filter(|(i, _)| i % parts == part) {
            let mut capture = out.capture();
            let done = run(k, &mut capture)?;
            if leader(i) == me {
                let bytes = encode(&done, &capture.into_captured());
                // Refuse here, on the rank that made it, what could not be read at rank 0.
                decode(&bytes, study_path)?;
                made.push(bytes);
            }
        }
        Ok(made)
    });
    let made = cluster::agree_with(made, |e| e.to_string(), Error::OtherRank)?;
    let mut made = made.into_iter();
    let mut received = Vec::new();
    for (i, &k) in apart.iter().enumerate() {
        let from = leader(i);
        let bytes = match (from == me, cluster::is_root()) {
            (true, true) => made.next(),
            (true, false) => {
                if let Some(bytes) = made.next() {
                    cluster::send_to_root(&bytes);
                }
                None
            }
            (false, true) => Some(cluster::receive_at_root(from)),
            (false, false) => None,
        };
        if let Some(bytes) = bytes {
            let (done, files) = decode(&bytes, study_path)?;
            out.stage_captured(files)?;
            received.push((k, done));
        }
    }
    Ok(received)
}

/// A case as bytes: the length of its JSON, the JSON, the number of files, and each file as
/// its path's length, path, kept flag, length and bytes (lengths little-endian u64).
fn encode(done: &CaseDone, files: &[Captured]) -> Vec<u8> {
    let json = serde_json::to_vec(done).unwrap_or_default();
    let mut bytes = Vec::with_capacity(
        json.len() + files.iter().map(|f| f.bytes.len() + 64).sum::<usize>() + 16,
    );
    let put = |b: &[u8], bytes: &mut Vec<u8>| {
        bytes.extend_from_slice(&(b.len() as u64).to_le_bytes());
        bytes.extend_from_slice(b);
    };
    put(&json, &mut bytes);
    bytes.extend_from_slice(&(files.len() as u64).to_le_bytes());
    for f in files {
        put(f.path.as_os_str().as_encoded_bytes(), &mut bytes);
        bytes.push(u8::from(f.kept));
        put(&f.bytes, &mut bytes);
    }
    bytes
}

/// The case `encode` wrote.
///
/// # Errors
/// The bytes are cut short, or the report does not read back (a number that is not finite
/// becomes JSON's `null`, which no number field takes).
fn decode(bytes: &[u8], study_path: &Path) -> Result<(CaseDone, Vec<Captured>)> {
    let broken = |message: String| Error::Invalid {
        path: study_path.to_path_buf(),
        place: "a case sent between ranks".into(),
        message,
    };
    let mut r = Reader { bytes, at: 0 };
    let cut = |r: &Reader| broken(format!("cut short at byte {} of {}", r.at, bytes.len()));
    let json = r.piece().ok_or_else(|| cut(&r))?;
    let done: CaseDone = serde_json::from_slice(json).map_err(|e| {
        broken(format!(
            "its report does not read back ({e}); a number in it that is not finite is \
             written as null"
        ))
    })?;
    let count = r.length().ok_or_else(|| cut(&r))?;
    let mut files = Vec::new();
    for _ in 0..count {
        let file = (|| {
            let path = path_of(r.piece()?);
            let kept = r.take(1)?[0] != 0;
            let bytes = r.piece()?.to_vec();
            Some(Captured { path, bytes, kept })
        })();
        files.push(file.ok_or_else(|| cut(&r))?);
    }
    Ok((done, files))
}

/// Reads `encode`'s pieces in turn.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let piece = self.bytes.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(piece)
    }

    fn length(&mut self) -> Option<usize> {
        let b: [u8; 8] = self.take(8)?.try_into().ok()?;
        usize::try_from(u64::from_le_bytes(b)).ok()
    }

    /// A length, then that many bytes.
    fn piece(&mut self) -> Option<&'a [u8]> {
        let n = self.length()?;
        self.take(n)
    }
}

/// A path from the bytes `as_encoded_bytes` gave on a rank of the same run (the same program
/// on the same platform).
#[cfg(unix)]
fn path_of(bytes: &[u8]) -> PathBuf {
    use std::os::unix::ffi::OsStrExt;
    PathBuf::from(std::ffi::OsStr::from_bytes(bytes))
}

#[cfg(not(unix))]
fn path_of(bytes: &[u8]) -> PathBuf {
    PathBuf::from(String::from_utf8_lossy(bytes).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::report::{CaseBake, PointsReport};

    /// A case whose numbers are awkward for a decimal round trip: thirds, a subnormal, the
    /// largest finite number.
    fn case(average: f64) -> CaseDone {
        let mut illuminance =
            crate::study::metrics::stats(&[1.0 / 3.0, 2.0 / 3.0, 5e-324], "lx", &[0.1]);
        illuminance.average = average;
        CaseDone {
            report: CaseReport {
                name: "night: \"pendant\"".into(),
                sky: crate::study::file::SkySpec::None,
                time: None,
                sun: None,
                perez: None,
                electric_light: true,
                unobstructed_sky_horizontal_lux: None,
                daylight_factor_reference_lux: Some(f64::MAX),
                grids: Vec::new(),
                points: vec![PointsReport {
                    name: "desk".into(),
                    points: 3,
                    illuminance,
                    daylight_factor: None,
                }],
                museum: Vec::new(),
                glare: Vec::new(),
                surfaces: Vec::new(),
                bake: CaseBake {
                    elements: 7,
                    links: 1 << 40,
                    total_seconds: 0.1 + 0.2,
                    rays: u64::MAX,
                    rays_per_second: 1e300,
                    peak_memory_bytes: 0,
                    residual: 1e-17,
                    converged: true,
                    energy_relative_error: 2.220446049250313e-16,
                    energy: Default::default(),
                    stages: Vec::new(),
                    skipped: vec!["specular".into()],
                },
            },
            viewer: Some("<html>\u{e9}</html>".into()),
            warnings: vec![Warning::new("materials[0]", "clamped")],
        }
    }

    fn files() -> Vec<Captured> {
        vec![
            Captured {
                path: "out/a plan.png".into(),
                bytes: (0..=255).collect(),
                kept: true,
            },
            Captured {
                path: "out/empty.csv".into(),
                bytes: Vec::new(),
                kept: false,
            },
        ]
    }

    #[test]
    fn a_case_reads_back_to_the_same_bits() {
        let bytes = encode(&case(1.0 / 3.0), &files());
        let (done, back) = decode(&bytes, Path::new("s.json")).unwrap();
        assert_eq!(back, files());
        assert_eq!(
            serde_json::to_vec(&done).unwrap(),
            serde_json::to_vec(&case(1.0 / 3.0)).unwrap()
        );
        let s = &done.report.points[0].illuminance;
        assert_eq!(s.average.to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!(s.minimum.to_bits(), 5e-324f64.to_bits());
        assert_eq!(encode(&done, &back), bytes);
    }

    #[test]
    fn cut_or_unreadable_bytes_are_refused_with_their_place() {
        let bytes = encode(&case(0.5), &files());
        for cut in 0..bytes.len() {
            let e = decode(&bytes[..cut], Path::new("s.json")).unwrap_err();
            assert!(e.to_string().contains("a case sent between ranks"), "{e}");
        }
        // A number that is not finite becomes JSON's null, which no number field reads.
        let e = decode(&encode(&case(f64::NAN), &[]), Path::new("s.json")).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
    }
}
