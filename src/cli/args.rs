//! The command line as clap sees it: raw flags, checked for type only.
//!
//! Users' scripts depend on these names (docs/ describes them). Ranges and
//! combinations are checked in [`super::config`], which turns these raw flags into
//! the library's settings; the enums here mirror the library's and convert into
//! them, so the library never sees clap.

use clap::{Args, Parser, Subcommand, ValueEnum};
use raypick::{bvh, intersect, output, query, rays, stream};
use std::path::PathBuf;

/// A clap enum that mirrors a library enum variant for variant, and converts.
macro_rules! choice {
    ($(#[$m:meta])* $name:ident => $target:path { $($(#[$vm:meta])* $variant:ident),* $(,)? }) => {
        $(#[$m])*
        #[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
        pub enum $name {
            $($(#[$vm])* $variant),*
        }

        impl From<$name> for $target {
            fn from(v: $name) -> $target {
                match v {
                    $($name::$variant => <$target>::$variant),*
                }
            }
        }
    };
}

choice!(
    /// The question asked of every ray.
    Query => query::Query {
        /// The nearest hit.
        Closest,
        /// Some hit (an occlusion test).
        Any,
        /// Every hit, sorted by t.
        All,
        /// Surface crossings.
        Count,
    }
);

choice!(
    /// The questions `bench` times.
    BenchQuery => query::Query {
        /// The nearest hit.
        Closest,
        /// Some hit (an occlusion test).
        Any,
    }
);

choice!(
    /// Hit-record formats.
    OutputFormat => output::OutputFormat { Jsonl, Json, Csv }
);

choice!(
    /// Ray formats.
    RayFormat => rays::RayFormat { Csv, Jsonl, Json }
);

choice!(
    /// Which side's hits are dropped.
    Cull => query::Cull {
        /// Keep every hit.
        None,
        /// Drop hits on back faces.
        Back,
        /// Drop hits on front faces.
        Front,
    }
);

choice!(
    /// Ray-triangle kernels.
    KernelKind => intersect::KernelKind {
        /// No ray slips through a shared edge or vertex (Woop, Benthin, Wald 2013).
        Watertight,
        /// The seed method: ray-plane intersection, then barycentric coordinates.
        Seed,
    }
);

choice!(
    /// BVH build effort.
    BuildQuality => bvh::BuildQuality {
        /// By the amount of work: the fastest build for few rays, else high.
        Auto,
        /// PLOC, short search radius.
        Fastest,
        /// PLOC plus a little reinsertion.
        Fast,
        /// PLOC plus more reinsertion.
        Medium,
        /// Top-down binned SAH: the best tree.
        High,
    }
);

choice!(
    /// Keep or drop the records of rays that hit nothing.
    Misses => stream::Misses { Keep, Drop }
);

choice!(
    /// What a bad ray line does.
    OnError => stream::OnError {
        /// Stop with exit code 2 at the first bad ray.
        Fail,
        /// Drop bad rays with a warning.
        Skip,
        /// Write an error record and go on.
        Record,
    }
);

choice!(
    /// EXR channel naming.
    Layout => output::exr::channels::Layout {
        /// Z, N.X, uv.U, ...
        Raypick,
        /// Blender's multilayer names: ViewLayer.Depth.Z, ViewLayer.Normal.X, ...
        Blender,
    }
);

choice!(
    /// EXR compression.
    Compression => output::exr::ExrCompression { None, Rle, Zips, Zip, Piz, Pxr24, B44, B44a }
);

choice!(
    /// The pass a PNG preview shows.
    Pass => output::png::Pass { Depth, Normal, Uv, Triangle, Mesh, Instance, Facing }
);

#[derive(Parser, Debug)]
#[command(
    name = "raypick",
    version,
    about = "Mesh picking and ray casting: OBJ and glTF in, hits out",
    long_about = None,
    max_term_width = 100
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    #[command(flatten)]
    pub common: Common,
}

#[derive(Args, Debug, Clone, Default)]
pub struct Common {
    /// Worker threads (default: all cores). Output does not depend on it.
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,
    /// glTF scene index (default: the file's default scene).
    #[arg(long, global = true, value_name = "N")]
    pub scene: Option<usize>,
    /// No warnings, no progress bar.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// Say more about what is done (timings, warnings in full).
    #[arg(short, long, global = true)]
    pub verbose: bool,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// What was loaded: counts, bounds, attributes, cameras, skipped primitives, warnings.
    Info(InfoArgs),
    /// Cast rays from a file or stdin and write what each ray hit.
    Cast(CastArgs),
    /// Render a camera view to a multi-channel EXR (and a PNG preview).
    Render(RenderArgs),
    /// What lies under pixels of a camera view.
    Pick(PickArgs),
    /// Print the rays a camera casts, as `cast` reads them.
    Rays(RaysArgs),
    /// Build and trace timings, rays held in memory.
    Bench(BenchArgs),
}

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// OBJ, glTF or GLB file.
    pub mesh: PathBuf,
    /// One JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Query, kernel and hit-record options shared by `cast` and `pick`.
#[derive(Args, Debug, Clone)]
pub struct QueryArgs {
    /// closest: nearest hit; any: some hit; all: every hit sorted by t; count: crossings.
    #[arg(long, value_enum, default_value_t = Query::Closest)]
    pub query: Query,
    /// Output format (default: from -o's extension, else jsonl).
    #[arg(long, value_enum)]
    pub format: Option<OutputFormat>,
    /// Output file, or - for stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Start of every ray's interval (a ray's own tmin wins). -inf allows hits behind.
    #[arg(long, allow_hyphen_values = true, value_name = "T")]
    pub tmin: Option<f32>,
    /// End of every ray's interval (a ray's own tmax wins).
    #[arg(long, allow_hyphen_values = true, value_name = "T")]
    pub tmax: Option<f32>,
    /// Treat rays as full lines: tmin = -inf, tmax = +inf.
    #[arg(long)]
    pub line: bool,
    /// Drop hits on this side.
    #[arg(long, value_enum, default_value_t = Cull::None)]
    pub cull: Cull,
    /// Comma-separated fields to print, in this order.
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub fields: Option<Vec<String>>,
    /// Attributes to interpolate: a comma list, all, or none.
    #[arg(long, default_value = "all", value_name = "LIST|all|none")]
    pub attributes: String,
    /// Keep or drop records of rays that hit nothing.
    #[arg(long, value_enum, default_value_t = Misses::Keep)]
    pub misses: Misses,
    /// Ray-triangle kernel.
    #[arg(long, value_enum, default_value_t = KernelKind::Watertight)]
    pub kernel: KernelKind,
    /// BVH build effort (auto: by the amount of work).
    #[arg(long, value_enum, default_value_t = BuildQuality::Auto)]
    pub build: BuildQuality,
    /// Print timings and counts as one JSON line on stderr at the end.
    #[arg(long)]
    pub stats: bool,
}

#[derive(Args, Debug)]
pub struct CastArgs {
    pub mesh: PathBuf,
    /// Ray file (CSV, JSONL or JSON), or - for stdin (the default).
    #[arg(long, value_name = "FILE|-")]
    pub rays: Option<PathBuf>,
    /// Ray input format (default: from the extension, else sniffed).
    #[arg(long, value_enum)]
    pub input_format: Option<RayFormat>,
    #[command(flatten)]
    pub query: QueryArgs,
    /// What a bad ray line does.
    #[arg(long, value_enum, default_value_t = OnError::Fail)]
    pub on_error: OnError,
}

/// Camera options (docs/rays.md, "Cameras").
#[derive(Args, Debug, Clone, Default)]
pub struct CameraArgs {
    /// Camera position (look-at; default: auto-framed 3/4 view of the scene).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub eye: Option<String>,
    /// Point looked at (look-at; default: the centre of the scene's bounds).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub target: Option<String>,
    /// Up vector (look-at; default 0,1,0).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub up: Option<String>,
    /// Vertical field of view in degrees (default 45).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub fov: Option<f32>,
    /// Image size (default 512x512; 1024x512 for --equirect).
    #[arg(long, value_name = "WxH")]
    pub size: Option<String>,
    /// Pinhole intrinsics in pixels (image corner at 0,0; needs a pose and --size).
    #[arg(long, value_name = "FX,FY,CX,CY")]
    pub intrinsics: Option<String>,
    /// Camera pose, 16 numbers row-major (OpenCV frame unless --opengl).
    #[arg(long, value_name = "M16", allow_hyphen_values = true)]
    pub camera_to_world: Option<String>,
    /// Inverse pose, 16 numbers row-major.
    #[arg(long, value_name = "M16", allow_hyphen_values = true)]
    pub world_to_camera: Option<String>,
    /// The pose is in the glTF/OpenGL camera frame (x right, y up, looking along -z).
    #[arg(long)]
    pub opengl: bool,
    /// Orthographic camera with this half height (world units).
    #[arg(long, value_name = "HALF_HEIGHT", allow_hyphen_values = true)]
    pub ortho: Option<f32>,
    /// Equirectangular panorama around the eye (centre column looks forward, top row up).
    #[arg(long)]
    pub equirect: bool,
    /// A camera of the glTF file, by name or index.
    #[arg(long, value_name = "NAME|INDEX")]
    pub gltf_camera: Option<String>,
    /// A JSON file with the same fields as these flags.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Rays through pixel centres (1, default) or pixel corners (0).
    #[arg(long, value_name = "0|1")]
    pub pixel_center: Option<u8>,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    pub mesh: PathBuf,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Output EXR file.
    #[arg(short, long, value_name = "OUT.exr")]
    pub output: PathBuf,
    /// Channels to write: names (Z, range, P.X, N.Y, uv.U, triangle, A ...), groups
    /// (P, N, Ng, uv, bary) or all (the default); comma-separated or repeated.
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub channels: Option<Vec<String>>,
    /// Store float channels as half floats.
    #[arg(long)]
    pub half: bool,
    /// EXR compression.
    #[arg(long, value_enum, default_value_t = Compression::Zip)]
    pub compression: Compression,
    /// Channel naming.
    #[arg(long, value_enum, default_value_t = Layout::Raypick)]
    pub layout: Layout,
    /// Also write an 8-bit PNG of one pass.
    #[arg(long, value_name = "PNG")]
    pub preview: Option<PathBuf>,
    /// Pass for the preview.
    #[arg(long, value_enum, default_value_t = Pass::Depth, requires = "preview")]
    pub pass: Pass,
    #[arg(long, value_enum, default_value_t = KernelKind::Watertight)]
    pub kernel: KernelKind,
    #[arg(long, value_enum, default_value_t = Cull::None)]
    pub cull: Cull,
    #[arg(long, value_enum, default_value_t = BuildQuality::Auto)]
    pub build: BuildQuality,
}

#[derive(Args, Debug)]
pub struct PickArgs {
    pub mesh: PathBuf,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Pixel column,row (repeatable). Without it, pixels are read from stdin, one X,Y per line.
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    pub pixel: Vec<String>,
    #[command(flatten)]
    pub query: QueryArgs,
}

#[derive(Args, Debug)]
pub struct RaysArgs {
    /// A glTF file, for --gltf-camera and for auto-framing (optional).
    pub mesh: Option<PathBuf>,
    #[command(flatten)]
    pub camera: CameraArgs,
    #[arg(long, value_enum, default_value_t = RayFormat::Csv)]
    pub format: RayFormat,
    /// Output file, or - for stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    pub mesh: PathBuf,
    /// Rays from a file (held in memory).
    #[arg(long, value_name = "FILE")]
    pub rays: Option<PathBuf>,
    /// N random rays through the scene's bounds (seeded).
    #[arg(long, value_name = "N")]
    pub random: Option<usize>,
    /// Seed for --random.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub camera: CameraArgs,
    #[arg(long, value_enum, default_value_t = BenchQuery::Closest)]
    pub query: BenchQuery,
    /// Trace this many times; the median is reported.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Drop hits on this side.
    #[arg(long, value_enum, default_value_t = Cull::None)]
    pub cull: Cull,
    #[arg(long, value_enum, default_value_t = KernelKind::Watertight)]
    pub kernel: KernelKind,
    #[arg(long, value_enum, default_value_t = BuildQuality::Auto)]
    pub build: BuildQuality,
}
