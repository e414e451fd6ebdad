//! Issue 18, the output files: no output replaces an input of the run or a file that is not a
//! regular one (items 1), a set lands whole or not at all (3), clean-up removes only what a
//! dead run provably left (4), runs sharing folders in any order never wait for each other in a
//! cycle and hear signals while they wait (5), `converge` stops on a signal and the thread
//! counts are bounded (10). Every refusal is an exit 1 naming the flag and the path, before
//! anything is written.

use crate::support::{self, bin, entries, freefloat};
use freefloat::output::files::{write_new, OutputSet};
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    support::scratch("hostile_outputs", name)
}

/// A short run of the paper's R-O, quick enough for many processes.
const SHORT: [&str; 4] = ["--set", "task.duration=0.2", "--set", "task.hold=0.0"];

/// `freefloat run <scenario> SHORT <args>` to completion.
fn run(scenario: &Path, args: &[&str]) -> Output {
    let mut all = vec!["run", scenario.to_str().unwrap()];
    all.extend(SHORT);
    all.extend(args);
    freefloat(&all)
}

fn text(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Waits for `child` to end, at most `guard` (a hang fails the test; no figure is timed).
fn wait_guarded(mut child: Child, guard: Duration, what: &str) -> Output {
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > guard {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {guard:?}: it hangs");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// An exclusive `flock` of a folder, as a run holds it while it commits; released when
/// dropped.
#[cfg(unix)]
struct HeldLock(#[allow(dead_code)] std::fs::File);

#[cfg(unix)]
fn hold_lock(dir: &Path) -> HeldLock {
    use std::os::unix::io::AsRawFd;
    let f = std::fs::File::open(dir).unwrap();
    // SAFETY: flock on a descriptor this test owns.
    assert_eq!(unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX) }, 0);
    HeldLock(f)
}

/// The staging folders in `dir`.
fn stages(dir: &Path) -> Vec<String> {
    entries(dir)
        .into_iter()
        .filter(|e| e.starts_with(".freefloat-stage-"))
        .collect()
}

/// Polls until `done` holds (a state, not a time), failing the test after a generous guard.
fn wait_for(what: &str, mut done: impl FnMut() -> bool) {
    let started = Instant::now();
    while !done() {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "{what}: not reached"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Issue 18, item 1: `--log ro.toml` replaced the scenario with the log, and `--log` naming
/// the URDF did the same. Every name of an input (itself, a symlink, a hard link, a path
/// through `..`, also through a folder that does not exist yet) is refused with exit 1, an
/// error naming the flag, the path and what the input is; the input keeps every byte and no
/// output lands. A mesh file the URDF names is an input too.
#[cfg(unix)]
#[test]
fn issue_18_no_output_replaces_an_input_under_any_name() {
    let dir = scratch("inputs");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ro = dir.join("ro.toml");
    std::fs::copy(root.join("validation/scenarios/ro.toml"), &ro).unwrap();
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::create_dir_all(dir.join("sc")).unwrap();
    let urdf_text = std::fs::read_to_string(root.join("validation/robots/arm7.urdf")).unwrap();
    // A mesh beside the URDF, drawn by the first link's first visual.
    let urdf_text = urdf_text.replacen(
        "<visual>",
        "<visual><geometry><mesh filename=\"plate.stl\"/></geometry></visual><visual>",
        1,
    );
    assert!(urdf_text.contains("plate.stl"));
    let urdf = dir.join("robots/arm7.urdf");
    std::fs::write(&urdf, &urdf_text).unwrap();
    // A one-triangle binary STL.
    let mut stl = vec![0u8; 80];
    stl.extend(1u32.to_le_bytes());
    for v in [
        0.0f32, 0.0, 1.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.3, 0.0,
    ] {
        stl.extend(v.to_le_bytes());
    }
    stl.extend(0u16.to_le_bytes());
    let mesh = dir.join("robots/plate.stl");
    std::fs::write(&mesh, &stl).unwrap();
    let urdf_ro = dir.join("sc/urdf_ro.toml");
    std::fs::copy(root.join("validation/scenarios/urdf_ro.toml"), &urdf_ro).unwrap();
    std::os::unix::fs::symlink(&ro, dir.join("link.toml")).unwrap();
    std::fs::hard_link(&urdf, dir.join("hard.urdf")).unwrap();
    let before = |p: &Path| std::fs::read(p).unwrap();
    let (ro_bytes, urdf_bytes, mesh_bytes) = (before(&ro), before(&urdf), before(&mesh));
    let out = dir.join("out");
    let cases: Vec<(&Path, PathBuf, &str)> = vec![
        (&ro, ro.clone(), "the scenario file"),
        (&ro, dir.join("link.toml"), "the scenario file"),
        (&ro, dir.join("sc/../ro.toml"), "the scenario file"),
        (&ro, dir.join("not_yet/../ro.toml"), "the scenario file"),
        (&urdf_ro, urdf.clone(), "a URDF file"),
        (&urdf_ro, dir.join("hard.urdf"), "a URDF file"),
        (&urdf_ro, mesh.clone(), "a mesh file"),
    ];
    for (scenario, log, what) in &cases {
        let r = run(scenario, &["--out", text(&out), "--log", text(log)]);
        let err = String::from_utf8_lossy(&r.stderr);
        println!(
            "--log {}: exit {:?}: {}",
            log.display(),
            r.status.code(),
            err.trim()
        );
        assert_eq!(r.status.code(), Some(1), "{err}");
        let named = format!("--log {}", log.display());
        assert!(err.contains(&named), "names the flag and path: {err}");
        assert!(err.contains(what), "says it is {what}: {err}");
        assert!(!out.exists(), "wrote {:?}", entries(&out));
        assert!(!dir.join("not_yet").exists(), "left the folder it made");
    }
    // `--out` naming the URDF's folder, whose report name a hard link makes an input.
    let report = dir.join("robots/urdf_ro.report.json");
    std::fs::hard_link(&urdf, &report).unwrap();
    let r = run(&urdf_ro, &["--out", text(&dir.join("robots")), "--no-log"]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("--out robots (report = the URDF): {}", err.trim());
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--out") && err.contains("a URDF file"),
        "{err}"
    );
    assert_eq!(before(&ro), ro_bytes, "the scenario is intact");
    assert_eq!(before(&urdf), urdf_bytes, "the URDF is intact");
    assert_eq!(before(&mesh), mesh_bytes, "the mesh is intact");
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 1: run as root, `--log /dev/null` replaced the device node with a regular
/// file, and a FIFO went the same way. A destination that exists and is not a regular file (a
/// device, a FIFO, a socket, a folder) is refused with exit 1 naming the flag, the path and
/// what is there, and stays what it was.
#[cfg(unix)]
#[test]
fn issue_18_a_destination_that_is_not_a_regular_file_is_refused() {
    use std::os::unix::fs::FileTypeExt;
    let dir = scratch("special");
    let fifo = dir.join("fifo");
    let c = std::ffi::CString::new(text(&fifo)).unwrap();
    // SAFETY: mkfifo with a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let socket = dir.join("socket");
    let _listener = std::os::unix::net::UnixListener::bind(&socket).unwrap();
    let folder = dir.join("folder");
    std::fs::create_dir(&folder).unwrap();
    let out = dir.join("out");
    let ro = Path::new("ro");
    for (log, what) in [
        (PathBuf::from("/dev/null"), "a device"),
        (fifo.clone(), "a FIFO"),
        (socket.clone(), "a socket"),
        (folder.clone(), "a folder"),
    ] {
        let r = run(ro, &["--out", text(&out), "--log", text(&log)]);
        let err = String::from_utf8_lossy(&r.stderr);
        println!("--log {}: {}", log.display(), err.trim());
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert!(err.contains(&format!("--log {}", log.display())), "{err}");
        assert!(err.contains(what), "says it is {what}: {err}");
        assert!(!out.exists(), "wrote {:?}", entries(&out));
    }
    // The same for a file of --out: the report's name taken by a FIFO.
    let fifo_report = dir.join("ro.report.json");
    let c = std::ffi::CString::new(text(&fifo_report)).unwrap();
    // SAFETY: as above.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let r = run(ro, &["--out", text(&dir), "--no-log", "--no-plots"]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("--out with a FIFO report: {}", err.trim());
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("--out") && err.contains("a FIFO"), "{err}");
    for p in [&fifo, &fifo_report] {
        let t = std::fs::symlink_metadata(p).unwrap().file_type();
        assert!(t.is_fifo(), "{} is still a FIFO", p.display());
    }
    assert!(std::fs::symlink_metadata(&socket)
        .unwrap()
        .file_type()
        .is_socket());
    let null = std::fs::symlink_metadata("/dev/null").unwrap().file_type();
    assert!(null.is_char_device(), "/dev/null is still a device");
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 3: `run ro --out x --log newdir/` exited 1 ("cannot move the finished file
/// into place: Not a directory") after `x/ro.report.json` was committed. A path ending in `/`
/// names no file and is refused before anything runs; a parent that is a file is refused the
/// same way; a folder that does not exist yet is made and the set lands whole.
#[test]
fn issue_18_a_set_lands_whole_or_fails_before_any_file_lands() {
    let dir = scratch("whole");
    let x = dir.join("x");
    let ro = Path::new("ro");
    let blocker = dir.join("blocker");
    std::fs::write(&blocker, "a file, not a folder").unwrap();
    for log in [
        format!("{}/", text(&dir.join("newdir"))),
        format!("{}/.", text(&dir.join("newdir"))),
        text(&blocker.join("ro.mcap")).to_string(),
    ] {
        let r = run(ro, &["--out", text(&x), "--log", &log]);
        let err = String::from_utf8_lossy(&r.stderr);
        println!("--log {log}: {}", err.trim());
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert!(err.contains(&format!("--log {log}")), "{err}");
        assert!(!x.exists(), "landed {:?}", entries(&x));
        assert!(!dir.join("newdir").exists(), "made newdir");
    }
    let log = dir.join("newdir/deeper/ro.mcap");
    let r = run(ro, &["--out", text(&x), "--log", text(&log), "--no-plots"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(entries(&x), ["ro.report.json"]);
    assert_eq!(entries(log.parent().unwrap()), ["ro.mcap"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 3, at the commit: a destination that became a folder while the run worked
/// (after it was staged) fails the commit before the first rename, so the set's other file,
/// renamed first in staging order, does not land either.
#[test]
fn issue_18_a_commit_that_cannot_place_one_file_places_none() {
    let dir = scratch("commit");
    let (a, b) = (dir.join("a/first.json"), dir.join("b/second.json"));
    let mut set = OutputSet::new();
    write_new(&set.stage(&a, "--out").unwrap(), b"first").unwrap();
    write_new(&set.stage(&b, "--log").unwrap(), b"second").unwrap();
    std::fs::create_dir_all(b.join("in-the-way")).unwrap();
    let e = set.commit(|| false).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("--log") && e.contains("folder"), "{e}");
    assert!(!a.exists(), "the first file landed without the second");
    assert!(stages(&dir.join("a")).is_empty(), "staging left in a/");
    assert!(stages(&dir.join("b")).is_empty(), "staging left in b/");
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 4: any `.<name>.tmp-<pid>` in `--out` whose pid was not alive was removed,
/// folders recursively, so `col/.thesis.tmp-4000000` was gone after a run, and a live run in
/// another PID namespace (its pid dead from here) lost its staging folder. Now a staging folder
/// is removed only when its marker is there and its lock is free: the user's entries stay
/// (also one named like a staging folder but without the marker), a staging folder whose
/// lock a live process holds stays whatever pid its name carries, and once that lock is
/// released the next run removes it.
#[cfg(unix)]
#[test]
fn issue_18_clean_up_removes_only_what_a_dead_run_provably_left() {
    let col = scratch("cleanup");
    let thesis = col.join(".thesis.tmp-4000000");
    std::fs::create_dir(&thesis).unwrap();
    std::fs::write(thesis.join("chapter1.tex"), "months of work").unwrap();
    std::fs::write(col.join(".notes.tmp-4000001"), "mine too").unwrap();
    let lookalike = col.join(".freefloat-stage-4000002-0");
    std::fs::create_dir(&lookalike).unwrap();
    std::fs::write(lookalike.join("data"), "no marker: not provably a run's").unwrap();
    // A live set, as a run in another PID namespace holds it: its staging folder renamed to
    // carry a pid that is dead here; its marker stays locked by this process.
    let mut live = OutputSet::new();
    let staged = live.stage(&col.join("other.json"), "--out").unwrap();
    write_new(&staged, b"a live run's output").unwrap();
    let foreign = col.join(".freefloat-stage-4000003-0");
    std::fs::rename(staged.parent().unwrap(), &foreign).unwrap();
    let ro = Path::new("ro");
    let r = run(ro, &["--out", text(&col), "--no-plots"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let left = entries(&col);
    println!("after a run beside them: {left:?}");
    assert_eq!(
        std::fs::read_to_string(thesis.join("chapter1.tex")).unwrap(),
        "months of work"
    );
    assert!(col.join(".notes.tmp-4000001").exists());
    assert!(lookalike.join("data").exists(), "no marker, not removed");
    assert!(
        foreign.join("other.json").exists(),
        "a live run's staging folder was removed"
    );
    // The live run ends without committing (its lock goes); the next run removes its folder,
    // and a folder a run killed while it made its staging folder (the marker written, not yet
    // renamed) too; one with no marker stays.
    drop(live);
    let making = col.join(".freefloat-making-4000004-0");
    std::fs::create_dir(&making).unwrap();
    std::fs::copy(
        foreign.join(".freefloat-stage"),
        making.join(".freefloat-stage"),
    )
    .unwrap();
    let unmarked = col.join(".freefloat-making-4000005-0");
    std::fs::create_dir(&unmarked).unwrap();
    let r = run(ro, &["--out", text(&col), "--no-plots"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let left = entries(&col);
    println!("after the live run ended: {left:?}");
    assert!(!foreign.exists(), "an abandoned staging folder stayed");
    assert!(
        !making.exists(),
        "an abandoned, marked folder in the making stayed"
    );
    assert!(
        unmarked.exists(),
        "a folder with no marker is not provably a run's"
    );
    assert!(thesis.join("chapter1.tex").exists() && lookalike.exists());
    std::fs::remove_dir_all(&col).ok();
}

/// Starts `run ro SHORT <args>` in the background, its output captured.
fn spawn_run(args: &[&str]) -> Child {
    bin()
        .args(["run", "ro"])
        .args(SHORT)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Whether every staged file of a run with `names` in `dir` is there.
fn staged_in(dir: &Path, names: &[&str]) -> bool {
    stages(dir)
        .iter()
        .any(|s| names.iter().all(|n| dir.join(s).join(n).exists()))
}

/// Issue 18, item 5: each run locked its folders in staging order, so `--out X --log Y/ro.mcap`
/// beside `--out Y --log X/ro.mcap` could wait for each other forever. The test holds both
/// folders' locks until both runs have staged everything (so both reach their commit and
/// wait), then releases Y first and X after: with locks taken in staging order the second run
/// would hold Y and wait for X while the first holds X and waits for Y. Locks taken in one
/// global order, both finish (the wall-clock guard only catches a hang). Three rounds, as
/// which waiter gets a freed lock first is the kernel's choice.
#[cfg(unix)]
#[test]
fn issue_18_runs_with_swapped_folders_both_finish() {
    let dir = scratch("swapped");
    let (x, y) = (dir.join("X"), dir.join("Y"));
    for round in 0..3 {
        for d in [&x, &y] {
            let _ = std::fs::remove_dir_all(d);
            std::fs::create_dir_all(d).unwrap();
        }
        let held = (hold_lock(&x), hold_lock(&y));
        let first = spawn_run(&[
            "--no-plots",
            "--out",
            text(&x),
            "--log",
            text(&y.join("ro.mcap")),
        ]);
        let second = spawn_run(&[
            "--no-plots",
            "--out",
            text(&y),
            "--log",
            text(&x.join("ro.mcap")),
        ]);
        wait_for("both runs staged", || {
            staged_in(&x, &["ro.report.json"])
                && staged_in(&y, &["ro.report.json"])
                && staged_in(&x, &["ro.mcap"])
                && staged_in(&y, &["ro.mcap"])
        });
        // Let both reach their commit (if one is not there yet it simply finds the locks free).
        std::thread::sleep(Duration::from_millis(300));
        drop(held.1);
        std::thread::sleep(Duration::from_millis(100));
        drop(held.0);
        for (c, what) in [(first, "--out X --log Y"), (second, "--out Y --log X")] {
            let r = wait_guarded(c, Duration::from_secs(60), what);
            let err = String::from_utf8_lossy(&r.stderr);
            assert!(r.status.success(), "round {round}, {what}: {err}");
        }
        println!("round {round}: both finished");
        for d in [&x, &y] {
            assert_eq!(entries(d), ["ro.mcap", "ro.report.json"], "{}", d.display());
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 5: a run waiting for a folder's lock sat in `flock`, deaf to SIGINT and
/// SIGTERM. Now, waiting for a lock another process holds, it ends on the signal with exit 130
/// and nothing written (its staging folder gone too).
#[cfg(unix)]
#[test]
fn issue_18_a_run_waiting_for_a_lock_ends_on_a_signal() {
    let out = scratch("waiting");
    for signal in ["-TERM", "-INT"] {
        let held = hold_lock(&out);
        let child = spawn_run(&["--no-log", "--no-plots", "--out", text(&out)]);
        wait_for("the report staged", || staged_in(&out, &["ro.report.json"]));
        // Let it reach the lock (if the signal comes sooner, it stops before: the same end).
        std::thread::sleep(Duration::from_millis(300));
        assert!(std::process::Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap()
            .success());
        let r = wait_guarded(child, Duration::from_secs(60), "a run waiting for a lock");
        let err = String::from_utf8_lossy(&r.stderr);
        println!(
            "kill {signal} while waiting: exit {:?}, {}",
            r.status.code(),
            err.trim()
        );
        assert_eq!(r.status.code(), Some(130), "{err}");
        assert!(entries(&out).is_empty(), "left {:?}", entries(&out));
        drop(held);
    }
    std::fs::remove_dir_all(&out).ok();
}

/// Issue 18, item 10: `converge` had no signal handler (SIGTERM killed it, which may leave
/// files). Now SIGTERM and SIGINT stop it as they stop `run`: exit 130, nothing in `--out`.
#[cfg(unix)]
#[test]
fn issue_18_converge_stops_on_a_signal_and_leaves_nothing() {
    let out = scratch("converge");
    for signal in ["-TERM", "-INT"] {
        let child = bin()
            .args([
                "converge",
                "ror",
                "--substeps",
                "100,200,400,800,1600",
                "--set",
                "task.hold=100",
                "--out",
            ])
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Its study is staged before it runs: once the staging folder is there, so is the
        // handler.
        wait_for("the study staged", || !stages(&out).is_empty());
        assert!(std::process::Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap()
            .success());
        let r = wait_guarded(child, Duration::from_secs(60), "converge after a signal");
        let err = String::from_utf8_lossy(&r.stderr);
        println!(
            "converge, kill {signal}: exit {:?}, {}",
            r.status.code(),
            err.trim()
        );
        assert_eq!(r.status.code(), Some(130), "{err}");
        assert!(entries(&out).is_empty(), "left {:?}", entries(&out));
    }
    std::fs::remove_dir_all(&out).ok();
}

/// Issue 18, item 10: `check --threads 100000` had no bound (EAGAIN after 5.8 s) and
/// `RAYON_NUM_THREADS` got past `sweep`'s 1..=1024. Now `--threads` outside 1..=1024 is a usage
/// error (exit 2) for `check` as for `sweep`, and a `RAYON_NUM_THREADS` outside the same
/// bounds is an error naming it (exit 1) for every command that starts threads, before
/// anything runs.
#[test]
fn issue_18_thread_counts_are_bounded_whatever_asks() {
    let out = scratch("threads");
    for args in [
        vec!["check", "ro", "--threads", "100000"],
        vec!["check", "ro", "--threads", "0"],
        vec![
            "sweep",
            "ro",
            "--vary",
            "task.duration=0.2:0.3:2",
            "--threads",
            "1025",
        ],
    ] {
        let r = freefloat(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        println!(
            "{}: exit {:?}, {}",
            args.join(" "),
            r.status.code(),
            err.trim()
        );
        assert_eq!(r.status.code(), Some(2), "{err}");
        assert!(err.contains("1..=1024"), "states the bounds: {err}");
    }
    let sweep = [
        "sweep",
        "ro",
        "--vary",
        "task.duration=0.2:0.3:2",
        "--set",
        "task.hold=0",
        "--no-plots",
        "--out",
        text(&out),
    ];
    let run = ["run", "ro", "--no-plots", "--out", text(&out)];
    for (args, value) in [
        (&sweep[..], "100000"),
        (&sweep[..], "lots"),
        (&run[..], "100000"),
        (&["check", "ro"][..], "5000"),
    ] {
        let r = bin()
            .args(args)
            .env("RAYON_NUM_THREADS", value)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        println!(
            "RAYON_NUM_THREADS={value} {}: exit {:?}, {}",
            args[0],
            r.status.code(),
            err.trim()
        );
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert!(
            err.contains(&format!("RAYON_NUM_THREADS={value}")) && err.contains("1..=1024"),
            "{err}"
        );
        assert!(entries(&out).is_empty(), "wrote {:?}", entries(&out));
    }
    // Within the bounds it is honoured.
    let r = bin()
        .args(sweep)
        .env("RAYON_NUM_THREADS", "3")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let threads = stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix("threads"))
        .map(str::trim);
    assert_eq!(threads, Some("3"), "{stdout}");
    std::fs::remove_dir_all(&out).ok();
}
