//! The crate's modules form layers: no module reaches, through `crate::` paths outside its
//! tests, back to itself; and neither solver contains the other.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Each module of `src/` and the modules its non-test code names as `crate::module`.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut graph = BTreeMap::new();
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("rs") {
            continue;
        }
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap();
        let mut deps = BTreeSet::new();
        for (i, _) in code.match_indices("crate::") {
            let rest = &code[i + "crate::".len()..];
            let module: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if module != name && !module.is_empty() {
                deps.insert(module);
            }
        }
        graph.insert(name, deps);
    }
    graph
}

#[test]
fn no_module_imports_itself_back() {
    let graph = imports();
    assert!(graph.len() > 15, "read {} modules", graph.len());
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
fn the_solvers_are_peers() {
    let graph = imports();
    assert!(!graph["multiple_shooting"].contains("single_shooting"));
    assert!(!graph["single_shooting"].contains("multiple_shooting"));
    for layer in [
        "core",
        "nlp",
        "continuation",
        "gmres",
        "integrator",
        "inequality",
        "vector",
    ] {
        for solver in ["single_shooting", "multiple_shooting", "solver"] {
            assert!(
                !graph[layer].contains(solver),
                "{layer} reaches up to {solver}"
            );
        }
    }
}
