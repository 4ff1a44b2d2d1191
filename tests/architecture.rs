//! The invariants of docs/ARCHITECTURE.md that the code's text can show, checked on `src/`:
//! only the formats and I/O module and the command line touch files, only the visibility
//! module names Embree, every module imports only from the floors below it, no two files of a
//! folder import each other in a circle, and files and functions stay a size one can read
//! (no file over 800 lines, no function over 100, one over 60 says why on a `Long:` line of
//! the comments above it, and no function takes more than six parameters: more want a
//! parameter struct).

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

/// `src` with comments, string and character literals blanked (each character a space, lines
/// kept), so that braces and words inside them count for nothing.
fn blank_literals(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = b.to_vec();
    let blank = |out: &mut Vec<u8>, from: usize, to: usize| {
        for c in &mut out[from..to] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
    };
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            let end = b[i..]
                .iter()
                .position(|&c| c == b'\n')
                .map_or(b.len(), |k| i + k);
            blank(&mut out, i, end);
            i = end;
        } else if b[i..].starts_with(b"/*") {
            let end = (i + 2..b.len().saturating_sub(1))
                .find(|&k| b[k..].starts_with(b"*/"))
                .map_or(b.len(), |k| k + 2);
            blank(&mut out, i, end);
            i = end;
        } else if b[i] == b'r'
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
            && b[i + 1..].iter().take_while(|&&c| c == b'#').count() < 8
            && b.get(i + 1 + b[i + 1..].iter().take_while(|&&c| c == b'#').count()) == Some(&b'"')
        {
            let hashes = b[i + 1..].iter().take_while(|&&c| c == b'#').count();
            let mut close = vec![b'"'];
            close.extend(std::iter::repeat_n(b'#', hashes));
            let body = i + 2 + hashes;
            let end = (body..b.len())
                .find(|&k| b[k..].starts_with(&close))
                .map_or(b.len(), |k| k + close.len());
            blank(&mut out, i, end);
            i = end;
        } else if b[i] == b'"' {
            let mut k = i + 1;
            while k < b.len() && b[k] != b'"' {
                k += if b[k] == b'\\' { 2 } else { 1 };
            }
            blank(&mut out, i + 1, k.min(b.len()));
            i = k + 1;
        } else if b[i] == b'\'' {
            // A character literal ('x', '\n', '\u{..}'), not a lifetime ('a).
            let len = if b.get(i + 1) == Some(&b'\\') {
                b[i + 2..].iter().position(|&c| c == b'\'').map(|k| k + 3)
            } else if b.get(i + 2) == Some(&b'\'') {
                Some(3)
            } else {
                None
            };
            match len {
                Some(n) => {
                    blank(&mut out, i, i + n);
                    i += n;
                }
                None => i += 1,
            }
        } else {
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Every `fn` keyword of `code` (blanked by `blank_literals`): the name after it (empty for a
/// function pointer type), where the keyword is, and where the name starts.
fn fn_keywords(code: &str) -> Vec<(String, usize, usize)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(k) = code[i..].find("fn ").map(|k| k + i) {
        i = k + 3;
        if k > 0 && (b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'_') {
            continue;
        }
        let name: String = code[i..]
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        out.push((name, k, i));
    }
    out
}

/// Every function with a body in `src` (blanked by `blank_literals`): its name, the line its
/// `fn` is on (0-based), and its length in lines, from that line to its closing brace.
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let line_of = |k: usize| b[..k].iter().filter(|&&c| c == b'\n').count();
    for (name, k, i) in fn_keywords(code) {
        if name.is_empty() {
            continue;
        }
        // The body's brace, past the signature's parentheses, brackets and generics; a `;`
        // first is a declaration (a trait's method without a body).
        let (mut depth, mut j) = (0i32, i);
        let open = loop {
            match b.get(j) {
                None => break None,
                Some(b'(' | b'[' | b'<') => depth += 1,
                Some(b')' | b']') => depth -= 1,
                Some(b'>') if b[j - 1] != b'-' && b[j - 1] != b'=' => depth -= 1,
                Some(b';') if depth <= 0 => break None,
                Some(b'{') if depth <= 0 => break Some(j),
                _ => {}
            }
            j += 1;
        };
        let Some(open) = open else { continue };
        let mut depth = 0;
        let mut close = open;
        for (k, &c) in b.iter().enumerate().skip(open) {
            match c {
                b'{' => depth += 1,
                b'}' => {
                    depth -= 1;
                    if depth == 0 {
                        close = k;
                        break;
                    }
                }
                _ => {}
            }
        }
        let first = line_of(k);
        out.push((name, first, line_of(close) - first + 1));
    }
    out
}

/// The parameters of every function in `code` (blanked by `blank_literals`) that takes more
/// than six, `self` counted: its name and the line its `fn` is on (0-based).
fn long_parameter_lists(code: &str) -> Vec<(String, usize)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    for (name, k, i) in fn_keywords(code) {
        // The parameter list: from the first `(` after the name (past any generics) to its
        // match; parameters are its top-level commas' pieces.
        let Some(open) = code[i..].find('(').map(|o| o + i) else {
            continue;
        };
        let (mut depth, mut count, mut any) = (0i32, 0usize, false);
        for (j, &c) in b.iter().enumerate().skip(open) {
            match c {
                b'(' | b'[' | b'{' | b'<' => depth += 1,
                b')' | b']' | b'}' => depth -= 1,
                b'>' if b[j - 1] != b'-' && b[j - 1] != b'=' => depth -= 1,
                b',' if depth == 1 => count += 1,
                c if depth == 1 && !c.is_ascii_whitespace() => any = true,
                _ => {}
            }
            if depth == 0 {
                // A trailing comma ends the last parameter, not a new one.
                let trailing = code[open..j].trim_end().ends_with(',');
                let params = if any {
                    count + 1 - usize::from(trailing)
                } else {
                    0
                };
                if params > 6 {
                    out.push((name.clone(), code[..k].matches('\n').count()));
                }
                break;
            }
        }
    }
    out
}

/// The comment and attribute lines right above line `at` of `text`.
fn comments_above(lines: &[&str], at: usize) -> Vec<String> {
    lines[..at]
        .iter()
        .rev()
        .map(|l| l.trim())
        .take_while(|l| l.starts_with("//") || l.starts_with("#["))
        .map(str::to_string)
        .collect()
}

/// Files of `src/` with their raw text, for the size checks (tests files of a folder, such as
/// radiosity/direct/tests.rs, are tests and not counted).
fn raw_sources() -> Vec<(PathBuf, String)> {
    sources(Path::new("src"))
        .into_iter()
        .map(|(p, _)| {
            let text = std::fs::read_to_string(Path::new("src").join(&p)).unwrap();
            (p, text)
        })
        .collect()
}

#[test]
fn files_and_functions_fit_a_reader() {
    let mut long_files = Vec::new();
    let mut long_functions = Vec::new();
    let mut unexplained = Vec::new();
    let mut allowances = Vec::new();
    for (path, text) in raw_sources() {
        let tests_file = path.file_name().is_some_and(|n| n == "tests.rs");
        let lines: Vec<&str> = text.lines().collect();
        if !tests_file && lines.len() > 800 {
            long_files.push(format!("{} ({} lines)", path.display(), lines.len()));
        }
        if text.contains("too_many_arguments") {
            allowances.push(path.display().to_string());
        }
        for (name, at) in long_parameter_lists(&blank_literals(&text)) {
            allowances.push(format!("{}:{} {name}", path.display(), at + 1));
        }
        for (name, at, length) in functions(&blank_literals(&text)) {
            let place = format!("{}:{} {name} ({length} lines)", path.display(), at + 1);
            if length > 100 {
                long_functions.push(place);
            } else if length > 60
                && !comments_above(&lines, at)
                    .iter()
                    .any(|l| l.contains("Long:"))
            {
                unexplained.push(place);
            }
        }
    }
    assert!(
        long_files.is_empty(),
        "files over 800 lines: {long_files:#?}"
    );
    assert!(
        long_functions.is_empty(),
        "functions over 100 lines: {long_functions:#?}"
    );
    assert!(
        unexplained.is_empty(),
        "functions over 60 lines without a `Long:` line saying why: {unexplained:#?}"
    );
    assert!(
        allowances.is_empty(),
        "functions of more than six parameters, or too_many_arguments allowed (a parameter struct reads better): {allowances:#?}"
    );
}

#[test]
fn no_two_files_of_a_folder_import_each_other_in_a_circle() {
    // Within each folder, a file's `super::sibling` paths are its arrows; a circle among them
    // (a -> b -> a) means neither can be read, or moved, without the other.
    let mut folders: BTreeMap<PathBuf, BTreeMap<String, Vec<String>>> = BTreeMap::new();
    for (path, text) in raw_sources() {
        let folder = path.parent().unwrap_or(Path::new("")).to_path_buf();
        let me = path.file_stem().unwrap().to_string_lossy().to_string();
        if me == "mod" || folder.as_os_str().is_empty() {
            continue;
        }
        let code = blank_literals(&text);
        // The arrows of the code, not of its tests.
        let code = code.split("#[cfg(test)]").next().unwrap_or("");
        let mut uses = Vec::new();
        for (i, _) in code.match_indices("super::") {
            let name: String = code[i + "super::".len()..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            let sibling = Path::new("src").join(&folder).join(format!("{name}.rs"));
            let sibling_dir = Path::new("src").join(&folder).join(&name);
            if name != me && (sibling.exists() || sibling_dir.is_dir()) && !uses.contains(&name) {
                uses.push(name);
            }
        }
        folders.entry(folder).or_default().insert(me, uses);
    }
    let mut circles = Vec::new();
    for (folder, graph) in &folders {
        // Depth-first search for a back edge.
        fn visit(
            n: &str,
            graph: &BTreeMap<String, Vec<String>>,
            state: &mut BTreeMap<String, u8>,
            path: &mut Vec<String>,
            found: &mut Vec<String>,
        ) {
            state.insert(n.to_string(), 1);
            path.push(n.to_string());
            for m in graph.get(n).into_iter().flatten() {
                match state.get(m.as_str()).copied().unwrap_or(0) {
                    0 => visit(m, graph, state, path, found),
                    1 => {
                        let start = path.iter().position(|p| p == m).unwrap_or(0);
                        found.push(format!("{} -> {m}", path[start..].join(" -> ")));
                    }
                    _ => {}
                }
            }
            path.pop();
            state.insert(n.to_string(), 2);
        }
        let mut state = BTreeMap::new();
        let mut found = Vec::new();
        for n in graph.keys() {
            if !state.contains_key(n.as_str()) {
                visit(n, graph, &mut state, &mut Vec::new(), &mut found);
            }
        }
        for f in found {
            circles.push(format!("src/{}: {f}", folder.display()));
        }
    }
    assert!(circles.is_empty(), "circles between files: {circles:#?}");
}
