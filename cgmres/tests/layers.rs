//! The crate's tree shows its layers: each folder of `src/` is a layer that names, through
//! `crate::` paths outside its tests, only the files at the top of `src/` (the vocabulary every
//! layer shares) and the layers below it; the top files name no layer; no module reaches back to
//! itself; and neither shooting engine names the other.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first.
const LAYERS: [&str; 8] = [
    "model",
    "linalg",
    "discretisation",
    "nlp",
    "continuation",
    "safeguards",
    "solver",
    "tools",
];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files(&path, out);
        } else if path.extension().and_then(|e| e.to_str()) == Some("rs") {
            out.push(path);
        }
    }
}

/// A file's module path (`solver::update`; a folder's `mod.rs` is the folder's module).
fn module_of(path: &Path) -> String {
    let rel = path.strip_prefix(src()).unwrap().with_extension("");
    let parts: Vec<&str> = rel.iter().map(|p| p.to_str().unwrap()).collect();
    let parts = match parts.split_last() {
        Some((&"mod", rest)) => rest.to_vec(),
        _ => parts,
    };
    parts.join("::")
}

/// Each module and the modules its non-test code names as `crate::...` (the longest prefix of
/// the path that is a module of the crate).
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let mut paths = Vec::new();
    files(&src(), &mut paths);
    let modules: BTreeSet<String> = paths.iter().map(|p| module_of(p)).collect();
    let mut graph = BTreeMap::new();
    for path in &paths {
        let name = module_of(path);
        // (The unit tests' shared model, compiled only for them.)
        if name == "testing" {
            continue;
        }
        let text = std::fs::read_to_string(path).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap();
        let mut deps = BTreeSet::new();
        for (i, _) in code.match_indices("crate::") {
            let rest = &code[i + "crate::".len()..];
            let named: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let segments: Vec<&str> = named.split("::").filter(|s| !s.is_empty()).collect();
            let module = (1..=segments.len())
                .rev()
                .map(|k| segments[..k].join("::"))
                .find(|m| modules.contains(m));
            if let Some(m) = module {
                if m != name {
                    deps.insert(m);
                }
            }
        }
        graph.insert(name, deps);
    }
    graph
}

/// The layer a module belongs to: its folder's index in [`LAYERS`], or None at the top of `src/`.
fn layer(module: &str) -> Option<usize> {
    let top = module.split("::").next().unwrap();
    let k = LAYERS.iter().position(|l| *l == top);
    assert!(
        k.is_some() || !src().join(top).is_dir(),
        "the folder {top} is not in LAYERS"
    );
    k
}

/// Every import that names a layer above the importer's (or a layer from a top file).
fn upward(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
    let mut wrong = Vec::new();
    for (m, deps) in graph {
        for d in deps {
            let ok = match (layer(m), layer(d)) {
                (_, None) => true,
                (None, Some(_)) => false,
                (Some(a), Some(b)) => b <= a,
            };
            if !ok {
                wrong.push(format!("{m} names {d}"));
            }
        }
    }
    wrong
}

#[test]
fn each_layer_names_only_the_layers_below_it() {
    let graph = imports();
    assert!(graph.len() > 30, "read {} modules", graph.len());
    for l in LAYERS {
        assert!(src().join(l).is_dir(), "no folder {l}");
    }
    let wrong = upward(&graph);
    assert!(wrong.is_empty(), "upward imports:\n{}", wrong.join("\n"));
}

#[test]
fn an_upward_import_is_caught() {
    let edges = [
        ("settings", "nlp"),
        ("nlp", "solver::update"),
        ("solver::update", "nlp"),
        ("nlp", "settings"),
    ];
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, b) in edges {
        graph.entry(a.into()).or_default().insert(b.into());
    }
    assert_eq!(
        upward(&graph),
        ["nlp names solver::update", "settings names nlp"]
    );
}

#[test]
fn no_module_imports_itself_back() {
    let graph = imports();
    // Depth-first search for a back edge.
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(m.to_string(), 1);
        path.push(m.to_string());
        for d in graph
            .get(m)
            .into_iter()
            .flatten()
            .filter(|d| graph.contains_key(*d))
        {
            match state.get(d.as_str()) {
                Some(1) => {
                    let mut cycle = path.clone();
                    cycle.push(d.clone());
                    return Some(cycle);
                }
                None => {
                    if let Some(c) = visit(d, graph, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in graph.keys() {
        if !state.contains_key(m.as_str()) {
            let cycle = visit(m, &graph, &mut state, &mut Vec::new());
            assert!(
                cycle.is_none(),
                "import cycle: {}",
                cycle.unwrap().join(" -> ")
            );
        }
    }
}

#[test]
fn the_shooting_engines_are_peers() {
    let graph = imports();
    let (single, multiple) = ("solver::single_shooting", "solver::multiple_shooting");
    assert!(!graph[multiple].contains(single));
    assert!(!graph[single].contains(multiple));
    // The update they share names neither.
    assert!(!graph["solver::update"].contains(single));
    assert!(!graph["solver::update"].contains(multiple));
}
