//! A checked reading of a whole log, record by record: what `inspect` and the CSV export stand
//! on. Nothing of a file is believed before it is checked.
//!
//! - **Framing** is read here, not by the `mcap` crate: every record's opcode and length are
//!   checked against the bytes left in the file (or in the chunk) before its body is touched,
//!   and every field of a body against the bytes left in the body. Record bodies are parsed
//!   into the crate's record types ([`mcap::records`]) by this module, so no length from the
//!   file reaches an allocation or a slice unchecked. Only freefloat's records are accepted:
//!   an opcode the specification does not define is damage, not an extension.
//! - **CRCs**: every chunk's (of its uncompressed records), every attachment's, the data
//!   section's and the summary section's, when the file stores one (0 means "not computed").
//!   A chunk's records are used only after its CRC has matched, so no number ever comes from
//!   a corrupted chunk.
//! - **Decompression** is bounded before it starts: a chunk must declare at most
//!   [`MAX_CHUNK_UNCOMPRESSED`] bytes, it is decompressed into exactly what it declares (the
//!   `mcap` crate's zstd reader, fed one chunk whose header has been checked here), and the
//!   declared sizes of all chunks of a file together may not exceed [`decompression_budget`].
//!   Decompression time is linear in the bytes produced, so this bounds time as well as memory.
//! - **The summary** (statistics, chunk, attachment and metadata indexes, summary offsets,
//!   the footer's offsets) is checked against what the scan of the data section found: a count
//!   that disagrees, or an offset that does not point at the start of a record of the right
//!   kind with the right length and fields, is damage. Indexes are never followed, only
//!   compared, so a forged offset cannot make anything read out of bounds.
//! - **A file cut short** (what a killed writer leaves: a prefix of a log) is not an error:
//!   the scan keeps every complete record before the cut and reports a [`Truncation`] saying
//!   where the file ends and what was lost. A file whose last bytes are the end magic was not
//!   cut short, so a record that runs past its end is damage there.

use super::LogError;
use mcap::records::{
    op, AttachmentHeader, AttachmentIndex, ChunkHeader, ChunkIndex, Footer, MessageHeader,
    MessageIndexEntry, Metadata, MetadataIndex, Statistics, SummaryOffset,
};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{Channel, McapError, Schema, MAGIC};
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

/// The largest uncompressed size a chunk may declare \[bytes\] (32 MiB). The writer closes a
/// chunk once it holds 1 MiB (`McapWriteOptions::DEFAULT_CHUNK_SIZE`) plus at most one
/// message of a few kilobytes, so this leaves a margin of 32 for other chunk sizes, while
/// capping what one chunk can make the reader allocate. A larger declaration is refused
/// before anything is decompressed.
pub const MAX_CHUNK_UNCOMPRESSED: u64 = 32 << 20;

/// How many bytes of decompressed chunk data a file may produce per byte of its size. zstd
/// shrinks freefloat's logs about threefold (the 15 s R-O-R log of three plants holds 10.2 MB
/// of chunk records in 3.8 MB); 100 leaves a margin of over 30 on that, and stops a small file
/// from expanding without bound.
pub const DECOMPRESSION_RATIO: u64 = 100;

/// The decompression budget of even the smallest file \[bytes\] (64 MiB): two of the largest
/// chunks [`MAX_CHUNK_UNCOMPRESSED`] allows.
pub const DECOMPRESSION_FLOOR: u64 = 2 * MAX_CHUNK_UNCOMPRESSED;

/// The most decompressed bytes the scan of a file of `file_size` bytes produces:
/// `max(DECOMPRESSION_FLOOR, DECOMPRESSION_RATIO * file_size)`.
pub fn decompression_budget(file_size: u64) -> u64 {
    DECOMPRESSION_FLOOR.max(file_size.saturating_mul(DECOMPRESSION_RATIO))
}

/// Opcode + record length in front of every record \[bytes\].
const PREFIX: usize = 9;

/// Where in a file something is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// At this byte of the file.
    File(u64),
    /// At byte `offset` of the uncompressed records of the chunk record at file byte `chunk`.
    Chunk {
        /// File offset of the chunk record.
        chunk: u64,
        /// Offset in its uncompressed records.
        offset: u64,
    },
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File(o) => write!(f, "byte {o}"),
            Location::Chunk { chunk, offset } => write!(
                f,
                "byte {offset} of the uncompressed records of the chunk at byte {chunk}"
            ),
        }
    }
}

/// What is wrong with a damaged log, and where.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Damage {
    /// Not an MCAP file: empty, too short, or without the magic bytes.
    #[error("not an MCAP file: {0}")]
    NotMcap(String),
    /// A record is malformed (a field that does not fit, a bad string, a length past the end),
    /// of a kind that does not belong where it is, or inconsistent with earlier records.
    #[error("{record} record at {at}: {problem}")]
    Record {
        /// The kind of record (`chunk`, `message`, ...).
        record: &'static str,
        /// Where it starts.
        at: Location,
        /// What is wrong.
        problem: String,
    },
    /// A stored CRC-32 does not match the bytes it covers.
    #[error(
        "{what}: CRC-32 mismatch: the file stores {expected:#010x}, the bytes give {found:#010x}"
    )]
    Crc {
        /// What the CRC covers.
        what: String,
        /// The CRC stored in the file.
        expected: u32,
        /// The CRC of the bytes.
        found: u32,
    },
    /// A chunk is refused before decompression, or fails to decompress.
    #[error("chunk record at byte {offset}: {problem}")]
    Chunk {
        /// File offset of the chunk record.
        offset: u64,
        /// What is wrong.
        problem: String,
    },
    /// A summary record disagrees with the data it describes or indexes.
    #[error("summary: {record} record at byte {offset}: {problem}")]
    Summary {
        /// The kind of summary record (`statistics`, `chunk index`, ...), or `footer`.
        record: &'static str,
        /// Where it starts.
        offset: u64,
        /// What is wrong.
        problem: String,
    },
}

/// The record a file cut short ends in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CutRecord {
    /// Its kind (`chunk`, `message index`, ...).
    pub record: &'static str,
    /// File offset where it starts.
    pub offset: u64,
    /// Its declared length without the 9-byte opcode and length (`None` when the file ends
    /// inside those 9 bytes).
    pub length: Option<u64>,
}

/// How a log cut short ends, and what of it was lost.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Truncation {
    /// The file's size \[bytes\]: where it ends.
    pub file_size: u64,
    /// The end of the last complete record read \[bytes\]; nothing after it was read.
    pub read_up_to: u64,
    /// The record the file ends in (`None` when it ends between two records).
    pub cut: Option<CutRecord>,
    /// Whether the data section was complete (every message read), only the summary lost.
    pub data_complete: bool,
    /// Whether the summary section was complete and checked (only the end magic is missing).
    pub summary_complete: bool,
    /// Log time \[ns\] of the first message of the chunk cut short, when its header survives.
    pub lost_from_ns: Option<u64>,
}

impl fmt::Display for Truncation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "incomplete file: it ends at byte {}", self.file_size)?;
        match &self.cut {
            None if self.summary_complete => write!(
                f,
                ", {} bytes into the 8 of the end magic",
                self.file_size - self.read_up_to
            )?,
            Some(CutRecord {
                record,
                offset,
                length: Some(len),
            }) => write!(
                f,
                " inside a {record} record that starts at byte {offset} and declares {} bytes \
                 ({} present)",
                // In u128: a forged length of 2^64-1 plus the prefix does not wrap.
                u128::from(*len) + PREFIX as u128,
                self.file_size.saturating_sub(*offset)
            )?,
            Some(CutRecord { record, offset, .. }) => write!(
                f,
                " inside the opcode and length of a {record} record that starts at byte {offset}"
            )?,
            None => write!(f, " after a complete record")?,
        }
        write!(
            f,
            "; read the complete records up to byte {}; lost: ",
            self.read_up_to
        )?;
        if self.summary_complete {
            write!(f, "only the end magic (the summary was read and checked)")
        } else if self.data_complete {
            write!(
                f,
                "the summary section (every message was read; the counts are the scan's)"
            )
        } else {
            match (&self.cut, self.lost_from_ns) {
                (Some(c), Some(t)) if c.record == "chunk" => write!(
                    f,
                    "the messages of that chunk (from log time {:.6} s on) and everything after \
                     it, including the summary section",
                    t as f64 * 1e-9
                ),
                (Some(_), _) => write!(
                    f,
                    "that record and everything after it, including the summary section"
                ),
                (None, _) => write!(f, "the data end record and the summary section"),
            }
        }
    }
}

/// Work done by a scan, counted as it goes (so that it can be read after an error too).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ScanStats {
    /// Records framed, in the file and inside chunks.
    pub records: u64,
    /// Chunks handed to the decompressor.
    pub chunks_decompressed: u64,
    /// Bytes the decompressor was allowed to produce (the declared uncompressed sizes of the
    /// chunks handed to it) \[bytes\].
    pub decompressed_bytes: u64,
}

/// A channel found by a scan and its message count.
#[derive(Debug, Clone)]
pub struct ScannedChannel {
    /// The channel, linked to its schema.
    pub channel: Arc<Channel<'static>>,
    /// Messages on it.
    pub message_count: u64,
}

/// An attachment found by a scan.
#[derive(Debug, Clone)]
pub struct ScannedAttachment {
    /// File offset of its record.
    pub offset: u64,
    /// Its header (name, media type, times).
    pub header: AttachmentHeader,
    /// Where its data lie in the file.
    pub data: Range<usize>,
}

/// What a scan found in a log: everything it reports has been checked.
#[derive(Debug, Clone)]
pub struct Scan {
    /// The file's size \[bytes\].
    pub file_size: u64,
    /// The header's profile and library.
    pub profile: String,
    /// The library that wrote the file.
    pub library: String,
    /// Channels by ID.
    pub channels: BTreeMap<u16, ScannedChannel>,
    /// Schemas.
    pub schema_count: usize,
    /// Messages.
    pub message_count: u64,
    /// Log time of the earliest and the latest message \[ns\].
    pub log_time: Option<(u64, u64)>,
    /// Chunks.
    pub chunk_count: u64,
    /// Metadata records, in file order.
    pub metadata: Vec<Metadata>,
    /// Attachments, in file order.
    pub attachments: Vec<ScannedAttachment>,
    /// Whether the file has a summary section, read and checked against the data.
    pub has_summary: bool,
    /// How the file ends early, if it does.
    pub truncation: Option<Truncation>,
}

/// Called with every message, in file order, once the record (and its chunk's CRC) checked.
pub type Visitor<'v> =
    dyn FnMut(&Arc<Channel<'static>>, &MessageHeader, &[u8]) -> Result<(), LogError> + 'v;

/// Scans the log `buf` (the bytes of the file `path`, named in errors) record by record, checks
/// it (see the [module documentation](self)), and calls `visit` with every message. `stats`
/// counts the work done, also when the scan fails.
pub fn scan(
    path: &Path,
    buf: &[u8],
    visit: &mut Visitor<'_>,
    stats: &mut ScanStats,
) -> Result<Scan, LogError> {
    Scanner::new(path, buf, visit, stats).run()
}

/// Name of a record kind, for messages.
pub fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}

/// Opcodes of the data section (after the header).
const DATA_OPCODES: [u8; 8] = [
    op::SCHEMA,
    op::CHANNEL,
    op::MESSAGE,
    op::CHUNK,
    op::MESSAGE_INDEX,
    op::ATTACHMENT,
    op::METADATA,
    op::DATA_END,
];

/// Opcodes of the summary and summary offset sections, and the footer that ends them.
const SUMMARY_OPCODES: [u8; 8] = [
    op::SCHEMA,
    op::CHANNEL,
    op::CHUNK_INDEX,
    op::ATTACHMENT_INDEX,
    op::METADATA_INDEX,
    op::STATISTICS,
    op::SUMMARY_OFFSET,
    op::FOOTER,
];

/// CRC-32 (IEEE 802.3, reflected, the MCAP specification's), slice-by-8.
pub mod crc {
    const fn tables() -> [[u32; 256]; 8] {
        let mut t = [[0u32; 256]; 8];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[0][i] = c;
            i += 1;
        }
        let mut i = 0;
        while i < 256 {
            let mut s = 1;
            while s < 8 {
                t[s][i] = (t[s - 1][i] >> 8) ^ t[0][(t[s - 1][i] & 0xff) as usize];
                s += 1;
            }
            i += 1;
        }
        t
    }

    static T: [[u32; 256]; 8] = tables();

    /// The CRC-32 of `data`.
    pub fn crc32(data: &[u8]) -> u32 {
        let mut crc = !0u32;
        let mut words = data.chunks_exact(8);
        for w in &mut words {
            let lo = u32::from_le_bytes([w[0], w[1], w[2], w[3]]) ^ crc;
            let hi = u32::from_le_bytes([w[4], w[5], w[6], w[7]]);
            crc = T[7][(lo & 0xff) as usize]
                ^ T[6][((lo >> 8) & 0xff) as usize]
                ^ T[5][((lo >> 16) & 0xff) as usize]
                ^ T[4][(lo >> 24) as usize]
                ^ T[3][(hi & 0xff) as usize]
                ^ T[2][((hi >> 8) & 0xff) as usize]
                ^ T[1][((hi >> 16) & 0xff) as usize]
                ^ T[0][(hi >> 24) as usize];
        }
        for &b in words.remainder() {
            crc = T[0][((crc ^ b as u32) & 0xff) as usize] ^ (crc >> 8);
        }
        !crc
    }
}

/// The fields of one record body, read front to back, each checked against what is left.
struct Fields<'a> {
    body: &'a [u8],
    pos: usize,
}

impl<'a> Fields<'a> {
    fn new(body: &'a [u8]) -> Self {
        Self { body, pos: 0 }
    }

    fn left(&self) -> usize {
        self.body.len() - self.pos
    }

    fn bytes(&mut self, n: u64, field: &str) -> Result<&'a [u8], String> {
        let left = self.left();
        if n > left as u64 {
            return Err(format!(
                "field '{field}' needs {n} bytes, only {left} are left in the record"
            ));
        }
        let s = &self.body[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, field: &str) -> Result<[u8; N], String> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.bytes(N as u64, field)?);
        Ok(a)
    }

    fn u8(&mut self, field: &str) -> Result<u8, String> {
        Ok(self.array::<1>(field)?[0])
    }

    fn u16(&mut self, field: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.array(field)?))
    }

    fn u32(&mut self, field: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array(field)?))
    }

    fn u64(&mut self, field: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array(field)?))
    }

    /// A `uint32` length and that many bytes.
    fn bytes32(&mut self, field: &str) -> Result<&'a [u8], String> {
        let n = self.u32(field)?;
        self.bytes(n as u64, field)
    }

    /// A `uint32` length and that many bytes of UTF-8.
    fn string(&mut self, field: &str) -> Result<String, String> {
        let b = self.bytes32(field)?;
        std::str::from_utf8(b)
            .map(str::to_string)
            .map_err(|e| format!("field '{field}' is not UTF-8: {e}"))
    }

    /// A `uint32` byte length and that many bytes of string pairs.
    fn string_map(&mut self, field: &str) -> Result<BTreeMap<String, String>, String> {
        let mut inner = Fields::new(self.bytes32(field)?);
        let mut map = BTreeMap::new();
        while inner.left() > 0 {
            let k = inner.string(field)?;
            let v = inner.string(field)?;
            if map.contains_key(&k) {
                return Err(format!("field '{field}' repeats the key '{k}'"));
            }
            map.insert(k, v);
        }
        Ok(map)
    }

    /// A `uint32` byte length and that many bytes of (`uint16`, `uint64`) pairs.
    fn id_map(&mut self, field: &str) -> Result<BTreeMap<u16, u64>, String> {
        let b = self.bytes32(field)?;
        if b.len() % 10 != 0 {
            return Err(format!(
                "field '{field}' has {} bytes, not a whole number of 10-byte entries",
                b.len()
            ));
        }
        let mut map = BTreeMap::new();
        for e in b.chunks_exact(10) {
            let k = u16::from_le_bytes([e[0], e[1]]);
            let mut v = [0u8; 8];
            v.copy_from_slice(&e[2..]);
            if map.insert(k, u64::from_le_bytes(v)).is_some() {
                return Err(format!("field '{field}' repeats the key {k}"));
            }
        }
        Ok(map)
    }

    /// Everything left.
    fn rest(&mut self) -> &'a [u8] {
        let s = &self.body[self.pos..];
        self.pos = self.body.len();
        s
    }

    /// Fails unless every byte was read.
    fn end(&self) -> Result<(), String> {
        match self.left() {
            0 => Ok(()),
            n => Err(format!("{n} bytes left over after the last field")),
        }
    }
}

/// Parsed record bodies (the crate's types where it has one).
fn parse_chunk_header(f: &mut Fields<'_>) -> Result<ChunkHeader, String> {
    Ok(ChunkHeader {
        message_start_time: f.u64("message_start_time")?,
        message_end_time: f.u64("message_end_time")?,
        uncompressed_size: f.u64("uncompressed_size")?,
        uncompressed_crc: f.u32("uncompressed_crc")?,
        compression: f.string("compression")?,
        compressed_size: f.u64("compressed_size")?,
    })
}

fn parse_message_header(f: &mut Fields<'_>) -> Result<MessageHeader, String> {
    Ok(MessageHeader {
        channel_id: f.u16("channel_id")?,
        sequence: f.u32("sequence")?,
        log_time: f.u64("log_time")?,
        publish_time: f.u64("publish_time")?,
    })
}

fn parse_footer(body: &[u8]) -> Result<Footer, String> {
    let mut f = Fields::new(body);
    let footer = Footer {
        summary_start: f.u64("summary_start")?,
        summary_offset_start: f.u64("summary_offset_start")?,
        summary_crc: f.u32("summary_crc")?,
    };
    f.end()?;
    Ok(footer)
}

/// One framed record.
enum Frame<'a> {
    /// A complete record: opcode, body, end offset.
    Record {
        opcode: u8,
        body: &'a [u8],
        end: usize,
    },
    /// The bytes end exactly here.
    End,
    /// The bytes end inside a record: its opcode (if any byte of it is there) and declared
    /// length (if its 9-byte prefix is there).
    Cut { opcode: u8, length: Option<u64> },
}

/// Frames the record at `pos` of `bytes`.
fn frame(bytes: &[u8], pos: usize) -> Frame<'_> {
    let rest = &bytes[pos..];
    if rest.is_empty() {
        return Frame::End;
    }
    let opcode = rest[0];
    if rest.len() < PREFIX {
        return Frame::Cut {
            opcode,
            length: None,
        };
    }
    let mut l = [0u8; 8];
    l.copy_from_slice(&rest[1..PREFIX]);
    let len = u64::from_le_bytes(l);
    if len > (rest.len() - PREFIX) as u64 {
        return Frame::Cut {
            opcode,
            length: Some(len),
        };
    }
    let end = pos + PREFIX + len as usize;
    Frame::Record {
        opcode,
        body: &bytes[pos + PREFIX..end],
        end,
    }
}

/// Whether `buf` ends as only a complete MCAP file does: with the end magic. A writer that
/// is killed leaves a prefix of the file, which ends with these 8 bytes only if it is whole.
fn ends_like_a_complete_file(buf: &[u8]) -> bool {
    buf.len() >= 2 * MAGIC.len() && buf.ends_with(MAGIC)
}

/// A chunk read in the data section, for the summary's checks.
struct ChunkSeen {
    offset: u64,
    length: u64,
    header: ChunkHeader,
    /// Message index records after it: channel -> file offset.
    message_indexes: BTreeMap<u16, u64>,
    /// Their total length, prefixes included \[bytes\].
    message_index_length: u64,
}

/// The messages of the chunk read last: uncompressed offset, log time, channel.
#[derive(Default)]
struct OpenChunk {
    index: usize,
    messages: Vec<(u64, u64, u16)>,
    counts: BTreeMap<u16, u64>,
}

/// A top-level record that an index may point at.
struct Indexed<T> {
    offset: u64,
    length: u64,
    record: T,
}

struct Scanner<'a, 'v, 'f> {
    path: &'a Path,
    buf: &'a [u8],
    visit: &'v mut Visitor<'f>,
    stats: &'v mut ScanStats,
    budget: u64,
    schemas: HashMap<u16, Arc<Schema<'static>>>,
    channels: HashMap<u16, ScannedChannel>,
    message_count: u64,
    log_time: Option<(u64, u64)>,
    chunks: Vec<ChunkSeen>,
    open_chunk: Option<OpenChunk>,
    /// Messages of the chunk being read: its log time bounds.
    chunk_times: Option<(u64, u64)>,
    attachments: Vec<Indexed<ScannedAttachment>>,
    metadata: Vec<Indexed<Metadata>>,
    /// The zstd chunk reader, kept from chunk to chunk.
    zstd: Option<LinearReader>,
}

type Res<T> = Result<T, LogError>;

impl<'a, 'v, 'f> Scanner<'a, 'v, 'f> {
    fn new(
        path: &'a Path,
        buf: &'a [u8],
        visit: &'v mut Visitor<'f>,
        stats: &'v mut ScanStats,
    ) -> Self {
        Self {
            path,
            buf,
            visit,
            stats,
            budget: decompression_budget(buf.len() as u64),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            message_count: 0,
            log_time: None,
            chunks: Vec::new(),
            open_chunk: None,
            chunk_times: None,
            attachments: Vec::new(),
            metadata: Vec::new(),
            zstd: None,
        }
    }

    fn damage(&self, damage: Damage) -> LogError {
        LogError::Damaged {
            path: self.path.to_path_buf(),
            damage,
        }
    }

    fn bad_record(&self, opcode: u8, at: Location, problem: String) -> LogError {
        self.damage(Damage::Record {
            record: record_name(opcode),
            at,
            problem,
        })
    }

    fn refuse(&self, offset: u64, problem: String) -> LogError {
        self.damage(Damage::Chunk { offset, problem })
    }

    fn bad_summary(&self, record: &'static str, offset: u64, problem: String) -> LogError {
        self.damage(Damage::Summary {
            record,
            offset,
            problem,
        })
    }

    fn run(mut self) -> Res<Scan> {
        let buf = self.buf;
        let size = buf.len() as u64;
        if buf.is_empty() {
            return Err(self.damage(Damage::NotMcap("the file is empty (0 bytes)".into())));
        }
        if !buf.starts_with(MAGIC) {
            let head = &buf[..buf.len().min(MAGIC.len())];
            return Err(self.damage(Damage::NotMcap(if MAGIC.starts_with(head) {
                format!("the file ends after {size} bytes, inside the MCAP magic")
            } else {
                format!(
                    "it does not start with the MCAP magic {} (it starts with {})",
                    hex(MAGIC),
                    hex(head)
                )
            })));
        }
        // A file that ends as a complete one does was not cut short: a record running past
        // its end is damage, not truncation.
        let complete = ends_like_a_complete_file(buf);
        let mut pos = MAGIC.len();
        let (profile, library) = match frame(buf, pos) {
            Frame::Record {
                opcode: op::HEADER,
                body,
                end,
            } => {
                let mut f = Fields::new(body);
                let header = (|| -> Result<_, String> {
                    let p = f.string("profile")?;
                    let l = f.string("library")?;
                    f.end()?;
                    Ok((p, l))
                })()
                .map_err(|e| self.bad_record(op::HEADER, Location::File(pos as u64), e))?;
                pos = end;
                header
            }
            Frame::Record { opcode, .. } => {
                return Err(self.bad_record(
                    opcode,
                    Location::File(pos as u64),
                    "the first record of a file must be a header".into(),
                ))
            }
            Frame::End | Frame::Cut { .. } => {
                return Err(self.damage(Damage::NotMcap(format!(
                    "the file ends after {size} bytes, before the end of its header record: \
                     there is nothing to read"
                ))))
            }
        };
        self.stats.records += 1;

        // The data section.
        let data_end = loop {
            let start = pos as u64;
            match frame(buf, pos) {
                Frame::Record { opcode, body, end } => {
                    self.stats.records += 1;
                    if opcode != op::MESSAGE_INDEX {
                        self.close_chunk()?;
                    }
                    let len = (end - pos) as u64;
                    match opcode {
                        op::SCHEMA => self.schema(Location::File(start), body)?,
                        op::CHANNEL => self.channel(Location::File(start), body)?,
                        op::MESSAGE => self.message(Location::File(start), body, None)?,
                        op::CHUNK => self.chunk(start, len, body)?,
                        op::MESSAGE_INDEX => self.message_index(start, len, body)?,
                        op::ATTACHMENT => self.attachment(start, len, body)?,
                        op::METADATA => self.metadata(start, len, body)?,
                        op::DATA_END => {
                            let mut f = Fields::new(body);
                            let crc = f
                                .u32("data_section_crc")
                                .and_then(|c| f.end().map(|_| c))
                                .map_err(|e| self.bad_record(opcode, Location::File(start), e))?;
                            if crc != 0 {
                                let found = crc::crc32(&buf[..pos]);
                                if found != crc {
                                    return Err(self.damage(Damage::Crc {
                                        what: format!(
                                            "data section (bytes 0..{pos}, checked by the data \
                                             end record at byte {pos})"
                                        ),
                                        expected: crc,
                                        found,
                                    }));
                                }
                            }
                            pos = end;
                            break pos;
                        }
                        _ => {
                            return Err(self.bad_record(
                                opcode,
                                Location::File(start),
                                format!("opcode {opcode:#04x} does not belong in the data section"),
                            ))
                        }
                    }
                    pos = end;
                }
                Frame::End if !complete => {
                    return Ok(self.truncated(pos, None, false, false, profile, library))
                }
                Frame::Cut { opcode, length } if !complete && DATA_OPCODES.contains(&opcode) => {
                    let lost_from_ns = self.cut_chunk_start(pos, opcode, length)?;
                    let mut t = self.truncated(
                        pos,
                        Some(CutRecord {
                            record: record_name(opcode),
                            offset: start,
                            length,
                        }),
                        false,
                        false,
                        profile,
                        library,
                    );
                    if let Some(tr) = t.truncation.as_mut() {
                        tr.lost_from_ns = lost_from_ns;
                    }
                    return Ok(t);
                }
                other => return Err(self.overrun(pos, other, "data", &DATA_OPCODES)),
            }
        };

        // The summary and summary offset sections, then the footer.
        let summary_start = data_end;
        let mut summary: Vec<(u8, u64, u64)> = Vec::new();
        let mut offsets_start: Option<usize> = None;
        let mut parsed = ParsedSummary::default();
        let (footer_start, footer) = loop {
            let start = pos as u64;
            match frame(buf, pos) {
                Frame::Record {
                    opcode: op::FOOTER,
                    body,
                    end,
                } => {
                    self.stats.records += 1;
                    let footer = parse_footer(body)
                        .map_err(|e| self.bad_record(op::FOOTER, Location::File(start), e))?;
                    let fs = pos;
                    pos = end;
                    break (fs, footer);
                }
                Frame::Record { opcode, body, end } if SUMMARY_OPCODES.contains(&opcode) => {
                    self.stats.records += 1;
                    if offsets_start.is_some() && opcode != op::SUMMARY_OFFSET {
                        return Err(self.bad_record(
                            opcode,
                            Location::File(start),
                            "comes after the summary offset section began".into(),
                        ));
                    }
                    if opcode == op::SUMMARY_OFFSET && offsets_start.is_none() {
                        offsets_start = Some(pos);
                    }
                    let len = (end - pos) as u64;
                    parsed
                        .add(opcode, start, body)
                        .map_err(|e| self.bad_record(opcode, Location::File(start), e))?;
                    summary.push((opcode, start, len));
                    pos = end;
                }
                Frame::Record { opcode, .. } => {
                    return Err(self.bad_record(
                        opcode,
                        Location::File(start),
                        format!("opcode {opcode:#04x} does not belong in the summary section"),
                    ))
                }
                Frame::End if !complete => {
                    return Ok(self.truncated(pos, None, true, false, profile, library))
                }
                Frame::Cut { opcode, length } if !complete && SUMMARY_OPCODES.contains(&opcode) => {
                    let cut = CutRecord {
                        record: record_name(opcode),
                        offset: start,
                        length,
                    };
                    return Ok(self.truncated(pos, Some(cut), true, false, profile, library));
                }
                other => return Err(self.overrun(pos, other, "summary", &SUMMARY_OPCODES)),
            }
        };

        // The end magic.
        let tail = &buf[pos..];
        let magic_missing = if tail == MAGIC {
            false
        } else if tail.len() < MAGIC.len() && MAGIC.starts_with(tail) {
            true
        } else {
            return Err(self.bad_record(
                op::FOOTER,
                Location::File(footer_start as u64),
                if tail.len() > MAGIC.len() && tail.starts_with(MAGIC) {
                    format!("{} bytes follow the end magic", tail.len() - MAGIC.len())
                } else {
                    format!(
                        "is followed by {} instead of the end magic {}",
                        hex(&tail[..tail.len().min(MAGIC.len())]),
                        hex(MAGIC)
                    )
                },
            ));
        };

        // The footer's offsets and CRC.
        let records_end = offsets_start.unwrap_or(footer_start);
        let has_summary = records_end > summary_start;
        let want_start = if has_summary { summary_start as u64 } else { 0 };
        let want_offsets = offsets_start.map_or(0, |o| o as u64);
        let fo = footer_start as u64;
        if footer.summary_start != want_start {
            return Err(self.bad_summary(
                "footer",
                fo,
                format!(
                    "summary_start is {}, but the summary section {}",
                    footer.summary_start,
                    if has_summary {
                        format!("starts at byte {summary_start}")
                    } else {
                        "is empty (0 expected)".to_string()
                    }
                ),
            ));
        }
        if footer.summary_offset_start != want_offsets {
            return Err(self.bad_summary(
                "footer",
                fo,
                format!(
                    "summary_offset_start is {}, but the summary offset section {}",
                    footer.summary_offset_start,
                    match offsets_start {
                        Some(o) => format!("starts at byte {o}"),
                        None => "is empty (0 expected)".to_string(),
                    }
                ),
            ));
        }
        if footer.summary_crc != 0 {
            let covered = &buf[summary_start..footer_start + PREFIX + 16];
            let found = crc::crc32(covered);
            if found != footer.summary_crc {
                return Err(self.damage(Damage::Crc {
                    what: format!(
                        "summary section (bytes {summary_start}..{}, checked by the footer at \
                         byte {footer_start})",
                        footer_start + PREFIX + 16
                    ),
                    expected: footer.summary_crc,
                    found,
                }));
            }
        }
        self.check_summary(&parsed, &summary)?;

        let mut scan = self.finish(has_summary, profile, library);
        if magic_missing {
            scan.truncation = Some(Truncation {
                file_size: size,
                read_up_to: pos as u64,
                cut: None,
                data_complete: true,
                summary_complete: true,
                lost_from_ns: None,
            });
        }
        Ok(scan)
    }

    /// The error for a record that runs past the end of a file that is not cut short, or that
    /// is of a kind (`valid` lists the kinds) that cannot be where it is.
    fn overrun(&self, pos: usize, frame: Frame<'_>, section: &str, valid: &[u8]) -> LogError {
        let at = Location::File(pos as u64);
        let left = self.buf.len() - pos;
        match frame {
            Frame::End => self.damage(Damage::Record {
                record: if section == "data" { "data end" } else { "footer" },
                at,
                problem: format!(
                    "missing: the {section} section runs to the end of the file, which ends                      with the end magic (it is not cut short)"
                ),
            }),
            Frame::Cut { opcode, .. } if !valid.contains(&opcode) => self.bad_record(
                opcode,
                at,
                format!(
                    "opcode {opcode:#04x} does not belong in the {section} section ({left} bytes \
                     left in the file)"
                ),
            ),
            Frame::Cut { opcode, length } => self.bad_record(
                opcode,
                at,
                match length {
                    Some(l) => format!(
                        "declares {l} bytes, but only {} are left before the end of the file, \
                         which ends with the end magic (it is not cut short)",
                        left - PREFIX
                    ),
                    None => format!("only {left} bytes are left for its opcode and length"),
                },
            ),
            Frame::Record { opcode, .. } => self.bad_record(
                opcode,
                at,
                format!("opcode {opcode:#04x} does not belong in the {section} section"),
            ),
        }
    }

    /// For a file cut inside a chunk: checks what survives of the chunk's header (a header
    /// that contradicts itself is damage, not a cut) and returns its first log time.
    fn cut_chunk_start(&self, pos: usize, opcode: u8, length: Option<u64>) -> Res<Option<u64>> {
        let (op::CHUNK, Some(len)) = (opcode, length) else {
            return Ok(None);
        };
        let mut f = Fields::new(&self.buf[pos + PREFIX..]);
        let Ok(h) = parse_chunk_header(&mut f) else {
            return Ok(None); // the cut falls inside the header
        };
        let header_len = f.pos as u64;
        let problem = if header_len.checked_add(h.compressed_size) != Some(len) {
            Some(format!(
                "its header declares {} compressed bytes, which with the {header_len}-byte \
                 header do not make the record's {len} bytes",
                h.compressed_size
            ))
        } else if h.uncompressed_size > MAX_CHUNK_UNCOMPRESSED {
            Some(format!(
                "declares {} uncompressed bytes, more than the {MAX_CHUNK_UNCOMPRESSED} a chunk \
                 may hold",
                h.uncompressed_size
            ))
        } else if !matches!(h.compression.as_str(), "" | "zstd") {
            Some(format!("unsupported compression '{}'", h.compression))
        } else {
            None
        };
        match problem {
            Some(p) => Err(self.damage(Damage::Chunk {
                offset: pos as u64,
                problem: format!("the file ends inside this chunk, and {p}"),
            })),
            None => Ok(Some(h.message_start_time)),
        }
    }

    fn truncated(
        self,
        pos: usize,
        cut: Option<CutRecord>,
        data_complete: bool,
        summary_complete: bool,
        profile: String,
        library: String,
    ) -> Scan {
        let size = self.buf.len() as u64;
        let mut scan = self.finish(false, profile, library);
        scan.truncation = Some(Truncation {
            file_size: size,
            read_up_to: pos as u64,
            cut,
            data_complete,
            summary_complete,
            lost_from_ns: None,
        });
        scan
    }

    fn finish(self, has_summary: bool, profile: String, library: String) -> Scan {
        Scan {
            file_size: self.buf.len() as u64,
            profile,
            library,
            channels: self.channels.into_iter().collect(),
            schema_count: self.schemas.len(),
            message_count: self.message_count,
            log_time: self.log_time,
            chunk_count: self.chunks.len() as u64,
            metadata: self.metadata.into_iter().map(|m| m.record).collect(),
            attachments: self.attachments.into_iter().map(|a| a.record).collect(),
            has_summary,
            truncation: None,
        }
    }

    fn schema(&mut self, at: Location, body: &[u8]) -> Res<()> {
        let mut f = Fields::new(body);
        let (id, name, encoding, data) = (|| -> Result<_, String> {
            let id = f.u16("id")?;
            let name = f.string("name")?;
            let encoding = f.string("encoding")?;
            let data = f.bytes32("data")?;
            f.end()?;
            if id == 0 {
                return Err("schema ID 0 is reserved for \"no schema\"".to_string());
            }
            Ok((id, name, encoding, data))
        })()
        .map_err(|e| self.bad_record(op::SCHEMA, at, e))?;
        match self.schemas.get(&id) {
            Some(s) => {
                if s.name != name || s.encoding != encoding || s.data.as_ref() != data {
                    return Err(self.bad_record(
                        op::SCHEMA,
                        at,
                        format!("redefines schema {id} ('{}') differently", s.name),
                    ));
                }
            }
            None => {
                self.schemas.insert(
                    id,
                    Arc::new(Schema {
                        id,
                        name,
                        encoding,
                        data: Cow::Owned(data.to_vec()),
                    }),
                );
            }
        }
        Ok(())
    }

    fn channel(&mut self, at: Location, body: &[u8]) -> Res<()> {
        let mut f = Fields::new(body);
        let (id, schema_id, topic, message_encoding, metadata) = (|| -> Result<_, String> {
            let id = f.u16("id")?;
            let schema_id = f.u16("schema_id")?;
            let topic = f.string("topic")?;
            let enc = f.string("message_encoding")?;
            let md = f.string_map("metadata")?;
            f.end()?;
            Ok((id, schema_id, topic, enc, md))
        })()
        .map_err(|e| self.bad_record(op::CHANNEL, at, e))?;
        let schema = match schema_id {
            0 => None,
            s => Some(self.schemas.get(&s).cloned().ok_or_else(|| {
                self.bad_record(
                    op::CHANNEL,
                    at,
                    format!(
                        "channel {id} ('{topic}') uses schema {s}, which is not defined before it"
                    ),
                )
            })?),
        };
        match self.channels.get(&id) {
            Some(c) => {
                let c = &c.channel;
                if c.topic != topic
                    || c.schema.as_ref().map_or(0, |s| s.id) != schema_id
                    || c.message_encoding != message_encoding
                    || c.metadata != metadata
                {
                    return Err(self.bad_record(
                        op::CHANNEL,
                        at,
                        format!("redefines channel {id} ('{}') differently", c.topic),
                    ));
                }
            }
            None => {
                self.channels.insert(
                    id,
                    ScannedChannel {
                        channel: Arc::new(Channel {
                            id,
                            topic,
                            schema,
                            message_encoding,
                            metadata,
                        }),
                        message_count: 0,
                    },
                );
            }
        }
        Ok(())
    }

    /// A message; `chunk_offset` is its offset in the uncompressed records of its chunk.
    fn message(&mut self, at: Location, body: &[u8], chunk_offset: Option<u64>) -> Res<()> {
        let mut f = Fields::new(body);
        let h = parse_message_header(&mut f).map_err(|e| self.bad_record(op::MESSAGE, at, e))?;
        let data = f.rest();
        let Some(ch) = self.channels.get_mut(&h.channel_id) else {
            return Err(self.bad_record(
                op::MESSAGE,
                at,
                format!(
                    "refers to channel {}, which is not defined before it",
                    h.channel_id
                ),
            ));
        };
        ch.message_count += 1;
        let channel = ch.channel.clone();
        self.message_count += 1;
        let t = h.log_time;
        self.log_time = Some(self.log_time.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        if let Some(off) = chunk_offset {
            self.chunk_times = Some(
                self.chunk_times
                    .map_or((t, t), |(a, b)| (a.min(t), b.max(t))),
            );
            if let Some(open) = self.open_chunk.as_mut() {
                open.messages.push((off, t, h.channel_id));
                *open.counts.entry(h.channel_id).or_default() += 1;
            }
        }
        (self.visit)(&channel, &h, data)
    }

    /// A record inside a chunk.
    fn chunk_record(&mut self, chunk: u64, offset: u64, opcode: u8, body: &[u8]) -> Res<()> {
        self.stats.records += 1;
        let at = Location::Chunk { chunk, offset };
        match opcode {
            op::SCHEMA => self.schema(at, body),
            op::CHANNEL => self.channel(at, body),
            op::MESSAGE => self.message(at, body, Some(offset)),
            _ => Err(self.bad_record(
                opcode,
                at,
                format!(
                    "opcode {opcode:#04x}: a chunk holds only schema, channel and message records"
                ),
            )),
        }
    }

    fn chunk(&mut self, start: u64, length: u64, body: &[u8]) -> Res<()> {
        let at = Location::File(start);
        let mut f = Fields::new(body);
        let h = parse_chunk_header(&mut f).map_err(|e| self.bad_record(op::CHUNK, at, e))?;
        let records = f.rest();
        if records.len() as u64 != h.compressed_size {
            return Err(self.bad_record(
                op::CHUNK,
                at,
                format!(
                    "its header declares {} compressed bytes, the record holds {}",
                    h.compressed_size,
                    records.len()
                ),
            ));
        }
        if h.uncompressed_size > MAX_CHUNK_UNCOMPRESSED {
            return Err(self.refuse(
                start,
                format!(
                    "declares {} uncompressed bytes, more than the {MAX_CHUNK_UNCOMPRESSED} bytes \
                 (32 MiB) a chunk may hold: refused before decompressing",
                    h.uncompressed_size
                ),
            ));
        }
        self.open_chunk = Some(OpenChunk {
            index: self.chunks.len(),
            ..Default::default()
        });
        self.chunk_times = None;
        match h.compression.as_str() {
            "" => {
                if h.uncompressed_size != h.compressed_size {
                    return Err(self.refuse(
                        start,
                        format!(
                            "is not compressed, yet declares {} uncompressed bytes for {} stored",
                            h.uncompressed_size, h.compressed_size
                        ),
                    ));
                }
                if h.uncompressed_crc != 0 {
                    let found = crc::crc32(records);
                    if found != h.uncompressed_crc {
                        return Err(self.damage(Damage::Crc {
                            what: format!(
                                "chunk at byte {start} ({} uncompressed bytes)",
                                h.uncompressed_size
                            ),
                            expected: h.uncompressed_crc,
                            found,
                        }));
                    }
                }
                let mut pos = 0;
                loop {
                    match frame(records, pos) {
                        Frame::End => break,
                        Frame::Record { opcode, body, end } => {
                            self.chunk_record(start, pos as u64, opcode, body)?;
                            pos = end;
                        }
                        Frame::Cut { opcode, .. } => {
                            return Err(self.bad_record(
                                opcode,
                                Location::Chunk {
                                    chunk: start,
                                    offset: pos as u64,
                                },
                                "runs past the end of its chunk".into(),
                            ))
                        }
                    }
                }
            }
            "zstd" => {
                let total = self
                    .stats
                    .decompressed_bytes
                    .saturating_add(h.uncompressed_size);
                if total > self.budget {
                    return Err(self.refuse(
                        start,
                        format!(
                        "its {} uncompressed bytes would bring the file's decompressed total to \
                         {total} bytes, more than the {} bytes allowed for a file of {} bytes \
                         (max({DECOMPRESSION_FLOOR}, {DECOMPRESSION_RATIO} x its size)): refused \
                         before decompressing",
                        h.uncompressed_size,
                        self.budget,
                        self.buf.len()
                    ),
                    ));
                }
                self.stats.decompressed_bytes = total;
                self.stats.chunks_decompressed += 1;
                let buf = self.buf;
                let record = &buf[start as usize..(start + length) as usize];
                self.zstd_chunk(start, record, &h)?;
            }
            other => {
                return Err(self.refuse(
                    start,
                    format!(
                        "compression '{other}' is not supported (freefloat writes zstd chunks)"
                    ),
                ))
            }
        }
        match self.chunk_times {
            Some((a, b)) if (a, b) != (h.message_start_time, h.message_end_time) => {
                return Err(self.bad_record(
                    op::CHUNK,
                    at,
                    format!(
                        "its header declares messages from log time {} to {} ns, its messages \
                         span {a} to {b} ns",
                        h.message_start_time, h.message_end_time
                    ),
                ))
            }
            _ => {}
        }
        self.chunks.push(ChunkSeen {
            offset: start,
            length,
            header: h,
            message_indexes: BTreeMap::new(),
            message_index_length: 0,
        });
        Ok(())
    }

    /// Decompresses a zstd chunk whose header has been checked (sizes consistent, declared
    /// uncompressed size within the limits) with the `mcap` crate's streaming reader, fed
    /// this one chunk record: it decompresses exactly the declared size, checks the CRC
    /// before yielding any record (`prevalidate_chunk_crcs`), and bounds every record inside
    /// by `record_length_limit`. One reader (and one zstd context) serves all the chunks of
    /// a file: between chunks it waits for the next record, which is the next chunk.
    fn zstd_chunk(&mut self, start: u64, record: &[u8], h: &ChunkHeader) -> Res<()> {
        let mut reader = self.zstd.take().unwrap_or_else(|| {
            LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_skip_start_magic(true)
                    .with_skip_end_magic(true)
                    .with_prevalidate_chunk_crcs(true)
                    .with_record_length_limit(MAX_CHUNK_UNCOMPRESSED as usize),
            )
        });
        let mut fed = false;
        let mut offset = 0u64;
        loop {
            match reader.next_event() {
                Some(Ok(LinearReadEvent::ReadRequest(_))) if !fed => {
                    reader.insert(record.len()).copy_from_slice(record);
                    reader.notify_read(record.len());
                    fed = true;
                }
                // Asking for the next record: this one is done (everything was fed at once).
                Some(Ok(LinearReadEvent::ReadRequest(_))) => break,
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    let len = data.len() as u64;
                    self.chunk_record(start, offset, opcode, data)?;
                    offset += PREFIX as u64 + len;
                }
                Some(Err(e)) => return Err(self.zstd_error(start, h, e)),
                None => break,
            }
        }
        if offset != h.uncompressed_size {
            return Err(self.refuse(
                start,
                format!(
                    "its records fill {offset} of the {} uncompressed bytes it declares",
                    h.uncompressed_size
                ),
            ));
        }
        self.zstd = Some(reader);
        Ok(())
    }

    fn zstd_error(&self, start: u64, h: &ChunkHeader, e: McapError) -> LogError {
        let n = h.uncompressed_size;
        let problem = match e {
            McapError::BadChunkCrc { saved, calculated } => {
                return self.damage(Damage::Crc {
                    what: format!("chunk at byte {start} ({n} uncompressed bytes)"),
                    expected: saved,
                    found: calculated,
                })
            }
            McapError::UnexpectedEoc => format!(
                "its uncompressed records do not fill its {n} uncompressed bytes exactly (a \
                 record runs past the end)"
            ),
            McapError::RecordTooLarge { opcode, len } => format!(
                "a {} record inside declares {len} bytes, more than the chunk's {n} uncompressed \
                 bytes",
                record_name(opcode)
            ),
            McapError::DecompressionError(m) if m.contains("no progress") => {
                format!("its zstd data end before the {n} uncompressed bytes its header declares")
            }
            McapError::DecompressionError(m) => format!("zstd: {m}"),
            other => format!("cannot decompress: {other}"),
        };
        self.damage(Damage::Chunk {
            offset: start,
            problem,
        })
    }

    /// After a chunk's message indexes: every channel with messages in it must have one.
    fn close_chunk(&mut self) -> Res<()> {
        let Some(open) = self.open_chunk.take() else {
            return Ok(());
        };
        let c = &self.chunks[open.index];
        if c.message_indexes.is_empty() {
            return Ok(()); // message indexes are optional
        }
        for (ch, n) in &open.counts {
            if !c.message_indexes.contains_key(ch) {
                return Err(self.bad_record(
                    op::CHUNK,
                    Location::File(c.offset),
                    format!(
                        "has {n} messages on channel {ch}, but no message index for them follows"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn message_index(&mut self, start: u64, length: u64, body: &[u8]) -> Res<()> {
        let at = Location::File(start);
        let mut f = Fields::new(body);
        let (channel, entries) = (|| -> Result<_, String> {
            let channel = f.u16("channel_id")?;
            let b = f.bytes32("records")?;
            f.end()?;
            if b.len() % 16 != 0 {
                return Err(format!(
                    "field 'records' has {} bytes, not a whole number of 16-byte entries",
                    b.len()
                ));
            }
            let entries: Vec<MessageIndexEntry> = b
                .chunks_exact(16)
                .map(|e| {
                    let mut t = [0u8; 8];
                    let mut o = [0u8; 8];
                    t.copy_from_slice(&e[..8]);
                    o.copy_from_slice(&e[8..]);
                    MessageIndexEntry {
                        log_time: u64::from_le_bytes(t),
                        offset: u64::from_le_bytes(o),
                    }
                })
                .collect();
            Ok((channel, entries))
        })()
        .map_err(|e| self.bad_record(op::MESSAGE_INDEX, at, e))?;
        let bad = |s: &Self, p: String| s.bad_record(op::MESSAGE_INDEX, at, p);
        let Some(open) = self.open_chunk.as_ref() else {
            return Err(bad(self, "does not follow a chunk".into()));
        };
        let chunk = &self.chunks[open.index];
        if chunk.message_indexes.contains_key(&channel) {
            return Err(bad(
                self,
                format!(
                    "a second message index for channel {channel} after the chunk at byte {}",
                    chunk.offset
                ),
            ));
        }
        let want = open.counts.get(&channel).copied().unwrap_or(0);
        if entries.len() as u64 != want {
            return Err(bad(
                self,
                format!(
                    "lists {} messages of channel {channel} in the chunk at byte {}, which holds \
                     {want}",
                    entries.len(),
                    chunk.offset
                ),
            ));
        }
        let mut offsets: Vec<u64> = Vec::with_capacity(entries.len());
        for e in &entries {
            let found = open
                .messages
                .binary_search_by_key(&e.offset, |m| m.0)
                .ok()
                .map(|i| open.messages[i]);
            match found {
                Some((_, t, c)) if c == channel && t == e.log_time => offsets.push(e.offset),
                _ => {
                    return Err(bad(
                        self,
                        format!(
                            "points at offset {} of the chunk at byte {} for a message of \
                             channel {channel} at log time {} ns, and there is none",
                            e.offset, chunk.offset, e.log_time
                        ),
                    ))
                }
            }
        }
        offsets.sort_unstable();
        if offsets.windows(2).any(|w| w[0] == w[1]) {
            return Err(bad(self, "lists a message twice".into()));
        }
        let index = open.index;
        let c = &mut self.chunks[index];
        c.message_indexes.insert(channel, start);
        c.message_index_length += length;
        Ok(())
    }

    fn attachment(&mut self, start: u64, length: u64, body: &[u8]) -> Res<()> {
        let at = Location::File(start);
        let mut f = Fields::new(body);
        let (header, data, crc) = (|| -> Result<_, String> {
            let header = AttachmentHeader {
                log_time: f.u64("log_time")?,
                create_time: f.u64("create_time")?,
                name: f.string("name")?,
                media_type: f.string("media_type")?,
            };
            let n = f.u64("data_size")?;
            let data_at = f.pos;
            f.bytes(n, "data")?;
            let covered = f.pos;
            let crc = f.u32("crc")?;
            f.end()?;
            Ok((header, data_at..covered, crc))
        })()
        .map_err(|e| self.bad_record(op::ATTACHMENT, at, e))?;
        if crc != 0 {
            let found = crc::crc32(&body[..data.end]);
            if found != crc {
                return Err(self.damage(Damage::Crc {
                    what: format!("attachment '{}' at byte {start}", header.name),
                    expected: crc,
                    found,
                }));
            }
        }
        let base = start as usize + PREFIX;
        self.attachments.push(Indexed {
            offset: start,
            length,
            record: ScannedAttachment {
                offset: start,
                header,
                data: base + data.start..base + data.end,
            },
        });
        Ok(())
    }

    fn metadata(&mut self, start: u64, length: u64, body: &[u8]) -> Res<()> {
        let mut f = Fields::new(body);
        let m = (|| -> Result<_, String> {
            let name = f.string("name")?;
            let metadata = f.string_map("metadata")?;
            f.end()?;
            Ok(Metadata { name, metadata })
        })()
        .map_err(|e| self.bad_record(op::METADATA, Location::File(start), e))?;
        self.metadata.push(Indexed {
            offset: start,
            length,
            record: m,
        });
        Ok(())
    }

    /// Checks the summary section against what the data section holds.
    fn check_summary(&self, s: &ParsedSummary, records: &[(u8, u64, u64)]) -> Res<()> {
        // Schemas and channels: copies of the data section's.
        for (off, sc) in &s.schemas {
            match self.schemas.get(&sc.id) {
                Some(d) if **d == *sc => {}
                Some(_) => {
                    return Err(self.bad_summary(
                        "schema",
                        *off,
                        format!(
                            "schema {} differs from its definition in the data section",
                            sc.id
                        ),
                    ))
                }
                None => {
                    return Err(self.bad_summary(
                        "schema",
                        *off,
                        format!(
                            "schema {} ('{}') is not defined in the data section",
                            sc.id, sc.name
                        ),
                    ))
                }
            }
        }
        for (off, c) in &s.channels {
            match self.channels.get(&c.id) {
                Some(d)
                    if d.channel.topic == c.topic
                        && d.channel.schema.as_ref().map_or(0, |s| s.id) == c.schema_id
                        && d.channel.message_encoding == c.message_encoding
                        && d.channel.metadata == c.metadata => {}
                Some(_) => {
                    return Err(self.bad_summary(
                        "channel",
                        *off,
                        format!(
                            "channel {} ('{}') differs from its definition in the data section",
                            c.id, c.topic
                        ),
                    ))
                }
                None => {
                    return Err(self.bad_summary(
                        "channel",
                        *off,
                        format!(
                            "channel {} ('{}') is not defined in the data section",
                            c.id, c.topic
                        ),
                    ))
                }
            }
        }

        // Statistics: every count and the time span.
        if s.statistics.len() > 1 {
            return Err(self.bad_summary(
                "statistics",
                s.statistics[1].0,
                "a second statistics record".into(),
            ));
        }
        if let Some((off, st)) = s.statistics.first() {
            let off = *off;
            let claim = |what: &str, claimed: u64, found: u64| {
                if claimed == found {
                    Ok(())
                } else {
                    Err(self.bad_summary(
                        "statistics",
                        off,
                        format!("declares {claimed} {what}; the data section holds {found}"),
                    ))
                }
            };
            claim("messages", st.message_count, self.message_count)?;
            claim("schemas", st.schema_count as u64, self.schemas.len() as u64)?;
            claim(
                "channels",
                st.channel_count as u64,
                self.channels.len() as u64,
            )?;
            claim(
                "attachments",
                st.attachment_count as u64,
                self.attachments.len() as u64,
            )?;
            claim(
                "metadata records",
                st.metadata_count as u64,
                self.metadata.len() as u64,
            )?;
            claim("chunks", st.chunk_count as u64, self.chunks.len() as u64)?;
            if let Some((a, b)) = self.log_time {
                if (st.message_start_time, st.message_end_time) != (a, b) {
                    return Err(self.bad_summary(
                        "statistics",
                        off,
                        format!(
                            "declares messages from log time {} to {} ns; they span {a} to {b} ns",
                            st.message_start_time, st.message_end_time
                        ),
                    ));
                }
            }
            for (id, n) in &st.channel_message_counts {
                let found = self.channels.get(id).map(|c| c.message_count);
                match found {
                    Some(f) => claim(&format!("messages on channel {id}"), *n, f)?,
                    None => {
                        return Err(self.bad_summary(
                            "statistics",
                            off,
                            format!("counts {n} messages on channel {id}, which does not exist"),
                        ))
                    }
                }
            }
            for (id, c) in &self.channels {
                if c.message_count > 0 && !st.channel_message_counts.contains_key(id) {
                    return Err(self.bad_summary(
                        "statistics",
                        off,
                        format!(
                            "omits channel {id} ('{}'), which has {} messages",
                            c.channel.topic, c.message_count
                        ),
                    ));
                }
            }
        }

        // Chunk indexes: one per chunk, each equal to what it indexes.
        let chunk_at: HashMap<u64, usize> = self
            .chunks
            .iter()
            .enumerate()
            .map(|(i, c)| (c.offset, i))
            .collect();
        let mut indexed = vec![false; self.chunks.len()];
        for (off, ci) in &s.chunk_indexes {
            let bad = |p: String| self.bad_summary("chunk index", *off, p);
            let Some(&i) = chunk_at.get(&ci.chunk_start_offset) else {
                return Err(bad(format!(
                    "points at byte {}, where no chunk record starts (the file has {} bytes)",
                    ci.chunk_start_offset,
                    self.buf.len()
                )));
            };
            let c = &self.chunks[i];
            if std::mem::replace(&mut indexed[i], true) {
                return Err(bad(format!(
                    "indexes the chunk at byte {} a second time",
                    c.offset
                )));
            }
            let h = &c.header;
            let mut diffs = Vec::new();
            let mut cmp = |field: &str, claimed: String, found: String| {
                if claimed != found {
                    diffs.push(format!("{field} {claimed} (the chunk has {found})"));
                }
            };
            cmp(
                "chunk_length",
                ci.chunk_length.to_string(),
                c.length.to_string(),
            );
            cmp(
                "message_start_time",
                ci.message_start_time.to_string(),
                h.message_start_time.to_string(),
            );
            cmp(
                "message_end_time",
                ci.message_end_time.to_string(),
                h.message_end_time.to_string(),
            );
            cmp(
                "compression",
                format!("'{}'", ci.compression),
                format!("'{}'", h.compression),
            );
            cmp(
                "compressed_size",
                ci.compressed_size.to_string(),
                h.compressed_size.to_string(),
            );
            cmp(
                "uncompressed_size",
                ci.uncompressed_size.to_string(),
                h.uncompressed_size.to_string(),
            );
            cmp(
                "message_index_offsets",
                format!("{:?}", ci.message_index_offsets),
                format!("{:?}", c.message_indexes),
            );
            cmp(
                "message_index_length",
                ci.message_index_length.to_string(),
                c.message_index_length.to_string(),
            );
            if !diffs.is_empty() {
                return Err(bad(format!(
                    "for the chunk at byte {} declares {}",
                    c.offset,
                    diffs.join(", ")
                )));
            }
        }
        if !s.chunk_indexes.is_empty() {
            if let Some(i) = indexed.iter().position(|x| !x) {
                return Err(self.bad_summary(
                    "chunk index",
                    s.chunk_indexes[0].0,
                    format!(
                        "no chunk index for the chunk at byte {}",
                        self.chunks[i].offset
                    ),
                ));
            }
        }

        // Attachment and metadata indexes (looked up by offset: a forged summary may hold
        // many).
        let attachment_at: HashMap<u64, usize> = self
            .attachments
            .iter()
            .enumerate()
            .map(|(i, a)| (a.offset, i))
            .collect();
        let metadata_at: HashMap<u64, usize> = self
            .metadata
            .iter()
            .enumerate()
            .map(|(i, m)| (m.offset, i))
            .collect();
        let mut seen = vec![false; self.attachments.len()];
        for (off, ai) in &s.attachment_indexes {
            let bad = |p: String| self.bad_summary("attachment index", *off, p);
            let Some(&i) = attachment_at.get(&ai.offset) else {
                return Err(bad(format!(
                    "points at byte {}, where no attachment record starts (the file has {} bytes)",
                    ai.offset,
                    self.buf.len()
                )));
            };
            let a = &self.attachments[i];
            let h = &a.record.header;
            let data_size = (a.record.data.end - a.record.data.start) as u64;
            if std::mem::replace(&mut seen[i], true) {
                return Err(bad(format!(
                    "indexes the attachment at byte {} a second time",
                    a.offset
                )));
            }
            if ai.length != a.length
                || ai.log_time != h.log_time
                || ai.create_time != h.create_time
                || ai.data_size != data_size
                || ai.name != h.name
                || ai.media_type != h.media_type
            {
                return Err(bad(format!(
                    "declares '{}' ({}, {} data bytes, record length {}, times {} / {}) for the \
                     attachment at byte {}, which is '{}' ({}, {data_size} data bytes, record \
                     length {}, times {} / {})",
                    ai.name,
                    ai.media_type,
                    ai.data_size,
                    ai.length,
                    ai.log_time,
                    ai.create_time,
                    a.offset,
                    h.name,
                    h.media_type,
                    a.length,
                    h.log_time,
                    h.create_time
                )));
            }
        }
        if !s.attachment_indexes.is_empty() && seen.iter().any(|x| !x) {
            return Err(self.bad_summary(
                "attachment index",
                s.attachment_indexes[0].0,
                format!(
                    "{} attachment indexes for {} attachments",
                    s.attachment_indexes.len(),
                    self.attachments.len()
                ),
            ));
        }
        let mut seen = vec![false; self.metadata.len()];
        for (off, mi) in &s.metadata_indexes {
            let bad = |p: String| self.bad_summary("metadata index", *off, p);
            let Some(&i) = metadata_at.get(&mi.offset) else {
                return Err(bad(format!(
                    "points at byte {}, where no metadata record starts (the file has {} bytes)",
                    mi.offset,
                    self.buf.len()
                )));
            };
            let m = &self.metadata[i];
            if std::mem::replace(&mut seen[i], true) {
                return Err(bad(format!(
                    "indexes the metadata at byte {} a second time",
                    m.offset
                )));
            }
            if mi.length != m.length || mi.name != m.record.name {
                return Err(bad(format!(
                    "declares '{}' of record length {} for the metadata at byte {}, which is \
                     '{}' of record length {}",
                    mi.name, mi.length, m.offset, m.record.name, m.length
                )));
            }
        }
        if !s.metadata_indexes.is_empty() && seen.iter().any(|x| !x) {
            return Err(self.bad_summary(
                "metadata index",
                s.metadata_indexes[0].0,
                format!(
                    "{} metadata indexes for {} metadata records",
                    s.metadata_indexes.len(),
                    self.metadata.len()
                ),
            ));
        }

        // Summary offsets: each group a run of records of its opcode, all of them.
        let mut groups = Vec::new();
        for (off, so) in &s.summary_offsets {
            let bad = |p: String| self.bad_summary("summary offset", *off, p);
            let name = record_name(so.group_opcode);
            if groups.contains(&so.group_opcode) {
                return Err(bad(format!("a second group of {name} records")));
            }
            groups.push(so.group_opcode);
            let Ok(first) = records.binary_search_by_key(&so.group_start, |r| r.1) else {
                return Err(bad(format!(
                    "its group of {name} records starts at byte {}, where no summary record \
                     starts",
                    so.group_start
                )));
            };
            let mut len = 0u64;
            let mut n = 0usize;
            for r in &records[first..] {
                if len >= so.group_length {
                    break;
                }
                if r.0 != so.group_opcode {
                    return Err(bad(format!(
                        "its group of {name} records (bytes {} + {}) holds a {} record at byte {}",
                        so.group_start,
                        so.group_length,
                        record_name(r.0),
                        r.1
                    )));
                }
                len += r.2;
                n += 1;
            }
            let all = records.iter().filter(|r| r.0 == so.group_opcode).count();
            if len != so.group_length || n != all {
                return Err(bad(format!(
                    "its group of {name} records declares {} bytes from byte {}; the summary's \
                     {all} {name} records do not fill exactly that",
                    so.group_length, so.group_start
                )));
            }
        }
        Ok(())
    }
}

/// The records of a summary section, parsed, with their offsets.
#[derive(Default)]
struct ParsedSummary {
    schemas: Vec<(u64, Schema<'static>)>,
    channels: Vec<(u64, mcap::records::Channel)>,
    statistics: Vec<(u64, Statistics)>,
    chunk_indexes: Vec<(u64, ChunkIndex)>,
    attachment_indexes: Vec<(u64, AttachmentIndex)>,
    metadata_indexes: Vec<(u64, MetadataIndex)>,
    summary_offsets: Vec<(u64, SummaryOffset)>,
}

impl ParsedSummary {
    fn add(&mut self, opcode: u8, offset: u64, body: &[u8]) -> Result<(), String> {
        let mut f = Fields::new(body);
        match opcode {
            op::SCHEMA => {
                let id = f.u16("id")?;
                let name = f.string("name")?;
                let encoding = f.string("encoding")?;
                let data = f.bytes32("data")?.to_vec();
                self.schemas.push((
                    offset,
                    Schema {
                        id,
                        name,
                        encoding,
                        data: Cow::Owned(data),
                    },
                ));
            }
            op::CHANNEL => {
                let c = mcap::records::Channel {
                    id: f.u16("id")?,
                    schema_id: f.u16("schema_id")?,
                    topic: f.string("topic")?,
                    message_encoding: f.string("message_encoding")?,
                    metadata: f.string_map("metadata")?,
                };
                self.channels.push((offset, c));
            }
            op::STATISTICS => {
                let st = Statistics {
                    message_count: f.u64("message_count")?,
                    schema_count: f.u16("schema_count")?,
                    channel_count: f.u32("channel_count")?,
                    attachment_count: f.u32("attachment_count")?,
                    metadata_count: f.u32("metadata_count")?,
                    chunk_count: f.u32("chunk_count")?,
                    message_start_time: f.u64("message_start_time")?,
                    message_end_time: f.u64("message_end_time")?,
                    channel_message_counts: f.id_map("channel_message_counts")?,
                };
                self.statistics.push((offset, st));
            }
            op::CHUNK_INDEX => {
                let ci = ChunkIndex {
                    message_start_time: f.u64("message_start_time")?,
                    message_end_time: f.u64("message_end_time")?,
                    chunk_start_offset: f.u64("chunk_start_offset")?,
                    chunk_length: f.u64("chunk_length")?,
                    message_index_offsets: f.id_map("message_index_offsets")?,
                    message_index_length: f.u64("message_index_length")?,
                    compression: f.string("compression")?,
                    compressed_size: f.u64("compressed_size")?,
                    uncompressed_size: f.u64("uncompressed_size")?,
                };
                self.chunk_indexes.push((offset, ci));
            }
            op::ATTACHMENT_INDEX => {
                let ai = AttachmentIndex {
                    offset: f.u64("offset")?,
                    length: f.u64("length")?,
                    log_time: f.u64("log_time")?,
                    create_time: f.u64("create_time")?,
                    data_size: f.u64("data_size")?,
                    name: f.string("name")?,
                    media_type: f.string("media_type")?,
                };
                self.attachment_indexes.push((offset, ai));
            }
            op::METADATA_INDEX => {
                let mi = MetadataIndex {
                    offset: f.u64("offset")?,
                    length: f.u64("length")?,
                    name: f.string("name")?,
                };
                self.metadata_indexes.push((offset, mi));
            }
            op::SUMMARY_OFFSET => {
                let so = SummaryOffset {
                    group_opcode: f.u8("group_opcode")?,
                    group_start: f.u64("group_start")?,
                    group_length: f.u64("group_length")?,
                };
                self.summary_offsets.push((offset, so));
            }
            _ => return Err(format!("opcode {opcode:#04x} is not a summary record")),
        }
        f.end()
    }
}

fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|x| format!("{x:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::crc::crc32;

    #[test]
    fn crc32_matches_the_standard_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        let long: Vec<u8> = (0..1000u32).map(|i| (i * 7 + 3) as u8).collect();
        // Slice-by-8 against the bytewise definition.
        let mut c = !0u32;
        for &b in &long {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        assert_eq!(crc32(&long), !c);
    }
}
