//! Chunk compression for [`super::mcap_file`], on a background thread.
//!
//! The writer hands over a chunk's records in pieces of [`PIECE_BYTES`] as
//! they fill, then marks the chunk's end. One worker thread feeds each
//! piece to a streaming zstd encoder (one call per piece, not per record
//! field) and updates the records' CRC-32; at the end of a chunk it closes
//! the zstd frame and sends the compressed chunk back. So compression runs
//! beside the simulation all along, and what is left when the run ends is
//! the last piece, not a whole chunk.
//!
//! The pieces' buffers are a fixed pool of [`MAX_PIECES`], allocated when
//! the log is opened and passed back and forth; a writer that gets ahead
//! of the worker waits for a buffer to come back. So memory stays flat
//! (about one chunk of pieces, plus the compressed chunks not yet written)
//! whatever the run's length.
//! Chunks come back in the order they were ended. The same pieces in the
//! same order give the same zstd bytes, so the file is the same byte for
//! byte with `background: false` (compression on the caller's thread, also
//! the fallback when no thread can be started). Without compression the
//! chunk's records are kept whole and stored as they are.

use super::LogError;
use std::collections::VecDeque;
use std::io;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;
use zstd::stream::raw::{Encoder, InBuffer, Operation, OutBuffer};
use zstd::zstd_safe::CCtx;

/// The size at which a chunk's records are handed over (64 KiB: about a
/// tenth of a second of the reference-cylinder's log).
pub(crate) const PIECE_BYTES: usize = 64 << 10;

/// Pieces handed to the worker and not yet compressed, at most (the pool
/// of piece buffers: one default chunk).
pub(crate) const MAX_PIECES: usize = 16;

/// Chunks ended and not yet written, at most: the writer waits for the
/// oldest before it ends another, so at most this many compressed chunks
/// (plus the one being compressed and two spare buffers) are held.
pub(crate) const MAX_ENDED: usize = 2;

/// Room in a piece buffer past [`PIECE_BYTES`] for the message that
/// crosses it (longer messages grow the buffer).
const PIECE_SLACK: usize = 4 << 10;

/// A chunk's records after compression.
#[derive(Debug)]
pub(crate) struct Compressed {
    /// The zstd frame of the records, or the records themselves.
    pub data: Vec<u8>,
    /// Whether `data` is a zstd frame (otherwise the chunk is stored).
    pub zstd: bool,
    /// CRC-32 of the uncompressed records.
    pub crc: u32,
}

/// A streaming zstd encoder for one chunk at a time.
struct ChunkEncoder {
    zstd: Encoder<'static>,
    crc: crc32fast::Hasher,
    out: Vec<u8>,
}

impl ChunkEncoder {
    fn new(level: i32) -> io::Result<Self> {
        Ok(Self {
            zstd: Encoder::new(level)?,
            crc: crc32fast::Hasher::new(),
            out: Vec::new(),
        })
    }

    /// Compresses `records` into the open frame.
    fn feed(&mut self, records: &[u8]) -> io::Result<()> {
        self.crc.update(records);
        let mut src = InBuffer::around(records);
        while src.pos() < records.len() {
            self.out
                .reserve(zstd::compress_bound(records.len() - src.pos()));
            let pos = self.out.len();
            self.zstd
                .run(&mut src, &mut OutBuffer::around_pos(&mut self.out, pos))?;
        }
        Ok(())
    }

    /// Closes the frame and returns the chunk; `spare` becomes the output
    /// buffer of the next one.
    fn end(&mut self, spare: Vec<u8>) -> io::Result<Compressed> {
        loop {
            self.out.reserve(CCtx::out_size());
            let pos = self.out.len();
            let left = self
                .zstd
                .finish(&mut OutBuffer::around_pos(&mut self.out, pos), true)?;
            if left == 0 {
                break;
            }
        }
        self.zstd.reinit()?;
        let mut spare = spare;
        spare.clear();
        Ok(Compressed {
            data: std::mem::replace(&mut self.out, spare),
            zstd: true,
            crc: std::mem::take(&mut self.crc).finalize(),
        })
    }
}

/// What the writer sends the worker.
enum Piece {
    /// Records of the open chunk (the buffer comes back as a spare).
    Records(Vec<u8>),
    /// The chunk ends; the buffer is for the next chunk's output.
    End(Vec<u8>),
}

/// The worker's loop: compresses pieces until the sending side is dropped.
fn work(
    level: i32,
    pieces: Receiver<Piece>,
    done: Sender<io::Result<Compressed>>,
    spares: Sender<Vec<u8>>,
) {
    let mut encoder = match ChunkEncoder::new(level) {
        Ok(e) => e,
        Err(e) => {
            let _ = done.send(Err(e));
            return;
        }
    };
    while let Ok(piece) = pieces.recv() {
        match piece {
            Piece::Records(mut records) => {
                if let Err(e) = encoder.feed(&records) {
                    let _ = done.send(Err(e));
                    return;
                }
                records.clear();
                let _ = spares.send(records);
            }
            Piece::End(spare) => {
                let result = encoder.end(spare);
                let failed = result.is_err();
                if done.send(result).is_err() || failed {
                    return;
                }
            }
        }
    }
}

/// The background worker's ends.
struct Worker {
    pieces: Option<Sender<Piece>>,
    done: Receiver<io::Result<Compressed>>,
    spares: Receiver<Vec<u8>>,
    thread: Option<JoinHandle<()>>,
    /// Chunks ended and not yet returned.
    pending: usize,
}

/// Where chunks are compressed.
enum Mode {
    /// Not at all: the records are stored.
    Stored,
    /// On the caller's thread.
    Inline(Box<ChunkEncoder>),
    Background(Worker),
}

/// Compresses a writer's chunks, in order (see the module doc).
pub(crate) struct Compressor {
    mode: Mode,
    /// Finished chunks not yet taken, oldest first (stored and inline).
    ready: VecDeque<Compressed>,
    /// Buffers of written chunks, for the next chunks' output or records.
    spare: Vec<Vec<u8>>,
}

fn stopped() -> LogError {
    LogError::Io(io::Error::other(
        "the log's compression thread stopped unexpectedly",
    ))
}

impl Compressor {
    /// A compressor at zstd `level` (`None`: chunks stored, no thread), on
    /// a background thread if `background` and one can be started.
    pub fn new(level: Option<i32>, background: bool) -> Result<Self, LogError> {
        let mode = match level {
            None => Mode::Stored,
            Some(level) => {
                let started = background.then(|| {
                    let (pieces, pieces_rx) = mpsc::channel();
                    let (done_tx, done) = mpsc::channel();
                    let (spares_tx, spares) = mpsc::channel();
                    for _ in 0..MAX_PIECES {
                        let _ = spares_tx.send(Vec::with_capacity(PIECE_BYTES + PIECE_SLACK));
                    }
                    std::thread::Builder::new()
                        .name("pneu-log-zstd".into())
                        .spawn(move || work(level, pieces_rx, done_tx, spares_tx))
                        .map(|thread| Worker {
                            pieces: Some(pieces),
                            done,
                            spares,
                            thread: Some(thread),
                            pending: 0,
                        })
                });
                match started {
                    Some(Ok(worker)) => Mode::Background(worker),
                    // No thread (none asked for, or the system refused
                    // one): compress on the caller's thread, same bytes.
                    _ => Mode::Inline(Box::new(ChunkEncoder::new(level).map_err(LogError::Io)?)),
                }
            }
        };
        Ok(Self {
            mode,
            ready: VecDeque::new(),
            spare: Vec::new(),
        })
    }

    /// The size at which the writer should hand over its records
    /// ([`feed`](Self::feed)); `None` when chunks are stored whole.
    pub fn piece_bytes(&self) -> Option<usize> {
        match self.mode {
            Mode::Stored => None,
            _ => Some(PIECE_BYTES),
        }
    }

    /// Hands over the records in `records` (part of the open chunk),
    /// leaving it empty. Waits if all [`MAX_PIECES`] buffers are with the
    /// worker.
    pub fn feed(&mut self, records: &mut Vec<u8>) -> Result<(), LogError> {
        match &mut self.mode {
            Mode::Stored => {}
            Mode::Inline(encoder) => {
                encoder.feed(records).map_err(LogError::Io)?;
                records.clear();
            }
            Mode::Background(w) => {
                let next = w.spares.recv().map_err(|_| stopped())?;
                let full = std::mem::replace(records, next);
                let pieces = w.pieces.as_ref().ok_or_else(stopped)?;
                pieces.send(Piece::Records(full)).map_err(|_| stopped())?;
            }
        }
        Ok(())
    }

    /// Ends the open chunk, whose last records are in `records` (left
    /// empty).
    pub fn end_chunk(&mut self, records: &mut Vec<u8>) -> Result<(), LogError> {
        let spare = self.spare.pop().unwrap_or_default();
        match &mut self.mode {
            Mode::Stored => {
                let crc = crc32fast::hash(records);
                let mut next = spare;
                next.clear();
                self.ready.push_back(Compressed {
                    data: std::mem::replace(records, next),
                    zstd: false,
                    crc,
                });
            }
            Mode::Inline(encoder) => {
                encoder.feed(records).map_err(LogError::Io)?;
                records.clear();
                let chunk = encoder.end(spare).map_err(LogError::Io)?;
                self.ready.push_back(chunk);
            }
            Mode::Background(_) => {
                if !records.is_empty() {
                    self.feed(records)?;
                }
                let Mode::Background(w) = &mut self.mode else {
                    return Err(stopped());
                };
                let pieces = w.pieces.as_ref().ok_or_else(stopped)?;
                pieces.send(Piece::End(spare)).map_err(|_| stopped())?;
                w.pending += 1;
            }
        }
        Ok(())
    }

    /// The oldest finished chunk: one that is ready, or (`wait`) the next
    /// one the worker finishes; `None` when there is none (or, without
    /// `wait`, none finished yet).
    pub fn next_done(&mut self, wait: bool) -> Result<Option<Compressed>, LogError> {
        if let Some(chunk) = self.ready.pop_front() {
            return Ok(Some(chunk));
        }
        let Mode::Background(w) = &mut self.mode else {
            return Ok(None);
        };
        if w.pending == 0 {
            return Ok(None);
        }
        let done = if wait {
            w.done.recv().map_err(|_| stopped())?
        } else {
            match w.done.try_recv() {
                Ok(done) => done,
                Err(TryRecvError::Empty) => return Ok(None),
                Err(TryRecvError::Disconnected) => return Err(stopped()),
            }
        };
        w.pending -= 1;
        done.map(Some).map_err(LogError::Io)
    }

    /// Takes back a written chunk's buffer.
    pub fn recycle(&mut self, buffer: Vec<u8>) {
        // Two cover the steady state: the chunk being written and the next.
        if self.spare.len() < 2 {
            self.spare.push(buffer);
        }
    }

    /// Closes the piece queue and lets the worker end on its own, without
    /// waiting for it: called once every chunk was taken with
    /// [`next_done`](Self::next_done), when nothing the worker does can
    /// reach the file any more (a failure before that came back as an
    /// error from `feed`, `end_chunk` or `next_done`). Joining it took 0.14
    /// to 0.33 ms on the development machine (the worker frees zstd's
    /// buffers as it ends), about a tenth of a one-second run's log.
    pub fn detach(&mut self) {
        if let Mode::Background(w) = &mut self.mode {
            w.pieces = None;
            // Dropping the handle detaches the thread.
            w.thread = None;
        }
    }

    /// Ends the worker and waits for it; a panic in it is an error (the
    /// writer detaches instead, see [`detach`](Self::detach)).
    #[cfg(test)]
    pub fn stop(&mut self) -> Result<(), LogError> {
        if let Mode::Background(w) = &mut self.mode {
            w.pieces = None;
            if let Some(thread) = w.thread.take() {
                thread.join().map_err(|_| stopped())?;
            }
        }
        Ok(())
    }
}

impl Drop for Compressor {
    /// Detaches the worker (it ends once the piece queue is closed).
    fn drop(&mut self) {
        self.detach();
    }
}

#[cfg(test)]
mod tests;
