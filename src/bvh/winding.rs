//! The generalized winding number (Jacobson, Kavan and Sorkine-Hornung 2013),
//! evaluated hierarchically (Barill, Dickson, Schmidt, Levin and Jacobson, "Fast
//! Winding Numbers for Soups and Clouds", 2018).
//!
//! The winding number `w(q)` is the sum over triangles of the signed solid angle
//! each subtends at `q`, over 4π: 1 inside a closed mesh, 0 outside, and a smooth,
//! meaningful in-between for meshes with holes, self-intersections or flipped
//! parts. [`Moments`] stores, for every child slot of every node, the moments of
//! its triangles about their area-weighted centroid `c`: the sum of vector areas
//! `N = Σ A_t`, the first moments `M_ij = Σ A_t,i (x̄_t - c)_j` and the second
//! moments `T_ijk = Σ A_t,i ∫(x - c)_j (x - c)_k dA / a_t`, plus the radius `r`
//! of a ball about `c` that holds the slot's box. A slot seen from farther than
//! `β·r` contributes the Taylor expansion of the solid-angle integrand about `c`
//! to second order (the dipole term, its gradient and its Hessian); a nearer slot
//! is opened, and at the leaves every triangle's solid angle is summed exactly.
//! With `β = ∞` every triangle is summed exactly. Triangles of mirrored glTF
//! instances count with their front side (the orientation `surface` reports).

use super::dispatch::Walk;
use super::node::ChildTest;
use super::tree::Bvh;
use crate::proximity::solid_angle;
use glam::DVec3;

/// The moments of a node's eight child slots (see the module doc), one lane per
/// slot: centres in f64 (so `c - q` is exact to f64 however far from the origin
/// the mesh lies), the rest in f32. Empty slots are zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
struct NodeMoments {
    center: [[f64; 8]; 3],
    radius2: [f32; 8],
    n: [[f32; 8]; 3],
    /// `m[3 i + j]`.
    m: [[f32; 8]; 9],
    /// `t[6 i + s]`, `s` the symmetric pair xx, xy, xz, yy, yz, zz.
    t: [[f32; 8]; 18],
}

/// The same moments in f64 while they are built, with the slot's area.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    area: f64,
    center: DVec3,
    n: DVec3,
    m: [DVec3; 3],
    t: [[f64; 6]; 3],
}

/// Index into the six stored components of a symmetric 3×3 matrix.
const SYM: [[usize; 3]; 3] = [[0, 1, 2], [1, 3, 4], [2, 4, 5]];

impl Sums {
    /// The moments of the triangles `tris` (front side first: `flip` swaps B, C).
    fn of_triangles(tris: &[([DVec3; 3], bool)]) -> Sums {
        let mut s = Sums::default();
        let mut weighted = DVec3::ZERO;
        for (t, _) in tris {
            let a = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
            s.area += a;
            weighted += a * (t[0] + t[1] + t[2]) / 3.0;
        }
        s.center = if s.area > 0.0 {
            weighted / s.area
        } else {
            tris.iter().map(|(t, _)| t[0]).sum::<DVec3>() / tris.len().max(1) as f64
        };
        for (t, flip) in tris {
            let (b, c) = if *flip { (t[2], t[1]) } else { (t[1], t[2]) };
            let area = 0.5 * (b - t[0]).cross(c - t[0]);
            let v = [t[0] - s.center, b - s.center, c - s.center];
            let mean = (v[0] + v[1] + v[2]) / 3.0;
            s.n += area;
            for i in 0..3 {
                s.m[i] += area[i] * mean;
            }
            // ∫ y_j y_k dA / a = (Σ_v v_j v_k + 9 mean_j mean_k) / 12.
            for j in 0..3 {
                for k in j..3 {
                    let second = (v.iter().map(|p| p[j] * p[k]).sum::<f64>()
                        + 9.0 * mean[j] * mean[k])
                        / 12.0;
                    for i in 0..3 {
                        s.t[i][SYM[j][k]] += area[i] * second;
                    }
                }
            }
        }
        s
    }

    /// The moments of the union of `parts`, each about its own centre, moved to the
    /// union's area-weighted centre.
    fn combine(parts: &[Sums]) -> Sums {
        let area: f64 = parts.iter().map(|p| p.area).sum();
        let center = if area > 0.0 {
            parts.iter().map(|p| p.area * p.center).sum::<DVec3>() / area
        } else {
            parts.iter().map(|p| p.center).sum::<DVec3>() / parts.len().max(1) as f64
        };
        let mut s = Sums {
            area,
            center,
            ..Sums::default()
        };
        for p in parts {
            let d = p.center - center;
            s.n += p.n;
            for i in 0..3 {
                // M about the new centre: M_ij + N_i d_j.
                s.m[i] += p.m[i] + p.n[i] * d;
                for j in 0..3 {
                    for k in j..3 {
                        // T_ijk + M_ij d_k + d_j M_ik + N_i d_j d_k.
                        s.t[i][SYM[j][k]] += p.t[i][SYM[j][k]]
                            + p.m[i][j] * d[k]
                            + d[j] * p.m[i][k]
                            + p.n[i] * d[j] * d[k];
                    }
                }
            }
        }
        s
    }

    /// Stores these moments in `slot` of `node`, with the radius of the ball
    /// about the centre that holds the slot's box `lo..hi`.
    fn store(&self, node: &mut NodeMoments, slot: usize, lo: DVec3, hi: DVec3) {
        let c = self.center;
        // The farthest corner of the box from the centre.
        let far = DVec3::new(
            (c.x - lo.x).abs().max((hi.x - c.x).abs()),
            (c.y - lo.y).abs().max((hi.y - c.y).abs()),
            (c.z - lo.z).abs().max((hi.z - c.z).abs()),
        );
        for a in 0..3 {
            node.center[a][slot] = c[a];
            node.n[a][slot] = self.n[a] as f32;
            for j in 0..3 {
                node.m[3 * a + j][slot] = self.m[a][j] as f32;
            }
            for s in 0..6 {
                node.t[6 * a + s][slot] = self.t[a][s] as f32;
            }
        }
        // Rounded up so the ball still holds the box.
        node.radius2[slot] = (far.length_squared() * (1.0 + 1e-6)) as f32;
    }
}

/// The winding-number moments of a tree: the moments of every child slot of every
/// node, and per leaf block which lanes are mirrored.
pub struct Moments {
    slots: Vec<NodeMoments>,
    /// Bit i of block b: lane i's triangle counts with B and C swapped.
    flips: Vec<u8>,
}

impl Moments {
    /// Computes the moments of `bvh`'s triangles; `mirrored(triangle)` says which
    /// triangles face the other way (mirrored instances). It is asked only of the
    /// tree's triangles.
    pub fn new(bvh: &Bvh, mirrored: impl Fn(u32) -> bool) -> Moments {
        let mut moments = Moments {
            slots: vec![NodeMoments::default(); bvh.nodes.len()],
            flips: vec![0; bvh.blocks.len()],
        };
        for node in &bvh.nodes {
            for slot in 0..8 {
                if node.valid >> slot & 1 == 1 && node.inner >> slot & 1 == 0 {
                    for k in 0..node.count[slot] as usize {
                        let b = node.child[slot] as usize + k / 4;
                        let flip = mirrored(bvh.blocks[b].id[k % 4]) as u8;
                        moments.flips[b] |= flip << (k % 4);
                    }
                }
            }
        }
        if !bvh.nodes.is_empty() {
            moments.node(bvh, 0, 0);
        }
        moments
    }

    /// Fills node `index`'s slots and returns the sums of its whole subtree.
    /// `depth` guards against a malformed tree (a valid one is far shallower).
    fn node(&mut self, bvh: &Bvh, index: usize, depth: usize) -> Sums {
        let node = bvh.nodes[index];
        let mut parts = Vec::with_capacity(8);
        for slot in 0..8 {
            if node.valid >> slot & 1 == 0 {
                continue;
            }
            let sums = if node.inner >> slot & 1 == 1 && depth < 256 {
                self.node(bvh, node.child[slot] as usize, depth + 1)
            } else {
                let tris = self.leaf_triangles(bvh, node.child[slot], node.count[slot] as u32);
                Sums::of_triangles(&tris)
            };
            let lo = DVec3::new(
                node.planes[0][slot] as f64,
                node.planes[2][slot] as f64,
                node.planes[4][slot] as f64,
            );
            let hi = DVec3::new(
                node.planes[1][slot] as f64,
                node.planes[3][slot] as f64,
                node.planes[5][slot] as f64,
            );
            sums.store(&mut self.slots[index], slot, lo, hi);
            parts.push(sums);
        }
        Sums::combine(&parts)
    }

    fn leaf_triangles(&self, bvh: &Bvh, first: u32, count: u32) -> Vec<([DVec3; 3], bool)> {
        (0..count)
            .map(|k| {
                let b = (first + k / 4) as usize;
                let lane = (k % 4) as usize;
                let t = bvh.blocks[b].triangle(lane).map(|p| p.as_dvec3());
                (t, self.flips[b] >> lane & 1 == 1)
            })
            .collect()
    }

    /// The winding number of the tree's triangles at `q`: slots farther than
    /// `beta` times their radius by their expansion, the others exactly (`beta`
    /// = +∞: all exactly). `stack` is scratch space.
    pub fn winding(&self, bvh: &Bvh, q: DVec3, beta: f64, stack: &mut Vec<u32>) -> f64 {
        if bvh.nodes.is_empty() {
            return 0.0;
        }
        bvh.dispatch(Winding {
            moments: self,
            bvh,
            q,
            beta,
            stack,
        })
    }

    #[inline(always)]
    fn walk(&self, bvh: &Bvh, q: DVec3, beta: f64, stack: &mut Vec<u32>) -> f64 {
        let beta2 = beta * beta;
        let mut far = 0.0f64;
        let mut near = 0.0f64;
        stack.clear();
        stack.push(0);
        while let Some(index) = stack.pop() {
            let node = &bvh.nodes[index as usize];
            let moments = &self.slots[index as usize];
            let (r, d2) = offsets(moments, q);
            let is_far: [bool; 8] =
                std::array::from_fn(|l| d2[l] > beta2 * moments.radius2[l] as f64);
            let far_mask = is_far
                .iter()
                .enumerate()
                .fold(0u8, |m, (l, f)| m | ((*f as u8) << l))
                & node.valid;
            let terms = if far_mask != 0 {
                expansion8(moments, &r, &d2)
            } else {
                [0.0; 8]
            };
            let mut here = 0.0;
            for slot in 0..8 {
                if node.valid >> slot & 1 == 0 {
                    continue;
                }
                if is_far[slot] {
                    here += terms[slot];
                } else if node.inner >> slot & 1 == 1 {
                    stack.push(node.child[slot]);
                } else {
                    near += self.leaf(bvh, q, node.child[slot], node.count[slot] as u32);
                }
            }
            far += here;
        }
        far / (4.0 * std::f64::consts::PI) + near
    }

    /// The exact winding number of a leaf's triangles at `q`.
    fn leaf(&self, bvh: &Bvh, q: DVec3, first: u32, count: u32) -> f64 {
        let mut w = 0.0;
        for k in 0..count {
            let b = (first + k / 4) as usize;
            let lane = (k % 4) as usize;
            let [a, bb, c] = bvh.blocks[b].triangle(lane).map(|p| p.as_dvec3());
            w += if self.flips[b] >> lane & 1 == 1 {
                solid_angle::winding(q, a, c, bb)
            } else {
                solid_angle::winding(q, a, bb, c)
            };
        }
        w
    }
}

/// One winding-number evaluation as a walk, compiled for the child-test path's
/// instruction set (the expansion's lane loops then use the widest vectors).
struct Winding<'a> {
    moments: &'a Moments,
    bvh: &'a Bvh,
    q: DVec3,
    beta: f64,
    stack: &'a mut Vec<u32>,
}

impl Walk for Winding<'_> {
    type Output = f64;

    #[inline(always)]
    unsafe fn walk<T: ChildTest>(self) -> f64 {
        self.moments.walk(self.bvh, self.q, self.beta, self.stack)
    }
}

type Lanes = [f32; 8];

#[inline(always)]
fn lanes(f: impl FnMut(usize) -> f32) -> Lanes {
    std::array::from_fn(f)
}

/// For each of a node's slots, `4π` times its winding number at `q` from its
/// expansion about its centre, from the slots' offsets `r = c - q` and their
/// squared lengths `d2` ([`offsets`]; a slot counts where `q` lies beyond `β`
/// times its radius). As loops over the eight lanes that the compiler vectorises: `r = c - q` and `1/|r|` in f64 (exact however far
/// from the origin the mesh lies), the terms in f32 (their relative rounding,
/// about 1e-7, is far below the expansion's own error). Each order's moments are
/// multiplied by `1/|r|²` step by step and the unit vector `r/|r|` carries the
/// direction, so no intermediate overflows for tiny or huge meshes.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane loops, written for the vectoriser
fn expansion8(s: &NodeMoments, r: &[[f64; 8]; 3], d2: &[f64; 8]) -> [f64; 8] {
    let inv64: [f64; 8] = std::array::from_fn(|l| 1.0 / d2[l].sqrt());
    let inv = lanes(|l| inv64[l] as f32);
    let inv2 = lanes(|l| (inv64[l] * inv64[l]) as f32);
    let u = [
        lanes(|l| (r[0][l] * inv64[l]) as f32),
        lanes(|l| (r[1][l] * inv64[l]) as f32),
        lanes(|l| (r[2][l] * inv64[l]) as f32),
    ];
    // Order 0: the dipole N·u/|r|².
    let dipole =
        lanes(|l| (s.n[0][l] * u[0][l] + s.n[1][l] * u[1][l] + s.n[2][l] * u[2][l]) * inv2[l]);
    // Order 1: (tr M - 3 uᵀMu)/|r|³.
    let mut trace = [0f32; 8];
    let mut umu = [0f32; 8];
    for i in 0..3 {
        for l in 0..8 {
            trace[l] += s.m[3 * i + i][l];
        }
        for j in 0..3 {
            let mij = &s.m[3 * i + j];
            for l in 0..8 {
                umu[l] += u[i][l] * mij[l] * u[j][l];
            }
        }
    }
    let first = lanes(|l| (trace[l] - 3.0 * umu[l]) * inv2[l] * inv[l]);
    // Order 2: ½(-3(2 Σ T_iik u_k + Σ u_i tr T_i) + 15 Σ u_i uᵀT_i u)/|r|⁴.
    let mut diag = [0f32; 8];
    let mut traces = [0f32; 8];
    let mut cubic = [0f32; 8];
    for i in 0..3 {
        let t = |j: usize, k: usize| &s.t[6 * i + SYM[j][k]];
        for k in 0..3 {
            let tik = t(i, k);
            for l in 0..8 {
                diag[l] += tik[l] * u[k][l];
            }
        }
        let (txx, tyy, tzz) = (t(0, 0), t(1, 1), t(2, 2));
        let (txy, txz, tyz) = (t(0, 1), t(0, 2), t(1, 2));
        for l in 0..8 {
            let (x, y, z) = (u[0][l], u[1][l], u[2][l]);
            traces[l] += u[i][l] * (txx[l] + tyy[l] + tzz[l]);
            let utu = txx[l] * x * x
                + tyy[l] * y * y
                + tzz[l] * z * z
                + 2.0 * (txy[l] * x * y + txz[l] * x * z + tyz[l] * y * z);
            cubic[l] += u[i][l] * utu;
        }
    }
    let second =
        lanes(|l| 0.5 * (-3.0 * (2.0 * diag[l] + traces[l]) + 15.0 * cubic[l]) * inv2[l] * inv2[l]);
    std::array::from_fn(|l| (dipole[l] + first[l] + second[l]) as f64)
}

/// `c - q` for each slot's centre `c`, and its squared length, in f64.
#[inline(always)]
fn offsets(s: &NodeMoments, q: DVec3) -> ([[f64; 8]; 3], [f64; 8]) {
    let r: [[f64; 8]; 3] = [
        std::array::from_fn(|l| s.center[0][l] - q.x),
        std::array::from_fn(|l| s.center[1][l] - q.y),
        std::array::from_fn(|l| s.center[2][l] - q.z),
    ];
    let d2 = std::array::from_fn(|l| r[0][l] * r[0][l] + r[1][l] * r[1][l] + r[2][l] * r[2][l]);
    (r, d2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A curved patch: part of a sphere of radius 1 around +z.
    fn patch() -> Vec<([DVec3; 3], bool)> {
        let m = crate::generate::icosphere(3, 1.0);
        m.triangles
            .iter()
            .map(|t| t.map(|i| m.positions[i as usize].as_dvec3()))
            .filter(|t| t.iter().all(|p| p.z > 0.8))
            .map(|t| (t, false))
            .collect()
    }

    #[test]
    fn expansion_error_falls_fast_with_distance() {
        let tris = patch();
        let s = Sums::of_triangles(&tris);
        let mut node = NodeMoments::default();
        s.store(&mut node, 0, DVec3::splat(-1.0), DVec3::splat(1.0));
        let mut last = f64::INFINITY;
        for dist in [2.0, 4.0, 8.0] {
            let q = s.center + DVec3::new(0.3, -0.5, 0.8).normalize() * dist;
            let exact: f64 = tris
                .iter()
                .map(|(t, _)| solid_angle::winding(q, t[0], t[1], t[2]))
                .sum();
            let (r, d2) = offsets(&node, q);
            let terms = expansion8(&node, &r, &d2);
            let approx = terms[0] / (4.0 * std::f64::consts::PI);
            let err = (exact - approx).abs();
            // Second order: the error falls with the fifth power of the distance
            // (a factor of 32 per doubling; at least 20 here).
            assert!(
                err < 3e-3 * exact.abs() * (2.0 / dist).powi(3),
                "{dist}: {err:e}"
            );
            assert!(err * 20.0 < last, "{dist}: {err:e} after {last:e}");
            last = err;
        }
    }
}
