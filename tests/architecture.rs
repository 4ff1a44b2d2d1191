//! The invariants of docs/ARCHITECTURE.md that the code's text can show, checked on `src/`:
//! only the formats and I/O module and the command line touch files, only the visibility
//! module names Embree, and every module imports only from the floors below it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, with its code (comments removed: docs may name what the code
/// must not use).
fn sources(dir: &Path) -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let code: String = std::fs::read_to_string(&path)
                    .unwrap()
                    .lines()
                    .map(|l| match l.find("//") {
                        // A `//` inside a string literal is rare in this code; none holds a
                        // path the checks below look for.
                        Some(i) => &l[..i],
                        None => l,
                    })
                    .collect::<Vec<_>>()
                    .join("\n");
                out.push((path.strip_prefix(dir).unwrap().to_path_buf(), code));
            }
        }
    }
    out.sort();
    out
}

/// The top-level module a file of `src/` belongs to (`radiosity` for radiosity/mesh.rs).
fn module_of(path: &Path) -> String {
    let first = path
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

#[test]
fn only_io_and_the_command_line_touch_files() {
    // What reads or writes the file system: std::fs, files opened directly, and the crates'
    // own file functions (the gltf crate's import reads buffers and images from disk; exr
    // writes to a path).
    let touching = [
        "std::fs",
        "fs::",
        "File::",
        "OpenOptions",
        " gltf::import(",
        "(gltf::import(",
        "gltf::Gltf::open",
        ".to_file(",
        "image::open",
    ];
    // The one exception: the memory budget and the report's peak memory read the kernel's
    // /proc/self/status and /proc/meminfo, which are no user's files.
    let allowed = |path: &Path| {
        let m = module_of(path);
        m == "io" || m == "cli" || m == "main" || path == Path::new("pipeline/memory.rs")
    };
    let mut found = Vec::new();
    for (path, code) in sources(Path::new("src")) {
        for token in touching {
            if code.contains(token) && !allowed(&path) {
                found.push(format!("{} uses {token}", path.display()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "file access outside io/ and cli/: {found:#?}"
    );
}

#[test]
fn only_visibility_names_embree() {
    // The crate is `embree3`; `Error::Embree` carries its messages as text.
    let found: Vec<String> = sources(Path::new("src"))
        .into_iter()
        .filter(|(path, code)| {
            code.contains("embree3") && path != Path::new("radiosity/visibility.rs")
        })
        .map(|(path, _)| path.display().to_string())
        .collect();
    assert!(
        found.is_empty(),
        "Embree named outside radiosity/visibility.rs: {found:?}"
    );
}

#[test]
fn modules_import_only_from_lower_floors() {
    // The floors of docs/ARCHITECTURE.md, ground first. A module may use its own floor's
    // other files only when they are its own module's.
    let floors: &[&[&str]] = &[
        &["error", "math", "cluster"],
        &["daylight"],
        &["scene"],
        &["radiosity"],
        &["pipeline"],
        &["annual", "render"],
        &["io"],
        &["study", "job"],
        &["fuzz"],
        &["lib"],
    ];
    let floor_of = |m: &str| floors.iter().position(|f| f.contains(&m));
    let mut wrong: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (path, code) in sources(Path::new("src")) {
        let me = module_of(&path);
        // The binary (main.rs, cli/) uses the library by its name, from above everything.
        let Some(my_floor) = floor_of(&me) else {
            assert!(
                me == "main" || me == "cli",
                "{} is on no floor",
                path.display()
            );
            continue;
        };
        for (i, _) in code.match_indices("crate::") {
            let rest = &code[i + "crate::".len()..];
            let used: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            // The crate root's re-exports (`crate::run`) are for users of the library: inside
            // it, a module names what it uses where it lives.
            let target = used;
            let Some(their_floor) = floor_of(&target) else {
                panic!(
                    "{} uses crate::{target}, which is on no floor",
                    path.display()
                );
            };
            if their_floor > my_floor || (their_floor == my_floor && target != me) {
                wrong
                    .entry(path.display().to_string())
                    .or_default()
                    .push(target);
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports from a floor above or beside: {wrong:#?}"
    );
}
