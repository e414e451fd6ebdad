//! Chunk decoding with its decompression budget. A chunk's header is checked before anything
//! is decompressed (its sizes consistent, at most [`MAX_CHUNK_UNCOMPRESSED`] declared, within
//! what is left of the file's [`decompression_budget`](super::decompression_budget)); it is
//! then decompressed into exactly what it declares by the `mcap` crate's streaming reader,
//! which checks the chunk's CRC before it yields a record. The reader is given freefloat's
//! own zstd decoder ([`ZstdDecoder`]) so that why decompression stopped (zstd refused the
//! data, or the data ran out) reaches the scan as a type, not as a message to match.

use super::fields::Fields;
use super::reader::{frame_slice, SliceFrame, PREFIX};
use super::records::{self, record_name};
use super::scanner::{ChunkSeen, OpenChunk, Res, Scanner};
use super::{
    Damage, Location, Source, DECOMPRESSION_FLOOR, DECOMPRESSION_RATIO, MAX_CHUNK_UNCOMPRESSED,
};
use crate::output::mcap::LogError;
use mcap::records::{op, ChunkHeader};
use mcap::sans_io::decompressor::{DecompressResult, Decompressor};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{McapError, McapResult};
use std::collections::BTreeMap;
use zstd::zstd_safe::{get_error_name, DCtx, InBuffer, OutBuffer, ResetDirective, SafeResult};

impl<S: Source + ?Sized> Scanner<'_, '_, '_, S> {
    /// A chunk record: `record` is the whole record, its prefix included, of `length` bytes.
    pub(super) fn chunk(&mut self, start: u64, length: u64, record: &[u8]) -> Res<()> {
        let at = Location::File(start);
        let mut f = Fields::new(&record[PREFIX..]);
        let h = records::chunk_header(&mut f).map_err(|e| self.r.bad_record(op::CHUNK, at, e))?;
        let compressed = f.rest();
        self.check_chunk_sizes(start, &h, compressed.len())?;
        self.open_chunk = Some(OpenChunk {
            index: self.chunks.len(),
            ..Default::default()
        });
        self.chunk_times = None;
        match h.compression.as_str() {
            "" => self.plain_chunk(start, &h, compressed)?,
            "zstd" => {
                self.spend_budget(start, &h)?;
                self.zstd_chunk(start, record, &h)?;
            }
            other => {
                return Err(self.r.refuse(
                    start,
                    format!(
                        "compression '{other}' is not supported (freefloat writes zstd chunks)"
                    ),
                ))
            }
        }
        if let Some((a, b)) = self.chunk_times {
            if (a, b) != (h.message_start_time, h.message_end_time) {
                return Err(self.r.bad_record(
                    op::CHUNK,
                    at,
                    format!(
                        "its header declares messages from log time {} to {} ns, its messages \
                         span {a} to {b} ns",
                        h.message_start_time, h.message_end_time
                    ),
                ));
            }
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

    /// The chunk's header against its record (`stored` compressed bytes) and the cap on what
    /// one chunk may declare.
    fn check_chunk_sizes(&self, start: u64, h: &ChunkHeader, stored: usize) -> Res<()> {
        if stored as u64 != h.compressed_size {
            return Err(self.r.bad_record(
                op::CHUNK,
                Location::File(start),
                format!(
                    "its header declares {} compressed bytes, the record holds {stored}",
                    h.compressed_size
                ),
            ));
        }
        if h.uncompressed_size > MAX_CHUNK_UNCOMPRESSED {
            return Err(self.r.refuse(
                start,
                format!(
                    "declares {} uncompressed bytes, more than the {MAX_CHUNK_UNCOMPRESSED} bytes \
                 a chunk may hold: refused before decompressing",
                    h.uncompressed_size
                ),
            ));
        }
        Ok(())
    }

    /// Counts the chunk's declared uncompressed size against the file's budget, refusing it
    /// before it is decompressed if the file's total would pass it.
    fn spend_budget(&mut self, start: u64, h: &ChunkHeader) -> Res<()> {
        let total = self
            .stats
            .decompressed_bytes
            .saturating_add(h.uncompressed_size);
        if total > self.budget {
            return Err(self.r.refuse(
                start,
                format!(
                    "its {} uncompressed bytes would bring the file's decompressed total to \
                     {total} bytes, more than the {} bytes allowed for a file of {} bytes \
                     (max({DECOMPRESSION_FLOOR}, {DECOMPRESSION_RATIO} x its size)): refused \
                     before decompressing",
                    h.uncompressed_size, self.budget, self.r.size
                ),
            ));
        }
        self.stats.decompressed_bytes = total;
        self.stats.chunks_decompressed += 1;
        Ok(())
    }

    /// An uncompressed chunk's `records`: its CRC, then its records one by one.
    fn plain_chunk(&mut self, start: u64, h: &ChunkHeader, records: &[u8]) -> Res<()> {
        if h.uncompressed_size != h.compressed_size {
            return Err(self.r.refuse(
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
                return Err(self.r.damage(Damage::Crc {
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
                SliceFrame::End => return Ok(()),
                SliceFrame::Record { opcode, body, end } => {
                    self.chunk_record(start, pos as u64, opcode, body)?;
                    pos = end;
                }
                SliceFrame::Cut { opcode } => {
                    return Err(self.r.bad_record(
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

    /// A record inside a chunk.
    fn chunk_record(&mut self, chunk: u64, offset: u64, opcode: u8, body: &[u8]) -> Res<()> {
        self.stats.records += 1;
        let at = Location::Chunk { chunk, offset };
        match opcode {
            op::SCHEMA => self.schema(at, body),
            op::CHANNEL => self.channel(at, body),
            op::MESSAGE => self.message(at, body, Some(offset)),
            _ => Err(self.r.bad_record(
                opcode,
                at,
                format!(
                    "opcode {opcode:#04x}: a chunk holds only schema, channel and message records"
                ),
            )),
        }
    }

    /// Decompresses a zstd chunk whose header has been checked (sizes consistent, declared
    /// uncompressed size within the limits) with the `mcap` crate's streaming reader, fed
    /// this one chunk record: it decompresses exactly the declared size, checks the CRC
    /// before yielding any record (`prevalidate_chunk_crcs`), and bounds every record inside
    /// by `record_length_limit`. One reader (and one zstd context) serves all the chunks of
    /// a file: between chunks it waits for the next record, which is the next chunk.
    fn zstd_chunk(&mut self, start: u64, record: &[u8], h: &ChunkHeader) -> Res<()> {
        let mut reader = match self.zstd.take() {
            Some(reader) => reader,
            None => chunk_reader().map_err(|e| self.zstd_error(start, h, e))?,
        };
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
            return Err(self.r.refuse(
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

    /// The error for a zstd chunk the reader stopped at with `e`.
    fn zstd_error(&self, start: u64, h: &ChunkHeader, e: McapError) -> LogError {
        let n = h.uncompressed_size;
        let problem = match ZstdStop::of(&e) {
            Some(ZstdStop::Refused(name)) => format!("zstd: {name}"),
            Some(ZstdStop::Exhausted) => {
                format!("its zstd data end before the {n} uncompressed bytes its header declares")
            }
            None => match e {
                McapError::BadChunkCrc { saved, calculated } => {
                    return self.r.damage(Damage::Crc {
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
                    "a {} record inside declares {len} bytes, more than the chunk's {n} \
                     uncompressed bytes",
                    record_name(opcode)
                ),
                // The reader's own checks of what the decoder reports.
                McapError::DecompressionError(m) => format!("zstd: {m}"),
                other => format!("cannot decompress: {other}"),
            },
        };
        self.r.refuse(start, problem)
    }
}

/// The reader that decompresses one chunk record at a time (see `Scanner::zstd_chunk`),
/// with [`ZstdDecoder`] for zstd chunks.
fn chunk_reader() -> McapResult<LinearReader> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(MAX_CHUNK_UNCOMPRESSED as usize),
    );
    reader.add_decompressor(ZstdDecoder::default())?;
    Ok(reader)
}

/// Why [`ZstdDecoder`] stopped a chunk: carried to the scan inside the [`McapError::Io`] the
/// reader passes on, and told apart there by type.
#[derive(Debug, thiserror::Error)]
enum ZstdStop {
    /// zstd refused the data: its error name.
    #[error("zstd: {0}")]
    Refused(&'static str),
    /// Every compressed byte was passed in and no more output came, before the chunk's
    /// declared uncompressed size was reached.
    #[error("the zstd data end before the declared size")]
    Exhausted,
}

impl ZstdStop {
    /// The stop inside `e`, if the decoder made it.
    fn of(e: &McapError) -> Option<&ZstdStop> {
        match e {
            McapError::Io(io) => io.get_ref()?.downcast_ref(),
            _ => None,
        }
    }

    fn into_error(self) -> McapError {
        McapError::Io(std::io::Error::other(self))
    }
}

/// zstd's result, its error as a [`ZstdStop`].
fn zstd_result(r: SafeResult) -> McapResult<usize> {
    r.map_err(|code| ZstdStop::Refused(get_error_name(code)).into_error())
}

/// freefloat's zstd chunk decoder for the `mcap` crate's reader: zstd's streaming decoder
/// (as the crate's built-in one), whose stops are typed ([`ZstdStop`]).
#[derive(Default)]
struct ZstdDecoder {
    /// Created on first use.
    stream: Option<DCtx<'static>>,
    /// zstd's hint of the input it wants next \[bytes\].
    need: usize,
}

impl ZstdDecoder {
    fn stream(&mut self) -> McapResult<&mut DCtx<'static>> {
        if self.stream.is_none() {
            let mut stream = DCtx::create();
            zstd_result(stream.init())?;
            self.stream = Some(stream);
        }
        Ok(self.stream.get_or_insert_with(DCtx::create))
    }
}

impl Decompressor for ZstdDecoder {
    fn next_read_size(&self) -> usize {
        self.need
    }

    fn decompress(&mut self, src: &[u8], dst: &mut [u8]) -> McapResult<DecompressResult> {
        let stream = self.stream()?;
        let mut input = InBuffer::around(src);
        let mut output = OutBuffer::around(dst);
        let need = zstd_result(stream.decompress_stream(&mut output, &mut input))?;
        let (consumed, wrote) = (input.pos, output.pos());
        // The reader passes no input only once every compressed byte of the chunk was passed
        // in; if nothing more comes out, the data end short of the declared size.
        if src.is_empty() && wrote == 0 {
            return Err(ZstdStop::Exhausted.into_error());
        }
        self.need = need;
        Ok(DecompressResult { consumed, wrote })
    }

    fn reset(&mut self) -> McapResult<()> {
        self.need = 0;
        if let Some(stream) = self.stream.as_mut() {
            zstd_result(stream.reset(ResetDirective::SessionOnly))?;
        }
        Ok(())
    }

    fn name(&self) -> &'static str {
        "zstd"
    }
}

#[cfg(test)]
mod tests {
    //! Why a zstd chunk stopped reaches the scan as a [`ZstdStop`], so each cause keeps its
    //! own message: a frame cut short, data zstd refuses, and a whole frame, on a log of one
    //! chunk built byte by byte.

    use super::super::{scan, Damage, ScanStats};
    use crate::output::mcap::LogError;
    use mcap::MAGIC;
    use std::path::Path;

    fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut r = vec![opcode];
        r.extend_from_slice(&(body.len() as u64).to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    fn string(s: &str) -> Vec<u8> {
        let mut b = (s.len() as u32).to_le_bytes().to_vec();
        b.extend_from_slice(s.as_bytes());
        b
    }

    /// A channel (ID 1, no schema) and a message on it at log time 7: 62 bytes.
    fn records() -> Vec<u8> {
        let mut channel = [1u16.to_le_bytes(), 0u16.to_le_bytes()].concat();
        channel.extend([string("/t"), string("x"), 0u32.to_le_bytes().to_vec()].concat());
        let mut message = [1u16.to_le_bytes().to_vec(), 0u32.to_le_bytes().to_vec()].concat();
        message.extend([7u64.to_le_bytes(), 7u64.to_le_bytes()].concat());
        message.extend_from_slice(b"abc");
        [record(0x04, &channel), record(0x05, &message)].concat()
    }

    /// A zstd frame (RFC 8878: no content size, a 1 KiB window) of one raw block holding
    /// `data`, the last block of the frame if `last`.
    fn raw_frame(data: &[u8], last: bool) -> Vec<u8> {
        let mut f = vec![0x28, 0xb5, 0x2f, 0xfd, 0x00, 0x00];
        let block = (data.len() as u32) << 3 | u32::from(last);
        f.extend_from_slice(&block.to_le_bytes()[..3]);
        f.extend_from_slice(data);
        f
    }

    /// A log of one zstd chunk (at byte 26) holding `compressed`, declaring `uncompressed`
    /// bytes and no CRC.
    fn log(compressed: &[u8], uncompressed: u64) -> Vec<u8> {
        let mut chunk = [7u64.to_le_bytes(), 7u64.to_le_bytes()].concat();
        chunk.extend_from_slice(&uncompressed.to_le_bytes());
        chunk.extend_from_slice(&0u32.to_le_bytes());
        chunk.extend(string("zstd"));
        chunk.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
        chunk.extend_from_slice(compressed);
        let header = [string(""), string("t")].concat();
        [
            MAGIC.to_vec(),
            record(0x01, &header),
            record(0x06, &chunk),
            record(0x0f, &0u32.to_le_bytes()),
            record(0x02, &[0u8; 20]),
            MAGIC.to_vec(),
        ]
        .concat()
    }

    fn problem(bytes: &[u8]) -> String {
        let r = scan(
            Path::new("t.mcap"),
            bytes,
            &mut |_, _, _| Ok(()),
            &mut ScanStats::default(),
        );
        match r {
            Err(LogError::Damaged {
                damage:
                    Damage::Chunk {
                        offset: 26,
                        problem,
                    },
                ..
            }) => problem,
            other => panic!("expected a chunk refused at byte 26, got {other:?}"),
        }
    }

    #[test]
    fn a_frame_cut_short_is_data_that_end_before_the_declared_size() {
        let r = records();
        // The block declares 62 bytes; 20 are there.
        let cut = &raw_frame(&r, true)[..6 + 3 + 20];
        let p = problem(&log(cut, r.len() as u64));
        assert_eq!(
            p,
            "its zstd data end before the 62 uncompressed bytes its header declares"
        );
        // A whole frame that holds fewer bytes than declared ends the same way; so does one
        // whose last block is still to come.
        let p = problem(&log(&raw_frame(&r, true), r.len() as u64 + 5));
        assert_eq!(
            p,
            "its zstd data end before the 67 uncompressed bytes its header declares"
        );
        let p = problem(&log(&raw_frame(&r, false), r.len() as u64 + 5));
        assert_eq!(
            p,
            "its zstd data end before the 67 uncompressed bytes its header declares"
        );
    }

    #[test]
    fn data_zstd_refuses_is_named_by_zstd() {
        let p = problem(&log(b"garbage!garbage!", 50));
        assert_eq!(p, "zstd: Unknown frame descriptor");
    }

    #[test]
    fn a_whole_frame_of_the_declared_size_is_read() {
        let r = records();
        let bytes = log(&raw_frame(&r, true), r.len() as u64);
        let mut messages = 0;
        let scan = scan(
            Path::new("t.mcap"),
            &bytes[..],
            &mut |_, h, data| {
                messages += 1;
                assert_eq!((h.log_time, data), (7, &b"abc"[..]));
                Ok(())
            },
            &mut ScanStats::default(),
        );
        assert!(scan.is_ok(), "{scan:?}");
        assert_eq!(messages, 1);
    }
}
