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
//!   a corrupted chunk. A section's CRC is fed with the records as the scan reads them, so no
//!   section is read twice.
//! - **Decompression** is bounded before it starts: a chunk must declare at most
//!   [`MAX_CHUNK_UNCOMPRESSED`] bytes, it is decompressed into exactly what it declares (the
//!   `mcap` crate's streaming reader with freefloat's zstd decoder, fed one chunk whose
//!   header has been checked here), and the declared sizes of all chunks of a file together
//!   may not exceed [`decompression_budget`].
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
//!
//! The scan is split by concept: `source` (the bytes), `reader` (framing and bounded
//! reads), `fields` and `records` (one parser per record kind), `scanner` (the steps of a
//! scan), `data` (data section records), `chunk` (decompression and its budget), `summary`
//! (the summary against the data), `recovery` (a file cut short) and `damage` (what is
//! wrong, and where).

mod chunk;
mod damage;
mod data;
mod fields;
mod reader;
mod records;
mod recovery;
mod scanner;
mod source;
mod summary;

pub use damage::{Damage, Location};
pub use records::record_name;
pub use recovery::{CutRecord, Truncation};
pub use source::{FileSource, Source};

use super::LogError;
use mcap::records::{AttachmentHeader, MessageHeader, Metadata};
use mcap::Channel;
use std::collections::BTreeMap;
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
    scanner::Scanner::new(path, src, visit, stats).run()
}

fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|x| format!("{x:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}
