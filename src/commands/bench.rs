//! `raypick bench`: build and trace timings with rays held in memory.
//!
//! Rays come from a file, a camera, or `--random N` (seeded, reproducible: origins
//! on a sphere around the scene aimed at random points inside its bounds, so most
//! rays meet geometry). The trace is repeated `--repeat` times; the last stdout line
//! is one JSON object with `triangles`, `rays`, `threads`, `query`, `build_s`,
//! `trace_s` (median), `trace_min_s`, `trace_max_s`, `mrays_per_s`, `hits`.

use crate::Error;
use crate::cli::{BenchArgs, Common};
use crate::output::Query;
use crate::rays::{InputRay, Ray, RayDefaults};
use crate::scene::Scene;
use crate::trace::Tracer;
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

pub fn run(args: &BenchArgs, common: &Common) -> Result<(), Error> {
    if args.repeat == 0 {
        return Err(Error::usage("--repeat must be at least 1"));
    }
    if matches!(args.query, Query::All | Query::Count) {
        return Err(Error::usage("bench --query takes closest or any"));
    }
    let t = Instant::now();
    let scene = super::load_scene(&args.mesh, common)?;
    let load_s = t.elapsed().as_secs_f64();
    let rays = bench_rays(args, &scene)?;
    let quality = args
        .build
        .resolve(Some(rays.len() as u64), scene.triangles().len());
    let t = Instant::now();
    let bvh = crate::bvh::Bvh::build(&scene, quality);
    let build_s = t.elapsed().as_secs_f64();
    let mut tracer = Tracer::new(&scene, &bvh);
    tracer.kernel = args.kernel;
    let mut times = Vec::new();
    let mut hits = 0;
    let mut out = vec![None; rays.len()];
    for _ in 0..args.repeat {
        let t = Instant::now();
        let any = args.query == Query::Any;
        if any {
            tracer.any_batch(&rays, &mut out);
        } else {
            tracer.closest_batch(&rays, &mut out);
        }
        hits = out.iter().filter(|h| h.is_some()).count();
        times.push(t.elapsed().as_secs_f64());
        if !common.quiet {
            crate::note!("raypick bench: trace {:.4} s", times.last().unwrap());
        }
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let report = serde_json::json!({
        "triangles": scene.triangles().len(),
        "rays": rays.len(),
        "threads": rayon::current_num_threads(),
        "query": match args.query { Query::Any => "any", _ => "closest" },
        "kernel": format!("{:?}", args.kernel).to_lowercase(),
        "build": format!("{quality:?}").to_lowercase(),
        "load_s": load_s,
        "build_s": build_s,
        "trace_s": median,
        "trace_min_s": times[0],
        "trace_max_s": times[times.len() - 1],
        "mrays_per_s": rays.len() as f64 / median / 1e6,
        "hits": hits,
    });
    let mut out = super::Output::open(None)?;
    out.write(format!("{report}\n").as_bytes())?;
    out.finish()
}

fn bench_rays(args: &BenchArgs, scene: &Scene) -> Result<Vec<Ray>, Error> {
    if let Some(path) = &args.rays {
        let mut src = crate::rays::open(Some(path), None, RayDefaults::default())?;
        let mut all: Vec<Ray> = Vec::new();
        let mut chunk: Vec<InputRay> = Vec::new();
        loop {
            chunk.clear();
            if !src.next_chunk(1 << 16, &mut chunk)? {
                break;
            }
            for r in &chunk {
                all.push(r.ray.clone().map_err(|m| Error::Ray {
                    source_name: src.name().to_string(),
                    line: r.line,
                    message: m,
                })?);
            }
        }
        return Ok(all);
    }
    if let Some(n) = args.random {
        return Ok(random_rays(scene, n, args.seed));
    }
    let camera = crate::rays::camera::Camera::from_args(&args.camera, Some(scene))?;
    Ok(camera.rays().collect())
}

/// `n` reproducible random rays: origins on the sphere around the bounds, aimed at
/// uniform points inside the bounds.
pub fn random_rays(scene: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let Some(b) = scene.bounds() else {
        return Vec::new();
    };
    let c = b.center();
    let r = (b.diagonal() * 0.5).max(1e-6);
    let ext = b.max - b.min;
    (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng = crate::random::SplitMix64::new(
                seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            let o = c + rng.unit_vector() * r * 1.5;
            let target = b.min + Vec3::new(rng.f32(), rng.f32(), rng.f32()) * ext;
            let d = (target - o).normalize_or(Vec3::Z);
            Ray {
                origin: o,
                direction: d + Vec3::ZERO,
                tmin: 0.0,
                tmax: f32::INFINITY,
            }
        })
        .collect()
}
