//! A checked reading of a whole log, record by record: what `inspect` and the CSV export stand
//! on. Nothing of a file is believed before it is checked.
//!
//! - **Streaming**: the scan reads its [`Source`] (a file, or bytes in memory) one record at a
//!   time at the offsets the framing gives, so a log of any size is read in bounded memory:
//!   one record body of at most [`MAX_RECORD`] (a chunk: [`MAX_CHUNK_RECORD`]) and its
//!   decompressed records, attachments streamed in pieces through their CRC, and at most
//!   [`MAX_RETAINED`] bytes of what a scan keeps (schemas, channels, metadata, the summary,
//!   one entry per chunk and attachment). A record longer than its bound is refused before
//!   it is read.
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

/// The largest uncompressed size a chunk may declare \[bytes\] (48 MiB). The writer closes a
/// chunk once it holds 1 MiB (`McapWriteOptions::DEFAULT_CHUNK_SIZE`) plus at most one
/// message, and its largest message is one mesh of at most 32 MiB
/// ([`MESH_MAX_BYTES`](crate::scenario::read::MESH_MAX_BYTES); see
/// [`MAX_MESSAGE_BYTES`](super::write::MAX_MESSAGE_BYTES), checked against this at compile
/// time), so every chunk freefloat writes is accepted, while what one chunk can make the
/// reader allocate stays capped. A larger declaration is refused before anything is
/// decompressed.
pub const MAX_CHUNK_UNCOMPRESSED: u64 = 48 << 20;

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

/// The longest record body other than a chunk's or an attachment's that a scan reads into
/// memory \[bytes\]: a message may be as large as a chunk's records, so the same bound.
pub const MAX_RECORD: u64 = MAX_CHUNK_UNCOMPRESSED;

/// The longest chunk record body a scan reads into memory \[bytes\]: its header and
/// compressed records, which zstd stores in at most 1/128 more than the
/// [`MAX_CHUNK_UNCOMPRESSED`] bytes they decompress to (and an uncompressed chunk in exactly
/// as many), with 1 MiB for the header.
pub const MAX_CHUNK_RECORD: u64 = MAX_CHUNK_UNCOMPRESSED + MAX_CHUNK_UNCOMPRESSED / 64 + (1 << 20);

/// The most a scan keeps in memory of what it has read \[bytes\] (256 MiB): the schemas,
/// channels and metadata records, the summary section's records, the kept attachment bytes
/// ([`MAX_KEPT_ATTACHMENT`]) and an entry per chunk and attachment. freefloat's logs keep a
/// few kilobytes per megabyte of file; a file that needs more is refused where it does.
pub const MAX_RETAINED: u64 = 256 << 20;

/// The largest attachment whose bytes a scan keeps \[bytes\] (16 MiB; `report.json` and
/// `scenario.toml` are kilobytes). A larger one is read through its CRC and only described.
pub const MAX_KEPT_ATTACHMENT: u64 = 16 << 20;

/// How much of a large record (an attachment, what survives of a chunk cut short) is read at
/// a time \[bytes\].
const PIECE: u64 = 1 << 20;

/// The bytes a scan reads: random access to a file or to bytes in memory, never more than a
/// record at a time.
pub trait Source {
    /// Its size \[bytes\].
    fn size(&self) -> u64;
    /// Fills `out` with the bytes from `pos` on; fails if they are not all there.
    fn read_at(&self, pos: u64, out: &mut [u8]) -> std::io::Result<()>;
}

impl Source for [u8] {
    fn size(&self) -> u64 {
        self.len() as u64
    }

    fn read_at(&self, pos: u64, out: &mut [u8]) -> std::io::Result<()> {
        let end = pos.checked_add(out.len() as u64);
        match end {
            Some(end) if end <= self.len() as u64 => {
                out.copy_from_slice(&self[pos as usize..end as usize]);
                Ok(())
            }
            _ => Err(std::io::ErrorKind::UnexpectedEof.into()),
        }
    }
}

/// A file of a fixed size (the one it had when it was opened: a file that changes while it
/// is read fails with a read error, never with a mixture).
pub struct FileSource {
    file: std::fs::File,
    size: u64,
}

impl FileSource {
    /// `file`, of `size` bytes.
    pub fn new(file: std::fs::File, size: u64) -> Self {
        Self { file, size }
    }
}

impl Source for FileSource {
    fn size(&self) -> u64 {
        self.size
    }

    fn read_at(&self, pos: u64, out: &mut [u8]) -> std::io::Result<()> {
        if pos
            .checked_add(out.len() as u64)
            .is_none_or(|end| end > self.size)
        {
            return Err(std::io::ErrorKind::UnexpectedEof.into());
        }
        #[cfg(unix)]
        {
            std::os::unix::fs::FileExt::read_exact_at(&self.file, out, pos)
        }
        #[cfg(windows)]
        {
            let (mut pos, mut out) = (pos, out);
            while !out.is_empty() {
                match std::os::windows::fs::FileExt::seek_read(&self.file, out, pos)? {
                    0 => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                    n => {
                        pos += n as u64;
                        out = &mut out[n..];
                    }
                }
            }
            Ok(())
        }
    }
}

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
    /// Its data's size \[bytes\].
    pub size: u64,
    /// File offset of its data.
    pub data_offset: u64,
    /// Its data, when at most [`MAX_KEPT_ATTACHMENT`] bytes and within what the scan keeps
    /// ([`MAX_RETAINED`]); `None` for a larger one (read through its CRC, not kept).
    pub data: Option<Vec<u8>>,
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

/// Scans the log `src` (the file `path`, or its bytes; `path` names it in errors) record by
/// record, checks it (see the [module documentation](self)), and calls `visit` with every
/// message. `stats` counts the work done, also when the scan fails.
pub fn scan<S: Source + ?Sized>(
    path: &Path,
    src: &S,
    visit: &mut Visitor<'_>,
    stats: &mut ScanStats,
) -> Result<Scan, LogError> {
    Scanner::new(path, src, visit, stats).run()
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

/// One framed record of the file.
#[derive(Debug, Clone, Copy)]
enum Frame {
    /// A complete record: opcode, body length, end offset.
    Record { opcode: u8, len: u64, end: u64 },
    /// The bytes end exactly here.
    End,
    /// The bytes end inside a record: its opcode (if any byte of it is there) and declared
    /// length (if its 9-byte prefix is there).
    Cut { opcode: u8, length: Option<u64> },
}

/// One framed record of bytes in memory (a chunk's uncompressed records).
enum SliceFrame<'a> {
    /// A complete record: opcode, body, end offset.
    Record {
        opcode: u8,
        body: &'a [u8],
        end: usize,
    },
    /// The bytes end exactly here.
    End,
    /// The bytes end inside a record.
    Cut { opcode: u8 },
}

/// Frames the record at `pos` of `bytes`.
fn frame_slice(bytes: &[u8], pos: usize) -> SliceFrame<'_> {
    let rest = &bytes[pos..];
    if rest.is_empty() {
        return SliceFrame::End;
    }
    let opcode = rest[0];
    if rest.len() < PREFIX {
        return SliceFrame::Cut { opcode };
    }
    let mut l = [0u8; 8];
    l.copy_from_slice(&rest[1..PREFIX]);
    let len = u64::from_le_bytes(l);
    if len > (rest.len() - PREFIX) as u64 {
        return SliceFrame::Cut { opcode };
    }
    let end = pos + PREFIX + len as usize;
    SliceFrame::Record {
        opcode,
        body: &bytes[pos + PREFIX..end],
        end,
    }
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

struct Scanner<'a, 'v, 'f, S: Source + ?Sized> {
    path: &'a Path,
    src: &'a S,
    size: u64,
    visit: &'v mut Visitor<'f>,
    stats: &'v mut ScanStats,
    budget: u64,
    /// Bytes kept so far (see [`MAX_RETAINED`]).
    retained: u64,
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

impl<'a, 'v, 'f, S: Source + ?Sized> Scanner<'a, 'v, 'f, S> {
    fn new(
        path: &'a Path,
        src: &'a S,
        visit: &'v mut Visitor<'f>,
        stats: &'v mut ScanStats,
    ) -> Self {
        let size = src.size();
        Self {
            path,
            src,
            size,
            visit,
            stats,
            budget: decompression_budget(size),
            retained: 0,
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

    /// Reads `out.len()` bytes from `pos` of the source.
    fn read_at(&self, pos: u64, out: &mut [u8]) -> Res<()> {
        self.src.read_at(pos, out).map_err(|source| LogError::Io {
            path: self.path.to_path_buf(),
            action: "read the log",
            source,
        })
    }

    /// The `n` bytes from `pos` (`n` bounded by the caller).
    fn bytes_at(&self, pos: u64, n: u64) -> Res<Vec<u8>> {
        let mut v = vec![0u8; n as usize];
        self.read_at(pos, &mut v)?;
        Ok(v)
    }

    /// The CRC-32 of the bytes `range` of the source, read a piece at a time.
    fn crc_of(&self, range: Range<u64>) -> Res<u32> {
        let mut h = crc32fast::Hasher::new();
        let mut piece = vec![0u8; PIECE.min(range.end - range.start) as usize];
        let mut pos = range.start;
        while pos < range.end {
            let n = PIECE.min(range.end - pos) as usize;
            self.read_at(pos, &mut piece[..n])?;
            h.update(&piece[..n]);
            pos += n as u64;
        }
        Ok(h.finalize())
    }

    /// Counts `bytes` more of what the scan keeps, refusing the file past [`MAX_RETAINED`].
    fn retain(&mut self, bytes: u64, opcode: u8, at: Location) -> Res<()> {
        self.retained = self.retained.saturating_add(bytes);
        if self.retained > MAX_RETAINED {
            return Err(self.bad_record(
                opcode,
                at,
                format!(
                    "brings what the scan keeps of the file (schemas, channels, metadata, the \
                     summary, an entry per chunk and attachment) to {} bytes, more than the \
                     {MAX_RETAINED} bytes it holds in memory: refused",
                    self.retained
                ),
            ));
        }
        Ok(())
    }

    /// Frames the record at `pos` of the file: reads its opcode and length only.
    fn frame(&self, pos: u64) -> Res<Frame> {
        let left = self.size - pos;
        if left == 0 {
            return Ok(Frame::End);
        }
        let mut prefix = [0u8; PREFIX];
        let n = left.min(PREFIX as u64) as usize;
        self.read_at(pos, &mut prefix[..n])?;
        let opcode = prefix[0];
        if n < PREFIX {
            return Ok(Frame::Cut {
                opcode,
                length: None,
            });
        }
        let mut l = [0u8; 8];
        l.copy_from_slice(&prefix[1..]);
        let len = u64::from_le_bytes(l);
        if len > left - PREFIX as u64 {
            return Ok(Frame::Cut {
                opcode,
                length: Some(len),
            });
        }
        Ok(Frame::Record {
            opcode,
            len,
            end: pos + PREFIX as u64 + len,
        })
    }

    /// The whole record (prefix and body) of `len` body bytes at `start`, refused before it
    /// is read if its body is longer than a record of its kind may be in memory.
    fn record(&self, start: u64, opcode: u8, len: u64) -> Res<Vec<u8>> {
        let cap = if opcode == op::CHUNK {
            MAX_CHUNK_RECORD
        } else {
            MAX_RECORD
        };
        if len > cap {
            return Err(self.bad_record(
                opcode,
                Location::File(start),
                format!(
                    "declares {len} bytes, more than the {cap} bytes a {} record may have: \
                     refused before reading it",
                    record_name(opcode)
                ),
            ));
        }
        self.bytes_at(start, PREFIX as u64 + len)
    }

    /// Whether the file ends as only a complete MCAP file does: with the end magic. A writer
    /// that is killed leaves a prefix of the file, which ends with these 8 bytes only if it
    /// is whole.
    fn ends_like_a_complete_file(&self) -> Res<bool> {
        let m = MAGIC.len() as u64;
        if self.size < 2 * m {
            return Ok(false);
        }
        Ok(self.bytes_at(self.size - m, m)? == MAGIC)
    }

    fn run(mut self) -> Res<Scan> {
        let size = self.size;
        if size == 0 {
            return Err(self.damage(Damage::NotMcap("the file is empty (0 bytes)".into())));
        }
        let head = self.bytes_at(0, size.min(MAGIC.len() as u64))?;
        if head != MAGIC {
            return Err(self.damage(Damage::NotMcap(if MAGIC.starts_with(&head) {
                format!("the file ends after {size} bytes, inside the MCAP magic")
            } else {
                format!(
                    "it does not start with the MCAP magic {} (it starts with {})",
                    hex(MAGIC),
                    hex(&head)
                )
            })));
        }
        // A file that ends as a complete one does was not cut short: a record running past
        // its end is damage, not truncation.
        let complete = self.ends_like_a_complete_file()?;
        let mut pos = MAGIC.len() as u64;
        let (profile, library) = match self.frame(pos)? {
            Frame::Record {
                opcode: op::HEADER,
                len,
                end,
            } => {
                let rec = self.record(pos, op::HEADER, len)?;
                let mut f = Fields::new(&rec[PREFIX..]);
                let header = (|| -> Result<_, String> {
                    let p = f.string("profile")?;
                    let l = f.string("library")?;
                    f.end()?;
                    Ok((p, l))
                })()
                .map_err(|e| self.bad_record(op::HEADER, Location::File(pos), e))?;
                pos = end;
                header
            }
            Frame::Record { opcode, .. } => {
                return Err(self.bad_record(
                    opcode,
                    Location::File(pos),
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
            let start = pos;
            match self.frame(pos)? {
                Frame::Record { opcode, len, end } => {
                    self.stats.records += 1;
                    if opcode != op::MESSAGE_INDEX {
                        self.close_chunk()?;
                    }
                    if !DATA_OPCODES.contains(&opcode) {
                        return Err(self.bad_record(
                            opcode,
                            Location::File(start),
                            format!("opcode {opcode:#04x} does not belong in the data section"),
                        ));
                    }
                    let rec_len = end - start;
                    if opcode == op::ATTACHMENT {
                        self.attachment(start, len)?;
                        pos = end;
                        continue;
                    }
                    let rec = self.record(start, opcode, len)?;
                    let body = &rec[PREFIX..];
                    match opcode {
                        op::SCHEMA => self.schema(Location::File(start), body)?,
                        op::CHANNEL => self.channel(Location::File(start), body)?,
                        op::MESSAGE => self.message(Location::File(start), body, None)?,
                        op::CHUNK => self.chunk(start, rec_len, &rec)?,
                        op::MESSAGE_INDEX => self.message_index(start, rec_len, body)?,
                        op::METADATA => self.metadata(start, rec_len, body)?,
                        _ => {
                            // op::DATA_END, the only other data opcode.
                            let mut f = Fields::new(body);
                            let crc = f
                                .u32("data_section_crc")
                                .and_then(|c| f.end().map(|_| c))
                                .map_err(|e| self.bad_record(opcode, Location::File(start), e))?;
                            if crc != 0 {
                                let found = self.crc_of(0..pos)?;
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
        let mut offsets_start: Option<u64> = None;
        let mut parsed = ParsedSummary::default();
        let (footer_start, footer) = loop {
            let start = pos;
            match self.frame(pos)? {
                Frame::Record {
                    opcode: op::FOOTER,
                    len,
                    end,
                } => {
                    self.stats.records += 1;
                    let rec = self.record(start, op::FOOTER, len)?;
                    let footer = parse_footer(&rec[PREFIX..])
                        .map_err(|e| self.bad_record(op::FOOTER, Location::File(start), e))?;
                    let fs = pos;
                    pos = end;
                    break (fs, footer);
                }
                Frame::Record { opcode, len, end } if SUMMARY_OPCODES.contains(&opcode) => {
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
                    let rec = self.record(start, opcode, len)?;
                    self.retain(PREFIX as u64 + len, opcode, Location::File(start))?;
                    parsed
                        .add(opcode, start, &rec[PREFIX..])
                        .map_err(|e| self.bad_record(opcode, Location::File(start), e))?;
                    summary.push((opcode, start, end - start));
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

        // The end magic: at most 9 bytes of what follows the footer are read.
        let m = MAGIC.len() as u64;
        let left = size - pos;
        let tail = self.bytes_at(pos, left.min(m + 1))?;
        let magic_missing = if tail == MAGIC {
            false
        } else if left < m && MAGIC.starts_with(&tail) {
            true
        } else {
            return Err(self.bad_record(
                op::FOOTER,
                Location::File(footer_start),
                if left > m && tail.starts_with(MAGIC) {
                    format!("{} bytes follow the end magic", left - m)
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
        let want_start = if has_summary { summary_start } else { 0 };
        let want_offsets = offsets_start.unwrap_or(0);
        let fo = footer_start;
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
            let covered_end = footer_start + PREFIX as u64 + 16;
            let found = self.crc_of(summary_start..covered_end)?;
            if found != footer.summary_crc {
                return Err(self.damage(Damage::Crc {
                    what: format!(
                        "summary section (bytes {summary_start}..{covered_end}, checked by the \
                         footer at byte {footer_start})"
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
                read_up_to: pos,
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
    fn overrun(&self, pos: u64, frame: Frame, section: &str, valid: &[u8]) -> LogError {
        let at = Location::File(pos);
        let left = self.size - pos;
        match frame {
            Frame::End => self.damage(Damage::Record {
                record: if section == "data" {
                    "data end"
                } else {
                    "footer"
                },
                at,
                problem: format!(
                    "missing: the {section} section runs to the end of the file, which ends \
                     with the end magic (it is not cut short)"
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
                        left - PREFIX as u64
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
    /// that contradicts itself is damage, not a cut) and returns its first log time. At most
    /// [`PIECE`] bytes of it are read.
    fn cut_chunk_start(&self, pos: u64, opcode: u8, length: Option<u64>) -> Res<Option<u64>> {
        let (op::CHUNK, Some(len)) = (opcode, length) else {
            return Ok(None);
        };
        let body_at = pos + PREFIX as u64;
        let head = self.bytes_at(body_at, (self.size - body_at).min(PIECE))?;
        let mut f = Fields::new(&head);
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
                offset: pos,
                problem: format!("the file ends inside this chunk, and {p}"),
            })),
            None => Ok(Some(h.message_start_time)),
        }
    }

    fn truncated(
        self,
        pos: u64,
        cut: Option<CutRecord>,
        data_complete: bool,
        summary_complete: bool,
        profile: String,
        library: String,
    ) -> Scan {
        let size = self.size;
        let mut scan = self.finish(false, profile, library);
        scan.truncation = Some(Truncation {
            file_size: size,
            read_up_to: pos,
            cut,
            data_complete,
            summary_complete,
            lost_from_ns: None,
        });
        scan
    }

    fn finish(self, has_summary: bool, profile: String, library: String) -> Scan {
        Scan {
            file_size: self.size,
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
                self.retain(body.len() as u64, op::SCHEMA, at)?;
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
                self.retain(body.len() as u64, op::CHANNEL, at)?;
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

    /// A chunk record: `record` is the whole record, its prefix included, of `length` bytes.
    fn chunk(&mut self, start: u64, length: u64, record: &[u8]) -> Res<()> {
        let at = Location::File(start);
        let mut f = Fields::new(&record[PREFIX..]);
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
                 a chunk may hold: refused before decompressing",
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
                    let found = crc32fast::hash(records);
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
                    match frame_slice(records, pos) {
                        SliceFrame::End => break,
                        SliceFrame::Record { opcode, body, end } => {
                            self.chunk_record(start, pos as u64, opcode, body)?;
                            pos = end;
                        }
                        SliceFrame::Cut { opcode } => {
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
                        self.size
                    ),
                    ));
                }
                self.stats.decompressed_bytes = total;
                self.stats.chunks_decompressed += 1;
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
        self.retain(
            std::mem::size_of::<ChunkSeen>() as u64 + h.compression.len() as u64,
            op::CHUNK,
            at,
        )?;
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
        self.retain(16, op::MESSAGE_INDEX, at)?;
        let c = &mut self.chunks[index];
        c.message_indexes.insert(channel, start);
        c.message_index_length += length;
        Ok(())
    }

    /// An attachment record of `len` body bytes at `start`, streamed: its header read from
    /// the first [`PIECE`] bytes, its data read a piece at a time through its CRC (when it
    /// stores one), and kept (see [`ScannedAttachment::data`]) only when small.
    fn attachment(&mut self, start: u64, len: u64) -> Res<()> {
        let at = Location::File(start);
        let bad = |s: &Self, e: String| s.bad_record(op::ATTACHMENT, at, e);
        let body_at = start + PREFIX as u64;
        let head = self.bytes_at(body_at, len.min(PIECE))?;
        let mut f = Fields::new(&head);
        let (header, n) = (|| -> Result<_, String> {
            let header = AttachmentHeader {
                log_time: f.u64("log_time")?,
                create_time: f.u64("create_time")?,
                name: f.string("name")?,
                media_type: f.string("media_type")?,
            };
            Ok((header, f.u64("data_size")?))
        })()
        .map_err(|e| {
            if len > PIECE {
                bad(
                    self,
                    format!(
                        "its name and media type take more than the first {PIECE} bytes of the \
                         record ({e})"
                    ),
                )
            } else {
                bad(self, e)
            }
        })?;
        // The data, then a 4-byte CRC, then nothing: the checks `Fields` would make.
        let data_at = f.pos as u64;
        let left = len - data_at;
        if n > left {
            return Err(bad(
                self,
                format!("field 'data' needs {n} bytes, only {left} are left in the record"),
            ));
        }
        match left - n {
            4 => {}
            r if r < 4 => {
                return Err(bad(
                    self,
                    format!("field 'crc' needs 4 bytes, only {r} are left in the record"),
                ))
            }
            r => {
                return Err(bad(
                    self,
                    format!("{} bytes left over after the last field", r - 4),
                ))
            }
        }
        let covered = data_at + n;
        let mut crc_bytes = [0u8; 4];
        self.read_at(body_at + covered, &mut crc_bytes)?;
        let crc = u32::from_le_bytes(crc_bytes);
        let keep = n <= MAX_KEPT_ATTACHMENT
            && self.retained.saturating_add(n).saturating_add(PIECE) <= MAX_RETAINED;
        let mut data = keep.then(|| Vec::with_capacity(n as usize));
        let mut hasher = crc32fast::Hasher::new();
        let mut piece = Vec::new();
        // Without a CRC to check, the bytes of an attachment not kept are not read at all.
        let read_to = if crc != 0 || keep { covered } else { 0 };
        let mut pos = 0u64;
        while pos < read_to {
            let m = PIECE.min(covered - pos);
            let bytes: &[u8] = if pos + m <= head.len() as u64 {
                &head[pos as usize..(pos + m) as usize]
            } else {
                piece.resize(m as usize, 0);
                self.read_at(body_at + pos, &mut piece)?;
                &piece
            };
            hasher.update(bytes);
            if let Some(d) = data.as_mut() {
                let lo = data_at.saturating_sub(pos).min(m) as usize;
                d.extend_from_slice(&bytes[lo..]);
            }
            pos += m;
        }
        if crc != 0 {
            let found = hasher.finalize();
            if found != crc {
                return Err(self.damage(Damage::Crc {
                    what: format!("attachment '{}' at byte {start}", header.name),
                    expected: crc,
                    found,
                }));
            }
        }
        let kept = data.as_ref().map_or(0, |d| d.len() as u64);
        self.retain(
            kept + std::mem::size_of::<Indexed<ScannedAttachment>>() as u64
                + (header.name.len() + header.media_type.len()) as u64,
            op::ATTACHMENT,
            at,
        )?;
        self.attachments.push(Indexed {
            offset: start,
            length: PREFIX as u64 + len,
            record: ScannedAttachment {
                offset: start,
                header,
                size: n,
                data_offset: body_at + data_at,
                data,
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
        self.retain(body.len() as u64, op::METADATA, Location::File(start))?;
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
                    ci.chunk_start_offset, self.size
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
                    ai.offset, self.size
                )));
            };
            let a = &self.attachments[i];
            let h = &a.record.header;
            let data_size = a.record.size;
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
                    mi.offset, self.size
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
