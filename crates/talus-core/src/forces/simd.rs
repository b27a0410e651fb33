//! The specialised linear law ([`super::linear`]) for spheres, four touching contacts per
//! AVX2 instruction, with or without rolling resistance (`rrlinear`, which the scalar
//! specialised law lacks: with it, the lanes read and write the rolling moment in each
//! pair's cold record, as the composed law does). A block's pair loop runs in three phases:
//!
//! 1. scalar, in pair order: the far-pair test (as in the scalar loop) and, for touching
//!    pairs, the centre offset and indices written to a block-local staging list;
//! 2. this kernel, over the staged contacts four at a time: geometry, shear-force history,
//!    the law, torques and |F|, written to the staging list;
//! 3. scalar, in pair order: the per-ball sums, history, pair state and overlap watch,
//!    exactly as the scalar loop adds them.
//!
//! The kernel performs, lane by lane, the scalar law's IEEE operations in the same order
//! (AVX2 add, sub, mul, div, sqrt, min and max round exactly as their scalar forms, and no
//! operation is fused), and the sums of phase 3 keep the scalar loop's order; so a run gives
//! the same bits with or without it (unit tests below, against the scalar law and, with
//! rolling resistance, the composed law; and the whole-run determinism tests against the
//! composed law). A twist larger than the small-angle series' range takes the
//! scalar sine and cosine for its lane.

use super::schedule::{Pass, Schedule};
use super::{
    block_sums, block_walls, forget_far, share_j, watch_overlap, Kin, OverlapWatch, Views, Watches,
};
use crate::contact::law::{ContactExtra, ContactHistory, ACTIVE, BONDED, ROLL_SLIP, SLIDING};
use crate::contact::model::{DashpotCoefficients, Stiffness};
use crate::detect::force_block;
use crate::detect::{PairForce, STATE_HIST};
use crate::lanes::{store_rows, transpose_rows, SQUEEZE};
use crate::math::{Dim, Vector, D3};
use glam::DVec3;
use std::arch::x86_64::*;

use super::linear::{LinearLaw, LinearTable};

pub(super) mod discs;
pub(super) mod planes;

/// Whether this processor runs the kernel.
pub(crate) fn available() -> bool {
    is_x86_feature_detected!("avx2")
}

/// The material-pair laws as the kernel reads them: one shape for all pairs (the same
/// stiffness form, dashpot form and switches), per-pair numbers.
pub(crate) struct SimdTable {
    n: usize,
    /// Per pair: (kn or E*, ks or κ*, μ, normal and shear dashpot numbers, μ_r).
    params: Vec<[f64; 6]>,
    /// Rolling resistance (`rrlinear`) in every pair: the kernel keeps the rolling moment in
    /// the pair's cold record, as the composed law does.
    rolling: bool,
    deformability: bool,
    ratio: bool,
    no_tension: bool,
    slip_limited: bool,
    activation: bool,
    total_basis: bool,
}

impl SimdTable {
    /// The table, or `None` when the pairs' laws differ in shape (the scalar law serves).
    pub(crate) fn new(t: &LinearTable) -> Option<Self> {
        let laws = t.laws();
        let first = laws.first()?;
        let shape = |l: &LinearLaw| {
            (
                matches!(l.stiffness, Stiffness::Deformability { .. }),
                std::mem::discriminant(&l.dashpot),
                l.no_tension,
                l.slip_limited,
                l.activation,
                l.total_basis,
                l.rolling > 0.0,
            )
        };
        if laws.iter().any(|l| shape(l) != shape(first)) {
            return None;
        }
        let params = laws
            .iter()
            .map(|l| {
                let (a, b) = match l.stiffness {
                    Stiffness::Direct { kn, ks } => (kn, ks),
                    Stiffness::Deformability { emod, kratio } => (emod, kratio),
                };
                let (c, d) = match l.dashpot {
                    DashpotCoefficients::None => (0.0, 0.0),
                    DashpotCoefficients::Ratio { normal, shear }
                    | DashpotCoefficients::Absolute { normal, shear } => (normal, shear),
                };
                [a, b, l.friction, c, d, l.rolling]
            })
            .collect();
        Some(SimdTable {
            n: t.materials(),
            params,
            deformability: matches!(first.stiffness, Stiffness::Deformability { .. }),
            ratio: matches!(first.dashpot, DashpotCoefficients::Ratio { .. }),
            no_tension: first.no_tension,
            slip_limited: first.slip_limited,
            activation: first.activation,
            total_basis: first.total_basis,
            rolling: first.rolling > 0.0,
        })
    }
}

/// Touching contacts staged for the kernel. Their pair and ball indices are three flat lists
/// in pair order (phase 1 appends four lanes at a time, of which it keeps the touching
/// ones); the kernel's outputs are groups of four, each quantity's four lanes side by side,
/// so that phases 2 and 3 stream through one small, contiguous buffer. (One long column per
/// quantity put every column at the same power-of-two stride: a dozen streams fell into the
/// same cache sets and evicted each other.) One stage per thread, which only grows.
#[derive(Default)]
pub(crate) struct Stage {
    len: usize,
    k: Vec<u32>,
    i: Vec<u32>,
    j: Vec<u32>,
    g: Vec<Group>,
}

/// The kernel's outputs for four contacts (see the `C_*` indices), lane by lane.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Group {
    x: [[f64; 4]; NCOL],
    /// Bit l set where lane l's overlap exceeds the watch's limit.
    over: u8,
}

const EMPTY: Group = Group {
    x: [[0.0; 4]; NCOL],
    over: 0,
};

const C_F: usize = 0;
const C_TI: usize = 3;
const C_TJ: usize = 6;
const C_FNORM: usize = 9;
const C_GAP: usize = 10;
const NCOL: usize = 11;

/// Balls whose pairs are staged at once: their groups (about 70 for 64 balls of a dense
/// packing, 25 KB) stay in the level-1 and level-2 caches between the three phases.
const STAGE_BALLS: usize = 64;

// The kernel loads a ball's centre and radius as one row of four numbers, and a contact's
// shear force as the first three numbers of its history.
const _: () = assert!(
    std::mem::size_of::<(DVec3, f64)>() == 32 && std::mem::offset_of!((DVec3, f64), 1) == 24
);
const _: () = assert!(
    std::mem::offset_of!(ContactHistory<D3>, fs) == 0
        && std::mem::offset_of!(ContactHistory<D3>, flags) == 24
        && std::mem::size_of::<ContactHistory<D3>>() == 32
);
// (x86-64 is little-endian: the kernel writes a history's flags as the low byte of a 64-bit
// lane, which is the byte at offset 24.)

thread_local! {
    static STAGE: std::cell::RefCell<Stage> = std::cell::RefCell::new(Stage::default());
}

impl Stage {
    /// Empty, with room for `n` contacts, the padding and phase 1's four-lane stores.
    fn reset(&mut self, n: usize) {
        let want = n.div_ceil(4) + 1;
        if want > self.g.len() {
            let groups = want.next_power_of_two();
            self.g.resize(groups, EMPTY);
            for v in [&mut self.k, &mut self.i, &mut self.j] {
                v.resize(4 * groups, 0);
            }
        }
        self.len = 0;
    }
    /// Contact q's group. Every q below the padded length is in bounds: [`Stage::reset`]
    /// made room, and the staging (`put`, phase 1's stores, `finish`) checks that it stays
    /// within it, so that the readers need not check each access.
    #[inline(always)]
    fn group(&self, q: usize) -> &Group {
        debug_assert!(q / 4 < self.g.len() && q < self.len.next_multiple_of(4));
        // SAFETY: in bounds (see above).
        unsafe { self.g.get_unchecked(q / 4) }
    }
    #[inline(always)]
    fn group_mut(&mut self, q: usize) -> &mut Group {
        debug_assert!(q / 4 < self.g.len() && q < self.len.next_multiple_of(4));
        // SAFETY: in bounds (see `group`).
        unsafe { self.g.get_unchecked_mut(q / 4) }
    }
    /// Pair, first ball and second ball of contact q (below the padded length).
    #[inline(always)]
    fn kij(&self, q: usize) -> (usize, usize, usize) {
        debug_assert!(q < self.len.next_multiple_of(4));
        // SAFETY: in bounds (see `group`; the three lists are as long as 4 × the groups).
        unsafe {
            (
                *self.k.get_unchecked(q) as usize,
                *self.i.get_unchecked(q) as usize,
                *self.j.get_unchecked(q) as usize,
            )
        }
    }
    #[inline(always)]
    fn get(&self, c: usize, q: usize) -> f64 {
        self.group(q).x[c][q % 4]
    }
    #[inline(always)]
    fn over(&self, q: usize) -> bool {
        self.group(q).over & (1 << (q % 4)) != 0
    }
    #[inline(always)]
    fn vec3(&self, c: usize, q: usize) -> DVec3 {
        let x = &self.group(q).x;
        let l = q % 4;
        DVec3::new(x[c][l], x[c + 1][l], x[c + 2][l])
    }
    /// Write contact q (the caller counts it by raising its count past it, or overwrites it
    /// with the next). Room: see [`Stage::reset`].
    #[inline(always)]
    fn put(&mut self, q: usize, k: usize, i: usize, j: usize) {
        assert!(q < self.k.len());
        // SAFETY: in bounds (asserted; the three lists have one length).
        unsafe {
            *self.k.get_unchecked_mut(q) = k as u32;
            *self.i.get_unchecked_mut(q) = i as u32;
            *self.j.get_unchecked_mut(q) = j as u32;
        }
    }
    /// Pad the contacts to whole groups of four with copies of the last one.
    fn finish(&mut self) {
        let n = self.len;
        // What the readers rely on (see `group`).
        assert!(n.div_ceil(4) <= self.g.len() && n.next_multiple_of(4) <= self.k.len());
        if n == 0 {
            return;
        }
        for q in n..n.next_multiple_of(4) {
            for v in [&mut self.k, &mut self.i, &mut self.j] {
                v[q] = v[n - 1];
            }
        }
    }
}

/// The pair loop of [`super::block_pass`] for the specialised linear law in 3D with the
/// kernel. Same results, bit for bit; the pass's findings as [`Watches`] (this kernel
/// measures whether every touching pair's force lies within [`super::BOUND`]).
pub(crate) fn block_pass<const MAG: bool>(
    v: &Views<D3>,
    t: &SimdTable,
    dt: f64,
    schedule: &mut Schedule,
) -> Watches {
    // SAFETY: `available()` was checked by the caller; the pass gives each task its block.
    staged_pass(v, schedule, |s, base, end| unsafe {
        one_block::<MAG>(s, v, t, dt, base, end)
    })
}

/// The force blocks of a kernel's pair loop, each through `block` (its three phases, with
/// the thread's stage) and then the wall pass of its balls; the blocks' findings joined in
/// block order.
pub(super) fn staged_pass<D: Dim>(
    v: &Views<D>,
    schedule: &mut Schedule,
    block: impl Fn(&mut Stage, usize, usize) -> (OverlapWatch, bool) + Sync,
) -> Watches {
    let nb = v.xr.len();
    let size = force_block(nb);
    let blocks = schedule.run(nb.div_ceil(size), Pass::Pairs, |blk| {
        STAGE.with(|s| {
            let s = &mut *s.borrow_mut();
            let (base, end) = (blk * size, ((blk + 1) * size).min(nb));
            // Balls base..end (and their pairs) belong to this task alone.
            let (watch, bounded) = block(s, base, end);
            // SAFETY: as above.
            let (wall_watch, walls_bounded) = unsafe { block_walls(v, base, end) };
            Watches {
                watch,
                bounded,
                wall_watch,
                walls_bounded,
            }
        })
    });
    blocks.into_iter().fold(Watches::default(), Watches::join)
}

/// Force block base..end through the three phases (all compiled for AVX2); returns the
/// block's overlap watch and whether the force of each of its touching pairs lies within
/// [`super::BOUND`].
///
/// # Safety
/// AVX2 must be present; balls base..end and their pairs must belong to the calling task.
#[target_feature(enable = "avx2")]
unsafe fn one_block<const MAG: bool>(
    s: &mut Stage,
    v: &Views<D3>,
    t: &SimdTable,
    dt: f64,
    base: usize,
    end: usize,
) -> (OverlapWatch, bool) {
    let (xr, kin) = (v.xr, v.kin);
    let (hist, extra) = (v.hist.as_mut_ptr(), v.extra.as_mut_ptr());
    staged_block::<D3, MAG>(s, v, base, end, |s| {
        if t.rolling {
            kernel::<MAG, true>(s, xr, kin, hist, extra, t, v.overlap_limit, dt)
        } else {
            kernel::<MAG, false>(s, xr, kin, hist, extra, t, v.overlap_limit, dt)
        }
    })
}

/// The three phases of a kernel over force block base..end, in either dimension: phase 1
/// ([`stage_pairs`]), phase 2 (`kernel`, which returns whether every share it wrote lies
/// within [`super::BOUND`]; the staged pair indices are this block's, so their histories
/// are read by this task alone) and phase 3, the sums in pair order. Returns the block's
/// overlap watch and whether every share lay within the bound.
///
/// # Safety
/// AVX2 must be present; balls base..end and their pairs must belong to the calling task.
/// (Always inlined, into the callers' AVX2 builds.)
#[inline(always)]
pub(super) unsafe fn staged_block<D: Staged, const MAG: bool>(
    s: &mut Stage,
    v: &Views<D>,
    base: usize,
    end: usize,
    mut kernel: impl FnMut(&mut Stage) -> bool,
) -> (OverlapWatch, bool) {
    let (xr, start) = (v.xr, v.start);
    let (fb, mb, gb) = block_sums::<D, MAG>(v, base, end);
    let mut watch = OverlapWatch::default();
    let mut bounded = true;
    // The block's balls a few dozen at a time, each run through the three phases
    // while its staged contacts are in cache. Pair order is kept: the runs follow
    // each other, and so do the pairs within one.
    for lo in (base..end).step_by(STAGE_BALLS) {
        let hi = (lo + STAGE_BALLS).min(end);
        s.reset((start[hi] - start[lo]) as usize);
        // Phase 1: far pairs, and the touching ones staged.
        let staged = stage_pairs(s, v, start[lo] as usize, start[hi] as usize);
        s.len = staged;
        s.finish();
        // Phase 2: the law, four contacts at a time.
        bounded &= kernel(s);
        // Phase 3: sums in pair order. Ball i's sum takes its pairs' shares in
        // pair order after the shares from earlier balls' pairs, as in the scalar
        // loop (which holds it in a register).
        for q in 0..s.len {
            let (k, i, j) = s.kij(q);
            let (f, ti, tj) = D::shares(s, q);
            fb[i - base] -= f;
            mb[i - base] += ti;
            let fnorm = if MAG { s.get(C_FNORM, q) } else { 0.0 };
            if MAG {
                gb[i - base] += fnorm;
            }
            // The kernel wrote the pair's history, which is active, so not fresh.
            let sums = (&mut *fb, &mut *mb, &mut *gb);
            let share = PairForce { f, tj };
            share_j::<D, MAG>(v, k, j, base..end, sums, share, fnorm, STATE_HIST);
            if s.over(q) {
                let gap = s.get(C_GAP, q);
                watch_overlap(&mut watch, gap, (i, xr[i].1), (j, xr[j].1));
            }
        }
    }
    (watch, bounded)
}

/// Phase 1 over pairs k0..k1: the touching pairs appended to the stage in pair order, and
/// the history of each pair that has just opened forgotten; returns the number staged.
/// Four pairs at a time: their centre distances, the touching lanes moved to the front of
/// each index vector and stored whole (the next store overwrites the rest), so that no
/// branch depends on the gap, whose outcome is unpredictable in a dense packing. The test
/// is the scalar loop's, `d·d < (ri + rj)²`, with its operations in its order.
///
/// # Safety
/// AVX2 must be present; the state bytes, slots and histories of pairs k0..k1 must belong
/// to the calling task.
#[target_feature(enable = "avx2")]
unsafe fn stage_pairs<D: Staged>(s: &mut Stage, v: &Views<D>, k0: usize, k1: usize) -> usize {
    let (ci, cj) = (v.ci, v.cj);
    assert!(k0 <= k1 && k1 <= ci.len() && k1 <= cj.len());
    assert!(s.k.len() >= k1 - k0 + 4);
    let state = v.state.as_mut_ptr();
    let lane = _mm_setr_epi32(0, 1, 2, 3);
    let mut staged = 0;
    let mut k = k0;
    while k + 4 <= k1 {
        let iv = _mm_loadu_si128(ci.as_ptr().add(k) as *const __m128i);
        let jv = _mm_loadu_si128(cj.as_ptr().add(k) as *const __m128i);
        // One bound check for the eight indices: the largest of them.
        let top = _mm_max_epu32(iv, jv);
        let top = _mm_max_epu32(top, _mm_shuffle_epi32::<0x4E>(top));
        let top = _mm_max_epu32(top, _mm_shuffle_epi32::<0xB1>(top));
        assert!((_mm_cvtsi128_si32(top) as u32 as usize) < v.xr.len());
        let lane_of = |x: &[u32], l: usize| *x.get_unchecked(k + l);
        let touch = D::touching4(
            v.xr,
            std::array::from_fn(|l| lane_of(ci, l)),
            std::array::from_fn(|l| lane_of(cj, l)),
        );
        let keep = _mm_loadu_si128(SQUEEZE[touch as usize].as_ptr() as *const __m128i);
        let squeeze = |x: __m128i| _mm_castps_si128(_mm_permutevar_ps(_mm_castsi128_ps(x), keep));
        let kv = _mm_add_epi32(_mm_set1_epi32(k as i32), lane);
        _mm_storeu_si128(s.k.as_mut_ptr().add(staged) as *mut __m128i, squeeze(kv));
        _mm_storeu_si128(s.i.as_mut_ptr().add(staged) as *mut __m128i, squeeze(iv));
        _mm_storeu_si128(s.j.as_mut_ptr().add(staged) as *mut __m128i, squeeze(jv));
        staged += touch.count_ones() as usize;
        // The kernel will read these pairs' histories (for the touching ones) and their
        // second balls' records: ask for them now, while the gap tests run.
        let hist = v.hist.as_mut_ptr();
        _mm_prefetch::<_MM_HINT_T0>(hist.add(k) as *const i8);
        _mm_prefetch::<_MM_HINT_T0>(hist.add(k + 2) as *const i8);
        // And their slot numbers, which phase 3 reads for the pairs reaching into a later
        // block (a miss there stalled phase 3's slot write).
        _mm_prefetch::<_MM_HINT_T0>(v.xslot.as_ptr().add(k) as *const i8);
        for l in 0..4 {
            _mm_prefetch::<_MM_HINT_T0>(
                v.kin.as_ptr().add(*cj.get_unchecked(k + l) as usize) as *const i8
            );
        }
        // Lanes whose state byte is set (a history or a slot to clear) but that do not touch.
        let st4 = (state.add(k) as *const u32).read_unaligned();
        let zero_bytes = _mm_movemask_epi8(_mm_cmpeq_epi8(
            _mm_cvtsi32_si128(st4 as i32),
            _mm_setzero_si128(),
        ));
        let opened = !zero_bytes & !touch & 0xF;
        if opened != 0 {
            for l in 0..4 {
                if opened & (1 << l) != 0 {
                    forget_far(v, k + l, &mut *state.add(k + l));
                }
            }
        }
        k += 4;
    }
    // The last few pairs one at a time, without a branch on the gap either.
    for k in k..k1 {
        let (i, j) = (ci[k] as usize, cj[k] as usize);
        let (pi, ri) = v.xr[i];
        let (pj, rj) = v.xr[j];
        let d = pj - pi;
        let rs = ri + rj;
        s.put(staged, k, i, j);
        let touching = d.norm2() < rs * rs;
        staged += touching as usize;
        let st = &mut *state.add(k);
        let opened = *st & ((!touching) as u8).wrapping_neg();
        if std::hint::black_box(opened) != 0 {
            forget_far(v, k, st);
        }
    }
    staged
}

/// What phase 1 needs of a dimension: the touching test of four pairs in lanes.
pub(super) trait Staged: Dim {
    /// Bit l set where pair (i[l], j[l]) touches: the scalar loop's `d·d < (ri + rj)²`, its
    /// operations in its order.
    ///
    /// # Safety
    /// AVX2 must be present; every index must be below `xr.len()`.
    unsafe fn touching4(xr: &[(Self::Vector, f64)], i: [u32; 4], j: [u32; 4]) -> i32;
    /// Staged contact q's force on the second ball and torques on the first and second,
    /// as phase 2 wrote them.
    fn shares(s: &Stage, q: usize) -> (Self::Vector, Self::Ang, Self::Ang);
}

impl Staged for D3 {
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn touching4(xr: &[(DVec3, f64)], i: [u32; 4], j: [u32; 4]) -> i32 {
        let [xi, yi, zi, ri] = centres_unchecked(xr, i);
        let [xj, yj, zj, rj] = centres_unchecked(xr, j);
        let d = V3 {
            x: sub(xj, xi),
            y: sub(yj, yi),
            z: sub(zj, zi),
        };
        let rs = add(ri, rj);
        _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d.dot(d), mul(rs, rs)))
    }
    #[inline(always)]
    fn shares(s: &Stage, q: usize) -> (DVec3, DVec3, DVec3) {
        (s.vec3(C_F, q), s.vec3(C_TI, q), s.vec3(C_TJ, q))
    }
}

/// Centre coordinates and radii of four balls: their rows (x, y, z, r) turned into columns.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn centres(xr: &[(DVec3, f64)], b: [u32; 4]) -> [V; 4] {
    assert!(b.iter().all(|&b| (b as usize) < xr.len()));
    centres_unchecked(xr, b)
}

/// [`centres`] without the bound check.
///
/// # Safety
/// Every index must be below `xr.len()`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn centres_unchecked(xr: &[(DVec3, f64)], b: [u32; 4]) -> [V; 4] {
    transpose_rows(std::array::from_fn(|l| {
        xr.as_ptr().add(b[l] as usize) as *const f64
    }))
}

type V = __m256d;

#[inline]
#[target_feature(enable = "avx2")]
unsafe fn st(s: &mut Stage, c: usize, q: usize, x: V) {
    debug_assert!(q.is_multiple_of(4));
    _mm256_store_pd(s.group_mut(q).x[c].as_mut_ptr(), x)
}

#[inline]
#[target_feature(enable = "avx2")]
unsafe fn splat(x: f64) -> V {
    _mm256_set1_pd(x)
}

/// Four lanes from four scalars, lane 0 first.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn lanes(a: [f64; 4]) -> V {
    _mm256_loadu_pd(a.as_ptr())
}

#[derive(Clone, Copy)]
struct V3 {
    x: V,
    y: V,
    z: V,
}

#[inline]
#[target_feature(enable = "avx2")]
unsafe fn add(a: V, b: V) -> V {
    _mm256_add_pd(a, b)
}
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn sub(a: V, b: V) -> V {
    _mm256_sub_pd(a, b)
}
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn mul(a: V, b: V) -> V {
    _mm256_mul_pd(a, b)
}
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn neg(a: V) -> V {
    _mm256_xor_pd(a, _mm256_set1_pd(-0.0))
}
/// Lanes of `b` where `m` is set, of `a` elsewhere.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn pick(a: V, b: V, m: V) -> V {
    _mm256_blendv_pd(a, b, m)
}

impl V3 {
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add(self, o: V3) -> V3 {
        V3 {
            x: add(self.x, o.x),
            y: add(self.y, o.y),
            z: add(self.z, o.z),
        }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn sub(self, o: V3) -> V3 {
        V3 {
            x: sub(self.x, o.x),
            y: sub(self.y, o.y),
            z: sub(self.z, o.z),
        }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn scale(self, s: V) -> V3 {
        V3 {
            x: mul(self.x, s),
            y: mul(self.y, s),
            z: mul(self.z, s),
        }
    }
    /// (x·x') + (y·y') + (z·z'), left to right, as glam's dot.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn dot(self, o: V3) -> V {
        add(add(mul(self.x, o.x), mul(self.y, o.y)), mul(self.z, o.z))
    }
    /// glam's cross, operand for operand.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn cross(self, o: V3) -> V3 {
        V3 {
            x: sub(mul(self.y, o.z), mul(o.y, self.z)),
            y: sub(mul(self.z, o.x), mul(o.z, self.x)),
            z: sub(mul(self.x, o.y), mul(o.x, self.y)),
        }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn pick(self, o: V3, m: V) -> V3 {
        V3 {
            x: pick(self.x, o.x, m),
            y: pick(self.y, o.y, m),
            z: pick(self.z, o.z, m),
        }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn neg(self) -> V3 {
        V3 {
            x: neg(self.x),
            y: neg(self.y),
            z: neg(self.z),
        }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn store(self, s: &mut Stage, c: usize, q: usize) {
        st(s, c, q, self.x);
        st(s, c + 1, q, self.y);
        st(s, c + 2, q, self.z);
    }
}

/// Velocity, spin and mass of four balls, from their 64-byte records.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn kinematics(kin: &[Kin<D3>], b: [usize; 4]) -> (V3, V3, V) {
    let p = |l: usize| kin.as_ptr().add(b[l]) as *const f64;
    // A record is vel (3), spin (3), mass, material word: rows of 4 at offsets 0 and 4.
    let [vx, vy, vz, wx] = transpose_rows(std::array::from_fn(p));
    let [wy, wz, m, _] = transpose_rows(std::array::from_fn(|l| p(l).add(4)));
    (
        V3 {
            x: vx,
            y: vy,
            z: vz,
        },
        V3 {
            x: wx,
            y: wy,
            z: wz,
        },
        m,
    )
}

/// The staged contacts, four at a time; `MAG`: also their force magnitudes (for Σ|F|).
///
/// # Safety
/// AVX2 must be present; `hist` must point to the pair histories, of which the staged pairs
/// are not written by another task meanwhile.
#[target_feature(enable = "avx2")]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel<const MAG: bool, const ROLL: bool>(
    s: &mut Stage,
    xr: &[(DVec3, f64)],
    kin: &[Kin<D3>],
    hist: *mut ContactHistory<D3>,
    extra: *mut ContactExtra<D3>,
    t: &SimdTable,
    overlap_limit: f64,
    dt: f64,
) -> bool {
    let mut large = _mm256_setzero_pd();
    let uniform = if t.n == 1 {
        Some(t.params[0].map(|x| splat(x)))
    } else {
        None
    };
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

/// What the law of four contacts reads of their geometry and history: the unit normal, the
/// gap, the relative velocity at the contact, the spin about the normal, the shear force
/// held and whether it was active.
#[derive(Clone, Copy)]
struct Contact4 {
    n: V3,
    gap: V,
    vc: V3,
    spin_n: V,
    fs0: V3,
    was_active: V,
    /// With rolling resistance: the rolling moment held and the relative spin ω_j − ω_i.
    mr0: V3,
    dw: V3,
}

/// The specialised linear law (`linear_force`, operation for operation) of four contacts
/// with the law numbers `pv`: the shear force held turned with the contact plane
/// (`D3::follow_plane`), then the normal and shear forces, and with the table's rolling
/// resistance the rolling moment as the composed law forms it. `radii` gives the radius of
/// the contact area and the length of the deformability method (only asked for with it),
/// `mass` the contact's mass for dashpots by ratio (likewise). Returns the force on the
/// second body, the new shear force, the sliding lanes, the rolling moment (zero without
/// rolling resistance) and the lanes whose rolling spring slid.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn law4<const ROLL: bool>(
    t: &SimdTable,
    pv: &[V; 6],
    c: Contact4,
    vdt: V,
    r12: (V, V),
    radii: impl FnOnce() -> (V, V),
    mass: impl FnOnce() -> V,
) -> (V3, V3, V, V3, V) {
    let Contact4 {
        n,
        gap,
        vc,
        spin_n,
        fs0,
        was_active,
        mr0,
        dw,
    } = c;
    let zero = _mm256_setzero_pd();
    let one = splat(1.0);
    let half = splat(0.5);
    let twist = mul(spin_n, vdt);
    let a2 = mul(twist, twist);
    let mut cos = sub(one, mul(half, a2));
    let mut sin = mul(twist, sub(one, _mm256_div_pd(a2, splat(6.0))));
    let abs = _mm256_andnot_pd(splat(-0.0), twist);
    let small = _mm256_cmp_pd::<_CMP_LT_OQ>(abs, splat(1e-3));
    if _mm256_movemask_pd(small) != 0b1111 {
        let mut tw = [0.0; 4];
        let (mut c, mut sn) = ([0.0; 4], [0.0; 4]);
        _mm256_storeu_pd(tw.as_mut_ptr(), twist);
        _mm256_storeu_pd(c.as_mut_ptr(), cos);
        _mm256_storeu_pd(sn.as_mut_ptr(), sin);
        for l in 0..4 {
            // The scalar law's test, NaN included: outside `abs < 1e-3`.
            if tw[l].abs().partial_cmp(&1e-3) != Some(std::cmp::Ordering::Less) {
                (sn[l], c[l]) = tw[l].sin_cos();
            }
        }
        cos = lanes(c);
        sin = lanes(sn);
    }
    let untwisted = _mm256_cmp_pd::<_CMP_EQ_OQ>(twist, zero);
    let vzero = V3 {
        x: zero,
        y: zero,
        z: zero,
    };
    // D3::follow_plane of a held vector v0: projected into the new plane, its length
    // restored to first order, turned by the twist; kept as it is where it is zero.
    let follow = |v0: V3| {
        let l2 = v0.dot(v0);
        let vn0 = v0.dot(n);
        let grow = add(one, _mm256_div_pd(mul(mul(half, vn0), vn0), l2));
        let p = v0.sub(n.scale(vn0)).scale(grow);
        let turned = p.scale(cos).add(n.cross(p).scale(sin));
        let followed = turned.pick(p, untwisted);
        let empty = _mm256_cmp_pd::<_CMP_EQ_OQ>(l2, zero);
        followed.pick(v0, empty)
    };
    let fs_old = vzero.pick(follow(fs0), was_active);
    let area = |r: V| mul(mul(splat(std::f64::consts::PI), r), r);
    let Linear4 {
        f,
        fs,
        sliding,
        fn_el,
        ks,
        c,
    } = linear4(
        t,
        pv,
        (n, gap, vc),
        fs_old,
        was_active,
        vdt,
        area,
        radii,
        mass,
    );
    if !ROLL {
        return (f, fs, sliding, vzero, zero);
    }
    // Rolling resistance (rrlinear), as the composed law: the moment held turned with the
    // plane (zero on a fresh contact), the bend increment on the spring k_r = k_s R̄², then
    // the limit μ_r R̄ F_n; a lane with k_s = 0 has none.
    let (r1, r2) = r12;
    let mr_old = vzero.pick(follow(mr0), was_active);
    let rbar = _mm256_div_pd(mul(r1, r2), add(r1, r2));
    let kr = mul(mul(ks, rbar), rbar);
    let bend = dw.sub(n.scale(dw.dot(n)));
    let dth = bend.scale(mul(vdt, c));
    let trial = mr_old.sub(dth.scale(kr));
    let lim = mul(mul(pv[5], rbar), fn_el);
    let tn = _mm256_sqrt_pd(trial.dot(trial));
    let slips = _mm256_cmp_pd::<_CMP_GT_OQ>(tn, lim);
    let mr = trial.pick(trial.scale(_mm256_div_pd(lim, tn)), slips);
    let springy = _mm256_cmp_pd::<_CMP_GT_OQ>(ks, zero);
    (
        f,
        fs,
        sliding,
        vzero.pick(mr, springy),
        _mm256_and_pd(slips, springy),
    )
}

/// Four lanes of a vector of the kernel's dimension ([`V3`], [`discs::V2`]): what the linear
/// law does with them.
pub(super) trait Lanes: Copy {
    /// The zero vector in every lane.
    unsafe fn zero() -> Self;
    unsafe fn add(self, o: Self) -> Self;
    unsafe fn sub(self, o: Self) -> Self;
    unsafe fn scale(self, s: V) -> Self;
    /// The components' products summed left to right, as glam's dot.
    unsafe fn dot(self, o: Self) -> V;
    /// Lanes of `o` where `m` is set, of `self` elsewhere.
    unsafe fn pick(self, o: Self, m: V) -> Self;
}

impl Lanes for V3 {
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn zero() -> Self {
        let z = _mm256_setzero_pd();
        V3 { x: z, y: z, z }
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add(self, o: Self) -> Self {
        V3::add(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn sub(self, o: Self) -> Self {
        V3::sub(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn scale(self, s: V) -> Self {
        V3::scale(self, s)
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn dot(self, o: Self) -> V {
        V3::dot(self, o)
    }
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn pick(self, o: Self, m: V) -> Self {
        V3::pick(self, o, m)
    }
}

/// What [`linear4`] gives: the force on the second body, the new shear force, the sliding
/// lanes, and for rolling resistance the elastic normal force, the shear stiffness and the
/// activation factor.
pub(super) struct Linear4<L> {
    pub f: L,
    pub fs: L,
    pub sliding: V,
    pub fn_el: V,
    pub ks: V,
    pub c: V,
}

/// `linear_force` of four contacts after the held shear force has followed the contact
/// plane (`fs_old`, zero on fresh lanes), operation for operation, in either dimension:
/// normal (`n`, `gap`, relative velocity `vc`) and shear springs, dashpots, the Coulomb cap.
/// `area` gives the deformability method's contact area of a radius (`D::contact_area`),
/// `radii` its radius and length, `mass` the contact's mass (each asked for only where the
/// table's shape needs it).
#[inline]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn linear4<L: Lanes>(
    t: &SimdTable,
    pv: &[V; 6],
    (n, gap, vc): (L, V, L),
    fs_old: L,
    was_active: V,
    vdt: V,
    area: impl FnOnce(V) -> V,
    radii: impl FnOnce() -> (V, V),
    mass: impl FnOnce() -> V,
) -> Linear4<L> {
    let zero = _mm256_setzero_pd();
    let one = splat(1.0);
    let vzero = L::zero();
    let param = |c: usize| pv[c];
    let overlap = neg(gap);
    let vn = vc.dot(n);
    let ddn = mul(neg(vn), vdt);
    let vt = vc.sub(n.scale(vn));
    let dds = vt.scale(vdt);
    let c = if t.activation {
        let fresh_approach = _mm256_andnot_pd(was_active, _mm256_cmp_pd::<_CMP_GT_OQ>(ddn, zero));
        pick(
            one,
            _mm256_min_pd(_mm256_div_pd(overlap, ddn), one),
            fresh_approach,
        )
    } else {
        one
    };
    let (kn, ks) = if t.deformability {
        let (emod, kratio) = (param(0), param(1));
        let (r, l) = radii();
        let kn = _mm256_div_pd(mul(area(r), emod), l);
        (kn, _mm256_div_pd(kn, kratio))
    } else {
        (param(0), param(1))
    };
    let fn_el = _mm256_max_pd(mul(kn, overlap), zero);
    let fs_trial = fs_old.sub(dds.scale(mul(ks, c)));
    let (cn, cs) = if t.ratio {
        let m = mass();
        (
            mul(mul(splat(2.0), param(3)), _mm256_sqrt_pd(mul(m, kn))),
            mul(mul(splat(2.0), param(4)), _mm256_sqrt_pd(mul(m, ks))),
        )
    } else {
        (param(3), param(4))
    };
    let mut fdn = mul(neg(cn), vn);
    if t.no_tension {
        let pulls = _mm256_cmp_pd::<_CMP_LT_OQ>(add(fn_el, fdn), zero);
        fdn = pick(fdn, neg(fn_el), pulls);
    }
    let damped = _mm256_cmp_pd::<_CMP_GT_OQ>(cs, zero);
    let mut fds = vzero.pick(vt.scale(neg(cs)), damped);
    let fn_lim = if t.total_basis {
        add(fn_el, fdn)
    } else {
        fn_el
    };
    let fs_max = mul(param(2), _mm256_max_pd(fn_lim, zero));
    let t2 = fs_trial.dot(fs_trial);
    let sliding = _mm256_cmp_pd::<_CMP_GT_OQ>(t2, mul(fs_max, fs_max));
    let shrink = _mm256_and_pd(sliding, _mm256_cmp_pd::<_CMP_GT_OQ>(t2, zero));
    let capped = fs_trial.scale(_mm256_div_pd(fs_max, _mm256_sqrt_pd(t2)));
    let fs = fs_trial.pick(capped, shrink);
    if t.slip_limited {
        fds = fds.pick(vzero, sliding);
    }
    let f = n.scale(add(fn_el, fdn)).add(fs).add(fds);
    Linear4 {
        f,
        fs,
        sliding,
        fn_el,
        ks,
        c,
    }
}

/// The histories of four contacts: the shear forces held, the flags, and the lanes that
/// were active. Each record is read as a row of four by plain loads (a masked one costs
/// several on AMD Zen 3): the shear force, then the flags' word, which the row's use ignores.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn held4(h: [*mut ContactHistory<D3>; 4]) -> (V3, [u8; 4], V) {
    let [x, y, z, _] = transpose_rows(h.map(|h| h as *const f64));
    let flags: [u8; 4] = std::array::from_fn(|l| (*h[l]).flags);
    let act = |l: usize| {
        if flags[l] & ACTIVE != 0 {
            f64::from_bits(u64::MAX)
        } else {
            0.0
        }
    };
    (
        V3 { x, y, z },
        flags,
        lanes([act(0), act(1), act(2), act(3)]),
    )
}

/// Write four new histories (shear force `fs`, active, sliding where `sliding`, the bond
/// flag of `old_flags` kept), each record whole by two plain stores of 16 bytes: the shear
/// force, then the flags in the low byte of the fourth number (little-endian) and zeros in
/// the record's padding. Lanes may repeat a record whose inputs were all read: it is written
/// the same numbers again.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn store4(
    h: [*mut ContactHistory<D3>; 4],
    fs: V3,
    sliding: V,
    roll_slip: V,
    old_flags: [u8; 4],
) {
    let kept = |l: usize| (ACTIVE | (old_flags[l] & BONDED)) as i64;
    let bit = |m: V, b: u8| _mm256_and_si256(_mm256_castpd_si256(m), _mm256_set1_epi64x(b as i64));
    let flags = _mm256_or_si256(
        _mm256_setr_epi64x(kept(0), kept(1), kept(2), kept(3)),
        _mm256_or_si256(bit(sliding, SLIDING), bit(roll_slip, ROLL_SLIP)),
    );
    store_rows(
        [fs.x, fs.y, fs.z, _mm256_castsi256_pd(flags)],
        h.map(|h| h as *mut f64),
    );
}

/// One group of four staged contacts, q..q+4; `pv`: the lanes' law numbers. Returns the
/// lanes whose shares (force, both torques) are not all within [`super::BOUND`], NaN
/// included.
#[inline]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn group<const MAG: bool, const ROLL: bool>(
    s: &mut Stage,
    q: usize,
    xr: &[(DVec3, f64)],
    kin: &[Kin<D3>],
    hist: *mut ContactHistory<D3>,
    extra: *mut ContactExtra<D3>,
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
    let vdt = splat(dt);

    // Geometry, as the scalar pair loop.
    let [xi, yi, zi, ri] = centres(xr, ui);
    let [xj, yj, zj, rj] = centres(xr, uj);
    let d = V3 {
        x: sub(xj, xi),
        y: sub(yj, yi),
        z: sub(zj, zi),
    };
    let d2 = d.dot(d);
    let dist = _mm256_sqrt_pd(d2);
    let inv = _mm256_div_pd(one, dist);
    let positive = _mm256_cmp_pd::<_CMP_GT_OQ>(dist, zero);
    let nd = d.scale(inv);
    let n = V3 {
        x: pick(one, nd.x, positive),
        y: pick(zero, nd.y, positive),
        z: pick(zero, nd.z, positive),
    };
    let gap = sub(dist, add(ri, rj));
    let hg = mul(half, gap);
    let ai = n.scale(add(ri, hg));
    let aj = n.scale(neg(add(rj, hg)));
    let (vi, wi, mi) = kinematics(kin, bi);
    let (vj, wj, mj) = kinematics(kin, bj);
    let vc = vj.add(wj.cross(aj)).sub(vi.add(wi.cross(ai)));
    let spin_n = mul(half, wi.add(wj).dot(n));

    // History: the shear force turned with the contact plane (D3::follow_plane).
    let (fs0, old_flags, was_active) = held4(std::array::from_fn(|l| hist.add(bk[l])));
    let vzero = V3 {
        x: zero,
        y: zero,
        z: zero,
    };
    // With rolling resistance, the rolling moments held in the cold records.
    let x = |l: usize| extra.add(bk[l]);
    let mr0 = if ROLL {
        let m: [DVec3; 4] = std::array::from_fn(|l| (*x(l)).mr);
        V3 {
            x: lanes(m.map(|v| v.x)),
            y: lanes(m.map(|v| v.y)),
            z: lanes(m.map(|v| v.z)),
        }
    } else {
        vzero
    };
    let (f, fs, sliding, mr, roll_slip) = law4::<ROLL>(
        t,
        pv,
        Contact4 {
            n,
            gap,
            vc,
            spin_n,
            fs0,
            was_active,
            mr0,
            dw: wj.sub(wi),
        },
        vdt,
        (ri, rj),
        || (_mm256_min_pd(ri, rj), add(ri, rj)),
        || _mm256_div_pd(mul(mi, mj), add(mi, mj)),
    );
    // The pair loop's torques: the lever arms' and the rolling moment (−m on i, +m on j).
    let ti = ai.cross(f.neg()).sub(mr);
    let tj = aj.cross(f).add(mr);
    if ROLL {
        // The new moments into the cold records; a fresh contact's other cold numbers are
        // reset there too, as the composed law does.
        let (mut mx, mut my, mut mz, mut act) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        _mm256_storeu_pd(mx.as_mut_ptr(), mr.x);
        _mm256_storeu_pd(my.as_mut_ptr(), mr.y);
        _mm256_storeu_pd(mz.as_mut_ptr(), mr.z);
        _mm256_storeu_pd(act.as_mut_ptr(), was_active);
        for l in 0..4 {
            let r = &mut *x(l);
            if act[l].to_bits() == 0 {
                r.fn_el = 0.0;
                r.fd = DVec3::ZERO;
            }
            r.mr = DVec3::new(mx[l], my[l], mz[l]);
        }
    }

    f.store(s, C_F, q);
    ti.store(s, C_TI, q);
    tj.store(s, C_TJ, q);
    if MAG {
        st(s, C_FNORM, q, _mm256_sqrt_pd(f.dot(f)));
    }
    st(s, C_GAP, q, gap);
    // The overlap watch's test, as the scalar loop's: overlap against the smaller radius.
    let rr = pick(rj, ri, _mm256_cmp_pd::<_CMP_LE_OQ>(ri, rj));
    let over = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(
        neg(gap),
        mul(splat(overlap_limit), rr),
    ));
    s.group_mut(q).over = over as u8;
    // The new histories, all four lanes: a padding lane repeats the last contact, whose
    // inputs were all read above, so it writes the same numbers to the same history again.
    // Each record whole, by one plain store: the shear force, then the flags in the low
    // byte of the fourth number (little-endian) and zeros in the record's padding.
    store4(
        std::array::from_fn(|l| hist.add(bk[l])),
        fs,
        sliding,
        roll_slip,
        old_flags,
    );
    // |fx| + |fy| + |fz|: a NaN or an infinity carries over. (The torques are the force
    // times lever arms no longer than the distance of the centres, so bounded with it, and
    // the rolling moment, which the sum takes in too.)
    let a = |x: V| _mm256_andnot_pd(splat(-0.0), x);
    let size = add(add(a(f.x), a(f.y)), a(f.z));
    let size = if ROLL {
        add(size, add(add(a(mr.x), a(mr.y)), a(mr.z)))
    } else {
        size
    };
    _mm256_cmp_pd::<_CMP_NLE_UQ>(size, splat(super::BOUND))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::model::{ContactModel, Dashpot, FrictionBasis, NormalLaw};
    use crate::contact::ContactTable;
    use crate::forces::linear::linear_force;

    use crate::forces::testkit::{dashpots, stiffnesses, Rng};

    /// Law tables of every shape the kernels serve: both stiffness forms, every dashpot
    /// form, both friction bases, with and without the activation correction; two materials.
    pub(super) fn tables() -> Vec<ContactTable> {
        let mut v = Vec::new();
        for stiff in stiffnesses() {
            for (d, dash) in dashpots().into_iter().enumerate() {
                // Two materials with different numbers and one shape.
                let mut t = ContactTable::uniform(2, ContactModel::linear(1.0, 1.0, 0.4));
                for (a, b) in [(0, 0), (0, 1), (1, 1)] {
                    let mut m = ContactModel::linear(1.0, 1.0, 0.3 + 0.1 * (a + b) as f64);
                    let f = 1.0 + 0.5 * (a + b) as f64;
                    m.normal = NormalLaw::Linear(match stiff {
                        Stiffness::Direct { kn, ks } => Stiffness::Direct {
                            kn: kn * f,
                            ks: ks * f,
                        },
                        Stiffness::Deformability { emod, kratio } => Stiffness::Deformability {
                            emod: emod * f,
                            kratio,
                        },
                    });
                    m.dashpot = dash;
                    m.friction_basis = if d % 2 == 0 {
                        FrictionBasis::Total
                    } else {
                        FrictionBasis::Elastic
                    };
                    m.activation_correction = d >= 2;
                    t.set(a, b, m);
                }
                v.push(t);
            }
        }
        v
    }

    /// The scalar pair loop's geometry of pair (i, j): radii, unit normal, gap, lever arms.
    fn geometry(xr: &[(DVec3, f64)], i: usize, j: usize) -> (f64, f64, DVec3, f64, DVec3, DVec3) {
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

    /// Balls' records, centres and radii, histories, and the staged contacts.
    type RandomContacts = (
        Vec<Kin<D3>>,
        Vec<(DVec3, f64)>,
        Vec<ContactHistory<D3>>,
        Stage,
    );

    /// `ncontacts` random contacts, each between two balls of its own: fresh and active,
    /// sticking and sliding histories, spins that give twists inside and outside the
    /// small-angle range, every material pair; staged in order.
    fn random_contacts(r: &mut Rng, ncontacts: usize) -> RandomContacts {
        // Two balls of their own per contact, placed to give the contact's offset.
        let nballs = 2 * ncontacts;
        let kin: Vec<Kin<D3>> = (0..nballs)
            .map(|b| Kin {
                vel: r.vec() * 0.5,
                // Spins up to ±400 rad/s: twists beyond 1e-3 rad at Δt = 1e-5 s.
                spin: r.vec() * if b % 3 == 0 { 400.0 } else { 20.0 },
                mass: 1e-3 * (1.0 + r.next()),
                // Every material pair: (0, 0), (0, 1), (1, 0), (1, 1) by turns.
                material: if b % 2 == 0 {
                    (b / 2 % 2) as u32
                } else {
                    (b / 4 % 2) as u32
                },
                _pad: 0,
            })
            .collect();
        let mut xr = vec![(DVec3::ZERO, 0.0); nballs];
        let mut hist = Vec::new();
        let mut s = Stage::default();
        s.reset(ncontacts);
        for k in 0..ncontacts {
            let (i, j) = (2 * k, 2 * k + 1);
            let (ri, rj) = (0.004 + 0.002 * r.next(), 0.004 + 0.002 * r.next());
            let dir = r.vec();
            let n = dir / dir.length();
            let d = n * ((ri + rj) * (1.0 - 0.02 * r.next()));
            let pi = r.vec() * 0.3;
            xr[i] = (pi, ri);
            xr[j] = (pi + d, rj);
            let (fs, flags) = match k % 4 {
                0 => (DVec3::ZERO, 0),
                1 => (DVec3::ZERO, ACTIVE),
                _ => (
                    r.vec() * (50.0 * r.next()),
                    ACTIVE | ((k % 3 == 0) as u8 * SLIDING),
                ),
            };
            hist.push(ContactHistory::<D3> { fs, flags });
            s.put(s.len, k, i, j);
            s.len += 1;
        }
        s.finish();
        (kin, xr, hist, s)
    }

    /// The kernel gives the scalar specialised law's bits over random contacts: fresh and
    /// active, sticking and sliding, approaching and separating, twists inside and outside
    /// the small-angle range, two materials, every dashpot form and both stiffness forms.
    #[test]
    fn kernel_is_bit_identical_to_scalar_law() {
        if !available() {
            eprintln!("no AVX2 on this processor: the kernel is not used here, nothing to test");
            return;
        }
        let mut r = Rng(11);
        for table in tables() {
            let lt = LinearTable::new(&table).unwrap();
            let t = SimdTable::new(&lt).expect("one shape");
            let (kin, xr, mut hist, mut s) = random_contacts(&mut r, 203);
            let before = hist.clone();
            unsafe {
                kernel::<true, false>(
                    &mut s,
                    &xr,
                    &kin,
                    hist.as_mut_ptr(),
                    std::ptr::null_mut(),
                    &t,
                    0.01,
                    1e-5,
                )
            };
            let (mut big_twist, mut slid, mut watched) = (0, 0, 0);
            for q in 0..s.len {
                let (k, i, j) = s.kij(q);
                let (a, b) = (&kin[i], &kin[j]);
                let (ri, rj, n, gap, ai, aj) = geometry(&xr, i, j);
                let vc = (b.vel + b.spin.cross(aj)) - (a.vel + a.spin.cross(ai));
                let spin_n = 0.5 * (a.spin + b.spin).dot(n);
                let l = lt.get(a.material as u16, b.material as u16);
                let mass = || a.mass * b.mass / (a.mass + b.mass);
                let mut h = before[k];
                let f = linear_force::<D3>(l, n, gap, ri, rj, vc, spin_n, mass, &mut h, 1e-5);
                big_twist += ((spin_n * 1e-5).abs() >= 1e-3) as usize;
                slid += (h.flags & SLIDING != 0) as usize;
                watched += (s.over(q)) as usize;
                let ti = ai.cross(-f) - DVec3::ZERO;
                let tj = aj.cross(f) + DVec3::ZERO;
                let bits = |v: DVec3| v.to_array().map(f64::to_bits);
                assert_eq!(bits(s.vec3(C_F, q)), bits(f), "force, contact {k}");
                assert_eq!(bits(s.vec3(C_TI, q)), bits(ti), "torque on i, contact {k}");
                assert_eq!(bits(s.vec3(C_TJ, q)), bits(tj), "torque on j, contact {k}");
                assert_eq!(bits(hist[k].fs), bits(h.fs), "shear force, contact {k}");
                assert_eq!(hist[k].flags, h.flags, "flags, contact {k}");
                let rr = ri.min(rj);
                assert_eq!(s.over(q), -gap > 0.01 * rr, "overlap watch, contact {k}");
                assert_eq!(s.get(C_FNORM, q).to_bits(), f.length().to_bits());
                assert_eq!(s.get(C_GAP, q).to_bits(), gap.to_bits());
            }
            // The cases must all occur, or the comparison proves less than it claims.
            assert!(big_twist > 5 && slid > 5 && watched > 5 && watched < s.len);
        }
    }

    /// With rolling resistance the kernel gives the composed law's bits (`evaluate`):
    /// force, both torques, shear force, flags (rolling slip included) and the rolling moment
    /// in the cold record, over the random contacts of [`random_contacts`] with moments held
    /// large and small, for every table of [`tables`].
    #[test]
    fn kernel_with_rolling_resistance_is_bit_identical_to_composed_law() {
        use crate::contact::law::{evaluate, PairState, ROLL_SLIP};
        if !available() {
            eprintln!("no AVX2 on this processor: the kernel is not used here, nothing to test");
            return;
        }
        let mut r = Rng(23);
        for table in tables() {
            let mut rt = table.clone();
            for (a, b) in [(0, 0), (0, 1), (1, 1)] {
                rt.set(
                    a,
                    b,
                    table.get(a, b).with_rolling(0.03 + 0.02 * (a + b) as f64),
                );
            }
            assert!(
                LinearTable::new(&rt).is_none(),
                "the scalar law has no rolling"
            );
            let lt = LinearTable::with_rolling(&rt).unwrap();
            let t = SimdTable::new(&lt).expect("one shape");
            assert!(t.rolling);
            let (kin, xr, mut hist, mut s) = random_contacts(&mut r, 203);
            let mut extra: Vec<ContactExtra<D3>> = (0..hist.len())
                .map(|k| ContactExtra {
                    mr: r.vec() * [0.0, 1e-3, 0.1][k % 3],
                    fn_el: 1.0,
                    fd: r.vec(),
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
                let ps = PairState::<D3> {
                    n,
                    gap,
                    r1: ri,
                    r2: rj,
                    mass: a.mass * b.mass / (a.mass + b.mass),
                    vc: (b.vel + b.spin.cross(aj)) - (a.vel + a.spin.cross(ai)),
                    dw: b.spin - a.spin,
                    spin_n: 0.5 * (a.spin + b.spin).dot(n),
                };
                let m = rt.get(a.material as u16, b.material as u16);
                let (mut h, mut x) = (before[k], extra_before[k]);
                let out = evaluate(m, &ps, &mut h, &mut x, 1e-5, false);
                rolled += (out.m != DVec3::ZERO) as usize;
                slipped += (h.flags & ROLL_SLIP != 0) as usize;
                let bits = |v: DVec3| v.to_array().map(f64::to_bits);
                let ti = ai.cross(-out.f) - out.m;
                let tj = aj.cross(out.f) + out.m;
                assert_eq!(bits(s.vec3(C_F, q)), bits(out.f), "force, contact {k}");
                assert_eq!(bits(s.vec3(C_TI, q)), bits(ti), "torque on i, contact {k}");
                assert_eq!(bits(s.vec3(C_TJ, q)), bits(tj), "torque on j, contact {k}");
                assert_eq!(bits(hist[k].fs), bits(h.fs), "shear force, contact {k}");
                assert_eq!(hist[k].flags, h.flags, "flags, contact {k}");
                assert_eq!(bits(extra[k].mr), bits(x.mr), "rolling moment, contact {k}");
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

    #[test]
    fn tables_of_mixed_shape_are_refused() {
        let mut t = ContactTable::uniform(2, ContactModel::linear(1e6, 1e6, 0.5));
        let mut m = ContactModel::linear(1e6, 1e6, 0.5);
        m.dashpot = Dashpot::pfc(0.3, 0.2, 0);
        assert!(SimdTable::new(&LinearTable::new(&t).unwrap()).is_some());
        t.set(0, 1, m);
        assert!(SimdTable::new(&LinearTable::new(&t).unwrap()).is_none());
    }
}
