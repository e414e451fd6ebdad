//! Every shipped scenario against its baseline (`validation/baselines/<name>.json`), with the
//! tolerances of `validation/tolerances.toml`: the gate after a modelling change.

use freefloat::analysis::analyze_job;
use freefloat::output::baseline::{check, outcome, table, Baseline, Outcome, Tolerances};
use freefloat::output::report::Report;
use freefloat::plant::registry;
use freefloat::run::{run_job, Mode};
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
    let job = run_job(&sc, &engines, Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    let report = Report::of(&sc, &job, &analyze_job(&sc, &job));
    let rows = check(&baseline, &report, &tol);
    let o = outcome(&rows);
    println!("{name}: {o:?}\n{}", table(&rows, 100));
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
