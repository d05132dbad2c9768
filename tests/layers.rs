//! The layout guard: the crate's layers depend only on the layers below them, and
//! no files or folders import each other in a cycle (ARCHITECTURE.md).
//!
//! It reads every `src/**/*.rs`, strips comments and literals, collects the module
//! paths each file names (`use` trees, `crate::`/`super::`/`self::` paths and
//! paths through a child module), resolves each to the file that defines the
//! deepest module named, and checks:
//! 1. the layer order of the top-level folders ([`LAYERS`]);
//! 2. no cycle among the files, nor among the entries (files and sub-folders) of
//!    any one folder once each entry is collapsed to a node.
//!
//! Test modules count like any other code: a test may not reach up a layer either.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Top-level folders of `src/`, lowest first; a folder may use only those before it.
const LAYERS: [&str; 6] = ["model", "engine", "analysis", "io", "protocol", "commands"];

/// A module path from the crate root (`["engine", "forces", "law_loop"]`).
type ModPath = Vec<String>;

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The file defining module `m`, if any (`src/a/b.rs` or `src/a/b/mod.rs`).
fn module_file(m: &[String]) -> Option<PathBuf> {
    let src = src_dir();
    if m.is_empty() {
        return Some(src.join("lib.rs"));
    }
    let rel: PathBuf = m.iter().collect();
    let a = src.join(&rel).with_extension("rs");
    let b = src.join(&rel).join("mod.rs");
    [a, b].into_iter().find(|p| p.is_file())
}

/// The module path of a file under `src/` (`None` for `main.rs`, a binary).
fn file_module(f: &Path) -> Option<ModPath> {
    let rel = f.strip_prefix(src_dir()).ok()?;
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop()?;
    match last.as_str() {
        "lib.rs" if parts.is_empty() => Some(parts),
        "main.rs" if parts.is_empty() => None,
        "mod.rs" => Some(parts),
        s => {
            parts.push(s.trim_end_matches(".rs").to_string());
            Some(parts)
        }
    }
}

/// Source without comments, string and char literals (replaced by spaces).
fn strip(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && {
            // A raw string r"..." or r#"..."# (not an identifier ending in r).
            let prev_ident = i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_');
            let mut j = i + 1;
            while b.get(j) == Some(&'#') {
                j += 1;
            }
            !prev_ident && b.get(j) == Some(&'"')
        } {
            let mut hashes = 0;
            i += 1;
            while b[i] == '#' {
                hashes += 1;
                i += 1;
            }
            i += 1;
            loop {
                if i >= b.len() {
                    break;
                }
                if b[i] == '"' && (0..hashes).all(|k| b.get(i + 1 + k) == Some(&'#')) {
                    i += 1 + hashes;
                    break;
                }
                i += 1;
            }
            out.push_str("\"\"");
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == '\'' && {
            // A char literal: 'x', '\n', '\'' , '\u{..}' (a lifetime has no closing quote).
            let mut j = i + 1;
            if b.get(j) == Some(&'\\') {
                j += 2;
                while j < b.len() && b[j] != '\'' && j < i + 12 {
                    j += 1;
                }
            } else {
                j += 1;
            }
            b.get(j) == Some(&'\'')
        } {
            i += 1;
            if b[i] == '\\' {
                i += 2;
            } else {
                i += 1;
            }
            while b[i] != '\'' {
                i += 1;
            }
            i += 1;
            out.push_str("' '");
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// Expand a `use` tree (`a::{b, c::{d, e}}`, `a::b as c`, `a::*`) into paths.
fn expand_tree(tree: &str) -> Vec<Vec<String>> {
    fn split_top(s: &str) -> Vec<String> {
        let (mut parts, mut depth, mut cur) = (Vec::new(), 0, String::new());
        for ch in s.chars() {
            match ch {
                '{' => depth += 1,
                '}' => depth -= 1,
                _ => {}
            }
            if ch == ',' && depth == 0 {
                parts.push(std::mem::take(&mut cur));
            } else {
                cur.push(ch);
            }
        }
        parts.push(cur);
        parts
    }
    // Drop renames (`a::b as c`), then whitespace.
    let words: Vec<&str> = tree.split_whitespace().collect();
    let mut kept = Vec::new();
    let mut k = 0;
    while k < words.len() {
        if words[k] == "as" {
            // Skip the new name, keep any punctuation glued to it (`c,` or `c}`).
            let rest: String = words
                .get(k + 1)
                .map(|w| {
                    w.chars()
                        .skip_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect()
                })
                .unwrap_or_default();
            kept.push(rest);
            k += 2;
        } else {
            kept.push(words[k].to_string());
            k += 1;
        }
    }
    let t: String = kept.concat();
    let t = t.trim_start_matches("::");
    if t.is_empty() {
        return vec![];
    }
    if let Some(open) = t.find('{') {
        let prefix: Vec<String> = t[..open]
            .split("::")
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        let inner = &t[open + 1..t.rfind('}').unwrap_or(t.len())];
        let mut out = Vec::new();
        for part in split_top(inner) {
            for mut p in expand_tree(&part) {
                let mut full = prefix.clone();
                if p.first().map(String::as_str) == Some("self") {
                    p.remove(0);
                }
                full.extend(p);
                out.push(full);
            }
        }
        return out;
    }
    vec![t
        .split("::")
        .map(String::from)
        .filter(|s| !s.is_empty() && s != "*")
        .collect()]
}

/// Resolve `path` used inside module `cur` (with its child modules `children`) to
/// the module path of the deepest module it names, or `None` (an external crate,
/// a local item, `std`).
fn resolve(path: &[String], cur: &[String], file_mod: &[String]) -> Option<ModPath> {
    let first = path.first()?;
    let (mut base, rest): (ModPath, &[String]) = match first.as_str() {
        "crate" => (vec![], &path[1..]),
        "self" => (cur.to_vec(), &path[1..]),
        "super" => {
            let mut b = cur.to_vec();
            let mut k = 0;
            while path.get(k).map(String::as_str) == Some("super") {
                b.pop();
                k += 1;
            }
            (b, &path[k..])
        }
        _ => {
            // A child module of the file's own module (2018 paths), if it exists.
            let mut b = file_mod.to_vec();
            b.push(first.clone());
            module_file(&b)?;
            (file_mod.to_vec(), path)
        }
    };
    for seg in rest {
        let mut next = base.clone();
        next.push(seg.clone());
        if module_file(&next).is_some() {
            base = next;
        } else {
            break;
        }
    }
    Some(base)
}

/// Every module path a file names, resolved (its own module excluded).
fn imports(file: &Path) -> BTreeSet<ModPath> {
    let text = strip(&std::fs::read_to_string(file).expect("readable source"));
    let file_mod = match file_module(file) {
        Some(m) => m,
        None => vec!["<main>".to_string()],
    };
    let is_main = file_mod == ["<main>"];
    let mut out = BTreeSet::new();
    // Track inline `mod name {` blocks, so `super` inside `mod tests` is the file.
    let chars: Vec<char> = text.chars().collect();
    let mut depth = 0usize;
    let mut stack: Vec<(String, usize)> = Vec::new();
    let mut i = 0;
    let ident = |j: usize| -> (String, usize) {
        let mut k = j;
        while k < chars.len() && (chars[k].is_alphanumeric() || chars[k] == '_') {
            k += 1;
        }
        (chars[j..k].iter().collect(), k)
    };
    let cur_of = |stack: &Vec<(String, usize)>| -> ModPath {
        let mut m = if is_main { vec![] } else { file_mod.clone() };
        m.extend(stack.iter().map(|(n, _)| n.clone()));
        m
    };
    let base_mod = if is_main { vec![] } else { file_mod.clone() };
    while i < chars.len() {
        let c = chars[i];
        let at_word = (c.is_alphabetic() || c == '_')
            && (i == 0
                || !(chars[i - 1].is_alphanumeric() || chars[i - 1] == '_' || chars[i - 1] == ':'));
        if c == '{' {
            depth += 1;
            i += 1;
            continue;
        }
        if c == '}' {
            depth = depth.saturating_sub(1);
            if stack.last().map(|(_, d)| *d) == Some(depth) {
                stack.pop();
            }
            i += 1;
            continue;
        }
        if !at_word {
            i += 1;
            continue;
        }
        let (w, end) = ident(i);
        if w == "mod" {
            // `mod name {` (inline) or `mod name;` (a file of its own).
            let mut j = end;
            while j < chars.len() && chars[j].is_whitespace() {
                j += 1;
            }
            let (name, e2) = ident(j);
            let mut k = e2;
            while k < chars.len() && chars[k].is_whitespace() {
                k += 1;
            }
            if chars.get(k) == Some(&'{') {
                stack.push((name, depth));
                depth += 1;
                i = k + 1;
                continue;
            }
            i = e2;
            continue;
        }
        if w == "use" {
            let semi = chars[end..].iter().position(|&c| c == ';').map(|p| end + p);
            if let Some(semi) = semi {
                let tree: String = chars[end..semi].iter().collect();
                let cur = cur_of(&stack);
                for p in expand_tree(&tree) {
                    if is_main && p.first().map(String::as_str) == Some("cruiser") {
                        let mut q = vec!["crate".to_string()];
                        q.extend(p[1..].iter().cloned());
                        if let Some(m) = resolve(&q, &cur, &base_mod) {
                            out.insert(m);
                        }
                    } else if let Some(m) = resolve(&p, &cur, &base_mod) {
                        out.insert(m);
                    }
                }
                i = semi + 1;
                continue;
            }
        }
        // An inline path `a::b::c`.
        let mut segs = vec![w.clone()];
        let mut j = end;
        while chars.get(j) == Some(&':') && chars.get(j + 1) == Some(&':') {
            let (s, e) = ident(j + 2);
            if s.is_empty() {
                break;
            }
            segs.push(s);
            j = e;
        }
        if segs.len() > 1 {
            let cur = cur_of(&stack);
            let p = if is_main && segs[0] == "cruiser" {
                let mut q = vec!["crate".to_string()];
                q.extend(segs[1..].iter().cloned());
                q
            } else {
                segs
            };
            if let Some(m) = resolve(&p, &cur, &base_mod) {
                out.insert(m);
            }
        }
        i = j.max(end);
    }
    out.remove(&file_mod);
    // A file's own inline modules resolve to itself; only other files count.
    let own = module_file(&file_mod);
    out.retain(|m| module_file(m) != own);
    out
}

fn all_sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src readable") {
        let p = e.expect("dir entry").path();
        if p.is_dir() {
            all_sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// File-to-file edges (paths relative to `src/`).
fn file_graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = src_dir();
    let mut files = Vec::new();
    all_sources(&src, &mut files);
    let rel = |p: &Path| p.strip_prefix(&src).unwrap().to_string_lossy().into_owned();
    let mut g = BTreeMap::new();
    for f in &files {
        let mut to = BTreeSet::new();
        for m in imports(f) {
            if let Some(t) = module_file(&m) {
                if t != *f {
                    to.insert(rel(&t));
                }
            }
        }
        g.insert(rel(f), to);
    }
    g
}

/// The groups of nodes of `g` that import each other in a cycle (strongly
/// connected components of more than one node), each sorted.
fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    // Tarjan's algorithm; the graphs are small, recursion is fine.
    struct T<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        t.index.insert(v, t.next);
        t.low.insert(v, t.next);
        t.next += 1;
        t.stack.push(v);
        t.on.insert(v);
        let g = t.g;
        for w in g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low[v];
                t.low.insert(v, lv.min(lw));
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low[v];
                t.low.insert(v, lv.min(iw));
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

/// The entry of folder `dir` (`""` = `src/`) that file `f` lies in, or `None`.
/// A folder's `mod.rs` is the folder's own entry point: it belongs to no child.
fn entry_of(dir: &str, f: &str) -> Option<String> {
    let rest = if dir.is_empty() {
        f
    } else {
        f.strip_prefix(dir)?.strip_prefix('/')?
    };
    Some(match rest.split_once('/') {
        Some((folder, _)) => format!("{folder}/"),
        None => rest.to_string(),
    })
}

#[test]
fn the_resolver_sees_the_edges_it_must() {
    // Guard the guard: a few known edges of the current tree.
    let g = file_graph();
    let has = |a: &str, b: &str| g.get(a).is_some_and(|s| s.contains(b));
    assert!(has("engine/simulation.rs", "model/system.rs"));
    assert!(has("protocol/run.rs", "io/state_file.rs"));
    assert!(has("io/scenario.rs", "model/params.rs"));
    assert!(g.len() > 40, "only {} source files found", g.len());
    // Comments and strings are not code.
    let s = strip("a // crate::x\n\"crate::y\" /* crate::z */ 'c' r#\"q\"# b");
    assert!(!s.contains("crate"), "{s}");
    let t = expand_tree("crate::{a::{b, c}, d as e, self}");
    assert_eq!(t.len(), 4, "{t:?}");
}

#[test]
fn layers_depend_only_on_the_layers_below() {
    let rank = |f: &str| {
        let top = f.split('/').next().unwrap_or("");
        LAYERS.iter().position(|l| *l == top)
    };
    let mut bad = Vec::new();
    for (f, to) in file_graph() {
        let Some(rf) = rank(&f) else { continue };
        for t in to {
            match rank(&t) {
                Some(rt) if rt <= rf => {}
                Some(_) => bad.push(format!("{f} -> {t}")),
                // lib.rs is the root, main.rs the binary: nothing in a layer uses them.
                None => bad.push(format!("{f} -> {t} (outside the layers)")),
            }
        }
    }
    assert!(
        bad.is_empty(),
        "imports against the layer order {LAYERS:?}:\n{}",
        bad.join("\n")
    );
}

#[test]
fn no_import_cycle_between_files_or_folders() {
    let g = file_graph();
    let mut found: Vec<String> = cycles(&g)
        .into_iter()
        .map(|c| format!("files: {}", c.join(", ")))
        .collect();
    // Every folder: its entries (files and sub-folders) collapsed to nodes.
    let mut dirs: BTreeSet<String> = BTreeSet::new();
    dirs.insert(String::new());
    for f in g.keys() {
        let mut d = Path::new(f).parent();
        while let Some(p) = d {
            if p.as_os_str().is_empty() {
                break;
            }
            dirs.insert(p.to_string_lossy().into_owned());
            d = p.parent();
        }
    }
    for dir in dirs {
        let mut h: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (f, to) in &g {
            let Some(a) = entry_of(&dir, f) else { continue };
            if a == "mod.rs" || a == "lib.rs" || a == "main.rs" {
                continue;
            }
            for t in to {
                let Some(b) = entry_of(&dir, t) else { continue };
                if b == "mod.rs" || b == "lib.rs" || b == "main.rs" || a == b {
                    continue;
                }
                h.entry(a.clone()).or_default().insert(b);
            }
        }
        let at = if dir.is_empty() { "src" } else { &dir };
        for c in cycles(&h) {
            found.push(format!("entries of {at}/: {}", c.join(", ")));
        }
    }
    assert!(
        found.is_empty(),
        "import cycles (each line a group that imports itself round):\n{}",
        found.join("\n")
    );
}
