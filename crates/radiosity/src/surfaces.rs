//! The surfaces of the oriented (α) cluster transfer [SAG94; SILL95 §III-C], packed as a
//! structure of arrays for the gather's SIMD sums.

use glam::{Vec3, Vec4};

use crate::element::ElementId;

/// What the oriented transfer needs of a surface.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Surface {
    pub(crate) normal: Vec3,
    pub(crate) area: f32,
    pub(crate) b: [f32; 3],
    pub(crate) id: u32,
}

impl Surface {
    /// Element `e` as a surface of an oriented transfer; a side hidden under a stacked
    /// polygon ([`crate::visibility::Visibility::hidden`]) gets a zero normal: it faces
    /// no direction, so it neither radiates nor receives.
    pub(crate) fn of(id: ElementId, e: &crate::element::Element, hidden: &[bool]) -> Surface {
        let hidden = hidden.get(e.side as usize).copied().unwrap_or(false);
        Surface {
            normal: if hidden { Vec3::ZERO } else { e.polygon.normal },
            area: e.polygon.area,
            b: e.b,
            id: id.0,
        }
    }
}

/// Surfaces for the oriented transfer, structure of arrays: the sums over a cluster's
/// surfaces run on [`LANES`] independent partial sums, which the compiler keeps in
/// vector registers (a running scalar sum waits on every addition).
#[derive(Clone, Debug, Default)]
pub(crate) struct Surfaces {
    nx: Vec<f32>,
    ny: Vec<f32>,
    nz: Vec<f32>,
    pub(crate) area: Vec<f32>,
    pub(crate) b: [Vec<f32>; 3],
    pub(crate) id: Vec<u32>,
}

/// Partial sums of the transfer's loops, as two groups of four SIMD lanes (their order
/// is fixed: the results do not depend on the machine).
const LANES: usize = 8;

impl Surfaces {
    pub(crate) fn clear(&mut self) {
        for v in [&mut self.nx, &mut self.ny, &mut self.nz, &mut self.area] {
            v.clear();
        }
        self.b.iter_mut().for_each(Vec::clear);
        self.id.clear();
    }

    pub(crate) fn push(&mut self, s: Surface) {
        self.nx.push(s.normal.x);
        self.ny.push(s.normal.y);
        self.nz.push(s.normal.z);
        self.area.push(s.area);
        for c in 0..3 {
            self.b[c].push(s.b[c]);
        }
        self.id.push(s.id);
    }

    /// Number of surfaces.
    pub(crate) fn len(&self) -> usize {
        self.id.len()
    }

    /// The element of surface `k`.
    pub(crate) fn id(&self, k: usize) -> u32 {
        self.id[k]
    }

    /// Sets the radiosity of surface `k`.
    pub(crate) fn set_b(&mut self, k: usize, b: [f32; 3]) {
        for c in 0..3 {
            self.b[c][k] = b[c];
        }
    }

    /// Over surfaces `lo..hi`: `Σ A max(0, n·w)` and `Σ B A max(0, n·w)` per channel (the
    /// projected area and the intensity ×π of [SAG94] seen along `w`).
    pub(crate) fn emitted(&self, lo: usize, hi: usize, w: Vec3) -> (f32, [f32; 3]) {
        let (nx, ny, nz, area) = (
            &self.nx[lo..hi],
            &self.ny[lo..hi],
            &self.nz[lo..hi],
            &self.area[lo..hi],
        );
        let (b0, b1, b2) = (&self.b[0][lo..hi], &self.b[1][lo..hi], &self.b[2][lo..hi]);
        let n = hi - lo;
        let (wx, wy, wz) = (Vec4::splat(w.x), Vec4::splat(w.y), Vec4::splat(w.z));
        let (mut p, mut i0, mut i1, mut i2) = (
            [Vec4::ZERO; 2],
            [Vec4::ZERO; 2],
            [Vec4::ZERO; 2],
            [Vec4::ZERO; 2],
        );
        let full = n - n % LANES;
        for o in (0..full).step_by(LANES) {
            for h in 0..2 {
                let k = o + 4 * h;
                let cos = (v4(nx, k) * wx + v4(ny, k) * wy + v4(nz, k) * wz).max(Vec4::ZERO);
                let a = v4(area, k) * cos;
                p[h] += a;
                i0[h] += v4(b0, k) * a;
                i1[h] += v4(b1, k) * a;
                i2[h] += v4(b2, k) * a;
            }
        }
        let (mut ps, mut s) = (0.0f32, [0.0f32; 3]);
        for k in full..n {
            let a = area[k] * (nx[k] * w.x + ny[k] * w.y + nz[k] * w.z).max(0.0);
            ps += a;
            s[0] += b0[k] * a;
            s[1] += b1[k] * a;
            s[2] += b2[k] * a;
        }
        let sum = |v: [Vec4; 2], r: f32| (v[0] + v[1]).element_sum() + r;
        (sum(p, ps), [sum(i0, s[0]), sum(i1, s[1]), sum(i2, s[2])])
    }

    /// Over surfaces `lo..hi`: `Σ A max(0, −n·w)`, the area they turn towards a
    /// source in direction `−w`.
    pub(crate) fn projected(&self, lo: usize, hi: usize, w: Vec3) -> f32 {
        let (nx, ny, nz, area) = (
            &self.nx[lo..hi],
            &self.ny[lo..hi],
            &self.nz[lo..hi],
            &self.area[lo..hi],
        );
        let n = hi - lo;
        let (wx, wy, wz) = (Vec4::splat(-w.x), Vec4::splat(-w.y), Vec4::splat(-w.z));
        let mut p = [Vec4::ZERO; 2];
        let full = n - n % LANES;
        for o in (0..full).step_by(LANES) {
            for h in 0..2 {
                let k = o + 4 * h;
                let cos = (v4(nx, k) * wx + v4(ny, k) * wy + v4(nz, k) * wz).max(Vec4::ZERO);
                p[h] += v4(area, k) * cos;
            }
        }
        let mut r = 0.0f32;
        for k in full..n {
            r += area[k] * self.cos_towards(lo + k, w);
        }
        (p[0] + p[1]).element_sum() + r
    }

    /// The cosine `max(0, −n·w)` of surface `k`.
    pub(crate) fn cos_towards(&self, k: usize, w: Vec3) -> f32 {
        (-(self.nx[k] * w.x + self.ny[k] * w.y + self.nz[k] * w.z)).max(0.0)
    }

    /// Adds `i · max(0, −n·w)` for surfaces `lo..hi` to `acc` (one entry per surface,
    /// by channel).
    pub(crate) fn deposit(
        &self,
        lo: usize,
        hi: usize,
        w: Vec3,
        i: [f32; 3],
        acc: &mut [Vec<f32>; 3],
    ) {
        let (nx, ny, nz) = (&self.nx[lo..hi], &self.ny[lo..hi], &self.nz[lo..hi]);
        let [a0, a1, a2] = acc;
        let n = hi - lo;
        let (a0, a1, a2) = (&mut a0[..n], &mut a1[..n], &mut a2[..n]);
        let (wx, wy, wz) = (Vec4::splat(-w.x), Vec4::splat(-w.y), Vec4::splat(-w.z));
        let (j0, j1, j2) = (Vec4::splat(i[0]), Vec4::splat(i[1]), Vec4::splat(i[2]));
        let full = n - n % 4;
        for k in (0..full).step_by(4) {
            let cos = (v4(nx, k) * wx + v4(ny, k) * wy + v4(nz, k) * wz).max(Vec4::ZERO);
            (v4(a0, k) + j0 * cos).write_to_slice(&mut a0[k..k + 4]);
            (v4(a1, k) + j1 * cos).write_to_slice(&mut a1[k..k + 4]);
            (v4(a2, k) + j2 * cos).write_to_slice(&mut a2[k..k + 4]);
        }
        for k in full..n {
            let cos = self.cos_towards(lo + k, w);
            a0[k] += i[0] * cos;
            a1[k] += i[1] * cos;
            a2[k] += i[2] * cos;
        }
    }
}

/// Four consecutive values of `s` from `k`.
#[inline(always)]
pub(crate) fn v4(s: &[f32], k: usize) -> Vec4 {
    Vec4::from_slice(&s[k..k + 4])
}
