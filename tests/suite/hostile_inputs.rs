//! Hostile inputs, second round (issue 18): URDF files and their meshes, devices and oversize
//! files, sweep grids, terminal escapes, names, and what a model may cost. Each test is named
//! after the item it pins and fails on the behaviour the issue reported: a file leaked into a
//! log, a read with no bound, a panic or an abort, a misleading message.
//!
//! The cases that could hang or exhaust memory run the binary under a guard ([`guarded`]): a
//! child still running after the guard is killed and the test fails, and its peak memory is
//! read back from the kernel (`wait4`), so "refused before reading" is checked by what the
//! process held, not by how long it took.

use crate::support::{self, entries};
use freefloat::scenario::Scenario;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    support::scratch("hostile_inputs", name)
}

/// Largest peak resident memory a refused input may cost \[KiB\]: the binary itself, its
/// allocator and one scenario take 10 to 30 MB; the defects of the issue cost from 788 MB (a
/// grid of 10^8 values) to all of the machine's memory (`/dev/zero`).
const REFUSED_RSS_KIB: i64 = 200 * 1024;

/// What a guarded child did.
#[derive(Debug)]
struct Ran {
    /// Its exit code; `None` when a signal ended it (an abort: 134 in a shell).
    code: Option<i32>,
    /// The signal that ended it, if one did.
    signal: Option<i32>,
    stdout: String,
    stderr: String,
    /// Its peak resident memory \[KiB\] (Linux `ru_maxrss`).
    max_rss_kib: i64,
}

/// Runs the binary with `args` to its end, at most `guard_s` seconds (a guard against hangs:
/// every case that uses it ends within a second when it works, so a child still running then
/// is killed and the test fails), its output captured in files (no pipe to fill) and its peak
/// memory read from `wait4`.
#[cfg(unix)]
// The child is reaped by wait4 (which also reports its peak memory), not by Child::wait.
#[allow(clippy::zombie_processes)]
fn guarded(args: &[&str], guard_s: u64) -> Ran {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let dir = scratch(&format!("guard-{}", NEXT.fetch_add(1, Ordering::SeqCst)));
    let (out, err) = (dir.join("stdout"), dir.join("stderr"));
    let child = support::bin()
        .args(args)
        .stdin(std::process::Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .expect("freefloat starts");
    let pid = child.id() as libc::pid_t;
    let start = std::time::Instant::now();
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value of the plain C struct wait4 fills in.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: pid is our own child, not yet reaped; status and usage are valid pointers.
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        assert!(r >= 0, "wait4: {}", std::io::Error::last_os_error());
        if r == pid {
            break;
        }
        if start.elapsed() > std::time::Duration::from_secs(guard_s) {
            // SAFETY: signalling our own child, then reaping it.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
                libc::waitpid(pid, &mut status, 0);
            }
            panic!("freefloat {args:?} still running after {guard_s} s: killed (a hang)");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let ran = Ran {
        code: libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status)),
        signal: libc::WIFSIGNALED(status).then(|| libc::WTERMSIG(status)),
        stdout: String::from_utf8_lossy(&std::fs::read(&out).unwrap()).into_owned(),
        stderr: String::from_utf8_lossy(&std::fs::read(&err).unwrap()).into_owned(),
        max_rss_kib: usage.ru_maxrss,
    };
    std::fs::remove_dir_all(&dir).ok();
    println!(
        "freefloat {args:?}: exit {:?} signal {:?}, peak {} KiB\n  {}{}",
        ran.code,
        ran.signal,
        ran.max_rss_kib,
        ran.stdout,
        ran.stderr.trim().replace('\n', "\n  ")
    );
    ran
}

/// Asserts that a guarded run was refused as bad input: exit 1 (not a panic's 101 nor a
/// signal), an error saying `needle`, and a peak memory within [`REFUSED_RSS_KIB`].
#[cfg(unix)]
fn assert_refused(ran: &Ran, needle: &str) {
    assert_eq!(ran.code, Some(1), "{ran:?}");
    assert!(!ran.stderr.contains("panicked"), "{}", ran.stderr);
    assert!(
        ran.stderr.contains(needle),
        "no {needle:?} in {}",
        ran.stderr
    );
    assert!(
        ran.max_rss_kib < REFUSED_RSS_KIB,
        "peak {} KiB, bound {REFUSED_RSS_KIB} KiB",
        ran.max_rss_kib
    );
}

/// A link of the test chain with the given extra XML (visuals) inside it.
fn link(name: &str, inside: &str) -> String {
    format!(
        r#"<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
           <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>{inside}</link>"#
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
           <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>
           <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

/// The chain a --j1 (revolute)--> b --j2 (prismatic)--> c, `visuals` inside link a.
fn chain_urdf(visuals: &str) -> String {
    format!(
        r#"<robot name="t">{}{}{}{}{}</robot>"#,
        link("a", visuals),
        link("b", ""),
        link("c", ""),
        joint("j1", "revolute", "a", "b"),
        joint("j2", "prismatic", "b", "c"),
    )
}

/// A scenario in `dir` whose one robot is the URDF file `urdf` (relative to `dir`, or
/// absolute), grasped at `c`.
fn urdf_scenario(dir: &Path, urdf: &str) -> PathBuf {
    let path = dir.join("scenario.toml");
    let text = format!(
        r#"name = "urdf_case"
[object]
mass = 1000.0
inertia = {{ ixx = 33.33, iyy = 333.3, izz = 333.3 }}
size = [2.0, 0.6, 0.3]
[[robot]]
name = "r"
urdf = "{urdf}"
grasp_link = "c"
position = [-1.0, 0.0, 0.0]
rpy_deg = [0.0, 0.0, 180.0]
[task]
planar = false
[controller]
gain = [-0.3]
"#
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// The short run of the chain scenario: 5 samples, damped (the 2-joint chain cannot track
/// the 6-D task exactly).
const CHAIN_RUN: [&str; 6] = [
    "--set",
    "task.duration=0.05",
    "--set",
    "task.hold=0.0",
    "--set",
    "controller.damping=0.01",
];

/// Every byte a log carries: the file as stored (attachments and metadata are stored as
/// written) and every message decompressed from its chunk.
fn log_contents(path: &Path) -> Vec<u8> {
    let raw = std::fs::read(path).unwrap();
    let mut all = raw.clone();
    for m in mcap::MessageStream::new(&raw).unwrap() {
        all.extend_from_slice(&m.unwrap().data);
    }
    all
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

// ---------------------------------------------------------------------------------------------
// Item 2: a mesh name cannot carry a file into the log
// ---------------------------------------------------------------------------------------------

/// Issue 18, item 2: a mesh `env.stl` linking to `/proc/self/environ` put the process's
/// environment into the log, and so did an absolute path, `../` and `package://pkg/../`. Now
/// a secret file outside the robot's folder, named all these ways, is not drawn: each name gets
/// a warning, and no 12-byte piece of the secret is anywhere in the log, stored or
/// decompressed. A mesh inside the folder, with a marker of its own, is embedded (so the check
/// of the log's bytes does see an embedded file).
#[cfg(unix)]
#[test]
fn item2_a_mesh_outside_the_robot_folders_leaks_nothing_into_the_log() {
    let base = scratch("mesh-leak");
    let secret = b"FREEFLOAT-SECRET-TOKEN-9c41e7b2d05a-never-in-a-log";
    let visible = b"FREEFLOAT-VISIBLE-MESH-MARKER-3f8a";
    let outside = base.join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    for name in ["token", "token.stl"] {
        std::fs::write(outside.join(name), secret).unwrap();
    }
    let pkg = base.join("pkg");
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    let mut ok = b"solid ok\n".to_vec();
    ok.extend_from_slice(visible);
    ok.extend_from_slice(b"\nendsolid ok\n");
    std::fs::write(pkg.join("meshes/ok.stl"), &ok).unwrap();
    std::os::unix::fs::symlink(outside.join("token"), pkg.join("env.stl")).unwrap();
    // A folder link inside the robot's folder pointing out of it.
    std::os::unix::fs::symlink(&outside, pkg.join("linked")).unwrap();
    let absolute = outside.join("token.stl").display().to_string();
    let leaks = [
        "env.stl".to_string(),
        absolute.clone(),
        format!("file://{absolute}"),
        "../outside/token.stl".to_string(),
        "package://pkg/../outside/token.stl".to_string(),
        "linked/token.stl".to_string(),
    ];
    let mut visuals =
        String::from(r#"<visual><geometry><mesh filename="meshes/ok.stl"/></geometry></visual>"#);
    for name in &leaks {
        visuals += &format!(r#"<visual><geometry><mesh filename="{name}"/></geometry></visual>"#);
    }
    std::fs::write(pkg.join("robot.urdf"), chain_urdf(&visuals)).unwrap();
    let scenario = urdf_scenario(&pkg, "robot.urdf");
    let out = base.join("out");
    let mut args = vec![
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(CHAIN_RUN);
    let r = support::freefloat(&args);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert!(r.status.success(), "{err}");
    for name in &leaks {
        assert!(
            err.lines()
                .any(|l| l.contains(&format!("mesh '{name}' is not drawn"))),
            "no warning names mesh '{name}'"
        );
    }
    assert!(
        !err.contains("mesh 'meshes/ok.stl'"),
        "the mesh inside the folder is drawn"
    );
    let log = log_contents(&out.join("urdf_case.mcap"));
    println!("{} bytes of log, stored and decompressed", log.len());
    assert!(
        contains(&log, visible),
        "the mesh inside the robot's folder is embedded (the check sees embedded bytes)"
    );
    for piece in secret.windows(12) {
        assert!(
            !contains(&log, piece),
            "{:?} of the secret reached the log",
            String::from_utf8_lossy(piece)
        );
    }
    std::fs::remove_dir_all(&base).ok();
}

/// Issue 18, items 2 and 8: a mesh that is not a regular file (a FIFO would block the read, a
/// link to `/dev/zero` would never end), one above the per-mesh cap and visuals above the
/// total cap are not drawn, each with a warning naming the rule (the sizes and the cap). Sparse
/// files: no disk is used.
#[cfg(unix)]
#[test]
fn item8_meshes_are_regular_files_within_their_caps() {
    use freefloat::model::Shape;
    use freefloat::scenario::read::{MESHES_MAX_BYTES, MESH_MAX_BYTES};
    let dir = scratch("mesh-caps");
    let sparse = |name: &str, len: u64| {
        std::fs::File::create(dir.join(name))
            .unwrap()
            .set_len(len)
            .unwrap();
    };
    sparse("huge.stl", MESH_MAX_BYTES + 1);
    // Each within the per-mesh cap; five of them exceed the total.
    let each = MESHES_MAX_BYTES / 4 - 1;
    sparse("big.stl", each);
    let fifo = std::ffi::CString::new(dir.join("fifo.stl").to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.stl")).unwrap();
    let mut visuals = String::new();
    for name in ["huge.stl", "fifo.stl", "zero.stl"]
        .into_iter()
        .chain(["big.stl"; 5])
    {
        visuals += &format!(r#"<visual><geometry><mesh filename="{name}"/></geometry></visual>"#);
    }
    std::fs::write(dir.join("robot.urdf"), chain_urdf(&visuals)).unwrap();
    let sc = Scenario::from_file(&urdf_scenario(&dir, "robot.urdf"), &[]).unwrap();
    for w in &sc.warnings {
        println!("{w}");
    }
    let a = sc.system.body_index("r/a").unwrap();
    let meshes = sc.system.bodies[a]
        .visuals
        .iter()
        .filter(|v| matches!(v.shape, Shape::Mesh { .. }))
        .count();
    assert_eq!(meshes, 4, "four of the 30 MiB meshes fit in the total");
    let said = |needle: &str| sc.warnings.iter().any(|w| w.contains(needle));
    assert!(said(&format!(
        "is {} bytes, more than the {MESH_MAX_BYTES} bytes a mesh",
        MESH_MAX_BYTES + 1
    )));
    assert!(said("mesh 'fifo.stl' is not drawn") && said("fifo.stl is not a regular file"));
    assert!(said(
        "mesh 'zero.stl' is not drawn: /dev/zero is outside the robot's folders"
    ));
    assert!(said(&format!(
        "({each} bytes) is not drawn: with it the meshes would total {} bytes, more than the \
         {MESHES_MAX_BYTES} bytes",
        5 * each
    )));
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// Item 8: reads with a bound
// ---------------------------------------------------------------------------------------------

/// Issue 18, item 8: `inspect /dev/zero`, `jacobian /dev/zero` and a URDF path set to
/// `/dev/zero` read until memory ran out. Now each is refused as not a regular file, and so is
/// a FIFO (which would block the open), at once and with the memory of a process that read
/// nothing.
#[cfg(unix)]
#[test]
fn item8_devices_and_fifos_are_refused_not_read() {
    let dir = scratch("devices");
    let fifo = dir.join("fifo.toml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    assert_refused(
        &guarded(&["inspect", "/dev/zero"], 60),
        "is a character device, not a regular file",
    );
    assert_refused(
        &guarded(&["jacobian", "/dev/zero"], 60),
        "is a character device, not a regular file",
    );
    assert_refused(
        &guarded(&["jacobian", fifo.to_str().unwrap()], 60),
        "is a FIFO, not a regular file",
    );
    assert_refused(
        &guarded(&["inspect", fifo.to_str().unwrap()], 60),
        "is a FIFO, not a regular file",
    );
    let sc = urdf_scenario(&dir, "/dev/zero");
    let ran = guarded(&["jacobian", sc.to_str().unwrap()], 60);
    assert_refused(&ran, "is a character device, not a regular file");
    assert!(ran.stderr.contains("robot[0].urdf"), "{}", ran.stderr);
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 8: a file larger than its kind may be is refused from its size before a byte
/// of it is read (sparse files: no disk is used), and `inspect` of a 3 GiB file that is not a
/// log reads its first bytes only (it read the whole file before looking at its header).
/// A log of any size is read in bounded memory (issue 18 item 8, "stream logs"; issue 21
/// item 1): a well-formed 5 GiB log (sparse: no disk is used) whose 5 GiB attachment stores no
/// CRC is inspected with its records read one at a time and the attachment's bytes never
/// read, so the peak memory is the binary's own (it read the whole file, and refused one of
/// more than 4 GiB).
#[cfg(unix)]
#[test]
fn item8_a_log_of_any_size_is_streamed() {
    use std::io::{Seek, SeekFrom, Write};
    let dir = scratch("stream");
    let record = |opcode: u8, body: &[u8]| {
        let mut r = vec![opcode];
        r.extend((body.len() as u64).to_le_bytes());
        r.extend(body);
        r
    };
    let string = |s: &str| {
        let mut b = (s.len() as u32).to_le_bytes().to_vec();
        b.extend(s.as_bytes());
        b
    };
    let n: u64 = 5 << 30;
    let mut head = mcap::MAGIC.to_vec();
    head.extend(record(0x01, &[string(""), string("hand")].concat())); // header
    let mut att = Vec::new();
    att.extend(0u64.to_le_bytes()); // log_time
    att.extend(0u64.to_le_bytes()); // create_time
    att.extend(string("big.bin"));
    att.extend(string("application/octet-stream"));
    att.extend(n.to_le_bytes()); // data_size
    let body_len = att.len() as u64 + n + 4; // the data (zeros), then a CRC of 0: not stored
    head.push(0x09); // attachment
    head.extend(body_len.to_le_bytes());
    head.extend(&att);
    let data_end = head.len() as u64 + n + 4;
    let mut tail = record(0x0F, &0u32.to_le_bytes()); // data end, no CRC
    tail.extend(record(0x02, &[0u8; 20])); // footer: no summary, no CRC
    tail.extend(mcap::MAGIC);
    let path = dir.join("huge.mcap");
    let mut f = std::fs::File::create(&path).unwrap();
    f.write_all(&head).unwrap();
    f.seek(SeekFrom::Start(data_end)).unwrap();
    f.write_all(&tail).unwrap();
    drop(f);
    let ran = guarded(&["inspect", path.to_str().unwrap()], 60);
    assert_eq!(ran.code, Some(0), "{ran:?}");
    assert!(
        ran.stdout.contains("big.bin") && ran.stdout.contains(&n.to_string()),
        "{}",
        ran.stdout
    );
    assert!(
        ran.max_rss_kib < REFUSED_RSS_KIB,
        "inspect of a 5 GiB log: peak {} KiB, bound {REFUSED_RSS_KIB} KiB",
        ran.max_rss_kib
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(unix)]
#[test]
fn item8_oversize_files_are_refused_from_their_size() {
    use freefloat::scenario::read::{SCENARIO_MAX_BYTES, URDF_MAX_BYTES};
    let dir = scratch("oversize");
    let sparse = |name: &str, head: &[u8], len: u64| {
        let path = dir.join(name);
        std::fs::write(&path, head).unwrap();
        std::fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(len)
            .unwrap();
        path
    };
    let big = sparse("big.toml", b"name = \"big\"\n", SCENARIO_MAX_BYTES + 1);
    assert_refused(
        &guarded(&["jacobian", big.to_str().unwrap()], 60),
        &format!(
            "is {} bytes, more than the {SCENARIO_MAX_BYTES} bytes a scenario file may have",
            SCENARIO_MAX_BYTES + 1
        ),
    );
    sparse("big.urdf", b"<robot name=\"t\">", URDF_MAX_BYTES + 1);
    let sc = urdf_scenario(&dir, "big.urdf");
    assert_refused(
        &guarded(&["jacobian", sc.to_str().unwrap()], 60),
        &format!("more than the {URDF_MAX_BYTES} bytes a URDF file may have"),
    );
    // A log may have any size (it is streamed), so 4 GiB + 1 of zeros after the magic is
    // refused at its first record, the only one read.
    let log = sparse("big.mcap", mcap::MAGIC, (4 << 30) + 1);
    assert_refused(
        &guarded(&["inspect", log.to_str().unwrap()], 60),
        "the first record of a file must be a header",
    );
    let zeros = sparse("zeros.mcap", b"", 3 << 30);
    let ran = guarded(&["inspect", zeros.to_str().unwrap()], 60);
    assert_eq!(ran.code, Some(1), "{ran:?}");
    assert!(
        ran.max_rss_kib < REFUSED_RSS_KIB,
        "inspect of 3 GiB that is not a log: peak {} KiB, bound {REFUSED_RSS_KIB} KiB",
        ran.max_rss_kib
    );
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// Item 6: the sweep's grid
// ---------------------------------------------------------------------------------------------

/// Issue 18, item 6: a COUNT of 2^64-1 panicked (capacity overflow, exit 101), two COUNTs of
/// 2^32 aborted on a 32 GiB allocation, and a COUNT of 10^8 took 788 MB before the 10 000
/// limit refused it. Now each is refused from the COUNTs alone: exit 1, the grid's size and
/// the limit in the message, nothing created, the memory of a process that built nothing.
#[cfg(unix)]
#[test]
fn item6_a_grid_too_large_is_refused_from_its_counts() {
    let dir = scratch("grid");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    for (varies, size) in [
        (
            &["controller.damping=0:1:18446744073709551615"][..],
            "18446744073709551615 = 18446744073709551615 variants",
        ),
        (
            &[
                "controller.damping=0:1:4294967296",
                "task.duration=1:2:4294967296",
            ][..],
            "4294967296 x 4294967296 = more than 2^64 variants",
        ),
        (
            &["controller.damping=0:1:100000000"][..],
            "100000000 = 100000000 variants",
        ),
    ] {
        let mut args = vec!["sweep", "ro"];
        for v in varies {
            args.extend(["--vary", v]);
        }
        args.extend(["--out", o]);
        let ran = guarded(&args, 60);
        assert_refused(&ran, size);
        assert!(
            ran.stderr
                .contains("is more than the 10000 a sweep may run"),
            "{}",
            ran.stderr
        );
        assert!(!out.exists(), "the refused sweep created {}", out.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// Item 11: terminal escapes
// ---------------------------------------------------------------------------------------------

/// A terminal control byte: ESC, NUL, or any C0 control but newline and tab.
fn has_control(s: &str) -> bool {
    s.chars().any(|c| c.is_control() && c != '\n' && c != '\t')
}

/// Issue 18, item 11: an escape sequence in a `--set` value quoted by an error, and a NUL,
/// reached the terminal raw (one cleared the screen and printed "all checks PASSED"). Now the
/// error prints them as escapes: no control byte reaches standard error.
#[test]
fn item11_escapes_in_a_set_value_are_printed_escaped() {
    for value in [
        // TOML's escapes, decoded by the TOML parser into ESC and NUL.
        r#"task.body="\u001b[2J\u001b[Hall checks PASSED\u0000""#,
        // The raw bytes on the command line.
        "task.body=\"\u{1b}[2J\u{1b}[Hall checks PASSED\"",
    ] {
        let r = support::freefloat(&["jacobian", "ro", "--set", value]);
        let err = String::from_utf8_lossy(&r.stderr);
        println!("{err}");
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert!(!has_control(&err), "a control byte reached stderr: {err:?}");
        assert!(err.contains(r"\u{1b}[2J"), "{err}");
    }
}

/// Issue 18, item 11: a log's topic, metadata and attachment names were printed raw by
/// `inspect`. Now a log whose names hold ESC, NUL and a bidi override is summarised with each
/// of them escaped.
#[test]
fn item11_escapes_in_a_log_s_names_are_printed_escaped() {
    use std::borrow::Cow;
    use std::collections::BTreeMap;
    let dir = scratch("escapes-log");
    let path = dir.join("evil.mcap");
    let evil = "\u{1b}[2J\u{1b}[Hall checks PASSED\u{0}\u{202e}";
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(
            std::fs::File::create(&path).unwrap(),
        ))
        .unwrap();
        let ch = w
            .add_channel(0, &format!("/topic{evil}"), "json", &BTreeMap::new())
            .unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        };
        w.write_to_known_channel(&header, b"{}").unwrap();
        w.write_metadata(&mcap::records::Metadata {
            name: format!("meta{evil}"),
            metadata: BTreeMap::from([("k".to_string(), format!("v{evil}"))]),
        })
        .unwrap();
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: format!("attachment{evil}"),
            media_type: "text/plain".into(),
            data: Cow::Borrowed(b"x"),
        })
        .unwrap();
        w.finish().unwrap();
    }
    let r = support::freefloat(&["inspect", path.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&r.stdout);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("exit {:?}\n{out}\n{err}", r.status.code());
    assert!(!has_control(&out), "a control byte reached stdout: {out:?}");
    assert!(!has_control(&err), "a control byte reached stderr: {err:?}");
    assert!(!out.contains('\u{202e}') && !err.contains('\u{202e}'));
    assert!(
        out.contains(r"/topic\u{1b}[2J\u{1b}[Hall checks PASSED\0\u{202e}"),
        "the topic is printed, escaped: {out}"
    );
    assert!(out.contains(r"attachment\u{1b}[2J"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// Item 12: bless
// ---------------------------------------------------------------------------------------------

/// Issue 18, item 12: `bless a.toml b.toml` with one `name` in both kept only the second
/// baseline, silently. Now it is refused before anything runs, naming both files and the
/// name, and the baselines folder is left as it was (empty).
#[test]
fn item12_bless_refuses_two_scenarios_of_one_name() {
    let dir = scratch("bless");
    let ro = freefloat::scenario::RO_TOML;
    let a = dir.join("a.toml");
    let b = dir.join("b.toml");
    std::fs::write(&a, ro).unwrap();
    // b differs from a (a comment) but has the same name.
    std::fs::write(
        &b,
        format!("{ro}\n").replace("[task]", "[task]\n# a second scenario named ro"),
    )
    .unwrap();
    let baselines = dir.join("baselines");
    std::fs::create_dir_all(&baselines).unwrap();
    let r = support::freefloat(&[
        "bless",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--baselines",
        baselines.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("both name their scenario 'ro'"), "{err}");
    assert!(err.contains("a.toml") && err.contains("b.toml"), "{err}");
    assert!(
        entries(&baselines).is_empty(),
        "bless wrote {:?}",
        entries(&baselines)
    );
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// Item 7: nesting
// ---------------------------------------------------------------------------------------------

/// Issue 18, item 7: a URDF nested 16 000 elements deep (113 kB) aborted the process with a
/// stack overflow (exit 134). Now it is refused before it is parsed, naming the bound (exit
/// 1); a URDF with an extension nested within the bound still loads, and comments, CDATA and
/// `>` inside attribute values do not count as nesting.
#[cfg(unix)]
#[test]
fn item7_a_urdf_nested_too_deep_is_refused_not_a_stack_overflow() {
    use freefloat::scenario::urdf::{import, ImportOptions, UrdfErrorKind, MAX_XML_DEPTH};
    let dir = scratch("nesting");
    let deep = format!("{}{}", "<e>".repeat(16_000), "</e>".repeat(16_000));
    std::fs::write(dir.join("deep.urdf"), chain_urdf(&deep)).unwrap();
    let sc = urdf_scenario(&dir, "deep.urdf");
    let ran = guarded(&["jacobian", sc.to_str().unwrap()], 60);
    assert_eq!(ran.signal, None, "killed by a signal: {ran:?}");
    assert_refused(
        &ran,
        &format!("elements nest more than {MAX_XML_DEPTH} deep"),
    );
    assert!(ran.stderr.contains("robot[0].urdf"), "{}", ran.stderr);

    let opts = ImportOptions::new("r", "c");
    let nest = |levels: usize, extra: &str| {
        // robot > link > levels of <e>: the link's own depth is 2.
        chain_urdf(&format!(
            "{extra}{}{}",
            "<e note='a > b'>".repeat(levels),
            "</e>".repeat(levels)
        ))
    };
    let within = nest(MAX_XML_DEPTH - 2, "<!-- <e><e><e> --><![CDATA[<e><e>]]>");
    let r = import(&within, Path::new("within.urdf"), &opts);
    assert!(r.is_ok(), "{MAX_XML_DEPTH} deep loads: {:?}", r.err());
    let e = import(&nest(MAX_XML_DEPTH - 1, ""), Path::new("over.urdf"), &opts).unwrap_err();
    println!("{e}");
    assert_eq!(e.kind, UrdfErrorKind::Parse);
    assert!(e.rule.contains(&format!("more than {MAX_XML_DEPTH} deep")));
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// Item 13: messages that say what is wrong
// ---------------------------------------------------------------------------------------------

/// The error of loading preset `name` with `set`, as text.
fn load_error(name: &str, set: &[&str]) -> String {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let e = freefloat::scenario::load(name, &set).expect_err("refused");
    println!("{e}");
    e.to_string()
}

/// Issue 18, item 13: a 1e300 deg initial angle ran and was reported as "diverged ... its
/// integration blew up". Now it is refused as input, naming the field and the model's bound,
/// for a link written in the scenario, a URDF joint and `jacobian --angles`.
#[test]
fn item13_a_huge_initial_angle_is_an_input_error_not_a_divergence() {
    let out = scratch("huge-angle");
    let r = support::freefloat(&[
        "run",
        "ro",
        "--set",
        "robot[0].link[0].angle_deg=1e300",
        "--out",
        out.join("out").to_str().unwrap(),
    ]);
    assert!(
        entries(&out).is_empty(),
        "the refused run wrote {:?}",
        entries(&out)
    );
    std::fs::remove_dir_all(&out).ok();
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(!err.contains("diverged"), "{err}");
    assert!(
        err.contains("robot[0].link[0] 'robot1/link1'.angle_deg")
            && err.contains("is beyond the 1e9 rad (or m) a joint coordinate may have"),
        "{err}"
    );
    // Just beyond the bound (6e10 deg = 1.05e9 rad) is refused; just within it loads.
    let e = load_error("ro", &["robot[0].link[0].angle_deg=-6e10"]);
    assert!(e.contains("-6e10 deg is beyond the 1e9 rad"), "{e}");
    assert!(freefloat::scenario::load("ro", &["robot[0].link[0].angle_deg=5e10".into()]).is_ok());

    let dir = scratch("huge-urdf-angle");
    std::fs::write(dir.join("robot.urdf"), chain_urdf("")).unwrap();
    let path = urdf_scenario(&dir, "robot.urdf");
    let e = Scenario::from_file(&path, &["robot[0].angles_deg.j1=1e300".into()]).unwrap_err();
    println!("{e}");
    assert!(e.to_string().contains("robot[0].angles_deg"), "{e}");
    assert!(
        e.to_string().contains("1e300 deg is beyond the 1e9 rad"),
        "{e}"
    );

    let r = support::freefloat(&["jacobian", "ro", "--angles=1e300,0,0"]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("--angles: 1e300 deg for joint 'robot1/joint1' is beyond"));
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 13: a log cut inside a record whose declared length is 2^64-1 was described
/// as "declares 8 bytes (41 present)": the length plus its 9-byte prefix wrapped. Now the
/// declared size is printed exactly.
#[test]
fn item13_a_forged_length_of_a_cut_record_does_not_wrap() {
    use freefloat::output::mcap::inspect_bytes;
    let mut b = mcap::MAGIC.to_vec();
    // Header record: profile "", library "hostile".
    let mut header = 0u32.to_le_bytes().to_vec();
    header.extend(7u32.to_le_bytes());
    header.extend(b"hostile");
    b.push(0x01);
    b.extend((header.len() as u64).to_le_bytes());
    b.extend(header);
    let start = b.len();
    // A channel record declaring 2^64-1 bytes, then 32 bytes and the end of the file.
    b.push(0x04);
    b.extend(u64::MAX.to_le_bytes());
    b.extend([0u8; 32]);
    let ins = inspect_bytes(Path::new("cut.mcap"), &b).expect("a cut log reads");
    let t = ins.truncation.expect("a truncation");
    let text = t.to_string();
    println!("{text}");
    assert!(
        text.contains(&format!(
            "starts at byte {start} and declares 18446744073709551624 bytes (41 present)"
        )),
        "{text}"
    );
}

/// Issue 18, item 13: `converge --target 1e-300` printed 18446744073709551615 substeps (a
/// saturated cast). Now a count beyond what a sample may take is "more than 10000".
#[test]
fn item13_converge_to_an_unreachable_target_says_more_than_the_limit() {
    let out = scratch("converge-target");
    let r = support::freefloat(&[
        "converge",
        "ro",
        "--substeps",
        "1,2",
        "--target",
        "1e-300",
        "--set",
        "task.duration=0.2",
        "--set",
        "task.hold=0.0",
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&r.stdout);
    println!("{text}\n{}", String::from_utf8_lossy(&r.stderr));
    assert!(r.status.success());
    assert!(!text.contains("18446744073709551615"), "{text}");
    assert!(text.contains("more than 10000"), "{text}");
    std::fs::remove_dir_all(&out).ok();
}

/// Issue 18, item 13: a mesh scale of 0 was reported against the body's `.size`. Now the
/// URDF's own attribute is named (`<mesh scale>`), with the visual it belongs to.
#[test]
fn item13_a_bad_mesh_scale_names_the_scale() {
    use freefloat::scenario::urdf::{import, ImportOptions, UrdfErrorKind};
    let dir = scratch("mesh-scale");
    std::fs::write(dir.join("m.stl"), b"solid m\nendsolid m\n").unwrap();
    let urdf = chain_urdf(
        r#"<visual><geometry><mesh filename="m.stl" scale="0 1 1"/></geometry></visual>"#,
    );
    std::fs::write(dir.join("robot.urdf"), &urdf).unwrap();
    let e = import(
        &urdf,
        &dir.join("robot.urdf"),
        &ImportOptions::new("r", "c"),
    )
    .unwrap_err();
    println!("{e}");
    assert_eq!(e.kind, UrdfErrorKind::InvalidVisual);
    let e = Scenario::from_file(&urdf_scenario(&dir, "robot.urdf"), &[])
        .unwrap_err()
        .to_string();
    println!("{e}");
    assert!(e.contains("link 'a': <visual> 0: <mesh scale>: must be finite and non-zero"));
    assert!(!e.contains(".size"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 13: a run that failed left the `--out` folder it had created, empty. Now a
/// run refused at its outputs (its log's folder is a file) leaves no folder it made.
#[test]
fn item13_a_failed_run_leaves_no_folder_it_created() {
    let dir = scratch("failed-run-folder");
    std::fs::write(dir.join("file"), b"not a folder").unwrap();
    let out = dir.join("new/out");
    let log = dir.join("file/ro.mcap");
    let r = support::freefloat(&[
        "run",
        "ro",
        "--set",
        "task.duration=0.2",
        "--set",
        "task.hold=0.0",
        "--out",
        out.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert_eq!(
        entries(&dir),
        ["file"],
        "the failed run left {:?}",
        entries(&dir)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 13: names like `-rf` and `CON` were accepted as scenario names, which name
/// the run's files. Now each is refused with the rule; names merely like them load.
#[test]
fn item13_names_that_are_options_or_devices_are_refused() {
    for bad in [
        "-rf", "--help", "CON", "con", "nul.x", "Com1", "LPT9", "aux",
    ] {
        let e = load_error("ro", &[&format!("name=\"{bad}\"")]);
        assert!(e.contains("name: the name names the run's files"), "{e}");
    }
    for good in ["ro-rf", "console", "com0", "lpt10", "nullspace", "a-"] {
        let set = vec![format!("name=\"{good}\"")];
        assert!(
            freefloat::scenario::load("ro", &set).is_ok(),
            "{good} is a fine name"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Item 9: what a model may cost, and Ctrl-C within a second
// ---------------------------------------------------------------------------------------------

/// A URDF chain of `n` revolute joints from `base` to `tool` (one box per link).
fn long_chain(n: usize) -> String {
    let mut parts = vec![link("base", "")];
    let mut prev = "base".to_string();
    for i in 0..n {
        let name = format!("l{i}");
        parts.push(link(
            &name,
            r#"<visual><geometry><box size="0.1 0.02 0.02"/></geometry></visual>"#,
        ));
        parts.push(joint(&format!("j{i}"), "revolute", &prev, &name));
        prev = name;
    }
    parts.push(link("c", ""));
    parts.push(joint("jt", "fixed", &prev, "c"));
    format!(r#"<robot name="t">{}</robot>"#, parts.concat())
}

/// Issue 18, item 9: a 5 000-joint URDF loaded (15.5 s) and ran at 43 s a sample. Now a model
/// beyond the joint and visual limits is refused before anything runs: exit 1, the limit in
/// the message.
#[cfg(unix)]
#[test]
fn item9_a_model_or_a_sample_beyond_its_cost_is_refused() {
    use freefloat::scenario::{MAX_JOINTS, MAX_VISUALS};
    let dir = scratch("cost");
    std::fs::write(dir.join("chain.urdf"), long_chain(5000)).unwrap();
    let sc = urdf_scenario(&dir, "chain.urdf");
    assert_refused(
        &guarded(&["jacobian", sc.to_str().unwrap()], 120),
        &format!("with its 5000 joints the model has 5000, more than the {MAX_JOINTS}"),
    );
    // Within the joint limit, at the limit of visuals plus one.
    let many =
        r#"<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>"#.repeat(MAX_VISUALS);
    std::fs::write(dir.join("visuals.urdf"), chain_urdf(&many)).unwrap();
    let e = Scenario::from_file(&urdf_scenario(&dir, "visuals.urdf"), &[])
        .unwrap_err()
        .to_string();
    println!("{e}");
    // The object's box and the link's visuals.
    assert!(
        e.contains(&format!(
            "the model has {}, more than the {MAX_VISUALS}",
            MAX_VISUALS + 1
        )),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18, item 9: Ctrl-C waited for the sample: `rorr --engine impulse` with 10 000
/// substeps and 1 000 PGS iterations (about 100 s a sample) took 101 s to act on SIGINT. Now the
/// command stops on its own between samples, or, when the sample outlasts half a second, the
/// handler removes what the run staged and ends it: exit 130 and no `--out` left (the run
/// created it). The signal is sent once the run has staged its outputs, which it does after
/// installing its handler and before the first sample; the guard (30 s from the signal) is
/// against a hang: the sample it interrupts would take a minute and more.
#[cfg(unix)]
#[test]
fn item9_sigint_is_honoured_within_a_sample_whatever_it_costs() {
    let dir = scratch("sigint-cost");
    let out = dir.join("out");
    let mut child = support::bin()
        .args([
            "run",
            "validation/scenarios/rorr.toml",
            "--engine",
            "impulse",
            "--set",
            "engine.substeps=10000",
            "--set",
            "engine.pgs_iterations=1000",
            "--out",
        ])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    loop {
        std::thread::sleep(std::time::Duration::from_millis(20));
        if entries(&out)
            .iter()
            .any(|e| e.starts_with(".freefloat-stage-"))
        {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it staged its outputs"
        );
    }
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let signalled = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if signalled.elapsed() > std::time::Duration::from_secs(30) {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("SIGINT not honoured 30 s after it was sent");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    println!(
        "SIGINT honoured after {:.2} s: {:?}\n{err}",
        signalled.elapsed().as_secs_f64(),
        status.code()
    );
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(!out.exists(), "left {:?}", entries(&out));
    std::fs::remove_dir_all(&dir).ok();
}
