//! Where output bytes go: stdout or a file, buffered.
//!
//! Every writer of records, rays or reports writes through a [`Destination`], so a
//! closed pipe is reported the same way everywhere: as [`Error::BrokenPipe`], which
//! the command line turns into a quiet exit 0 (`raypick ... | head`).

use crate::Error;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Bytes buffered before a write reaches the file or pipe.
const BUFFER: usize = 1 << 20;

/// A buffered output: stdout (`None` or `-`) or a file, created (truncated) on open.
pub struct Destination {
    path: PathBuf,
    inner: Box<dyn Write + Send>,
}

impl Destination {
    /// Opens `path`: `None` and `-` mean stdout.
    pub fn open(path: Option<&Path>) -> Result<Destination, Error> {
        match path {
            Some(p) if p != Path::new("-") => {
                let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
                Ok(Destination::file(p, f))
            }
            _ => Ok(Destination::stdout()),
        }
    }

    /// Writes to a file opened elsewhere (a temporary file, say); messages name
    /// `path`.
    pub fn file(path: &Path, file: std::fs::File) -> Destination {
        Destination {
            path: path.to_path_buf(),
            inner: Box::new(std::io::BufWriter::with_capacity(BUFFER, file)),
        }
    }

    /// Standard output.
    pub fn stdout() -> Destination {
        Destination {
            path: PathBuf::from("<stdout>"),
            inner: Box::new(std::io::BufWriter::with_capacity(BUFFER, std::io::stdout())),
        }
    }

    /// Writes all of `bytes` (buffered).
    pub fn write(&mut self, bytes: &[u8]) -> Result<(), Error> {
        self.inner
            .write_all(bytes)
            .map_err(|e| Error::write(&self.path, e))
    }

    /// Flushes what is buffered, so a reader on the other end sees it now.
    pub fn finish(&mut self) -> Result<(), Error> {
        self.inner.flush().map_err(|e| Error::write(&self.path, e))
    }
}
