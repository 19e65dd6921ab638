//! Four triangles side by side: the leaf storage of the BVH and the unit a kernel
//! tests at once.
//!
//! A [`TriBlock`] holds the vertices of up to four triangles in structure-of-arrays
//! form (`v[vertex][axis][lane]`), so one SIMD instruction works on the same
//! coordinate of all four. Kernels test a block through [`super::Kernel::intersect_block`];
//! the default does it lane by lane with the kernel's scalar test, and the watertight
//! kernel has a 4-wide SSE version (SSE2 is part of the x86-64 baseline, so no run-time
//! detection is needed) that performs the scalar test's operations in the same order
//! and therefore gives bit-identical answers.

use glam::Vec3;

/// Vertices of up to four triangles, `v[vertex][axis][lane]`, and their ids. Unused
/// lanes are zero and are never tested (callers pass a lane mask). The ids sit in
/// the block, after the vertices, so a hit's id is in a cache line the test has
/// just read. Aligned to 32 bytes (160 is a multiple of 32), so every block of an
/// array spans exactly three cache lines.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct TriBlock {
    pub v: [[[f32; 4]; 3]; 3],
    /// The caller's id of each lane's triangle.
    pub id: [u32; 4],
}

impl TriBlock {
    /// The triangle in `lane`.
    #[inline(always)]
    pub fn triangle(&self, lane: usize) -> [Vec3; 3] {
        let v = &self.v;
        [0, 1, 2].map(|k| Vec3::new(v[k][0][lane], v[k][1][lane], v[k][2][lane]))
    }

    /// Stores triangle `id`, `tri`, in `lane`.
    pub fn set(&mut self, lane: usize, id: u32, tri: &[Vec3; 3]) {
        self.id[lane] = id;
        for (k, p) in tri.iter().enumerate() {
            for a in 0..3 {
                self.v[k][a][lane] = p[a];
            }
        }
    }
}

/// The hits of one block test: bit `i` of `mask` set when lane `i` hit, with its
/// distance and barycentrics in `t[i]`, `u[i]`, `v[i]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BlockHits {
    pub mask: u32,
    pub t: [f32; 4],
    pub u: [f32; 4],
    pub v: [f32; 4],
}

impl BlockHits {
    /// Records a lane's hit.
    #[inline(always)]
    pub fn set(&mut self, lane: usize, h: super::TriangleHit) {
        self.mask |= 1 << lane;
        self.t[lane] = h.t;
        self.u[lane] = h.u;
        self.v[lane] = h.v;
    }
}
