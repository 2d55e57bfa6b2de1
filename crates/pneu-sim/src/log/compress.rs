//! Chunk compression for [`super::mcap_file`]: each full chunk is
//! compressed in one zstd call, and its records' CRC-32 computed, on one
//! background thread while the caller fills the next chunk.
//!
//! At most [`MAX_IN_FLIGHT`] chunks wait for or are in compression; a
//! caller that gets ahead waits for the oldest, so memory stays bounded
//! (about three chunks' buffers) whatever the run's length. Chunks come
//! back in the order they were handed over. A single worker and zstd's
//! deterministic output make the file the same byte for byte as with
//! compression on the caller's thread (`background: false`, also the
//! fallback when no thread can be started).

use super::mcap_file::OpenChunk;
use super::LogError;
use std::collections::VecDeque;
use std::io;
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError};
use std::thread::JoinHandle;

/// Chunks handed to the worker and not yet returned.
pub(crate) const MAX_IN_FLIGHT: usize = 2;

/// A chunk on its way through compression, and back with its output.
#[derive(Debug, Default)]
pub(crate) struct ChunkJob {
    /// The chunk (records, bounds, message index entries).
    pub chunk: OpenChunk,
    /// Whether `output` holds the zstd frame of the records (otherwise
    /// the chunk is stored uncompressed).
    pub compressed: bool,
    /// The compressed records.
    pub output: Vec<u8>,
    /// CRC-32 of the uncompressed records.
    pub records_crc: u32,
}

/// Compresses `job`'s records (with `zstd`, or not at all) and sets its
/// CRC.
fn compress(
    zstd: Option<&mut zstd::bulk::Compressor<'static>>,
    job: &mut ChunkJob,
) -> io::Result<()> {
    let records = &job.chunk.records;
    job.records_crc = crc32fast::hash(records);
    job.output.clear();
    job.compressed = match zstd {
        Some(z) => {
            job.output.reserve(zstd::compress_bound(records.len()));
            z.compress_to_buffer(records, &mut job.output)?;
            true
        }
        None => false,
    };
    Ok(())
}

/// The worker's loop: compresses jobs until the sending side is dropped.
fn work(level: i32, jobs: Receiver<ChunkJob>, done: SyncSender<io::Result<ChunkJob>>) {
    let mut zstd = match zstd::bulk::Compressor::new(level) {
        Ok(z) => z,
        Err(e) => {
            let _ = done.send(Err(e));
            return;
        }
    };
    while let Ok(mut job) = jobs.recv() {
        let result = compress(Some(&mut zstd), &mut job).map(|()| job);
        if done.send(result).is_err() {
            return;
        }
    }
}

/// The background worker's ends.
struct Worker {
    jobs: Option<SyncSender<ChunkJob>>,
    done: Receiver<io::Result<ChunkJob>>,
    thread: Option<JoinHandle<()>>,
    in_flight: usize,
}

/// Where chunks are compressed.
enum Mode {
    /// On the caller's thread (`None`: chunks stored uncompressed).
    Inline(Option<Box<zstd::bulk::Compressor<'static>>>),
    Background(Worker),
}

/// Compresses chunks in order, inline or on a worker thread.
pub(crate) struct Compressor {
    mode: Mode,
    /// Finished jobs not yet taken, oldest first.
    ready: VecDeque<ChunkJob>,
    /// Jobs whose buffers can be used again.
    spare: Vec<ChunkJob>,
}

fn stopped() -> LogError {
    LogError::Io(io::Error::other(
        "the log's compression thread stopped unexpectedly",
    ))
}

impl Compressor {
    /// A compressor at zstd `level` (`None`: no compression, no thread),
    /// on a background thread if `background` and one can be started.
    pub fn new(level: Option<i32>, background: bool) -> Result<Self, LogError> {
        let mode = match level {
            None => Mode::Inline(None),
            Some(level) => {
                let started = background.then(|| {
                    let (jobs, jobs_rx) = mpsc::sync_channel(MAX_IN_FLIGHT);
                    let (done_tx, done) = mpsc::sync_channel(MAX_IN_FLIGHT);
                    std::thread::Builder::new()
                        .name("pneu-log-zstd".into())
                        .spawn(move || work(level, jobs_rx, done_tx))
                        .map(|thread| Worker {
                            jobs: Some(jobs),
                            done,
                            thread: Some(thread),
                            in_flight: 0,
                        })
                });
                match started {
                    Some(Ok(worker)) => Mode::Background(worker),
                    // No thread (none asked for, or the system refused
                    // one): compress on the caller's thread, same bytes.
                    _ => Mode::Inline(Some(Box::new(
                        zstd::bulk::Compressor::new(level).map_err(LogError::Io)?,
                    ))),
                }
            }
        };
        Ok(Self {
            mode,
            ready: VecDeque::new(),
            spare: Vec::new(),
        })
    }

    /// An empty chunk, with the buffers of a written one if there is one.
    pub fn spare_chunk(&mut self) -> OpenChunk {
        self.spare
            .last_mut()
            .map(|job| std::mem::take(&mut job.chunk))
            .unwrap_or_default()
    }

    /// Takes back a written job's buffers (`chunk` emptied by the caller).
    pub fn recycle(&mut self, job: ChunkJob) {
        // Two spares cover the steady state: one chunk filling, two in
        // flight, one being written.
        if self.spare.len() < 2 {
            self.spare.push(job);
        }
    }

    /// Hands over a full chunk. Waits first for the oldest chunk if
    /// [`MAX_IN_FLIGHT`] are already being compressed.
    pub fn submit(&mut self, chunk: OpenChunk) -> Result<(), LogError> {
        // A spare job (whose chunk `spare_chunk` may have taken) brings its
        // output buffer along.
        let mut job = self.spare.pop().unwrap_or_default();
        job.chunk = chunk;
        match &mut self.mode {
            Mode::Inline(zstd) => {
                compress(zstd.as_deref_mut(), &mut job).map_err(LogError::Io)?;
                self.ready.push_back(job);
            }
            Mode::Background(w) => {
                while w.in_flight >= MAX_IN_FLIGHT {
                    let done = w.done.recv().map_err(|_| stopped())?;
                    w.in_flight -= 1;
                    self.ready.push_back(done.map_err(LogError::Io)?);
                }
                let jobs = w.jobs.as_ref().ok_or_else(stopped)?;
                jobs.send(job).map_err(|_| stopped())?;
                w.in_flight += 1;
            }
        }
        Ok(())
    }

    /// The oldest compressed chunk: one that is ready, or (`wait`) the next
    /// one the worker finishes; `None` when there is none (or, without
    /// `wait`, none finished yet).
    pub fn next_done(&mut self, wait: bool) -> Result<Option<ChunkJob>, LogError> {
        if let Some(job) = self.ready.pop_front() {
            return Ok(Some(job));
        }
        let Mode::Background(w) = &mut self.mode else {
            return Ok(None);
        };
        if w.in_flight == 0 {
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
        w.in_flight -= 1;
        done.map(Some).map_err(LogError::Io)
    }

    /// Ends the worker (after every chunk was taken with
    /// [`next_done`](Self::next_done)).
    pub fn stop(&mut self) -> Result<(), LogError> {
        if let Mode::Background(w) = &mut self.mode {
            w.jobs = None;
            if let Some(thread) = w.thread.take() {
                thread.join().map_err(|_| stopped())?;
            }
        }
        Ok(())
    }
}

impl Drop for Compressor {
    /// Stops the worker (it ends once the job queue is closed).
    fn drop(&mut self) {
        let _ = self.stop();
    }
}
