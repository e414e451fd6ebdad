//! Hostile input, hostile files, interrupted and concurrent runs (issue 11): each case ends in
//! a clear error naming the file, the field and the rule, a non-zero exit, and nothing written;
//! or, for a run that succeeds, in a complete and consistent set of outputs.

use crate::support::{self, bin, entries, freefloat, signalled_when, staging_in};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn scratch(name: &str) -> PathBuf {
    support::scratch("hostile", name)
}

/// A short run of the paper's R-O, quick enough for many processes.
const SHORT: [&str; 4] = ["--set", "task.duration=0.3", "--set", "task.hold=0.0"];

/// `validation/bad/` holds one scenario per validation rule, each naming in its header the
/// field and the rule its error must name. Every one exits 1 with that message and leaves its
/// output folder empty.
#[test]
fn every_bad_scenario_names_file_field_and_rule_and_writes_nothing() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/bad");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 40, "one file per rule");
    let out = scratch("bad");
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let header = |key: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(key))
                .unwrap_or_else(|| panic!("{} lacks '{key}'", f.display()))
                .trim()
                .to_string()
        };
        let (field, rule) = (header("# expect-field:"), header("# expect-rule:"));
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let target = out.join(&name);
        let r = freefloat(&[
            "run",
            f.to_str().unwrap(),
            "--out",
            target.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&r.stderr);
        let first = err.lines().next().unwrap_or("");
        println!("{name}: {first}");
        assert_eq!(r.status.code(), Some(1), "{name}: {err}");
        assert!(
            err.contains(f.to_str().unwrap()),
            "{name}: the error does not name the file: {err}"
        );
        assert!(err.contains(&field), "{name}: lacks field '{field}': {err}");
        assert!(err.contains(&rule), "{name}: lacks rule '{rule}': {err}");
        assert!(
            entries(&target).is_empty(),
            "{name}: wrote {:?}",
            entries(&target)
        );
    }
    std::fs::remove_dir_all(&out).ok();
}

/// Issue 11, family 7: `run`, `jacobian` and `inspect` into a full standard output panicked
/// with exit 101. Now they end with exit 1 and a message, and `run`'s files are complete
/// (the outputs are committed before the summary is printed).
#[cfg(unix)]
#[test]
fn a_full_standard_output_is_an_error_not_a_panic() {
    let out = scratch("full");
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let mut args = vec!["run", "ro", "--out", out.to_str().unwrap()];
    args.extend(SHORT);
    let run = bin().args(&args).stdout(full()).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    println!("run > /dev/full: exit {:?}, {err}", run.status.code());
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("standard output"), "{err}");
    assert_eq!(
        entries(&out),
        [
            "ro-attitude.svg",
            "ro-error.svg",
            "ro-position.svg",
            "ro.mcap",
            "ro.report.json"
        ]
    );
    let log = out.join("ro.mcap");
    for args in [
        vec!["jacobian", "ror"],
        vec!["inspect", log.to_str().unwrap()],
        vec!["inspect", log.to_str().unwrap(), "--csv", "/analytic/state"],
    ] {
        let r = bin().args(&args).stdout(full()).output().unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        println!("{} > /dev/full: exit {:?}, {err}", args[0], r.status.code());
        assert_eq!(r.status.code(), Some(1), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&out).ok();
}

/// `--log` naming a folder, or the report's own file, is refused before anything is written.
#[test]
fn log_path_that_is_a_folder_or_another_output_is_refused() {
    let out = scratch("logpath");
    let report = out.join("ro.report.json");
    for log in [out.clone(), report.clone()] {
        let mut args = vec![
            "run",
            "ro",
            "--out",
            out.to_str().unwrap(),
            "--log",
            log.to_str().unwrap(),
        ];
        args.extend(SHORT);
        let r = freefloat(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        println!("--log {}: {err}", log.display());
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert!(err.contains(log.to_str().unwrap()), "{err}");
        assert!(entries(&out).is_empty(), "wrote {:?}", entries(&out));
    }
    std::fs::remove_dir_all(&out).ok();
}

/// A symlink planted at an output's path is replaced by the file, never written through.
#[cfg(unix)]
#[test]
fn a_planted_symlink_is_replaced_not_written_through() {
    let out = scratch("symlink");
    let victim = out.join("victim.txt");
    std::fs::write(&victim, "keep me").unwrap();
    std::os::unix::fs::symlink(&victim, out.join("ro.report.json")).unwrap();
    let mut args = vec![
        "run",
        "ro",
        "--out",
        out.to_str().unwrap(),
        "--no-log",
        "--no-plots",
    ];
    args.extend(SHORT);
    let r = freefloat(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    let meta = std::fs::symlink_metadata(out.join("ro.report.json")).unwrap();
    assert!(
        meta.file_type().is_file(),
        "the report is a file of its own"
    );
    std::fs::remove_dir_all(&out).ok();
}

/// Issue 11, family 4: SIGTERM and SIGHUP while a run works left `report.json` or a
/// temporary log behind. Now they stop the run with exit 130 and leave nothing; SIGKILL, which
/// cannot be caught, leaves a staging folder that the next run into the folder removes.
#[cfg(unix)]
#[test]
fn signals_leave_no_output_and_a_killed_runs_leftovers_are_swept() {
    let out = scratch("signals");
    let long = [
        "run",
        "ror",
        "--engine",
        "all",
        "--set",
        "task.hold=300",
        "--out",
    ];
    let mut long = long.to_vec();
    long.push(out.to_str().unwrap());
    for signal in ["-TERM", "-HUP", "-INT"] {
        let r = signalled_when(&long, signal, || staging_in(&out));
        let err = String::from_utf8_lossy(&r.stderr);
        println!("kill {signal}: exit {:?}, {}", r.status.code(), err.trim());
        assert_eq!(r.status.code(), Some(130), "{signal}: {err}");
        assert!(
            entries(&out).is_empty(),
            "{signal} left {:?}",
            entries(&out)
        );
    }
    // SIGKILL while the log is written: the staging folder stays, until the next run.
    let mut child = bin()
        .args([
            "run",
            "ror",
            "--set",
            "task.hold=300",
            "--set",
            "engine.substeps=1",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let staged = loop {
        std::thread::sleep(std::time::Duration::from_millis(50));
        let found: Vec<String> = entries(&out)
            .into_iter()
            .filter(|e| e.starts_with(".freefloat-stage-"))
            .collect();
        if !found.is_empty() {
            break found;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before staging"
        );
    };
    child.kill().unwrap();
    child.wait().unwrap();
    println!("SIGKILL left {staged:?}");
    let mut args = vec!["run", "ro", "--out", out.to_str().unwrap()];
    args.extend(SHORT);
    assert!(freefloat(&args).status.success());
    let left = entries(&out);
    assert!(
        left.iter().all(|e| !e.starts_with(".freefloat-stage-")),
        "the dead run's staging folder was not swept: {left:?}"
    );
    std::fs::remove_dir_all(&out).ok();
}

/// Issue 11, family 5: concurrent runs into one folder shared one temporary name (9 of 240
/// failed) and could leave the report of one run beside the log of another. Now every run
/// succeeds and the set left is one run's: its report is the one attached to its log.
#[test]
fn concurrent_runs_into_one_folder_leave_one_consistent_set() {
    let out = scratch("concurrent");
    let children: Vec<_> = (0..8)
        .map(|i| {
            bin()
                .args(["run", "ro", "--no-plots", "--out"])
                .arg(&out)
                .args([
                    "--set",
                    &format!("task.duration={}", 0.2 + 0.01 * i as f64),
                    "--set",
                    "task.hold=0.0",
                ])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let r = c.wait_with_output().unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    assert_eq!(entries(&out), ["ro.mcap", "ro.report.json"]);
    let report = std::fs::read_to_string(out.join("ro.report.json")).unwrap();
    let buf = std::fs::read(out.join("ro.mcap")).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().unwrap();
    let attached = summary
        .attachment_indexes
        .iter()
        .map(|ai| mcap::read::attachment(&buf, ai).unwrap())
        .find(|a| a.name == "report.json")
        .unwrap();
    assert_eq!(
        attached.data.as_ref(),
        report.as_bytes(),
        "the report beside the log is the log's own"
    );
    std::fs::remove_dir_all(&out).ok();
}

/// Issue 11, family 9: the log's git revision was read at run time from whatever checkout
/// `git` found (`GIT_DIR` changed it). It is fixed when the binary is built.
#[test]
fn the_logged_revision_is_the_build_s_whatever_git_says_at_run_time() {
    let out = scratch("revision");
    let revision = |git_dir: Option<&str>| {
        let mut c = bin();
        c.args(["run", "ro", "--no-plots", "--out"])
            .arg(&out)
            .args(SHORT);
        if let Some(d) = git_dir {
            c.env("GIT_DIR", d);
        }
        assert!(c.output().unwrap().status.success());
        let r = freefloat(&["inspect", out.join("ro.mcap").to_str().unwrap()]);
        String::from_utf8_lossy(&r.stdout)
            .lines()
            .find_map(|l| l.trim().strip_prefix("git_revision = ").map(str::to_string))
            .expect("the log records a revision")
    };
    let plain = revision(None);
    let elsewhere = revision(Some("/nonexistent-freefloat-git"));
    println!("revision {plain} (with GIT_DIR elsewhere: {elsewhere})");
    assert_eq!(plain, elsewhere);
    std::fs::remove_dir_all(&out).ok();
}

/// Issue 11, family 8: `check` passed having checked nothing when the scenarios folder was
/// empty, or when a tolerance key was misspelled (its check silently removed).
#[test]
fn check_that_would_check_nothing_fails() {
    let root = scratch("check");
    std::fs::create_dir_all(root.join("validation/scenarios")).unwrap();
    std::fs::write(
        root.join("validation/tolerances.toml"),
        "[figures.final_rotation]\nrel = 1e-6\n",
    )
    .unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_freefloat"))
        .arg("check")
        .current_dir(&root)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    println!("empty scenarios folder: {err}");
    assert_eq!(r.status.code(), Some(1));
    assert!(err.contains("no scenario file"), "{err}");
    let tol = root.join("tol.toml");
    std::fs::write(&tol, "[figures.gjm_prediction_eror_median]\nrel = 1e-2\n").unwrap();
    let r = freefloat(&["check", "ro", "--tolerances", tol.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("misspelled tolerance: {err}");
    assert_eq!(r.status.code(), Some(1));
    assert!(
        err.contains("figures.gjm_prediction_eror_median") && err.contains("no figure is called"),
        "{err}"
    );
    std::fs::remove_dir_all(&root).ok();
}
