//! Damaged and hostile logs: every damaged file is an error naming the file and what is wrong
//! where, a file cut short is read up to the cut with a warning, and nothing makes `inspect`
//! panic, hang or allocate without bound. One test per failure family, then a seeded fuzz of
//! `inspect` and `inspect --csv` over arbitrary bytes and mutations of real logs.
//!
//! The logs are written by the library (a 0.5 s R-O run of the analytic plant and the
//! multibody, 51 samples: one chunk). The fuzz corpus adds the same messages re-chunked at
//! 16 KiB by the `mcap` crate's writer, so that mutations meet many chunks, message indexes
//! and chunk indexes at the same cost.
//!
//! The oracle of every input: no panic; an error names the file; a failed CSV export writes
//! nothing; a success gives the original's rows exactly (complete file) or the original's
//! first rows (file cut short, with a [`Truncation`]); a scan never decompresses more than
//! [`decompression_budget`] of the file's size. Counts of inputs are fixed, never times.
//!
//! `FREEFLOAT_FUZZ_CASES=N cargo test --release --test tests hostile_logs::long -- --ignored`
//! runs the long fuzz (default 1e6 inputs) and the exhaustive single-bit-flip sweep.
//!
//! Record of the long runs (release, a shared 2-core machine): 1,000,000 fuzz inputs in
//! 1272 s, nothing found (every input refused, or read with the original's rows or first rows;
//! the bombs decompressed 516 GB in all, never past a file's budget); all 595,280 single-bit
//! flips of the short log refused, in 123 s.

use crate::support::{self, preset, Rng};
use freefloat::analysis::analyze_job;
use freefloat::output::mcap::scan::{
    self, decompression_budget, Damage, ScanStats, DECOMPRESSION_FLOOR, MAX_CHUNK_UNCOMPRESSED,
};
use freefloat::output::mcap::{self as log, LogError, Truncation};
use freefloat::output::report::Report;
use freefloat::run::{run_job, Mode};
use freefloat::scenario::Scenario;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn scratch(name: &str) -> PathBuf {
    support::scratch("hostile_logs", name)
}

fn freefloat(args: &[&str], stdout: std::process::Stdio) -> std::process::Output {
    support::bin()
        .args(args)
        .stdout(stdout)
        .output()
        .expect("freefloat runs")
}

const MAGIC: &[u8] = mcap::MAGIC;
const STATE: &str = "/multibody/state";

// ---------------------------------------------------------------------------------------------
// Logs to damage.

/// Runs `sc` (analytic + multibody, closed loop) and writes its log with the library's writer.
fn write_log(sc: &Scenario, path: &Path) -> Vec<u8> {
    let job = run_job(
        sc,
        &[&freefloat::plant::rapier::MULTIBODY],
        Mode::ClosedLoop,
        |_, _| Ok(()),
    )
    .unwrap();
    let analyses = analyze_job(sc, &job);
    let report = Report::of(sc, &job, &analyses).to_json().to_string();
    let meta = support::log_meta(sc, Default::default());
    log::write_job_log(
        path,
        &sc.system,
        &job.trajectories,
        &analyses,
        &meta,
        &report,
        || false,
    )
    .expect("log written");
    std::fs::read(path).expect("read log")
}

/// A log and what reading it gives.
struct Base {
    name: &'static str,
    bytes: Vec<u8>,
    /// `inspect --csv /multibody/state` of the intact file, line by line.
    rows: Vec<String>,
    message_count: u64,
    records: Vec<Rec>,
}

impl Base {
    fn new(name: &'static str, bytes: Vec<u8>) -> Self {
        let path = Path::new(name);
        let ins = log::inspect_bytes(path, &bytes).expect("the intact log reads");
        assert!(ins.has_summary && ins.truncation.is_none());
        let mut out = Vec::new();
        log::dump_csv_bytes(path, &bytes, STATE, &mut out).expect("the intact log exports");
        let rows = String::from_utf8(out)
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect();
        let records = walk(&bytes);
        Self {
            name,
            bytes,
            rows,
            message_count: ins.message_count,
            records,
        }
    }

    fn first(&self, opcode: u8) -> Rec {
        *self
            .records
            .iter()
            .find(|r| r.op == opcode)
            .unwrap_or_else(|| panic!("{}: no record of opcode {opcode:#04x}", self.name))
    }
}

fn short_scenario() -> Scenario {
    preset(
        "ro",
        &["task.duration=0.5", "task.hold=0.0", "engine.substeps=4"],
    )
}

/// The 0.5 s R-O log (one chunk), written once per test binary.
fn short() -> &'static Base {
    static B: OnceLock<Base> = OnceLock::new();
    B.get_or_init(|| {
        let dir = scratch("short");
        let bytes = write_log(&short_scenario(), &dir.join("short.mcap"));
        std::fs::remove_dir_all(&dir).ok();
        Base::new("short.mcap", bytes)
    })
}

/// The messages, metadata and attachments of [`short`] re-written by the `mcap` crate's writer
/// with 16 KiB chunks.
fn rechunked() -> &'static Base {
    static B: OnceLock<Base> = OnceLock::new();
    B.get_or_init(|| {
        let src = &short().bytes;
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(16 << 10))
            .profile("")
            .create(std::io::Cursor::new(Vec::new()))
            .unwrap();
        for m in mcap::MessageStream::new(src).unwrap() {
            w.write(&m.unwrap()).unwrap();
        }
        let s = mcap::Summary::read(src).unwrap().unwrap();
        for mi in &s.metadata_indexes {
            w.write_metadata(&mcap::read::metadata(src, mi).unwrap())
                .unwrap();
        }
        for ai in &s.attachment_indexes {
            w.attach(&mcap::read::attachment(src, ai).unwrap()).unwrap();
        }
        w.finish().unwrap();
        let bytes = w.into_inner().into_inner();
        let b = Base::new("rechunked.mcap", bytes);
        assert!(
            b.records.iter().filter(|r| r.op == 0x06).count() >= 5,
            "several chunks"
        );
        b
    })
}

// ---------------------------------------------------------------------------------------------
// Reading and forging records by hand (the test's own framing, independent of the reader).

/// A top-level record: opcode, start, body length.
#[derive(Debug, Clone, Copy)]
struct Rec {
    op: u8,
    start: usize,
    len: usize,
}

impl Rec {
    fn body(&self) -> usize {
        self.start + 9
    }
    fn end(&self) -> usize {
        self.start + 9 + self.len
    }
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

/// The records of an intact file, from the header to the footer.
fn walk(b: &[u8]) -> Vec<Rec> {
    let mut v = Vec::new();
    let mut pos = MAGIC.len();
    while pos + 9 <= b.len().saturating_sub(MAGIC.len()) {
        let len = u64_at(b, pos + 1);
        if len > (b.len() - pos - 9) as u64 {
            break;
        }
        v.push(Rec {
            op: b[pos],
            start: pos,
            len: len as usize,
        });
        pos += 9 + len as usize;
    }
    v
}

/// Recomputes the data section and summary CRCs of a file whose framing is intact, as a forger
/// would, so that a forged field reaches the checks behind the CRCs.
fn refresh_crcs(b: &mut [u8]) {
    let recs = walk(b);
    let Some(d) = recs.iter().find(|r| r.op == 0x0F) else {
        return;
    };
    let crc = crc32fast::hash(&b[..d.start]);
    b[d.body()..d.body() + 4].copy_from_slice(&crc.to_le_bytes());
    if let Some(f) = recs.iter().find(|r| r.op == 0x02) {
        let crc = crc32fast::hash(&b[d.end()..f.body() + 16]);
        b[f.body() + 16..f.body() + 20].copy_from_slice(&crc.to_le_bytes());
    }
}

fn record(op: u8, body: &[u8]) -> Vec<u8> {
    let mut v = vec![op];
    v.extend_from_slice(&(body.len() as u64).to_le_bytes());
    v.extend_from_slice(body);
    v
}

fn string(s: &str) -> Vec<u8> {
    let mut v = (s.len() as u32).to_le_bytes().to_vec();
    v.extend_from_slice(s.as_bytes());
    v
}

fn channel_record(id: u16, topic: &str) -> Vec<u8> {
    let mut b = id.to_le_bytes().to_vec();
    b.extend_from_slice(&0u16.to_le_bytes()); // no schema
    b.extend(string(topic));
    b.extend(string("protobuf"));
    b.extend_from_slice(&0u32.to_le_bytes()); // no metadata
    record(0x04, &b)
}

fn message_record(channel: u16, t: u64, data_len: usize) -> Vec<u8> {
    let mut b = channel.to_le_bytes().to_vec();
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&t.to_le_bytes());
    b.extend_from_slice(&t.to_le_bytes());
    b.resize(b.len() + data_len, 0);
    record(0x05, &b)
}

/// A chunk record: declared log times, uncompressed size and CRC, compression, stored bytes.
fn chunk_record(t: u64, uncompressed: u64, crc: u32, compression: &str, data: &[u8]) -> Vec<u8> {
    let mut b = t.to_le_bytes().to_vec();
    b.extend_from_slice(&t.to_le_bytes());
    b.extend_from_slice(&uncompressed.to_le_bytes());
    b.extend_from_slice(&crc.to_le_bytes());
    b.extend(string(compression));
    b.extend_from_slice(&(data.len() as u64).to_le_bytes());
    b.extend_from_slice(data);
    record(0x06, &b)
}

/// A file of the given data records: magic, header, records and, when `complete`, a data
/// end, a footer without summary and the end magic (CRCs 0: not computed).
fn synthetic(records: &[Vec<u8>], complete: bool) -> Vec<u8> {
    let mut v = MAGIC.to_vec();
    let mut h = string("");
    h.extend(string("hostile"));
    v.extend(record(0x01, &h));
    for r in records {
        v.extend_from_slice(r);
    }
    if complete {
        v.extend(record(0x0F, &0u32.to_le_bytes()));
        v.extend(record(0x02, &[0u8; 20]));
        v.extend_from_slice(MAGIC);
    }
    v
}

/// A zstd block of a hand-made frame.
enum Block<'a> {
    /// Stored bytes.
    Raw(&'a [u8]),
    /// `n` copies of one byte (4 bytes of frame per 128 KiB).
    Rle(u8, usize),
}

/// A zstd frame (RFC 8878) of raw and RLE blocks, no content size, a 128 KiB window: a way to
/// make zstd data of any expansion without a compressor.
fn zstd_frame(blocks: &[Block<'_>]) -> Vec<u8> {
    const MAX: usize = 128 << 10;
    let mut pieces: Vec<(u32, usize, Option<&[u8]>, u8)> = Vec::new(); // type, size, raw, rle
    for b in blocks {
        match b {
            Block::Raw(d) => {
                for c in d.chunks(MAX) {
                    pieces.push((0, c.len(), Some(c), 0));
                }
            }
            Block::Rle(x, n) => {
                let mut left = *n;
                while left > 0 {
                    let k = left.min(MAX);
                    pieces.push((1, k, None, *x));
                    left -= k;
                }
            }
        }
    }
    let mut v = vec![0x28, 0xB5, 0x2F, 0xFD, 0x00, 0x38];
    let last = pieces.len() - 1;
    for (i, (ty, size, raw, x)) in pieces.into_iter().enumerate() {
        let h = ((size as u32) << 3) | (ty << 1) | (i == last) as u32;
        v.extend_from_slice(&h.to_le_bytes()[..3]);
        match raw {
            Some(d) => v.extend_from_slice(d),
            None => v.push(x),
        }
    }
    v
}

fn damage(r: Result<impl std::fmt::Debug, LogError>) -> Damage {
    match r {
        Err(LogError::Damaged { damage, .. }) => damage,
        other => panic!("expected a damaged-log error, got {other:?}"),
    }
}

fn scan_stats(name: &str, bytes: &[u8]) -> (Result<scan::Scan, LogError>, ScanStats) {
    let mut stats = ScanStats::default();
    let r = scan::scan(Path::new(name), bytes, &mut |_, _, _| Ok(()), &mut stats);
    (r, stats)
}

// ---------------------------------------------------------------------------------------------
// One test per failure family.

/// A flipped bit in a chunk's compressed bytes is refused: CRC-32 detects every error of one,
/// two or three bits in a message of this size, and a chunk's records are used only once its
/// CRC has matched, so `inspect --csv` writes nothing. The sweep flips every 37th bit of the
/// chunk: each is refused by the chunk's CRC, by zstd, or by the data section's CRC (which also
/// covers the compressed bytes, for a flip zstd never reads).
#[test]
fn flipped_bit_in_a_chunk_is_a_crc_error_and_gives_no_rows() {
    let base = short();
    let c = base.first(0x06);
    let b = &base.bytes;
    let stored_crc = u32_at(b, c.body() + 24);
    let clen = u32_at(b, c.body() + 28) as usize;
    let data = c.body() + 32 + clen + 8;
    // From the middle of the compressed bytes on, the first flip that zstd decodes without
    // complaint (garbage out, which only the CRC can tell): which byte that is depends on the
    // log's content, the rest of the test does not.
    let (at, flipped, err) = (data + (c.end() - data) / 2..c.end())
        .find_map(|at| {
            let mut flipped = b.clone();
            flipped[at] ^= 0x10;
            let err = log::inspect_bytes(Path::new("flipped.mcap"), &flipped).unwrap_err();
            err.to_string()
                .starts_with("flipped.mcap: damaged log: chunk at byte")
                .then_some((at, flipped, err))
        })
        .expect("a flip that only the chunk CRC catches");
    println!("bit 4 of byte {at} flipped: {err}");
    match damage(Err::<(), _>(err)) {
        Damage::Crc {
            what,
            expected,
            found,
        } => {
            assert!(
                what.contains(&format!("chunk at byte {}", c.start)),
                "{what}"
            );
            assert_eq!(expected, stored_crc, "the CRC stored in the chunk header");
            assert_ne!(found, expected);
        }
        other => panic!("expected a CRC mismatch, got {other}"),
    }
    let mut out = Vec::new();
    let csv = log::dump_csv_bytes(Path::new("flipped.mcap"), &flipped, STATE, &mut out);
    assert!(
        csv.is_err() && out.is_empty(),
        "no rows from a corrupted chunk"
    );

    let (mut crc, mut zstd, mut data_crc) = (0, 0, 0);
    for bit in (c.start * 8..c.end() * 8).step_by(37) {
        let mut f = b.clone();
        f[bit / 8] ^= 1 << (bit % 8);
        match damage(log::inspect_bytes(Path::new("f.mcap"), &f)) {
            Damage::Crc { what, .. } if what.starts_with("chunk") => crc += 1,
            Damage::Crc { what, .. } if what.starts_with("data section") => data_crc += 1,
            Damage::Chunk { .. } | Damage::Record { .. } => zstd += 1,
            other => panic!("bit {bit}: unexpected {other}"),
        }
    }
    println!(
        "{} flips in the chunk: {crc} chunk CRC, {zstd} refused by zstd or framing, {data_crc} \
         data-section CRC, 0 accepted",
        crc + zstd + data_crc
    );
}

/// A summary that forges its message count (u64::MAX, the figure `inspect` used to print) is
/// refused: by the summary CRC, and, when the forger recomputes it, by the count the scan of
/// the data section found. The statistics are compared, never believed.
#[test]
fn forged_summary_count_is_refused_naming_claim_and_count() {
    let base = short();
    let st = base.first(0x0B);
    let mut forged = base.bytes.clone();
    forged[st.body()..st.body() + 8].copy_from_slice(&u64::MAX.to_le_bytes());
    let d = damage(log::inspect_bytes(Path::new("count.mcap"), &forged));
    println!("forged, CRC left: {d}");
    assert!(matches!(d, Damage::Crc { ref what, .. } if what.starts_with("summary section")));
    refresh_crcs(&mut forged);
    let err = log::inspect_bytes(Path::new("count.mcap"), &forged).unwrap_err();
    println!("forged, CRC recomputed: {err}");
    let msg = err.to_string();
    assert!(
        msg.contains("statistics")
            && msg.contains("18446744073709551615 messages")
            && msg.contains(&format!("holds {}", base.message_count)),
        "{msg}"
    );
    // A forged per-channel count (the last entry of the map ends 8 bytes before the record).
    let mut forged = base.bytes.clone();
    let at = st.end() - 8;
    let n = u64_at(&forged, at);
    forged[at..at + 8].copy_from_slice(&(n + 1).to_le_bytes());
    refresh_crcs(&mut forged);
    let msg = log::inspect_bytes(Path::new("count.mcap"), &forged)
        .unwrap_err()
        .to_string();
    println!("forged channel count: {msg}");
    assert!(
        msg.contains(&format!("declares {} messages on channel", n + 1)),
        "{msg}"
    );
}

/// Forged offsets and lengths in the summary's indexes (the mcap crate's indexed reader slices
/// the file with them, and panics on some) are refused: the scan never follows an index, it
/// compares each with the records it has framed itself, so no offset reaches a slice.
#[test]
fn forged_index_offsets_are_refused_without_reading_out_of_bounds() {
    let base = short();
    let len = base.bytes.len() as u64;
    // (record, field offset in the body, what the error must say)
    let cases = [
        (0x0D, 0, "where no metadata record starts"),
        (0x0D, 8, "record length"),
        (0x0A, 0, "where no attachment record starts"),
        (0x0A, 8, "record length"),
        (0x08, 16, "where no chunk record starts"),
        (0x08, 24, "chunk_length"),
        (0x0E, 1, "where no summary record starts"),
        (0x0E, 9, "its group of schema records"),
    ];
    for (opcode, field, want) in cases {
        let r = base.first(opcode);
        for value in [u64::MAX, len, len + 1, r.start as u64 + 1, 1 << 40] {
            let mut forged = base.bytes.clone();
            let at = r.body() + field;
            forged[at..at + 8].copy_from_slice(&value.to_le_bytes());
            refresh_crcs(&mut forged);
            let d = damage(log::inspect_bytes(Path::new("index.mcap"), &forged));
            let msg = d.to_string();
            assert!(
                matches!(d, Damage::Summary { .. }) && msg.contains(want),
                "{opcode:#04x}+{field} = {value}: {msg}"
            );
            if value == u64::MAX {
                println!("{msg}");
            }
        }
    }
    // The footer's summary start, and a record length forged in a file that is not cut short.
    let f = base.first(0x02);
    let mut forged = base.bytes.clone();
    forged[f.body()..f.body() + 8].copy_from_slice(&u64::MAX.to_le_bytes());
    refresh_crcs(&mut forged);
    let msg = damage(log::inspect_bytes(Path::new("footer.mcap"), &forged)).to_string();
    println!("{msg}");
    assert!(
        msg.contains("summary_start is 18446744073709551615"),
        "{msg}"
    );
    let mi = base.first(0x07);
    let mut forged = base.bytes.clone();
    forged[mi.start + 1..mi.start + 9].copy_from_slice(&u64::MAX.to_le_bytes());
    let msg = damage(log::inspect_bytes(Path::new("length.mcap"), &forged)).to_string();
    println!("{msg}");
    assert!(msg.contains("it is not cut short"), "{msg}");
}

/// A log cut short (what a killed writer leaves: a prefix of the file) is read up to the cut:
/// every complete chunk's messages, with a warning that says where the file ends and what was
/// lost, and the CSV rows are exactly the original's first rows. The expected count at each
/// cut comes from the intact file's own indexes, read by the mcap crate.
#[test]
fn truncated_log_scans_its_complete_chunks_with_a_warning() {
    // 10 s of R-O: three chunks of the writer's 1 MiB, and a fourth.
    let dir = scratch("truncated");
    let sc = preset(
        "ro",
        &["task.duration=10.0", "task.hold=0.0", "engine.substeps=4"],
    );
    let full = write_log(&sc, &dir.join("long.mcap"));
    let base = Base::new("long.mcap", full);
    let b = &base.bytes;
    let summary = mcap::Summary::read(b).unwrap().unwrap();
    let state_id = summary
        .channels
        .values()
        .find(|c| c.topic == STATE)
        .unwrap()
        .id;
    // (end of the chunk record, its messages, its /multibody/state messages, end of the
    // message indexes after it)
    let mut chunks: Vec<(usize, u64, usize, usize)> = summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let idx = summary.read_message_indexes(b, ci).unwrap();
            let n = idx.values().map(|v| v.len() as u64).sum();
            let s = idx
                .iter()
                .find(|(c, _)| c.id == state_id)
                .map_or(0, |(_, v)| v.len());
            let end = (ci.chunk_start_offset + ci.chunk_length) as usize;
            (end, n, s, end + ci.message_index_length as usize)
        })
        .collect();
    chunks.sort();
    println!("{} bytes, {} chunks", b.len(), chunks.len());
    assert!(chunks.len() >= 3, "several chunks to cut between");
    let recs = &base.records;
    let chunk2 = recs.iter().filter(|r| r.op == 0x06).nth(1).unwrap();
    let mi2 = recs
        .iter()
        .find(|r| r.op == 0x07 && r.start > chunk2.start)
        .unwrap();
    let data_end = recs.iter().find(|r| r.op == 0x0F).unwrap();
    let cuts = [
        ("inside the second chunk", chunk2.start + chunk2.len / 2),
        ("inside a chunk's 9-byte prefix", chunk2.start + 4),
        ("inside a message index", mi2.start + 12),
        ("between records", chunks[1].3),
        ("inside the summary", data_end.end() + 40),
        ("inside the end magic", b.len() - 3),
    ];
    for (what, cut) in cuts {
        let t = &b[..cut];
        let ins = log::inspect_bytes(Path::new("cut.mcap"), t).expect("a cut log reads");
        let tr: &Truncation = ins.truncation.as_ref().expect("a truncation warning");
        let text = ins.to_string();
        println!(
            "cut {what} (byte {cut}):\n  {}",
            text.lines().nth(1).unwrap()
        );
        assert_eq!(tr.file_size, cut as u64);
        assert!(text.contains(&format!("warning: incomplete file: it ends at byte {cut}")));
        let (n, rows) = if cut > data_end.start {
            (base.message_count, base.rows.len() - 1)
        } else {
            let done = chunks.iter().filter(|c| c.0 <= cut);
            (done.clone().map(|c| c.1).sum(), done.map(|c| c.2).sum())
        };
        assert_eq!(
            ins.message_count, n,
            "{what}: messages of the complete chunks"
        );
        let mut out = Vec::new();
        let dump = log::dump_csv_bytes(Path::new("cut.mcap"), t, STATE, &mut out).unwrap();
        assert_eq!(dump.rows, rows, "{what}: rows of the complete chunks");
        assert_eq!(dump.truncation.as_ref(), Some(tr));
        let lines: Vec<&str> = std::str::from_utf8(&out).unwrap().lines().collect();
        assert_eq!(lines.len(), rows + 1, "header and rows");
        assert!(
            lines.iter().zip(&base.rows).all(|(a, b)| a == b),
            "{what}: the rows are the original's first rows"
        );
        if cut > data_end.start {
            assert_eq!(ins.has_summary, tr.summary_complete);
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A chunk declaring more than the 32 MiB a chunk may hold is refused before anything is
/// decompressed: the declared size is checked first, so the count of decompressed bytes stays
/// 0 whatever the zstd data would expand to (here 1 GiB in 32 KB).
#[test]
fn zstd_bomb_declaring_more_than_the_cap_is_refused_before_decompressing() {
    let frame = zstd_frame(&[Block::Rle(0, 1 << 30)]);
    for declared in [MAX_CHUNK_UNCOMPRESSED + 1, 1 << 40, u64::MAX] {
        let file = synthetic(
            &[
                channel_record(1, "/x"),
                chunk_record(0, declared, 0, "zstd", &frame),
            ],
            true,
        );
        let (r, stats) = scan_stats("bomb.mcap", &file);
        let d = damage(r);
        println!(
            "{} bytes declaring {declared}: {d}; decompressed {} bytes",
            file.len(),
            stats.decompressed_bytes
        );
        assert!(d.to_string().contains("refused before decompressing"));
        assert_eq!(stats.decompressed_bytes, 0);
        assert_eq!(stats.chunks_decompressed, 0);
    }
}

/// A 98 KB chunk whose zstd data expand to 3 GiB but whose header declares 1 MiB is
/// decompressed only as far as the declaration (the decompressor's output buffer is the
/// declared size) and refused: its CRC (of the declared bytes) does not match.
#[test]
fn zstd_bomb_expanding_past_its_declaration_stops_at_the_declared_size() {
    let frame = zstd_frame(&[Block::Rle(0, 3 << 30)]);
    let declared = 1u64 << 20;
    let file = synthetic(
        &[
            channel_record(1, "/x"),
            chunk_record(0, declared, 0x1234_5678, "zstd", &frame),
        ],
        true,
    );
    let (r, stats) = scan_stats("bomb.mcap", &file);
    let d = damage(r);
    println!(
        "{} bytes expanding to 3 GiB, declaring {declared}: {d}; decompressed {} bytes",
        file.len(),
        stats.decompressed_bytes
    );
    assert!(matches!(d, Damage::Crc { .. }), "{d}");
    assert_eq!(stats.decompressed_bytes, declared);
    // With no CRC to check, the records of zeros are refused at the first one.
    let file = synthetic(
        &[
            channel_record(1, "/x"),
            chunk_record(0, declared, 0, "zstd", &frame),
        ],
        true,
    );
    let (r, stats) = scan_stats("bomb.mcap", &file);
    let d = damage(r);
    println!("same without a CRC: {d}");
    assert!(d.to_string().contains("a chunk holds only"), "{d}");
    assert_eq!(stats.decompressed_bytes, declared);
}

/// Many chunks, each a valid 32 MiB message of zeros with a correct CRC in 1.1 KB of zstd,
/// stop at the file's decompression budget (here the 64 MiB floor: the file is 11 KB): the
/// chunk that would cross it is refused before it is decompressed.
#[test]
fn zstd_bombs_in_many_chunks_stop_at_the_file_budget() {
    let n = MAX_CHUNK_UNCOMPRESSED as usize;
    let message = message_record(1, 7, n - 9 - 22);
    assert_eq!(message.len(), n);
    let crc = crc32fast::hash(&message);
    let frame = zstd_frame(&[Block::Raw(&message[..31]), Block::Rle(0, n - 31)]);
    let mut records = vec![channel_record(1, "/x")];
    for _ in 0..10 {
        records.push(chunk_record(7, n as u64, crc, "zstd", &frame));
    }
    let file = synthetic(&records, true);
    let budget = decompression_budget(file.len() as u64);
    assert_eq!(budget, DECOMPRESSION_FLOOR);
    let (r, stats) = scan_stats("bombs.mcap", &file);
    let d = damage(r);
    println!(
        "{} bytes of 10 chunks of {n}: {d}; decompressed {} bytes in {} chunks (budget {budget})",
        file.len(),
        stats.decompressed_bytes,
        stats.chunks_decompressed
    );
    assert!(d.to_string().contains("refused before decompressing"));
    assert_eq!(
        stats.chunks_decompressed, 2,
        "two chunks fill the 64 MiB floor"
    );
    assert!(stats.decompressed_bytes <= budget);
}

/// An empty file, through the file system and in memory, is an error naming the file.
#[test]
fn empty_file_is_not_an_mcap_file() {
    let dir = scratch("empty");
    let path = dir.join("empty.mcap");
    std::fs::write(&path, b"").unwrap();
    let msg = log::inspect(&path).unwrap_err().to_string();
    println!("{msg}");
    assert_eq!(
        msg,
        format!(
            "{}: damaged log: not an MCAP file: the file is empty (0 bytes)",
            path.display()
        )
    );
    assert!(log::dump_csv(&path, STATE, &mut Vec::new()).is_err());
    for n in 1..=MAGIC.len() + 12 {
        let short = &short().bytes[..n];
        let d = damage(log::inspect_bytes(Path::new("tiny.mcap"), short));
        assert!(matches!(d, Damage::NotMcap(_)), "{n} bytes: {d}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Random bytes, alone and after a valid magic and header, are errors: 200 seeded inputs of
/// up to 64 KiB each (the count, not the time, is fixed).
#[test]
fn random_bytes_are_not_an_mcap_file() {
    let mut rng = Rng::new(0x5eed);
    let header = &short().bytes[..short().first(0x01).end()];
    for i in 0..200 {
        let n = (rng.uniform() * 65536.0) as usize;
        let mut bytes: Vec<u8> = (0..n).map(|_| (rng.uniform() * 256.0) as u8).collect();
        if i % 2 == 1 {
            bytes.splice(0..0, header.iter().copied());
        }
        let r = log::inspect_bytes(Path::new("random.mcap"), &bytes);
        let ok_truncated =
            matches!(&r, Ok(ins) if ins.truncation.is_some() && ins.message_count == 0);
        assert!(r.is_err() || ok_truncated, "input {i}: {r:?}");
        if i < 2 {
            println!("{}", r.unwrap_err());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The process boundary.

/// A damaged log exits 1 with the error on stderr and nothing on stdout; a log cut short exits
/// 0 with the rows of its complete chunks and a warning on stderr (CSV) or in the summary.
#[test]
fn inspect_exit_codes_damaged_is_1_truncated_is_0_with_a_warning() {
    let dir = scratch("cli");
    let base = rechunked();
    let flipped = dir.join("flipped.mcap");
    let mut f = base.bytes.clone();
    let c = base.first(0x06);
    f[c.end() - 20] ^= 0x01;
    std::fs::write(&flipped, &f).unwrap();
    let cut = dir.join("cut.mcap");
    let chunk3 = base.records.iter().filter(|r| r.op == 0x06).nth(2).unwrap();
    std::fs::write(&cut, &base.bytes[..chunk3.start + 100]).unwrap();
    let p = |p: &Path| p.to_str().unwrap().to_string();
    for args in [
        vec!["inspect", &p(&flipped)],
        vec!["inspect", &p(&flipped), "--csv", STATE],
    ] {
        let out = freefloat(&args, std::process::Stdio::piped());
        let err = String::from_utf8_lossy(&out.stderr);
        println!("{args:?}: exit {:?}: {}", out.status.code(), err.trim());
        assert_eq!(out.status.code(), Some(1));
        assert!(out.stdout.is_empty());
        assert!(
            err.contains(&p(&flipped)) && err.contains("damaged log"),
            "{err}"
        );
    }
    let out = freefloat(
        &["inspect", &p(&cut), "--csv", STATE],
        std::process::Stdio::piped(),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    println!(
        "csv of a cut log: exit {:?}: {}",
        out.status.code(),
        err.trim()
    );
    assert_eq!(out.status.code(), Some(0));
    assert!(
        err.starts_with("warning: ") && err.contains("incomplete file"),
        "{err}"
    );
    let rows = String::from_utf8(out.stdout).unwrap();
    assert!(rows.lines().count() > 1);
    assert!(rows.lines().zip(&base.rows).all(|(a, b)| a == b));
    let out = freefloat(&["inspect", &p(&cut)], std::process::Stdio::piped());
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("warning: incomplete file"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `inspect` writing to a full disk (`>/dev/full`) fails with an error and exit 1, where it
/// used to panic with exit 101: the summary is written with `write!` and flushed, the CSV
/// flushed, and both errors returned.
#[cfg(target_os = "linux")]
#[test]
fn inspect_to_a_full_stdout_is_an_error_not_a_panic() {
    let dir = scratch("full");
    let path = dir.join("short.mcap");
    std::fs::write(&path, &short().bytes).unwrap();
    let path = path.to_str().unwrap();
    for args in [vec!["inspect", path], vec!["inspect", path, "--csv", STATE]] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full");
        let out = freefloat(&args, full.into());
        let err = String::from_utf8_lossy(&out.stderr);
        println!(
            "{args:?} >/dev/full: exit {:?}: {}",
            out.status.code(),
            err.trim()
        );
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains("No space left on device"), "{err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// The seeded fuzz.

/// What an input must give.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Expect {
    /// An error (a one- or two-bit flip: CRC-32 detects every such error).
    Refused,
    /// A cut of the file: a truncation warning with the first rows (an error only when too
    /// little is left for the header).
    Cut,
    /// Anything the universal oracle allows.
    Any,
}

const KINDS: [&str; 12] = [
    "random bytes",
    "magic + random bytes",
    "header + random bytes",
    "bit flips",
    "truncation",
    "forged u64",
    "forged u32",
    "forged record length",
    "record deleted",
    "record duplicated",
    "zstd bomb chunk",
    "zstd bombs synthetic",
];

/// Values worth forging.
fn interesting(len: usize, r: u64) -> u64 {
    let l = len as u64;
    let v = [
        0,
        1,
        u64::MAX,
        u64::MAX - 8,
        u32::MAX as u64,
        l,
        l + 1,
        l - 1,
        l / 2,
        1 << 40,
        MAX_CHUNK_UNCOMPRESSED + 1,
        r >> 8,
    ];
    v[(r % v.len() as u64) as usize]
}

/// Builds one fuzz input from the base log and the random draws.
fn mutate(base: &Base, kind: usize, a: u64, b: u64, c: u64, junk: &[u8]) -> (Vec<u8>, Expect) {
    let src = &base.bytes;
    let recs = &base.records;
    let pick = |r: u64| recs[(r % recs.len() as u64) as usize];
    match kind {
        0 => (junk.to_vec(), Expect::Any),
        1 => ([MAGIC, junk].concat(), Expect::Any),
        2 => ([&src[..recs[0].end()], junk].concat(), Expect::Any),
        3 => {
            let mut v = src.clone();
            let nbits = v.len() as u64 * 8;
            let bit = a % nbits;
            v[(bit / 8) as usize] ^= 1 << (bit % 8);
            if b % 2 == 1 {
                let bit2 = (bit + 1 + c % (nbits - 1)) % nbits;
                v[(bit2 / 8) as usize] ^= 1 << (bit2 % 8);
            }
            (v, Expect::Refused)
        }
        4 => {
            let cut = match b % 3 {
                // At a record boundary, a few bytes either side.
                0 => (pick(a).start + (c % 24) as usize).saturating_sub(12),
                _ => (a % (src.len() as u64 + 1)) as usize,
            }
            .min(src.len());
            (src[..cut].to_vec(), Expect::Cut)
        }
        5 | 6 => {
            let r = pick(a);
            let width = if kind == 5 { 8 } else { 4 };
            let mut v = src.clone();
            if r.len >= width {
                let at = r.body() + (b % (r.len - width + 1) as u64) as usize;
                let x = interesting(src.len(), c);
                v[at..at + width].copy_from_slice(&x.to_le_bytes()[..width]);
            }
            if c % 2 == 0 {
                refresh_crcs(&mut v);
            }
            (v, Expect::Any)
        }
        7 => {
            let r = pick(a);
            let mut v = src.clone();
            let x = interesting(src.len(), b);
            v[r.start + 1..r.start + 9].copy_from_slice(&x.to_le_bytes());
            (v, Expect::Any)
        }
        8 | 9 => {
            let r = pick(a);
            let mut v = src[..r.start].to_vec();
            if kind == 9 {
                v.extend_from_slice(&src[r.start..r.end()]);
            }
            v.extend_from_slice(&src[r.start..]);
            if kind == 8 {
                v = [&src[..r.start], &src[r.end()..]].concat();
            }
            if b % 2 == 0 {
                refresh_crcs(&mut v);
            }
            (v, Expect::Any)
        }
        10 => {
            // The first chunk replaced by a bomb: declared size, expansion and CRC drawn.
            let ch = base.first(0x06);
            let declared = [
                1 << 40,
                u64::MAX,
                MAX_CHUNK_UNCOMPRESSED + 1,
                MAX_CHUNK_UNCOMPRESSED,
                1 << 20,
                4096,
                u64_at(src, ch.body() + 16),
            ][(a % 7) as usize];
            let expansion = [1usize << 20, 4 << 20, 64 << 20][(b % 3) as usize];
            let frame = zstd_frame(&[Block::Rle((c >> 8) as u8, expansion)]);
            let crc = [0, c as u32][(c % 2) as usize];
            let bomb = chunk_record(0, declared, crc, "zstd", &frame);
            let mut v = [&src[..ch.start], &bomb, &src[ch.end()..]].concat();
            if b % 2 == 0 {
                refresh_crcs(&mut v);
            }
            (v, Expect::Any)
        }
        _ => {
            // Synthetic: 1-6 chunks of valid messages of zeros, declared sizes up to the cap.
            let n = 1 + (a % 6) as usize;
            let size = [4096usize, 64 << 10, 1 << 20][(b % 3) as usize];
            let message = message_record(1, 3, size - 31);
            let crc = crc32fast::hash(&message);
            let frame = zstd_frame(&[Block::Raw(&message[..31]), Block::Rle(0, size - 31)]);
            let mut records = vec![channel_record(1, STATE)];
            for _ in 0..n {
                records.push(chunk_record(3, size as u64, crc, "zstd", &frame));
            }
            (synthetic(&records, c % 2 == 0), Expect::Any)
        }
    }
}

/// Tallies of the fuzz: per kind, inputs refused and inputs read (complete / cut short), and
/// the kinds of error met.
#[derive(Default)]
struct Tally {
    per_kind: BTreeMap<&'static str, [u64; 3]>,
    errors: BTreeMap<String, u64>,
    decompressed: u64,
}

/// The error's family, for the tally: the damage variant and the record it names.
fn family(e: &LogError) -> String {
    match e {
        LogError::Damaged { damage, .. } => match damage {
            Damage::NotMcap(_) => "not MCAP".into(),
            Damage::Record { record, .. } => format!("malformed {record} record"),
            Damage::Crc { what, .. } => {
                format!("CRC: {}", what.split([' ', '(']).next().unwrap_or(""))
            }
            Damage::Chunk { problem, .. } => format!(
                "chunk: {}",
                if problem.contains("refused before") {
                    "refused before decompressing"
                } else {
                    "decompression"
                }
            ),
            Damage::Summary { record, .. } => format!("summary {record}"),
        },
        LogError::Topic { .. } => "CSV topic absent".into(),
        LogError::Decode { .. } => "decode".into(),
        other => format!("{other}"),
    }
}

/// Runs one input through `inspect` and `inspect --csv` and checks the oracle.
fn check(
    base: &Base,
    kind: usize,
    bytes: &[u8],
    expect: Expect,
    tally: &mut Tally,
) -> Result<(), String> {
    let path = Path::new("fuzz.mcap");
    let verbose = std::env::var_os("FREEFLOAT_FUZZ_VERBOSE").is_some();
    if kind >= 10 {
        // Bombs: the work done, counted, within the budget.
        let (_, stats) = scan_stats("fuzz.mcap", bytes);
        let budget = decompression_budget(bytes.len() as u64);
        if stats.decompressed_bytes > budget {
            return Err(format!(
                "decompressed {} > budget {budget}",
                stats.decompressed_bytes
            ));
        }
        tally.decompressed += stats.decompressed_bytes;
    }
    let ins = log::inspect_bytes(path, bytes);
    let mut out = Vec::new();
    let csv = log::dump_csv_bytes(path, bytes, STATE, &mut out);
    let slot = tally.per_kind.entry(KINDS[kind]).or_default();
    match (&ins, &csv) {
        (Err(e), _) => {
            slot[0] += 1;
            *tally.errors.entry(family(e)).or_default() += 1;
            if !e.to_string().starts_with("fuzz.mcap: ") {
                return Err(format!("error does not name the file: {e}"));
            }
            if csv.is_ok() || !out.is_empty() {
                return Err(format!(
                    "inspect refused ({e}) but the CSV export wrote rows"
                ));
            }
            if expect == Expect::Cut && bytes.len() > base.first(0x01).end() {
                return Err(format!("a cut of {} bytes refused: {e}", bytes.len()));
            }
        }
        (Ok(i), _) => {
            if expect == Expect::Refused {
                return Err("a bit flip was accepted".into());
            }
            slot[if i.truncation.is_some() { 2 } else { 1 }] += 1;
            if verbose && (5..=9).contains(&kind) {
                let at = bytes.iter().zip(&base.bytes).position(|(x, y)| x != y);
                let rec =
                    at.and_then(|a| base.records.iter().find(|r| r.start <= a && a < r.end()));
                println!(
                    "accepted {} of {}: {} bytes, first difference at {at:?} in {rec:?}, truncated: {}",
                    KINDS[kind],
                    base.name,
                    bytes.len(),
                    i.truncation.is_some()
                );
            }
            if i.message_count > base.message_count {
                return Err(format!(
                    "{} messages, more than the original's",
                    i.message_count
                ));
            }
            let lines: Vec<&str> = match &csv {
                Ok(d) => {
                    if d.truncation != i.truncation {
                        return Err("inspect and CSV disagree on the truncation".into());
                    }
                    std::str::from_utf8(&out)
                        .map_err(|e| e.to_string())?
                        .lines()
                        .collect()
                }
                Err(LogError::Topic { .. }) if i.truncation.is_some() || kind >= 10 => Vec::new(),
                Err(e) => return Err(format!("inspect read it, the CSV export failed: {e}")),
            };
            let complete = i.truncation.is_none();
            let same = if complete {
                lines.len() == base.rows.len()
            } else {
                lines.len() <= base.rows.len()
            } && lines.iter().zip(&base.rows).all(|(a, b)| a == b);
            let synthetic_empty = kind >= 10 && lines.is_empty();
            if !same && !synthetic_empty {
                return Err(format!(
                    "rows differ from the original's ({} rows, {} expected, truncated: {})",
                    lines.len().saturating_sub(1),
                    base.rows.len() - 1,
                    !complete
                ));
            }
            if expect == Expect::Cut && complete && bytes.len() != base.bytes.len() {
                return Err("a cut file read as complete".into());
            }
        }
    }
    Ok(())
}

fn inputs() -> impl Strategy<Value = (usize, usize, u64, u64, u64, Vec<u8>)> {
    (
        0usize..2,
        0usize..KINDS.len(),
        any::<u64>(),
        any::<u64>(),
        any::<u64>(),
        prop::collection::vec(any::<u8>(), 0..256),
    )
}

fn fuzz(cases: u32) -> Tally {
    let bases = [short(), rechunked()];
    let tally = RefCell::new(Tally::default());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            max_shrink_iters: 2000,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    runner
        .run(&inputs(), |(which, kind, a, b, c, junk)| {
            let base = bases[which];
            let (bytes, expect) = mutate(base, kind, a, b, c, &junk);
            check(base, kind, &bytes, expect, &mut tally.borrow_mut()).map_err(|e| {
                TestCaseError::fail(format!(
                    "{}: {} ({} bytes): {e}",
                    base.name,
                    KINDS[kind],
                    bytes.len()
                ))
            })
        })
        .unwrap();
    tally.into_inner()
}

fn report(cases: u64, t: &Tally) {
    println!("{cases} inputs: kind / refused / read complete / read cut short");
    for (k, [e, ok, cut]) in &t.per_kind {
        println!("  {k:<22} {e:>8} {ok:>8} {cut:>8}");
    }
    println!("errors met:");
    for (f, n) in &t.errors {
        println!("  {n:>8}  {f}");
    }
    println!("the bombs decompressed {} bytes in all", t.decompressed);
}

/// The seeded fuzz of the suite: 1500 inputs, in a second or two in release. Every kind of
/// input is drawn, on both logs.
#[test]
fn seeded_fuzz_of_inspect_and_csv_never_panics_and_never_gives_wrong_rows() {
    let cases = 1500;
    let t = fuzz(cases);
    report(cases as u64, &t);
    assert_eq!(t.per_kind.len(), KINDS.len(), "every kind drawn");
}

/// The long run, once: `FREEFLOAT_FUZZ_CASES` inputs (default 1e6).
#[test]
#[ignore = "long: run with --ignored (FREEFLOAT_FUZZ_CASES, default 1e6)"]
fn long_fuzz_run() {
    let cases: u32 = std::env::var("FREEFLOAT_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let t = fuzz(cases);
    report(cases as u64, &t);
}

/// Every single-bit flip of the short log (77 KB: 0.6 million inputs) is refused.
#[test]
#[ignore = "long: run with --ignored"]
fn long_every_single_bit_flip_is_refused() {
    let base = short();
    let mut v = base.bytes.clone();
    let mut tally = Tally::default();
    for bit in 0..v.len() * 8 {
        v[bit / 8] ^= 1 << (bit % 8);
        match log::inspect_bytes(Path::new("flip.mcap"), &v) {
            Err(e) => *tally.errors.entry(family(&e)).or_default() += 1,
            Ok(_) => panic!("flip of bit {bit} accepted"),
        }
        v[bit / 8] ^= 1 << (bit % 8);
    }
    println!("{} single-bit flips, all refused:", v.len() * 8);
    for (f, n) in &tally.errors {
        println!("  {n:>8}  {f}");
    }
}

/// An attachment larger than a scan keeps (16 MiB) is streamed through its CRC, from a file:
/// the intact log reads with the attachment described at its size, and one byte flipped in
/// the middle of its data (past the first piece the scan reads) is a CRC error naming it, so
/// the streamed CRC covers every byte, not only the first piece.
#[test]
fn a_large_attachment_is_streamed_through_its_crc() {
    use freefloat::output::mcap::scan::MAX_KEPT_ATTACHMENT;
    let n = MAX_KEPT_ATTACHMENT as usize + (4 << 20);
    let mut rng = Rng::new(18);
    let data: Vec<u8> = (0..n).map(|_| (rng.uniform() * 256.0) as u8).collect();
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    for m in mcap::MessageStream::new(&short().bytes).unwrap() {
        w.write(&m.unwrap()).unwrap();
    }
    w.attach(&mcap::Attachment {
        log_time: 0,
        create_time: 0,
        name: "big.bin".into(),
        media_type: "application/octet-stream".into(),
        data: std::borrow::Cow::Borrowed(&data),
    })
    .unwrap();
    w.finish().unwrap();
    let mut bytes = w.into_inner().into_inner();
    let dir = scratch("large_attachment");
    let path = dir.join("att.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let ins = log::inspect(&path).expect("the intact log reads");
    let att = ins
        .attachments
        .iter()
        .find(|a| a.name == "big.bin")
        .unwrap();
    assert_eq!(att.size, n as u64);

    let at = bytes
        .windows(64)
        .position(|w| w == &data[n / 2..n / 2 + 64])
        .expect("the attachment's data are stored as they are");
    bytes[at] ^= 0x10;
    std::fs::write(&path, &bytes).unwrap();
    match damage(log::inspect(&path)) {
        Damage::Crc { what, .. } => assert!(what.contains("attachment 'big.bin'"), "{what}"),
        other => panic!("expected the attachment's CRC error, got {other}"),
    }
    std::fs::remove_dir_all(&dir).ok();
}
