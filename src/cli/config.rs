//! The command line checked: every range, every combination, every choice, turned
//! into the library's settings before any work starts.
//!
//! [`Config::from_cli`] is the one place a flag's value is judged; its errors name
//! the flag. What can only be judged against a loaded scene (a field that names an
//! attribute, a pixel inside the camera's image) is checked by the command that
//! loads it.

use super::args::{self, Cli, Command as RawCommand};
use raypick::Error;
use raypick::bvh::BuildQuality;
use raypick::intersect::KernelKind;
use raypick::output::OutputFormat;
use raypick::output::exr::ExrCompression;
use raypick::output::exr::channels::{self, Channel, Layout};
use raypick::output::png::Pass;
use raypick::query::{Cull, Query};
use raypick::rays::camera::Spec;
use raypick::rays::{RayDefaults, RayFormat};
use raypick::stream::{Misses, OnError};
use std::path::{Path, PathBuf};

/// More worker threads than this only cost memory and start-up time.
pub const MAX_THREADS: usize = 256;

/// A checked command line.
#[derive(Debug)]
pub struct Config {
    pub common: Common,
    pub command: Command,
}

/// Options every command takes.
#[derive(Clone, Debug, Default)]
pub struct Common {
    /// Worker threads; `None`: one per core.
    pub threads: Option<usize>,
    /// The glTF scene to load; `None`: the file's default scene.
    pub scene: Option<usize>,
    /// STL vertices that share a position are counted once.
    pub weld: bool,
    pub quiet: bool,
    pub verbose: bool,
}

/// A checked subcommand.
#[derive(Debug)]
pub enum Command {
    Info(Info),
    Cast(Cast),
    Render(Render),
    Pick(Pick),
    Rays(Rays),
    Bench(Bench),
    Completions(clap_complete::Shell),
    Man,
}

#[derive(Debug)]
pub struct Info {
    pub meshes: Vec<PathBuf>,
    pub json: bool,
}

/// How rays are tested and the tree is built.
#[derive(Clone, Copy, Debug)]
pub struct Tracing {
    pub kernel: KernelKind,
    pub cull: Cull,
    pub build: BuildQuality,
}

/// Which attributes hit records interpolate.
#[derive(Clone, Debug, PartialEq)]
pub enum Attributes {
    All,
    Named(Vec<String>),
}

/// What `cast` and `pick` write for each ray.
#[derive(Debug)]
pub struct Records {
    pub query: Query,
    pub format: OutputFormat,
    /// `None`: stdout.
    pub output: Option<PathBuf>,
    pub defaults: RayDefaults,
    pub fields: Option<Vec<String>>,
    pub attributes: Attributes,
    pub misses: Misses,
    pub stats: bool,
    pub tracing: Tracing,
}

#[derive(Debug)]
pub struct Cast {
    pub meshes: Vec<PathBuf>,
    /// `None`: stdin.
    pub rays: Option<PathBuf>,
    pub input_format: Option<RayFormat>,
    pub records: Records,
    pub on_error: OnError,
}

#[derive(Debug)]
pub struct Render {
    pub meshes: Vec<PathBuf>,
    pub camera: Spec,
    pub output: PathBuf,
    pub channels: Vec<Channel>,
    pub half: bool,
    pub compression: ExrCompression,
    pub layout: Layout,
    pub preview: Option<PathBuf>,
    pub pass: Pass,
    pub tracing: Tracing,
}

#[derive(Debug)]
pub struct Pick {
    pub meshes: Vec<PathBuf>,
    pub camera: Spec,
    /// The `--pixel` texts; empty: pixels come from stdin.
    pub pixels: Vec<String>,
    pub records: Records,
}

#[derive(Debug)]
pub struct Rays {
    /// Possibly none: then the camera must be given in full.
    pub meshes: Vec<PathBuf>,
    pub camera: Spec,
    pub format: RayFormat,
    pub output: Option<PathBuf>,
}

/// Where `bench` gets its rays.
#[derive(Debug)]
pub enum BenchRays {
    File(PathBuf),
    Random { count: usize, seed: u64 },
    Camera(Box<Spec>),
}

#[derive(Debug)]
pub struct Bench {
    pub meshes: Vec<PathBuf>,
    pub rays: BenchRays,
    pub query: Query,
    pub repeat: usize,
    pub tracing: Tracing,
}

impl Config {
    /// Checks the parsed command line.
    pub fn from_cli(cli: Cli) -> Result<Config, Error> {
        let common = common(&cli.common)?;
        let command = match cli.command {
            RawCommand::Info(a) => Command::Info(Info {
                meshes: a.meshes.meshes,
                json: a.json,
            }),
            RawCommand::Cast(a) => Command::Cast(Cast {
                records: records(&a.query)?,
                meshes: a.meshes.meshes,
                rays: a.rays.filter(|p| p != Path::new("-")),
                input_format: a.input_format.map(Into::into),
                on_error: a.on_error.into(),
            }),
            RawCommand::Render(a) => Command::Render(render(a)?),
            RawCommand::Pick(a) => Command::Pick(Pick {
                camera: camera(&a.camera)?,
                records: records(&a.query)?,
                meshes: a.meshes.meshes,
                pixels: a.pixel,
            }),
            RawCommand::Rays(a) => Command::Rays(rays(a)?),
            RawCommand::Bench(a) => Command::Bench(bench(a)?),
            RawCommand::Completions(a) => Command::Completions(a.shell),
            RawCommand::Man => Command::Man,
        };
        Ok(Config { common, command })
    }
}

fn common(a: &args::Common) -> Result<Common, Error> {
    if let Some(n) = a.threads.filter(|n| !(1..=MAX_THREADS).contains(n)) {
        return Err(Error::usage(format!(
            "--threads must be between 1 and {MAX_THREADS}, not {n}"
        )));
    }
    Ok(Common {
        threads: a.threads,
        scene: a.scene,
        weld: a.weld,
        quiet: a.quiet,
        verbose: a.verbose,
    })
}

fn records(q: &args::QueryArgs) -> Result<Records, Error> {
    let output = q.output.clone().filter(|p| p != Path::new("-"));
    let format = match (q.format, output.as_deref()) {
        (Some(f), _) => f.into(),
        (None, None) => OutputFormat::default(),
        (None, Some(path)) => output_format(path)?,
    };
    let attributes = match q.attributes.trim() {
        "all" => Attributes::All,
        "none" | "" => Attributes::Named(Vec::new()),
        list => Attributes::Named(list.split(',').map(|n| n.trim().to_string()).collect()),
    };
    Ok(Records {
        query: q.query.into(),
        format,
        output,
        defaults: ray_defaults(q)?,
        fields: q.fields.clone(),
        attributes,
        misses: q.misses.into(),
        stats: q.stats,
        tracing: tracing(&q.tracing),
    })
}

/// The record format `-o PATH` names; an extension that names none is an error
/// (writing JSON Lines into `hits.parquet` would be a quiet wrong answer).
fn output_format(path: &Path) -> Result<OutputFormat, Error> {
    OutputFormat::from_path(path).ok_or_else(|| {
        let ext = path
            .extension()
            .map(|e| format!("a .{} file", e.to_string_lossy()))
            .unwrap_or_else(|| "a file without an extension".to_string());
        Error::usage(format!(
            "-o {}: raypick cannot write {ext}; records go to .jsonl, .ndjson, .json or \
             .csv files (or give --format jsonl|json|csv)",
            path.display()
        ))
    })
}

fn tracing(a: &args::TracingArgs) -> Tracing {
    Tracing {
        kernel: a.kernel.into(),
        cull: a.cull.into(),
        build: a.build.into(),
    }
}

fn rays(a: args::RaysArgs) -> Result<Rays, Error> {
    Ok(Rays {
        camera: camera(&a.camera)?,
        meshes: a.meshes,
        format: a.format.into(),
        output: a.output,
    })
}

/// `--tmin/--tmax/--line` as ray defaults.
fn ray_defaults(q: &args::QueryArgs) -> Result<RayDefaults, Error> {
    let mut d = RayDefaults::default();
    if q.line {
        d.tmin = f32::NEG_INFINITY;
        d.tmax = f32::INFINITY;
    }
    if let Some(t) = q.tmin {
        d.tmin = t;
    }
    if let Some(t) = q.tmax {
        d.tmax = t;
    }
    if d.tmin.is_nan() || d.tmax.is_nan() || d.tmin > d.tmax {
        return Err(Error::usage(format!(
            "--tmin ({}) must be a number no greater than --tmax ({})",
            d.tmin, d.tmax
        )));
    }
    Ok(d)
}

/// The camera flags and `--camera FILE` as one spec (flags win).
pub fn camera(a: &args::CameraArgs) -> Result<Spec, Error> {
    let fov = a.fov.map(|x| x.to_string());
    let ortho = a.ortho.map(|x| x.to_string());
    let pixel_center = a.pixel_center.map(|x| x.to_string());
    let texts = [
        ("eye", a.eye.as_deref()),
        ("target", a.target.as_deref()),
        ("up", a.up.as_deref()),
        ("fov", fov.as_deref()),
        ("size", a.size.as_deref()),
        ("intrinsics", a.intrinsics.as_deref()),
        ("camera_to_world", a.camera_to_world.as_deref()),
        ("world_to_camera", a.world_to_camera.as_deref()),
        ("opengl", a.opengl.then_some("true")),
        ("ortho", ortho.as_deref()),
        ("equirect", a.equirect.then_some("true")),
        ("gltf_camera", a.gltf_camera.as_deref()),
        ("pixel_center", pixel_center.as_deref()),
    ];
    let given = texts
        .into_iter()
        .filter_map(|(field, text)| text.map(|t| (field, t)));
    Spec::from_flags(a.camera.as_deref(), given)
}

fn render(a: args::RenderArgs) -> Result<Render, Error> {
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("png" | "jpg" | "jpeg")) {
        return Err(Error::usage(format!(
            "-o {}: render writes an EXR; use --preview for a PNG picture",
            a.output.display()
        )));
    }
    Ok(Render {
        channels: channels::select(a.channels.as_deref()).map_err(Error::usage)?,
        camera: camera(&a.camera)?,
        meshes: a.meshes.meshes,
        output: a.output,
        half: a.half,
        compression: a.compression.into(),
        layout: a.layout.into(),
        preview: a.preview,
        pass: a.pass.into(),
        tracing: tracing(&a.tracing),
    })
}

fn bench(a: args::BenchArgs) -> Result<Bench, Error> {
    if a.repeat == 0 {
        return Err(Error::usage("--repeat must be at least 1"));
    }
    let camera = camera(&a.camera)?;
    if (a.rays.is_some() || a.random.is_some()) && !camera.given().is_empty() {
        return Err(Error::usage(format!(
            "{}: camera options make bench's rays, so they do not go with --rays or --random",
            camera.name(camera.given()[0])
        )));
    }
    let rays = match (a.rays, a.random) {
        (Some(_), Some(_)) => {
            return Err(Error::usage("--rays and --random: give one of them"));
        }
        (Some(path), None) => BenchRays::File(path),
        (None, Some(count)) => BenchRays::Random {
            count,
            seed: a.seed,
        },
        (None, None) => BenchRays::Camera(Box::new(camera)),
    };
    Ok(Bench {
        meshes: a.meshes.meshes,
        rays,
        query: a.query.into(),
        repeat: a.repeat,
        tracing: tracing(&a.tracing),
    })
}
