//! Parameter sweeps (issue 5): the grid is what the ranges say; bad input is refused before
//! anything runs; the CSV has one row per variant, units in its header and, in each row, the
//! very figures `freefloat run` reports for that variant's overrides; the number of threads
//! changes no bit of it; a variant that fails is a row with its error while the others run.
//! Timings are not tested here: `cargo bench --bench sweep` measures the speed-up.

use crate::support::{self, entries, freefloat};
use freefloat::run::sweep::{Plan, RandomInitial, Vary, SPREAD_DEG, SPREAD_M};
use freefloat::scenario::{self, NumberKind};
use std::path::{Path, PathBuf};
use std::process::Output;

fn scratch(name: &str) -> PathBuf {
    support::fresh_path("sweep", name)
}

/// A short course of the paper's R-O: a variant takes a few milliseconds.
const SHORT: [&str; 4] = ["--set", "task.duration=0.3", "--set", "task.hold=0.0"];

/// A sweep of the short R-O course into `out`, with `args` after the scenario.
fn sweep(out: &Path, args: &[&str]) -> Output {
    let mut all = vec!["sweep", "ro", "--out", out.to_str().unwrap()];
    all.extend(SHORT);
    all.extend(args);
    freefloat(&all)
}

/// The fields of a CSV file as RFC 4180 writes them (quotes doubled inside quoted fields).
fn read_csv(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).expect("the CSV was written");
    let mut rows = Vec::new();
    let (mut row, mut field, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => row.push(std::mem::take(&mut field)),
            ('\n', false) => {
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            (c, _) => field.push(c),
        }
    }
    rows
}

fn base(set: &[&str]) -> scenario::Scenario {
    let mut all: Vec<String> = vec!["task.duration=0.3".into(), "task.hold=0.0".into()];
    all.extend(set.iter().map(|s| s.to_string()));
    scenario::load("ro", &all).expect("the short course loads")
}

/// A variant's overrides as `--set` writes them.
fn assignments(v: &freefloat::run::sweep::Variant) -> Vec<String> {
    v.overrides
        .iter()
        .map(|o| o.assignment().to_string())
        .collect()
}

fn plan(varies: &[&str], random: Option<RandomInitial>) -> Plan {
    let sc = base(&[]);
    let varies: Vec<Vary> = varies.iter().map(|v| Vary::parse(v).unwrap()).collect();
    let set = vec!["task.duration=0.3".to_string(), "task.hold=0.0".to_string()];
    Plan::new(&sc, &set, &varies, random).expect("a valid grid")
}

/// The grid is the ranges' Cartesian product, the first varied field fastest; values are the
/// decimal numbers a person writes; whole-number fields stay whole; random initial
/// configurations are seeded, within +-30 deg of the scenario's, and the same at every point.
#[test]
fn the_grid_is_what_the_ranges_say() {
    let p = plan(
        &[
            "engine.substeps=8:38:16",
            "controller.gain[0]=-0.1:-0.5:3",
            "task.rotation_deg=30:30:1",
        ],
        None,
    );
    let substeps: Vec<f64> = (0..16).map(|i| 8.0 + 2.0 * i as f64).collect();
    assert_eq!(p.len(), 16 * 3);
    assert_eq!(p.axes[0].values, substeps);
    assert_eq!(p.axes[0].kind, NumberKind::Integer);
    // Exactly the literals, not -0.30000000000000004.
    assert_eq!(p.axes[1].values, [-0.1, -0.3, -0.5]);
    assert_eq!(p.axes[1].kind, NumberKind::Real);
    assert_eq!(p.axes[2].values, [30.0]);
    assert_eq!(p.axes[0].unit, None);
    assert_eq!(p.axes[2].unit, Some("deg"));
    for (k, v) in p.variants.iter().enumerate() {
        assert_eq!(v.index, k);
        assert_eq!(v.point, [k % 16, (k / 16) % 3, 0], "first varied fastest");
    }
    assert_eq!(
        assignments(&p.variants[17]),
        [
            "engine.substeps=10",
            "controller.gain[0]=-0.3",
            "task.rotation_deg=30.0"
        ]
    );
    assert_eq!(
        plan(&["robot[0].link[0].mass=0.1:0.3:3"], None).axes[0].values,
        [0.1, 0.2, 0.3]
    );
    let down = plan(&["engine.substeps=38:8:16"], None).axes[0]
        .values
        .clone();
    assert_eq!(down, substeps.iter().rev().copied().collect::<Vec<_>>());
    // Paths are written canonically, whichever way they were given.
    let dotted = plan(&["robot.0.link.1.mass=90:110:3"], None);
    assert_eq!(dotted.axes[0].field, "robot[0].link[1].mass");
    assert_eq!(dotted.axes[0].unit, Some("kg"));

    let random = |seed| RandomInitial { count: 4, seed };
    let a = plan(&["engine.substeps=8:12:3"], Some(random(11)));
    assert_eq!(
        a,
        plan(&["engine.substeps=8:12:3"], Some(random(11))),
        "seeded"
    );
    assert_ne!(a, plan(&["engine.substeps=8:12:3"], Some(random(12))));
    let init = a.initials.as_ref().unwrap();
    assert_eq!(a.len(), 3 * 4);
    assert_eq!(init.configurations.len(), 4);
    let written = [45.0, -90.0, 45.0];
    let mut widest: f64 = 0.0;
    for c in &init.configurations {
        for (x, w) in c.iter().zip(written) {
            widest = widest.max((x - w).abs());
        }
    }
    println!("random initial angles: widest draw {widest:.2} deg from the scenario's (bound {SPREAD_DEG})");
    assert!(
        widest <= SPREAD_DEG,
        "the draws stay within +-{SPREAD_DEG} deg"
    );
    assert!(
        widest > 0.5 * SPREAD_DEG,
        "12 draws spread over the interval"
    );
    for v in &a.variants {
        let j = v.initial.unwrap();
        assert_eq!(j, v.index / 3, "initial configurations slowest");
        let expected: Vec<String> = init
            .fields
            .iter()
            .zip(&init.configurations[j])
            .map(|(f, x)| format!("{}={x:?}", f.path))
            .collect();
        assert_eq!(
            assignments(v)[1..],
            expected[..],
            "configuration {j} the same at every grid point"
        );
    }
    assert_eq!(init.fields[1].path, "robot[0].link[1].angle_deg");

    // A prismatic joint's initial coordinate is its offset, drawn within +-SPREAD_M of its own.
    let spatial = scenario::Scenario::from_toml(
        super::support::SPATIAL_TOML,
        Path::new("<spatial test system>"),
        &[],
    )
    .unwrap();
    let only = Plan::new(&spatial, &[], &[], Some(random(3))).unwrap();
    assert_eq!(only.len(), 4, "random configurations alone");
    let init = only.initials.as_ref().unwrap();
    let k = init
        .fields
        .iter()
        .position(|f| f.path == "robot[0].link[2].offset")
        .expect("the prismatic joint's field");
    let widest = init
        .configurations
        .iter()
        .map(|c| (c[k] - 0.1).abs())
        .fold(0.0, f64::max);
    println!("random prismatic offsets: widest draw {widest:.3} m from 0.1 m (bound {SPREAD_M})");
    assert!(widest <= SPREAD_M);
}

/// Every kind of bad input exits 1 before anything runs, naming the field and the rule, and
/// writes nothing: not even the output folder is made.
#[test]
fn bad_input_is_refused_before_anything_runs() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--vary", "engine.foo=1:2:3"],
            &["engine.foo", "unknown field `foo`"],
        ),
        (
            &["--vary", "engine.drive=1:2:2"],
            &["engine.drive", "holds a string, not a number"],
        ),
        (
            &["--vary", "task.planar=0:1:2"],
            &["task.planar", "holds true or false, not a number"],
        ),
        (
            &["--vary", "engine.substeps=8:38"],
            &["engine.substeps=8:38", "START:STOP:COUNT"],
        ),
        (
            &["--vary", "task.duration=nan:1:2"],
            &["task.duration", "START 'nan' must be a finite number"],
        ),
        (
            &["--vary", "engine.substeps=8:38:0"],
            &["engine.substeps", "COUNT must be at least 1"],
        ),
        (
            &["--vary", "engine.substeps=8:38:15"],
            &["engine.substeps", "whole number", "COUNT = 11 or 16"],
        ),
        (
            &["--vary", "controller.gain[5]=-0.1:-0.2:2"],
            &["controller.gain[5]", "index 5 out of range"],
        ),
        (
            &[
                "--vary",
                "engine.substeps=8:9:2",
                "--vary",
                "engine.substeps=8:9:2",
            ],
            &["engine.substeps", "varied twice"],
        ),
        (
            &[
                "--vary",
                "engine.substeps=1:100:100",
                "--vary",
                "engine.pgs_iterations=1:101:101",
            ],
            &["100 x 101 = 10100 variants", "more than the 10000"],
        ),
        (
            &["--vary", "engine.substeps=8:9:2", "--random-initial", "0"],
            &["--random-initial", "at least 1"],
        ),
        (
            &["--vary", "engine.substeps=0:30:16"],
            &[
                "variant 0 (engine.substeps=0)",
                "engine.substeps: must be at least 1",
            ],
        ),
        (
            &["--vary", "controller.computation_delay=0:40:5"],
            &[
                "variant 3 (controller.computation_delay=30)",
                "not shorter than the run",
            ],
        ),
    ];
    for (i, (args, said)) in cases.iter().enumerate() {
        let out = scratch(&format!("bad{i}"));
        let r = sweep(&out, args);
        let err = String::from_utf8_lossy(&r.stderr);
        println!(
            "{}: exit {:?}: {}",
            args.join(" "),
            r.status.code(),
            err.trim()
        );
        assert_eq!(r.status.code(), Some(1), "{args:?}: {err}");
        for s in *said {
            assert!(
                err.contains(s),
                "{args:?}: the message must say '{s}': {err}"
            );
        }
        assert!(!out.exists(), "{args:?} wrote {:?}", entries(&out));
    }
}

/// The CSV has one row per variant in grid order, `<plant>.<figure> [<unit>]` columns for every
/// headline figure of the registry, and each figure is the one `freefloat run` reports for the
/// variant's overrides, to the last bit (through the report JSON); a plot per headline figure.
#[test]
fn csv_rows_carry_units_and_the_figures_run_reports() {
    let out = scratch("csv");
    let r = sweep(&out, &["--vary", "engine.substeps=8:16:3"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let rows = read_csv(&out.join("ro.sweep.csv"));
    let header = &rows[0];
    let headline: Vec<_> = freefloat::analysis::FIGURES
        .iter()
        .filter(|f| f.headline)
        .collect();
    assert_eq!(header[..3], ["variant", "engine.substeps", "status"]);
    assert_eq!(
        header.len(),
        3 + 2 * headline.len(),
        "analytic and multibody, every headline"
    );
    for (k, f) in headline.iter().enumerate() {
        assert_eq!(header[3 + k], format!("analytic.{} [{}]", f.name, f.unit));
        assert_eq!(
            header[3 + headline.len() + k],
            format!("multibody.{} [{}]", f.name, f.unit)
        );
    }
    assert_eq!(rows.len(), 1 + 3, "one row per variant");
    for (k, (row, m)) in rows[1..].iter().zip(["8", "12", "16"]).enumerate() {
        assert_eq!(row[..3], [k.to_string().as_str(), m, "ok"]);
    }
    // Variant 1 as `freefloat run` runs it.
    let single = scratch("csv-run");
    let mut args = vec![
        "run",
        "ro",
        "--no-log",
        "--no-plots",
        "--out",
        single.to_str().unwrap(),
    ];
    args.extend(SHORT);
    args.extend(["--set", "engine.substeps=12"]);
    let run = freefloat(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(single.join("ro.report.json")).unwrap())
            .unwrap();
    let mut compared = 0;
    for (name, cell) in header.iter().zip(&rows[2]).skip(3) {
        let (plant, rest) = name.split_once('.').unwrap();
        let figure = rest.split(" [").next().unwrap();
        let reported = report["plants"][plant][figure]["value"].as_f64().unwrap();
        let swept: f64 = cell.parse().unwrap();
        assert_eq!(
            swept.to_bits(),
            reported.to_bits(),
            "{name}: sweep {swept:e}, run {reported:e}"
        );
        compared += 1;
    }
    println!("variant 1 (engine.substeps=12): {compared} figures equal `run`'s bit for bit");
    for f in &headline {
        let svg = std::fs::read_to_string(out.join(format!("ro.sweep-{}.svg", f.name))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains(f.name),
            "plot of {}",
            f.name
        );
    }
    assert_eq!(
        entries(&out).len(),
        1 + headline.len(),
        "the CSV and the plots, nothing else"
    );
    std::fs::remove_dir_all(&out).ok();
    std::fs::remove_dir_all(&single).ok();
}

/// The threads change no bit: rows in grid order, full-precision figures.
#[test]
fn the_csv_is_identical_with_one_and_two_threads() {
    let grid = [
        "--vary",
        "engine.substeps=8:20:4",
        "--vary",
        "controller.gain[0]=-0.2:-0.4:2",
        "--random-initial",
        "2",
        "--seed",
        "5",
        "--no-plots",
    ];
    let mut csv = Vec::new();
    for threads in ["1", "2"] {
        let out = scratch(&format!("threads{threads}"));
        let mut args = grid.to_vec();
        args.extend(["--threads", threads]);
        let r = sweep(&out, &args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        csv.push(std::fs::read(out.join("ro.sweep.csv")).unwrap());
        std::fs::remove_dir_all(&out).ok();
    }
    let rows = csv[0].iter().filter(|&&b| b == b'\n').count() - 1;
    println!(
        "16 variants: {rows} rows, {} bytes with 1 thread, {} with 2",
        csv[0].len(),
        csv[1].len()
    );
    assert_eq!(rows, 16);
    assert!(csv[0] == csv[1], "the CSV differs between 1 and 2 threads");
}

/// A variant whose run fails (J* below `controller.min_singular_value` at the start) is a row
/// with its error and empty figures; the others run; the command exits 1 after writing.
#[test]
fn a_failing_variant_is_reported_and_the_others_still_run() {
    let out = scratch("failing");
    // R-O starts with sigma_min(J*) = 0.0635: the limit 0.1 stops the third variant at t = 0.
    let r = sweep(
        &out,
        &["--vary", "controller.min_singular_value=0.01:0.1:3"],
    );
    let err = String::from_utf8_lossy(&r.stderr);
    println!("exit {:?}: {}", r.status.code(), err.trim());
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("1 of 3 variants failed"), "{err}");
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        stdout.contains("2 run, 1 failed") && stdout.contains("variant 2"),
        "{stdout}"
    );
    let rows = read_csv(&out.join("ro.sweep.csv"));
    assert_eq!(rows.len(), 1 + 3);
    for row in &rows[1..3] {
        assert_eq!(row[2], "ok");
        assert!(row[3..].iter().all(|c| c.parse::<f64>().is_ok()), "{row:?}");
    }
    let failed = &rows[3];
    assert!(
        failed[2].contains("J* is singular") && failed[2].contains("min_singular_value"),
        "{failed:?}"
    );
    assert!(
        failed[3..].iter().all(|c| c.is_empty()),
        "no figures for the failed variant"
    );
    assert!(
        out.join("ro.sweep-final_attitude_error.svg").is_file(),
        "plots written too"
    );
    std::fs::remove_dir_all(&out).ok();
}

/// Ctrl-C stops the sweep between samples: exit 130, nothing written (no CSV, no plot, no
/// staging folder).
#[cfg(unix)]
#[test]
fn ctrl_c_stops_a_sweep_with_exit_130_and_writes_nothing() {
    let out = scratch("sigint");
    // Each variant takes minutes; interrupt once the sweep has staged its outputs.
    let r = support::signalled_when(
        &[
            "sweep",
            "ror",
            "--vary",
            "engine.substeps=30:40:6",
            "--set",
            "task.hold=300",
            "--out",
            out.to_str().unwrap(),
        ],
        "-INT",
        || support::staging_in(&out),
    );
    let err = String::from_utf8_lossy(&r.stderr);
    println!("exit {:?}: {}", r.status.code(), err.trim());
    assert_eq!(r.status.code(), Some(130), "{err}");
    assert!(entries(&out).is_empty(), "left behind: {:?}", entries(&out));
    std::fs::remove_dir_all(&out).ok();
}

/// A URDF robot's initial coordinates are `robot[r].angles_deg.<joint>` (the helper's first
/// version found no joints in one and drew configurations of nothing): every movable, unlocked
/// joint in J* column order, named or left at the URDF's zero, and each drawn configuration,
/// set through those fields, is exactly the initial state the scenario then starts from.
#[test]
fn urdf_robots_draw_their_initial_joints_by_name() {
    let path = "validation/scenarios/urdf_ror.toml";
    let sc = scenario::load(path, &[]).expect("urdf_ror loads");
    let p = Plan::new(&sc, &[], &[], Some(RandomInitial { count: 3, seed: 5 })).unwrap();
    let init = p.initials.as_ref().unwrap();
    assert_eq!(
        init.fields.len(),
        sc.system.dof(),
        "one field per coordinate"
    );
    for (f, joint) in init.fields.iter().zip(&sc.system.joints) {
        let (robot, name) = joint.name.split_once('/').unwrap();
        let r = sc
            .system
            .robots
            .iter()
            .position(|b| b.name == robot)
            .unwrap();
        assert_eq!(f.path, format!("robot[{r}].angles_deg.{name}"));
        assert_eq!(f.kind, joint.kind);
    }
    assert!(
        init.fields.iter().all(|f| !f.path.contains("finger")),
        "locked joints own no coordinate"
    );
    let written = |path: &str| init.fields.iter().find(|f| f.path == path).unwrap().written;
    assert_eq!(written("robot[0].angles_deg.elbow_pitch"), -50.0);
    assert_eq!(written("robot[1].angles_deg.elbow_pitch"), -80.0);
    assert_eq!(
        written("robot[0].angles_deg.shoulder_roll"),
        0.0,
        "left at zero"
    );
    for v in &p.variants {
        let varied = scenario::load(path, &assignments(v)).expect("a drawn configuration loads");
        let drawn = &init.configurations[v.initial.unwrap()];
        for (i, (x, f)) in drawn.iter().zip(&init.fields).enumerate() {
            // The scenario converts degrees to radians once; the same conversion here gives
            // the same bits.
            let q = x.to_radians();
            assert_eq!(
                varied.initial.q[i].to_bits(),
                q.to_bits(),
                "{}: drawn {x}, starts at {} rad",
                f.path,
                varied.initial.q[i]
            );
        }
    }
}

/// Issue 22, item 3: a variant was a list of `--set` strings parsed again per variant, and the
/// scenario and its URDF files were read again for each. Now a variant is a typed override of
/// the scenario as loaded (`Scenario::with_overrides`), which reads no file: every variant of a
/// URDF scenario (base `--set`s, a varied URDF link mass, random initial joints) is exactly the
/// scenario `freefloat run --set ...` loads (model, initial state, controller, plants, the
/// echoed text, compared through their full-precision Debug forms, so to the bit), and the
/// variants still build, the same, after the URDF files are gone.
#[test]
fn variants_are_the_scenarios_run_loads_and_read_no_file_again() {
    let dir = support::scratch("sweep", "typed");
    let robots = dir.join("robots");
    let scenarios = dir.join("scenarios");
    std::fs::create_dir_all(&robots).unwrap();
    std::fs::create_dir_all(&scenarios).unwrap();
    for f in ["arm7.urdf", "arm6.urdf"] {
        std::fs::copy(Path::new("validation/robots").join(f), robots.join(f)).unwrap();
    }
    let path = scenarios.join("urdf_ror.toml");
    std::fs::copy("validation/scenarios/urdf_ror.toml", &path).unwrap();
    let path = path.to_str().unwrap();
    let set = vec!["task.duration=0.5".to_string(), "task.hold=0.0".to_string()];
    let sc = scenario::load(path, &set).expect("the copy loads");
    let link = sc.system.bodies[sc.system.joints[2].child].name.clone();
    let link = link.rsplit('/').next().unwrap().to_string();
    let varies = [Vary::parse(&format!("robot[0].links.{link}.mass=2:4:3")).unwrap()];
    let p = Plan::new(
        &sc,
        &set,
        &varies,
        Some(RandomInitial { count: 2, seed: 7 }),
    )
    .unwrap();
    assert_eq!(p.len(), 6);
    let whole = |s: &scenario::Scenario| {
        format!(
            "{:?}\n{:?}\n{:?}\n{:?}\n{:?}\n{:?} {:?} {}\n{:?}",
            s.system,
            s.initial,
            s.initial_written,
            s.control,
            s.plants,
            s.agreement_target,
            s.samples,
            s.source,
            s.files
        )
    };
    let pool = freefloat::run::sweep::Pool::new(Some(1)).unwrap();
    let built = p.scenarios(&sc, &pool).expect("every variant builds");
    for (v, variant) in p.variants.iter().zip(&built) {
        let mut all = set.clone();
        all.extend(assignments(v));
        let loaded = scenario::load(path, &all).expect("the variant loads with --set");
        assert_eq!(whole(variant), whole(&loaded), "variant {}", v.index);
    }
    // The varied mass reached the model: the totals step by the range's 1 kg (to the round-off
    // of a sum of a few hundred kg, 1e-12 kg).
    let masses: Vec<f64> = built[..3].iter().map(|s| s.system.total_mass()).collect();
    for w in masses.windows(2) {
        assert!((w[1] - w[0] - 1.0).abs() < 1e-12, "{masses:?}");
    }
    std::fs::remove_dir_all(&robots).unwrap();
    let again = p.scenarios(&sc, &pool).expect("no URDF file is read again");
    for (a, b) in built.iter().zip(&again) {
        assert_eq!(whole(a), whole(b));
    }
    std::fs::remove_dir_all(&dir).ok();
}
