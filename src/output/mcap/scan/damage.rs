//! What is wrong with a damaged log, and where: a [`Damage`] names the kind of record, its
//! [`Location`] (a file offset, or an offset in the uncompressed records of a chunk) and the
//! rule it breaks, in words a user can act on. Every refusal of a scan is one of these.

use std::fmt;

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
