//! The architecture as a test: the layers of `src/` and the one direction of their imports
//! (`src/lib.rs` lists them), read from the source text. A forbidden import fails here with the
//! file, the line and the rule, so the structure cannot quietly drift back.
//!
//! * Each layer uses only the layers below it; the plants never reach the controller.
//! * The engine (`rapier3d_f64`) is named only in `plant/rapier/`, the log formats (`foxglove`,
//!   `mcap`) only in `output/mcap/`, the plotting library only in `output/plots.rs`, the
//!   command-line parser only in `cli/`, the URDF parser only in `scenario/urdf.rs`, threads
//!   (`rayon`) only in `run/` and `cli/check.rs`, and the scenario file format only in
//!   `scenario/`.
//! * Outside the plant registry no file names a concrete plant type, and the run layer names
//!   no registry entry but the reference: plants are chosen by their registry entry.

use std::path::{Path, PathBuf};

/// The layers, lowest first, with what each may use.
const LAYERS: &[(&str, &[&str])] = &[
    ("se3", &[]),
    ("state", &[]),
    ("model", &["se3", "state"]),
    ("algorithms", &["model", "se3", "state"]),
    ("control", &["algorithms", "model", "se3", "state"]),
    // The plants never reach the controller: a plant is driven, it does not decide.
    ("plant", &["algorithms", "model", "se3", "state"]),
    (
        "scenario",
        &["control", "plant", "algorithms", "model", "se3", "state"],
    ),
    (
        "run",
        &[
            "scenario",
            "control",
            "plant",
            "algorithms",
            "model",
            "se3",
            "state",
        ],
    ),
    (
        "analysis",
        &[
            "run",
            "scenario",
            "control",
            "plant",
            "algorithms",
            "model",
            "se3",
            "state",
        ],
    ),
    (
        "output",
        &[
            "analysis",
            "run",
            "scenario",
            "control",
            "plant",
            "algorithms",
            "model",
            "se3",
            "state",
        ],
    ),
];

/// External crates and the only folders (or files) of `src/` that may name them.
const CONFINED: &[(&str, &[&str])] = &[
    ("rapier3d_f64", &["plant/rapier/"]),
    ("mujoco_rs", &["plant/mujoco/"]),
    ("foxglove", &["output/mcap/"]),
    ("mcap", &["output/mcap/"]),
    ("prost", &["output/mcap/"]),
    ("plotters", &["output/plots.rs"]),
    ("clap", &["cli/"]),
    ("indicatif", &["cli/"]),
    ("ctrlc", &["cli/"]),
    ("anyhow", &["cli/"]),
    // URDF is a file format of the scenario layer, like the scenario TOML.
    ("urdf_rs", &["scenario/urdf.rs"]),
    // Threads belong to the runner (plants of a run, error-budget runs, sweep variants) and to
    // check's scenarios: every algorithm runs on its caller's thread.
    ("rayon", &["run/", "cli/check.rs"]),
];

/// Names of concrete plants, which only the registry and the plant's own files may use.
const CONCRETE_PLANTS: &[&str] = &[
    "AnalyticPlant",
    "MultibodyPlant",
    "ImpulsePlant",
    "MujocoPlant",
];

/// The kinds each plant defines beside its code (`plant/analytic.rs`, `plant/rapier/`,
/// `plant/mujoco/`): the run layer builds plants through the registry, never by one of these.
const PLANT_KINDS: &[&str] = &["::ANALYTIC", "::MULTIBODY", "::IMPULSE", "::MUJOCO"];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read src/") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The file's path under `src/`, with `/` separators.
fn rel(src: &Path, p: &Path) -> String {
    p.strip_prefix(src)
        .expect("under src")
        .to_string_lossy()
        .replace('\\', "/")
}

/// The layer a file of the library belongs to (`None` for the crate root and the binary).
fn layer_of(rel: &str) -> Option<&'static str> {
    let first = rel.split('/').next()?.trim_end_matches(".rs");
    LAYERS.iter().map(|(l, _)| *l).find(|l| *l == first)
}

/// The source with comments and the contents of string and character literals blanked out
/// (doc comments and messages may name anything), newlines kept so that offsets keep their
/// line numbers.
fn code(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    let mut i = 0;
    while i < c.len() {
        let rest2 = (c[i], c.get(i + 1).copied());
        if rest2 == ('/', Some('/')) {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if rest2 == ('/', Some('*')) {
            // Block comments nest in Rust.
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && matches!(c.get(i + 1), Some('"') | Some('#'))
            && (i == 0 || !(c[i - 1].is_alphanumeric() || c[i - 1] == '_'))
        {
            // A raw string r"..." or r#"..."#.
            let mut j = i + 1;
            let mut hashes = 0;
            while c.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            let close: Vec<char> = std::iter::once('"')
                .chain(std::iter::repeat_n('#', hashes))
                .collect();
            out.push_str(&" ".repeat(j + 1 - i));
            i = j + 1;
            while i < c.len() && !c[i..].starts_with(&close) {
                out.push(blank(c[i]));
                i += 1;
            }
            out.push_str(&" ".repeat(close.len().min(c.len() - i)));
            i += close.len();
        } else if c[i] == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' && i + 1 < c.len() {
                    out.push(' ');
                    i += 1;
                }
                out.push(blank(c[i]));
                i += 1;
            }
            out.push(' ');
            i += 1;
        } else if c[i] == '\'' && (c.get(i + 1) == Some(&'\\') || c.get(i + 2) == Some(&'\'')) {
            // A character literal ('"', '\n'); a lifetime ('a) has no closing quote there.
            let mut j = i + 1;
            if c.get(j) == Some(&'\\') {
                j += 2;
            } else {
                j += 1;
            }
            while j < c.len() && c[j] != '\'' {
                j += 1;
            }
            out.push_str(&" ".repeat(j + 1 - i));
            i = j + 1;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// The module path of a file under `src/` (`plant/rapier/multibody.rs` is
/// `[plant, rapier, multibody]`, `plant/mod.rs` is `[plant]`, `lib.rs` is `[]`).
fn module_of(rel: &str) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .trim_end_matches(".rs")
        .split('/')
        .map(str::to_string)
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod") | Some("lib") | Some("main")
    ) {
        parts.pop();
    }
    parts
}

/// What a path names: a module of this crate (its absolute module path) or an external crate.
#[derive(Debug, Clone, PartialEq)]
enum Named {
    /// `crate::a::b`, `super::b`, `freefloat::a` resolved to `[a, b, ...]`.
    Module(Vec<String>),
    /// `rapier3d_f64::...`.
    Crate(String),
}

/// Resolves a path's segments (`["super", "super", "output", "x"]`) seen from module `here`.
/// `None` for a path that names neither this crate nor a crate root (a local item, `self::`).
fn resolve(here: &[String], segs: &[&str]) -> Option<Named> {
    let first = *segs.first()?;
    match first {
        "crate" | "freefloat" => Some(Named::Module(
            segs[1..].iter().map(|s| s.to_string()).collect(),
        )),
        "super" => {
            let mut m = here.to_vec();
            let mut i = 0;
            while segs.get(i) == Some(&"super") {
                m.pop();
                i += 1;
            }
            m.extend(segs[i..].iter().map(|s| s.to_string()));
            Some(Named::Module(m))
        }
        "self" | "Self" => None,
        _ => Some(Named::Crate(first.to_string())),
    }
}

/// Expands a `use` tree (`crate::{model::System, output::{a, b as c}}`, whitespace removed,
/// `as` renames dropped) into its full paths.
fn expand_use(tree: &str) -> Vec<String> {
    let Some(open) = tree.find('{') else {
        return vec![tree.trim_end_matches("::self").to_string()];
    };
    let prefix = &tree[..open];
    let close = tree.rfind('}').unwrap_or(tree.len());
    let inner = &tree[open + 1..close];
    let mut items = Vec::new();
    let (mut depth, mut from) = (0, 0);
    for (i, ch) in inner.char_indices() {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&inner[from..i]);
                from = i + 1;
            }
            _ => {}
        }
    }
    items.push(&inner[from..]);
    items
        .into_iter()
        .filter(|it| !it.is_empty())
        .flat_map(|it| {
            if it == "self" {
                vec![prefix.trim_end_matches("::").to_string()]
            } else {
                expand_use(&format!("{prefix}{it}"))
            }
        })
        .collect()
}

/// Every module and external crate a file names, with the line it is named on: through `use`
/// declarations (grouped or not, `pub` or not) and through paths in the code (`crate::x::f()`,
/// `super::super::x`, `rapier3d_f64::...`). `code` is [`code`]'s output.
fn references(here: &[String], code: &str) -> Vec<(usize, Named)> {
    let line_at = |offset: usize| code[..offset].matches('\n').count() + 1;
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut out = Vec::new();
    let mut in_use = vec![false; code.len()];
    // `use` declarations.
    for (i, _) in code.match_indices("use") {
        let before = code[..i].chars().last();
        let after = code[i + 3..].chars().next();
        if before.is_some_and(is_ident) || !after.is_some_and(char::is_whitespace) {
            continue;
        }
        let Some(end) = code[i..].find(';').map(|e| i + e) else {
            continue;
        };
        in_use[i..end].iter_mut().for_each(|b| *b = true);
        let body = &code[i + 3..end];
        let words: Vec<&str> = body.split_whitespace().collect();
        let mut tree = String::new();
        let mut k = 0;
        while k < words.len() {
            if words[k] == "as" {
                // The alias goes; what is glued after it (`w,` or `w},`) stays.
                if let Some(alias) = words.get(k + 1) {
                    tree.push_str(alias.trim_start_matches(is_ident));
                }
                k += 2;
                continue;
            }
            tree.push_str(words[k]);
            k += 1;
        }
        for path in expand_use(&tree) {
            let segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
            if let Some(n) = resolve(here, &segs) {
                out.push((line_at(i), n));
            }
        }
    }
    // Paths in the code: an identifier followed by `::` that does not itself follow `::`.
    let bytes: Vec<char> = code.chars().collect();
    let mut offsets = Vec::with_capacity(bytes.len());
    let mut o = 0;
    for ch in &bytes {
        offsets.push(o);
        o += ch.len_utf8();
    }
    let mut i = 0;
    while i < bytes.len() {
        if !is_ident(bytes[i]) || (i > 0 && is_ident(bytes[i - 1])) {
            i += 1;
            continue;
        }
        let start = i;
        let preceded_by_path = start >= 2 && bytes[start - 1] == ':' && bytes[start - 2] == ':';
        let mut segs = Vec::new();
        let mut j = i;
        loop {
            let s = j;
            while j < bytes.len() && is_ident(bytes[j]) {
                j += 1;
            }
            segs.push(bytes[s..j].iter().collect::<String>());
            if j + 2 < bytes.len()
                && bytes[j] == ':'
                && bytes[j + 1] == ':'
                && is_ident(bytes[j + 2])
            {
                j += 2;
            } else {
                break;
            }
        }
        i = j.max(start + 1);
        if preceded_by_path || segs.len() < 2 || in_use[offsets[start]] {
            continue;
        }
        let refs: Vec<&str> = segs.iter().map(String::as_str).collect();
        if let Some(n) = resolve(here, &refs) {
            out.push((line_at(offsets[start]), n));
        }
    }
    out
}

/// The layer a module path belongs to (`None` for the crate root or a name that is no layer).
fn layer_of_module(m: &[String]) -> Option<&'static str> {
    let first = m.first()?;
    LAYERS.iter().map(|(l, _)| *l).find(|l| l == first)
}

/// Whether the line `code` of the file `rel` (under `src/`) is a plant naming the registry: the
/// registry lists the plants, so a plant file (anything under `plant/` but the registry itself
/// and `plant/mod.rs`, which declares it) that names `registry` closes the circle.
fn names_registry_from_a_plant(rel: &str, code: &str) -> bool {
    rel.starts_with("plant/")
        && rel != "plant/registry.rs"
        && rel != "plant/mod.rs"
        && code.contains("registry")
}

#[test]
fn imports_follow_the_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    let mut broken = Vec::new();
    let mut checked = 0;
    for path in &files {
        let r = rel(&src, path);
        let text = std::fs::read_to_string(path).expect("read source");
        let c = code(&text);
        let src_lines: Vec<&str> = text.lines().collect();
        let quote = |n: usize| src_lines.get(n - 1).map_or("", |l| l.trim());
        let layer = layer_of(&r);
        let here = module_of(&r);
        for (n, named) in references(&here, &c) {
            let at = format!("src/{r}:{n}");
            match named {
                Named::Module(m) => {
                    let (Some(l), Some(target)) = (layer, layer_of_module(&m)) else {
                        continue;
                    };
                    checked += 1;
                    let allowed = LAYERS.iter().find(|(x, _)| *x == l).unwrap().1;
                    if target != l && !allowed.contains(&target) {
                        broken.push(format!("{at}: layer '{l}' uses '{target}': {}", quote(n)));
                    }
                }
                Named::Crate(krate) => {
                    if let Some((_, homes)) = CONFINED.iter().find(|(k, _)| *k == krate) {
                        if !homes.iter().any(|h| r.starts_with(h)) {
                            broken.push(format!(
                                "{at}: '{krate}' is confined to {homes:?}: {}",
                                quote(n)
                            ));
                        }
                    }
                }
            }
        }
        for (n, line) in c.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let at = format!("src/{r}:{}", n + 1);
            let own_plant = r.starts_with("plant/");
            for p in CONCRETE_PLANTS {
                if !own_plant && line.contains(p) {
                    broken.push(format!(
                        "{at}: names the concrete plant '{p}' outside the plant layer: {}",
                        quote(n + 1)
                    ));
                }
            }
            if r.starts_with("run/") && PLANT_KINDS.iter().any(|k| line.contains(k)) {
                broken.push(format!(
                    "{at}: the run layer names a plant kind: {}",
                    quote(n + 1)
                ));
            }
            if names_registry_from_a_plant(&r, line) {
                broken.push(format!(
                    "{at}: a plant imports the registry back (the registry lists the plants, \
                     each plant defines its own kind): {}",
                    quote(n + 1)
                ));
            }
            if r.starts_with("scenario/") || r.starts_with("cli/") {
                continue;
            }
            if line.contains("format::Raw") || line.contains("scenario::format") {
                broken.push(format!(
                    "{at}: reads the raw scenario format outside scenario/: {}",
                    quote(n + 1)
                ));
            }
        }
    }
    println!(
        "{} files, {checked} layer references checked, {} broken",
        files.len(),
        broken.len()
    );
    assert!(
        broken.is_empty(),
        "forbidden imports:\n{}",
        broken.join("\n")
    );
}

/// The layers a snippet of file `rel` names (the checker's view of it).
fn layers_in(rel: &str, snippet: &str) -> Vec<&'static str> {
    references(&module_of(rel), &code(snippet))
        .into_iter()
        .filter_map(|(_, n)| match n {
            Named::Module(m) => layer_of_module(&m),
            Named::Crate(_) => None,
        })
        .collect()
}

/// The external crates a snippet names.
fn crates_in(snippet: &str) -> Vec<String> {
    references(&module_of("output/x.rs"), &code(snippet))
        .into_iter()
        .filter_map(|(_, n)| match n {
            Named::Crate(k) => Some(k),
            Named::Module(_) => None,
        })
        .collect()
}

/// The checker itself: a line that breaks each rule is caught (a test that could not fail
/// would prove nothing).
#[test]
fn the_architecture_check_catches_what_it_forbids() {
    assert!(names_registry_from_a_plant(
        "plant/rapier/multibody.rs",
        "use crate::plant::{registry, Plant};"
    ));
    assert!(names_registry_from_a_plant(
        "plant/mujoco/mod.rs",
        "plant: super::super::registry::MUJOCO.name,"
    ));
    assert!(!names_registry_from_a_plant(
        "plant/registry.rs",
        "&super::rapier::MULTIBODY,"
    ));
    assert!(!names_registry_from_a_plant(
        "run/job.rs",
        "use crate::plant::{registry, Plant};"
    ));
    // Plain paths, in `use` and in code.
    assert_eq!(
        layers_in("plant/x.rs", "use crate::scenario::Scenario;"),
        ["scenario"]
    );
    assert_eq!(
        layers_in("plant/x.rs", "let x = crate::output::report::fmt_num(1.0);"),
        ["output"]
    );
    // Comments, strings and character literals name nothing.
    assert!(layers_in("plant/x.rs", "// use crate::output::x;").is_empty());
    assert!(layers_in("plant/x.rs", "/* use crate::output::x; */ let a = 1;").is_empty());
    assert!(layers_in("plant/x.rs", r#"let s = "crate::output";"#).is_empty());
    assert!(layers_in("plant/x.rs", r##"let s = r#"use crate::output::x;"#;"##).is_empty());
    assert_eq!(
        layers_in("plant/x.rs", "let q = '\"'; use crate::output::x;"),
        ["output"]
    );
    // Grouped imports, nested groups, renames, `self` and `pub use`, over several lines.
    assert_eq!(
        layers_in(
            "plant/x.rs",
            "use crate::{\n    model::System,\n    output::{mcap::write as w, self},\n};"
        ),
        ["model", "output", "output"]
    );
    assert_eq!(
        layers_in("plant/x.rs", "pub use crate::{analysis::Figure};"),
        ["analysis"]
    );
    // `super::` resolved against the file's own module path.
    assert_eq!(
        layers_in("plant/rapier/multibody.rs", "use super::world::World;"),
        ["plant"]
    );
    assert_eq!(
        layers_in(
            "plant/rapier/multibody.rs",
            "use super::super::super::output::report;"
        ),
        ["output"]
    );
    assert_eq!(
        layers_in("plant/mod.rs", "use super::control::Controller;"),
        ["control"]
    );
    assert_eq!(
        layers_in("plant/rapier/mod.rs", "let c = super::super::run::x();"),
        ["run"]
    );
    assert_eq!(
        layers_in(
            "plant/x.rs",
            "use super::{registry::PlantKind, super::cli::args};"
        ),
        // `super::super::cli` is the top layer, which is no layer of the library's table.
        ["plant"]
    );
    // External crates, in `use` and in code; a local name that merely contains one is not it.
    assert!(crates_in("use rapier3d_f64::prelude::*;").contains(&"rapier3d_f64".to_string()));
    assert!(crates_in("let m: mcap::Summary = x;").contains(&"mcap".to_string()));
    assert!(crates_in("use {rayon::prelude::*, std::fs};").contains(&"rayon".to_string()));
    assert!(!crates_in("let mcap_path = 1;").contains(&"mcap".to_string()));
    assert!(!crates_in("use super::mcap::write;").contains(&"mcap".to_string()));
    assert!(!crates_in("let a = crate::output::mcap::write();").contains(&"mcap".to_string()));
    assert_eq!(layer_of("control/mod.rs"), Some("control"));
    assert_eq!(layer_of("se3.rs"), Some("se3"));
    assert_eq!(layer_of("lib.rs"), None);
    assert_eq!(module_of("plant/mod.rs"), ["plant"]);
    assert_eq!(
        module_of("plant/rapier/joint.rs"),
        ["plant", "rapier", "joint"]
    );
}
