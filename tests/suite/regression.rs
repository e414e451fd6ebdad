//! Every shipped scenario against its baseline (`validation/baselines/<name>.json`), with the
//! tolerances of `validation/tolerances.toml`: the gate after a modelling change.

use freefloat::analysis::analyze_job;
use freefloat::analysis::sizing::sized_job;
use freefloat::output::baseline::{check, outcome, table, Baseline, Outcome, Tolerances};
use freefloat::output::report::Report;
use freefloat::plant::registry;
use freefloat::run::Mode;
use freefloat::scenario::Scenario;
use std::path::Path;

fn regress(name: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc =
        Scenario::from_file(&root.join(format!("validation/scenarios/{name}.toml")), &[]).unwrap();
    let tol = Tolerances::from_file(&root.join("validation/tolerances.toml")).unwrap();
    let text = std::fs::read_to_string(root.join(format!("validation/baselines/{name}.json")))
        .unwrap_or_else(|e| panic!("no baseline for {name}: {e} (freefloat bless)"));
    let baseline: Baseline = serde_json::from_str(&text).unwrap();
    let engines: Vec<_> = registry::engines().collect();
    // As `freefloat check` runs it: the engines sized by their `substeps = "auto"`.
    let (job, sizing) =
        sized_job(&sc, &engines, Mode::ClosedLoop, || false, |_, _| Ok(())).unwrap();
    let report = Report::of(&sc, &job, &analyze_job(&sc, &job)).with_sizing(sizing);
    let rows = check(&baseline, &report, &tol);
    let o = outcome(&rows);
    println!("{name}: {o:?}\n{}", table(&rows, 100));
    // Built with the feature, the MuJoCo rows are compared too (a default build skips them).
    #[cfg(feature = "mujoco")]
    assert!(
        rows.iter().any(|r| r.plant == "mujoco"),
        "{name}: the baseline has no MuJoCo rows (bless with scripts/mujoco.sh's build)"
    );
    assert_eq!(
        o,
        Outcome::Holds,
        "{name} moved against its baseline:\n{}",
        table(&rows, 100)
    );
}

#[test]
fn ro() {
    regress("ro");
}

#[test]
fn ror() {
    regress("ror");
}

#[test]
fn rorr() {
    regress("rorr");
}

#[test]
fn spatial() {
    regress("spatial");
}

#[test]
fn ee() {
    regress("ee");
}

#[test]
fn singular() {
    regress("singular");
}

#[test]
fn urdf_ro() {
    regress("urdf_ro");
}

#[test]
fn urdf_ror() {
    regress("urdf_ror");
}

#[test]
fn spatial_null() {
    regress("spatial_null");
}

/// A baseline blessed by a build with the `mujoco` feature carries MuJoCo rows. A default
/// build must not fail on them nor drop them: `check` skips them, says so once for the plant
/// with the number of rows, and exits 0 when every row it can check holds; `bless` writes them
/// back verbatim (value and unit, and the plant's settings). The baseline is made in a scratch
/// folder from this build's own blessing, with two MuJoCo rows of values no run gives.
#[cfg(not(feature = "mujoco"))]
#[test]
fn a_default_build_skips_and_keeps_the_rows_of_a_plant_it_was_built_without() {
    use crate::support::{freefloat, scratch};
    let dir = scratch("regression", "not-built");
    let baselines = dir.to_str().unwrap();
    let scenario = "validation/scenarios/ro.toml";
    let out = freefloat(&["bless", scenario, "--baselines", baselines]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path = dir.join("ro.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let rows = serde_json::json!({
        "final_rotation": {"value": 12345.678, "unit": "deg"},
        "gjm_prediction_error_max": {"value": 9.87e-13, "unit": "1"},
    });
    let settings = serde_json::json!({"substeps": 7, "integrator": "rk4", "drive": "kinematic"});
    v["plants"]["mujoco"] = rows.clone();
    v["settings"]["plants"]["mujoco"] = settings.clone();
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();

    let out = freefloat(&["check", scenario, "--baselines", baselines]);
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}");
    assert_eq!(out.status.code(), Some(0), "{text}");
    let note = "mujoco: 2 stored rows not checked:\n  this binary was built without the \
                `mujoco` feature (bash scripts/mujoco.sh)\n";
    assert_eq!(
        text.matches(note).count(),
        1,
        "once, for the plant:\n{text}"
    );
    assert!(!text.contains("MISSING"), "{text}");

    let out = freefloat(&["bless", scenario, "--baselines", baselines]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{said}");
    assert!(said.contains("mujoco: 2 stored rows kept"), "{said}");
    let w: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(w["plants"]["mujoco"], rows, "the rows, verbatim");
    assert_eq!(w["settings"]["plants"]["mujoco"], settings);
    // Everything else is this build's own blessing, as before.
    let mut without = w.clone();
    without["plants"].as_object_mut().unwrap().remove("mujoco");
    without["settings"]["plants"]
        .as_object_mut()
        .unwrap()
        .remove("mujoco");
    v["plants"].as_object_mut().unwrap().remove("mujoco");
    v["settings"]["plants"]
        .as_object_mut()
        .unwrap()
        .remove("mujoco");
    assert_eq!(without, v);
    std::fs::remove_dir_all(&dir).ok();
}

/// A stored row of a plant that is neither in this build nor known to the registry is not
/// skipped: it is MISSING, a regression (exit 3 at the command line), in every build.
#[test]
fn a_stored_row_of_an_unknown_plant_is_missing() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tol = Tolerances::from_file(&root.join("validation/tolerances.toml")).unwrap();
    let report = synthetic_report();
    let mut baseline = freefloat::output::baseline::baseline_of(&report, &tol);
    assert_eq!(
        outcome(&check(&baseline, &report, &tol)),
        Outcome::Holds,
        "a report against its own baseline"
    );
    let row = freefloat::output::baseline::StoredFigure {
        value: 1.0,
        unit: "deg".into(),
    };
    baseline.plants.insert(
        "bogus".into(),
        [("final_rotation".to_string(), row)].into_iter().collect(),
    );
    let rows = check(&baseline, &report, &tol);
    println!("{}", table(&rows, 100));
    assert!(freefloat::output::baseline::not_built(&baseline, &report).is_empty());
    let bogus: Vec<_> = rows.iter().filter(|r| r.plant == "bogus").collect();
    assert_eq!(bogus.len(), 1);
    assert_eq!(
        bogus[0].verdict,
        freefloat::output::baseline::Verdict::Missing
    );
    assert_eq!(outcome(&rows), Outcome::Regressed);
}

/// A report of two plants with every baselined figure at 1, for checks that need no run.
fn synthetic_report() -> Report {
    use freefloat::analysis::{Figures, FIGURES};
    let mut f = Figures::default();
    for def in FIGURES {
        f.set(def.id, 1.0);
    }
    Report {
        joints: Default::default(),
        scenario: "synthetic".into(),
        settings: serde_json::json!({"plants": {"analytic": {}, "multibody": {}}}),
        plants: vec![("analytic".into(), f.clone()), ("multibody".into(), f)],
        sizing: Vec::new(),
    }
}
