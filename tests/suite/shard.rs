//! Sweeps in shards (issue 20, item 3): `freefloat sweep ... --shard K/N` runs the K-th of N
//! interleaved parts of a grid, each in a process of its own, and `freefloat sweep --merge`
//! joins the parts into the very file the unsharded sweep writes, byte for byte (the CSV and
//! the plots). Parts that do not belong together are refused with an error naming the part and
//! the rule, and nothing is written: another grid (renamed to pass for a shard of this one),
//! a shard missing or given twice, another program version, a part cut short or edited (its
//! CRC-32 then fails; with the CRC forged to match, the row is not the line the grid gives).
//! A shard past the end of a grid smaller than N writes an empty part, which merges.
//!
//! Every comparison here is exact (bytes): the merge copies rows, and a figure read back from
//! `{:?}` has every bit, so the plots drawn from the parts are the unsharded ones too.

use crate::support::{self, entries, freefloat};
use std::path::{Path, PathBuf};
use std::process::Output;

/// A short course of the paper's R-O: a variant takes a few milliseconds.
const SHORT: [&str; 4] = ["--set", "task.duration=0.3", "--set", "task.hold=0.0"];

/// The grid of the tests: 4 x 2 = 8 variants, so 3 shards hold 3, 3 and 2 of them.
const GRID: [&str; 4] = [
    "--vary",
    "engine.substeps=8:20:4",
    "--vary",
    "controller.gain[0]=-0.2:-0.4:2",
];

fn scratch(name: &str) -> PathBuf {
    support::fresh_path("shard", name)
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).trim(),
        String::from_utf8_lossy(&o.stderr).trim()
    )
}

/// `freefloat sweep ro SHORT grid... args...`, writing into `out`.
fn sweep(out: &Path, grid: &[&str], args: &[&str]) -> Output {
    let mut all = vec!["sweep", "ro", "--out", out.to_str().unwrap()];
    all.extend(SHORT);
    all.extend(grid);
    all.extend(args);
    freefloat(&all)
}

/// Runs shard `k` of `n` of `grid` into `dir` (its own process) and returns the part's path.
fn shard(dir: &Path, grid: &[&str], k: usize, n: usize) -> PathBuf {
    let spec = format!("{k}/{n}");
    let r = sweep(dir, grid, &["--shard", &spec]);
    assert!(r.status.success(), "shard {spec}: {}", text(&r));
    let part = dir.join(format!("ro.sweep.part-{k}-of-{n}.csv"));
    assert!(part.is_file(), "shard {spec} wrote {}", part.display());
    part
}

/// `freefloat sweep --merge parts... --out out`.
fn merge(parts: &[PathBuf], out: &Path, extra: &[&str]) -> Output {
    let mut all: Vec<String> = vec!["sweep".into(), "--merge".into()];
    all.extend(parts.iter().map(|p| p.to_str().unwrap().to_string()));
    all.extend(["--out".into(), out.to_str().unwrap().to_string()]);
    all.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = all.iter().map(String::as_str).collect();
    freefloat(&refs)
}

/// Asserts that a merge was refused (exit 1), naming every string of `names`, and that it
/// wrote nothing: `out` was not even made.
fn refused(r: &Output, out: &Path, names: &[&str]) -> String {
    let err = String::from_utf8_lossy(&r.stderr).to_string();
    println!("refused: {}", err.trim());
    assert_eq!(r.status.code(), Some(1), "{}", text(r));
    for n in names {
        assert!(err.contains(n), "the error names '{n}': {err}");
    }
    assert!(
        !out.exists(),
        "a refused merge writes nothing: {:?}",
        entries(out)
    );
    err
}

/// The three parts of the test grid, run as three processes at once into the one folder `dir`
/// (as GNU parallel runs them), each waited for.
fn three_parts(dir: &Path) -> Vec<PathBuf> {
    let children: Vec<_> = (1..=3)
        .map(|k| {
            let spec = format!("{k}/3");
            let mut args = vec!["sweep", "ro", "--out", dir.to_str().unwrap()];
            args.extend(SHORT);
            args.extend(GRID);
            args.extend(["--shard", &spec, "--threads", "1"]);
            support::bin()
                .args(&args)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("freefloat starts")
        })
        .collect();
    children
        .into_iter()
        .zip(1..=3)
        .map(|(c, k)| {
            let r = c.wait_with_output().expect("freefloat ends");
            assert!(r.status.success(), "shard {k}/3: {}", text(&r));
            let part = dir.join(format!("ro.sweep.part-{k}-of-3.csv"));
            assert!(part.is_file(), "shard {k}/3 wrote {}", part.display());
            part
        })
        .collect()
}

/// The text of a part after `edit`, written back as it was named.
fn edit_part(part: &Path, edit: impl Fn(&str) -> String) {
    let t = std::fs::read_to_string(part).unwrap();
    let edited = edit(&t);
    assert_ne!(edited, t, "the edit changed the part");
    std::fs::write(part, edited).unwrap();
}

/// The part's header line with its `rows_crc32` recomputed for its CSV lines as they are now:
/// what someone who edits a part and knows the format would write.
fn forge_crc(t: &str) -> String {
    let (first, rest) = t.split_once('\n').unwrap();
    let (header, csv) = rest.split_once('\n').unwrap();
    let mut h: serde_json::Value =
        serde_json::from_str(header.strip_prefix("# ").unwrap()).unwrap();
    h["rows_crc32"] = format!("{:08x}", crc32fast::hash(csv.as_bytes())).into();
    format!("{first}\n# {h}\n{csv}")
}

/// Three shards, three processes, merged: the CSV and every plot are the unsharded sweep's,
/// byte for byte; the parts hold the interleaved rows the help says (i mod 3 = K - 1).
#[test]
fn three_shards_merge_into_the_unsharded_sweep_byte_for_byte() {
    let dir = scratch("three");
    let full = dir.join("full");
    let r = sweep(&full, &GRID, &[]);
    assert!(r.status.success(), "{}", text(&r));
    let parts = three_parts(&dir.join("parts"));
    for (k, p) in parts.iter().enumerate() {
        let t = std::fs::read_to_string(p).unwrap();
        let rows: Vec<usize> = t
            .lines()
            .skip(3)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        let want: Vec<usize> = (k..8).step_by(3).collect();
        println!("part {}: rows {rows:?}", k + 1);
        assert_eq!(rows, want, "shard {}/3 holds i mod 3 = {k}", k + 1);
    }
    // Given in any order: the merge sorts by shard.
    let shuffled = vec![parts[2].clone(), parts[0].clone(), parts[1].clone()];
    let merged = dir.join("merged");
    let r = merge(&shuffled, &merged, &[]);
    assert!(r.status.success(), "{}", text(&r));
    let want = entries(&full);
    assert_eq!(entries(&merged), want, "the same set of files");
    assert!(want.len() > 1 && want.contains(&"ro.sweep.csv".to_string()));
    for name in &want {
        let a = std::fs::read(full.join(name)).unwrap();
        let b = std::fs::read(merged.join(name)).unwrap();
        println!("{name}: {} bytes unsharded, {} merged", a.len(), b.len());
        assert!(
            a == b,
            "{name} differs between the unsharded and the merged sweep"
        );
    }
    // `--csv FILE` puts the merged CSV there, the same bytes.
    let csv = dir.join("elsewhere").join("all.csv");
    let r = merge(
        &parts,
        &dir.join("merged2"),
        &["--csv", csv.to_str().unwrap(), "--no-plots"],
    );
    assert!(r.status.success(), "{}", text(&r));
    assert!(std::fs::read(&csv).unwrap() == std::fs::read(full.join("ro.sweep.csv")).unwrap());
    assert!(
        !dir.join("merged2").exists(),
        "--no-plots and --csv: nothing in --out"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Random initial configurations (the seed's numbers in the rows) and a failing variant (its
/// error, with commas, in the status column) survive the round trip too; the merge then exits
/// 1 after writing, as the unsharded sweep does.
#[test]
fn random_configurations_and_failed_variants_merge_byte_for_byte() {
    let dir = scratch("random");
    // R-O starts with sigma_min(J*) = 0.0635: the limit 0.1 stops the third value at t = 0.
    let grid = [
        "--vary",
        "controller.min_singular_value=0.01:0.1:3",
        "--random-initial",
        "2",
        "--seed",
        "7",
        "--no-plots",
    ];
    let full = dir.join("full");
    let r = sweep(&full, &grid, &[]);
    assert_eq!(r.status.code(), Some(1), "a variant fails: {}", text(&r));
    let parts: Vec<PathBuf> = (1..=2)
        .map(|k| {
            let spec = format!("{k}/2");
            let r = sweep(&dir.join("parts"), &grid, &["--shard", &spec]);
            assert!(r.status.code().is_some(), "{}", text(&r));
            dir.join("parts")
                .join(format!("ro.sweep.part-{k}-of-2.csv"))
        })
        .collect();
    let merged = dir.join("merged");
    let r = merge(&parts, &merged, &["--no-plots"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{}", text(&r));
    assert!(err.contains("variants failed"), "{err}");
    let a = std::fs::read(full.join("ro.sweep.csv")).unwrap();
    let b = std::fs::read(merged.join("ro.sweep.csv")).unwrap();
    println!(
        "6 variants: {} bytes unsharded, {} merged",
        a.len(),
        b.len()
    );
    assert!(a == b, "the merged CSV differs from the unsharded one");
    std::fs::remove_dir_all(&dir).ok();
}

/// N larger than the grid: the shards past its end write an empty part (the header and the
/// column names, no row) and say so, exit 0, so that a job array of a fixed size serves any
/// grid; the merge of all N is the unsharded sweep.
#[test]
fn shards_past_a_small_grid_write_empty_parts_that_merge() {
    let dir = scratch("empty");
    let grid = ["--vary", "engine.substeps=8:16:2", "--no-plots"];
    let full = dir.join("full");
    assert!(sweep(&full, &grid, &[]).status.success());
    let parts_dir = dir.join("parts");
    let mut parts = Vec::new();
    for k in 1..=5 {
        let spec = format!("{k}/5");
        let r = sweep(&parts_dir, &grid, &["--shard", &spec]);
        let out = String::from_utf8_lossy(&r.stdout);
        assert!(r.status.success(), "{}", text(&r));
        if k > 2 {
            assert!(out.contains("an empty part"), "shard {spec} says so: {out}");
        }
        parts.push(parts_dir.join(format!("ro.sweep.part-{k}-of-5.csv")));
    }
    let empty = std::fs::read_to_string(&parts[4]).unwrap();
    println!("an empty part:\n{empty}");
    assert_eq!(empty.lines().count(), 3, "two # lines and the column names");
    let merged = dir.join("merged");
    let r = merge(&parts, &merged, &["--no-plots"]);
    assert!(r.status.success(), "{}", text(&r));
    assert!(
        std::fs::read(full.join("ro.sweep.csv")).unwrap()
            == std::fs::read(merged.join("ro.sweep.csv")).unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A shard missing, a shard given twice (also the same file twice), no part, and bad `--shard`
/// values are refused, naming the rule; nothing is written.
#[test]
fn a_missing_or_doubled_shard_is_refused() {
    let dir = scratch("missing");
    let parts = three_parts(&dir.join("parts"));
    let out = dir.join("merged");

    let r = merge(&parts[..2], &out, &[]);
    refused(
        &r,
        &out,
        &["shard 3 of 3 missing", "ro.sweep.part-1-of-3.csv"],
    );

    let twice = vec![parts[0].clone(), parts[1].clone(), parts[1].clone()];
    let r = merge(&twice, &out, &[]);
    refused(
        &r,
        &out,
        &["ro.sweep.part-2-of-3.csv", "give each shard once"],
    );

    // A copy of shard 1 under shard 3's name: its header says shard 1.
    let copy = dir.join("parts").join("copy-named-3.csv");
    std::fs::copy(&parts[0], &copy).unwrap();
    let r = merge(&[parts[0].clone(), parts[1].clone(), copy], &out, &[]);
    refused(
        &r,
        &out,
        &["copy-named-3.csv", "is shard 1/3", "give each shard once"],
    );

    for bad in ["0/3", "4/3", "3", "a/b", "1/0", "1/10001"] {
        let r = sweep(&dir.join("bad"), &GRID, &["--shard", bad]);
        let err = String::from_utf8_lossy(&r.stderr);
        println!("--shard {bad}: {}", err.trim());
        assert_eq!(r.status.code(), Some(1), "{}", text(&r));
        assert!(err.contains("--shard"), "{err}");
        assert!(
            !dir.join("bad").exists(),
            "nothing written for --shard {bad}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A part of another grid (another `--vary`, `--set`, `--engine` or `--replay`) renamed to
/// pass for a shard of this one is refused by its fingerprint, naming it.
#[test]
fn a_part_of_another_grid_is_refused_even_when_renamed() {
    let dir = scratch("another");
    let parts = three_parts(&dir.join("parts"));
    let out = dir.join("merged");
    let others: [(&str, Vec<&str>, &[&str]); 4] = [
        (
            "vary",
            vec![
                "--vary",
                "engine.substeps=8:20:4",
                "--vary",
                "controller.gain[0]=-0.2:-0.5:2",
            ],
            &[],
        ),
        ("set", GRID.to_vec(), &["--set", "object.mass=501"]),
        ("engine", GRID.to_vec(), &["--engine", "none"]),
        ("replay", GRID.to_vec(), &["--replay"]),
    ];
    for (what, grid, extra) in others {
        let other_dir = dir.join(format!("other-{what}"));
        let mut args = extra.to_vec();
        args.extend(["--shard", "2/3"]);
        let r = sweep(&other_dir, &grid, &args);
        assert!(r.status.success(), "{}", text(&r));
        // Renamed to where shard 2 of this sweep would be.
        let renamed = other_dir.join("renamed").join("ro.sweep.part-2-of-3.csv");
        std::fs::create_dir_all(renamed.parent().unwrap()).unwrap();
        std::fs::rename(other_dir.join("ro.sweep.part-2-of-3.csv"), &renamed).unwrap();
        let set = vec![parts[0].clone(), renamed, parts[2].clone()];
        let r = merge(&set, &out, &[]);
        refused(&r, &out, &["renamed/ro.sweep.part-2-of-3.csv", "another"]);
    }
    // Parts of two different N.
    let of_two = shard(&dir.join("two"), &GRID, 2, 2);
    let r = merge(&[parts[0].clone(), of_two], &out, &[]);
    refused(&r, &out, &["ro.sweep.part-2-of-2.csv", "the same N"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// A part written by another program version (or another build) is refused: it may compute
/// other figures. The header is what says so, so forging it is the test.
#[test]
fn a_part_of_another_program_version_is_refused() {
    let dir = scratch("version");
    let parts = three_parts(&dir.join("parts"));
    let out = dir.join("merged");
    edit_part(&parts[1], |t| {
        t.replacen(
            &format!("\"version\":\"{}\"", env!("CARGO_PKG_VERSION")),
            "\"version\":\"0.0.9\"",
            1,
        )
    });
    let r = merge(&parts, &out, &[]);
    refused(
        &r,
        &out,
        &[
            "ro.sweep.part-2-of-3.csv",
            "freefloat 0.0.9",
            "the program that ran",
        ],
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A part cut short, a byte flipped in a row, a row edited (its CRC then fails), and a row
/// edited with the CRC forged to match (the row is then not the line the grid writes for it:
/// its varied value moved, or a figure written as `{:?}` never writes it) are all refused, as
/// are a file that is not a part and a folder.
#[test]
fn damaged_truncated_and_edited_parts_are_refused() {
    let dir = scratch("damaged");
    let out = dir.join("merged");
    type Edit = fn(&str) -> String;
    let cases: [(&str, Edit, &[&str]); 6] = [
        (
            "cut",
            |t| t[..t.len() - 40].to_string(),
            &["damaged", "cut short or edited"],
        ),
        (
            "flipped",
            |t| {
                let at = t.rfind("ok,").unwrap() + 3;
                let mut b = t.as_bytes().to_vec();
                b[at] = if b[at] == b'1' { b'2' } else { b'1' };
                String::from_utf8(b).unwrap()
            },
            &["damaged", "CRC-32"],
        ),
        (
            "header-cut",
            |t| t[..t.find("\"grid_fingerprint\"").unwrap()].to_string(),
            &["damaged", "header"],
        ),
        (
            "row-moved-forged",
            // Variant 1's row claims engine.substeps 8 (variant 0's value), CRC forged.
            |t| forge_crc(&t.replacen("\n1,12,", "\n1,8,", 1)),
            &[
                "damaged",
                "the row of variant 1",
                "not the line the sweep writes",
            ],
        ),
        (
            "figure-respelled-forged",
            // A figure written other than `{:?}` does: the merged file would differ.
            |t| {
                let row = t.lines().nth(3).unwrap();
                let last = row.rsplit(',').next().unwrap();
                let v: f64 = last.parse().unwrap();
                let respelled = format!("{v:e}");
                assert_ne!(respelled, last);
                let new_row = format!("{}{respelled}", &row[..row.len() - last.len()]);
                forge_crc(&t.replacen(row, &new_row, 1))
            },
            &["damaged", "not the line the sweep writes"],
        ),
        (
            "row-dropped-forged",
            |t| {
                let row = t.lines().nth(3).unwrap();
                forge_crc(&t.replacen(&format!("{row}\n"), "", 1))
            },
            &["damaged", "holds 3 rows", "it has 2"],
        ),
    ];
    for (name, edit, names) in cases {
        let parts = three_parts(&dir.join(name));
        edit_part(&parts[1], edit);
        let r = merge(&parts, &out, &[]);
        let mut all = vec!["ro.sweep.part-2-of-3.csv"];
        all.extend(names);
        refused(&r, &out, &all);
    }
    // Not a part at all: the unsharded CSV, and a folder.
    let full = dir.join("full");
    assert!(sweep(&full, &GRID, &["--no-plots"]).status.success());
    let parts = three_parts(&dir.join("notpart"));
    let r = merge(
        &[
            parts[0].clone(),
            full.join("ro.sweep.csv"),
            parts[2].clone(),
        ],
        &out,
        &[],
    );
    refused(&r, &out, &["ro.sweep.csv", "is not a sweep part"]);
    let r = merge(
        &[parts[0].clone(), full.clone(), parts[2].clone()],
        &out,
        &[],
    );
    refused(&r, &out, &["a folder"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// The merge reads the scenario again: when its file changed after the shards ran, the parts
/// are refused (their figures are of the old model). The merge also never writes over a part.
#[test]
fn a_scenario_changed_since_the_shards_ran_is_refused_and_parts_are_never_replaced() {
    let dir = scratch("changed");
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("mine.toml");
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/scenarios/ro.toml"),
    )
    .unwrap();
    std::fs::write(&scenario, &shipped).unwrap();
    let parts_dir = dir.join("parts");
    let parts: Vec<PathBuf> = (1..=2)
        .map(|k| {
            let spec = format!("{k}/2");
            let mut args = vec!["sweep", scenario.to_str().unwrap()];
            args.extend(["--out", parts_dir.to_str().unwrap(), "--shard", &spec]);
            args.extend(SHORT);
            args.extend(["--vary", "engine.substeps=8:16:3"]);
            let r = freefloat(&args);
            assert!(r.status.success(), "{}", text(&r));
            let found: Vec<String> = entries(&parts_dir)
                .into_iter()
                .filter(|e| e.ends_with(&format!("part-{k}-of-2.csv")))
                .collect();
            assert_eq!(found.len(), 1, "{:?}", entries(&parts_dir));
            parts_dir.join(&found[0])
        })
        .collect();
    // The parts may not be replaced by the merge's CSV.
    let out = dir.join("merged");
    let r = merge(&parts, &out, &["--csv", parts[0].to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("onto a part: {}", err.trim());
    assert_eq!(r.status.code(), Some(1), "{}", text(&r));
    assert!(err.contains("is a sweep part of the run"), "{err}");
    assert!(!out.exists());
    // Unchanged, the merge succeeds.
    let r = merge(&parts, &out, &["--no-plots"]);
    assert!(r.status.success(), "{}", text(&r));
    std::fs::remove_dir_all(&out).ok();
    // A mass changed in the file after the shards ran.
    std::fs::write(&scenario, shipped.replacen("mass = ", "mass = 1", 1)).unwrap();
    let r = merge(&parts, &out, &[]);
    refused(&r, &out, &["has changed since the shard ran"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// A stand-in for Slurm's `sbatch`: runs an array's tasks one after the other with
/// `SLURM_ARRAY_TASK_ID` set (their output to `--output`, `%a` the task), or a single job, at
/// once; records each call's `--array` and `--dependency` and prints a job id as
/// `--parsable` does. Any other option is an error, so the script's use of sbatch is pinned.
#[cfg(unix)]
const STUB_SBATCH: &str = r#"#!/usr/bin/env bash
set -u
array= dep= out=
while [ $# -gt 0 ]; do
  case "$1" in
    --array=*) array="${1#--array=}" ;;
    --dependency=*) dep="${1#--dependency=}" ;;
    --output=*) out="${1#--output=}" ;;
    --parsable | --job-name=*) ;;
    -*) echo "stub sbatch: unexpected option $1" >&2; exit 2 ;;
    *) break ;;
  esac
  shift
done
echo "array=$array dependency=$dep" >> "$SBATCH_LOG"
if [ -n "$array" ]; then
  for k in $(seq "${array%-*}" "${array#*-}"); do
    SLURM_ARRAY_TASK_ID=$k bash "$@" > "${out//%a/$k}" 2>&1
  done
  echo 41
else
  bash "$@" > "$out" 2>&1
  echo 42
fi
"#;

/// The shipped `scripts/sweep-slurm.sh`, with [`STUB_SBATCH`] on the PATH: one array of N
/// tasks (`--array=1-N`), each a shard, then a merge job depending on the array with
/// `afterany`; the merged CSV and plots are the unsharded sweep's, byte for byte.
#[cfg(unix)]
#[test]
fn the_slurm_script_runs_an_array_of_shards_and_a_merge_after_it() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = scratch("slurm");
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let stub = bin.join("sbatch");
    std::fs::write(&stub, STUB_SBATCH).unwrap();
    std::fs::set_permissions(&stub, std::fs::Permissions::from_mode(0o755)).unwrap();
    let log = dir.join("sbatch.log");
    let out = dir.join("out");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut args: Vec<&str> = vec!["scripts/sweep-slurm.sh", "3", "ro"];
    args.extend(SHORT);
    args.extend(GRID);
    let r = std::process::Command::new("bash")
        .args(&args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("PATH", path)
        .env("SBATCH_LOG", &log)
        .env("FREEFLOAT", env!("CARGO_BIN_EXE_freefloat"))
        .env("OUT", &out)
        .env_remove("SBATCH_ARGS")
        .output()
        .expect("bash runs");
    assert!(r.status.success(), "{}", text(&r));
    let calls = std::fs::read_to_string(&log).unwrap();
    println!(
        "sbatch calls:\n{calls}{}",
        String::from_utf8_lossy(&r.stdout)
    );
    assert_eq!(
        calls, "array=1-3 dependency=\narray= dependency=afterany:41\n",
        "one array of 3 tasks, then the merge after it"
    );
    let full = dir.join("full");
    assert!(sweep(&full, &GRID, &[]).status.success());
    for name in entries(&full) {
        let a = std::fs::read(full.join(&name)).unwrap();
        let b = std::fs::read(out.join(&name)).unwrap_or_default();
        assert!(
            a == b,
            "{name}: the script's merged sweep differs from the unsharded one"
        );
    }
    // The script refuses what it sets itself.
    let r = std::process::Command::new("bash")
        .args(["scripts/sweep-slurm.sh", "3", "ro", "--out", "x"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("FREEFLOAT", env!("CARGO_BIN_EXE_freefloat"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    std::fs::remove_dir_all(&dir).ok();
}
