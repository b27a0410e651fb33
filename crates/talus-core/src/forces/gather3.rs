//! The gather ([`super::gather_block`]) for spheres, with each ball's 3-vectors held in one
//! AVX2 register (lanes x, y, z; the fourth lane is zero or never stored where it would be
//! read). The scalar loop, compiled for AVX2, spends most of its instructions moving
//! components in and out of registers and on the stack; here one instruction does what three
//! did. Its wall contacts come from [`super::WallPass`] (run by the pair pass), and it
//! measures the drift it does for the next gather's promise (see [`super::BOUND`] and
//! [`super::Mirrors::defer`]).
//!
//! Every component sees the scalar loop's IEEE operations in its order (AVX2's add, sub,
//! mul, div and sqrt round as their scalar forms, nothing is fused, and the horizontal sums
//! of a norm add x, y and z left to right, as glam's dot does), so the bits are the scalar
//! loop's (`sphere_gather_gives_the_plain_gathers_bits` in the verification tests; the
//! whole-run determinism and golden-hash tests run it too). Energy tracking keeps the scalar
//! loop.

use super::{BlockArrays, GatherViews, Gathered, Kin, OverlapWatch, BOUND};
use crate::math::{Vector, D3};
use glam::DVec3;
use std::arch::x86_64::*;

type V = __m256d;

/// Lanes x, y and z of a 4-lane masked load or store.
#[inline(always)]
unsafe fn xyz() -> __m256i {
    _mm256_setr_epi64x(-1, -1, -1, 0)
}

/// A 3-vector from its 24 bytes (the fourth lane zero).
#[inline(always)]
unsafe fn load3(p: *const DVec3) -> V {
    _mm256_maskload_pd(p as *const f64, xyz())
}

/// [`load3`] by a plain load of 32 bytes where `room`: the 8 bytes after the vector are
/// initialised and not written by another task meanwhile. (A masked load costs a few times
/// a plain one on some processors.)
#[inline(always)]
unsafe fn load3_in(p: *const DVec3, room: bool) -> V {
    if room {
        _mm256_blend_pd::<0b1000>(_mm256_loadu_pd(p as *const f64), _mm256_setzero_pd())
    } else {
        load3(p)
    }
}

// A slot's force and torque lie side by side (`PairForce` is `repr(C)`).
const _: () = assert!(
    std::mem::offset_of!(crate::detect::PairForce<D3>, tj) == 24
        && std::mem::size_of::<crate::detect::PairForce<D3>>() == 48
);

/// The second 3-vector of a pair of them (`p` points to the first), from its own 24 bytes:
/// a 16-byte and an 8-byte load joined in the register. (A 32-byte load would reach past
/// the pair, and one that ends with it needs a move across the register's halves, which
/// costs 8 micro-operations on AMD Zen 1.)
#[inline(always)]
unsafe fn load3_second(p: *const [DVec3; 2]) -> V {
    let p = (p as *const f64).add(3);
    _mm256_insertf128_pd::<1>(
        _mm256_castpd128_pd256(_mm_loadu_pd(p)),
        _mm_load_sd(p.add(2)),
    )
}

/// A 3-vector to its 24 bytes, by a 16-byte and an 8-byte store (a masked store costs
/// several plain ones on some processors).
#[inline(always)]
unsafe fn store3(p: *mut DVec3, v: V) {
    let p = p as *mut f64;
    _mm_storeu_pd(p, _mm256_castpd256_pd128(v));
    _mm_store_sd(p.add(2), _mm256_extractf128_pd::<1>(v));
}

#[inline(always)]
unsafe fn from_dvec3(v: DVec3) -> V {
    _mm256_setr_pd(v.x, v.y, v.z, 0.0)
}

/// (x·x + y·y) + z·z of lanes x, y, z, as glam's dot.
#[inline(always)]
unsafe fn norm2(v: V) -> f64 {
    let s = _mm256_mul_pd(v, v);
    let lo = _mm256_castpd256_pd128(s);
    let xy = _mm_add_sd(lo, _mm_unpackhi_pd(lo, lo));
    _mm_cvtsd_f64(_mm_add_sd(xy, _mm256_extractf128_pd::<1>(s)))
}

/// Cundall's local damping of each lane of f acting with velocity v, as
/// [`super::damped`]: f · (1 + α) where f v < 0, f · (1 − α) where f v > 0, f · 1 elsewhere
/// (`c0`, `c1`: the lanes of 1 − α and 1 + α).
#[inline(always)]
unsafe fn damped(f: V, v: V, c0: V, c1: V) -> V {
    let fv = _mm256_mul_pd(f, v);
    let zero = _mm256_setzero_pd();
    let k = _mm256_blendv_pd(
        _mm256_set1_pd(1.0),
        c0,
        _mm256_cmp_pd::<_CMP_GT_OQ>(fv, zero),
    );
    let k = _mm256_blendv_pd(k, c1, _mm256_cmp_pd::<_CMP_LT_OQ>(fv, zero));
    _mm256_mul_pd(f, k)
}

/// [`crate::forces::damping_sides`] of spheres, from the lanes x, y, z of f, v, m and w.
#[inline(always)]
unsafe fn sides(f: V, v: V, m: V, w: V) -> u16 {
    let zero = _mm256_setzero_pd();
    let (fv, mw) = (_mm256_mul_pd(f, v), _mm256_mul_pd(m, w));
    let gt = |x: V| (_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(x, zero)) & 7) as u16;
    let lt = |x: V| (_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(x, zero)) & 7) as u16;
    gt(fv) | lt(fv) << 3 | gt(mw) << 6 | lt(mw) << 9
}

/// For each 3-bit fixity mask, the lanes to keep (all bits set) and to zero.
const FREE: [[i64; 4]; 8] = {
    let mut t = [[0i64; 4]; 8];
    let mut m = 0;
    while m < 8 {
        let mut l = 0;
        while l < 3 {
            if m & (1 << l) == 0 {
                t[m][l] = -1;
            }
            l += 1;
        }
        m += 1;
    }
    t
};

/// v with the lanes whose bit is set in `fix` (three bits) zeroed.
#[inline(always)]
unsafe fn unfixed(v: V, fix: u8) -> V {
    let keep = _mm256_loadu_si256(FREE[(fix & 7) as usize].as_ptr() as *const __m256i);
    _mm256_and_pd(v, _mm256_castsi256_pd(keep))
}

/// Whether lanes x, y and z are all finite (x − x is 0 exactly then, NaN otherwise).
#[inline(always)]
unsafe fn finite3(a: V, b: V, c: V) -> bool {
    let t = _mm256_add_pd(
        _mm256_add_pd(_mm256_sub_pd(a, a), _mm256_sub_pd(b, b)),
        _mm256_sub_pd(c, c),
    );
    _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_UNORD_Q>(t, t)) & 0b111 == 0
}

/// The gather of balls `range`, as [`super::gather_block`] without energy tracking.
///
/// # Safety
/// AVX2 must be present; the views' own conditions (index b belongs to this task).
#[target_feature(enable = "avx2")]
pub(super) unsafe fn gather_block<const MAG: bool, const COMMIT: bool, const DRIFT: bool>(
    g: &GatherViews<'_, D3>,
    range: std::ops::Range<usize>,
) -> Gathered {
    let (p, c, n) = (g.p, g.contacts, g.n);
    let have_walls = g.wstart.len() == n + 1;
    let have_ref = g.drift.1.len() == n;
    // The wall overlaps are the wall pass's.
    let watch = OverlapWatch::default();
    let mut bad = None;
    // The largest squared displacement, in lane 0. maxsd(d, m) gives m where d is NaN, as
    // f64::max does in the scalar loop (m is never NaN: it starts at 0 and takes only d > m).
    let mut max_d2 = _mm_setzero_pd();
    // The largest squared half-step velocity of the drift, likewise (for the travel bound).
    let mut max_v2 = _mm_setzero_pd();
    let mut large_lanes = 0;
    let bound = _mm256_set1_pd(BOUND);
    let (lo, len) = (range.start, range.len());
    let ba = BlockArrays::of(g, range, DRIFT);
    let out = c.out.as_slice();
    ba.assert_cut(len, out.len(), have_walls, DRIFT && have_ref);
    // A deferring gather cannot end in error (`Mirrors::defer`), so it skips the finite test.
    let test_finite = !(DRIFT && g.defer);
    let gravity = from_dvec3(p.gravity);
    let kick = _mm256_set1_pd(p.kick);
    let (dt, h) = (_mm256_set1_pd(g.drift.0), _mm256_set1_pd(0.5 * g.drift.0));
    for o in 0..len {
        let b = lo + o;
        // The next ball's numbers are this task's too, but for the last one.
        let room = o + 1 < len;
        // SAFETY (all accesses through the views): index b belongs to this task.
        // As the scalar loop: with `COMMIT`, the ball arrays take the drift the copies hold.
        let (x, v, w, r, mb) = if COMMIT {
            let xr = _mm256_loadu_pd(g.xr.get(b) as *const _ as *const f64);
            let kp = g.kin.get(b) as *const Kin<D3> as *const f64;
            // The record: (vx, vy, vz), then (wx, wy, wz), then mass and material word.
            let v = _mm256_blend_pd::<0b1000>(_mm256_load_pd(kp), _mm256_setzero_pd());
            let w = _mm256_blend_pd::<0b1000>(_mm256_loadu_pd(kp.add(3)), _mm256_setzero_pd());
            if !(DRIFT && g.defer) {
                store3(g.pos.get(b), xr);
            }
            if DRIFT && !g.defer {
                store3(g.vel.get(b), v);
                store3(g.spin.get(b), w);
            }
            let x = _mm256_blend_pd::<0b1000>(xr, _mm256_setzero_pd());
            let r = g.xr.get(b).1;
            (x, v, w, r, g.kin.get(b).mass)
        } else {
            let x = load3_in(g.pos.get(b), room);
            let v = load3_in(g.vel.get(b), room);
            let w = load3_in(g.spin.get(b), room);
            (x, v, w, ba.radius[o], ba.mass[o])
        };
        let mut f = load3_in(g.force.get(b), room);
        let mut m = load3_in(g.moment.get(b), room);
        let mut mag = if MAG { *g.mag.get(b) } else { 0.0 };
        // Shares from pairs whose first ball lies in an earlier block, in pair order.
        for q in ba.xstart[o] as usize..ba.xstart[o + 1] as usize {
            // SAFETY: q < ba.xstart[len] <= out.len() (asserted above; xstart rises).
            let s = out.get_unchecked(q);
            // (A slot's two vectors lie in it side by side.)
            let sf = load3_in(&s.f, true);
            f = _mm256_add_pd(f, sf);
            m = _mm256_add_pd(m, load3_second(s as *const _ as *const [DVec3; 2]));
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
                f = _mm256_add_pd(f, from_dvec3(fw));
                m = _mm256_add_pd(m, from_dvec3(mw));
                if MAG {
                    for q in g.walls_of.range(s, e).iter() {
                        mag += q.force.norm();
                    }
                }
            }
        }
        let fg = _mm256_add_pd(
            _mm256_mul_pd(gravity, _mm256_set1_pd(mb)),
            if g.unused.applied || ba.applied.is_empty() {
                _mm256_setzero_pd()
            } else {
                load3(&ba.applied[o])
            },
        );
        f = _mm256_add_pd(f, fg);
        if MAG {
            mag += norm2(fg).sqrt();
        }
        if !DRIFT {
            store3(g.force.get(b), f);
            store3(g.moment.get(b), m);
            if MAG {
                *g.mag.get(b) = mag;
            }
        }
        // Local damping per degree of freedom: F_i (1 − α sign(F_i v_i)).
        let alpha = if g.unused.damping { 0.0 } else { ba.damping(o) };
        let fix = if g.unused.fixity { 0 } else { ba.fixity[o] };
        let (mut fd, mut md) = (f, m);
        if alpha > 0.0 {
            let (c0, c1) = (_mm256_set1_pd(1.0 - alpha), _mm256_set1_pd(1.0 + alpha));
            fd = damped(f, v, c0, c1);
            md = damped(m, w, c0, c1);
        }
        let mut a = _mm256_div_pd(fd, _mm256_set1_pd(mb));
        let inertia = if g.unused.solid_inertia || ba.inertia.is_empty() {
            <D3 as crate::math::Dim>::INERTIA_FACTOR * mb * r * r
        } else {
            ba.inertia[o]
        };
        let mut aw = _mm256_div_pd(md, _mm256_set1_pd(inertia));
        if fix != 0 {
            a = unfixed(a, fix);
            aw = unfixed(aw, fix >> 3);
        }
        let (vn, wn) = if p.kick != 0.0 {
            (
                _mm256_add_pd(v, _mm256_mul_pd(a, kick)),
                _mm256_add_pd(w, _mm256_mul_pd(aw, kick)),
            )
        } else {
            (v, w)
        };
        if !DRIFT {
            *g.sides.get(b) = if alpha > 0.0 { sides(f, v, m, w) } else { 0 };
            store3(g.vel.get(b), vn);
            store3(g.spin.get(b), wn);
        }
        if test_finite && bad.is_none() && !finite3(x, vn, wn) {
            bad = Some(b);
        }
        if DRIFT {
            // The next cycle's first half kick and drift, into the copies only.
            let vh = _mm256_add_pd(vn, _mm256_mul_pd(a, h));
            let wh = _mm256_add_pd(wn, _mm256_mul_pd(aw, h));
            let xn = _mm256_add_pd(x, _mm256_mul_pd(vh, dt));
            let xr = _mm256_blend_pd::<0b1000>(xn, _mm256_set1_pd(r));
            _mm256_storeu_pd(g.xr.get(b) as *mut _ as *mut f64, xr);
            // The record: vh, then wh and the mass, by two stores of 32 bytes that share a
            // lane (the second writes wh.x over the first's fourth lane), with no move
            // across the halves of a register; then the material word where the record
            // did not hold it already (with `COMMIT` it was read from there).
            let kp = g.kin.get(b) as *mut Kin<D3> as *mut f64;
            _mm256_store_pd(kp, vh);
            _mm256_storeu_pd(kp.add(3), _mm256_blend_pd::<0b1000>(wh, _mm256_set1_pd(mb)));
            if !COMMIT {
                *kp.add(7) = f64::from_bits(ba.material[o] as u64);
            }
            // The displacement where it is measured, else the speed that extends its bound.
            if have_ref {
                let d2 = norm2(_mm256_sub_pd(xn, load3_in(&ba.refp[o], room)));
                max_d2 = _mm_max_sd(_mm_set_sd(d2), max_d2);
            } else {
                max_v2 = _mm_max_sd(_mm_set_sd(norm2(vh)), max_v2);
            }
            // What the next gather's promise needs of this ball (see `BOUND`). (A sum, not a
            // maximum, so that a NaN carries over.)
            let abs = |x: V| _mm256_andnot_pd(_mm256_set1_pd(-0.0), x);
            let large = _mm256_add_pd(_mm256_add_pd(abs(xn), abs(vh)), abs(wh));
            large_lanes |= _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NLE_UQ>(large, bound));
        }
    }
    Gathered {
        watch,
        bad,
        max_d2: _mm_cvtsd_f64(max_d2),
        bounded: large_lanes & 0b111 == 0,
        max_v2: _mm_cvtsd_f64(max_v2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::damping_sides;
    use crate::forces::tests::edge_values;

    /// The four-lane sides are `damping_sides`' for spheres (lane 3 holding anything).
    #[test]
    fn sides_in_registers_are_the_scalar_sides() {
        if !is_x86_feature_detected!("avx2") {
            return;
        }
        for case in 0..300u64 {
            let x = edge_values(16, case);
            let vec = |o: usize| DVec3::new(x[o], x[o + 1], x[o + 2]);
            let (f, v, m, w) = (vec(0), vec(4), vec(8), vec(12));
            // SAFETY: AVX2 is present.
            let got = unsafe {
                let lane = |o: usize| _mm256_loadu_pd(x[o..o + 4].as_ptr());
                sides(lane(0), lane(4), lane(8), lane(12))
            };
            assert_eq!(got, damping_sides::<D3>(f, v, m, w), "case {case}");
        }
    }
}
