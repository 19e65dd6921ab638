//! `raypick cast`: rays in, hit records out, streamed.
//!
//! The pipeline takes a chunk of rays, traces and formats it in parallel, and hands
//! its bytes to a writer thread that writes them in input order while the next
//! chunk is traced. `cast` reads its rays on a thread of its own
//! ([`ReadAhead`]), parsed in parallel, from before the mesh loads and while
//! earlier chunks are traced. Memory holds at most [`READ_AHEAD`] + 2 chunks of
//! rays and two chunks of output, whatever the number of rays; output bytes do not
//! depend on the number of threads. `pick` runs the same pipeline on pixel rays.

use super::{Loaded, Output, StageTimes};
use crate::cli::{CastArgs, Misses, OnError, QueryArgs};
use crate::output::{Format, OutputFormat, Query, Record, Schema};
use crate::rays::{InputRay, RayDefaults, RaySource, ahead::ReadAhead};
use crate::surface::{self, AttributeSet};
use crate::trace::{Traced, Tracer};
use crate::{Error, scene::Scene};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::sync::mpsc::{SyncSender, sync_channel};
use std::time::Instant;

/// Rays per chunk: large enough to keep both cores busy, small enough to bound memory.
pub const CHUNK: usize = 1 << 16;

/// Chunks of rays read ahead of the one being traced. A chunk of rays holds about
/// 6 MB; on 1M camera rays and a 330k-triangle mesh 0, 1, 2 and 4 chunks ran alike
/// (0.87-0.91 s, peak RSS 124-146 MB) and only 16, the whole file, was faster
/// (0.79-0.85 s) for 90 MB more.
pub const READ_AHEAD: usize = 2;

/// Everything the pipeline needs to know besides the scene.
pub struct CastOptions {
    pub query: Query,
    pub misses: Misses,
    pub on_error: OnError,
    pub format: OutputFormat,
}

/// Counts for `--stats`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counts {
    pub rays: u64,
    pub hits: u64,
    pub errors: u64,
}

pub fn run(args: &CastArgs, common: &crate::cli::Common) -> Result<(), Error> {
    let started = Instant::now();
    let q = &args.query;
    let defaults = ray_defaults(q)?;
    let source = crate::rays::open(args.rays.as_deref(), args.input_format, defaults)?;
    // The number of rays, estimated from the file size (a ray line is 40-100 bytes),
    // picks the build quality: a handful of rays gets the fastest build.
    let expected_rays = args
        .rays
        .as_deref()
        .filter(|p| *p != std::path::Path::new("-"))
        .and_then(|p| std::fs::metadata(p).ok())
        .filter(|m| m.is_file())
        .map(|m| m.len() / 40 + 1);
    // The rays are read on a thread of their own while the mesh loads and the BVH
    // builds (not on a rayon worker: one blocked on a slow stdin while the build
    // waits for workers deadlocked with --threads 1). A bad mesh is still reported
    // before a bad ray file: the reader's errors reach the pipeline in order.
    let mut source = ReadAhead::spawn(source, CHUNK, READ_AHEAD)?;
    let loaded = Loaded::load(&args.mesh, common, q.build, expected_rays);
    let loaded = loaded?;
    let mut out = Output::open(q.output.as_deref())?;
    let format = output_format(q);
    let mut schema = schema_for(q, &loaded.scene)?;
    schema.error_column = args.on_error == OnError::Record;
    let opts = CastOptions {
        query: q.query,
        misses: q.misses,
        on_error: args.on_error,
        format,
    };
    let tracer = tracer_for(q, &loaded.scene, &loaded.bvh);
    let mut times = loaded.times;
    let counts = pipeline(
        &tracer,
        &mut source,
        &mut schema,
        &opts,
        &mut out,
        &mut times,
        common.quiet,
    )?;
    finish(q, common, &mut out, times, &counts, started)
}

/// The tracer `cast` and `pick` use: the query options' kernel and culling.
pub fn tracer_for<'a>(q: &QueryArgs, scene: &'a Scene, bvh: &'a crate::bvh::Bvh) -> Tracer<'a> {
    let mut tracer = Tracer::new(scene, bvh);
    tracer.kernel = q.kernel;
    tracer.cull = q.cull;
    tracer
}

/// Flushes the output and prints the `--stats` line (also with `-v`).
pub fn finish(
    q: &QueryArgs,
    common: &crate::cli::Common,
    out: &mut Output,
    mut times: StageTimes,
    counts: &Counts,
    started: Instant,
) -> Result<(), Error> {
    out.finish()?;
    times.total = started.elapsed().as_secs_f64();
    if q.stats || common.verbose {
        crate::note!("{}", times.json(counts));
    }
    Ok(())
}

/// `--tmin/--tmax/--line` as ray defaults.
pub fn ray_defaults(q: &QueryArgs) -> Result<RayDefaults, Error> {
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

pub fn output_format(q: &QueryArgs) -> OutputFormat {
    q.format
        .or_else(|| {
            q.output
                .as_deref()
                .filter(|p| *p != std::path::Path::new("-"))
                .and_then(OutputFormat::from_path)
        })
        .unwrap_or(OutputFormat::Jsonl)
}

pub fn schema_for(q: &QueryArgs, scene: &Scene) -> Result<Schema, Error> {
    let attrs = match q.attributes.trim() {
        "all" => AttributeSet::all(scene),
        "none" | "" => AttributeSet::default(),
        list => {
            let names: Vec<&str> = list.split(',').map(str::trim).collect();
            AttributeSet::named(scene, &names).map_err(Error::usage)?
        }
    };
    Schema::new(q.query, q.fields.as_deref(), attrs, scene).map_err(Error::usage)
}

/// Streams every ray of `source` through `tracer` into `out`.
pub fn pipeline(
    tracer: &Tracer,
    source: &mut dyn RaySource,
    schema: &mut Schema,
    opts: &CastOptions,
    out: &mut Output,
    times: &mut StageTimes,
    quiet: bool,
) -> Result<Counts, Error> {
    let mut counts = Counts::default();
    let mut chunk: Vec<InputRay> = Vec::with_capacity(CHUNK);
    let mut records: u64 = 0;
    let t = Instant::now();
    let mut more = source.next_chunk(CHUNK, &mut chunk)?;
    times.read += t.elapsed().as_secs_f64();
    // CSV columns are fixed by the first chunk: id/pixel columns appear when the
    // rays carry them.
    schema.has_id = chunk.iter().any(|r| r.id.is_some());
    schema.has_pixel = chunk.iter().any(|r| r.pixel.is_some());
    let schema: &Schema = schema;
    let format = opts.format.make(schema, tracer.scene);
    let format = format.as_ref();
    let mut bytes = Vec::new();
    format.begin(&mut bytes);
    out.write(&bytes)?;
    let name = source.name().to_string();
    let progress = !quiet && std::io::stderr().is_terminal();
    let mut run = |pieces_to: &SyncSender<Written>| -> Result<(), Error> {
        loop {
            if !more || chunk.is_empty() {
                break;
            }
            // The first bad ray stops the run (fail) after everything before it is written.
            let stop = match opts.on_error {
                OnError::Fail => chunk.iter().position(|r| r.ray.is_err()),
                _ => None,
            };
            let todo = &chunk[..stop.unwrap_or(chunk.len())];
            let mut warnings = Vec::new();
            if opts.on_error == OnError::Skip && !quiet {
                for r in todo.iter().filter(|r| r.ray.is_err()) {
                    warnings.push(format!(
                        "raypick: warning: {}:{}: skipped: {}",
                        name,
                        r.line,
                        r.ray.as_ref().unwrap_err()
                    ));
                }
            }
            // A co-process that sends a ray and waits for its hit gets it: a chunk
            // ends where the buffered input ends (LineReader), and each chunk is
            // flushed once written.
            let t = Instant::now();
            // Closest and any are traced for the whole chunk at once (a large
            // batch of incoherent rays is sorted first, and groups of rays walk
            // the tree together; the answers are those of one ray at a time).
            let batched = trace_batch(tracer, todo, opts.query);
            let mut starts = Vec::with_capacity(todo.len().div_ceil(PIECE));
            let mut valid = 0;
            for piece in todo.chunks(PIECE) {
                starts.push(valid);
                valid += piece.iter().filter(|r| r.ray.is_ok()).count();
            }
            let pieces: Vec<(Vec<u8>, u64, Counts)> = todo
                .par_chunks(PIECE)
                .zip(starts.par_iter())
                .map(|(piece, &start)| {
                    let hits = batched.as_deref().map(|h| &h[start..]);
                    trace_piece(tracer, piece, hits, schema, opts, format)
                })
                .collect();
            let trace_s = t.elapsed().as_secs_f64();
            times.trace += trace_s;
            let mut bytes = Vec::with_capacity(pieces.len() * 2);
            for (piece, n, c) in pieces {
                if opts.format == OutputFormat::Json && records > 0 && n > 0 {
                    // Records inside a piece are separated by the formatter; between pieces
                    // the separator goes here so no piece needs to know its neighbours.
                    bytes.push(b",\n".to_vec());
                }
                records += n;
                counts.rays += c.rays;
                counts.hits += c.hits;
                counts.errors += c.errors;
                bytes.push(piece);
            }
            // The writer thread writes and flushes the chunk while the next one is
            // traced; if it has stopped, its error is the run's.
            if pieces_to.send((warnings, bytes)).is_err() {
                return Ok(());
            }
            if progress {
                crate::note_partial!("\rraypick: {} rays, {} hits", counts.rays, counts.hits);
            }
            if let Some(i) = stop {
                let bad = &chunk[i];
                return Err(Error::Ray {
                    source_name: name.clone(),
                    line: bad.line,
                    message: bad.ray.as_ref().unwrap_err().clone(),
                });
            }
            chunk.clear();
            let t = Instant::now();
            more = source.next_chunk(CHUNK, &mut chunk)?;
            times.read += t.elapsed().as_secs_f64();
        }
        Ok(())
    };
    // Chunks are written in order on a thread of their own (at most one waits), so
    // writing one overlaps tracing the next. A write error there comes before any
    // error of the main loop in input order, so it wins. The writer is scoped:
    // it blocks only on the output, never on input.
    let (outcome, write_s) = std::thread::scope(|scope| {
        let (pieces_to, pieces) = sync_channel::<Written>(0);
        let out = &mut *out;
        let writer = scope.spawn(move || -> (Result<(), Error>, f64) {
            let mut busy = 0.0;
            for (warnings, chunk) in pieces {
                // A chunk's warnings come just before its records, as they did when
                // one thread did both (and not at all after a failed write).
                for w in warnings {
                    crate::note!("{w}");
                }
                let t = Instant::now();
                let r = chunk
                    .iter()
                    .try_for_each(|piece| out.write(piece))
                    // Each chunk reaches the reader at once (a co-process waits for it).
                    .and_then(|()| out.finish());
                busy += t.elapsed().as_secs_f64();
                if r.is_err() {
                    return (r, busy);
                }
            }
            (Ok(()), busy)
        });
        let ran = run(&pieces_to);
        drop(pieces_to);
        let (wrote, busy) = writer
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p));
        (wrote.and(ran), busy)
    });
    times.write += write_s;
    if progress {
        crate::note!();
    }
    // A run stopped by a bad ray still closes its JSON array.
    if matches!(outcome, Err(Error::BrokenPipe)) {
        return Err(Error::BrokenPipe);
    }
    bytes.clear();
    format.end(records, &mut bytes);
    out.write(&bytes)?;
    outcome.map(|()| counts)
}

/// A chunk for the writer thread: its `--on-error skip` warnings and its bytes.
type Written = (Vec<String>, Vec<Vec<u8>>);

/// Rays per parallel formatting task of a chunk.
const PIECE: usize = 1024;

/// The closest or any hit of every valid ray of `chunk`, in order (`None` for the
/// other queries, which `trace_piece` traces ray by ray).
fn trace_batch(
    tracer: &Tracer,
    chunk: &[InputRay],
    query: Query,
) -> Option<Vec<Option<crate::bvh::Hit>>> {
    if !matches!(query, Query::Closest | Query::Any) {
        return None;
    }
    let rays: Vec<crate::rays::Ray> = chunk
        .iter()
        .filter_map(|i| i.ray.as_ref().ok().copied())
        .collect();
    let mut hits = vec![None; rays.len()];
    if query == Query::Any {
        tracer.any_batch(&rays, &mut hits);
    } else {
        tracer.closest_batch(&rays, &mut hits);
    }
    Some(hits)
}

/// Traces and formats a run of consecutive rays; returns bytes, records, counts.
/// `batched` holds the hits of its valid rays (and maybe more after them) when
/// they were traced beforehand.
fn trace_piece(
    tracer: &Tracer,
    piece: &[InputRay],
    batched: Option<&[Option<crate::bvh::Hit>]>,
    schema: &Schema,
    opts: &CastOptions,
    format: &dyn Format,
) -> (Vec<u8>, u64, Counts) {
    let mut bytes = Vec::with_capacity(piece.len() * 160);
    let mut n: u64 = 0;
    let mut counts = Counts::default();
    let mut emit = |rec: &Record, bytes: &mut Vec<u8>| {
        format.record(rec, n, bytes);
        n += 1;
    };
    let mut next = 0;
    for input in piece {
        counts.rays += 1;
        let ray = match &input.ray {
            Ok(r) => r,
            Err(message) => {
                counts.errors += 1;
                if opts.on_error == OnError::Record {
                    emit(&Record::Error { input, message }, &mut bytes);
                }
                continue;
            }
        };
        let surface_of = |h: &crate::bvh::Hit| {
            surface::evaluate(tracer.scene, h, ray.direction, &schema.attributes)
        };
        let traced = match batched {
            Some(hits) => {
                next += 1;
                Traced::One(hits[next - 1])
            }
            None => tracer.trace(opts.query, ray),
        };
        match traced {
            Traced::One(Some(h)) => {
                counts.hits += 1;
                let s = surface_of(&h);
                emit(
                    &Record::Hit {
                        input,
                        hit_index: None,
                        surface: &s,
                    },
                    &mut bytes,
                );
            }
            Traced::All(hits) if !hits.is_empty() => {
                counts.hits += hits.len() as u64;
                for (k, h) in hits.iter().enumerate() {
                    let s = surface_of(h);
                    emit(
                        &Record::Hit {
                            input,
                            hit_index: Some(k as u32),
                            surface: &s,
                        },
                        &mut bytes,
                    );
                }
            }
            Traced::Count(count) => {
                counts.hits += (count > 0) as u64;
                emit(&Record::Count { input, count }, &mut bytes);
            }
            Traced::One(None) | Traced::All(_) => {
                if opts.misses == Misses::Keep {
                    emit(&Record::Miss { input }, &mut bytes);
                }
            }
        }
    }
    (bytes, n, counts)
}
