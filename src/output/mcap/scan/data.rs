//! The records of the data section and of chunks, checked against what came before them:
//! schemas and channels defined once (a repeat must be identical), messages on defined
//! channels, message indexes that list exactly the messages of the chunk they follow,
//! attachments streamed through their CRC, metadata. Each record is parsed once
//! ([`records`](super::records)) and what it must agree with is compared on the typed record.

use super::fields::Fields;
use super::reader::{PIECE, PREFIX};
use super::records;
use super::scanner::{Indexed, Res, Scanner};
use super::MAX_RETAINED;
use super::{Damage, Location, ScannedAttachment, ScannedChannel, Source, MAX_KEPT_ATTACHMENT};
use mcap::records::{op, AttachmentHeader};
use mcap::{Channel, Schema};
use std::borrow::Cow;
use std::sync::Arc;

/// A channel as the record that defines it (its schema as an ID), for comparing a repeated
/// definition with the first.
pub(super) fn channel_record(c: &Channel<'_>) -> mcap::records::Channel {
    mcap::records::Channel {
        id: c.id,
        schema_id: c.schema.as_ref().map_or(0, |s| s.id),
        topic: c.topic.clone(),
        message_encoding: c.message_encoding.clone(),
        metadata: c.metadata.clone(),
    }
}

/// A schema that owns its data.
pub(super) fn owned(s: Schema<'_>) -> Schema<'static> {
    Schema {
        id: s.id,
        name: s.name,
        encoding: s.encoding,
        data: Cow::Owned(s.data.into_owned()),
    }
}

impl<S: Source + ?Sized> Scanner<'_, '_, '_, S> {
    /// A schema record at `at`.
    pub(super) fn schema(&mut self, at: Location, body: &[u8]) -> Res<()> {
        let schema = records::schema(body)
            .and_then(|s| match s.id {
                0 => Err("schema ID 0 is reserved for \"no schema\"".to_string()),
                _ => Ok(s),
            })
            .map_err(|e| self.r.bad_record(op::SCHEMA, at, e))?;
        let id = schema.id;
        match self.schemas.get(&id) {
            Some(s) if **s != schema => Err(self.r.bad_record(
                op::SCHEMA,
                at,
                format!("redefines schema {id} ('{}') differently", s.name),
            )),
            Some(_) => Ok(()),
            None => {
                self.retain(body.len() as u64, op::SCHEMA, at)?;
                self.schemas.insert(id, Arc::new(owned(schema)));
                Ok(())
            }
        }
    }

    /// A channel record at `at`.
    pub(super) fn channel(&mut self, at: Location, body: &[u8]) -> Res<()> {
        let c = records::channel(body).map_err(|e| self.r.bad_record(op::CHANNEL, at, e))?;
        let schema = match c.schema_id {
            0 => None,
            s => Some(self.schemas.get(&s).cloned().ok_or_else(|| {
                self.r.bad_record(
                    op::CHANNEL,
                    at,
                    format!(
                        "channel {} ('{}') uses schema {s}, which is not defined before it",
                        c.id, c.topic
                    ),
                )
            })?),
        };
        match self.channels.get(&c.id) {
            Some(d) if channel_record(&d.channel) != c => Err(self.r.bad_record(
                op::CHANNEL,
                at,
                format!(
                    "redefines channel {} ('{}') differently",
                    c.id, d.channel.topic
                ),
            )),
            Some(_) => Ok(()),
            None => {
                self.retain(body.len() as u64, op::CHANNEL, at)?;
                let channel = Channel {
                    id: c.id,
                    topic: c.topic,
                    schema,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                };
                self.channels.insert(
                    c.id,
                    ScannedChannel {
                        channel: Arc::new(channel),
                        message_count: 0,
                    },
                );
                Ok(())
            }
        }
    }

    /// A message; `chunk_offset` is its offset in the uncompressed records of its chunk.
    pub(super) fn message(
        &mut self,
        at: Location,
        body: &[u8],
        chunk_offset: Option<u64>,
    ) -> Res<()> {
        let (h, data) =
            records::message(body).map_err(|e| self.r.bad_record(op::MESSAGE, at, e))?;
        let Some(ch) = self.channels.get_mut(&h.channel_id) else {
            return Err(self.r.bad_record(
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

    /// After a chunk's message indexes: every channel with messages in it must have one.
    pub(super) fn close_chunk(&mut self) -> Res<()> {
        let Some(open) = self.open_chunk.take() else {
            return Ok(());
        };
        let c = &self.chunks[open.index];
        if c.message_indexes.is_empty() {
            return Ok(()); // message indexes are optional
        }
        for (ch, n) in &open.counts {
            if !c.message_indexes.contains_key(ch) {
                return Err(self.r.bad_record(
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

    /// A message index record at `start`, of `length` bytes: it must follow a chunk and list
    /// exactly that chunk's messages on its channel.
    pub(super) fn message_index(&mut self, start: u64, length: u64, body: &[u8]) -> Res<()> {
        let at = Location::File(start);
        let bad = |s: &Self, p: String| s.r.bad_record(op::MESSAGE_INDEX, at, p);
        let index = records::message_index(body).map_err(|e| bad(self, e))?;
        let channel = index.channel_id;
        let entries = index.records;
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
    pub(super) fn attachment(&mut self, start: u64, len: u64) -> Res<()> {
        let at = Location::File(start);
        let body_at = start + PREFIX as u64;
        let head = self.r.bytes_at(body_at, len.min(PIECE))?;
        let (header, data_at, n) = self.attachment_layout(at, len, &head)?;
        // The record's prefix, as the framing read it, continues the data section's CRC.
        let mut prefix = [op::ATTACHMENT; PREFIX];
        prefix[1..].copy_from_slice(&len.to_le_bytes());
        self.data_crc.feed(start, &prefix);
        self.data_crc.feed(body_at, &head);
        let covered = data_at + n;
        let mut crc_bytes = [0u8; 4];
        self.r.read_at(body_at + covered, &mut crc_bytes)?;
        let crc = u32::from_le_bytes(crc_bytes);
        let keep = n <= MAX_KEPT_ATTACHMENT
            && self.retained.saturating_add(n).saturating_add(PIECE) <= MAX_RETAINED;
        let mut data = keep.then(|| Vec::with_capacity(n as usize));
        // Without a CRC to check, the bytes of an attachment not kept are not read at all.
        let read_to = if crc != 0 || keep { covered } else { 0 };
        let found = self.stream_attachment(body_at, &head, data_at, read_to, data.as_mut())?;
        self.data_crc.feed(body_at + covered, &crc_bytes);
        if crc != 0 && found != crc {
            return Err(self.r.damage(Damage::Crc {
                what: format!("attachment '{}' at byte {start}", header.name),
                expected: crc,
                found,
            }));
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

    /// The header of the attachment record at `at` of `len` body bytes, from `head` (its
    /// first [`PIECE`] bytes), where its data starts in the body and its size: the data, then
    /// a 4-byte CRC, then nothing (the checks [`Fields`] would make on the whole body).
    fn attachment_layout(
        &self,
        at: Location,
        len: u64,
        head: &[u8],
    ) -> Res<(AttachmentHeader, u64, u64)> {
        let bad = |e: String| self.r.bad_record(op::ATTACHMENT, at, e);
        let mut f = Fields::new(head);
        let (header, n) = records::attachment_head(&mut f).map_err(|e| {
            bad(match len > PIECE {
                true => format!(
                    "its name and media type take more than the first {PIECE} bytes of the \
                     record ({e})"
                ),
                false => e,
            })
        })?;
        let data_at = f.consumed() as u64;
        let left = len - data_at;
        if n > left {
            return Err(bad(format!(
                "field 'data' needs {n} bytes, only {left} are left in the record"
            )));
        }
        match left - n {
            4 => Ok((header, data_at, n)),
            r if r < 4 => Err(bad(format!(
                "field 'crc' needs 4 bytes, only {r} are left in the record"
            ))),
            r => Err(bad(format!(
                "{} bytes left over after the last field",
                r - 4
            ))),
        }
    }

    /// Reads the first `read_to` bytes of the attachment body at `body_at` (whose first
    /// bytes are `head`) a [`PIECE`] at a time, feeding the data section's CRC and adding the
    /// bytes from `data_at` on to `data`; returns their CRC.
    fn stream_attachment(
        &mut self,
        body_at: u64,
        head: &[u8],
        data_at: u64,
        read_to: u64,
        mut data: Option<&mut Vec<u8>>,
    ) -> Res<u32> {
        let mut hasher = crc32fast::Hasher::new();
        let mut piece = Vec::new();
        let mut pos = 0u64;
        while pos < read_to {
            let m = PIECE.min(read_to - pos);
            let bytes: &[u8] = if pos + m <= head.len() as u64 {
                &head[pos as usize..(pos + m) as usize]
            } else {
                piece.resize(m as usize, 0);
                self.r.read_at(body_at + pos, &mut piece)?;
                &piece
            };
            hasher.update(bytes);
            self.data_crc.feed(body_at + pos, bytes);
            if let Some(d) = data.as_mut() {
                let lo = data_at.saturating_sub(pos).min(m) as usize;
                d.extend_from_slice(&bytes[lo..]);
            }
            pos += m;
        }
        Ok(hasher.finalize())
    }

    /// A metadata record at `start`, of `length` bytes.
    pub(super) fn metadata(&mut self, start: u64, length: u64, body: &[u8]) -> Res<()> {
        let at = Location::File(start);
        let m = records::metadata(body).map_err(|e| self.r.bad_record(op::METADATA, at, e))?;
        self.retain(body.len() as u64, op::METADATA, at)?;
        self.metadata.push(Indexed {
            offset: start,
            length,
            record: m,
        });
        Ok(())
    }
}
