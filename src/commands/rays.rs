//! `raypick rays`: the rays a camera casts, in a form `cast` reads back exactly.
//!
//! CSV (`ox,oy,oz,dx,dy,dz`), JSON Lines (`{"origin":[..],"direction":[..]}`) or a
//! JSON array of those, one ray per pixel, row 0 first, left to right, so the n-th
//! ray is pixel (n mod W, n div W) and `cast` numbers it `ray: n`. Numbers are the
//! shortest text that reads back as the same f32, and the traced ray of `render` is
//! what `cast` makes of that text, so `raypick rays | raypick cast` gives `render`'s
//! distances bit for bit. Rays are made and formatted a chunk at a time (memory
//! stays bounded for any image size); a closed pipe ends quietly.

use super::load_scene;
use crate::cli::config::{Common, Rays};
use rayon::prelude::*;
use raypick::Error;
use raypick::output::{Destination, push_f32};
use raypick::rays::RayFormat;
use raypick::rays::camera::{Camera, Spec};

/// Rays formatted per chunk.
const CHUNK: u64 = 1 << 16;

pub fn run(c: &Rays, common: &Common) -> Result<(), Error> {
    let builder = super::builder(common);
    let scene = match c.meshes.is_empty() {
        false => Some(load_scene(&builder, &c.meshes, common)?.0),
        true => None,
    };
    let camera = Camera::from_spec(&c.camera, scene.as_ref())?;
    if scene.is_none() {
        whole_camera(&c.camera)?;
    }
    if common.verbose {
        note!("raypick: camera: {}", camera.as_flags());
    }
    let mut out = Destination::open(c.output.as_deref())?;
    write_rays(&camera, c.format, &mut out)?;
    out.finish()
}

/// Without a mesh, the camera cannot be framed on anything: it must be given in
/// full (a camera made up from nothing would be a quiet wrong answer).
fn whole_camera(spec: &Spec) -> Result<(), Error> {
    let posed = spec.camera_to_world.is_some() || spec.world_to_camera.is_some();
    let aimed = spec.target.is_some() || spec.equirect;
    if posed || (spec.eye.is_some() && aimed) {
        return Ok(());
    }
    let what = if spec.gltf_camera.is_some() {
        "--gltf-camera needs the glTF file it names"
    } else {
        "without a mesh to frame the view, give the camera in full: --eye and --target \
         (or --eye and --equirect), or a pose (--camera-to-world or --world-to-camera)"
    };
    Err(Error::usage(format!("raypick rays: {what}")))
}

/// Streams every ray of `camera` to `out` in `format`.
fn write_rays(camera: &Camera, format: RayFormat, out: &mut Destination) -> Result<(), Error> {
    match format {
        RayFormat::Csv => out.write(b"ox,oy,oz,dx,dy,dz\n")?,
        RayFormat::Json => out.write(b"[\n")?,
        RayFormat::Jsonl => {}
    }
    let total = camera.pixels();
    let mut start = 0;
    while start < total {
        let end = (start + CHUNK).min(total);
        let bytes: Vec<u8> = (start as usize..end as usize)
            .into_par_iter()
            .with_min_len(1024)
            .fold(Vec::new, |mut buf, i| {
                format_ray(camera, i as u64, total, format, &mut buf);
                buf
            })
            .reduce(Vec::new, |mut a, b| {
                a.extend_from_slice(&b);
                a
            });
        out.write(&bytes)?;
        start = end;
    }
    if format == RayFormat::Json {
        out.write(b"]\n")?;
    }
    Ok(())
}

/// Appends ray `i` (of `total`) in `format`.
fn format_ray(camera: &Camera, i: u64, total: u64, format: RayFormat, buf: &mut Vec<u8>) {
    let (x, y) = camera.pixel_of(i);
    let (o, d) = camera.printed(x, y);
    let json = format != RayFormat::Csv;
    let push3 = |buf: &mut Vec<u8>, v: glam::Vec3, sep: &[u8]| {
        for (k, c) in v.to_array().into_iter().enumerate() {
            if k > 0 {
                buf.extend_from_slice(sep);
            }
            push_f32(buf, c, json);
        }
    };
    if json {
        buf.extend_from_slice(b"{\"origin\":[");
        push3(buf, o, b",");
        buf.extend_from_slice(b"],\"direction\":[");
        push3(buf, d, b",");
        buf.extend_from_slice(b"]}");
        if format == RayFormat::Json && i + 1 < total {
            buf.push(b',');
        }
    } else {
        push3(buf, o, b",");
        buf.push(b',');
        push3(buf, d, b",");
    }
    buf.push(b'\n');
}
