//! `raypick render`: one ray per pixel of a camera, written as EXR render passes
//! (and an optional PNG preview of one pass).
//!
//! The tracing is the library's [`raypick::render`]; this command checks that the
//! image fits in memory and that the outputs can be written before the work
//! starts, shows a progress bar on a terminal, and writes the files. The header's
//! `raypickCamera` string holds flags that re-create the camera
//! (`--camera-to-world ... --intrinsics ... --size WxH`).

use super::{engine, load_scene};
use crate::cli::config::{Common, Render};
use raypick::Error;
use raypick::output::exr::channels::Channel;
use raypick::output::exr::{self, PassImage};
use raypick::output::png::{Pass, Preview};
use raypick::rays::camera::Camera;
use raypick::render::{Wants, render_bands};
use std::io::Write;

/// Largest amount of channel data a render holds in memory.
const MEMORY_LIMIT: u64 = 8 << 30;

pub fn run(c: &Render, common: &Common) -> Result<(), Error> {
    let builder = engine(common, &c.tracing);
    let (scene, load_s) = load_scene(&builder, &c.meshes, common)?;
    let camera = Camera::from_spec(&c.camera, Some(&scene))?;
    if common.verbose {
        note!("raypick: camera: {}", camera.as_flags());
    }
    let preview_bytes = match (&c.preview, c.pass) {
        (None, _) => 0,
        (Some(_), Pass::Depth) => 7,
        (Some(_), _) => 3,
    };
    check_memory(&camera, &c.channels, c.half, preview_bytes)?;
    check_writable(&c.output)?;
    if let Some(p) = &c.preview {
        check_writable(p)?;
    }
    let engine = builder
        .expected_rays(Some(camera.pixels()))
        .loaded_in(load_s)
        .build(scene);
    let wants = Wants::of(&c.channels, c.preview.as_ref().map(|_| c.pass));
    let mut image = PassImage::new(camera.width, camera.height, &c.channels, c.half);
    image.set_text("raypickCamera", &camera.as_flags());
    let mut preview = c
        .preview
        .as_ref()
        .map(|_| Preview::new(c.pass, camera.width, camera.height));
    let progress = Progress::new(!common.quiet && super::shows_progress());
    let tracer = engine.tracer();
    let show = |done, total| progress.update(done, total);
    render_bands(&tracer, &camera, &wants, show, |samples| {
        image.push(samples);
        if let Some(p) = &mut preview {
            p.push(samples);
        }
    });
    progress.done();
    image.write(&c.output, c.layout, c.compression)?;
    if let (Some(p), Some(path)) = (preview, &c.preview) {
        p.write(path)?;
    }
    Ok(())
}

/// Refuses renders whose channels (and preview, `preview` bytes a pixel) would not
/// fit in [`MEMORY_LIMIT`].
fn check_memory(
    camera: &Camera,
    selected: &[Channel],
    half: bool,
    preview: u64,
) -> Result<(), Error> {
    let bytes = camera.pixels() * (exr::bytes_per_pixel(selected, half) + preview);
    if bytes > MEMORY_LIMIT {
        return Err(Error::usage(format!(
            "--size: {}x{} with {} channels needs {:.1} GiB of memory (the limit is {} GiB): \
             choose fewer --channels, --half or a smaller --size",
            camera.width,
            camera.height,
            selected.len(),
            bytes as f64 / (1u64 << 30) as f64,
            MEMORY_LIMIT >> 30
        )));
    }
    Ok(())
}

/// Fails before the render, not after it, when an output cannot be created. An
/// existing file is opened without truncation and a new one removed again, so a run
/// that fails later leaves earlier outputs as they were.
fn check_writable(path: &std::path::Path) -> Result<(), Error> {
    if path == std::path::Path::new("-") {
        return Ok(());
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}

/// A one-line progress bar on stderr, or nothing.
struct Progress {
    enabled: bool,
}

impl Progress {
    fn new(enabled: bool) -> Progress {
        Progress { enabled }
    }

    fn update(&self, done: u64, total: u64) {
        if !self.enabled {
            return;
        }
        let width = 30;
        let filled = (done * width / total.max(1)) as usize;
        let bar = format!(
            "{}{}",
            "#".repeat(filled),
            "-".repeat(width as usize - filled)
        );
        let pct = done * 100 / total.max(1);
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\rraypick render [{bar}] {pct:>3}% ({done}/{total} rows)"
        );
        let _ = err.flush();
    }

    fn done(&self) {
        if self.enabled {
            let _ = writeln!(std::io::stderr());
        }
    }
}
