//! One parser per record kind: a record body (already bounded by the reader) becomes the
//! `mcap` crate's typed record, each field checked by [`Fields`] against the bytes left, and
//! a whole-body record is refused if bytes are left over. A record is parsed once, here, where
//! it stands (data section, chunk or summary); what it must agree with is checked on the typed
//! record by the caller. The crate's own parser (`mcap::parse_record`, through binrw) is not
//! used: it reserves a string's declared length before checking that the bytes are there, so
//! a forged length would reach an allocation of up to 4 GiB.

use super::fields::{entries, le_u64, Fields};
use mcap::records::{
    op, AttachmentHeader, AttachmentIndex, Channel, ChunkHeader, ChunkIndex, DataEnd, Footer,
    Header, MessageHeader, MessageIndex, MessageIndexEntry, Metadata, MetadataIndex, Statistics,
    SummaryOffset,
};
use mcap::Schema;
use std::borrow::Cow;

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

/// Parses a whole body with `parse`, refusing bytes left over after it.
fn whole<'a, T>(
    body: &'a [u8],
    parse: impl FnOnce(&mut Fields<'a>) -> Result<T, String>,
) -> Result<T, String> {
    let mut f = Fields::new(body);
    let record = parse(&mut f)?;
    f.end()?;
    Ok(record)
}

/// A header record.
pub(super) fn header(body: &[u8]) -> Result<Header, String> {
    whole(body, |f| {
        Ok(Header {
            profile: f.string("profile")?,
            library: f.string("library")?,
        })
    })
}

/// A schema record (its data borrowed from `body`). ID 0 is not refused here: it means "no
/// schema", which the data section refuses and the summary reports as undefined.
pub(super) fn schema(body: &[u8]) -> Result<Schema<'_>, String> {
    whole(body, |f| {
        Ok(Schema {
            id: f.u16("id")?,
            name: f.string("name")?,
            encoding: f.string("encoding")?,
            data: Cow::Borrowed(f.bytes32("data")?),
        })
    })
}

/// A channel record, its schema still an ID.
pub(super) fn channel(body: &[u8]) -> Result<Channel, String> {
    whole(body, |f| {
        Ok(Channel {
            id: f.u16("id")?,
            schema_id: f.u16("schema_id")?,
            topic: f.string("topic")?,
            message_encoding: f.string("message_encoding")?,
            metadata: f.string_map("metadata")?,
        })
    })
}

/// A message record: its header and its data.
pub(super) fn message(body: &[u8]) -> Result<(MessageHeader, &[u8]), String> {
    let mut f = Fields::new(body);
    let header = MessageHeader {
        channel_id: f.u16("channel_id")?,
        sequence: f.u32("sequence")?,
        log_time: f.u64("log_time")?,
        publish_time: f.u64("publish_time")?,
    };
    Ok((header, f.rest()))
}

/// The header at the front of a chunk record's body; `f` is left at its compressed records.
pub(super) fn chunk_header(f: &mut Fields<'_>) -> Result<ChunkHeader, String> {
    Ok(ChunkHeader {
        message_start_time: f.u64("message_start_time")?,
        message_end_time: f.u64("message_end_time")?,
        uncompressed_size: f.u64("uncompressed_size")?,
        uncompressed_crc: f.u32("uncompressed_crc")?,
        compression: f.string("compression")?,
        compressed_size: f.u64("compressed_size")?,
    })
}

/// A message index record.
pub(super) fn message_index(body: &[u8]) -> Result<MessageIndex, String> {
    let mut f = Fields::new(body);
    let channel_id = f.u16("channel_id")?;
    let b = f.bytes32("records")?;
    f.end()?;
    let records = entries(b, "records", 16, |e| MessageIndexEntry {
        log_time: le_u64(&e[..8]),
        offset: le_u64(&e[8..]),
    })?;
    Ok(MessageIndex {
        channel_id,
        records,
    })
}

/// The front of an attachment record's body: its header and the size of its data; `f` is
/// left at the data.
pub(super) fn attachment_head(f: &mut Fields<'_>) -> Result<(AttachmentHeader, u64), String> {
    let header = AttachmentHeader {
        log_time: f.u64("log_time")?,
        create_time: f.u64("create_time")?,
        name: f.string("name")?,
        media_type: f.string("media_type")?,
    };
    Ok((header, f.u64("data_size")?))
}

/// A metadata record.
pub(super) fn metadata(body: &[u8]) -> Result<Metadata, String> {
    whole(body, |f| {
        Ok(Metadata {
            name: f.string("name")?,
            metadata: f.string_map("metadata")?,
        })
    })
}

/// A data end record.
pub(super) fn data_end(body: &[u8]) -> Result<DataEnd, String> {
    whole(body, |f| {
        Ok(DataEnd {
            data_section_crc: f.u32("data_section_crc")?,
        })
    })
}

/// A footer record.
pub(super) fn footer(body: &[u8]) -> Result<Footer, String> {
    whole(body, |f| {
        Ok(Footer {
            summary_start: f.u64("summary_start")?,
            summary_offset_start: f.u64("summary_offset_start")?,
            summary_crc: f.u32("summary_crc")?,
        })
    })
}

/// A statistics record.
pub(super) fn statistics(body: &[u8]) -> Result<Statistics, String> {
    whole(body, |f| {
        Ok(Statistics {
            message_count: f.u64("message_count")?,
            schema_count: f.u16("schema_count")?,
            channel_count: f.u32("channel_count")?,
            attachment_count: f.u32("attachment_count")?,
            metadata_count: f.u32("metadata_count")?,
            chunk_count: f.u32("chunk_count")?,
            message_start_time: f.u64("message_start_time")?,
            message_end_time: f.u64("message_end_time")?,
            channel_message_counts: f.id_map("channel_message_counts")?,
        })
    })
}

/// A chunk index record.
pub(super) fn chunk_index(body: &[u8]) -> Result<ChunkIndex, String> {
    whole(body, |f| {
        Ok(ChunkIndex {
            message_start_time: f.u64("message_start_time")?,
            message_end_time: f.u64("message_end_time")?,
            chunk_start_offset: f.u64("chunk_start_offset")?,
            chunk_length: f.u64("chunk_length")?,
            message_index_offsets: f.id_map("message_index_offsets")?,
            message_index_length: f.u64("message_index_length")?,
            compression: f.string("compression")?,
            compressed_size: f.u64("compressed_size")?,
            uncompressed_size: f.u64("uncompressed_size")?,
        })
    })
}

/// An attachment index record.
pub(super) fn attachment_index(body: &[u8]) -> Result<AttachmentIndex, String> {
    whole(body, |f| {
        Ok(AttachmentIndex {
            offset: f.u64("offset")?,
            length: f.u64("length")?,
            log_time: f.u64("log_time")?,
            create_time: f.u64("create_time")?,
            data_size: f.u64("data_size")?,
            name: f.string("name")?,
            media_type: f.string("media_type")?,
        })
    })
}

/// A metadata index record.
pub(super) fn metadata_index(body: &[u8]) -> Result<MetadataIndex, String> {
    whole(body, |f| {
        Ok(MetadataIndex {
            offset: f.u64("offset")?,
            length: f.u64("length")?,
            name: f.string("name")?,
        })
    })
}

/// A summary offset record.
pub(super) fn summary_offset(body: &[u8]) -> Result<SummaryOffset, String> {
    whole(body, |f| {
        Ok(SummaryOffset {
            group_opcode: f.u8("group_opcode")?,
            group_start: f.u64("group_start")?,
            group_length: f.u64("group_length")?,
        })
    })
}
