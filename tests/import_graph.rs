//! The modules of `src/` and `model/src/` import each other without a circle: each
//! file's `crate::`, `super::` and `self::` paths (outside comments and its test module)
//! are edges between modules, and the graph must have a topological order.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Module path ("node::engine") → the module paths its code names.
fn graph(root: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                if p.file_name().unwrap() != "bin" {
                    stack.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    let module_of = |p: &Path| -> String {
        let rel = p.strip_prefix(root).unwrap().with_extension("");
        let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
        if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
            parts.pop();
        }
        parts.join("::")
    };
    let modules: BTreeSet<String> = files.iter().map(|p| module_of(p)).collect();
    // Items the crate root re-exports (`pub use chain::Kinematics;`): `crate::Kinematics`
    // is an edge to the module that defines it.
    let mut reexported: BTreeMap<String, String> = BTreeMap::new();
    let lib = std::fs::read_to_string(root.join("lib.rs")).unwrap();
    for line in lib.lines().filter_map(|l| l.trim().strip_prefix("pub use ")) {
        let line = line.trim_end_matches(';');
        let (module, items) = match line.split_once("::{") {
            Some((m, rest)) => (m, rest.trim_end_matches('}').split(',').map(str::trim).collect::<Vec<_>>()),
            None => match line.rsplit_once("::") {
                Some((m, item)) => (m, vec![item]),
                None => continue,
            },
        };
        let module = module.split("::").next().unwrap();
        for item in items {
            reexported.insert(item.to_string(), module.to_string());
        }
    }
    let mut g = BTreeMap::new();
    for f in &files {
        let me = module_of(f);
        let text = std::fs::read_to_string(f).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap();
        let parent = me.rsplit_once("::").map_or(String::new(), |(p, _)| p.to_string());
        let mut edges = BTreeSet::new();
        for line in code.lines().map(str::trim).filter(|l| !l.starts_with("//")) {
            let line = line.split(" //").next().unwrap();
            // `use child::Item;` in a parent module
            if let Some(rest) = line.strip_prefix("use ").or_else(|| line.strip_prefix("pub use ")) {
                let first = rest.split("::").next().unwrap();
                let t = if me.is_empty() { first.to_string() } else { format!("{me}::{first}") };
                if modules.contains(&t) {
                    edges.insert(t);
                }
            }
            for (prefix, base) in [("crate::", String::new()), ("super::", parent.clone()), ("self::", me.clone())] {
                for (i, _) in line.match_indices(prefix) {
                    let before = line[..i].chars().last();
                    if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                        continue;
                    }
                    // The longest module named by the path: crate::node::engine::Core → node::engine.
                    let path: Vec<&str> = line[i + prefix.len()..]
                        .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                        .next()
                        .unwrap()
                        .split("::")
                        .collect();
                    let mut target = base.clone();
                    let mut best = base.clone();
                    for seg in path {
                        target = if target.is_empty() { seg.to_string() } else { format!("{target}::{seg}") };
                        if modules.contains(&target) {
                            best = target.clone();
                        }
                    }
                    // A `use super::{a, b}` group names the parent's children.
                    if let Some(group) = line[i + prefix.len()..].strip_prefix('{') {
                        for seg in group.split('}').next().unwrap().split(',') {
                            let name = seg.trim().split("::").next().unwrap().trim();
                            let mut t = if base.is_empty() { name.to_string() } else { format!("{base}::{name}") };
                            if base.is_empty() && !modules.contains(&t) {
                                t = reexported.get(name).cloned().unwrap_or(t);
                            }
                            if modules.contains(&t) && t != me {
                                edges.insert(t);
                            }
                        }
                        continue;
                    }
                    if best.is_empty() {
                        // the root: the module of a re-exported item, if it is one
                        let item = line[i + prefix.len()..].split(|c: char| !(c.is_alphanumeric() || c == '_')).next().unwrap();
                        if let Some(m) = reexported.get(item) {
                            best = m.clone();
                        }
                    }
                    if best != me && modules.contains(&best) {
                        edges.insert(best);
                    }
                }
            }
        }
        g.insert(me, edges);
    }
    g
}

/// A circle of `g`, if it has one.
fn circle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    // 0 unvisited, 1 on the stack, 2 done
    fn visit(n: &str, g: &BTreeMap<String, BTreeSet<String>>, state: &mut BTreeMap<String, u8>, path: &mut Vec<String>) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            // A parent module declares its children (`mod x;`): that is not an import,
            // and a child naming its parent's items is the only edge that counts.
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let from = path.iter().position(|p| p == m).unwrap();
                    return Some(path[from..].to_vec());
                }
                0 => {
                    if let Some(c) = visit(m, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn no_import_circles() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for dir in ["src", "model/src"] {
        let g = graph(&root.join(dir));
        assert!(g.len() > 10, "{dir}: {} modules read", g.len());
        if let Some(c) = circle(&g) {
            panic!("{dir}: the imports go round {}", c.join(" -> "));
        }
    }
}

#[test]
fn the_checker_sees_a_circle() {
    let mut g = BTreeMap::new();
    g.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    g.insert("b".to_string(), BTreeSet::from(["c".to_string()]));
    g.insert("c".to_string(), BTreeSet::from(["a".to_string()]));
    assert_eq!(circle(&g).unwrap(), ["a", "b", "c"]);
    g.insert("c".to_string(), BTreeSet::new());
    assert_eq!(circle(&g), None);
}
