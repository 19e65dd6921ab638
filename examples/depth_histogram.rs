//! Using raypick as a library: load a mesh, make a camera's rays, trace them all at
//! once and summarise what they hit, with no command line in between.
//!
//! ```text
//! cargo run --release --example depth_histogram -- fixtures/obj/spot/spot.obj
//! ```

use raypick::engine::Engine;
use raypick::rays::camera::{Camera, Spec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "fixtures/obj/spot/spot.obj".to_string());
    let engine = Engine::builder().load(path.as_ref())?;
    // An auto-framed view of the scene, 128 pixels square.
    let spec = Spec::from_flags(None, [("size", "128x128")])?;
    let camera = Camera::from_spec(&spec, Some(engine.scene()))?;
    let rays: Vec<_> = camera.rays().collect();
    let mut hits = vec![None; rays.len()];
    engine.tracer().closest_batch(&rays, &mut hits);
    let depths: Vec<f32> = hits.iter().flatten().map(|h| h.t).collect();
    let (near, far) = depths
        .iter()
        .fold((f32::INFINITY, 0.0f32), |(a, b), &t| (a.min(t), b.max(t)));
    println!(
        "{path}: {} triangles, {} of {} pixels hit, depth {near}..{far}",
        engine.scene().triangles().len(),
        depths.len(),
        rays.len()
    );
    const BINS: usize = 10;
    let mut bins = [0usize; BINS];
    for t in &depths {
        let k = ((t - near) / (far - near).max(f32::MIN_POSITIVE) * BINS as f32) as usize;
        bins[k.min(BINS - 1)] += 1;
    }
    for (k, n) in bins.iter().enumerate() {
        let from = near + (far - near) * k as f32 / BINS as f32;
        println!("{from:>10.4} {}", "#".repeat(n * 60 / depths.len().max(1)));
    }
    Ok(())
}
