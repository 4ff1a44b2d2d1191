//! The memory budget (`--max-memory`): the bake says what it will need before it allocates,
//! and refuses with an error naming the stage instead of being killed by the system.
//!
//! The bake's memory is the elements' (the mesh, each element's seven direct-light samples and
//! their cache, the solution and the baked vertices) plus the links' (the form-factor rows,
//! then the symmetric matrix built from them and its transpose). Both are linear, and
//! `Report::memory` prints the measured values of every bake so that the model can be checked.
//! Measured on the Radiance office at medium (143,569 elements, 29.7 M links, peak 1,072 MB):
//! 1,530 bytes per element up to the form factors, 30.7 bytes per link at their peak, 0.70
//! links per hemisphere ray; at draft, 4,850 to 5,090 bytes per element (blocks of 1 to 8
//! copies, `cargo bench --bench scale`: the direct-light samples and their cache weigh more
//! against the fewer links); the project's Cornell box, 2,630, 34 and 1.19. Since session 10
//! the refinement's point cache keeps its samples in a list, not in the hash table: 2,530
//! bytes per element on the office at medium, 2,820 to 3,190 at draft (blocks of 1 to 8
//! copies; 3,130 for the 6 x 5 block of a million triangles), 2,410 on the conference room at
//! medium, 2,270 on the side office with a sky, 2,170 on the Cornell box. The constants below
//! are rounded up from the worst of these.
//!
//! Two checks use them: after the base mesh (its elements, each with its share of links, must
//! fit; refinement then stops at the number that fits, with a warning), and before the form
//! factors, from the rays each element will cast (`form_factor::ray_budget`).

use crate::error::{Error, Result};

/// Bytes per element up to the form factors (measured: 2,170 to 3,190; see the module's notes).
pub const ELEMENT_BYTES: u64 = 3_600;

/// Peak bytes per link while the form factors are built (each element's pairs, 8 bytes; their
/// cells on the links between clusters, 12; `K` and `K^T` with their weights, 12 each; the
/// balanced links, 8). The budget prices the form factors per hemisphere ray, `LINKS_PER_RAY
/// * LINK_BYTES` = 32 bytes a ray: measured on the office at medium, 0.70 links a ray at 31
/// bytes before clusters (22 bytes a ray) and 0.41 at 41 with them (17 bytes a ray: fewer
/// links, each with the pairs it gathered behind it while it is built).
pub const LINK_BYTES: u64 = 32;

/// Links per hemisphere ray, as priced (measured: 0.41 on the office at medium with clusters,
/// 0.70 without; 1.19 on the project's Cornell box without clusters, whose few elements' rays
/// find more pairs from both ends; the bound is 2).
pub const LINKS_PER_RAY: f64 = 1.0;

/// An element's bytes with its share of links, `rays_per_element` hemisphere rays.
pub fn per_element_bytes(rays_per_element: f64) -> f64 {
    ELEMENT_BYTES as f64 + LINKS_PER_RAY * rays_per_element * LINK_BYTES as f64
}

/// Share of the memory available at the start that the default budget takes.
pub const DEFAULT_SHARE: f64 = 0.9;

/// Peak resident memory of this process so far (`VmHWM`), bytes; 0 where unknown.
pub fn peak_bytes() -> u64 {
    proc_status_kb("/proc/self/status", "VmHWM:") * 1024
}

/// Resident memory of this process now (`VmRSS`), bytes; 0 where unknown.
pub fn resident_bytes() -> u64 {
    proc_status_kb("/proc/self/status", "VmRSS:") * 1024
}

/// Memory the system could give without swapping (`MemAvailable`), bytes; 0 where unknown.
pub fn available_bytes() -> u64 {
    proc_status_kb("/proc/meminfo", "MemAvailable:") * 1024
}

/// A `key: N kB` line of a kernel status file (the one place outside `io` that reads a file:
/// the kernel's, no user's).
fn proc_status_kb(path: &str, key: &str) -> u64 {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .unwrap_or(0)
}

/// The budget of one bake, bytes of resident memory.
#[derive(Debug, Clone, Copy)]
pub struct Budget {
    pub limit_bytes: u64,
}

impl Budget {
    /// `max_memory_bytes` as asked (0: `DEFAULT_SHARE` of what is available now, or no limit
    /// where that is unknown).
    pub fn new(max_memory_bytes: u64) -> Budget {
        let limit_bytes = if max_memory_bytes > 0 {
            max_memory_bytes
        } else {
            match available_bytes() {
                0 => u64::MAX,
                a => resident_bytes() + (a as f64 * DEFAULT_SHARE) as u64,
            }
        };
        Budget { limit_bytes }
    }

    /// The most elements that fit beside what is resident now, each with its share of links
    /// (`rays_per_element` hemisphere rays).
    pub fn max_elements(&self, rays_per_element: f64) -> usize {
        let free = self.limit_bytes.saturating_sub(resident_bytes()) as f64;
        (free / per_element_bytes(rays_per_element)).min(usize::MAX as f64 / 2.0) as usize
    }

    /// Refuse `stage` if `more_bytes` beside what is resident now would pass the limit.
    pub fn check(&self, stage: &str, more_bytes: u64, what: String) -> Result<()> {
        let need = resident_bytes().saturating_add(more_bytes);
        if need <= self.limit_bytes {
            return Ok(());
        }
        Err(Error::Memory {
            stage: stage.into(),
            need_bytes: need,
            limit_bytes: self.limit_bytes,
            what,
        })
    }
}

/// A size as the command line takes it: bytes, or with a suffix `K`, `M`, `G`, `T` (powers of
/// 1024; `KB`, `MiB` and the like too).
pub fn parse_size(text: &str) -> std::result::Result<u64, String> {
    let t = text.trim();
    let digits = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(digits);
    let value: f64 = number
        .parse()
        .map_err(|_| format!("'{text}' is not a size (say 8G, 1500M or a number of bytes)"))?;
    let scale = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 1u64,
        "K" | "KB" | "KIB" => 1 << 10,
        "M" | "MB" | "MIB" => 1 << 20,
        "G" | "GB" | "GIB" => 1 << 30,
        "T" | "TB" | "TIB" => 1 << 40,
        u => return Err(format!("'{text}': unknown unit '{u}' (K, M, G or T)")),
    };
    let bytes = value * scale as f64;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("'{text}' is not a usable size"));
    }
    Ok(bytes as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_as_the_command_line_gives_them() {
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("1500M"), Ok(1500 << 20));
        assert_eq!(parse_size("1.5 GiB"), Ok(3 << 29));
        assert_eq!(parse_size("4096"), Ok(4096));
        assert!(parse_size("-1G").is_err());
        assert!(parse_size("8Q").is_err());
        assert!(parse_size("0").is_err());
        assert!(parse_size("").is_err());
    }

    #[test]
    fn a_budget_refuses_what_would_pass_it() {
        let b = Budget {
            limit_bytes: resident_bytes() + (1 << 20),
        };
        assert!(b.check("test", 1 << 10, "a kilobyte".into()).is_ok());
        let e = b.check("test", 1 << 30, "a gigabyte".into()).unwrap_err();
        assert!(e.to_string().contains("a gigabyte"), "{e}");
        assert!(b.max_elements(256.0) < 1000);
    }
}
