//! The process boundary: what a user sees and the exit codes.

use crate::support::{self, freefloat};
use std::process::Command;

#[test]
fn jacobian_json_is_one_object_with_the_documented_fields() {
    let out = freefloat(&["jacobian", "validation/scenarios/ror.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(text.trim()).expect("one JSON object");
    assert_eq!(v["scenario"], "ror");
    assert_eq!(
        v["rows"],
        serde_json::json!(["vx", "vy", "vz", "wx", "wy", "wz"])
    );
    assert_eq!(v["columns"][0], "robot1/joint1");
    assert_eq!(v["columns"][5], "robot2/joint3");
    assert_eq!(
        v["angles_deg"],
        serde_json::json!([45.0, -90.0, 45.0, -30.0, 80.0, -50.0])
    );
    let m = v["matrix"].as_array().unwrap();
    assert_eq!(m.len(), 6);
    assert!(m.iter().all(|r| r.as_array().unwrap().len() == 6));
    // Planar system: no out-of-plane rows.
    for r in [2, 3, 4] {
        assert!(m[r]
            .as_array()
            .unwrap()
            .iter()
            .all(|x| x.as_f64().unwrap().abs() < 1e-14));
    }
}

#[test]
fn jacobian_accepts_negative_angles_and_rejects_a_wrong_count() {
    let ok = freefloat(&["jacobian", "ro", "--angles=10,-20,30", "--json"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(v["angles_deg"], serde_json::json!([10.0, -20.0, 30.0]));
    let bad = freefloat(&["jacobian", "ro", "--angles=10,-20"]);
    assert_eq!(bad.status.code(), Some(1));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("3 joints, got 2 angles"), "{err}");
}

#[test]
fn bad_scenario_exits_non_zero_naming_file_field_and_rule() {
    let dir = std::env::temp_dir().join(format!("freefloat-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("negative.toml");
    let text = freefloat::scenario::RO_TOML.replacen("mass = 100.0", "mass = -100.0", 1);
    std::fs::write(&path, text).unwrap();
    let out = freefloat(&["jacobian", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("negative.toml")
            && err.contains("robot[0].link[0]")
            && err.contains("mass must be"),
        "{err}"
    );
    let missing = freefloat(&["jacobian", "no/such/file.toml"]);
    assert_eq!(missing.status.code(), Some(1));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn check_fails_on_a_one_percent_mass_change_and_passes_when_restored() {
    let dir = std::env::temp_dir().join(format!("freefloat-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ror.toml");
    let original = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/validation/scenarios/ror.toml"
    ))
    .unwrap();
    // Robot 1's link 2: 100 kg -> 101 kg.
    let marker = "name = \"robot1/link2\"";
    let at = original.find(marker).unwrap();
    let (head, tail) = original.split_at(at);
    let changed = format!("{head}{}", tail.replacen("mass = 100.0", "mass = 101.0", 1));
    assert_ne!(changed, original);
    std::fs::write(&path, &changed).unwrap();
    let out = freefloat(&["check", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}");
    assert_eq!(
        out.status.code(),
        Some(3),
        "a changed model must fail the check with exit 3:\n{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("REGRESSED")
            && text.contains("figure")
            && text.contains("baseline")
            && text.contains("allowed")
    );
    assert!(
        text.contains("min_singular_value") && text.contains("CHANGED"),
        "the model fingerprint must flag the change:\n{text}"
    );
    std::fs::write(&path, &original).unwrap();
    let out = freefloat(&["check", path.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "restored model must pass:\n{}",
        String::from_utf8_lossy(&out.stdout)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn check_without_a_baseline_is_an_error_not_a_regression() {
    let out = freefloat(&[
        "check",
        "validation/scenarios/ro.toml",
        "--baselines",
        "/nonexistent-freefloat-baselines",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no baseline"));
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_a_run_with_exit_130_and_leaves_no_log() {
    let dir = std::env::temp_dir().join(format!("freefloat-sigint-{}", std::process::id()));
    // The run takes minutes; interrupt it once it has staged its outputs.
    let out = support::signalled_when(
        &[
            "run",
            "ror",
            "--engine",
            "all",
            // Long enough that the interrupt lands while it simulates, on any machine.
            "--set",
            "task.hold=300",
            "--out",
            dir.to_str().unwrap(),
        ],
        "-INT",
        || support::staging_in(&dir),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "stderr: {err}");
    assert!(err.contains("interrupted"), "{err}");
    let left = support::entries(&dir);
    assert!(left.is_empty(), "files left behind: {left:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 9: `jacobian` printed the J* of the root's centre of mass whatever the scenario's task
/// frame, 1.1 (relative) off the J* the controller of `ee.toml` steers with. Now the printed
/// matrix is the controller's own, to the last bit, for every shipped scenario.
#[test]
fn jacobian_prints_the_j_star_the_controller_steers_with() {
    use freefloat::algorithms::gjm::{gjm, GjmWorkspace, InterestPoint};
    use freefloat::algorithms::kinematics::Kinematics;
    use freefloat::control::Controller;
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/validation/scenarios"));
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "the shipped scenarios");
    for path in files {
        let out = freefloat(&["jacobian", path.to_str().unwrap(), "--json"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let sc = freefloat::scenario::Scenario::from_file(&path, &[]).unwrap();
        let task = &sc.control.task;
        let want = Controller::new(&sc.system, &sc.control, &sc.initial)
            .jacobian_at(&sc.initial)
            .unwrap();
        assert_eq!(v["task"]["body"], sc.system.bodies[task.body].name.as_str());
        assert_eq!(
            v["task"]["point"],
            serde_json::json!([task.point.x, task.point.y, task.point.z])
        );
        let m = v["matrix"].as_array().unwrap();
        for r in 0..6 {
            for c in 0..sc.system.dof() {
                assert_eq!(
                    m[r][c].as_f64().unwrap().to_bits(),
                    want[(r, c)].to_bits(),
                    "{}: J*[{r}][{c}]",
                    sc.name
                );
            }
        }
        // Where the task frame is not the root's centre of mass, the two matrices differ.
        let com = InterestPoint::object_com(&sc.system);
        let kin = Kinematics::of(&sc.system, &sc.initial);
        let at_com = gjm(&sc.system, &kin, &com, &mut GjmWorkspace::new(&sc.system)).unwrap();
        let rel = (&want - &at_com).abs().max() / want.abs().max();
        println!(
            "{}: task frame on '{}', J* differs from the root CoM's by {rel:.2e} (relative)",
            sc.name, sc.system.bodies[task.body].name
        );
        if *task != com {
            assert!(rel > 0.1, "{}: task-frame J* should differ", sc.name);
        }
    }
}

/// The plants of a run, the error-budget runs and the scenarios of a check run on separate
/// threads; what they print and write is that of a sequential run, bit for bit.
#[test]
fn parallel_runs_and_checks_equal_sequential_ones_bit_for_bit() {
    let check = |threads: &str| {
        let out = freefloat(&["check", "ro", "ror", "--threads", threads]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out.stdout
    };
    assert_eq!(
        check("1"),
        check("2"),
        "check's tables differ between 1 and 2 threads"
    );
    let dir = std::env::temp_dir().join(format!("freefloat-parallel-{}", std::process::id()));
    let report = |threads: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_freefloat"))
            .args([
                "run",
                "ror",
                "--engine",
                "all",
                "--no-plots",
                "--no-log",
                "--out",
            ])
            .arg(&dir)
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read(dir.join("ror.report.json")).unwrap()
    };
    assert_eq!(
        report("1"),
        report("2"),
        "the report differs between 1 and 2 threads"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 14: `freefloat run ... | head -1` ended with only the report written (the table was
/// printed before the log and the plots, and the closed pipe ended the run). Now the outputs
/// are complete before a line is printed: a reader that reads one line and closes the pipe
/// loses nothing.
#[test]
fn a_reader_that_closes_early_loses_no_output() {
    use std::io::{BufRead, BufReader};
    let dir = std::env::temp_dir().join(format!("freefloat-head-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut child = Command::new(env!("CARGO_BIN_EXE_freefloat"))
        .args(["run", "ro", "--out"])
        .arg(&dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The pipe is closed here (the reader is dropped), as `head -1` would.
    let status = child.wait().unwrap();
    println!("first line: {first:?}; exit {:?}", status.code());
    assert!(first.starts_with("scenario 'ro'"), "{first}");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "ro-attitude.svg",
            "ro-error.svg",
            "ro-position.svg",
            "ro.mcap",
            "ro.report.json"
        ]
    );
    let log = freefloat(&["inspect", dir.join("ro.mcap").to_str().unwrap()]);
    assert!(log.status.success(), "the log is complete");
    for svg in ["ro-attitude.svg", "ro-error.svg", "ro-position.svg"] {
        let text = std::fs::read_to_string(dir.join(svg)).unwrap();
        assert!(text.trim_end().ends_with("</svg>"), "{svg} is complete");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Runs the binary with `args` in an 80-column terminal (`COLUMNS=80`); it must succeed, and
/// its standard output is returned.
fn at80(args: &[&str]) -> String {
    let out = support::bin()
        .args(args)
        .env("COLUMNS", "80")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Issue 14: the CLI fits 80 columns (the run's table, check's table, J*), `--quiet` prints
/// nothing, `--json` prints one object, `converge` refuses levels that cannot give an order,
/// a mistyped command gets a suggestion, and help text carries no escapes.
#[test]
fn the_command_line_fits_80_columns_and_says_what_it_means() {
    let dir = std::env::temp_dir().join(format!("freefloat-cols-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    for args in [
        &[
            "run",
            "ror",
            "--engine",
            "all",
            "--no-log",
            "--no-plots",
            "--out",
            d,
        ][..],
        &["check", "ro"][..],
        &["jacobian", "validation/scenarios/spatial.toml"][..],
        &[
            "converge",
            "ro",
            "--substeps",
            "2,4",
            "--out",
            d,
            "--set",
            "task.hold=0",
        ][..],
    ] {
        let text = at80(args);
        for line in text
            .lines()
            .filter(|l| !l.starts_with("report:") && !l.starts_with("study:"))
        {
            assert!(
                line.chars().count() <= 80,
                "{args:?}: a line of {} > 80: {line}",
                line.chars().count()
            );
        }
    }
    let quiet = freefloat(&["run", "ro", "--quiet", "--out", d, "--no-log", "--no-plots"]);
    assert!(quiet.status.success() && quiet.stdout.is_empty() && quiet.stderr.is_empty());
    let json = freefloat(&["run", "ro", "--json", "--out", d, "--no-log", "--no-plots"]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("one JSON object");
    assert_eq!(v["scenario"], "ro");
    assert_eq!(
        v["headline"]["multibody"]["final_attitude_error"]["unit"],
        "deg"
    );
    assert!(v["files"][0].as_str().unwrap().ends_with("ro.report.json"));
    for (levels, rule) in [("1", "at least two levels"), ("2,1", "increase strictly")] {
        let r = freefloat(&["converge", "ro", "--substeps", levels, "--out", d]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert!(err.contains(rule), "{err}");
    }
    let typo = freefloat(&["rnu"]);
    let err = String::from_utf8_lossy(&typo.stderr);
    assert_eq!(typo.status.code(), Some(2));
    assert!(err.contains("did you mean 'run'"), "{err}");
    for cmd in ["run", "jacobian", "converge", "check", "inspect"] {
        let help = freefloat(&[cmd, "--help"]);
        let text = String::from_utf8_lossy(&help.stdout);
        assert!(!text.contains("\\["), "{cmd} --help has escapes: {text}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A run whose engine misses the 1e-5 agreement target (R-O at the old fixed 33 substeps: the
/// multibody's drifts 1.4e-5 and 2.9e-5) says so after the table, within 80 columns, naming the
/// figures and the `converge` command that sizes the substeps; `--json` carries the same note;
/// a run that meets it (R-O-R) has none.
#[test]
fn a_run_short_of_the_agreement_target_says_so_and_how_to_fix_it() {
    let dir = std::env::temp_dir().join(format!("freefloat-notes-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let run = |scenario: &str, json: bool| {
        let mut args = vec![
            "run",
            scenario,
            "--out",
            d,
            "--no-log",
            "--no-plots",
            "--substeps",
            "33",
        ];
        if json {
            args.push("--json");
        }
        at80(&args)
    };
    let text = run("ro", false);
    let note = &text[text.find("note: ").expect("a note after the table")..];
    println!("{note}");
    for want in [
        "multibody:",
        "relative_angular_momentum_drift 1.42e-5",
        "relative_linear_momentum_drift 2.86e-5",
        "1e-5 agreement target at 33 substeps",
        "freefloat converge ro --engine multibody --substeps 33,66",
    ] {
        assert!(
            note.replace('\n', " ").replace("      ", "").contains(want),
            "{want}: {note}"
        );
    }
    assert!(text
        .lines()
        .all(|l| l.chars().count() <= 80 || l.starts_with("report:")));
    let v: serde_json::Value = serde_json::from_str(&run("ro", true)).unwrap();
    let notes = v["notes"].as_array().expect("notes");
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].as_str().unwrap().starts_with("multibody: "));
    assert!(
        !run("ror", false).contains("note: "),
        "R-O-R meets the target"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `check` and `bless` outside the repository (issue 21 item 9): they failed with
/// "validation/tolerances.toml: cannot read", and the hint `run freefloat bless ...` left out
/// the flags that would make it work. In an empty folder, `check ro` now says there is no
/// baseline and names the command that writes it; that command, run as printed (through the
/// shell, so its quoting is tested: the baselines folder has a space in its name), writes the
/// baseline with the tolerances built into the binary, and the same `check` then passes.
#[test]
fn check_and_bless_work_outside_the_repository_and_their_hints_run_as_printed() {
    let dir = support::scratch("cli", "outside");
    let hint_of = |stderr: &str| -> String {
        let at = stderr.find("(run `").expect("a hint") + "(run `".len();
        stderr[at..].split('`').next().unwrap().to_string()
    };
    let run = |args: &[&str]| {
        let mut c = support::bin();
        c.current_dir(&dir).args(args);
        c.output().unwrap()
    };
    for flags in [vec![], vec!["--baselines", "my baselines"]] {
        let mut args = vec!["check", "ro"];
        args.extend(flags.iter().copied());
        let first = run(&args);
        let err = String::from_utf8_lossy(&first.stderr).to_string();
        assert_eq!(first.status.code(), Some(1), "{err}");
        assert!(!err.contains("tolerances.toml: cannot read"), "{err}");
        let hint = hint_of(&err);
        println!("hint: {hint}");
        let bin = env!("CARGO_BIN_EXE_freefloat");
        let blessed = Command::new("sh")
            .current_dir(&dir)
            .arg("-c")
            .arg(hint.replacen("freefloat", &format!("'{bin}'"), 1))
            .output()
            .unwrap();
        assert_eq!(
            blessed.status.code(),
            Some(0),
            "{hint}: {}",
            String::from_utf8_lossy(&blessed.stderr)
        );
        let again = run(&args);
        assert_eq!(
            again.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&again.stderr)
        );
    }
    assert!(dir.join("validation/baselines/ro.json").is_file());
    assert!(dir.join("my baselines/ro.json").is_file());
    std::fs::remove_dir_all(&dir).ok();
}
