//! Scenes the tests share: a small OBJ box over a ground quad (render, camera,
//! pick), a closed icosphere as OBJ (the command-line tests), and in-memory scenes
//! built from the library's generators (`raypick::generate`).

use glam::Vec3;
use raypick::generate::{self, Mesh};
use raypick::scene::Scene;

/// A unit box [-1,1]³ (object `box`, with texcoords and normals per face) and a
/// ground quad at y = -1.5 (object `ground`, texcoords 0..3, facing up).
pub const SCENE_OBJ: &str = "\
o box
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
vn 0 0 -1
vn 1 0 0
vn -1 0 0
vn 0 1 0
vn 0 -1 0
f 5/1/1 6/2/1 7/3/1 8/4/1
f 2/1/2 1/2/2 4/3/2 3/4/2
f 6/1/3 2/2/3 3/3/3 7/4/3
f 1/1/4 5/2/4 8/3/4 4/4/4
f 8/1/5 7/2/5 3/3/5 4/4/5
f 1/1/6 2/2/6 6/3/6 5/4/6
o ground
v -3 -1.5 3
v 3 -1.5 3
v 3 -1.5 -3
v -3 -1.5 -3
vt 0 0
vt 3 0
vt 3 3
vt 0 3
vn 0 1 0
f 9/5/7 10/6/7 11/7/7 12/8/7
";

/// [`SCENE_OBJ`] without the ground.
pub fn box_only() -> String {
    SCENE_OBJ.split("o ground").next().unwrap().to_string()
}

/// The closed unit icosphere at the origin (level 3: 1280 triangles) that the
/// command-line tests cast at.
pub fn sphere_mesh() -> Mesh {
    generate::icosphere(3, 1.0)
}

/// [`sphere_mesh`] as OBJ text.
pub fn sphere_obj() -> String {
    sphere_mesh().to_obj()
}

/// A flat grid in the plane y = 0 over [0, size]², `n`×`n` quads of two triangles
/// (the library's terrain, flattened and moved): every box of the tree is flat in y.
pub fn flat_grid(n: u32, size: f32) -> Scene {
    let g = generate::terrain(n, size, 1);
    let half = size / 2.0;
    Mesh {
        positions: g
            .positions
            .iter()
            .map(|p| Vec3::new(p.x + half, 0.0, p.z + half))
            .collect(),
        triangles: g.triangles,
    }
    .to_scene()
}

/// A mixed scene in about [0, 10]³: a seeded soup of `n` triangles, a closed
/// icosphere, a flat grid at y = 0 (flat boxes for axis-parallel rays), and 200
/// coincident copies of soup triangles (identical boxes).
pub fn mixed(seed: u64, n: usize) -> Scene {
    let mut m = generate::soup(n, 10.0, 0.8, seed);
    let sphere = generate::icosphere(2, 2.0);
    let base = m.positions.len() as u32;
    m.positions
        .extend(sphere.positions.iter().map(|p| *p + Vec3::splat(5.0)));
    m.triangles
        .extend(sphere.triangles.iter().map(|t| t.map(|i| i + base)));
    let g = generate::terrain(8, 10.0, seed);
    let base = m.positions.len() as u32;
    m.positions.extend(
        g.positions
            .iter()
            .map(|p| Vec3::new(p.x + 5.0, 0.0, p.z + 5.0)),
    );
    m.triangles
        .extend(g.triangles.iter().map(|t| t.map(|i| i + base)));
    for k in 0..200 {
        let t = m.triangles[k * 3];
        m.triangles.push(t);
    }
    m.to_scene()
}

/// A seeded soup (the library's) of `n` triangles with edges of about
/// `size`·`scale`, centred in [0, scale]³, moved by `offset`.
pub fn soup(n: usize, scale: f32, size: f32, seed: u64, offset: Vec3) -> Scene {
    let mut m = generate::soup(n, scale, 0.5 * size * scale, seed);
    for p in &mut m.positions {
        *p += offset;
    }
    m.to_scene()
}

/// Every vertex of the mesh and the midpoint of every edge (each edge once): the
/// points where a ray is most likely to slip between triangles.
pub fn vertices_and_edge_midpoints(m: &Mesh) -> Vec<Vec3> {
    let mut t: Vec<Vec3> = m.positions.clone();
    for tri in &m.triangles {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if a < b {
                t.push((m.positions[a as usize] + m.positions[b as usize]) * 0.5);
            }
        }
    }
    t
}
