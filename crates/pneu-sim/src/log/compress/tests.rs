use super::*;

/// A compressor whose worker thread runs `body` on its channel ends
/// instead of [`work`].
fn with_worker(
    body: impl FnOnce(Receiver<Piece>, Sender<io::Result<Compressed>>, Sender<Vec<u8>>) + Send + 'static,
) -> Compressor {
    let (pieces, pieces_rx) = mpsc::channel();
    let (done_tx, done) = mpsc::channel();
    let (spares_tx, spares) = mpsc::channel();
    let thread = std::thread::spawn(move || body(pieces_rx, done_tx, spares_tx));
    Compressor {
        mode: Mode::Background(Worker {
            pieces: Some(pieces),
            done,
            spares,
            thread: Some(thread),
            pending: 0,
        }),
        ready: VecDeque::new(),
        spare: Vec::new(),
    }
}

fn is_stopped(r: Result<impl std::fmt::Debug, LogError>) -> bool {
    matches!(r, Err(LogError::Io(e)) if e.to_string().contains("compression thread stopped"))
}

#[test]
fn a_worker_that_ended_early_is_an_error_not_a_hang() {
    let mut c = with_worker(|_, _, _| {});
    let mut records = b"records".to_vec();
    assert!(is_stopped(c.feed(&mut records)));
    // The records are kept: nothing was handed over.
    assert_eq!(records, b"records");
    assert!(is_stopped(c.end_chunk(&mut Vec::new())));
    assert!(c.stop().is_ok());
}

#[test]
fn a_worker_that_panicked_is_an_error_at_the_end() {
    let mut c = with_worker(|pieces, _done, spares| {
        let _ = spares.send(Vec::new());
        let _ = pieces.recv();
        panic!("worker failure injected by the test");
    });
    let mut records = b"one piece".to_vec();
    assert!(c.feed(&mut records).is_ok());
    // The end marker is sent before or after the worker is gone.
    match c.end_chunk(&mut Vec::new()) {
        Ok(()) => assert!(is_stopped(c.next_done(true))),
        r => assert!(is_stopped(r)),
    }
    // The panic itself shows when the worker is joined.
    assert!(is_stopped(c.stop()));
}

#[test]
fn a_compression_error_reaches_the_writer() {
    let mut c = with_worker(|pieces, done, _spares| {
        while let Ok(piece) = pieces.recv() {
            if let Piece::End(_) = piece {
                let _ = done.send(Err(io::Error::other("zstd failed (injected)")));
            }
        }
    });
    assert!(c.end_chunk(&mut Vec::new()).is_ok());
    assert!(matches!(
        c.next_done(true),
        Err(LogError::Io(e)) if e.to_string() == "zstd failed (injected)"
    ));
    assert!(c.stop().is_ok());
}
