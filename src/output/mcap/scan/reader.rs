//! The record reader: framing and bounded reads of a [`Source`]. Every record's opcode and
//! length are read first and checked against the bytes left in the file (or in a chunk's
//! records) before its body is touched; a body is read into memory only when it is within the
//! bound of its kind ([`MAX_RECORD`], [`MAX_CHUNK_RECORD`]); large ranges are read a
//! [`PIECE`] at a time. The reader names the file in every error it makes.

use super::records::record_name;
use super::{Damage, Location, Source, MAX_CHUNK_RECORD, MAX_RECORD};
use crate::output::mcap::LogError;
use mcap::records::op;
use mcap::MAGIC;
use std::path::Path;

/// Opcode + record length in front of every record \[bytes\].
pub(super) const PREFIX: usize = 9;

/// How much of a large record (an attachment, what survives of a chunk cut short) is read at
/// a time \[bytes\].
pub(super) const PIECE: u64 = 1 << 20;

/// One framed record of the file.
#[derive(Debug, Clone, Copy)]
pub(super) enum Frame {
    /// A complete record: opcode, body length, end offset.
    Record { opcode: u8, len: u64, end: u64 },
    /// The bytes end exactly here.
    End,
    /// The bytes end inside a record: its opcode (if any byte of it is there) and declared
    /// length (if its 9-byte prefix is there).
    Cut { opcode: u8, length: Option<u64> },
}

/// One framed record of bytes in memory (a chunk's uncompressed records).
pub(super) enum SliceFrame<'a> {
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
pub(super) fn frame_slice(bytes: &[u8], pos: usize) -> SliceFrame<'_> {
    let rest = &bytes[pos..];
    if rest.is_empty() {
        return SliceFrame::End;
    }
    let opcode = rest[0];
    if rest.len() < PREFIX {
        return SliceFrame::Cut { opcode };
    }
    let len = super::fields::le_u64(&rest[1..PREFIX]);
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

/// The CRC-32 of the bytes of a file from `start` on, fed with what the scan reads anyway, in
/// file order, so that a section's CRC is checked without reading the section a second time.
/// A range the scan skipped (an attachment it neither keeps nor checks) stops the feeding;
/// [`Reader::crc_to`] then reads the rest.
pub(super) struct RunningCrc {
    start: u64,
    hasher: crc32fast::Hasher,
    /// The bytes `start..upto` have been fed.
    upto: u64,
}

impl RunningCrc {
    /// A CRC of the bytes from `start` on, nothing fed yet.
    pub(super) fn new(start: u64) -> Self {
        Self {
            start,
            hasher: crc32fast::Hasher::new(),
            upto: start,
        }
    }

    /// The bytes `bytes` read at file offset `pos`: the part of them that continues what was
    /// fed is fed; bytes that leave a gap, or were fed already, are not.
    pub(super) fn feed(&mut self, pos: u64, bytes: &[u8]) {
        let end = pos + bytes.len() as u64;
        if pos <= self.upto && self.upto < end {
            self.hasher.update(&bytes[(self.upto - pos) as usize..]);
            self.upto = end;
        }
    }
}

/// Bounded reads of the source `src`, the file `path`, which names it in errors.
pub(super) struct Reader<'a, S: Source + ?Sized> {
    path: &'a Path,
    src: &'a S,
    /// Its size \[bytes\].
    pub(super) size: u64,
}

impl<'a, S: Source + ?Sized> Reader<'a, S> {
    pub(super) fn new(path: &'a Path, src: &'a S) -> Self {
        Self {
            path,
            src,
            size: src.size(),
        }
    }

    /// The error for `damage` in this file.
    pub(super) fn damage(&self, damage: Damage) -> LogError {
        LogError::Damaged {
            path: self.path.to_path_buf(),
            damage,
        }
    }

    /// The error for a malformed record.
    pub(super) fn bad_record(&self, opcode: u8, at: Location, problem: String) -> LogError {
        self.damage(Damage::Record {
            record: record_name(opcode),
            at,
            problem,
        })
    }

    /// The error for a chunk refused before or during decompression.
    pub(super) fn refuse(&self, offset: u64, problem: String) -> LogError {
        self.damage(Damage::Chunk { offset, problem })
    }

    /// The error for a summary record that disagrees with the data.
    pub(super) fn bad_summary(
        &self,
        record: &'static str,
        offset: u64,
        problem: String,
    ) -> LogError {
        self.damage(Damage::Summary {
            record,
            offset,
            problem,
        })
    }

    /// Reads `out.len()` bytes from `pos` of the source.
    pub(super) fn read_at(&self, pos: u64, out: &mut [u8]) -> Result<(), LogError> {
        self.src.read_at(pos, out).map_err(|source| LogError::Io {
            path: self.path.to_path_buf(),
            action: "read the log",
            source,
        })
    }

    /// The `n` bytes from `pos` (`n` bounded by the caller).
    pub(super) fn bytes_at(&self, pos: u64, n: u64) -> Result<Vec<u8>, LogError> {
        let mut v = vec![0u8; n as usize];
        self.read_at(pos, &mut v)?;
        Ok(v)
    }

    /// The CRC-32 of the bytes from where `crc` starts to `end`: what was fed, and the rest
    /// read a piece at a time.
    pub(super) fn crc_to(&self, crc: &RunningCrc, end: u64) -> Result<u32, LogError> {
        let (mut h, mut pos) = if crc.upto <= end {
            (crc.hasher.clone(), crc.upto)
        } else {
            (crc32fast::Hasher::new(), crc.start) // fed past `end`: start again
        };
        let mut piece = vec![0u8; PIECE.min(end.saturating_sub(pos)) as usize];
        while pos < end {
            let n = PIECE.min(end - pos) as usize;
            self.read_at(pos, &mut piece[..n])?;
            h.update(&piece[..n]);
            pos += n as u64;
        }
        Ok(h.finalize())
    }

    /// Frames the record at `pos` of the file: reads its opcode and length only.
    pub(super) fn frame(&self, pos: u64) -> Result<Frame, LogError> {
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
        let len = super::fields::le_u64(&prefix[1..]);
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
    pub(super) fn record(&self, start: u64, opcode: u8, len: u64) -> Result<Vec<u8>, LogError> {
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
    pub(super) fn ends_like_a_complete_file(&self) -> Result<bool, LogError> {
        let m = MAGIC.len() as u64;
        if self.size < 2 * m {
            return Ok(false);
        }
        Ok(self.bytes_at(self.size - m, m)? == MAGIC)
    }
}
