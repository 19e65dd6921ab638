//! Read-ahead: a source read on a thread of its own, a bounded number of chunks
//! ahead of the caller.
//!
//! `cast` wraps its ray source in a [`ReadAhead`] before it loads the mesh, so the
//! rays are read and parsed while the mesh loads, the BVH builds and earlier chunks
//! are traced; any other [`Source`] (query points) can be read ahead the same way.
//! The reader is a plain `std::thread`, never a rayon worker: it may block on a
//! slow stdin without holding a worker that the BVH build or the tracing waits for
//! (a read-ahead on a rayon worker once deadlocked with `--threads 1`). The parsing
//! inside the source still runs on the rayon pool; those jobs never block.
//!
//! Memory stays bounded: at most `ahead` chunks wait in the channel, one is being
//! read and one is with the caller. Chunks, errors and the end of input reach the
//! caller in input order, so nothing it writes depends on the read-ahead. A panic
//! in the reader is resumed on the caller's thread. The reader never outlives a
//! run by more than one blocking read: once the caller drops the [`ReadAhead`], its
//! next send fails and it stops (the process may also simply exit while it waits).

use super::Source;
use crate::Error;
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};

/// What the reader sends: a chunk, the end of input (`None`), a fatal error, or the
/// payload of a panic.
type Message<T> = std::thread::Result<Result<Option<Vec<T>>, Error>>;

/// A [`Source`] whose chunks are read ahead on their own thread.
pub struct ReadAhead<T: Send + 'static> {
    name: String,
    max: usize,
    chunks: Receiver<Message<T>>,
    /// Emptied chunk vectors go back to the reader, so their memory is reused.
    spare: SyncSender<Vec<T>>,
    done: bool,
    /// The source's [`Source::carries_ids`], sent once after its first chunk.
    ids: Receiver<Option<bool>>,
    ids_known: std::cell::OnceCell<Option<bool>>,
}

impl<T: Send + 'static> ReadAhead<T> {
    /// Starts reading `source` in chunks of `max` items, at most `ahead` chunks
    /// ahead of [`Source::next_chunk`] (whose `max` is then this one). A boxed
    /// source (`Box<dyn RaySource>`) is a source too.
    pub fn spawn<S: Source<T> + 'static>(
        source: S,
        max: usize,
        ahead: usize,
    ) -> Result<Self, Error> {
        let name = source.name().to_string();
        Self::open_and_spawn(name, max, ahead, move || Ok(source))
    }

    /// [`ReadAhead::spawn`] of the source `open` returns, opened on the reading
    /// thread: opening may block (format detection waits for the first bytes of a
    /// pipe), and the caller goes on meanwhile. An error from `open` is the first
    /// thing [`Source::next_chunk`] returns. `name` is the source's name for
    /// messages until it is open.
    pub fn open_and_spawn<S: Source<T> + 'static>(
        name: String,
        max: usize,
        ahead: usize,
        open: impl FnOnce() -> Result<S, Error> + Send + 'static,
    ) -> Result<Self, Error> {
        let (tx, chunks) = sync_channel::<Message<T>>(ahead);
        let (spare, spares) = sync_channel::<Vec<T>>(ahead + 2);
        let (ids_to, ids) = sync_channel::<Option<bool>>(1);
        std::thread::Builder::new()
            .name("raypick-read".into())
            .spawn(move || {
                let mut source = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(open))
                {
                    Ok(Ok(source)) => source,
                    Ok(Err(e)) => {
                        let _ = tx.send(Ok(Err(e)));
                        return;
                    }
                    Err(payload) => {
                        let _ = tx.send(Err(payload));
                        return;
                    }
                };
                loop {
                    let mut v = match spares.try_recv() {
                        Ok(v) => v,
                        Err(TryRecvError::Empty | TryRecvError::Disconnected) => {
                            Vec::with_capacity(max)
                        }
                    };
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        source.next_chunk(max, &mut v)
                    }));
                    // Sent before the first chunk, so it is there when asked.
                    let _ = ids_to.try_send(source.carries_ids());
                    let last = !matches!(r, Ok(Ok(true)));
                    let msg = r.map(|r| r.map(|more| more.then_some(v)));
                    if tx.send(msg).is_err() || last {
                        break;
                    }
                }
            })
            .map_err(|e| Error::usage(format!("could not start the input reader thread: {e}")))?;
        Ok(ReadAhead {
            name,
            max,
            chunks,
            spare,
            done: false,
            ids,
            ids_known: std::cell::OnceCell::new(),
        })
    }
}

impl<T: Send + 'static> Source<T> for ReadAhead<T> {
    fn next_chunk(&mut self, max: usize, out: &mut Vec<T>) -> Result<bool, Error> {
        debug_assert_eq!(
            max, self.max,
            "a ReadAhead reads chunks of the size it was given"
        );
        if self.done {
            return Ok(false);
        }
        let msg = match self.chunks.recv() {
            Ok(m) => m,
            // The reader sends its last message before it stops, so this is a bug.
            Err(_) => {
                self.done = true;
                return Err(Error::usage("internal error: the input reader stopped"));
            }
        };
        match msg {
            Ok(Ok(Some(mut v))) => {
                if out.is_empty() {
                    std::mem::swap(out, &mut v);
                } else {
                    out.append(&mut v);
                }
                v.clear();
                let _ = self.spare.try_send(v);
                Ok(true)
            }
            Ok(Ok(None)) => {
                self.done = true;
                Ok(false)
            }
            Ok(Err(e)) => {
                self.done = true;
                Err(e)
            }
            Err(payload) => std::panic::resume_unwind(payload),
        }
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn carries_ids(&self) -> Option<bool> {
        *self
            .ids_known
            .get_or_init(|| self.ids.try_recv().ok().flatten())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rays::{InputRay, RayDefaults, RaySource};
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::{Arc, mpsc};
    use std::time::Duration;

    /// Hands out the numbers below `n`, `per` at a time, then fails if `fail` is set.
    struct Counting {
        next: u64,
        n: u64,
        per: u64,
        fail: bool,
    }

    impl Source<u64> for Counting {
        fn next_chunk(&mut self, _max: usize, out: &mut Vec<u64>) -> Result<bool, Error> {
            if self.next == self.n {
                if self.fail {
                    return Err(Error::usage("stop"));
                }
                return Ok(false);
            }
            let end = (self.next + self.per).min(self.n);
            out.extend(self.next..end);
            self.next = end;
            Ok(true)
        }

        fn name(&self) -> &str {
            "counting"
        }
    }

    fn counting(n: u64, fail: bool) -> Counting {
        Counting {
            next: 0,
            n,
            per: 4,
            fail,
        }
    }

    fn drain(mut r: ReadAhead<u64>) -> (Vec<u64>, Result<(), Error>) {
        let mut seen = Vec::new();
        let mut chunk = Vec::new();
        loop {
            match r.next_chunk(4, &mut chunk) {
                Ok(true) => {
                    seen.append(&mut chunk);
                }
                Ok(false) => return (seen, Ok(())),
                Err(e) => return (seen, Err(e)),
            }
        }
    }

    #[test]
    fn chunks_arrive_in_order_then_the_end() {
        let r = ReadAhead::spawn(counting(10, false), 4, 1).unwrap();
        assert_eq!(r.name(), "counting");
        let (seen, end) = drain(r);
        assert_eq!(seen, (0..10).collect::<Vec<_>>());
        assert!(end.is_ok());
    }

    #[test]
    fn an_error_comes_after_the_chunks_before_it() {
        let (seen, end) = drain(ReadAhead::spawn(counting(7, true), 4, 2).unwrap());
        assert_eq!(seen.len(), 7);
        assert!(end.unwrap_err().to_string().contains("stop"));
    }

    #[test]
    fn an_error_opening_the_source_comes_first() {
        let r = ReadAhead::<u64>::open_and_spawn("late".into(), 4, 1, || {
            Err::<Counting, _>(Error::usage("cannot open"))
        })
        .unwrap();
        assert_eq!(r.name(), "late");
        let (seen, end) = drain(r);
        assert!(seen.is_empty());
        assert!(end.unwrap_err().to_string().contains("cannot open"));
    }

    /// Panics in its second chunk.
    struct Panicking(u32);

    impl Source<u64> for Panicking {
        fn next_chunk(&mut self, _max: usize, out: &mut Vec<u64>) -> Result<bool, Error> {
            self.0 += 1;
            assert!(self.0 < 2, "the source broke");
            out.push(1);
            Ok(true)
        }

        fn name(&self) -> &str {
            "panicking"
        }
    }

    #[test]
    fn a_panic_in_the_reader_is_resumed_by_the_caller() {
        let mut r = ReadAhead::spawn(Panicking(0), 4, 1).unwrap();
        let mut chunk = Vec::new();
        assert!(r.next_chunk(4, &mut chunk).unwrap());
        let payload = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let _ = r.next_chunk(4, &mut chunk);
        }))
        .unwrap_err();
        let message = payload.downcast_ref::<&str>().copied();
        assert_eq!(message, Some("the source broke"));
    }

    #[test]
    fn a_boxed_ray_source_is_read_ahead_with_its_ids() {
        let text = "ox,oy,oz,dx,dy,dz,id\n0,0,0,0,0,1,a\n1,0,0,0,0,1,b\n";
        let open = move || {
            crate::rays::open_reader(
                "rays.csv".into(),
                Box::new(std::io::Cursor::new(text)),
                None,
                None,
                RayDefaults::default(),
            )
        };
        let mut r = ReadAhead::open_and_spawn("rays.csv".into(), 8, 1, open).unwrap();
        let source: &mut dyn RaySource = &mut r;
        let mut chunk: Vec<InputRay> = Vec::new();
        assert!(source.next_chunk(8, &mut chunk).unwrap());
        assert_eq!(source.carries_ids(), Some(true));
        let lines: Vec<u64> = chunk.iter().map(|r| r.line).collect();
        assert_eq!(lines, [2, 3]);
        assert!(chunk.iter().all(|r| r.ray.is_ok()));
        chunk.clear();
        assert!(!source.next_chunk(8, &mut chunk).unwrap());
    }

    /// Wraps a source, counting its `next_chunk` calls and saying on a channel when
    /// it is dropped. The reader thread owns its source, so the drop happens when,
    /// and only when, that thread's loop has ended.
    struct Watched<S> {
        inner: S,
        calls: Arc<AtomicUsize>,
        dropped: Option<mpsc::Sender<()>>,
    }

    impl<S: Source<u64>> Source<u64> for Watched<S> {
        fn next_chunk(&mut self, max: usize, out: &mut Vec<u64>) -> Result<bool, Error> {
            self.calls.fetch_add(1, Ordering::SeqCst);
            self.inner.next_chunk(max, out)
        }

        fn name(&self) -> &str {
            self.inner.name()
        }
    }

    impl<S> Drop for Watched<S> {
        fn drop(&mut self) {
            if let Some(tx) = self.dropped.take() {
                let _ = tx.send(());
            }
        }
    }

    #[test]
    fn dropping_the_reader_early_stops_its_thread() {
        let ahead = 1;
        let calls = Arc::new(AtomicUsize::new(0));
        let (dropped, stopped) = mpsc::channel();
        let src = Watched {
            inner: counting(u64::MAX, false),
            calls: Arc::clone(&calls),
            dropped: Some(dropped),
        };
        let mut r = ReadAhead::spawn(src, 4, ahead).unwrap();
        let mut chunk = Vec::new();
        assert!(r.next_chunk(4, &mut chunk).unwrap());
        drop(r);
        // An endless source: only the failed send to the dropped ReadAhead ends the
        // reader, and with it the source.
        stopped
            .recv_timeout(Duration::from_secs(10))
            .expect("the reader thread still runs 10 s after its ReadAhead was dropped");
        // One chunk taken by the caller, at most `ahead` waiting, one being read.
        let n = calls.load(Ordering::SeqCst);
        assert!(
            n <= ahead + 2,
            "the reader read {n} chunks, more than it may be ahead"
        );
    }
}
