//! The summary section checked against the data section. Its records (schemas, channels,
//! statistics, chunk, attachment and metadata indexes, summary offsets) are parsed once as
//! they are read and kept in a [`Summary`]; once the footer is read, each kind is compared
//! with what the scan of the data found: a copy that differs, a count that disagrees, or an
//! index whose offset does not point at the start of a record of its kind with the same
//! fields is damage. Indexes are only compared, never followed, so a forged offset cannot make
//! anything read out of bounds. The footer's offsets and the section's CRC are checked here.

use super::data::{channel_record, owned};
use super::reader::{RunningCrc, PREFIX};
use super::records::{self, record_name};
use super::scanner::{ChunkSeen, Indexed, Res, Scanner};
use super::{Damage, Source};
use mcap::records::{
    op, AttachmentIndex, Channel, ChunkIndex, Footer, MetadataIndex, Statistics, SummaryOffset,
};
use mcap::Schema;
use std::collections::HashMap;

/// A record of the summary section: opcode, file offset, length with its prefix \[bytes\].
struct SummaryRecord {
    opcode: u8,
    offset: u64,
    length: u64,
}

/// The records of the summary and summary offset sections, parsed, each with its offset.
pub(super) struct Summary {
    /// Where the summary section starts (where the data section ends).
    start: u64,
    /// Where the summary offset section starts, once a summary offset record was read.
    pub(super) offsets_start: Option<u64>,
    /// The section's CRC, fed with the records as they are read.
    pub(super) crc: RunningCrc,
    records: Vec<SummaryRecord>,
    schemas: Vec<(u64, Schema<'static>)>,
    channels: Vec<(u64, Channel)>,
    statistics: Vec<(u64, Statistics)>,
    chunk_indexes: Vec<(u64, ChunkIndex)>,
    attachment_indexes: Vec<(u64, AttachmentIndex)>,
    metadata_indexes: Vec<(u64, MetadataIndex)>,
    summary_offsets: Vec<(u64, SummaryOffset)>,
}

/// The footer, where it starts and where it ends.
pub(super) struct FooterAt {
    pub(super) start: u64,
    pub(super) footer: Footer,
    pub(super) end: u64,
}

impl Summary {
    /// An empty summary section starting at `start`.
    pub(super) fn new(start: u64) -> Self {
        Self {
            start,
            offsets_start: None,
            crc: RunningCrc::new(start),
            records: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            statistics: Vec::new(),
            chunk_indexes: Vec::new(),
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            summary_offsets: Vec::new(),
        }
    }

    /// Parses the record of `opcode` at `offset`, `length` bytes with its prefix, and keeps it.
    pub(super) fn add(
        &mut self,
        opcode: u8,
        offset: u64,
        length: u64,
        body: &[u8],
    ) -> Result<(), String> {
        match opcode {
            op::SCHEMA => self.schemas.push((offset, owned(records::schema(body)?))),
            op::CHANNEL => self.channels.push((offset, records::channel(body)?)),
            op::STATISTICS => self.statistics.push((offset, records::statistics(body)?)),
            op::CHUNK_INDEX => self
                .chunk_indexes
                .push((offset, records::chunk_index(body)?)),
            op::ATTACHMENT_INDEX => self
                .attachment_indexes
                .push((offset, records::attachment_index(body)?)),
            op::METADATA_INDEX => self
                .metadata_indexes
                .push((offset, records::metadata_index(body)?)),
            op::SUMMARY_OFFSET => self
                .summary_offsets
                .push((offset, records::summary_offset(body)?)),
            _ => return Err(format!("opcode {opcode:#04x} is not a summary record")),
        }
        self.records.push(SummaryRecord {
            opcode,
            offset,
            length,
        });
        Ok(())
    }

    /// Whether the summary section (before the summary offsets) holds any record.
    pub(super) fn has_records(&self, footer: &FooterAt) -> bool {
        self.offsets_start.unwrap_or(footer.start) > self.start
    }
}

impl<S: Source + ?Sized> Scanner<'_, '_, '_, S> {
    /// The footer's offsets (where the two sections start) and the summary section's CRC.
    pub(super) fn check_footer(&self, s: &Summary, at: &FooterAt) -> Res<()> {
        let footer = &at.footer;
        let has_summary = s.has_records(at);
        let want_start = if has_summary { s.start } else { 0 };
        if footer.summary_start != want_start {
            return Err(self.r.bad_summary(
                "footer",
                at.start,
                format!(
                    "summary_start is {}, but the summary section {}",
                    footer.summary_start,
                    if has_summary {
                        format!("starts at byte {}", s.start)
                    } else {
                        "is empty (0 expected)".to_string()
                    }
                ),
            ));
        }
        if footer.summary_offset_start != s.offsets_start.unwrap_or(0) {
            return Err(self.r.bad_summary(
                "footer",
                at.start,
                format!(
                    "summary_offset_start is {}, but the summary offset section {}",
                    footer.summary_offset_start,
                    match s.offsets_start {
                        Some(o) => format!("starts at byte {o}"),
                        None => "is empty (0 expected)".to_string(),
                    }
                ),
            ));
        }
        if footer.summary_crc != 0 {
            let covered_end = at.start + PREFIX as u64 + 16;
            let found = self.r.crc_to(&s.crc, covered_end)?;
            if found != footer.summary_crc {
                return Err(self.r.damage(Damage::Crc {
                    what: format!(
                        "summary section (bytes {}..{covered_end}, checked by the footer at byte \
                         {})",
                        s.start, at.start
                    ),
                    expected: footer.summary_crc,
                    found,
                }));
            }
        }
        Ok(())
    }

    /// Checks the summary section against what the data section holds.
    pub(super) fn check_summary(&self, s: &Summary) -> Res<()> {
        self.check_schemas(s)?;
        self.check_channels(s)?;
        self.check_statistics(s)?;
        self.check_chunk_indexes(s)?;
        self.check_attachment_indexes(s)?;
        self.check_metadata_indexes(s)?;
        self.check_summary_offsets(s)
    }

    /// Schemas: copies of the data section's.
    fn check_schemas(&self, s: &Summary) -> Res<()> {
        for (off, sc) in &s.schemas {
            let problem = match self.schemas.get(&sc.id) {
                Some(d) if **d == *sc => continue,
                Some(_) => format!(
                    "schema {} differs from its definition in the data section",
                    sc.id
                ),
                None => format!(
                    "schema {} ('{}') is not defined in the data section",
                    sc.id, sc.name
                ),
            };
            return Err(self.r.bad_summary("schema", *off, problem));
        }
        Ok(())
    }

    /// Channels: copies of the data section's.
    fn check_channels(&self, s: &Summary) -> Res<()> {
        for (off, c) in &s.channels {
            let problem = match self.channels.get(&c.id) {
                Some(d) if channel_record(&d.channel) == *c => continue,
                Some(_) => "differs from its definition in",
                None => "is not defined in",
            };
            return Err(self.r.bad_summary(
                "channel",
                *off,
                format!(
                    "channel {} ('{}') {problem} the data section",
                    c.id, c.topic
                ),
            ));
        }
        Ok(())
    }

    /// Statistics: at most one record, every count and the time span as the data's.
    fn check_statistics(&self, s: &Summary) -> Res<()> {
        if s.statistics.len() > 1 {
            return Err(self.r.bad_summary(
                "statistics",
                s.statistics[1].0,
                "a second statistics record".into(),
            ));
        }
        let Some((off, st)) = s.statistics.first() else {
            return Ok(());
        };
        let bad = |p: String| self.r.bad_summary("statistics", *off, p);
        let claim = |what: &str, claimed: u64, found: u64| match claimed == found {
            true => Ok(()),
            false => Err(bad(format!(
                "declares {claimed} {what}; the data section holds {found}"
            ))),
        };
        claim("messages", st.message_count, self.message_count)?;
        claim("schemas", st.schema_count.into(), self.schemas.len() as u64)?;
        claim(
            "channels",
            st.channel_count.into(),
            self.channels.len() as u64,
        )?;
        let attachments = self.attachments.len() as u64;
        claim("attachments", st.attachment_count.into(), attachments)?;
        let metadata = self.metadata.len() as u64;
        claim("metadata records", st.metadata_count.into(), metadata)?;
        claim("chunks", st.chunk_count.into(), self.chunks.len() as u64)?;
        if let Some((a, b)) = self.log_time {
            if (st.message_start_time, st.message_end_time) != (a, b) {
                return Err(bad(format!(
                    "declares messages from log time {} to {} ns; they span {a} to {b} ns",
                    st.message_start_time, st.message_end_time
                )));
            }
        }
        for (id, n) in &st.channel_message_counts {
            match self.channels.get(id) {
                Some(c) => claim(&format!("messages on channel {id}"), *n, c.message_count)?,
                None => {
                    return Err(bad(format!(
                        "counts {n} messages on channel {id}, which does not exist"
                    )))
                }
            }
        }
        for (id, c) in &self.channels {
            if c.message_count > 0 && !st.channel_message_counts.contains_key(id) {
                return Err(bad(format!(
                    "omits channel {id} ('{}'), which has {} messages",
                    c.channel.topic, c.message_count
                )));
            }
        }
        Ok(())
    }

    /// Resolves the index records `indexes` (of the summary record kind `names.index`), each
    /// pointing (`points_at`) at the start of one of the data section's records of the kind
    /// `names.target`, `targets`: an index must point at one, at most one index at each, and
    /// `check` compares an index with its target. When the summary has indexes of the kind,
    /// every target must have one.
    fn resolve<I, T: AtOffset>(
        &self,
        names: IndexNames,
        indexes: &[(u64, I)],
        points_at: impl Fn(&I) -> u64,
        targets: &[T],
        check: impl Fn(&I, &T) -> Result<(), String>,
    ) -> Res<()> {
        // Looked up by offset: a forged summary may hold many.
        let at: HashMap<u64, usize> = targets
            .iter()
            .enumerate()
            .map(|(i, t)| (t.offset(), i))
            .collect();
        let mut seen = vec![false; targets.len()];
        for (off, index) in indexes {
            let bad = |p: String| self.r.bad_summary(names.index, *off, p);
            let Some(&i) = at.get(&points_at(index)) else {
                return Err(bad(format!(
                    "points at byte {}, where no {} record starts (the file has {} bytes)",
                    points_at(index),
                    names.target,
                    self.r.size
                )));
            };
            let t = &targets[i];
            if std::mem::replace(&mut seen[i], true) {
                return Err(bad(format!(
                    "indexes the {} at byte {} a second time",
                    names.target,
                    t.offset()
                )));
            }
            check(index, t).map_err(bad)?;
        }
        let (Some((first, _)), Some(i)) = (indexes.first(), seen.iter().position(|x| !x)) else {
            return Ok(());
        };
        let problem = match names.plural {
            Some(plural) => format!(
                "{} {} indexes for {} {plural}",
                indexes.len(),
                names.target,
                targets.len()
            ),
            None => format!(
                "no {} for the {} at byte {}",
                names.index,
                names.target,
                targets[i].offset()
            ),
        };
        Err(self.r.bad_summary(names.index, *first, problem))
    }

    /// Chunk indexes: one per chunk, each equal to what it indexes.
    fn check_chunk_indexes(&self, s: &Summary) -> Res<()> {
        self.resolve(
            IndexNames {
                index: "chunk index",
                target: "chunk",
                plural: None,
            },
            &s.chunk_indexes,
            |ci| ci.chunk_start_offset,
            &self.chunks,
            chunk_index_matches,
        )
    }

    /// Attachment indexes: one per attachment, each equal to what it indexes.
    fn check_attachment_indexes(&self, s: &Summary) -> Res<()> {
        self.resolve(
            IndexNames {
                index: "attachment index",
                target: "attachment",
                plural: Some("attachments"),
            },
            &s.attachment_indexes,
            |ai| ai.offset,
            &self.attachments,
            |ai, a| {
                let h = &a.record.header;
                let data_size = a.record.size;
                if ai.length != a.length
                    || ai.log_time != h.log_time
                    || ai.create_time != h.create_time
                    || ai.data_size != data_size
                    || ai.name != h.name
                    || ai.media_type != h.media_type
                {
                    return Err(format!(
                        "declares '{}' ({}, {} data bytes, record length {}, times {} / {}) for \
                         the attachment at byte {}, which is '{}' ({}, {data_size} data bytes, \
                         record length {}, times {} / {})",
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
                    ));
                }
                Ok(())
            },
        )
    }

    /// Metadata indexes: one per metadata record, each equal to what it indexes.
    fn check_metadata_indexes(&self, s: &Summary) -> Res<()> {
        self.resolve(
            IndexNames {
                index: "metadata index",
                target: "metadata",
                plural: Some("metadata records"),
            },
            &s.metadata_indexes,
            |mi| mi.offset,
            &self.metadata,
            |mi, m| match mi.length == m.length && mi.name == m.record.name {
                true => Ok(()),
                false => Err(format!(
                    "declares '{}' of record length {} for the metadata at byte {}, which is \
                     '{}' of record length {}",
                    mi.name, mi.length, m.offset, m.record.name, m.length
                )),
            },
        )
    }

    /// Summary offsets: each group a run of records of its opcode, all of them.
    fn check_summary_offsets(&self, s: &Summary) -> Res<()> {
        let records = &s.records;
        let mut groups = Vec::new();
        for (off, so) in &s.summary_offsets {
            let bad = |p: String| self.r.bad_summary("summary offset", *off, p);
            let name = record_name(so.group_opcode);
            if groups.contains(&so.group_opcode) {
                return Err(bad(format!("a second group of {name} records")));
            }
            groups.push(so.group_opcode);
            let Ok(first) = records.binary_search_by_key(&so.group_start, |r| r.offset) else {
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
                if r.opcode != so.group_opcode {
                    return Err(bad(format!(
                        "its group of {name} records (bytes {} + {}) holds a {} record at byte {}",
                        so.group_start,
                        so.group_length,
                        record_name(r.opcode),
                        r.offset
                    )));
                }
                len += r.length;
                n += 1;
            }
            let all = records
                .iter()
                .filter(|r| r.opcode == so.group_opcode)
                .count();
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

/// A record of the data section that an index points at by its file offset.
trait AtOffset {
    /// File offset of the record.
    fn offset(&self) -> u64;
}

impl<T> AtOffset for Indexed<T> {
    fn offset(&self) -> u64 {
        self.offset
    }
}

impl AtOffset for ChunkSeen {
    fn offset(&self) -> u64 {
        self.offset
    }
}

/// The names of an index kind, for messages: the summary record, the record it indexes, and
/// (when a missing index is told as a count) the plural of what it indexes.
struct IndexNames {
    index: &'static str,
    target: &'static str,
    plural: Option<&'static str>,
}

/// Whether the chunk index `ci` equals the chunk `c` in every field; otherwise what differs.
fn chunk_index_matches(ci: &ChunkIndex, c: &ChunkSeen) -> Result<(), String> {
    let h = &c.header;
    let num = |field, claimed: u64, found: u64| (field, claimed.to_string(), found.to_string());
    let quoted = |s: &str| format!("'{s}'");
    let offsets = (
        format!("{:?}", ci.message_index_offsets),
        format!("{:?}", c.message_indexes),
    );
    let fields = [
        num("chunk_length", ci.chunk_length, c.length),
        num(
            "message_start_time",
            ci.message_start_time,
            h.message_start_time,
        ),
        num("message_end_time", ci.message_end_time, h.message_end_time),
        (
            "compression",
            quoted(&ci.compression),
            quoted(&h.compression),
        ),
        num("compressed_size", ci.compressed_size, h.compressed_size),
        num(
            "uncompressed_size",
            ci.uncompressed_size,
            h.uncompressed_size,
        ),
        ("message_index_offsets", offsets.0, offsets.1),
        num(
            "message_index_length",
            ci.message_index_length,
            c.message_index_length,
        ),
    ];
    let diffs: Vec<String> = fields
        .into_iter()
        .filter(|(_, claimed, found)| claimed != found)
        .map(|(field, claimed, found)| format!("{field} {claimed} (the chunk has {found})"))
        .collect();
    match diffs.is_empty() {
        true => Ok(()),
        false => Err(format!(
            "for the chunk at byte {} declares {}",
            c.offset,
            diffs.join(", ")
        )),
    }
}
