//! The layering the README's architecture table states: each folder of `src/`
//! imports only the folders allowed to it, and no two modules import each other.
//! Read from the source text (`crate::` and `super::` paths outside the unit tests).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Each layer and the layers it may import.
const ALLOWED: &[(&str, &[&str])] = &[
    ("physics", &[]),
    ("sim", &["physics"]),
    ("observe", &["physics"]),
    ("io", &["physics", "observe"]),
    ("scene", &["physics", "sim", "observe", "io"]),
    ("run", &["physics", "sim", "observe", "io", "scene"]),
    ("engine", &["physics", "sim", "io", "scene"]),
    ("xcheck", &["physics", "sim", "observe", "io", "scene", "engine"]),
    ("study", &["physics", "sim", "observe", "io", "scene", "run", "engine", "xcheck"]),
    ("report", &["physics", "observe", "io", "scene", "study"]),
];

/// Every module under src/ (as `a::b`) with the text before its unit tests.
fn modules() -> BTreeMap<String, String> {
    fn walk(dir: &Path, prefix: &str, out: &mut BTreeMap<String, String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let stem = path.file_stem().unwrap().to_string_lossy().to_string();
            let name = if prefix.is_empty() { stem.clone() } else { format!("{prefix}::{stem}") };
            if path.is_dir() {
                walk(&path, &name, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                let code = text.split("#[cfg(test)]").next().unwrap_or_default();
                // Comments may name modules freely.
                let code: String =
                    code.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
                let module = if stem == "mod" { prefix.to_string() } else { name };
                out.insert(module, code);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), "", &mut out);
    out.remove("main");
    out.remove("lib");
    // The binary's own argument definitions, beside main.rs.
    out.remove("cli");
    out
}

/// The modules `code` (in module `me`) imports: the longest known prefix of each path.
fn imports(me: &str, code: &str, known: &BTreeSet<String>) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let parent = me.rsplit_once("::").map_or("", |p| p.0);
    for (marker, base) in [("crate::", String::new()), ("super::", parent.to_string())] {
        for (at, _) in code.match_indices(marker) {
            let rest = &code[at + marker.len()..];
            let path: String =
                rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':').collect();
            let full = if base.is_empty() { path } else { format!("{base}::{path}") };
            let parts: Vec<&str> = full.split("::").filter(|p| !p.is_empty()).collect();
            if let Some(m) =
                (1..=parts.len()).rev().map(|k| parts[..k].join("::")).find(|m| known.contains(m))
                && m != me
                && !me.starts_with(&format!("{m}::"))
            {
                found.insert(m);
            }
        }
    }
    found
}

type Graph = BTreeMap<String, BTreeSet<String>>;

/// What is wrong with the graph: imports against the layering, and modules that
/// import each other in a circle.
fn problems(graph: &Graph) -> Vec<String> {
    let layer = |m: &str| m.split("::").next().unwrap().to_string();
    let mut wrong = Vec::new();
    for (m, deps) in graph {
        let Some((_, allowed)) = ALLOWED.iter().find(|(l, _)| *l == layer(m)) else {
            wrong.push(format!("{m} is in no layer"));
            continue;
        };
        for d in deps {
            if layer(d) != layer(m) && !allowed.contains(&layer(d).as_str()) {
                wrong.push(format!("{m} imports {d}"));
            }
        }
    }
    // No circle: every module can be ordered after what it imports.
    let mut done: BTreeSet<&String> = BTreeSet::new();
    while done.len() < graph.len() {
        let ready = |(m, deps): &(&String, &BTreeSet<String>)| {
            !done.contains(m) && deps.iter().all(|d| done.contains(d) || !graph.contains_key(d))
        };
        let next: Vec<&String> = graph.iter().filter(ready).map(|(m, _)| m).collect();
        if next.is_empty() {
            let stuck: Vec<&String> = graph.keys().filter(|m| !done.contains(m)).collect();
            wrong.push(format!("these modules import each other in a circle: {stuck:?}"));
            break;
        }
        done.extend(next);
    }
    wrong
}

#[test]
fn layers_import_only_the_layers_below_them_and_modules_form_no_circle() {
    let modules = modules();
    let known: BTreeSet<String> = modules.keys().cloned().collect();
    let graph: Graph = modules.iter().map(|(m, code)| (m.clone(), imports(m, code, &known))).collect();
    assert!(graph.len() > 30 && graph["sim::integrator"].contains("physics::setup"), "{graph:?}");
    let wrong = problems(&graph);
    assert!(wrong.is_empty(), "{wrong:?}");
}

#[test]
fn an_upward_import_and_a_circle_are_found() {
    let known: BTreeSet<String> =
        ["physics::law", "sim::force", "report"].iter().map(|s| s.to_string()).collect();
    let found = imports("physics::law", "use crate::sim::force::Powers;\nuse super::Wca;", &known);
    assert_eq!(found, ["sim::force".to_string()].into_iter().collect());
    let graph = |edges: &[(&str, &str)]| -> Graph {
        let mut g = Graph::new();
        for (a, b) in edges {
            g.entry(a.to_string()).or_default().insert(b.to_string());
            g.entry(b.to_string()).or_default();
        }
        g
    };
    assert!(problems(&graph(&[("sim::force", "physics::law")])).is_empty());
    let up = problems(&graph(&[("physics::law", "sim::force")]));
    assert_eq!(up, ["physics::law imports sim::force"]);
    let circle = problems(&graph(&[("sim::force", "sim::team"), ("sim::team", "sim::force")]));
    assert!(circle.len() == 1 && circle[0].contains("circle"), "{circle:?}");
}
