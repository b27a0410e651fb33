//! The gather ([`super::gather_block`]) for discs, each disc's 2-vectors (position,
//! velocity, force, acceleration) held in one 128-bit register (lanes x, y), its spin and
//! moment as scalars: the 2D form of [`super::gather3`]. The scalar loop for `D2`, compiled
//! for AVX2, moves each component in and out of registers and through the stack (about 170
//! instructions per disc and cycle). As the gather for spheres, it takes its wall contacts
//! from [`super::WallPass`] (run by the pair pass), reads none of the constants that every
//! disc has neutral ([`super::Unused`]), and measures the drift it does for the next
//! gather's promise (see [`super::BOUND`] and [`super::Mirrors::defer`]), so that it may
//! leave the ball arrays behind; energy tracking keeps the scalar loop.
//!
//! Every component sees the scalar loop's IEEE operations in its order (SSE2's add, sub,
//! mul, div, sqrt and max round as their scalar forms, nothing is fused, a norm adds x·x
//! and y·y as glam's dot does), so the bits are the scalar loop's
//! (`disc_gather_gives_the_plain_gathers_bits` in the verification tests; the 2D
//! determinism tests run it too).

use super::{
    damped, damping_factors, BlockArrays, GatherViews, Gathered, Kin, OverlapWatch, BOUND,
};
use crate::math::{Vector, D2};
use glam::DVec2;
use std::arch::x86_64::*;

type V = __m128d;

#[inline(always)]
unsafe fn load2(p: *const DVec2) -> V {
    _mm_loadu_pd(p as *const f64)
}

#[inline(always)]
unsafe fn store2(p: *mut DVec2, v: V) {
    _mm_storeu_pd(p as *mut f64, v)
}

#[inline(always)]
unsafe fn abs2(v: V) -> V {
    _mm_andnot_pd(_mm_set1_pd(-0.0), v)
}

/// x·x + y·y, as glam's dot.
#[inline(always)]
unsafe fn norm2(v: V) -> f64 {
    let s = _mm_mul_pd(v, v);
    _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)))
}

/// Cundall's local damping of each lane of f acting with velocity v, as
/// [`super::damped`]: f · (1 − α) where f v > 0, f · (1 + α) where f v < 0, f · 1 elsewhere
/// (`c0`, `c1`: the lanes of 1 − α and 1 + α).
#[inline(always)]
unsafe fn damped2(f: V, v: V, c0: V, c1: V) -> V {
    let fv = _mm_mul_pd(f, v);
    let zero = _mm_setzero_pd();
    let k = _mm_blendv_pd(_mm_set1_pd(1.0), c0, _mm_cmpgt_pd(fv, zero));
    let k = _mm_blendv_pd(k, c1, _mm_cmplt_pd(fv, zero));
    _mm_mul_pd(f, k)
}

/// [`crate::forces::damping_sides`] of discs, from the lanes x, y of f and v, and m and w.
#[inline(always)]
unsafe fn sides2(f: V, v: V, m: f64, w: f64) -> u16 {
    let (zero, fv, mw) = (_mm_setzero_pd(), _mm_mul_pd(f, v), m * w);
    let gt = _mm_movemask_pd(_mm_cmpgt_pd(fv, zero)) as u16;
    let lt = _mm_movemask_pd(_mm_cmplt_pd(fv, zero)) as u16;
    gt | lt << 2 | ((mw > 0.0) as u16) << 4 | ((mw < 0.0) as u16) << 5
}

/// For each 2-bit fixity mask (x, y), the lanes to keep (all bits set) and to zero.
const FREE: [[i64; 2]; 4] = [[-1, -1], [0, -1], [-1, 0], [0, 0]];

/// The gather of discs `range`, as [`super::gather_block`] without energy tracking.
///
/// # Safety
/// AVX2 must be present; the views' own conditions (index b belongs to this task).
#[target_feature(enable = "avx2")]
pub(super) unsafe fn gather_block<const MAG: bool, const COMMIT: bool, const DRIFT: bool>(
    g: &GatherViews<'_, D2>,
    range: std::ops::Range<usize>,
) -> Gathered {
    let (p, c, n) = (g.p, g.contacts, g.n);
    let have_walls = g.wstart.len() == n + 1;
    let have_ref = g.drift.1.len() == n;
    // The wall overlaps are the wall pass's.
    let watch = OverlapWatch::default();
    let mut bad = None;
    // The largest squared displacement, in lane 0 (maxsd(d, m) gives m where d is NaN, as
    // f64::max does in the scalar loop; m is never NaN), and likewise the largest squared
    // half-step velocity of the drift (for the travel bound).
    let mut max_d2 = _mm_setzero_pd();
    let mut max_v2 = _mm_setzero_pd();
    let mut large_lanes = 0;
    let bound = _mm_set1_pd(BOUND);
    let (lo, len) = (range.start, range.len());
    let ba = BlockArrays::of(g, range, DRIFT);
    let out = c.out.as_slice();
    ba.assert_cut(len, out.len(), have_walls, DRIFT && have_ref);
    // A deferring gather cannot end in error (`Mirrors::defer`), so it skips the finite test.
    let test_finite = !(DRIFT && g.defer);
    let gravity = load2(&p.gravity);
    let kick = _mm_set1_pd(p.kick);
    let (dt, h) = (_mm_set1_pd(g.drift.0), _mm_set1_pd(0.5 * g.drift.0));
    for o in 0..len {
        let b = lo + o;
        // SAFETY (all accesses through the views): index b belongs to this task.
        // As the scalar loop: with `COMMIT`, the ball arrays take the drift the copies hold.
        let (x, v, w, r, mb) = if COMMIT {
            let (xp, r) = *g.xr.get(b);
            let kp = g.kin.get(b) as *const Kin<D2> as *const f64;
            // The record: (vx, vy), spin, mass, material word.
            let (x, v, w, mb) = (load2(&xp), _mm_load_pd(kp), *kp.add(2), *kp.add(3));
            if !(DRIFT && g.defer) {
                store2(g.pos.get(b), x);
            }
            if DRIFT && !g.defer {
                store2(g.vel.get(b), v);
                *g.spin.get(b) = w;
            }
            (x, v, w, r, mb)
        } else {
            let (x, v, w) = (load2(g.pos.get(b)), load2(g.vel.get(b)), *g.spin.get(b));
            (x, v, w, ba.radius[o], ba.mass[o])
        };
        let mut f = load2(g.force.get(b));
        let mut m = *g.moment.get(b);
        let mut mag = if MAG { *g.mag.get(b) } else { 0.0 };
        // Shares from pairs whose first ball lies in an earlier block, in pair order.
        for q in ba.xstart[o] as usize..ba.xstart[o + 1] as usize {
            // SAFETY: q < ba.xstart[len] <= out.len() (asserted above; xstart rises).
            let s = out.get_unchecked(q);
            let sf = load2(&s.f);
            f = _mm_add_pd(f, sf);
            m += s.tj;
            if MAG {
                mag += norm2(sf).sqrt();
            }
        }
        if have_walls {
            // The wall sums of the wall pass, then the entries' magnitudes, as the plain loop
            // adds them.
            let (s, e) = (ba.wstart[o] as usize, ba.wstart[o + 1] as usize);
            if e > s {
                let (fw, mw, _) = *g.wall_sums.get(s);
                f = _mm_add_pd(f, load2(&fw));
                m += mw;
                if MAG {
                    for q in g.walls_of.range(s, e).iter() {
                        mag += q.force.norm();
                    }
                }
            }
        }
        let applied = if g.unused.applied || ba.applied.is_empty() {
            _mm_setzero_pd()
        } else {
            load2(&ba.applied[o])
        };
        let fg = _mm_add_pd(_mm_mul_pd(gravity, _mm_set1_pd(mb)), applied);
        f = _mm_add_pd(f, fg);
        if MAG {
            mag += norm2(fg).sqrt();
        }
        if !DRIFT {
            store2(g.force.get(b), f);
            *g.moment.get(b) = m;
            if MAG {
                *g.mag.get(b) = mag;
            }
        }
        // Local damping per degree of freedom: F_i (1 − α sign(F_i v_i)).
        let alpha = if g.unused.damping { 0.0 } else { ba.damping(o) };
        let fix = if g.unused.fixity { 0 } else { ba.fixity[o] };
        let (mut fd, mut md) = (f, m);
        if alpha > 0.0 {
            let (c0, c1) = (_mm_set1_pd(1.0 - alpha), _mm_set1_pd(1.0 + alpha));
            fd = damped2(f, v, c0, c1);
            md = damped(m, w, damping_factors(alpha));
        }
        let mut a = _mm_div_pd(fd, _mm_set1_pd(mb));
        let inertia = if g.unused.solid_inertia || ba.inertia.is_empty() {
            <D2 as crate::math::Dim>::INERTIA_FACTOR * mb * r * r
        } else {
            ba.inertia[o]
        };
        let mut aw = md / inertia;
        if fix != 0 {
            let keep = _mm_loadu_si128(FREE[(fix & 3) as usize].as_ptr() as *const __m128i);
            a = _mm_and_pd(a, _mm_castsi128_pd(keep));
            if fix & 4 != 0 {
                aw = 0.0;
            }
        }
        let (vn, wn) = if p.kick != 0.0 {
            (_mm_add_pd(v, _mm_mul_pd(a, kick)), w + aw * p.kick)
        } else {
            (v, w)
        };
        if !DRIFT {
            *g.sides.get(b) = if alpha > 0.0 { sides2(f, v, m, w) } else { 0 };
            store2(g.vel.get(b), vn);
            *g.spin.get(b) = wn;
        }
        // Finite when x − x is 0 in every lane (NaN otherwise).
        if test_finite && bad.is_none() {
            let t = _mm_add_pd(_mm_sub_pd(x, x), _mm_sub_pd(vn, vn));
            let ws = _mm_set_sd(wn);
            let t = _mm_add_sd(t, _mm_sub_sd(ws, ws));
            if _mm_movemask_pd(_mm_cmpunord_pd(t, t)) != 0 {
                bad = Some(b);
            }
        }
        if DRIFT {
            // The next cycle's first half kick and drift, into the copies only.
            let vh = _mm_add_pd(vn, _mm_mul_pd(a, h));
            let wh = wn + aw * (0.5 * g.drift.0);
            let xn = _mm_add_pd(x, _mm_mul_pd(vh, dt));
            let xp = g.xr.get(b) as *mut (DVec2, f64) as *mut f64;
            _mm_storeu_pd(xp, xn);
            *xp.add(2) = r;
            // The record: vh, wh and the mass; the material word is there already (the
            // copies were made with it, and only a rebuild changes it).
            let kp = g.kin.get(b) as *mut Kin<D2> as *mut f64;
            _mm_store_pd(kp, vh);
            *kp.add(2) = wh;
            *kp.add(3) = mb;
            if !COMMIT {
                g.kin.get(b).material = ba.material[o] as u32;
            }
            // The displacement where it is measured, else the speed that extends its bound.
            if have_ref {
                let d2 = norm2(_mm_sub_pd(xn, load2(&ba.refp[o])));
                max_d2 = _mm_max_sd(_mm_set_sd(d2), max_d2);
            } else {
                max_v2 = _mm_max_sd(_mm_set_sd(norm2(vh)), max_v2);
            }
            // What the next gather's promise needs of this disc (see `BOUND`). (A sum, not a
            // maximum, so that a NaN carries over.)
            let large = _mm_add_pd(_mm_add_pd(abs2(xn), abs2(vh)), _mm_set1_pd(wh.abs()));
            large_lanes |= _mm_movemask_pd(_mm_cmpnle_pd(large, bound));
        }
    }
    Gathered {
        watch,
        bad,
        max_d2: _mm_cvtsd_f64(max_d2),
        bounded: large_lanes == 0,
        max_v2: _mm_cvtsd_f64(max_v2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::damping_sides;
    use crate::forces::tests::edge_values;

    /// The two-lane sides are `damping_sides`' for discs.
    #[test]
    fn sides_in_registers_are_the_scalar_sides() {
        for case in 0..300u64 {
            let x = edge_values(6, case);
            let (f, v) = (DVec2::new(x[0], x[1]), DVec2::new(x[2], x[3]));
            // SAFETY: SSE2 is part of x86-64.
            let got = unsafe {
                let lane = |o: usize| _mm_loadu_pd(x[o..o + 2].as_ptr());
                sides2(lane(0), lane(2), x[4], x[5])
            };
            assert_eq!(got, damping_sides::<D2>(f, v, x[4], x[5]), "case {case}");
        }
    }
}
