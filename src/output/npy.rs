//! Grid files: the values of a [`Grid`], as a NumPy `.npy` array or as bare
//! little-endian values with a JSON sidecar.
//!
//! A [`GridWriter`] streams one array over a grid, in C order (the x index
//! slowest, z fastest; see [`crate::grid`]), so a grid evaluated slab by slab never
//! has to be in memory whole. The file format comes from the path:
//!
//! - `.npy`, or `-` for stdout: a NumPy array file, format version 1.0, with the
//!   header laid out byte for byte as `np.save` lays it out (the preamble padded
//!   with spaces to a multiple of 64 bytes and ended by `\n`, so `np.load(f,
//!   mmap_mode="r")` maps it aligned); version 2.0 only if the header does not fit
//!   version 1.0's 16-bit length, which no three-axis shape needs;
//! - `.raw` or `.bin`: the bare values, and beside them `PATH.json` (the path with
//!   `.json` appended: `sdf.raw.json`), the [`metadata_json`] of the grid.
//!
//! Extensions are matched in any case; any other is an error that lists these.
//! The value types are [`Dtype`]s: float32 (`<f4`), bool (`|b1`, one byte 0 or 1)
//! and uint32 (`<u4`).
//!
//! Files are written to a temporary file beside the destination and renamed onto
//! it by [`GridWriter::finish`], once every value has come: a run that fails, or a
//! writer dropped before it finishes, leaves no file behind and an existing file as
//! it was. (A sidecar is renamed just after its data file.) Paths that are not
//! regular files (`/dev/null`, a named pipe) and stdout are written in place, and
//! there an incomplete array is only reported by `finish`; NumPy refuses such a
//! file, whose header promises more values than it holds.

use crate::Error;
use crate::grid::Grid;
use crate::output::Destination;
use std::ffi::OsString;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The type of a grid array's values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    /// 32-bit floats (distances).
    F32,
    /// One byte, 0 or 1 (occupancy).
    Bool,
    /// 32-bit unsigned integers (triangle ids; [`crate::scene::NONE`] for none).
    U32,
}

impl Dtype {
    /// NumPy's name: `float32`, `bool`, `uint32`.
    pub fn name(self) -> &'static str {
        match self {
            Dtype::F32 => "float32",
            Dtype::Bool => "bool",
            Dtype::U32 => "uint32",
        }
    }

    /// NumPy's type string (`dtype.str`), byte order included: `<f4`, `|b1`, `<u4`.
    pub fn descr(self) -> &'static str {
        match self {
            Dtype::F32 => "<f4",
            Dtype::Bool => "|b1",
            Dtype::U32 => "<u4",
        }
    }

    /// Bytes per value.
    pub fn size(self) -> usize {
        match self {
            Dtype::F32 | Dtype::U32 => 4,
            Dtype::Bool => 1,
        }
    }
}

/// The two grid file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridFormat {
    /// A NumPy `.npy` file (also what `-` writes to stdout).
    Npy,
    /// Bare little-endian values and a JSON sidecar.
    Raw,
}

impl GridFormat {
    /// From an output path's extension: `.npy` (and `-`, stdout), `.raw` or `.bin`,
    /// in any case. Any other is an error naming the path and the extensions known,
    /// so a command can check its `-o` before it starts computing.
    pub fn from_path(path: &Path) -> Result<GridFormat, Error> {
        if path == Path::new("-") {
            return Ok(GridFormat::Npy);
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("npy") => Ok(GridFormat::Npy),
            Some("raw" | "bin") => Ok(GridFormat::Raw),
            _ => {
                let what = match path.extension() {
                    Some(e) => format!("a .{} file", e.to_string_lossy()),
                    None => "a file without an extension".to_string(),
                };
                Err(Error::usage(format!(
                    "-o {}: raypick cannot write a grid to {what}; grids go to .npy files \
                     (or - for stdout), or to .raw or .bin files with a .json sidecar",
                    path.display()
                )))
            }
        }
    }
}

/// Values converted to bytes at a time, between writes.
const CHUNK: usize = 1 << 16;

/// Streams the values of one array over a grid into a `.npy` or raw file, in C
/// order, and checks at [`finish`](GridWriter::finish) that exactly
/// [`Grid::len`] values came.
///
/// ```
/// use glam::DVec3;
/// use raypick::grid::Grid;
/// use raypick::output::npy::{Dtype, GridWriter};
///
/// let grid = Grid::new([4, 3, 2], DVec3::ZERO, DVec3::ONE).unwrap();
/// let path = std::env::temp_dir().join(format!("raypick-doc-{}.npy", std::process::id()));
/// let mut out = GridWriter::create(&path, &grid, Dtype::F32).unwrap();
/// // Two x-planes at a time: each slab's values in C order, slab after slab.
/// for slab in grid.slabs(12) {
///     let mut values = Vec::with_capacity(slab.len() * grid.plane_len());
///     for i in slab {
///         for j in 0..3 {
///             for k in 0..2 {
///                 values.push(grid.point(i, j, k).length() as f32);
///             }
///         }
///     }
///     out.write_f32(&values).unwrap();
/// }
/// out.finish().unwrap();
/// assert_eq!(std::fs::metadata(&path).unwrap().len(), 128 + 4 * 24);
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub struct GridWriter {
    /// As given, for messages.
    path: PathBuf,
    dtype: Dtype,
    expected: u64,
    written: u64,
    data: Output,
    sidecar: Option<Output>,
    bytes: Vec<u8>,
}

impl GridWriter {
    /// Starts a file of `grid.len()` values of `dtype` at `path`: the format from
    /// its extension ([`GridFormat::from_path`]), `-` for a `.npy` on stdout. The
    /// header (or the sidecar) is prepared now; errors name the path.
    pub fn create(path: &Path, grid: &Grid, dtype: Dtype) -> Result<GridWriter, Error> {
        let format = GridFormat::from_path(path)?;
        let mut data = Output::create(path)?;
        let sidecar = match format {
            GridFormat::Npy => {
                data.write(&npy_header(grid, dtype))?;
                None
            }
            GridFormat::Raw => {
                let mut sidecar = Output::create(&sidecar_path(path))?;
                sidecar.write(metadata_json(grid, dtype).as_bytes())?;
                Some(sidecar)
            }
        };
        Ok(GridWriter {
            path: path.to_path_buf(),
            dtype,
            expected: grid.len(),
            written: 0,
            data,
            sidecar,
            bytes: Vec::new(),
        })
    }

    /// The type the writer takes.
    pub fn dtype(&self) -> Dtype {
        self.dtype
    }

    /// Appends the next float32 values (a [`Dtype::F32`] file). The `write_*`
    /// methods take values in C order, any number at a time; values of another
    /// type than the file's, or more than the grid has, are an internal error and
    /// nothing of them is written.
    pub fn write_f32(&mut self, values: &[f32]) -> Result<(), Error> {
        self.write(Dtype::F32, values, f32::to_le_bytes)
    }

    /// Appends the next bool values, as bytes 0 and 1 (a [`Dtype::Bool`] file).
    pub fn write_bool(&mut self, values: &[bool]) -> Result<(), Error> {
        self.write(Dtype::Bool, values, |b| [b as u8])
    }

    /// Appends the next uint32 values (a [`Dtype::U32`] file).
    pub fn write_u32(&mut self, values: &[u32]) -> Result<(), Error> {
        self.write(Dtype::U32, values, u32::to_le_bytes)
    }

    /// Checks that exactly `grid.len()` values came, flushes, and puts the file (and
    /// its sidecar) in place. Fewer values are an (internal) error, and then nothing
    /// is put in place: the temporary file is removed, and a file that was at the
    /// path stays as it was (on stdout or a device, the short array stays written).
    pub fn finish(self) -> Result<(), Error> {
        if self.written != self.expected {
            return Err(self.internal(format!(
                "{} of the grid's {} values were written",
                self.written, self.expected
            )));
        }
        self.data.commit()?;
        if let Some(sidecar) = self.sidecar {
            sidecar.commit()?;
        }
        Ok(())
    }

    /// Writes `values` as `to_bytes` turns them into bytes. A value type that is
    /// not the file's, or more values than the grid has, is an internal error
    /// (nothing is written).
    fn write<T: Copy, const N: usize>(
        &mut self,
        dtype: Dtype,
        values: &[T],
        to_bytes: impl Fn(T) -> [u8; N],
    ) -> Result<(), Error> {
        if dtype != self.dtype {
            return Err(self.internal(format!(
                "{} values given to a grid file of {}",
                dtype.name(),
                self.dtype.name()
            )));
        }
        if self.written + values.len() as u64 > self.expected {
            return Err(self.internal(format!(
                "{} more values given after {}, but the grid has {}",
                values.len(),
                self.written,
                self.expected
            )));
        }
        for chunk in values.chunks(CHUNK) {
            self.bytes.clear();
            for &v in chunk {
                self.bytes.extend_from_slice(&to_bytes(v));
            }
            self.data.write(&self.bytes)?;
            self.written += chunk.len() as u64;
        }
        Ok(())
    }

    fn internal(&self, message: String) -> Error {
        Error::usage(format!(
            "internal error: {}: {message}",
            self.path.display()
        ))
    }
}

/// The sidecar of a raw file: its path with `.json` appended (`sdf.raw.json`).
pub fn sidecar_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".json");
    PathBuf::from(name)
}

/// What a reader needs to know to use an array over `grid` of `dtype`, as a JSON
/// object of one key per line, ending in a newline: `dtype` (NumPy's name),
/// `descr` (NumPy's type string), `shape` `[nx, ny, nz]`, `order` (`"C"`),
/// `byte_order` (`"little"`), the box's `min` and `max` corners, the `spacing`
/// between samples, the `first_point` (the sample `[0, 0, 0]`) and the
/// `convention` in words. It is the sidecar of raw files, and serves `.npy`
/// files equally well.
pub fn metadata_json(grid: &Grid, dtype: Dtype) -> String {
    fn json<T: serde::Serialize + ?Sized>(value: &T) -> String {
        serde_json::to_string(value).expect("plain data serialises")
    }
    let fields: [(&str, String); 10] = [
        ("dtype", json(&dtype.name())),
        ("descr", json(&dtype.descr())),
        ("shape", json(&grid.dims())),
        ("order", json(&"C")),
        ("byte_order", json(&"little")),
        ("min", json(&grid.min().to_array())),
        ("max", json(&grid.max().to_array())),
        ("spacing", json(&grid.spacing().to_array())),
        ("first_point", json(&grid.point(0, 0, 0).to_array())),
        ("convention", json(&CONVENTION)),
    ];
    let lines: Vec<String> = fields
        .iter()
        .map(|(key, value)| format!("  \"{key}\": {value}"))
        .collect();
    format!("{{\n{}\n}}\n", lines.join(",\n"))
}

/// The grid convention in a sentence, for the sidecar.
const CONVENTION: &str = "value [i, j, k] (C order: i slowest, k fastest) is the sample at \
                          the centre of cell (i, j, k): min + (index + 0.5) * (max - min) / \
                          shape on each axis";

/// The `.npy` preamble of an array over `grid`.
fn npy_header(grid: &Grid, dtype: Dtype) -> Vec<u8> {
    header(&grid.dims().map(|n| n as u64), dtype.descr())
}

/// The `.npy` preamble (magic, version, header length, header) of a C-order array
/// of `shape`, laid out as NumPy's `np.save` lays it out: the dict's keys sorted,
/// the room NumPy leaves for the first axis to grow to 21 digits, then spaces and
/// a `\n` up to a multiple of 64 bytes. Version 1.0 (a 16-bit header length),
/// or 2.0 (32-bit) when the header is longer than 65535 bytes.
fn header(shape: &[u64], descr: &str) -> Vec<u8> {
    const ALIGN: usize = 64;
    const GROWTH_DIGITS: usize = 21;
    let dims: Vec<String> = shape.iter().map(u64::to_string).collect();
    // Python's repr of a tuple: `()`, `(5,)`, `(2, 3, 4)`.
    let tuple = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {tuple}, }}");
    if let Some(first) = dims.first() {
        dict.extend(std::iter::repeat_n(
            ' ',
            GROWTH_DIGITS.saturating_sub(first.len()),
        ));
    }
    // The dict, spaces, and the newline fill the preamble to the next multiple of
    // 64 (a full 64 more when it is one already, as NumPy does).
    let padded = |prefix: usize| {
        let text = dict.len() + 1;
        text + ALIGN - (prefix + text) % ALIGN
    };
    let mut out = b"\x93NUMPY".to_vec();
    let len = padded(10);
    if let Ok(short) = u16::try_from(len) {
        out.extend_from_slice(&[1, 0]);
        out.extend_from_slice(&short.to_le_bytes());
    } else {
        let len = padded(12);
        out.extend_from_slice(&[2, 0]);
        out.extend_from_slice(&(len as u32).to_le_bytes());
    }
    let start = out.len();
    out.extend_from_slice(dict.as_bytes());
    let len = padded(start);
    out.resize(start + len - 1, b' ');
    out.push(b'\n');
    out
}

/// Where a grid file's bytes go until it is complete: a temporary file renamed
/// onto the destination by [`Output::commit`] and removed if dropped before;
/// stdout and paths that are not regular files are written directly.
struct Output {
    /// As given, for messages.
    path: PathBuf,
    dest: Option<Destination>,
    /// The temporary file and the file it becomes.
    rename: Option<(PathBuf, PathBuf)>,
}

impl Output {
    fn create(path: &Path) -> Result<Output, Error> {
        let direct = |dest| Output {
            path: path.to_path_buf(),
            dest: Some(dest),
            rename: None,
        };
        if path == Path::new("-") {
            return Ok(direct(Destination::stdout()));
        }
        let (target, permissions) = match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(Error::io(path, io::ErrorKind::IsADirectory.into()));
            }
            // A device or a pipe: written as it is.
            Ok(m) if !m.is_file() => return Ok(direct(Destination::open(Some(path))?)),
            // A regular file, perhaps through symbolic links: the file itself is
            // replaced, keeping its permissions.
            Ok(m) => {
                let target = std::fs::canonicalize(path).map_err(|e| Error::io(path, e))?;
                (target, Some(m.permissions()))
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => (path.to_path_buf(), None),
            Err(e) => return Err(Error::io(path, e)),
        };
        let Some(name) = target.file_name() else {
            return Err(Error::io(path, io::ErrorKind::InvalidInput.into()));
        };
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let mut temp_name = OsString::from(".");
        temp_name.push(name);
        temp_name.push(format!(
            ".{}-{}.tmp",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let temp = target.with_file_name(temp_name);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|e| Error::io(path, e))?;
        if let Some(permissions) = permissions {
            // Best effort: the data matters more than the mode bits.
            let _ = file.set_permissions(permissions);
        }
        Ok(Output {
            path: path.to_path_buf(),
            dest: Some(Destination::file(path, file)),
            rename: Some((temp, target)),
        })
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), Error> {
        self.dest
            .as_mut()
            .expect("open until committed")
            .write(bytes)
    }

    /// Flushes and puts the file in place.
    fn commit(mut self) -> Result<(), Error> {
        let mut dest = self.dest.take().expect("open until committed");
        dest.finish()?;
        drop(dest);
        if let Some((temp, target)) = self.rename.take()
            && let Err(e) = std::fs::rename(&temp, &target)
        {
            let _ = std::fs::remove_file(&temp);
            return Err(Error::io(&self.path, e));
        }
        Ok(())
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        drop(self.dest.take());
        if let Some((temp, _)) = self.rename.take() {
            let _ = std::fs::remove_file(temp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn grid(dims: [usize; 3]) -> Grid {
        Grid::new(dims, DVec3::new(-1.0, 0.0, 2.0), DVec3::new(1.0, 3.0, 2.5)).unwrap()
    }

    /// An `.npy` file read back without trusting the writer: the preamble checked
    /// byte by byte, the header dict's text taken apart, the values returned raw.
    struct Npy {
        version: u8,
        descr: String,
        shape: Vec<u64>,
        data: Vec<u8>,
    }

    fn read_npy(bytes: &[u8]) -> Npy {
        assert_eq!(&bytes[..6], b"\x93NUMPY", "magic");
        let version = bytes[6];
        assert_eq!(bytes[7], 0, "minor version");
        let (len, start) = match version {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 => (
                u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
                12,
            ),
            v => panic!("version {v}"),
        };
        let end = start + len;
        assert_eq!(end % 64, 0, "preamble of {end} bytes");
        assert_eq!(bytes[end - 1], b'\n');
        let text = std::str::from_utf8(&bytes[start..end - 1]).unwrap();
        let text = text.trim_end_matches(' ');
        let inner = text
            .strip_prefix('{')
            .and_then(|t| t.strip_suffix('}'))
            .expect("a dict");
        let value = |key: &str| {
            let at = inner.find(&format!("'{key}': ")).expect(key) + key.len() + 4;
            &inner[at..]
        };
        let descr = value("descr");
        let descr = descr[1..descr[1..].find('\'').unwrap() + 1].to_string();
        assert!(value("fortran_order").starts_with("False,"));
        let shape = value("shape");
        let shape = &shape[1..shape.find(')').unwrap()];
        let shape = shape
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse().unwrap())
            .collect();
        Npy {
            version,
            descr,
            shape,
            data: bytes[end..].to_vec(),
        }
    }

    fn words(data: &[u8]) -> Vec<[u8; 4]> {
        assert_eq!(data.len() % 4, 0);
        data.chunks(4).map(|c| c.try_into().unwrap()).collect()
    }

    #[test]
    fn dtypes_have_numpy_names() {
        let all = [Dtype::F32, Dtype::Bool, Dtype::U32];
        assert_eq!(all.map(Dtype::name), ["float32", "bool", "uint32"]);
        assert_eq!(all.map(Dtype::descr), ["<f4", "|b1", "<u4"]);
        assert_eq!(all.map(Dtype::size), [4, 1, 4]);
    }

    #[test]
    fn headers_are_laid_out_as_numpy_does() {
        for dtype in [Dtype::F32, Dtype::Bool, Dtype::U32] {
            let h = npy_header(&grid([2, 3, 4]), dtype);
            // What np.save writes for an array of this shape and type.
            let dict = format!(
                "{{'descr': '{}', 'fortran_order': False, 'shape': (2, 3, 4), }}",
                dtype.descr()
            );
            let mut want = b"\x93NUMPY\x01\x00\x76\x00".to_vec();
            want.extend_from_slice(dict.as_bytes());
            want.resize(127, b' ');
            want.push(b'\n');
            assert_eq!(h, want, "{}", String::from_utf8_lossy(&h));
        }
        // The largest grid still fits 128 bytes.
        let h = header(&[65536, 65536, 65536], "<f4");
        assert_eq!((h.len(), &h[6..10]), (128, &[1, 0, 118, 0][..]));
        let text = std::str::from_utf8(&h[10..]).unwrap();
        assert!(text.starts_with(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (65536, 65536, 65536), }  "
        ));
    }

    #[test]
    fn long_headers_pad_to_the_next_64_and_then_switch_version() {
        // Twenty axes: 192 bytes, as numpy writes it.
        let h = header(&[7; 20], "<u4");
        assert_eq!(h.len(), 192);
        assert_eq!(&h[6..10], &[1, 0, 182, 0]);
        assert_eq!(h[191], b'\n');
        let npy = read_npy(&h);
        assert_eq!(
            (npy.version, npy.shape, npy.descr),
            (1, vec![7; 20], "<u4".into())
        );
        // A header past 65535 bytes needs version 2.0's 32-bit length (numpy writes
        // 90112 bytes for these 30000 axes).
        let h = header(&[1; 30000], "<f4");
        assert_eq!(h.len(), 90112);
        assert_eq!(&h[6..8], &[2, 0]);
        assert_eq!(u32::from_le_bytes(h[8..12].try_into().unwrap()), 90100);
        let npy = read_npy(&h);
        assert_eq!((npy.version, npy.shape.len()), (2, 30000));
        // Every length pads to a multiple of 64 with at least the newline.
        for n in 0..40 {
            let h = header(&vec![3; n], "<f4");
            assert_eq!(h.len() % 64, 0);
            assert!(h.ends_with(b" \n") || h.ends_with(b"}\n"));
            assert_eq!(read_npy(&h).shape, vec![3; n]);
        }
        assert!(String::from_utf8_lossy(&header(&[5], "<f4")).contains("'shape': (5,), "));
        assert!(String::from_utf8_lossy(&header(&[], "<f4")).contains("'shape': (), }"));
    }

    #[test]
    fn npy_files_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid([3, 2, 2]);
        let n = g.len() as usize;

        let path = dir.path().join("d.npy");
        let floats: Vec<f32> = (0..n).map(|i| i as f32 * 0.5 - 1.0).collect();
        let mut w = GridWriter::create(&path, &g, Dtype::F32).unwrap();
        w.write_f32(&floats[..5]).unwrap();
        w.write_f32(&[]).unwrap();
        w.write_f32(&floats[5..]).unwrap();
        w.finish().unwrap();
        let npy = read_npy(&std::fs::read(&path).unwrap());
        assert_eq!(
            (npy.version, &*npy.descr, &*npy.shape),
            (1, "<f4", &[3, 2, 2][..])
        );
        let back: Vec<f32> = words(&npy.data)
            .into_iter()
            .map(f32::from_le_bytes)
            .collect();
        assert_eq!(back, floats);

        let path = dir.path().join("o.NPY");
        let bools: Vec<bool> = (0..n).map(|i| i % 3 == 0).collect();
        let mut w = GridWriter::create(&path, &g, Dtype::Bool).unwrap();
        w.write_bool(&bools).unwrap();
        w.finish().unwrap();
        let npy = read_npy(&std::fs::read(&path).unwrap());
        assert_eq!((&*npy.descr, &*npy.shape), ("|b1", &[3, 2, 2][..]));
        let want: Vec<u8> = bools.iter().map(|&b| b as u8).collect();
        assert_eq!(npy.data, want);

        let path = dir.path().join("t.npy");
        let ids: Vec<u32> = (0..n as u32).map(|i| i * 1000).chain([u32::MAX]).collect();
        let mut w = GridWriter::create(&path, &g, Dtype::U32).unwrap();
        w.write_u32(&ids[1..]).unwrap();
        w.finish().unwrap();
        let npy = read_npy(&std::fs::read(&path).unwrap());
        assert_eq!(&*npy.descr, "<u4");
        let back: Vec<u32> = words(&npy.data)
            .into_iter()
            .map(u32::from_le_bytes)
            .collect();
        assert_eq!(back, ids[1..]);
        assert_eq!(back[n - 1], 4294967295);
    }

    #[test]
    fn large_grids_stream_in_slabs() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid([40, 30, 100]);
        let path = dir.path().join("big.npy");
        let mut w = GridWriter::create(&path, &g, Dtype::U32).unwrap();
        for slab in g.slabs(7000) {
            let mut values = Vec::new();
            for i in slab {
                for j in 0..30 {
                    for k in 0..100 {
                        values.push(g.flat_index(i, j, k) as u32);
                    }
                }
            }
            w.write_u32(&values).unwrap();
        }
        w.finish().unwrap();
        let npy = read_npy(&std::fs::read(&path).unwrap());
        let back: Vec<u32> = words(&npy.data)
            .into_iter()
            .map(u32::from_le_bytes)
            .collect();
        assert!(back.iter().enumerate().all(|(i, &v)| v == i as u32));
        assert_eq!(back.len(), 120_000);
    }

    #[test]
    fn raw_files_have_a_json_sidecar() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid([4, 3, 2]);
        for (name, dtype) in [
            ("d.raw", Dtype::F32),
            ("o.bin", Dtype::Bool),
            ("t.RAW", Dtype::U32),
        ] {
            let path = dir.path().join(name);
            let mut w = GridWriter::create(&path, &g, dtype).unwrap();
            match dtype {
                Dtype::F32 => w.write_f32(&[1.5; 24]).unwrap(),
                Dtype::Bool => w.write_bool(&[true; 24]).unwrap(),
                Dtype::U32 => w.write_u32(&[7; 24]).unwrap(),
            }
            w.finish().unwrap();
            let data = std::fs::read(&path).unwrap();
            assert_eq!(data.len(), 24 * dtype.size());
            match dtype {
                Dtype::F32 => assert_eq!(&data[..4], &1.5f32.to_le_bytes()),
                Dtype::Bool => assert!(data.iter().all(|&b| b == 1)),
                Dtype::U32 => assert_eq!(&data[..4], &[7, 0, 0, 0]),
            }
            let sidecar = dir.path().join(format!("{name}.json"));
            assert_eq!(sidecar_path(&path), sidecar);
            let text = std::fs::read_to_string(&sidecar).unwrap();
            assert_eq!(text, metadata_json(&g, dtype));
            let meta: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(meta["dtype"], dtype.name());
            assert_eq!(meta["descr"], dtype.descr());
            assert_eq!(meta["shape"], serde_json::json!([4, 3, 2]));
            assert_eq!(meta["order"], "C");
            assert_eq!(meta["byte_order"], "little");
            assert_eq!(meta["min"], serde_json::json!([-1.0, 0.0, 2.0]));
            assert_eq!(meta["max"], serde_json::json!([1.0, 3.0, 2.5]));
            assert_eq!(meta["spacing"], serde_json::json!([0.5, 1.0, 0.25]));
            assert_eq!(meta["first_point"], serde_json::json!([-0.75, 0.5, 2.125]));
            assert!(
                meta["convention"]
                    .as_str()
                    .unwrap()
                    .contains("centre of cell")
            );
        }
        // Nothing else is left in the directory.
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "d.raw",
                "d.raw.json",
                "o.bin",
                "o.bin.json",
                "t.RAW",
                "t.RAW.json"
            ]
        );
    }

    #[test]
    fn metadata_numbers_round_trip() {
        let g = Grid::new([3, 7, 11], DVec3::splat(0.1), DVec3::new(0.3, 1.7, 1e9)).unwrap();
        let text = metadata_json(&g, Dtype::F32);
        // serde_json's own float parser may be an ulp off: read the numbers' text.
        let numbers = |key: &str| -> Vec<f64> {
            let at = text.find(&format!("\"{key}\": [")).expect(key) + key.len() + 5;
            let list = &text[at..at + text[at..].find(']').unwrap()];
            list.split(',').map(|x| x.trim().parse().unwrap()).collect()
        };
        assert_eq!(numbers("min"), g.min().to_array());
        assert_eq!(numbers("max"), g.max().to_array());
        assert_eq!(numbers("spacing"), g.spacing().to_array());
        assert_eq!(numbers("first_point"), g.point(0, 0, 0).to_array());
    }

    #[test]
    fn too_few_values_are_an_error_and_leave_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid([2, 2, 2]);
        for name in ["short.npy", "short.raw"] {
            let path = dir.path().join(name);
            let mut w = GridWriter::create(&path, &g, Dtype::F32).unwrap();
            w.write_f32(&[0.0; 7]).unwrap();
            let e = w.finish().unwrap_err().to_string();
            assert!(e.starts_with("internal error: "), "{e}");
            assert!(
                e.ends_with(&format!("{name}: 7 of the grid's 8 values were written")),
                "{e}"
            );
            // A writer dropped unfinished leaves nothing either.
            let w = GridWriter::create(&path, &g, Dtype::F32).unwrap();
            drop(w);
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn too_many_values_or_the_wrong_type_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid([2, 2, 2]);
        let path = dir.path().join("g.npy");
        let mut w = GridWriter::create(&path, &g, Dtype::Bool).unwrap();
        assert_eq!(w.dtype(), Dtype::Bool);
        let e = w.write_f32(&[0.0; 8]).unwrap_err().to_string();
        assert!(
            e.ends_with("g.npy: float32 values given to a grid file of bool"),
            "{e}"
        );
        w.write_bool(&[true; 5]).unwrap();
        let e = w.write_bool(&[true; 4]).unwrap_err().to_string();
        assert!(
            e.ends_with("4 more values given after 5, but the grid has 8"),
            "{e}"
        );
        // Nothing of a refused write was written.
        w.write_bool(&[false; 3]).unwrap();
        w.finish().unwrap();
        let npy = read_npy(&std::fs::read(&path).unwrap());
        assert_eq!(npy.data, [1, 1, 1, 1, 1, 0, 0, 0]);
    }

    #[test]
    fn files_are_replaced_only_when_complete() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid([1, 1, 2]);
        let path = dir.path().join("g.npy");
        std::fs::write(&path, "old").unwrap();
        let mut w = GridWriter::create(&path, &g, Dtype::F32).unwrap();
        w.write_f32(&[1.0]).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert!(w.finish().is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        let mut w = GridWriter::create(&path, &g, Dtype::F32).unwrap();
        w.write_f32(&[1.0, 2.0]).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        w.finish().unwrap();
        assert_eq!(std::fs::read(&path).unwrap().len(), 128 + 8);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn links_are_followed_and_devices_written_directly() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid([1, 1, 1]);
        let target = dir.path().join("target.npy");
        std::fs::write(&target, "old").unwrap();
        let link = dir.path().join("link.npy");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let mut w = GridWriter::create(&link, &g, Dtype::U32).unwrap();
        w.write_u32(&[9]).unwrap();
        w.finish().unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&target).unwrap().len(), 132);
        // /dev/null is not replaced by a regular file: it is written to. Its name
        // has no grid extension, so it is checked through the writer's output.
        let mut out = Output::create(Path::new("/dev/null")).unwrap();
        out.write(b"x").unwrap();
        assert!(out.rename.is_none());
        out.commit().unwrap();
    }

    #[test]
    fn unwritable_paths_and_unknown_extensions_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid([1, 1, 1]);
        let e = GridWriter::create(&dir.path().join("g.csv"), &g, Dtype::F32)
            .err()
            .unwrap()
            .to_string();
        assert!(e.starts_with("-o "), "{e}");
        assert!(
            e.ends_with(
                "g.csv: raypick cannot write a grid to a .csv file; grids go to .npy files \
                 (or - for stdout), or to .raw or .bin files with a .json sidecar"
            ),
            "{e}"
        );
        let e = GridFormat::from_path(Path::new("grid"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("to a file without an extension;"), "{e}");
        assert_eq!(
            GridFormat::from_path(Path::new("-")).unwrap(),
            GridFormat::Npy
        );
        assert_eq!(
            GridFormat::from_path(Path::new("a.Bin")).unwrap(),
            GridFormat::Raw
        );

        let missing = dir.path().join("no/such/dir/g.npy");
        let e = GridWriter::create(&missing, &g, Dtype::F32).err().unwrap();
        assert!(
            matches!(&e, Error::Io { path, .. } if *path == missing),
            "{e}"
        );
        let folder = dir.path().join("folder.npy");
        std::fs::create_dir(&folder).unwrap();
        let e = GridWriter::create(&folder, &g, Dtype::F32).err().unwrap();
        assert!(
            matches!(&e, Error::Io { path, .. } if *path == folder),
            "{e}"
        );
        assert!(e.to_string().ends_with("folder.npy: is a directory"), "{e}");
        // A raw file whose sidecar cannot be written fails before any value.
        std::fs::create_dir(dir.path().join("g.raw.json")).unwrap();
        let e = GridWriter::create(&dir.path().join("g.raw"), &g, Dtype::F32)
            .err()
            .unwrap();
        assert!(e.to_string().ends_with("g.raw.json: is a directory"), "{e}");
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["folder.npy", "g.raw.json"]);
    }
}
