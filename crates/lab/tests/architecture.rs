//! The layers hold: no module of the engine or of the report uses a module that uses it back
//! (a parent and its own child modules excepted), and the engine does not depend on the
//! report or on plotters.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a source file: `study/mod.rs` is `study`, `study/stats.rs` is
/// `study::stats`, `lib.rs` is the crate root (empty).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .filter(|c| c != "mod" && c != "lib")
        .collect();
    parts.join("::")
}

/// Every `crate::a::b` path a file names (in `use` lines and in code, braces expanded one
/// level), and every `super::x`, as module paths; unit tests are left out.
fn references(module: &str, text: &str) -> BTreeSet<String> {
    let text = text.split("#[cfg(test)]\nmod tests").next().unwrap();
    let mut refs = BTreeSet::new();
    let mut push = |base: &str, rest: &str| {
        let path: Vec<&str> = rest
            .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .next()
            .unwrap()
            .split("::")
            .filter(|s| !s.is_empty() && s.chars().next().unwrap().is_lowercase())
            .collect();
        if !path.is_empty() {
            let p = if base.is_empty() {
                path.join("::")
            } else {
                format!("{base}::{}", path.join("::"))
            };
            refs.insert(p);
        }
    };
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + 7..];
        if let Some(inner) = rest.strip_prefix('{') {
            for item in inner.split('}').next().unwrap().split(',') {
                push("", item.trim());
            }
        } else {
            push("", rest);
        }
    }
    let parent = module.rsplit_once("::").map_or("", |(p, _)| p);
    for (i, _) in text.match_indices("super::") {
        let rest = &text[i + 7..];
        if let Some(inner) = rest.strip_prefix('{') {
            for item in inner.split('}').next().unwrap().split(',') {
                push(parent, item.trim());
            }
        } else {
            push(parent, rest);
        }
    }
    refs
}

/// Module → the modules it uses (resolved to the longest module path that exists).
fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = vec![];
    sources(src, &mut files);
    let modules: BTreeMap<String, PathBuf> =
        files.into_iter().map(|f| (module_of(src, &f), f)).collect();
    let related = |a: &str, b: &str| {
        a == b || a.starts_with(&format!("{b}::")) || b.starts_with(&format!("{a}::"))
    };
    let mut g = BTreeMap::new();
    for (m, f) in &modules {
        let text = std::fs::read_to_string(f).unwrap();
        let mut uses = BTreeSet::new();
        for r in references(m, &text) {
            let parts: Vec<&str> = r.split("::").collect();
            let target = (1..=parts.len())
                .rev()
                .map(|k| parts[..k].join("::"))
                .find(|c| modules.contains_key(c));
            if let Some(t) = target
                && !related(m, &t)
            {
                uses.insert(t);
            }
        }
        g.insert(m.clone(), uses);
    }
    g
}

/// Pairs of modules that use each other, directly or through others.
fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<(String, String)> {
    let reach = |from: &str| {
        let mut seen = BTreeSet::new();
        let mut todo = vec![from.to_string()];
        while let Some(m) = todo.pop() {
            for n in g.get(&m).into_iter().flatten() {
                if seen.insert(n.clone()) {
                    todo.push(n.clone());
                }
            }
        }
        seen
    };
    let mut found = vec![];
    for a in g.keys() {
        for b in g[a].iter() {
            if reach(b).contains(a) {
                found.push((a.clone(), b.clone()));
            }
        }
    }
    found
}

fn crate_src(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(name)
        .join("src")
}

#[test]
fn no_module_uses_one_that_uses_it_back() {
    for name in ["lab", "report"] {
        let g = graph(&crate_src(name));
        assert!(g.len() > 5, "{name}: found only {} modules", g.len());
        assert_eq!(cycles(&g), vec![], "{name}: modules that use each other");
    }
}

#[test]
fn the_check_sees_a_cycle() {
    // The same check on two modules made to use each other.
    let mut g = BTreeMap::new();
    g.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    g.insert("b".to_string(), BTreeSet::from(["c".to_string()]));
    g.insert("c".to_string(), BTreeSet::from(["a".to_string()]));
    assert_eq!(cycles(&g).len(), 3);
    let refs = references(
        "x::y",
        "use crate::{run::build::Job, metrics};\nuse super::z;",
    );
    assert_eq!(
        refs,
        BTreeSet::from(["metrics".into(), "run::build".into(), "x::z".into()])
    );
}

#[test]
fn the_engine_does_not_depend_on_presentation() {
    let manifest = std::fs::read_to_string(crate_src("lab").join("../Cargo.toml")).unwrap();
    let deps = manifest
        .split("[dependencies]")
        .nth(1)
        .unwrap()
        .split("\n[")
        .next()
        .unwrap();
    for forbidden in ["plotters", "supertwist-report", "png"] {
        assert!(
            !deps.lines().any(|l| l.starts_with(forbidden)),
            "supertwist-lab depends on {forbidden}"
        );
    }
}
