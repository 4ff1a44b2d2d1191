//! The fuzz corpus and every past crash, replayed (issue 13): each file of `tests/fuzz/KIND/`
//! and `tests/fuzz/crashes/KIND/`, and the project's own models, points, study and weather
//! files, go through the reader the fuzz target `KIND` runs (`lambert::fuzz::read`), which
//! may refuse them but must not panic or break its promise (finite values within bounds for
//! everything that reaches a ray). New crashes found by `cargo fuzz` (docs/robustness.md) are
//! added under `crashes/` once fixed. Also a few thousand cheap mutations of each seed
//! (truncations, byte flips, spliced digits), seeded, so that this test fuzzes a little on
//! every run without the nightly toolchain.

use lambert::fuzz::{read, Input};
use std::path::{Path, PathBuf};

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// The seeds of `kind`: its corpus, its past crashes and the project's files of that kind.
fn seeds(kind: Input, folder: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = files_in(&root.join("tests/fuzz").join(folder));
    files.extend(files_in(&root.join("tests/fuzz/crashes").join(folder)));
    let ending = match kind {
        Input::Gltf => "gltf",
        Input::Points => "pts",
        Input::Study => "json",
        Input::Epw => "epw",
        Input::Ies => "ies",
        Input::Ldt => "ldt",
    };
    for dir in ["models", "docs", "models/luminaires"] {
        files.extend(
            files_in(&root.join(dir))
                .into_iter()
                .filter(|p| p.extension().is_some_and(|e| e == ending))
                .filter(|p| std::fs::metadata(p).is_ok_and(|m| m.len() < 64 * 1024)),
        );
    }
    files
}

/// Run the reader, turning a panic into a failure that names the input.
fn survives(kind: Input, bytes: &[u8], what: &str, failures: &mut Vec<String>) {
    if let Err(panic) = std::panic::catch_unwind(|| read(kind, bytes)) {
        let text = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        failures.push(format!("{kind:?} {what}: {text}"));
    }
}

/// xorshift64*: the mutations are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One mutation of `seed`: a cut, a flipped byte, a byte repeated, or a number replaced by an
/// extreme one (where inputs are text, numbers are where the bugs are).
fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    if b.is_empty() {
        return b;
    }
    for _ in 0..1 + rng.below(3) {
        let at = rng.below(b.len());
        match rng.below(4) {
            0 => b.truncate(at),
            1 => b[at] ^= 1 << rng.below(8),
            2 => {
                let v = b[at];
                b.insert(at, v);
            }
            _ => {
                const EXTREMES: [&str; 8] = [
                    "1e30",
                    "-1e308",
                    "NaN",
                    "0",
                    "-1",
                    "4294967295",
                    "1e-300",
                    "99999999999",
                ];
                if let Some(start) = (at..b.len()).find(|&k| b[k].is_ascii_digit()) {
                    let end = (start..b.len())
                        .find(|&k| !(b[k].is_ascii_digit() || b[k] == b'.'))
                        .unwrap_or(b.len());
                    let with = EXTREMES[rng.below(EXTREMES.len())].as_bytes();
                    b.splice(start..end, with.iter().copied());
                }
            }
        }
        if b.is_empty() {
            break;
        }
    }
    b
}

#[test]
fn the_corpus_and_every_past_crash_are_read_without_a_panic() {
    let mut failures = Vec::new();
    let mut count = 0;
    for (kind, folder) in Input::ALL {
        let files = seeds(kind, folder);
        assert!(!files.is_empty(), "no seeds for {kind:?}");
        for f in &files {
            survives(
                kind,
                &std::fs::read(f).unwrap(),
                &f.display().to_string(),
                &mut failures,
            );
            count += 1;
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
    println!("{count} files replayed");
}

#[test]
fn mutations_of_the_seeds_are_read_without_a_panic() {
    let mut failures = Vec::new();
    let mut rng = Rng(0x5EED_1A3B_E27D_0013);
    let mut count = 0;
    for (kind, folder) in Input::ALL {
        for f in seeds(kind, folder) {
            let seed = std::fs::read(&f).unwrap();
            // Large files (a year of weather) get fewer mutations: each read costs more.
            let n = if seed.len() > 16 * 1024 { 50 } else { 400 };
            for k in 0..n {
                let bytes = mutate(&seed, &mut rng);
                survives(
                    kind,
                    &bytes,
                    &format!("{} mutation {k}", f.display()),
                    &mut failures,
                );
                count += 1;
                if failures.len() > 20 {
                    break;
                }
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
    println!("{count} mutations read");
}
