//! The scan of one file as a sequence of named steps: the start magic, the header, the data
//! section record by record, the summary section, the end magic, the footer's offsets and CRC,
//! the summary against the data. [`Scanner`] holds what the steps have found so far and counts
//! what it keeps against [`MAX_RETAINED`]; each step's checks live with its concept (data
//! records, chunks, summary, recovery of a cut file).

use super::reader::{Frame, Reader, RunningCrc, PREFIX};
use super::records::{self, record_name};
use super::recovery::CutRecord;
use super::summary::{FooterAt, Summary};
use super::{
    decompression_budget, hex, Damage, Location, Scan, ScanStats, ScannedAttachment,
    ScannedChannel, Source, Truncation, Visitor, MAX_RETAINED,
};
use crate::output::mcap::LogError;
use mcap::records::{op, ChunkHeader, Header, Metadata};
use mcap::sans_io::LinearReader;
use mcap::{Schema, MAGIC};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::Arc;

pub(super) type Res<T> = Result<T, LogError>;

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

/// How a section of the file ended: as it should (with what it found), or where the file
/// was cut short.
pub(super) enum Reached<T> {
    /// The section is complete.
    End(T),
    /// The file ends inside it.
    Cut(Truncation),
}

/// A chunk read in the data section, for the summary's checks.
pub(super) struct ChunkSeen {
    pub(super) offset: u64,
    pub(super) length: u64,
    pub(super) header: ChunkHeader,
    /// Message index records after it: channel -> file offset.
    pub(super) message_indexes: BTreeMap<u16, u64>,
    /// Their total length, prefixes included \[bytes\].
    pub(super) message_index_length: u64,
}

/// The messages of the chunk read last: uncompressed offset, log time, channel.
#[derive(Default)]
pub(super) struct OpenChunk {
    pub(super) index: usize,
    pub(super) messages: Vec<(u64, u64, u16)>,
    pub(super) counts: BTreeMap<u16, u64>,
}

/// A top-level record that an index may point at.
pub(super) struct Indexed<T> {
    pub(super) offset: u64,
    pub(super) length: u64,
    pub(super) record: T,
}

/// A scan in progress: the reader, and what the steps have found so far.
pub(super) struct Scanner<'a, 'v, 'f, S: Source + ?Sized> {
    pub(super) r: Reader<'a, S>,
    pub(super) visit: &'v mut Visitor<'f>,
    pub(super) stats: &'v mut ScanStats,
    /// Decompressed bytes the file may produce ([`decompression_budget`]).
    pub(super) budget: u64,
    /// Bytes kept so far (see [`MAX_RETAINED`]).
    pub(super) retained: u64,
    pub(super) schemas: HashMap<u16, Arc<Schema<'static>>>,
    pub(super) channels: HashMap<u16, ScannedChannel>,
    pub(super) message_count: u64,
    pub(super) log_time: Option<(u64, u64)>,
    pub(super) chunks: Vec<ChunkSeen>,
    pub(super) open_chunk: Option<OpenChunk>,
    /// Messages of the chunk being read: its log time bounds.
    pub(super) chunk_times: Option<(u64, u64)>,
    pub(super) attachments: Vec<Indexed<ScannedAttachment>>,
    pub(super) metadata: Vec<Indexed<Metadata>>,
    /// The zstd chunk reader, kept from chunk to chunk.
    pub(super) zstd: Option<LinearReader>,
    /// The data section's CRC, fed with the records as they are read.
    pub(super) data_crc: RunningCrc,
}

impl<'a, 'v, 'f, S: Source + ?Sized> Scanner<'a, 'v, 'f, S> {
    pub(super) fn new(
        path: &'a Path,
        src: &'a S,
        visit: &'v mut Visitor<'f>,
        stats: &'v mut ScanStats,
    ) -> Self {
        let r = Reader::new(path, src);
        Self {
            budget: decompression_budget(r.size),
            r,
            visit,
            stats,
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
            data_crc: RunningCrc::new(0),
        }
    }

    /// Counts `bytes` more of what the scan keeps, refusing the file past [`MAX_RETAINED`].
    pub(super) fn retain(&mut self, bytes: u64, opcode: u8, at: Location) -> Res<()> {
        self.retained = self.retained.saturating_add(bytes);
        if self.retained > MAX_RETAINED {
            return Err(self.r.bad_record(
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

    /// The whole scan, step by step.
    pub(super) fn run(mut self) -> Res<Scan> {
        self.start_magic()?;
        // A file that ends as a complete one does was not cut short: a record running past
        // its end is damage, not truncation.
        let complete = self.r.ends_like_a_complete_file()?;
        let (header, data_start) = self.header()?;
        let data_end = match self.data_section(data_start, complete)? {
            Reached::End(end) => end,
            Reached::Cut(t) => return Ok(self.truncated(header, t)),
        };
        let (summary, footer) = match self.summary_section(data_end, complete)? {
            Reached::End(s) => s,
            Reached::Cut(t) => return Ok(self.truncated(header, t)),
        };
        let magic_missing = self.end_magic(&footer)?;
        self.check_footer(&summary, &footer)?;
        self.check_summary(&summary)?;
        let size = self.r.size;
        let mut scan = self.finish(summary.has_records(&footer), header);
        if magic_missing {
            scan.truncation = Some(Truncation {
                file_size: size,
                read_up_to: footer.end,
                cut: None,
                data_complete: true,
                summary_complete: true,
                lost_from_ns: None,
            });
        }
        Ok(scan)
    }

    /// The file is not empty and starts with the MCAP magic.
    fn start_magic(&mut self) -> Res<()> {
        let size = self.r.size;
        if size == 0 {
            return Err(self
                .r
                .damage(Damage::NotMcap("the file is empty (0 bytes)".into())));
        }
        let head = self.r.bytes_at(0, size.min(MAGIC.len() as u64))?;
        if head != MAGIC {
            return Err(self.r.damage(Damage::NotMcap(if MAGIC.starts_with(&head) {
                format!("the file ends after {size} bytes, inside the MCAP magic")
            } else {
                format!(
                    "it does not start with the MCAP magic {} (it starts with {})",
                    hex(MAGIC),
                    hex(&head)
                )
            })));
        }
        self.data_crc.feed(0, &head);
        Ok(())
    }

    /// The header record after the magic: its fields, and where the data section starts.
    fn header(&mut self) -> Res<(Header, u64)> {
        let pos = MAGIC.len() as u64;
        let size = self.r.size;
        match self.r.frame(pos)? {
            Frame::Record {
                opcode: op::HEADER,
                len,
                end,
            } => {
                let rec = self.r.record(pos, op::HEADER, len)?;
                let header = records::header(&rec[PREFIX..])
                    .map_err(|e| self.r.bad_record(op::HEADER, Location::File(pos), e))?;
                self.data_crc.feed(pos, &rec);
                self.stats.records += 1;
                Ok((header, end))
            }
            Frame::Record { opcode, .. } => Err(self.r.bad_record(
                opcode,
                Location::File(pos),
                "the first record of a file must be a header".into(),
            )),
            Frame::End | Frame::Cut { .. } => Err(self.r.damage(Damage::NotMcap(format!(
                "the file ends after {size} bytes, before the end of its header record: there \
                 is nothing to read"
            )))),
        }
    }

    /// The data section from `pos` on, up to the end of its data end record.
    fn data_section(&mut self, mut pos: u64, complete: bool) -> Res<Reached<u64>> {
        loop {
            match self.r.frame(pos)? {
                Frame::Record { opcode, len, end } => {
                    if self.data_record(pos, opcode, len, end)? {
                        return Ok(Reached::End(end));
                    }
                    pos = end;
                }
                Frame::End if !complete => return Ok(Reached::Cut(self.cut(pos, None, false))),
                Frame::Cut { opcode, length } if !complete && DATA_OPCODES.contains(&opcode) => {
                    let mut t = self.cut(
                        pos,
                        Some(CutRecord {
                            record: record_name(opcode),
                            offset: pos,
                            length,
                        }),
                        false,
                    );
                    t.lost_from_ns = self.cut_chunk_start(pos, opcode, length)?;
                    return Ok(Reached::Cut(t));
                }
                other => return Err(self.overrun(pos, other, "data", &DATA_OPCODES)),
            }
        }
    }

    /// One record of the data section, of `len` body bytes from `start` to `end`; whether it
    /// is the data end record, which ends the section.
    fn data_record(&mut self, start: u64, opcode: u8, len: u64, end: u64) -> Res<bool> {
        self.stats.records += 1;
        if opcode != op::MESSAGE_INDEX {
            self.close_chunk()?;
        }
        let at = Location::File(start);
        if !DATA_OPCODES.contains(&opcode) {
            return Err(self.r.bad_record(
                opcode,
                at,
                format!("opcode {opcode:#04x} does not belong in the data section"),
            ));
        }
        if opcode == op::ATTACHMENT {
            self.attachment(start, len)?;
            return Ok(false);
        }
        let rec = self.r.record(start, opcode, len)?;
        let body = &rec[PREFIX..];
        if opcode == op::DATA_END {
            self.data_end(start, body)?;
            return Ok(true);
        }
        self.data_crc.feed(start, &rec);
        let rec_len = end - start;
        match opcode {
            op::SCHEMA => self.schema(at, body)?,
            op::CHANNEL => self.channel(at, body)?,
            op::MESSAGE => self.message(at, body, None)?,
            op::CHUNK => self.chunk(start, rec_len, &rec)?,
            op::MESSAGE_INDEX => self.message_index(start, rec_len, body)?,
            _ => self.metadata(start, rec_len, body)?, // op::METADATA, the only other
        }
        Ok(false)
    }

    /// The data end record at `start`: checks the data section's CRC when it stores one.
    fn data_end(&self, start: u64, body: &[u8]) -> Res<()> {
        let crc = records::data_end(body)
            .map_err(|e| self.r.bad_record(op::DATA_END, Location::File(start), e))?
            .data_section_crc;
        if crc != 0 {
            let found = self.r.crc_to(&self.data_crc, start)?;
            if found != crc {
                return Err(self.r.damage(Damage::Crc {
                    what: format!(
                        "data section (bytes 0..{start}, checked by the data end record at byte \
                         {start})"
                    ),
                    expected: crc,
                    found,
                }));
            }
        }
        Ok(())
    }

    /// The summary and summary offset sections from `pos` on, and the footer that ends them.
    fn summary_section(
        &mut self,
        mut pos: u64,
        complete: bool,
    ) -> Res<Reached<(Summary, FooterAt)>> {
        let mut summary = Summary::new(pos);
        loop {
            match self.r.frame(pos)? {
                Frame::Record {
                    opcode: op::FOOTER,
                    len,
                    end,
                } => {
                    self.stats.records += 1;
                    let rec = self.r.record(pos, op::FOOTER, len)?;
                    let footer = records::footer(&rec[PREFIX..])
                        .map_err(|e| self.r.bad_record(op::FOOTER, Location::File(pos), e))?;
                    // The summary CRC covers the footer up to its own field.
                    summary.crc.feed(pos, &rec[..PREFIX + 16]);
                    let at = FooterAt {
                        start: pos,
                        footer,
                        end,
                    };
                    return Ok(Reached::End((summary, at)));
                }
                Frame::Record { opcode, len, end } if SUMMARY_OPCODES.contains(&opcode) => {
                    self.summary_record(&mut summary, pos, opcode, len, end)?;
                    pos = end;
                }
                Frame::Record { opcode, .. } => {
                    return Err(self.r.bad_record(
                        opcode,
                        Location::File(pos),
                        format!("opcode {opcode:#04x} does not belong in the summary section"),
                    ))
                }
                Frame::End if !complete => return Ok(Reached::Cut(self.cut(pos, None, true))),
                Frame::Cut { opcode, length } if !complete && SUMMARY_OPCODES.contains(&opcode) => {
                    let cut = CutRecord {
                        record: record_name(opcode),
                        offset: pos,
                        length,
                    };
                    return Ok(Reached::Cut(self.cut(pos, Some(cut), true)));
                }
                other => return Err(self.overrun(pos, other, "summary", &SUMMARY_OPCODES)),
            }
        }
    }

    /// One record of the summary or summary offset section, of `len` body bytes from `start`
    /// to `end`: kept (counted against [`MAX_RETAINED`]) and parsed, for the checks against
    /// the data.
    fn summary_record(
        &mut self,
        summary: &mut Summary,
        start: u64,
        opcode: u8,
        len: u64,
        end: u64,
    ) -> Res<()> {
        self.stats.records += 1;
        let at = Location::File(start);
        if summary.offsets_start.is_some() && opcode != op::SUMMARY_OFFSET {
            return Err(self.r.bad_record(
                opcode,
                at,
                "comes after the summary offset section began".into(),
            ));
        }
        if opcode == op::SUMMARY_OFFSET && summary.offsets_start.is_none() {
            summary.offsets_start = Some(start);
        }
        let rec = self.r.record(start, opcode, len)?;
        self.retain(PREFIX as u64 + len, opcode, at)?;
        summary
            .add(opcode, start, end - start, &rec[PREFIX..])
            .map_err(|e| self.r.bad_record(opcode, at, e))?;
        summary.crc.feed(start, &rec);
        Ok(())
    }

    /// The end magic after the footer: whether it is missing (the file cut inside it). At
    /// most 9 bytes of what follows the footer are read.
    fn end_magic(&self, footer: &FooterAt) -> Res<bool> {
        let m = MAGIC.len() as u64;
        let pos = footer.end;
        let left = self.r.size - pos;
        let tail = self.r.bytes_at(pos, left.min(m + 1))?;
        if tail == MAGIC {
            return Ok(false);
        }
        if left < m && MAGIC.starts_with(&tail) {
            return Ok(true);
        }
        Err(self.r.bad_record(
            op::FOOTER,
            Location::File(footer.start),
            if left > m && tail.starts_with(MAGIC) {
                format!("{} bytes follow the end magic", left - m)
            } else {
                format!(
                    "is followed by {} instead of the end magic {}",
                    hex(&tail[..tail.len().min(MAGIC.len())]),
                    hex(MAGIC)
                )
            },
        ))
    }

    /// What the scan found, for a file with (`has_summary`) or without a summary section.
    pub(super) fn finish(self, has_summary: bool, header: Header) -> Scan {
        Scan {
            file_size: self.r.size,
            profile: header.profile,
            library: header.library,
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
}
