//! The subcommands, and the few things they share: loading a mesh and building its
//! BVH with timings, opening the output, and the `--stats` line.
//!
//! Each command is `run(args, common) -> Result<(), Error>`; `main` maps the error to
//! an exit code and nothing else.

pub mod bench;
pub mod cast;
pub mod info;
pub mod pick;
pub mod rays;
pub mod render;

use crate::Error;
use crate::bvh::{BuildQuality, Bvh};
use crate::cli::{Cli, Command, Common};
use crate::scene::{LoadOptions, Scene};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<(), Error> {
    configure_threads(cli.common.threads)?;
    match &cli.command {
        Command::Info(a) => info::run(a, &cli.common),
        Command::Cast(a) => cast::run(a, &cli.common),
        Command::Render(a) => render::run(a, &cli.common),
        Command::Pick(a) => pick::run(a, &cli.common),
        Command::Rays(a) => rays::run(a, &cli.common),
        Command::Bench(a) => bench::run(a, &cli.common),
    }
}

/// More worker threads than this only cost memory and start-up time.
pub const MAX_THREADS: usize = 256;

/// Sets up the rayon pool: `--threads N`, and stacks big enough for deep trees.
fn configure_threads(threads: Option<usize>) -> Result<(), Error> {
    if let Some(n) = threads.filter(|n| !(1..=MAX_THREADS).contains(n)) {
        return Err(Error::usage(format!(
            "--threads must be between 1 and {MAX_THREADS}, not {n}"
        )));
    }
    let mut b = rayon::ThreadPoolBuilder::new().stack_size(32 << 20);
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    // A second call (tests running commands in one process) keeps the first pool.
    let _ = b.build_global();
    Ok(())
}

/// Seconds spent in each stage, for `--stats` and `bench`.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    pub load: f64,
    pub build: f64,
    pub read: f64,
    pub trace: f64,
    pub write: f64,
    pub total: f64,
}

impl StageTimes {
    /// The `--stats` JSON line.
    pub fn json(&self, counts: &cast::Counts) -> String {
        serde_json::json!({
            "load_s": self.load,
            "build_s": self.build,
            "read_s": self.read,
            "trace_s": self.trace,
            "write_s": self.write,
            "total_s": self.total,
            "rays": counts.rays,
            "hits": counts.hits,
            "errors": counts.errors,
            "threads": rayon::current_num_threads(),
        })
        .to_string()
    }
}

/// A loaded scene with its BVH.
pub struct Loaded {
    pub scene: Scene,
    pub bvh: Bvh,
    pub times: StageTimes,
}

impl Loaded {
    /// Loads `path`, prints its warnings (unless quiet), builds the BVH with a quality
    /// chosen for `rays` expected rays.
    pub fn load(
        path: &Path,
        common: &Common,
        quality: BuildQuality,
        rays: Option<u64>,
    ) -> Result<Loaded, Error> {
        let t = Instant::now();
        let scene = load_scene(path, common)?;
        let load = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let bvh = Bvh::build(&scene, quality.resolve(rays, scene.triangles().len()));
        let build = t.elapsed().as_secs_f64();
        Ok(Loaded {
            scene,
            bvh,
            times: StageTimes {
                load,
                build,
                ..StageTimes::default()
            },
        })
    }
}

/// Loads a scene and reports its warnings on stderr.
pub fn load_scene(path: &Path, common: &Common) -> Result<Scene, Error> {
    let options = LoadOptions {
        scene: common.scene,
    };
    let scene = Scene::load(path, &options)?;
    if !common.quiet {
        for w in scene.warnings() {
            crate::note!("raypick: warning: {}: {w}", path.display());
        }
    }
    Ok(scene)
}

/// Where records go: stdout or a file, buffered; a closed pipe is reported as
/// [`Error::BrokenPipe`] so `main` can exit 0.
pub struct Output {
    path: PathBuf,
    inner: Box<dyn Write + Send>,
}

impl Output {
    pub fn open(path: Option<&Path>) -> Result<Output, Error> {
        match path {
            None => Ok(Self::stdout()),
            Some(p) if p == Path::new("-") => Ok(Self::stdout()),
            Some(p) => {
                let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
                Ok(Output {
                    path: p.to_path_buf(),
                    inner: Box::new(std::io::BufWriter::with_capacity(1 << 20, f)),
                })
            }
        }
    }

    fn stdout() -> Output {
        Output {
            path: PathBuf::from("<stdout>"),
            inner: Box::new(std::io::BufWriter::with_capacity(
                1 << 20,
                std::io::stdout(),
            )),
        }
    }

    pub fn write(&mut self, bytes: &[u8]) -> Result<(), Error> {
        self.inner
            .write_all(bytes)
            .map_err(|e| Error::write(&self.path, e))
    }

    pub fn finish(&mut self) -> Result<(), Error> {
        self.inner.flush().map_err(|e| Error::write(&self.path, e))
    }
}

/// Parses `x,y,z`-style lists of numbers for flags, naming the flag on error.
pub fn parse_numbers<const N: usize>(flag: &str, s: &str) -> Result<[f32; N], Error> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(Error::usage(format!(
            "{flag}: expected {N} comma-separated numbers, got {:?}",
            s
        )));
    }
    let mut out = [0f32; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| Error::usage(format!("{flag}: {p:?} is not a finite number")))?;
    }
    Ok(out)
}
