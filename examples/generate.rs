//! The benchmark's scene and ray generator (used by `bench/run.sh`; not part of the
//! `raypick` command line).
//!
//! ```text
//! cargo run --release --example generate -- icosphere LEVEL OUT.obj    20·4^LEVEL triangles (7: 327,680; 8: 1,310,720)
//! cargo run --release --example generate -- terrain N OUT.obj          N×N vertex height field, 2(N-1)² triangles
//! cargo run --release --example generate -- soup N OUT.obj [SEED]      N random triangles in the unit cube
//! cargo run --release --example generate -- camera W H EYE TARGET FOV OUT.(csv|jsonl)
//!                                                                      the rays `raypick rays --eye EYE --target TARGET
//!                                                                      --fov FOV --size WxH` prints (up +y, FOV vertical)
//! cargo run --release --example generate -- random N MESH.obj OUT.(csv|jsonl) [SEED]
//!                                                                      N rays from a sphere 1.5× the bounding sphere of
//!                                                                      MESH's vertices, aimed at uniform points in its box
//! ```
//! `OUT` may be `-` for stdout (CSV unless the name ends in `.jsonl`; `-.jsonl` is
//! stdout in JSON Lines). EYE and TARGET are `x,y,z`. Output is deterministic: the
//! same arguments give the same bytes on every machine. Floats are printed in
//! shortest round-trip form, so raypick and the Embree script read identical rays.

use glam::Vec3;
use raypick::rays::camera::{Camera, Spec};
use raypick::scene::Bounds;
use std::io::{BufWriter, Write};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let result = match a.as_slice() {
        ["icosphere", level, out] => icosphere(level.parse().expect("LEVEL"), out),
        ["terrain", n, out] => terrain(n.parse().expect("N"), out),
        ["soup", n, out] => soup(n.parse().expect("N"), out, 1),
        ["soup", n, out, seed] => soup(n.parse().expect("N"), out, seed.parse().expect("SEED")),
        ["camera", w, h, eye, target, fov, out] => camera(
            w.parse().expect("W"),
            h.parse().expect("H"),
            eye,
            target,
            fov,
            out,
        ),
        ["random", n, mesh, out] => random(n.parse().expect("N"), mesh, out, 7),
        ["random", n, mesh, out, seed] => random(
            n.parse().expect("N"),
            mesh,
            out,
            seed.parse().expect("SEED"),
        ),
        _ => {
            eprintln!(
                "usage: generate icosphere LEVEL OUT | terrain N OUT | soup N OUT [SEED] | \
                 camera W H EYE TARGET FOV OUT | random N MESH OUT [SEED]"
            );
            std::process::exit(2);
        }
    };
    if let Err(e) = result
        && e.kind() != std::io::ErrorKind::BrokenPipe
    {
        eprintln!("generate: {e}");
        std::process::exit(1);
    }
}

fn open(path: &str) -> std::io::Result<Box<dyn Write>> {
    if path == "-" || path.starts_with("-.") {
        Ok(Box::new(BufWriter::with_capacity(
            1 << 20,
            std::io::stdout(),
        )))
    } else {
        Ok(Box::new(BufWriter::with_capacity(
            1 << 20,
            std::fs::File::create(path)?,
        )))
    }
}

fn push_f32(out: &mut Vec<u8>, x: f32) {
    let mut b = ryu::Buffer::new();
    let s = b.format_finite(x);
    out.extend_from_slice(s.strip_suffix(".0").unwrap_or(s).as_bytes());
}

fn write_obj(path: &str, vertices: &[Vec3], faces: &[[u32; 3]]) -> std::io::Result<()> {
    let mut w = open(path)?;
    let mut line = Vec::with_capacity(64);
    writeln!(w, "# raypick benchmark scene: {} triangles", faces.len())?;
    for v in vertices {
        line.clear();
        line.extend_from_slice(b"v ");
        push_f32(&mut line, v.x);
        line.push(b' ');
        push_f32(&mut line, v.y);
        line.push(b' ');
        push_f32(&mut line, v.z);
        line.push(b'\n');
        w.write_all(&line)?;
    }
    let mut ib = itoa::Buffer::new();
    for f in faces {
        line.clear();
        line.push(b'f');
        for &i in f {
            line.push(b' ');
            line.extend_from_slice(ib.format(i + 1).as_bytes());
        }
        line.push(b'\n');
        w.write_all(&line)?;
    }
    w.flush()
}

/// A unit icosphere (`raypick::generate::icosphere`: 20·4^LEVEL triangles).
fn icosphere(level: u32, out: &str) -> std::io::Result<()> {
    let m = raypick::generate::icosphere(level, 1.0);
    write_obj(out, &m.positions, &m.triangles)
}

/// A height field over [-1,1]² of N×N vertices, heights within ±0.15
/// (`raypick::generate::terrain` with seed 0).
fn terrain(n: u32, out: &str) -> std::io::Result<()> {
    assert!(n >= 2);
    let m = raypick::generate::terrain(n - 1, 2.0, 0);
    write_obj(out, &m.positions, &m.triangles)
}

/// N independent triangles in the unit cube, each about 2% of its edge across.
fn soup(n: u32, out: &str, seed: u64) -> std::io::Result<()> {
    let m = raypick::generate::soup(n as usize, 1.0, 0.02, seed);
    write_obj(out, &m.positions, &m.triangles)
}

struct RayWriter {
    w: Box<dyn Write>,
    jsonl: bool,
    line: Vec<u8>,
}

impl RayWriter {
    fn new(path: &str) -> std::io::Result<RayWriter> {
        let jsonl = path.ends_with(".jsonl");
        let mut w = open(path)?;
        if !jsonl {
            w.write_all(b"ox,oy,oz,dx,dy,dz\n")?;
        }
        Ok(RayWriter {
            w,
            jsonl,
            line: Vec::with_capacity(128),
        })
    }

    fn ray(&mut self, o: Vec3, d: Vec3) -> std::io::Result<()> {
        let l = &mut self.line;
        l.clear();
        let vec = |l: &mut Vec<u8>, v: Vec3, sep: u8| {
            push_f32(l, v.x);
            l.push(sep);
            push_f32(l, v.y);
            l.push(sep);
            push_f32(l, v.z);
        };
        if self.jsonl {
            l.extend_from_slice(b"{\"origin\":[");
            vec(l, o, b',');
            l.extend_from_slice(b"],\"direction\":[");
            vec(l, d, b',');
            l.extend_from_slice(b"]}\n");
        } else {
            vec(l, o, b',');
            l.push(b',');
            vec(l, d, b',');
            l.push(b'\n');
        }
        self.w.write_all(l)
    }
}

/// The rays `raypick rays --eye EYE --target TARGET --fov FOV --size WxH` prints.
fn camera(w: u32, h: u32, eye: &str, target: &str, fov: &str, out: &str) -> std::io::Result<()> {
    let size = format!("{w}x{h}");
    let flags = [
        ("eye", eye),
        ("target", target),
        ("fov", fov),
        ("size", &size),
    ];
    let camera = Spec::from_flags(None, flags)
        .and_then(|spec| Camera::from_spec(&spec, None))
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    let mut rw = RayWriter::new(out)?;
    for i in 0..camera.pixels() {
        let (x, y) = camera.pixel_of(i);
        let (o, d) = camera.printed(x, y);
        rw.ray(o, d)?;
    }
    rw.w.flush()
}

/// Bounds of the `v` lines of an OBJ file.
fn obj_bounds(path: &str) -> std::io::Result<(Vec3, Vec3)> {
    let text = std::fs::read_to_string(path)?;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("v ") {
            let p: Vec<f32> = rest
                .split_ascii_whitespace()
                .take(3)
                .map(|x| x.parse().unwrap_or(0.0))
                .collect();
            let p = Vec3::new(p[0], p[1], p[2]);
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    Ok((lo, hi))
}

fn random(n: u64, mesh: &str, out: &str, seed: u64) -> std::io::Result<()> {
    let (min, max) = obj_bounds(mesh)?;
    let bounds = Bounds { min, max };
    let mut rw = RayWriter::new(out)?;
    for i in 0..n {
        let r = raypick::generate::random_ray(&bounds, seed, i);
        rw.ray(r.origin, r.direction)?;
    }
    rw.w.flush()
}
