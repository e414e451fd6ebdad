//! `substeps = "auto"` (issue 20 item 1): each engine sized to the agreement target by pilot
//! runs, on the 3-D `spatial` scenario (three robots, a full twist task about a skew axis),
//! shortened to 3 s of motion and 0.5 s of hold so that a test runs in seconds.

use super::support::{own_figures, preset};
use freefloat::analysis::convergence::AGREEMENT_FIGURES;
use freefloat::analysis::sizing::{sized_job, Choice};
use freefloat::analysis::FigureId;
use freefloat::plant::rapier::{IMPULSE, MULTIBODY};
use freefloat::run::{run_job, Mode, Stop};
use freefloat::scenario::Scenario;

fn spatial(set: &[&str]) -> Scenario {
    let mut all = vec!["task.duration=3", "task.hold=0.5", "engine.substeps=auto"];
    all.extend_from_slice(set);
    preset(SPATIAL, &all)
}

const SPATIAL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/validation/scenarios/spatial.toml"
);

fn go(_: usize, _: usize) -> Result<(), Stop> {
    Ok(())
}

/// The sized multibody meets the target, its fit predicts its figures, and its count is the
/// fewest: fewer substeps miss.
///
/// - The fitted orders are rapier's first order: within 0.02 of 1 (measured 1.000 to three
///   digits on every shipped scenario; a pilot outside the asymptotic range would show here).
/// - Each figure the fit predicts at the chosen count is within 2% of the run's own (measured
///   to 0.1%): a fit worse than the 5% margin would let a run miss the target.
/// - Every agreement figure of the run meets the target: what "auto" promises.
/// - At 85% of the fitted (unraised) count, the decisive figure misses: the count is not
///   oversized by more than the margin (a first-order figure at 0.85 of the count is 1/0.85 =
///   1.18 times the target).
#[test]
fn auto_sizes_the_multibody_to_the_fewest_substeps_that_meet_the_target() {
    let sc = spatial(&[]);
    let target = sc.agreement_target;
    assert_eq!(target, 1e-5, "the shipped target");
    let (job, sizing) = sized_job(&sc, &[&MULTIBODY], Mode::ClosedLoop, || false, go).unwrap();
    assert_eq!(sizing.len(), 1);
    let z = &sizing[0];
    println!("{}: {} substeps: {}", z.plant, z.substeps, z.why);
    assert_eq!(z.choice, Choice::Fitted);
    assert_eq!(
        z.pilots.iter().map(|p| p.substeps).collect::<Vec<_>>(),
        [2, 4]
    );
    let figures = own_figures(&sc, &job.trajectories[1]);
    for (i, id) in AGREEMENT_FIGURES.iter().enumerate() {
        let p = z.orders[i].expect("every figure has an order");
        let (want, got) = (z.predicted[i].unwrap(), figures.value(*id));
        println!(
            "{}: order {p:.4}, predicted {want:.4e}, run {got:.4e}",
            id.name()
        );
        assert!((p - 1.0).abs() < 0.02, "{}: order {p}", id.name());
        assert!(
            ((want - got) / got).abs() < 0.02,
            "{}: {want} vs {got}",
            id.name()
        );
        assert!(got <= target, "{}: {got} above the target", id.name());
    }
    let settings = &job.settings[1];
    assert_eq!(settings.engine.substeps, z.substeps);
    assert!(!settings.engine.auto_substeps, "the plant ran at a count");

    let fitted = z.needed.iter().flatten().copied().max().unwrap();
    let decisive = AGREEMENT_FIGURES[z.needed.iter().position(|&n| n == Some(fitted)).unwrap()];
    let fewer = (fitted as f64 * 0.85).floor() as usize;
    let n = fewer.to_string();
    let sc_fewer = spatial(&[&format!("engine.substeps={n}")]);
    let job = run_job(&sc_fewer, &[&MULTIBODY], Mode::ClosedLoop, go).unwrap();
    let v = own_figures(&sc_fewer, &job.trajectories[1]).value(decisive);
    println!("at {fewer} substeps {}: {v:.4e}", decisive.name());
    assert!(v > target, "{}: {v} at {fewer} substeps", decisive.name());
}

/// A pilot that meets the target is the run: with `engine.target = 1e-2` the first pilot (2
/// substeps) meets it, and the job's multibody trajectory is that of a run at 2 substeps bit for
/// bit (the same plant, drive and probes; nothing is run twice). The impulse-joint plant is not
/// sized and says why; a fixed count asks for no sizing.
#[test]
fn a_pilot_that_meets_the_target_is_the_run_and_a_fixed_count_is_not_sized() {
    let sc = spatial(&["engine.target=1e-2"]);
    let (job, sizing) =
        sized_job(&sc, &[&MULTIBODY, &IMPULSE], Mode::ClosedLoop, || false, go).unwrap();
    let z = &sizing[0];
    println!("first pilot: {:?}", z.pilots[0]);
    assert_eq!((z.choice, z.substeps), (Choice::PilotMet, 2), "{}", z.why);
    assert_eq!(sizing[1].choice, Choice::NotSized);
    assert!(
        sizing[1].why.contains("pgs_iterations"),
        "{}",
        sizing[1].why
    );
    assert_eq!(
        job.settings[2].engine.substeps, 33,
        "impulse at the default"
    );

    let fixed = spatial(&["engine.target=1e-2", "engine.substeps=2"]);
    let (again, none) = sized_job(&fixed, &[&MULTIBODY], Mode::ClosedLoop, || false, go).unwrap();
    assert!(none.is_empty(), "a count is not sized");
    let (a, b) = (&job.trajectories[1], &again.trajectories[1]);
    assert_eq!(a.samples.len(), b.samples.len());
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!(x.state, y.state, "sample {}", x.k);
        assert_eq!(x.applied, y.applied, "sample {}", x.k);
    }
    assert_eq!(
        a.probes.len(),
        b.probes.len(),
        "the pilot was probed as a run"
    );
    let figure = FigureId::GjmPredictionErrorMedian;
    assert_eq!(
        own_figures(&sc, a).value(figure),
        own_figures(&fixed, b).value(figure)
    );
}

/// In a replay the pilots replay the reference's rates too: the sized run is a replay.
#[test]
fn a_replay_is_sized_under_the_replay() {
    let sc = spatial(&["engine.target=1e-2"]);
    let (job, sizing) = sized_job(&sc, &[&MULTIBODY], Mode::Replay, || false, go).unwrap();
    assert_eq!(
        (sizing[0].choice, sizing[0].substeps),
        (Choice::PilotMet, 2)
    );
    let replay = run_job(
        &spatial(&["engine.target=1e-2", "engine.substeps=2"]),
        &[&MULTIBODY],
        Mode::Replay,
        go,
    )
    .unwrap();
    let (a, b) = (&job.trajectories[1], &replay.trajectories[1]);
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!(
            x.applied, y.applied,
            "the reference's rates, sample {}",
            x.k
        );
        assert_eq!(x.state, y.state, "sample {}", x.k);
    }
}

/// `substeps` takes a count or "auto", and `engine.target` a relative agreement: anything else
/// is refused naming the field and the rule.
#[test]
fn bad_substeps_and_targets_are_refused_by_name() {
    for (set, field, rule) in [
        ("engine.substeps=fast", "engine.substeps", "\"auto\""),
        ("mujoco.substeps=-3", "mujoco.substeps", "at least 1"),
        ("engine.target=0", "engine.target", "between 1e-13 and 1"),
        ("engine.target=2", "engine.target", "between 1e-13 and 1"),
        ("engine.target=nan", "engine.target", "between 1e-13 and 1"),
    ] {
        let err = freefloat::scenario::load(SPATIAL, &[set.to_string()])
            .err()
            .unwrap_or_else(|| panic!("{set} is refused"))
            .to_string();
        println!("{set}: {err}");
        assert!(err.contains(field) && err.contains(rule), "{set}: {err}");
    }
}

/// A target no count within the 10 000-substep limit reaches is refused after the pilots, with
/// the figures that say so and what to change; the run exits non-zero and writes nothing.
#[test]
fn a_target_past_the_substep_limit_is_refused_and_nothing_is_written() {
    let dir = super::support::scratch("sizing", "unreachable");
    let out = super::support::freefloat(&[
        "run",
        "ror",
        "--set",
        "engine.target=1e-10",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    println!("{err}");
    assert_eq!(out.status.code(), Some(1), "{err}");
    for want in [
        "multibody cannot meet the 1e-10 agreement target",
        "within the 10000 substeps",
        "pilots at 2 and 4 substeps",
        "order 1.00",
        "engine.target",
        "engine.substeps",
    ] {
        assert!(err.contains(want), "{want}: {err}");
    }
    assert!(super::support::entries(&dir).is_empty(), "nothing written");
    std::fs::remove_dir_all(&dir).ok();
}

/// `converge --engine all` puts the engines on one page (issue 19 item 4): per engine its
/// orders and the fewest substeps for the target, and that count run again. The multibody's run
/// at its count meets the target to the fit's accuracy (1%: the count is the fit's, with no
/// margin, and the fit predicts the figures to 0.1% on the shipped scenarios).
#[test]
fn converge_compares_the_engines_and_runs_each_at_its_count() {
    let dir = super::support::scratch("sizing", "compare");
    let d = dir.to_str().unwrap();
    let out = super::support::freefloat(&[
        "converge",
        SPATIAL,
        "--engine",
        "all",
        "--substeps",
        "2,4",
        "--set",
        "task.duration=3",
        "--set",
        "task.hold=0.5",
        "--out",
        d,
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = &text[text.find("engines compared").expect("the comparison")..];
    println!("{table}");
    for engine in ["multibody", "impulse"] {
        assert!(table.contains(engine), "{engine} in the table");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("spatial.converge.json")).unwrap())
            .unwrap();
    let multibody = &json[0];
    assert_eq!(multibody["engine"], "multibody");
    let n = multibody["substeps_for_target"]["all"].as_u64().unwrap();
    let at = &multibody["at_target"];
    assert_eq!(at["substeps"].as_u64(), Some(n));
    for f in [
        "gjm_median",
        "angular_momentum_drift",
        "linear_momentum_drift",
    ] {
        let v = at[f].as_f64().unwrap();
        assert!(v <= 1.01e-5, "{f} {v} at {n} substeps");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A light 7-joint arm of the iiwa class (issue 20 target; written for the project: 25.5 kg in
/// seven links of 0.13-0.40 m about alternating z / y axes, holding a 10 kg object), a fast
/// 3-D turn of the object: the count `"auto"` picks is within 20% of the fewest that meets the
/// target. Checked from both sides: the run at the chosen count meets it, and at the chosen
/// count over 1.2 a figure misses, so the fewest is more than chosen / 1.2.
#[test]
fn on_a_light_seven_joint_arm_auto_is_within_20_percent_of_the_fewest() {
    let sc = Scenario::from_toml(&light_arm_toml(), std::path::Path::new("<light arm>"), &[])
        .expect("the light arm loads");
    let mass: f64 = sc.system.bodies.iter().map(|b| b.mass).sum();
    assert!((mass - 35.5).abs() < 1e-9, "arm and object: {mass} kg");
    let target = sc.agreement_target;
    let (job, sizing) = sized_job(&sc, &[&MULTIBODY], Mode::ClosedLoop, || false, go).unwrap();
    let z = &sizing[0];
    println!("{} substeps: {}", z.substeps, z.why);
    assert_eq!(z.choice, Choice::Fitted, "{}", z.why);
    let met = own_figures(&sc, &job.trajectories[1]);
    for id in AGREEMENT_FIGURES {
        assert!(met.value(id) <= target, "{}: {}", id.name(), met.value(id));
    }
    let fewer = (z.substeps as f64 / 1.2).floor() as usize;
    let mut at = sc.clone();
    at.plants.engine.substeps = fewer;
    at.plants.engine.auto_substeps = false;
    let job = run_job(&at, &[&MULTIBODY], Mode::ClosedLoop, go).unwrap();
    let f = own_figures(&at, &job.trajectories[1]);
    let worst = AGREEMENT_FIGURES
        .map(|id| f.value(id))
        .into_iter()
        .fold(0.0, f64::max);
    println!("at {fewer} substeps the largest agreement figure is {worst:.4e}");
    assert!(
        worst > target,
        "{fewer} substeps already meet the target: {worst}"
    );
}

/// The light arm's scenario: the links from the object (the grasp) to the base.
fn light_arm_toml() -> String {
    // (length [m], axis, mass [kg]) from the flange to the base, iiwa-like proportions.
    let links: [(f64, [f64; 3], f64); 7] = [
        (0.126, [0.0, 0.0, 1.0], 0.5),
        (0.20, [0.0, 1.0, 0.0], 1.5),
        (0.20, [0.0, 0.0, 1.0], 2.5),
        (0.40, [0.0, 1.0, 0.0], 3.5),
        (0.20, [0.0, 0.0, 1.0], 4.0),
        (0.40, [0.0, 1.0, 0.0], 5.5),
        (0.34, [0.0, 0.0, 1.0], 8.0),
    ];
    let angles = [10.0, -30.0, 15.0, 60.0, -20.0, -35.0, 5.0];
    let mut s = String::from(
        "name = \"light_arm\"\n\n[object]\nname = \"object\"\nmass = 10.0\n\
         inertia = { ixx = 0.15, iyy = 0.15, izz = 0.15 }\ncom = [0.0, 0.0, 0.0]\n\
         size = [0.3, 0.3, 0.3]\n\n[[robot]]\nname = \"arm\"\n",
    );
    let mut at = -0.15;
    for (i, (l, axis, m)) in links.iter().enumerate() {
        // A rod of length l along x, radius 0.06 m: I = m (3 r^2 + l^2) / 12 across it.
        let (ix, iy) = (
            m * 0.06 * 0.06 / 2.0,
            m * (3.0 * 0.06 * 0.06 + l * l) / 12.0,
        );
        s.push_str(&format!(
            "\n  [[robot.link]]\n  name = \"arm/link{}\"\n  position = [{at}, 0.0, 0.0]\n{}  \
             axis = [{}, {}, {}]\n  angle_deg = {}\n  mass = {m}\n  \
             inertia = {{ ixx = {ix}, iyy = {iy}, izz = {iy} }}\n  com = [{}, 0.0, 0.0]\n  \
             size = [{l}, 0.12, 0.12]\n",
            i + 1,
            if i == 0 {
                "  rpy_deg = [0.0, 0.0, 180.0]\n"
            } else {
                ""
            },
            axis[0],
            axis[1],
            axis[2],
            angles[i],
            l / 2.0
        ));
        at = *l;
    }
    s.push_str(
        "\n[task]\nrotation_deg = 20.0\naxis = [0.2, 0.3, 1.0]\ntranslation = [0.0, 0.0, 0.0]\n\
         duration = 2.0\nhold = 0.5\nplanar = false\n\n[controller]\nperiod = 0.01\n\
         gain = [-0.3]\ncomputation_delay = 1\ncommunication_delay = 1\nnull_space = \"none\"\n\
         damping = 0.0\n\n[engine]\nsubsteps = \"auto\"\n",
    );
    s
}

/// The impulse-joint plant is a beside-view (issue 20 item 2): where it does not model the system
/// (on `spatial` its probed Jacobian columns are 78% off J*), the note says so in those words,
/// with its figures and the fix, not as a missed GJM median alone; the sized multibody beside it
/// has no note.
#[test]
fn a_plant_that_does_not_model_the_system_is_told_so() {
    let dir = super::support::scratch("sizing", "notes");
    let out = super::support::freefloat(&[
        "run",
        SPATIAL,
        "--engine",
        "all",
        "--json",
        "--no-log",
        "--no-plots",
        "--set",
        "task.duration=3",
        "--set",
        "task.hold=0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let notes: Vec<&str> = v["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    println!("{notes:#?}");
    assert_eq!(notes.len(), 1, "only the impulse plant misses: {notes:?}");
    for want in [
        "impulse does not model this system",
        "probed Jacobian columns are up to",
        "off J* (a model error, not a step error)",
        "gjm_prediction_error_median",
        "engine.pgs_iterations=32, now 8",
    ] {
        assert!(notes[0].contains(want), "{want}: {}", notes[0]);
    }
    std::fs::remove_dir_all(&dir).ok();
}
