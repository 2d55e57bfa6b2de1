//! The MCAP file writer behind [`super::McapLogger`]: records, chunks,
//! indexes and the summary section (MCAP format version 0, the spec's
//! record layouts).
//!
//! The file has the records `mcap::Writer` 0.26 writes with chunking on,
//! in the same order: magic, header; schemas and channels inside the chunk
//! that is open when they are added; metadata records between chunks; after
//! each chunk its message indexes (one per channel with messages in it, in
//! channel-id order); data end with the data section's CRC; the summary
//! section (schemas, channels, statistics, chunk indexes, metadata indexes,
//! one summary offset per group); the footer with the summary's CRC;
//! magic. With compression off the bytes are the same as `mcap::Writer`'s
//! (a test compares them); with zstd only the compressed chunk bytes
//! differ, and the records they hold are the same.
//!
//! What differs is how a chunk is made. `mcap::Writer` streams each
//! message into the chunk's zstd encoder in seven small writes (opcode,
//! length, four header fields, data), each a call into zstd's streaming
//! entry, through two CRC layers. Here a chunk's records are appended to a
//! plain buffer (one copy of the message, no call per field), handed to
//! [`super::compress`] in 64 KiB pieces and compressed on a background
//! thread while the simulation runs (module doc of [`super`] for the
//! cost).
//!
//! Integers are little-endian, strings are a `u32` byte length and UTF-8,
//! maps a `u32` byte length and their entries, records an opcode byte and a
//! `u64` length.

use super::compress::{Compressed, Compressor, MAX_ENDED};
use super::LogError;
use mcap::records::op;
use mcap::McapError;
use std::collections::VecDeque;
use std::io::{self, Write};

/// The 8 bytes at the start and the end of every MCAP file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A message record's bytes before its data: opcode, length, channel id,
/// sequence, log time, publish time.
const MESSAGE_PREFIX_LEN: usize = 1 + 8 + 2 + 4 + 8 + 8;

/// A schema as the summary repeats it.
#[derive(Debug)]
struct Schema {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// A channel as the summary repeats it (no channel metadata: pneu-sim
/// writes none).
#[derive(Debug)]
struct Channel {
    schema_id: u16,
    topic: String,
    message_encoding: String,
}

/// A chunk's entry in the summary (the spec's Chunk Index record).
#[derive(Debug)]
struct ChunkIndex {
    message_start_time: u64,
    message_end_time: u64,
    chunk_start_offset: u64,
    chunk_length: u64,
    /// (channel id, file offset of its message index), ascending ids.
    message_index_offsets: Vec<(u16, u64)>,
    message_index_length: u64,
    /// `"zstd"`, or `""` for an uncompressed chunk.
    compression: &'static str,
    compressed_size: u64,
    uncompressed_size: u64,
}

/// A metadata record's entry in the summary.
#[derive(Debug)]
struct MetadataIndex {
    offset: u64,
    length: u64,
    name: String,
}

/// Writer settings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FileOptions {
    /// zstd level of the chunks; `None` writes them uncompressed.
    pub zstd_level: Option<i32>,
    /// Compress on a background thread (otherwise on the caller's).
    pub background: bool,
    /// A chunk is closed before the first message that finds it larger
    /// than this many uncompressed bytes (as `mcap::Writer` does).
    pub chunk_size: u64,
}

/// Appends the spec's primitive encodings to a byte buffer.
trait PutLe {
    fn put_u8(&mut self, v: u8);
    fn put_u16(&mut self, v: u16);
    fn put_u32(&mut self, v: u32);
    fn put_u64(&mut self, v: u64);
    /// A string: `u32` byte length, then the bytes. The callers check the
    /// length fits ([`len_u32`]) before a record is begun.
    fn put_str(&mut self, s: &str);
}

impl PutLe for Vec<u8> {
    #[inline]
    fn put_u8(&mut self, v: u8) {
        self.push(v);
    }
    #[inline]
    fn put_u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    #[inline]
    fn put_u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    #[inline]
    fn put_u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    #[inline]
    fn put_str(&mut self, s: &str) {
        self.put_u32(s.len() as u32);
        self.extend_from_slice(s.as_bytes());
    }
}

/// A length as a `u32` field, or an error naming what is too long.
pub(crate) fn len_u32(n: usize, what: &'static str) -> Result<u32, LogError> {
    u32::try_from(n).map_err(|_| LogError::TooLong { what, bytes: n })
}

/// The Schema record (opcode 0x03) of `id`.
fn schema_record(out: &mut Vec<u8>, id: u16, s: &Schema) {
    let len = 2 + 4 + s.name.len() + 4 + s.encoding.len() + 4 + s.data.len();
    out.put_u8(op::SCHEMA);
    out.put_u64(len as u64);
    out.put_u16(id);
    out.put_str(&s.name);
    out.put_str(&s.encoding);
    out.put_u32(s.data.len() as u32);
    out.extend_from_slice(&s.data);
}

/// The Channel record (opcode 0x04) of `id`, with an empty metadata map.
fn channel_record(out: &mut Vec<u8>, id: u16, c: &Channel) {
    let len = 2 + 2 + 4 + c.topic.len() + 4 + c.message_encoding.len() + 4;
    out.put_u8(op::CHANNEL);
    out.put_u64(len as u64);
    out.put_u16(id);
    out.put_u16(c.schema_id);
    out.put_str(&c.topic);
    out.put_str(&c.message_encoding);
    out.put_u32(0);
}

/// A chunk being filled: its records not yet handed to the compressor,
/// and what its index and message indexes need.
#[derive(Debug, Default)]
struct OpenChunk {
    /// The chunk's newest records, uncompressed (with compression, the
    /// older ones are with the compressor).
    records: Vec<u8>,
    /// Bytes of the chunk's records handed to the compressor.
    handed_over: u64,
    /// Smallest and largest message log time.
    bounds: Option<(u64, u64)>,
    /// Per channel id - 1: (log time, offset in the chunk's records) of its
    /// messages.
    index: Vec<Vec<(u64, u64)>>,
}

impl OpenChunk {
    /// Uncompressed bytes of the chunk so far.
    fn len(&self) -> u64 {
        self.handed_over + self.records.len() as u64
    }
}

/// An ended chunk waiting for its compressed records.
#[derive(Debug)]
struct EndedChunk {
    uncompressed_size: u64,
    bounds: Option<(u64, u64)>,
    index: Vec<Vec<(u64, u64)>>,
}

/// Streams an MCAP file to `sink` (see the module doc).
pub(crate) struct McapFile<W: Write> {
    sink: W,
    /// The file position of the next byte (the sink's start is offset 0).
    position: u64,
    /// CRC-32 of every byte of the data section written so far.
    data_crc: crc32fast::Hasher,
    /// Uncompressed chunk size that closes a chunk.
    chunk_size: u64,
    chunk: OpenChunk,
    compressor: Compressor,
    /// Ended chunks, oldest first, waiting for the compressor.
    ended: VecDeque<EndedChunk>,
    /// Emptied message-index vectors for the next chunks.
    spare_index: Vec<Vec<Vec<(u64, u64)>>>,
    /// Schemas by id - 1 (ids start at 1; 0 means "no schema").
    schemas: Vec<Schema>,
    /// Channels by id - 1 (ids start at 1, as `mcap::Writer`'s do).
    channels: Vec<Channel>,
    /// Messages per channel, by id - 1.
    message_counts: Vec<u64>,
    message_bounds: Option<(u64, u64)>,
    chunk_indexes: Vec<ChunkIndex>,
    metadata_indexes: Vec<MetadataIndex>,
    /// Scratch for records written outside chunks.
    scratch: Vec<u8>,
}

impl<W: Write> McapFile<W> {
    /// Writes the magic and the header record (`profile`, `library`).
    pub fn new(
        sink: W,
        profile: &str,
        library: &str,
        options: FileOptions,
    ) -> Result<Self, LogError> {
        len_u32(profile.len(), "the profile")?;
        len_u32(library.len(), "the library name")?;
        let mut file = Self {
            sink,
            position: 0,
            data_crc: crc32fast::Hasher::new(),
            chunk_size: options.chunk_size,
            chunk: OpenChunk::default(),
            compressor: Compressor::new(options.zstd_level, options.background)?,
            ended: VecDeque::new(),
            spare_index: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            message_counts: Vec::new(),
            message_bounds: None,
            chunk_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            scratch: Vec::new(),
        };
        let mut b = Vec::with_capacity(64);
        b.extend_from_slice(MAGIC);
        b.put_u8(op::HEADER);
        b.put_u64((4 + profile.len() + 4 + library.len()) as u64);
        b.put_str(profile);
        b.put_str(library);
        file.put_data(&b)?;
        Ok(file)
    }

    /// Writes `bytes` to the data section.
    fn put_data(&mut self, bytes: &[u8]) -> Result<(), LogError> {
        self.data_crc.update(bytes);
        self.put(bytes)
    }

    /// Writes `bytes` at the file position.
    fn put(&mut self, bytes: &[u8]) -> Result<(), LogError> {
        self.sink.write_all(bytes).map_err(LogError::Io)?;
        self.position += bytes.len() as u64;
        Ok(())
    }

    /// Adds a schema; a schema with the same name, encoding and data as an
    /// earlier one gets that one's id (as in `mcap::Writer`). The record goes
    /// into the open chunk.
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> Result<u16, LogError> {
        if let Some(i) = self
            .schemas
            .iter()
            .position(|s| s.name == name && s.encoding == encoding && s.data == data)
        {
            return Ok(i as u16 + 1);
        }
        len_u32(name.len(), "a schema name")?;
        len_u32(encoding.len(), "a schema encoding")?;
        len_u32(data.len(), "a schema")?;
        let id = u16::try_from(self.schemas.len() + 1)
            .ok()
            .filter(|&id| id < u16::MAX)
            .ok_or(LogError::Mcap(McapError::TooManySchemas))?;
        let schema = Schema {
            name: name.to_owned(),
            encoding: encoding.to_owned(),
            data: data.to_vec(),
        };
        schema_record(&mut self.chunk.records, id, &schema);
        self.schemas.push(schema);
        Ok(id)
    }

    /// Adds a channel on `schema_id` (from [`add_schema`](Self::add_schema))
    /// without channel metadata; the record goes into the open chunk.
    pub fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
    ) -> Result<u16, LogError> {
        let id = u16::try_from(self.channels.len() + 1)
            .ok()
            .filter(|&id| id < u16::MAX)
            .ok_or(LogError::Mcap(McapError::TooManyChannels))?;
        len_u32(topic.len(), "a channel topic")?;
        len_u32(message_encoding.len(), "a message encoding")?;
        if schema_id == 0 || usize::from(schema_id) > self.schemas.len() {
            return Err(LogError::Mcap(McapError::UnknownSchema(
                topic.to_owned(),
                schema_id,
            )));
        }
        let channel = Channel {
            schema_id,
            topic: topic.to_owned(),
            message_encoding: message_encoding.to_owned(),
        };
        channel_record(&mut self.chunk.records, id, &channel);
        self.channels.push(channel);
        self.message_counts.push(0);
        Ok(id)
    }

    /// Appends a message record to the open chunk, closing the chunk first
    /// if it has grown past the chunk size.
    ///
    /// `channel_id` must come from [`add_channel`](Self::add_channel).
    pub fn write_message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), LogError> {
        let slot = usize::from(channel_id).wrapping_sub(1);
        let Some(count) = self.message_counts.get_mut(slot) else {
            return Err(LogError::Mcap(McapError::UnknownChannel(
                sequence, channel_id,
            )));
        };
        *count += 1;
        self.message_bounds = Some(widen(self.message_bounds, log_time));
        if self.chunk.len() > self.chunk_size {
            self.close_chunk()?;
        }
        let chunk = &mut self.chunk;
        chunk.bounds = Some(widen(chunk.bounds, log_time));
        if chunk.index.len() <= slot {
            chunk.index.resize_with(slot + 1, Vec::new);
        }
        let offset = chunk.len();
        if let Some(entries) = chunk.index.get_mut(slot) {
            entries.push((log_time, offset));
        }
        // The record's fixed part in one copy: opcode, length, channel id,
        // sequence, log time, publish time (= log time).
        let mut prefix = [0u8; MESSAGE_PREFIX_LEN];
        prefix[0] = op::MESSAGE;
        let len = (MESSAGE_PREFIX_LEN - 9 + data.len()) as u64;
        prefix[1..9].copy_from_slice(&len.to_le_bytes());
        prefix[9..11].copy_from_slice(&channel_id.to_le_bytes());
        prefix[11..15].copy_from_slice(&sequence.to_le_bytes());
        prefix[15..23].copy_from_slice(&log_time.to_le_bytes());
        prefix[23..31].copy_from_slice(&log_time.to_le_bytes());
        let r = &mut chunk.records;
        r.reserve(MESSAGE_PREFIX_LEN + data.len());
        r.extend_from_slice(&prefix);
        r.extend_from_slice(data);
        if self
            .compressor
            .piece_bytes()
            .is_some_and(|n| self.chunk.records.len() >= n)
        {
            self.chunk.handed_over += self.chunk.records.len() as u64;
            self.compressor.feed(&mut self.chunk.records)?;
            self.write_done_chunks(false)?;
        }
        Ok(())
    }

    /// Ends the open chunk (if it holds any record) and writes the chunks
    /// the compressor has finished.
    fn close_chunk(&mut self) -> Result<(), LogError> {
        if self.chunk.len() > 0 {
            while self.ended.len() >= MAX_ENDED {
                self.write_oldest_chunk()?;
            }
            let mut index = self.spare_index.pop().unwrap_or_default();
            index.resize_with(self.chunk.index.len(), Vec::new);
            let chunk = &mut self.chunk;
            self.ended.push_back(EndedChunk {
                uncompressed_size: chunk.len(),
                bounds: chunk.bounds.take(),
                index: std::mem::replace(&mut chunk.index, index),
            });
            chunk.handed_over = 0;
            self.compressor.end_chunk(&mut chunk.records)?;
        }
        self.write_done_chunks(false)
    }

    /// Waits for the oldest ended chunk and writes it.
    fn write_oldest_chunk(&mut self) -> Result<(), LogError> {
        match (self.compressor.next_done(true)?, self.ended.pop_front()) {
            (Some(data), Some(chunk)) => self.write_chunk(chunk, data),
            _ => Err(LogError::Io(io::Error::other(
                "the log's compressor returned fewer chunks than it was given",
            ))),
        }
    }

    /// Writes the chunks the compressor has finished; with `wait`, all
    /// ended chunks.
    fn write_done_chunks(&mut self, wait: bool) -> Result<(), LogError> {
        while !self.ended.is_empty() {
            let Some(data) = self.compressor.next_done(wait)? else {
                break;
            };
            let Some(chunk) = self.ended.pop_front() else {
                break;
            };
            self.write_chunk(chunk, data)?;
        }
        Ok(())
    }

    /// Closes the open chunk and writes every ended chunk (before a record
    /// outside the chunks, and at the end).
    fn drain_chunks(&mut self) -> Result<(), LogError> {
        self.close_chunk()?;
        self.write_done_chunks(true)
    }

    /// Writes a chunk record and its message indexes, and keeps its chunk
    /// index; the buffers go back for the next chunks.
    fn write_chunk(&mut self, mut chunk: EndedChunk, records: Compressed) -> Result<(), LogError> {
        let compression = if records.zstd { "zstd" } else { "" };
        let data = &records.data;
        let (start, end) = chunk.bounds.unwrap_or((0, 0));
        let chunk_start_offset = self.position;
        let mut h = std::mem::take(&mut self.scratch);
        h.clear();
        let body = 8 + 8 + 8 + 4 + 4 + compression.len() + 8 + data.len();
        h.put_u8(op::CHUNK);
        h.put_u64(body as u64);
        h.put_u64(start);
        h.put_u64(end);
        h.put_u64(chunk.uncompressed_size);
        h.put_u32(records.crc);
        h.put_str(compression);
        h.put_u64(data.len() as u64);
        let written = self.put_data(&h).and_then(|()| self.put_data(data));
        let chunk_length = self.position - chunk_start_offset;
        let index_start = self.position;
        let mut message_index_offsets = Vec::new();
        h.clear();
        for (slot, entries) in chunk.index.iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            message_index_offsets.push((slot as u16 + 1, index_start + h.len() as u64));
            let bytes = entries.len() * 16;
            h.put_u8(op::MESSAGE_INDEX);
            h.put_u64((2 + 4 + bytes) as u64);
            h.put_u16(slot as u16 + 1);
            h.put_u32(bytes as u32);
            for &(t, offset) in entries {
                h.put_u64(t);
                h.put_u64(offset);
            }
        }
        let written = written.and_then(|()| self.put_data(&h));
        let message_index_length = h.len() as u64;
        self.scratch = h;
        self.chunk_indexes.push(ChunkIndex {
            message_start_time: start,
            message_end_time: end,
            chunk_start_offset,
            chunk_length,
            message_index_offsets,
            message_index_length,
            compression,
            compressed_size: data.len() as u64,
            uncompressed_size: chunk.uncompressed_size,
        });
        chunk.index.iter_mut().for_each(Vec::clear);
        if self.spare_index.len() < 2 {
            self.spare_index.push(chunk.index);
        }
        self.compressor.recycle(records.data);
        written
    }

    /// Writes a metadata record (between chunks, as `mcap::Writer` does).
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: &std::collections::BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        len_u32(name.len(), "a metadata name")?;
        self.drain_chunks()?;
        let mut map = Vec::new();
        for (k, v) in entries {
            map.put_str(k);
            map.put_str(v);
        }
        let map_len = len_u32(map.len(), "a metadata map")?;
        let mut r = Vec::with_capacity(map.len() + name.len() + 32);
        r.put_u8(op::METADATA);
        r.put_u64((4 + name.len() + 4 + map.len()) as u64);
        r.put_str(name);
        r.put_u32(map_len);
        r.extend_from_slice(&map);
        let offset = self.position;
        self.put_data(&r)?;
        self.metadata_indexes.push(MetadataIndex {
            offset,
            length: r.len() as u64,
            name: name.to_owned(),
        });
        Ok(())
    }

    /// Writes the last chunks, the data end, the summary section and the
    /// footer, and returns the sink (not flushed).
    pub fn finish(mut self) -> Result<W, LogError> {
        self.drain_chunks()?;
        self.compressor.detach();
        // The data section's CRC covers every byte before the Data End
        // record.
        let crc = std::mem::take(&mut self.data_crc).finalize();
        let mut end = Vec::with_capacity(16);
        end.put_u8(op::DATA_END);
        end.put_u64(4);
        end.put_u32(crc);
        self.put(&end)?;

        let summary_start = self.position;
        let mut s = Vec::new();
        // Offsets of the groups: (opcode, start, length).
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut group = |s: &mut Vec<u8>, opcode: u8, start: usize| {
            if s.len() > start {
                let at = summary_start + start as u64;
                groups.push((opcode, at, (s.len() - start) as u64));
            }
        };
        let start = s.len();
        for (i, schema) in self.schemas.iter().enumerate() {
            schema_record(&mut s, i as u16 + 1, schema);
        }
        group(&mut s, op::SCHEMA, start);
        let start = s.len();
        for (i, channel) in self.channels.iter().enumerate() {
            channel_record(&mut s, i as u16 + 1, channel);
        }
        group(&mut s, op::CHANNEL, start);

        let start = s.len();
        let (first, last) = self.message_bounds.unwrap_or((0, 0));
        let counts: Vec<(u16, u64)> = self
            .message_counts
            .iter()
            .enumerate()
            .filter(|(_, &n)| n > 0)
            .map(|(i, &n)| (i as u16 + 1, n))
            .collect();
        s.put_u8(op::STATISTICS);
        s.put_u64((8 + 2 + 4 + 4 + 4 + 4 + 8 + 8 + 4 + counts.len() * 10) as u64);
        s.put_u64(self.message_counts.iter().sum());
        s.put_u16(self.schemas.len() as u16);
        s.put_u32(self.channels.len() as u32);
        s.put_u32(0); // attachments
        s.put_u32(self.metadata_indexes.len() as u32);
        s.put_u32(self.chunk_indexes.len() as u32);
        s.put_u64(first);
        s.put_u64(last);
        s.put_u32((counts.len() * 10) as u32);
        for (id, n) in counts {
            s.put_u16(id);
            s.put_u64(n);
        }
        group(&mut s, op::STATISTICS, start);

        let start = s.len();
        for c in &self.chunk_indexes {
            let offsets = c.message_index_offsets.len() * 10;
            s.put_u8(op::CHUNK_INDEX);
            s.put_u64((8 * 4 + 4 + offsets + 8 + 4 + c.compression.len() + 8 + 8) as u64);
            s.put_u64(c.message_start_time);
            s.put_u64(c.message_end_time);
            s.put_u64(c.chunk_start_offset);
            s.put_u64(c.chunk_length);
            s.put_u32(offsets as u32);
            for &(id, at) in &c.message_index_offsets {
                s.put_u16(id);
                s.put_u64(at);
            }
            s.put_u64(c.message_index_length);
            s.put_str(c.compression);
            s.put_u64(c.compressed_size);
            s.put_u64(c.uncompressed_size);
        }
        group(&mut s, op::CHUNK_INDEX, start);

        let start = s.len();
        for m in &self.metadata_indexes {
            s.put_u8(op::METADATA_INDEX);
            s.put_u64((8 + 8 + 4 + m.name.len()) as u64);
            s.put_u64(m.offset);
            s.put_u64(m.length);
            s.put_str(&m.name);
        }
        group(&mut s, op::METADATA_INDEX, start);

        let summary_offset_start = summary_start + s.len() as u64;
        for (opcode, at, len) in groups {
            s.put_u8(op::SUMMARY_OFFSET);
            s.put_u64(1 + 8 + 8);
            s.put_u8(opcode);
            s.put_u64(at);
            s.put_u64(len);
        }
        let summary_start = if s.is_empty() { 0 } else { summary_start };
        s.put_u8(op::FOOTER);
        s.put_u64(8 + 8 + 4);
        s.put_u64(summary_start);
        s.put_u64(summary_offset_start);
        let crc = crc32fast::hash(&s);
        s.put_u32(crc);
        s.extend_from_slice(MAGIC);
        self.put(&s)?;
        Ok(self.sink)
    }
}

/// `bounds` widened to include `t`.
#[inline]
fn widen(bounds: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    match bounds {
        None => (t, t),
        Some((a, b)) => (a.min(t), b.max(t)),
    }
}

#[cfg(test)]
mod tests;
