//! The layout stays what ARCHITECTURE.md says: no cycle between the
//! top-level modules of `src/` (module a uses b when a's code names
//! `crate::b`, or `caricature3d::b` in the binary's `cli`), none between the
//! files of `deformation`, the table's "depends on" column equal to the
//! code's, the core free of the GUI crates, and no source file over 600
//! lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn src_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without its `//` comments (doc links do not count as
/// uses) and without the contents of string literals.
fn code_of(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let mut in_string = false;
        let mut prev = ' ';
        let mut kept = String::new();
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if in_string {
                if c == '"' && prev != '\\' {
                    in_string = false;
                    kept.push('"');
                }
            } else if c == '"' && prev != '\'' {
                in_string = true;
                kept.push('"');
            } else if c == '/' && chars.get(i + 1) == Some(&'/') {
                break;
            } else {
                kept.push(c);
            }
            prev = if prev == '\\' && c == '\\' { ' ' } else { c };
            i += 1;
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// Every `prefix::name` in `code`, `name` a lowercase identifier.
fn names_after(code: &str, prefix: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut rest = code;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().last();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_')
            .collect();
        if !name.is_empty() {
            out.insert(name);
        }
    }
    out
}

/// The top-level module of a file under `src/` (`None` for lib.rs, main.rs).
fn top_module(path: &Path) -> Option<String> {
    let rel = path.strip_prefix(src_dir()).unwrap();
    let first = rel.components().next()?.as_os_str().to_string_lossy();
    let name = first.trim_end_matches(".rs").to_string();
    (name != "lib" && name != "main").then_some(name)
}

fn top_level_graph() -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(&src_dir(), &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let Some(module) = top_module(f) else {
            continue;
        };
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        let mut uses = names_after(&code, "crate::");
        if module == "cli" {
            uses.extend(names_after(&code, "caricature3d::"));
        }
        uses.remove(&module);
        graph.entry(module).or_default().extend(uses);
    }
    graph
}

/// A cycle of `graph` as a path, if it has one.
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(node.to_string(), 1);
        stack.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            match state.get(next.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = stack.iter().position(|s| s == next).unwrap();
                    let mut cycle = stack[start..].to_vec();
                    cycle.push(next.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(next, graph, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(node.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in graph.keys() {
        if state.get(node.as_str()).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(node, graph, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn no_cycle_between_top_level_modules() {
    let graph = top_level_graph();
    assert!(graph.contains_key("fitting") && graph.contains_key("deformation"));
    if let Some(cycle) = find_cycle(&graph) {
        panic!("modules use each other in a cycle: {}", cycle.join(" -> "));
    }
}

#[test]
fn no_cycle_between_the_files_of_deformation() {
    let dir = src_dir().join("deformation");
    let mut files = Vec::new();
    rust_files(&dir, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let names: BTreeSet<String> = files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().to_string())
        .filter(|n| n != "mod")
        .collect();
    for f in &files {
        let name = f.file_stem().unwrap().to_string_lossy().to_string();
        if name == "mod" {
            continue;
        }
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        let mut uses = names_after(&code, "super::");
        uses.extend(names_after(&code, "crate::deformation::"));
        uses.retain(|u| names.contains(u) && *u != name);
        graph.insert(name, uses);
    }
    assert!(graph.len() >= 8, "{graph:?}");
    if let Some(cycle) = find_cycle(&graph) {
        panic!(
            "files of deformation use each other in a cycle: {}",
            cycle.join(" -> ")
        );
    }
}

/// ARCHITECTURE.md's table: `| `module` | what | depends on |`, the third
/// column naming the crate's modules in backticks (and outside crates
/// plainly, which are not checked).
#[test]
fn architecture_table_matches_the_code() {
    let doc =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md"))
            .unwrap();
    let graph = top_level_graph();
    let mut rows = 0;
    for line in doc.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.trim_matches('|').split(" | ").collect();
        assert_eq!(cells.len(), 3, "a row of three cells: {line}");
        let module = cells[0]
            .trim()
            .trim_start_matches('`')
            .split('`')
            .next()
            .unwrap()
            .to_string();
        let said: BTreeSet<String> = cells[2]
            .split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .filter(|m| graph.contains_key(m) || m == "lm" || m == "util")
            .collect();
        let actual = graph.get(&module).cloned().unwrap_or_default();
        assert_eq!(
            said, actual,
            "ARCHITECTURE.md says `{module}` depends on {said:?}; the code names {actual:?}"
        );
        rows += 1;
    }
    let modules: BTreeSet<&String> = graph.keys().collect();
    assert!(
        rows >= modules.len(),
        "ARCHITECTURE.md's table has {rows} rows for the {} modules {modules:?}",
        modules.len()
    );
}

/// The core (everything but `app`, `render` and the binary) never names the
/// GUI, windowing, dialog, plotting or progress crates.
#[test]
fn the_core_names_no_gui_crate() {
    let mut files = Vec::new();
    rust_files(&src_dir(), &mut files);
    for f in &files {
        let module = top_module(f);
        if matches!(module.as_deref(), Some("app" | "render" | "cli") | None) {
            continue;
        }
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        for gui in [
            "egui::",
            "eframe::",
            "wgpu::",
            "winit::",
            "rfd::",
            "plotters::",
            "indicatif::",
        ] {
            assert!(
                !code.contains(gui),
                "{} names {gui} (the core builds without the GUI)",
                f.display()
            );
        }
    }
}

#[test]
fn no_source_file_is_over_600_lines() {
    let mut files = Vec::new();
    rust_files(&src_dir(), &mut files);
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).unwrap().lines().count();
            (n > 600).then(|| format!("{} ({n} lines)", f.display()))
        })
        .collect();
    assert!(long.is_empty(), "split by responsibility: {long:?}");
}
