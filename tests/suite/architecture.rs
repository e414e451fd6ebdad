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

/// The code of a line: comments and string literals dropped (doc comments and messages may
/// name anything).
fn code(line: &str) -> String {
    let t = line.trim_start();
    if t.starts_with("//") {
        return String::new();
    }
    let mut out = String::new();
    let mut in_str = false;
    let mut prev = ' ';
    for c in line.chars() {
        if c == '"' && prev != '\\' {
            in_str = !in_str;
            prev = c;
            continue;
        }
        if !in_str {
            out.push(c);
        }
        prev = c;
    }
    match out.find("//") {
        Some(i) => out[..i].to_string(),
        None => out,
    }
}

/// Every layer a line of code names through `crate::layer` (or `freefloat::layer`).
fn layers_named(code: &str) -> Vec<&'static str> {
    let mut out = Vec::new();
    for prefix in ["crate::", "freefloat::"] {
        for (i, _) in code.match_indices(prefix) {
            let rest = &code[i + prefix.len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if let Some((l, _)) = LAYERS.iter().find(|(l, _)| *l == name) {
                out.push(*l);
            }
        }
    }
    out
}

/// Whether `code` names the crate `krate` as a path root (`krate::` or `use krate`).
fn names_crate(code: &str, krate: &str) -> bool {
    code.match_indices(krate).any(|(i, _)| {
        let before = code[..i].chars().last();
        let after = &code[i + krate.len()..];
        let boundary = before.is_none_or(|c| !(c.is_alphanumeric() || c == '_' || c == ':'));
        boundary && (after.starts_with("::") || (after.starts_with(';') && code.contains("use ")))
    })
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
        let layer = layer_of(&r);
        for (n, line) in text.lines().enumerate() {
            let c = code(line);
            if c.trim().is_empty() {
                continue;
            }
            let at = format!("src/{r}:{}", n + 1);
            if let Some(l) = layer {
                let allowed = LAYERS.iter().find(|(x, _)| *x == l).unwrap().1;
                for named in layers_named(&c) {
                    checked += 1;
                    if named != l && !allowed.contains(&named) {
                        broken.push(format!("{at}: layer '{l}' uses '{named}': {}", line.trim()));
                    }
                }
            }
            for (krate, homes) in CONFINED {
                if names_crate(&c, krate) && !homes.iter().any(|h| r.starts_with(h)) {
                    broken.push(format!(
                        "{at}: '{krate}' is confined to {homes:?}: {}",
                        line.trim()
                    ));
                }
            }
            let own_plant = r.starts_with("plant/");
            for p in CONCRETE_PLANTS {
                if !own_plant && c.contains(p) {
                    broken.push(format!(
                        "{at}: names the concrete plant '{p}' outside the plant layer: {}",
                        line.trim()
                    ));
                }
            }
            if r.starts_with("run/") && PLANT_KINDS.iter().any(|k| c.contains(k)) {
                broken.push(format!(
                    "{at}: the run layer names a plant kind: {}",
                    line.trim()
                ));
            }
            if names_registry_from_a_plant(&r, &c) {
                broken.push(format!(
                    "{at}: a plant imports the registry back (the registry lists the plants, \
                     each plant defines its own kind): {}",
                    line.trim()
                ));
            }
            if r.starts_with("scenario/") || r.starts_with("cli/") {
                continue;
            }
            if c.contains("format::Raw") || c.contains("scenario::format") {
                broken.push(format!(
                    "{at}: reads the raw scenario format outside scenario/: {}",
                    line.trim()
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
    assert_eq!(layers_named("use crate::scenario::Scenario;"), ["scenario"]);
    assert_eq!(
        layers_named("let x = crate::output::report::fmt_num(1.0);"),
        ["output"]
    );
    assert!(layers_named(&code("// use crate::output::x;")).is_empty());
    assert!(layers_named(&code(r#"let s = "crate::output";"#)).is_empty());
    assert!(names_crate("use rapier3d_f64::prelude::*;", "rapier3d_f64"));
    assert!(names_crate("let m: mcap::Summary = x;", "mcap"));
    assert!(!names_crate("let mcap_path = 1;", "mcap"));
    assert!(!names_crate("use super::mcap::write;", "mcap"));
    assert_eq!(layer_of("control/mod.rs"), Some("control"));
    assert_eq!(layer_of("se3.rs"), Some("se3"));
    assert_eq!(layer_of("lib.rs"), None);
}
