//! The pair kernel for discs (2D): the specialised linear law ([`super::super::linear`]) of
//! four touching contacts per AVX2 instruction, in the three phases of the kernel for
//! spheres ([`super`]): phase 1 stages the touching pairs (the same code, with the discs'
//! touching test), phase 2 runs the law here, phase 3 adds the shares in pair order.
//!
//! Each lane performs the scalar loop's IEEE operations for `D2` in their order (the normal
//! by division by the distance, `D2::follow_plane`'s turn of the shear force into the new
//! tangent, the law, the torques about the disc's axis), nothing fused, so a run gives the
//! same bits with or without it (`kernel_for_discs_is_bit_identical_to_scalar_law` below, and
//! whole runs against the composed law in the verification tests). With rolling resistance
//! (`rrlinear`) the lanes read and write the scalar rolling moment in each pair's cold record,
//! as the composed law does (`..._with_rolling_resistance_is_bit_identical_to_composed_law`).

use super::super::{Kin, OverlapWatch, Views, Watches, BOUND};
use super::{
    add, lanes, linear4, mul, neg, pick, splat, st, staged_block, staged_pass, sub, Lanes, Linear4,
    SimdTable, Stage, Staged, C_F, C_FNORM, C_GAP, C_TI, C_TJ, V,
};
use crate::contact::law::{ContactExtra, ContactHistory, ACTIVE, BONDED, ROLL_SLIP, SLIDING};
use crate::lanes::transpose_rows;
use crate::math::D2;
use glam::DVec2;
use std::arch::x86_64::*;

use super::super::schedule::Schedule;

// A disc's centre and radius are three numbers; a contact's shear force is the first two
// numbers of its history, its flags the byte after them; a disc's record starts with its
// velocity (two), spin and mass.
const _: () = assert!(
    std::mem::size_of::<(DVec2, f64)>() == 24 && std::mem::offset_of!((DVec2, f64), 1) == 16
);
const _: () = assert!(
    std::mem::offset_of!(ContactHistory<D2>, fs) == 0
        && std::mem::offset_of!(ContactHistory<D2>, flags) == 16
);
const _: () = assert!(
    std::mem::offset_of!(Kin<D2>, vel) == 0
        && std::mem::offset_of!(Kin<D2>, spin) == 16
        && std::mem::offset_of!(Kin<D2>, mass) == 24
);

/// The pair loop of [`super::super::block_pass`] for the specialised linear law in 2D with
/// the kernel: same results, bit for bit.
pub(crate) fn block_pass<const MAG: bool>(
    v: &Views<D2>,
    t: &SimdTable,
    dt: f64,
    schedule: &mut Schedule,
) -> Watches {
    // SAFETY: `available()` was checked by the caller; the pass gives each task its block.
    staged_pass(v, schedule, |s, base, end| unsafe {
        one_block::<MAG>(s, v, t, dt, base, end)
    })
}

/// Force block base..end through the three phases ([`super::staged_block`]); returns the
/// block's overlap watch and whether the force of each of its touching pairs lies within
/// [`BOUND`].
///
/// # Safety
/// AVX2 must be present; balls base..end and their pairs must belong to the calling task.
#[target_feature(enable = "avx2")]
unsafe fn one_block<const MAG: bool>(
    s: &mut Stage,
    v: &Views<D2>,
    t: &SimdTable,
    dt: f64,
    base: usize,
    end: usize,
) -> (OverlapWatch, bool) {
    let (xr, kin) = (v.xr, v.kin);
    let (hist, extra) = (v.hist.as_mut_ptr(), v.extra.as_mut_ptr());
    staged_block::<D2, MAG>(s, v, base, end, |s| {
        if t.rolling {
            kernel::<MAG, true>(s, xr, kin, hist, extra, t, v.overlap_limit, dt)
        } else {
            kernel::<MAG, false>(s, xr, kin, hist, extra, t, v.overlap_limit, dt)
        }
    })
}

impl Staged for D2 {
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn touching4(xr: &[(DVec2, f64)], i: [u32; 4], j: [u32; 4]) -> i32 {
        let (xi, yi, ri) = centres_unchecked(xr, i);
        let (xj, yj, rj) = centres_unchecked(xr, j);
        let d = V2 {
            x: sub(xj, xi),
            y: sub(yj, yi),
        };
        let rs = add(ri, rj);
        _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d.dot(d), mul(rs, rs)))
    }
    #[inline(always)]
    fn shares(s: &Stage, q: usize) -> (DVec2, f64, f64) {
        let f = DVec2::new(s.get(C_F, q), s.get(C_F + 1, q));
        (f, s.get(C_TI, q), s.get(C_TJ, q))
    }
}

/// Centre coordinates and radii of four discs. Each record (x, y, r) is read as two
/// 16-byte halves that stay inside it, (x, y) and (y, r), so the last disc's read ends at
/// the end of the array.
///
/// # Safety
/// AVX2 must be present; every index must be below `xr.len()`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn centres_unchecked(xr: &[(DVec2, f64)], b: [u32; 4]) -> (V, V, V) {
    let p = |l: usize| xr.as_ptr().add(b[l] as usize) as *const f64;
    let pair = |a: *const f64, c: *const f64| {
        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(a)), _mm_loadu_pd(c))
    };
    // (x0, y0, x2, y2), (x1, y1, x3, y3); (y0, r0, y2, r2), (y1, r1, y3, r3).
    let (a, c) = (pair(p(0), p(2)), pair(p(1), p(3)));
    let (e, g) = (
        pair(p(0).add(1), p(2).add(1)),
        pair(p(1).add(1), p(3).add(1)),
    );
    (
        _mm256_unpacklo_pd(a, c),
        _mm256_unpackhi_pd(a, c),
        _mm256_unpackhi_pd(e, g),
    )
}

/// [`centres_unchecked`] with the bound check.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn centres(xr: &[(DVec2, f64)], b: [u32; 4]) -> (V, V, V) {
    assert!(b.iter().all(|&b| (b as usize) < xr.len()));
    centres_unchecked(xr, b)
}

/// Velocity, spin and mass of four discs, from their 64-byte records.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn kinematics(kin: &[Kin<D2>], b: [usize; 4]) -> (V2, V, V) {
    assert!(b.iter().all(|&b| b < kin.len()));
    let [vx, vy, w, m] = transpose_rows(std::array::from_fn(|l| {
        kin.as_ptr().add(b[l]) as *const f64
    }));
    (V2 { x: vx, y: vy }, w, m)
}

/// Four lanes of 2D vectors.
#[derive(Clone, Copy)]
pub(super) struct V2 {
    x: V,
    y: V,
}

impl Lanes for V2 {
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn zero() -> Self {
        let z = _mm256_setzero_pd();
        V2 { x: z, y: z }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add(self, o: V2) -> V2 {
        V2 {
            x: add(self.x, o.x),
            y: add(self.y, o.y),
        }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn sub(self, o: V2) -> V2 {
        V2 {
            x: sub(self.x, o.x),
            y: sub(self.y, o.y),
        }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn scale(self, s: V) -> V2 {
        V2 {
            x: mul(self.x, s),
            y: mul(self.y, s),
        }
    }
    /// (x·x') + (y·y'), as glam's dot.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn dot(self, o: V2) -> V {
        add(mul(self.x, o.x), mul(self.y, o.y))
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn pick(self, o: V2, m: V) -> V2 {
        V2 {
            x: pick(self.x, o.x, m),
            y: pick(self.y, o.y, m),
        }
    }
}

impl V2 {
    /// `D2::cross_vv(self, o)`: x·y' − y·x'.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn cross(self, o: V2) -> V {
        sub(mul(self.x, o.y), mul(self.y, o.x))
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn neg(self) -> V2 {
        V2 {
            x: neg(self.x),
            y: neg(self.y),
        }
    }
}

/// `D2::cross_av(w, r)`: the velocity (−w·r_y, w·r_x) of a point at `r` on a disc spinning
/// at `w`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn spin_cross(w: V, r: V2) -> V2 {
    V2 {
        x: mul(neg(w), r.y),
        y: mul(w, r.x),
    }
}

/// The staged contacts, four at a time; returns whether every share lies within [`BOUND`].
///
/// # Safety
/// AVX2 must be present; `hist` must point to the pair histories (and with `ROLL`, `extra`
/// to their cold records), of which the staged pairs are not written by another task
/// meanwhile.
#[target_feature(enable = "avx2")]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel<const MAG: bool, const ROLL: bool>(
    s: &mut Stage,
    xr: &[(DVec2, f64)],
    kin: &[Kin<D2>],
    hist: *mut ContactHistory<D2>,
    extra: *mut ContactExtra<D2>,
    t: &SimdTable,
    overlap_limit: f64,
    dt: f64,
) -> bool {
    let mut large = _mm256_setzero_pd();
    let uniform = (t.n == 1).then(|| t.params[0].map(|x| splat(x)));
    for q in (0..s.len).step_by(4) {
        let pv = match uniform {
            Some(u) => u,
            None => {
                let law = |l: usize| {
                    let (_, i, j) = s.kij(q + l);
                    let m = |b: usize| kin[b].material as usize;
                    &t.params[m(i) * t.n + m(j)]
                };
                let (a, b, c, d) = (law(0), law(1), law(2), law(3));
                std::array::from_fn(|m| lanes([a[m], b[m], c[m], d[m]]))
            }
        };
        large = _mm256_or_pd(
            large,
            group::<MAG, ROLL>(s, q, xr, kin, hist, extra, t, &pv, overlap_limit, dt),
        );
    }
    _mm256_movemask_pd(large) == 0
}

/// `linear_force::<D2>` of four contacts, operation for operation: the shear force held
/// turned into the new tangent (`D2::follow_plane`: its length kept, its sign along the
/// tangent kept), then the normal and shear forces. `n`: unit normals; `radii`: the radius
/// of the contact and the length of the deformability method (asked for only with it);
/// `mass`: the contact's mass (only for dashpots by ratio). Returns the law's results
/// ([`Linear4`]).
#[inline]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn law4(
    t: &SimdTable,
    pv: &[V; 6],
    (n, gap, vc): (V2, V, V2),
    (fs0, was_active): (V2, V),
    vdt: V,
    radii: impl FnOnce() -> (V, V),
    mass: impl FnOnce() -> V,
) -> Linear4<V2> {
    let zero = _mm256_setzero_pd();
    let vzero = V2::zero();
    // D2::follow_plane: t = (−n_y, n_x), the held force ±|fs| along it by the sign of fs·t;
    // a zero force is kept as it is.
    let l = _mm256_sqrt_pd(fs0.dot(fs0));
    let tangent = V2 {
        x: neg(n.y),
        y: n.x,
    };
    let along = _mm256_cmp_pd::<_CMP_GE_OQ>(fs0.dot(tangent), zero);
    let followed = tangent.scale(pick(neg(l), l, along));
    let followed = followed.pick(fs0, _mm256_cmp_pd::<_CMP_EQ_OQ>(l, zero));
    let fs_old = vzero.pick(followed, was_active);
    // D2::contact_area(r) = 2r (unit thickness).
    let area = |r: V| mul(splat(2.0), r);
    linear4(
        t,
        pv,
        (n, gap, vc),
        fs_old,
        was_active,
        vdt,
        area,
        radii,
        mass,
    )
}

/// One group of four staged contacts, q..q+4; `pv`: the lanes' law numbers; `ROLL`: with
/// rolling resistance (the moment in the pairs' cold records). Returns the lanes whose
/// force or rolling moment is not within [`BOUND`], NaN included.
#[inline]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn group<const MAG: bool, const ROLL: bool>(
    s: &mut Stage,
    q: usize,
    xr: &[(DVec2, f64)],
    kin: &[Kin<D2>],
    hist: *mut ContactHistory<D2>,
    extra: *mut ContactExtra<D2>,
    t: &SimdTable,
    pv: &[V; 6],
    overlap_limit: f64,
    dt: f64,
) -> V {
    let lanes_of = |v: &[u32]| -> [u32; 4] { v[q..q + 4].try_into().unwrap() };
    let (ui, uj) = (lanes_of(&s.i), lanes_of(&s.j));
    let wide = |u: [u32; 4]| u.map(|x| x as usize);
    let (bi, bj, bk) = (wide(ui), wide(uj), wide(lanes_of(&s.k)));
    let zero = _mm256_setzero_pd();
    let one = splat(1.0);
    let half = splat(0.5);

    // Geometry, as the scalar pair loop (the normal (1, 0) where the centres coincide).
    let (xi, yi, ri) = centres(xr, ui);
    let (xj, yj, rj) = centres(xr, uj);
    let d = V2 {
        x: sub(xj, xi),
        y: sub(yj, yi),
    };
    let dist = _mm256_sqrt_pd(d.dot(d));
    let inv = _mm256_div_pd(one, dist);
    let positive = _mm256_cmp_pd::<_CMP_GT_OQ>(dist, zero);
    let nd = d.scale(inv);
    let n = V2 {
        x: pick(one, nd.x, positive),
        y: pick(zero, nd.y, positive),
    };
    let gap = sub(dist, add(ri, rj));
    let hg = mul(half, gap);
    let ai = n.scale(add(ri, hg));
    let aj = n.scale(neg(add(rj, hg)));
    let (vi, wi, mi) = kinematics(kin, bi);
    let (vj, wj, mj) = kinematics(kin, bj);
    let vc = vj.add(spin_cross(wj, aj)).sub(vi.add(spin_cross(wi, ai)));

    // History: the shear forces held and the flags.
    let h: [*mut ContactHistory<D2>; 4] = std::array::from_fn(|l| hist.add(bk[l]));
    let pair = |a: *const f64, c: *const f64| {
        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(a)), _mm_loadu_pd(c))
    };
    let p = |l: usize| h[l] as *const f64;
    let (a, c) = (pair(p(0), p(2)), pair(p(1), p(3)));
    let fs0 = V2 {
        x: _mm256_unpacklo_pd(a, c),
        y: _mm256_unpackhi_pd(a, c),
    };
    let old_flags: [u8; 4] = std::array::from_fn(|l| (*h[l]).flags);
    let act = |l: usize| {
        if old_flags[l] & ACTIVE != 0 {
            f64::from_bits(u64::MAX)
        } else {
            0.0
        }
    };
    let was_active = lanes([act(0), act(1), act(2), act(3)]);

    let vdt = splat(dt);
    let Linear4 {
        f,
        fs,
        sliding,
        fn_el,
        ks,
        c,
    } = law4(
        t,
        pv,
        (n, gap, vc),
        (fs0, was_active),
        vdt,
        || (_mm256_min_pd(ri, rj), add(ri, rj)),
        || _mm256_div_pd(mul(mi, mj), add(mi, mj)),
    );
    // Rolling resistance (rrlinear), as the composed law forms it for discs: the moment held
    // (zero on a fresh contact; it needs no turn in 2D), the bend increment (ω_j − ω_i) Δt c on
    // the spring k_r = k_s R̄², the limit μ_r R̄ F_n; a lane with k_s = 0 has none. Without it
    // the moment is zero, which the pair loop adds and takes away as well.
    let x = |l: usize| extra.add(bk[l]);
    let (mr, roll_slip) = if ROLL {
        let mr0 = lanes(std::array::from_fn(|l| (*x(l)).mr));
        let mr_old = pick(zero, mr0, was_active);
        let rbar = _mm256_div_pd(mul(ri, rj), add(ri, rj));
        let kr = mul(mul(ks, rbar), rbar);
        let dth = mul(sub(wj, wi), mul(vdt, c));
        let trial = sub(mr_old, mul(dth, kr));
        let lim = mul(mul(pv[5], rbar), fn_el);
        let tn = _mm256_sqrt_pd(mul(trial, trial));
        let slips = _mm256_cmp_pd::<_CMP_GT_OQ>(tn, lim);
        let mr = pick(trial, mul(trial, _mm256_div_pd(lim, tn)), slips);
        let springy = _mm256_cmp_pd::<_CMP_GT_OQ>(ks, zero);
        (pick(zero, mr, springy), _mm256_and_pd(slips, springy))
    } else {
        (zero, zero)
    };
    if ROLL {
        // The new moments into the cold records; a fresh contact's other cold numbers are
        // reset there too, as the composed law does.
        let (mut m4, mut act) = ([0.0; 4], [0.0; 4]);
        _mm256_storeu_pd(m4.as_mut_ptr(), mr);
        _mm256_storeu_pd(act.as_mut_ptr(), was_active);
        for l in 0..4 {
            let r = &mut *x(l);
            if act[l].to_bits() == 0 {
                r.fn_el = 0.0;
                r.fd = DVec2::ZERO;
            }
            r.mr = m4[l];
        }
    }
    // The pair loop's torques about the discs' axes: the lever arms' and the rolling moment
    // (−m on i, +m on j).
    let ti = sub(ai.cross(f.neg()), mr);
    let tj = add(aj.cross(f), mr);
    st(s, C_F, q, f.x);
    st(s, C_F + 1, q, f.y);
    st(s, C_TI, q, ti);
    st(s, C_TJ, q, tj);
    if MAG {
        st(s, C_FNORM, q, _mm256_sqrt_pd(f.dot(f)));
    }
    st(s, C_GAP, q, gap);
    let rr = pick(rj, ri, _mm256_cmp_pd::<_CMP_LE_OQ>(ri, rj));
    let over = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(
        neg(gap),
        mul(splat(overlap_limit), rr),
    ));
    s.group_mut(q).over = over as u8;

    // The new histories: shear force and flags (active, sliding, the bond flag kept). A
    // padding lane repeats the last contact, whose inputs were all read above, so it writes
    // the same numbers to the same history again.
    let (slid, rolled) = (_mm256_movemask_pd(sliding), _mm256_movemask_pd(roll_slip));
    let lo = |x: V| _mm256_castpd256_pd128(x);
    let hi = |x: V| _mm256_extractf128_pd::<1>(x);
    let (e, g) = (
        _mm256_unpacklo_pd(fs.x, fs.y),
        _mm256_unpackhi_pd(fs.x, fs.y),
    );
    _mm_storeu_pd(h[0] as *mut f64, lo(e));
    _mm_storeu_pd(h[1] as *mut f64, lo(g));
    _mm_storeu_pd(h[2] as *mut f64, hi(e));
    _mm_storeu_pd(h[3] as *mut f64, hi(g));
    for l in 0..4 {
        let sl = if slid & (1 << l) != 0 { SLIDING } else { 0 };
        let rs = if rolled & (1 << l) != 0 { ROLL_SLIP } else { 0 };
        (*h[l]).flags = ACTIVE | sl | rs | (old_flags[l] & BONDED);
    }
    // |fx| + |fy| (+ |m|): a NaN or an infinity carries over (the lever arms' torques are
    // bounded with the force).
    let a = |x: V| _mm256_andnot_pd(splat(-0.0), x);
    let size = add(a(f.x), a(f.y));
    let size = if ROLL { add(size, a(mr)) } else { size };
    _mm256_cmp_pd::<_CMP_NLE_UQ>(size, splat(BOUND))
}

#[cfg(test)]
mod tests {
    use super::super::tests::tables;
    use super::super::{available, LinearTable};
    use super::*;
    use crate::forces::linear::linear_force;
    use crate::forces::testkit::Rng;
    use crate::math::{Dim, Vector};

    /// The scalar pair loop's geometry of pair (i, j): radii, unit normal, gap, lever arms.
    fn geometry(xr: &[(DVec2, f64)], i: usize, j: usize) -> (f64, f64, DVec2, f64, DVec2, DVec2) {
        let ((pi, ri), (pj, rj)) = (xr[i], xr[j]);
        let d = pj - pi;
        let dist = d.norm2().sqrt();
        let n = d * (1.0 / dist);
        let gap = dist - (ri + rj);
        (
            ri,
            rj,
            n,
            gap,
            n * (ri + 0.5 * gap),
            n * (-(rj + 0.5 * gap)),
        )
    }

    /// `n` random disc contacts, each between two discs of their own (fresh and active,
    /// sticking and sliding histories, held forces along, against and across the new
    /// tangent, and zero ones; every material pair), staged in order.
    #[allow(clippy::type_complexity)]
    fn random_contacts(
        r: &mut Rng,
        n: usize,
    ) -> (
        Vec<Kin<D2>>,
        Vec<(DVec2, f64)>,
        Vec<ContactHistory<D2>>,
        Stage,
    ) {
        let v2 = |r: &mut Rng| DVec2::new(r.sym(), r.sym());
        let kin: Vec<Kin<D2>> = (0..2 * n)
            .map(|b| {
                let material = if b % 2 == 0 { b / 2 % 2 } else { b / 4 % 2 };
                Kin::new(
                    v2(r) * 0.5,
                    200.0 * r.sym(),
                    1e-3 * (1.0 + r.next()),
                    material as u16,
                )
            })
            .collect();
        let mut xr = vec![(DVec2::ZERO, 0.0); 2 * n];
        let mut hist = Vec::new();
        let mut s = Stage::default();
        s.reset(n);
        for k in 0..n {
            let (i, j) = (2 * k, 2 * k + 1);
            let (ri, rj) = (0.004 + 0.002 * r.next(), 0.004 + 0.002 * r.next());
            // Every seventh contact along x with its force held along the normal: fs·t is
            // then zero, the sign test's edge (`>= 0` keeps it positive).
            let axis = k % 7 == 6;
            let dir = if axis { DVec2::X } else { v2(r) };
            let nrm = dir / dir.length();
            let pi = v2(r) * 0.3;
            xr[i] = (pi, ri);
            xr[j] = (pi + nrm * ((ri + rj) * (1.0 - 0.02 * r.next())), rj);
            let tangent = DVec2::new(-nrm.y, nrm.x);
            let (fs, flags) = match k % 5 {
                _ if axis => (DVec2::new(30.0, 0.0), ACTIVE),
                0 => (DVec2::ZERO, 0),
                1 => (DVec2::ZERO, ACTIVE),
                2 => (tangent * (50.0 * r.sym()), ACTIVE),
                _ => (
                    v2(r) * (50.0 * r.next()),
                    ACTIVE | ((k % 3 == 0) as u8 * SLIDING),
                ),
            };
            hist.push(ContactHistory::<D2> { fs, flags });
            s.put(s.len, k, i, j);
            s.len += 1;
        }
        s.finish();
        (kin, xr, hist, s)
    }

    /// The kernel for discs gives the scalar specialised law's bits (`linear_force::<D2>`
    /// and the pair loop's geometry and torques) over random contacts, for every table of
    /// [`tables`]: forces, torques, |F|, gap, new histories and flags, overlap watch.
    #[test]
    fn kernel_for_discs_is_bit_identical_to_scalar_law() {
        if !available() {
            eprintln!("no AVX2 on this processor: the kernel is not used here, nothing to test");
            return;
        }
        let mut r = Rng(31);
        for table in tables() {
            let lt = LinearTable::new(&table).unwrap();
            let t = SimdTable::new(&lt).expect("one shape");
            let (kin, xr, mut hist, mut s) = random_contacts(&mut r, 207);
            let before = hist.clone();
            let (h, x) = (hist.as_mut_ptr(), std::ptr::null_mut());
            unsafe { kernel::<true, false>(&mut s, &xr, &kin, h, x, &t, 0.01, 1e-5) };
            let (mut slid, mut watched, mut turned) = (0, 0, 0);
            for q in 0..s.len {
                let (k, i, j) = s.kij(q);
                let (a, b) = (&kin[i], &kin[j]);
                let (ri, rj, n, gap, ai, aj) = geometry(&xr, i, j);
                let vc = (b.vel + D2::cross_av(b.spin, aj)) - (a.vel + D2::cross_av(a.spin, ai));
                let spin_n = 0.5 * D2::twist(a.spin + b.spin, n);
                let l = lt.get(a.material as u16, b.material as u16);
                let mass = || a.mass * b.mass / (a.mass + b.mass);
                let mut h = before[k];
                let f = linear_force::<D2>(l, n, gap, ri, rj, vc, spin_n, mass, &mut h, 1e-5);
                slid += (h.flags & SLIDING != 0) as usize;
                watched += s.over(q) as usize;
                turned += (before[k].flags & ACTIVE != 0 && before[k].fs != DVec2::ZERO) as usize;
                let ti = D2::cross_vv(ai, -f) - 0.0;
                let tj = D2::cross_vv(aj, f) + 0.0;
                let bits = |v: DVec2| v.to_array().map(f64::to_bits);
                let got_f = DVec2::new(s.get(C_F, q), s.get(C_F + 1, q));
                assert_eq!(bits(got_f), bits(f), "force, contact {k}");
                assert_eq!(s.get(C_TI, q).to_bits(), ti.to_bits(), "torque on i, {k}");
                assert_eq!(s.get(C_TJ, q).to_bits(), tj.to_bits(), "torque on j, {k}");
                assert_eq!(bits(hist[k].fs), bits(h.fs), "shear force, contact {k}");
                assert_eq!(hist[k].flags, h.flags, "flags, contact {k}");
                assert_eq!(s.over(q), -gap > 0.01 * ri.min(rj), "overlap watch, {k}");
                assert_eq!(s.get(C_FNORM, q).to_bits(), f.norm().to_bits());
                assert_eq!(s.get(C_GAP, q).to_bits(), gap.to_bits());
            }
            // The cases must all occur, or the comparison proves less than it claims.
            assert!(slid > 5 && watched > 5 && watched < s.len && turned > 50);
        }
    }

    /// With rolling resistance the kernel for discs gives the composed law's bits
    /// (`evaluate::<D2>`): force, both torques, shear force, flags (rolling slip included)
    /// and the rolling moment and reset numbers in the cold record, over the random contacts
    /// of [`random_contacts`] with moments held large and small, for every table of
    /// [`tables`] with rolling coefficients.
    #[test]
    fn kernel_for_discs_with_rolling_resistance_is_bit_identical_to_composed_law() {
        use crate::contact::law::{evaluate, PairState};
        if !available() {
            eprintln!("no AVX2 on this processor: the kernel is not used here, nothing to test");
            return;
        }
        let mut r = Rng(37);
        for table in tables() {
            let mut rt = table.clone();
            for (a, b) in [(0, 0), (0, 1), (1, 1)] {
                let m = table.get(a, b).with_rolling(0.03 + 0.02 * (a + b) as f64);
                rt.set(a, b, m);
            }
            let lt = LinearTable::with_rolling(&rt).unwrap();
            let t = SimdTable::new(&lt).expect("one shape");
            assert!(t.rolling);
            let (kin, xr, mut hist, mut s) = random_contacts(&mut r, 207);
            let mut extra: Vec<ContactExtra<D2>> = (0..hist.len())
                .map(|k| ContactExtra {
                    mr: r.sym() * [0.0, 1e-4, 0.05][k % 3],
                    fn_el: 1.0,
                    fd: DVec2::new(r.sym(), r.sym()),
                    ..Default::default()
                })
                .collect();
            let (before, extra_before) = (hist.clone(), extra.clone());
            unsafe {
                let (h, x) = (hist.as_mut_ptr(), extra.as_mut_ptr());
                kernel::<true, true>(&mut s, &xr, &kin, h, x, &t, 0.01, 1e-5)
            };
            let (mut rolled, mut slipped) = (0, 0);
            for q in 0..s.len {
                let (k, i, j) = s.kij(q);
                let (a, b) = (&kin[i], &kin[j]);
                let (ri, rj, n, gap, ai, aj) = geometry(&xr, i, j);
                let ps = PairState::<D2> {
                    n,
                    gap,
                    r1: ri,
                    r2: rj,
                    mass: a.mass * b.mass / (a.mass + b.mass),
                    vc: (b.vel + D2::cross_av(b.spin, aj)) - (a.vel + D2::cross_av(a.spin, ai)),
                    dw: b.spin - a.spin,
                    spin_n: 0.5 * D2::twist(a.spin + b.spin, n),
                };
                let m = rt.get(a.material as u16, b.material as u16);
                let (mut h, mut x) = (before[k], extra_before[k]);
                let out = evaluate(m, &ps, &mut h, &mut x, 1e-5, false);
                rolled += (out.m != 0.0) as usize;
                slipped += (h.flags & ROLL_SLIP != 0) as usize;
                let bits = |v: DVec2| v.to_array().map(f64::to_bits);
                let ti = D2::cross_vv(ai, -out.f) - out.m;
                let tj = D2::cross_vv(aj, out.f) + out.m;
                let got_f = DVec2::new(s.get(C_F, q), s.get(C_F + 1, q));
                assert_eq!(bits(got_f), bits(out.f), "force, contact {k}");
                assert_eq!(s.get(C_TI, q).to_bits(), ti.to_bits(), "torque on i, {k}");
                assert_eq!(s.get(C_TJ, q).to_bits(), tj.to_bits(), "torque on j, {k}");
                assert_eq!(bits(hist[k].fs), bits(h.fs), "shear force, contact {k}");
                assert_eq!(hist[k].flags, h.flags, "flags, contact {k}");
                assert_eq!(extra[k].mr.to_bits(), x.mr.to_bits(), "rolling moment, {k}");
                assert_eq!(extra[k].fn_el.to_bits(), x.fn_el.to_bits(), "fn_el, {k}");
                assert_eq!(bits(extra[k].fd), bits(x.fd), "dashpot force kept, {k}");
            }
            // Both regimes must occur, or the comparison proves less than it claims.
            assert!(
                rolled > 100 && slipped > 5 && slipped < rolled,
                "{rolled} {slipped}"
            );
        }
    }
}
