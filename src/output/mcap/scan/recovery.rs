//! Recovery of a file cut short (what a killed writer leaves: a prefix of a log). A cut is
//! not an error: the scan keeps every complete record before it and reports a [`Truncation`]
//! saying where the file ends and what was lost. What survives of a chunk cut short is checked
//! (a header that contradicts itself is damage, not a cut), and a record that runs past the
//! end of a file ending with the end magic, which no cut leaves, is damage there.

use super::fields::Fields;
use super::reader::{Frame, PIECE, PREFIX};
use super::records;
use super::scanner::{Res, Scanner};
use super::{Damage, Location, Scan, Source, MAX_CHUNK_UNCOMPRESSED};
use crate::output::mcap::LogError;
use mcap::records::{op, Header};
use std::fmt;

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

impl<S: Source + ?Sized> Scanner<'_, '_, '_, S> {
    /// How a file cut at `pos` ends: inside the record `cut` (or between two records), with
    /// the data section complete or not. Everything before `pos` was read.
    pub(super) fn cut(&self, pos: u64, cut: Option<CutRecord>, data_complete: bool) -> Truncation {
        Truncation {
            file_size: self.r.size,
            read_up_to: pos,
            cut,
            data_complete,
            summary_complete: false,
            lost_from_ns: None,
        }
    }

    /// What a scan of a file cut short found: every complete record before the cut.
    pub(super) fn truncated(self, header: Header, truncation: Truncation) -> Scan {
        let mut scan = self.finish(false, header);
        scan.truncation = Some(truncation);
        scan
    }

    /// For a file cut inside a chunk: checks what survives of the chunk's header (a header
    /// that contradicts itself is damage, not a cut) and returns its first log time. At most
    /// [`PIECE`] bytes of it are read.
    pub(super) fn cut_chunk_start(
        &self,
        pos: u64,
        opcode: u8,
        length: Option<u64>,
    ) -> Res<Option<u64>> {
        let (op::CHUNK, Some(len)) = (opcode, length) else {
            return Ok(None);
        };
        let body_at = pos + PREFIX as u64;
        let head = self
            .r
            .bytes_at(body_at, (self.r.size - body_at).min(PIECE))?;
        let mut f = Fields::new(&head);
        let Ok(h) = records::chunk_header(&mut f) else {
            return Ok(None); // the cut falls inside the header
        };
        let header_len = f.consumed() as u64;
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
            Some(p) => Err(self.r.damage(Damage::Chunk {
                offset: pos,
                problem: format!("the file ends inside this chunk, and {p}"),
            })),
            None => Ok(Some(h.message_start_time)),
        }
    }

    /// The error for a record that runs past the end of a file that is not cut short, or that
    /// is of a kind (`valid` lists the kinds) that cannot be where it is.
    pub(super) fn overrun(&self, pos: u64, frame: Frame, section: &str, valid: &[u8]) -> LogError {
        let at = Location::File(pos);
        let left = self.r.size - pos;
        match frame {
            Frame::End => self.r.damage(Damage::Record {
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
            Frame::Cut { opcode, .. } if !valid.contains(&opcode) => self.r.bad_record(
                opcode,
                at,
                format!(
                    "opcode {opcode:#04x} does not belong in the {section} section ({left} bytes \
                     left in the file)"
                ),
            ),
            Frame::Cut { opcode, length } => self.r.bad_record(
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
            Frame::Record { opcode, .. } => self.r.bad_record(
                opcode,
                at,
                format!("opcode {opcode:#04x} does not belong in the {section} section"),
            ),
        }
    }
}
