//! The force pass: ball–ball contact forces in parallel over pairs, then a per-ball gather in
//! a fixed order (with ball–wall contacts computed per ball), body forces and local damping.

use crate::balls::Balls;
use crate::bonds::{bonded_pair, BreakEvent};
use crate::contact::bond::Bond;
use crate::contact::law::{evaluate, ContactExtra, ContactHistory, PairState, BONDED};
use crate::contact::ContactTable;
use crate::detect::{
    force_block, BallContacts, PairForce, WallContact, WallContacts, STATE_HIST, STATE_OUT,
};
use crate::math::{Dim, Feature, Vector};
use crate::shared::SharedMut;
use crate::walls::Wall;
use linear::{linear_force, LinearTable};
use rayon::prelude::*;

#[cfg(target_arch = "x86_64")]
mod gather2;
#[cfg(target_arch = "x86_64")]
mod gather3;
mod linear;
mod schedule;
#[cfg(target_arch = "x86_64")]
mod simd;
mod team;
use schedule::Pass;
pub(crate) use schedule::Schedule;
pub(crate) use team::Team;
#[cfg(test)]
pub(crate) mod testkit;

/// Energies of one cycle (only filled when energy tracking is on) [J].
#[derive(Clone, Copy, Debug, Default)]
pub struct CycleEnergy {
    pub slip: f64,
    pub dashpot: f64,
    pub strain: f64,
    pub local_damping: f64,
    /// Work done by moving walls on the balls.
    pub boundary: f64,
}

/// The largest overlap of the cycle, relative to the smaller radius.
#[derive(Clone, Copy, Debug, Default)]
pub struct OverlapWatch {
    pub ratio: f64,
    /// Ball index (the smaller ball of the pair or the ball of a wall contact).
    pub ball: usize,
    pub with_wall: bool,
}

fn worse(a: OverlapWatch, b: OverlapWatch) -> OverlapWatch {
    if b.ratio > a.ratio || (b.ratio == a.ratio && b.ball < a.ball) {
        b
    } else {
        a
    }
}

/// A magnitude, 2¹⁰⁰, far above any physical force, position or velocity, below which the
/// gather's results are sure to be finite. A fused gather may leave the ball arrays behind
/// ([`Mirrors::defer`]) only when it cannot end in error, which holds when
/// - each touching pair's force (|fx| + |fy| + |fz|), each wall sum (force and moment), each
///   applied force, gravity, and each component of the positions and velocities that the
///   last gather drifted to lie within it;
/// - each radius lies within it, each mass and inertia within [2⁻¹⁰⁰, 2¹⁰⁰], each local
///   damping coefficient within 2¹⁰, and Δt within it.
///
/// Then a pair's torques stay below 2²⁰⁴ (their lever arms are no longer than the distance
/// of the centres), a ball's sums below 2²⁴⁰ (fewer than 2³² terms), its accelerations below
/// 2³⁵⁰ and its new velocities and position below 2⁶⁰⁰: finite, with no overflow.
pub(crate) const BOUND: f64 = f64::from_bits((1023 + 100) << 52);

/// 1 / [`BOUND`].
pub(crate) const TINY: f64 = f64::from_bits((1023 - 100) << 52);

/// Whether every lane of `x` lies within [`BOUND`] (false for a NaN).
pub(crate) fn within_bound<V: Vector>(x: V) -> bool {
    (0..V::DOF).all(|k| x.comp(k).abs() <= BOUND)
}

pub(crate) struct ForceParams<'a, D: Dim> {
    pub models: &'a ContactTable,
    pub gravity: D::Vector,
    pub dt: f64,
    pub energy: bool,
    /// Accumulate Σ|F| per ball for the unbalanced-force ratios.
    pub magnitudes: bool,
    /// Overlap (fraction of the smaller radius) above which the watch records a ball.
    pub overlap_limit: f64,
    /// Half step of the second kick that the gather applies after the accelerations [s]
    /// (0: none).
    pub kick: f64,
    /// Run the plain gather loop, never its form for spheres in AVX2 registers (which gives
    /// the same bits: see `World::composed_law_only`).
    pub plain_gather: bool,
}

/// What the pair loop knows of one touching (or evaluated) pair before the law runs.
pub(crate) struct Geom<D: Dim> {
    /// Centre of ball i.
    pub pi: D::Vector,
    pub n: D::Vector,
    pub gap: f64,
    pub ri: f64,
    pub rj: f64,
    /// Contact point relative to the centre of i.
    pub ai: D::Vector,
    /// Velocity of j relative to i at the contact point.
    pub vc: D::Vector,
}

/// What the law reads of a ball, packed into one cache line, so that the law reads ball j of
/// a touching pair from one line rather than from four arrays.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct Kin<D: Dim> {
    pub vel: D::Vector,
    pub spin: D::Ang,
    pub mass: f64,
    pub material: u32,
    /// Explicit, so that a 3D record has no padding: the kernel loads it as whole words.
    pub _pad: u32,
}

impl<D: Dim> Kin<D> {
    #[inline]
    pub(crate) fn new(vel: D::Vector, spin: D::Ang, mass: f64, material: u16) -> Self {
        Kin {
            vel,
            spin,
            mass,
            material: material as u32,
            _pad: 0,
        }
    }
}

impl<D: Dim> Default for Kin<D> {
    fn default() -> Self {
        Kin {
            vel: D::Vector::ZERO,
            spin: D::Ang::ZERO,
            mass: 0.0,
            material: 0,
            _pad: 0,
        }
    }
}

/// Ball–ball pass, in parallel over fixed blocks of [`force_block`] balls (pairs are sorted by
/// their first ball i, and i < j). A block's task owns the force, moment and Σ|F| of its
/// balls: it adds both shares of a pair whose balls are both in the block, in pair order,
/// and writes ball j's share to `out` when j lies in a later block, for the gather. The
/// blocks do not depend on the thread count, so neither does any sum.
///
/// With `general` false, a model table that is linear throughout, no bonds and no energy
/// tracking run the specialised linear law ([`linear`]), which gives the same bits faster.
/// With `walls`, the block tasks also run the wall pass ([`WallPass`]) of their balls.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pair_pass<D: Dim>(
    balls: &mut Balls<D>,
    c: &mut BallContacts<D>,
    bonds: &mut [Bond<D>],
    p: &ForceParams<D>,
    energies: &mut Vec<[f64; 3]>,
    xr: &mut Vec<(D::Vector, f64)>,
    kin: &mut Vec<Kin<D>>,
    mirrors_fresh: bool,
    general: bool,
    walls: Option<WallInputs<'_, D>>,
    schedule: &mut Schedule,
) -> PairPass<D> {
    // Centre and radius side by side: the far-pair test then reads one cache line per ball.
    // The drift pass writes these copies; they are made here only when it did not.
    let fresh = mirrors_fresh && xr.len() == balls.len() && kin.len() == balls.len();
    if !fresh {
        xr.resize(balls.len(), (D::Vector::ZERO, 0.0));
        xr.par_iter_mut()
            .zip(balls.pos.par_iter().zip(balls.radius.par_iter()))
            .with_min_len(4096)
            .for_each(|(o, (x, r))| *o = (*x, *r));
        kin.resize(balls.len(), Kin::default());
        kin.par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(b, o)| {
                *o = Kin::new(
                    balls.vel[b],
                    balls.spin[b],
                    balls.mass[b],
                    balls.material[b],
                )
            });
    }
    if p.energy {
        energies.resize(c.i.len(), [0.0; 3]);
    }
    let fast = if general || p.energy || !bonds.is_empty() {
        None
    } else {
        LinearTable::new(p.models)
    };
    if fast.is_none() {
        // The composed law reads and writes each pair's cold record.
        c.ensure_extra();
    }
    let mut force = std::mem::take(&mut balls.force);
    let mut moment = std::mem::take(&mut balls.moment);
    let mut fmag = std::mem::take(&mut balls.force_mag);
    // The sums of magnitudes exist while they are measured.
    if p.magnitudes {
        fmag.resize(balls.len(), 0.0);
    } else {
        fmag = Vec::new();
    }
    let dt = p.dt;
    let wall_pass = walls.and_then(|w| WallPass::new(w, p, balls.len()));
    let v = Views {
        xr,
        kin,
        ci: &c.i,
        cj: &c.j,
        start: &c.start,
        hist: SharedMut::new(c.hist.as_mut_slice()),
        extra: SharedMut::new(c.extra.as_mut_slice()),
        out: SharedMut::new(c.out.as_mut_slice()),
        xslot: &c.xslot,
        state: SharedMut::new(c.state.as_mut_slice()),
        en: SharedMut::new(energies.as_mut_slice()),
        force: SharedMut::new(&mut force),
        moment: SharedMut::new(&mut moment),
        mag: SharedMut::new(&mut fmag),
        overlap_limit: p.overlap_limit,
        energy: p.energy,
        walls: wall_pass.as_ref(),
        p,
    };
    // The kernels (spheres, discs) serve rolling resistance too (their table holds it); the
    // scalar law and the wall passes do not, so their table (`fast`) refuses it.
    #[cfg(target_arch = "x86_64")]
    let rolling = if fast.is_none()
        && !general
        && !p.energy
        && bonds.is_empty()
        && (std::any::TypeId::of::<D>() == std::any::TypeId::of::<crate::math::D3>()
            || std::any::TypeId::of::<D>() == std::any::TypeId::of::<crate::math::D2>())
        && simd::available()
    {
        LinearTable::with_rolling(p.models)
    } else {
        None
    };
    #[cfg(target_arch = "x86_64")]
    if let Some(t) = fast.as_ref().or(rolling.as_ref()) {
        use std::any::TypeId;
        let (d3, d2) = (
            TypeId::of::<D>() == TypeId::of::<crate::math::D3>(),
            TypeId::of::<D>() == TypeId::of::<crate::math::D2>(),
        );
        let st = if (d3 || d2) && simd::available() {
            simd::SimdTable::new(t)
        } else {
            None
        };
        if let Some(st) = st {
            let found = if d3 {
                // SAFETY: D is D3 (checked above), so the views have D3's types.
                let v3 = unsafe { &*(&v as *const Views<D> as *const Views<crate::math::D3>) };
                if p.magnitudes {
                    simd::block_pass::<true>(v3, &st, dt, schedule)
                } else {
                    simd::block_pass::<false>(v3, &st, dt, schedule)
                }
            } else {
                // SAFETY: D is D2 (checked above), so the views have D2's types.
                let v2 = unsafe { &*(&v as *const Views<D> as *const Views<crate::math::D2>) };
                if p.magnitudes {
                    simd::discs::block_pass::<true>(v2, &st, dt, schedule)
                } else {
                    simd::discs::block_pass::<false>(v2, &st, dt, schedule)
                }
            };
            balls.force = force;
            balls.moment = moment;
            balls.force_mag = fmag;
            return PairPass {
                found,
                breaks: Vec::new(),
            };
        }
    }
    let r = if let Some(t) = fast.as_ref() {
        let law = Specialised { table: t, dt };
        if p.magnitudes {
            block_pass::<D, _, false, true>(&v, &law, schedule)
        } else {
            block_pass::<D, _, false, false>(&v, &law, schedule)
        }
    } else {
        let law = Composed {
            models: p.models,
            bonds: SharedMut::new(bonds),
            dt,
            energy: p.energy,
        };
        if p.magnitudes {
            block_pass::<D, _, true, true>(&v, &law, schedule)
        } else {
            block_pass::<D, _, true, false>(&v, &law, schedule)
        }
    };
    balls.force = force;
    balls.moment = moment;
    balls.force_mag = fmag;
    r
}

/// What a pair pass (or one of its blocks) found besides broken bonds: the worst ball–ball
/// overlap, whether every share is known to lie within [`BOUND`] (only the kernel for
/// spheres measures them; false elsewhere), and, when it ran the wall pass, the worst wall
/// overlap and whether every wall sum lies within [`BOUND`].
#[derive(Clone, Copy)]
pub(crate) struct Watches {
    pub watch: OverlapWatch,
    pub bounded: bool,
    pub wall_watch: OverlapWatch,
    pub walls_bounded: bool,
}

impl Watches {
    /// Two blocks' findings, the earlier first.
    fn join(self, o: Self) -> Self {
        Watches {
            watch: worse(self.watch, o.watch),
            bounded: self.bounded && o.bounded,
            wall_watch: worse(self.wall_watch, o.wall_watch),
            walls_bounded: self.walls_bounded && o.walls_bounded,
        }
    }
}

impl Default for Watches {
    fn default() -> Self {
        Watches {
            watch: OverlapWatch::default(),
            bounded: true,
            wall_watch: OverlapWatch::default(),
            walls_bounded: true,
        }
    }
}

/// What a pair pass found: its [`Watches`] and the bonds that broke, in ball order.
pub(crate) struct PairPass<D: Dim> {
    pub found: Watches,
    pub breaks: Vec<BreakEvent<D>>,
}

/// The wall pass of balls base..end, when the pair pass runs it.
///
/// # Safety
/// Balls base..end must belong to the calling task alone.
#[inline(always)]
unsafe fn block_walls<D: Dim>(v: &Views<D>, base: usize, end: usize) -> (OverlapWatch, bool) {
    match v.walls {
        Some(w) => w.run(v.xr, v.kin, v.p, base, end),
        None => (OverlapWatch::default(), true),
    }
}

/// The contact law as the pair loop calls it: force on j and internal moment on j for one
/// evaluated pair; `e` receives (slip, dashpot, strain) energies when they are tracked.
trait PairLaw<D: Dim>: Sync {
    #[allow(clippy::too_many_arguments)]
    fn eval(
        &self,
        a: &Kin<D>,
        b: &Kin<D>,
        g: &Geom<D>,
        h: &mut ContactHistory<D>,
        x: &mut ContactExtra<D>,
        breaks: &mut Vec<BreakEvent<D>>,
        e: &mut [f64; 3],
    ) -> (D::Vector, D::Ang);
}

/// The specialised linear law ([`linear`]).
struct Specialised<'a> {
    table: &'a LinearTable,
    dt: f64,
}

impl<D: Dim> PairLaw<D> for Specialised<'_> {
    #[inline(always)]
    fn eval(
        &self,
        a: &Kin<D>,
        b: &Kin<D>,
        g: &Geom<D>,
        h: &mut ContactHistory<D>,
        _: &mut ContactExtra<D>,
        _: &mut Vec<BreakEvent<D>>,
        _: &mut [f64; 3],
    ) -> (D::Vector, D::Ang) {
        let l = self.table.get(a.material as u16, b.material as u16);
        let spin_n = 0.5 * D::twist(a.spin + b.spin, g.n);
        let mass = || a.mass * b.mass / (a.mass + b.mass);
        let f = linear_force::<D>(l, g.n, g.gap, g.ri, g.rj, g.vc, spin_n, mass, h, self.dt);
        (f, D::Ang::ZERO)
    }
}

/// The composed law, with bonds and energy tracking.
struct Composed<'a, D: Dim> {
    models: &'a ContactTable,
    bonds: SharedMut<Bond<D>>,
    dt: f64,
    energy: bool,
}

impl<D: Dim> PairLaw<D> for Composed<'_, D> {
    // (Always inlined: into the AVX2 build of the pair loop too.)
    #[inline(always)]
    fn eval(
        &self,
        a: &Kin<D>,
        b: &Kin<D>,
        g: &Geom<D>,
        h: &mut ContactHistory<D>,
        x: &mut ContactExtra<D>,
        breaks: &mut Vec<BreakEvent<D>>,
        e: &mut [f64; 3],
    ) -> (D::Vector, D::Ang) {
        let (wi, wj) = (a.spin, b.spin);
        let ps = PairState::<D> {
            n: g.n,
            gap: g.gap,
            r1: g.ri,
            r2: g.rj,
            mass: a.mass * b.mass / (a.mass + b.mass),
            vc: g.vc,
            dw: wj - wi,
            spin_n: 0.5 * D::twist(wi + wj, g.n),
        };
        let m = self.models.get(a.material as u16, b.material as u16);
        let r = if h.is_bonded() {
            // SAFETY: a bond record belongs to exactly one pair.
            let bd = unsafe { self.bonds.get(x.bond as usize) };
            bonded_pair(m, &ps, h, x, bd, self.dt, self.energy, g.pi + g.ai, breaks)
        } else {
            evaluate(m, &ps, h, x, self.dt, self.energy)
        };
        *e = [r.e_slip, r.e_dash, r.e_strain];
        (r.f, r.m)
    }
}

/// The arrays the pair loop reads and writes.
struct Views<'a, D: Dim> {
    xr: &'a [(D::Vector, f64)],
    kin: &'a [Kin<D>],
    ci: &'a [u32],
    cj: &'a [u32],
    start: &'a [u32],
    hist: SharedMut<ContactHistory<D>>,
    extra: SharedMut<ContactExtra<D>>,
    out: SharedMut<PairForce<D>>,
    xslot: &'a [u32],
    state: SharedMut<u8>,
    en: SharedMut<[f64; 3]>,
    force: SharedMut<D::Vector>,
    moment: SharedMut<D::Ang>,
    mag: SharedMut<f64>,
    overlap_limit: f64,
    energy: bool,
    walls: Option<&'a WallPass<'a, D>>,
    p: &'a ForceParams<'a, D>,
}

/// The pair loop, one task per force block ([`pair_block`]). `GENERAL`: bonded pairs and
/// energy tracking may be present (far pairs can still need the law); `MAG`: accumulate Σ|F|
/// per ball.
fn block_pass<D: Dim, L, const GENERAL: bool, const MAG: bool>(
    v: &Views<D>,
    law: &L,
    schedule: &mut Schedule,
) -> PairPass<D>
where
    L: PairLaw<D>,
{
    let nb = v.xr.len();
    let block = force_block(nb);
    #[cfg(target_arch = "x86_64")]
    let avx2 = is_x86_feature_detected!("avx2");
    let blocks = schedule.run(nb.div_ceil(block), Pass::Pairs, |blk| {
        let (base, end) = (blk * block, ((blk + 1) * block).min(nb));
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: AVX2 is present; balls base..end belong to this task alone.
            return unsafe { pair_block_avx2::<D, L, GENERAL, MAG>(v, law, base, end) };
        }
        // SAFETY: balls base..end belong to this task alone.
        unsafe { pair_block::<D, L, GENERAL, MAG>(v, law, base, end) }
    });
    // Order-preserving reduction: break events come out in ball order.
    let mut found = Watches::default();
    let mut all = Vec::new();
    for (f, breaks) in blocks {
        found = found.join(f);
        all.extend(breaks);
    }
    // The scalar loops do not measure their shares (nor does an empty pass).
    found.bounded = false;
    PairPass { found, breaks: all }
}

/// [`pair_block`] compiled for AVX2 (its scalar arithmetic in VEX form, which names three
/// registers and so saves the copies that two-register SSE needs). No operation is fused,
/// so the bits are the plain build's.
///
/// # Safety
/// AVX2 must be present; as [`pair_block`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pair_block_avx2<D: Dim, L: PairLaw<D>, const GENERAL: bool, const MAG: bool>(
    v: &Views<D>,
    law: &L,
    base: usize,
    end: usize,
) -> (Watches, Vec<BreakEvent<D>>) {
    pair_block::<D, L, GENERAL, MAG>(v, law, base, end)
}

/// The pairs of force block base..end through `law` (the task of [`block_pass`]).
///
/// # Safety
/// Balls base..end, and their pairs, must belong to the calling task alone.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // the index addresses several arrays
unsafe fn pair_block<D: Dim, L: PairLaw<D>, const GENERAL: bool, const MAG: bool>(
    v: &Views<D>,
    law: &L,
    base: usize,
    end: usize,
) -> (Watches, Vec<BreakEvent<D>>) {
    let (xr, kin, cj, start) = (v.xr, v.kin, v.cj, v.start);
    let energy = GENERAL && v.energy;
    // SAFETY: balls base..end belong to this task alone.
    let (fb, mb, gb) = unsafe { block_sums::<D, MAG>(v, base, end) };
    let mut watch = OverlapWatch::default();
    let mut breaks = Vec::new();
    for i in base..end {
        let (pi, ri) = xr[i];
        let ki = &kin[i];
        let mut fi = fb[i - base];
        let mut ti = mb[i - base];
        let mut mag = if MAG { gb[i - base] } else { 0.0 };
        for k in start[i] as usize..start[i + 1] as usize {
            let j = cj[k] as usize;
            let (pj, rj) = xr[j];
            let d = pj - pi;
            let d2 = d.norm2();
            let rs = ri + rj;
            // SAFETY: pair k belongs to ball i's range only.
            let st = unsafe { v.state.get(k) };
            if d2 >= rs * rs {
                // A bonded pair is evaluated every cycle whatever its gap; an active
                // contact goes through the law once more as it opens, so that the
                // energy ledger books the second half of its last dashpot force.
                let keep = GENERAL && *st != 0 && {
                    let h = unsafe { v.hist.get(k) };
                    h.is_bonded() || (energy && h.is_active())
                };
                if !keep {
                    forget_far(v, k, st);
                    if energy {
                        unsafe { *v.en.get(k) = [0.0; 3] };
                    }
                    continue;
                }
            }
            // The specialised law has no cold record (and the list may store none).
            let mut no_extra = ContactExtra::default();
            let (h, x) = unsafe {
                let x = if GENERAL {
                    v.extra.get(k)
                } else {
                    &mut no_extra
                };
                (v.hist.get(k), x)
            };
            let dist = d2.sqrt();
            let n = if dist > 0.0 {
                d * (1.0 / dist)
            } else {
                D::Vector::from3([1.0, 0.0, 0.0])
            };
            let gap = dist - rs;
            let ai = n * (ri + 0.5 * gap);
            let aj = n * (-(rj + 0.5 * gap));
            let kj = &kin[j];
            let vc = (kj.vel + D::cross_av(kj.spin, aj)) - (ki.vel + D::cross_av(ki.spin, ai));
            let g = Geom {
                pi,
                n,
                gap,
                ri,
                rj,
                ai,
                vc,
            };
            let mut e = [0.0; 3];
            let (f, m) = law.eval(ki, kj, &g, h, x, &mut breaks, &mut e);
            let tj = D::cross_vv(aj, f) + m;
            fi -= f;
            ti += D::cross_vv(ai, -f) - m;
            let fnorm = if MAG { f.norm() } else { 0.0 };
            mag += fnorm;
            let hs = if h.is_fresh() { 0 } else { STATE_HIST };
            let sums = (&mut *fb, &mut *mb, &mut *gb);
            share_j::<D, MAG>(v, k, j, base..end, sums, PairForce { f, tj }, fnorm, hs);
            if energy {
                unsafe { *v.en.get(k) = e };
            }
            // Compare without dividing; the ratio is formed only for offenders.
            if -gap > v.overlap_limit * ri.min(rj) {
                watch_overlap(&mut watch, gap, (i, ri), (j, rj));
            }
        }
        fb[i - base] = fi;
        mb[i - base] = ti;
        if MAG {
            gb[i - base] = mag;
        }
    }
    // SAFETY: as above.
    let (wall_watch, walls_bounded) = unsafe { block_walls(v, base, end) };
    let found = Watches {
        watch,
        bounded: false,
        wall_watch,
        walls_bounded,
    };
    (found, breaks)
}

/// The force, moment and Σ|F| sums of balls base..end, zeroed (Σ|F| only with `MAG`).
///
/// # Safety
/// Balls base..end must belong to the calling task alone.
#[inline(always)]
#[allow(clippy::mut_from_ref)]
unsafe fn block_sums<'a, D: Dim, const MAG: bool>(
    v: &'a Views<D>,
    base: usize,
    end: usize,
) -> (&'a mut [D::Vector], &'a mut [D::Ang], &'a mut [f64]) {
    let (fb, mb) = (v.force.range(base, end), v.moment.range(base, end));
    // (Without `MAG` the sums of magnitudes may not exist.)
    let gb: &mut [f64] = if MAG { v.mag.range(base, end) } else { &mut [] };
    fb.fill(D::Vector::ZERO);
    mb.fill(D::Ang::ZERO);
    if MAG {
        gb.fill(0.0);
    }
    (fb, mb, gb)
}

/// A pair that does not touch: its slot zeroed and its shear history forgotten (the bond
/// flag kept). Only the state byte is read when there is nothing to forget.
#[inline(always)]
fn forget_far<D: Dim>(v: &Views<D>, k: usize, st: &mut u8) {
    if *st != 0 {
        if *st & STATE_OUT != 0 {
            // SAFETY: a slot belongs to exactly one pair, and pair k to this task.
            unsafe { *v.out.get(v.xslot[k] as usize) = PairForce::default() };
        }
        // SAFETY: as above.
        let h = unsafe { v.hist.get(k) };
        *h = ContactHistory {
            fs: D::Vector::ZERO,
            flags: h.flags & BONDED,
        };
        *st = if h.is_fresh() { 0 } else { STATE_HIST };
    }
}

/// Ball j's share of pair k: added to the block's sums (force, moment, Σ|F|; `sums` hold
/// the balls of `block`) when j lies in the block, else written to the pair's slot for the
/// gather; and the pair's state byte, `hs` being its history bit.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn share_j<D: Dim, const MAG: bool>(
    v: &Views<D>,
    k: usize,
    j: usize,
    block: std::ops::Range<usize>,
    sums: (&mut [D::Vector], &mut [D::Ang], &mut [f64]),
    share: PairForce<D>,
    fnorm: f64,
    hs: u8,
) {
    // SAFETY: pair k (its state byte and slot) belongs to this task.
    let st = unsafe { v.state.get(k) };
    if j < block.end {
        let (fb, mb, gb) = sums;
        let b = j - block.start;
        fb[b] += share.f;
        mb[b] += share.tj;
        if MAG {
            gb[b] += fnorm;
        }
        *st = hs;
    } else {
        unsafe { *v.out.get(v.xslot[k] as usize) = share };
        *st = STATE_OUT | hs;
    }
}

/// Record pair (i, j) in the overlap watch if it overlaps more than the watch's worst so far,
/// relative to the smaller radius (ball i on a tie). Called only for pairs past the limit.
#[cold]
fn watch_overlap(watch: &mut OverlapWatch, gap: f64, (i, ri): (usize, f64), (j, rj): (usize, f64)) {
    let (small, rr) = if ri <= rj { (i, ri) } else { (j, rj) };
    let ratio = -gap / rr;
    if ratio > watch.ratio {
        *watch = OverlapWatch {
            ratio,
            ball: small,
            with_wall: false,
        };
    }
}

/// What the wall contacts read of their ball.
struct BallNow<D: Dim> {
    x: D::Vector,
    r: f64,
    m: f64,
    v: D::Vector,
    w: D::Ang,
    mat: u16,
}

/// The walls as one pass's wall contacts see them: each plane's normal and point in the
/// world frame, applied once per pass instead of once per contact (they are the same for
/// every ball), and the flattened linear laws when the specialised law serves wall contacts
/// too (as for pairs: every model linear, no energy tracking, not `composed_law_only`; it
/// performs the composed law's operations, so the choice changes no bit).
pub(crate) struct WallsNow<'a, D: Dim> {
    walls: &'a [Wall<D>],
    planes: Vec<Option<(D::Vector, D::Vector)>>,
    linear: Option<LinearTable>,
    /// Balls on planes alone take [`plane_contacts`] (without energy tracking, and not
    /// under `composed_law_only`, which keeps the general path as the reference).
    plane_path: bool,
}

impl<'a, D: Dim> WallsNow<'a, D> {
    pub(crate) fn new(walls: &'a [Wall<D>], p: &ForceParams<D>) -> Self {
        WallsNow {
            walls,
            planes: walls.iter().map(|w| w.plane_now()).collect(),
            linear: if p.energy || p.plain_gather {
                None
            } else {
                LinearTable::new(p.models)
            },
            plane_path: !p.energy && !p.plain_gather,
        }
    }

    /// [`Wall::closest`] of facet k of wall w.
    #[inline]
    fn closest(&self, w: usize, k: usize, x: D::Vector) -> crate::walls::FacetHit<D> {
        match self.planes[w] {
            Some((nw, pw)) => Wall::<D>::plane_hit(nw, pw, x),
            None => self.walls[w].closest(k, x),
        }
    }
}

/// One ball's wall contacts for this cycle, with one contact per shared edge or vertex.
/// Returns (force, moment) on the ball and writes per-entry wall forces.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn ball_wall_contacts<D: Dim>(
    b: usize,
    balls: &BallNow<D>,
    walls: &WallsNow<D>,
    entries: &mut [WallContact<D>],
    p: &ForceParams<D>,
    watch: &mut OverlapWatch,
    en: &mut [f64; 4],
) -> (D::Vector, D::Ang) {
    let planes_only = walls.plane_path
        && entries
            .iter()
            .all(|e| walls.planes[e.wall as usize].is_some())
        && entries.windows(2).all(|w| w[0].wall < w[1].wall);
    if planes_only {
        return plane_contacts(b, balls, walls, entries, p, watch);
    }
    // Closest features of all candidates first: a stack buffer for the usual few, the heap
    // for balls over fine meshes.
    const MAXC: usize = 12;
    if entries.len() <= MAXC {
        let mut hits = [(D::Vector::ZERO, 0.0, Feature::Face); MAXC];
        let mut keep = [false; MAXC];
        wall_core(b, balls, walls, entries, p, watch, en, &mut hits, &mut keep)
    } else {
        let mut hits = vec![(D::Vector::ZERO, 0.0, Feature::Face); entries.len()];
        let mut keep = vec![false; entries.len()];
        wall_core(b, balls, walls, entries, p, watch, en, &mut hits, &mut keep)
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_core<D: Dim>(
    b: usize,
    ball: &BallNow<D>,
    now: &WallsNow<D>,
    entries: &mut [WallContact<D>],
    p: &ForceParams<D>,
    watch: &mut OverlapWatch,
    en: &mut [f64; 4],
    hits: &mut [(D::Vector, f64, Feature)],
    keep: &mut [bool],
) -> (D::Vector, D::Ang) {
    let walls = now.walls;
    let mut f_ball = D::Vector::ZERO;
    let mut m_ball = D::Ang::ZERO;
    let x = ball.x;
    let r = ball.r;
    let ne = entries.len();
    for k in 0..ne {
        let e = &entries[k];
        let h = now.closest(e.wall as usize, e.facet as usize, x);
        hits[k] = (h.point, h.distance, h.feature);
        keep[k] = h.distance < r;
    }
    // Two hits of one wall at the same point (to 1e-9 R) are one contact, whatever features
    // they were classified as: at a vertex or on an edge shared by several facets, round-off
    // puts each facet's closest point on a different feature (two faces, or two different
    // edges through the vertex), which the feature rules below cannot pair up, and the ball
    // got twice the force for a step (a bump on a flat mesh). The first one is kept.
    let tol = 1e-9 * r;
    for k in 0..ne {
        if keep[k] {
            let wk = entries[k].wall;
            if (0..k).any(|q| {
                keep[q] && entries[q].wall == wk && (hits[q].0 - hits[k].0).norm2() <= tol * tol
            }) {
                keep[k] = false;
            }
        }
    }
    // Feature priority within one wall: a face contact hides the edges and vertices of its
    // facet that other facets report; equal edges or vertices count once; and an edge or
    // vertex is no contact of its own when a touching facet that contains it has a strictly
    // closer point (its distance to the ball then has no local minimum there: on a flat mesh
    // an edge that crosses the small overlap cap near the contact is within R of the centre,
    // and when the contact itself lies on another edge of that facet, the face rule cannot
    // hide it). That proof holds even if the closer hit was itself merged above.
    for k in 0..ne {
        if !keep[k] || hits[k].2 == Feature::Face {
            continue;
        }
        let wk = entries[k].wall;
        let wall = &walls[wk as usize];
        let key = wall.feature_key(entries[k].facet as usize, hits[k].2);
        for q in 0..ne {
            if q == k || hits[q].1 >= r || entries[q].wall != wk {
                continue;
            }
            let fq = entries[q].facet as usize;
            // Facet q contains this edge or vertex.
            let contains = match key.0 {
                1 => wall.facet_has_vertex(fq, key.1) && wall.facet_has_vertex(fq, key.2),
                _ => wall.facet_has_vertex(fq, key.1),
            };
            let closer = contains && hits[q].1 < hits[k].1 - tol;
            let hidden = match hits[q].2 {
                Feature::Face => contains && (keep[q] || closer),
                fe => {
                    let kq = wall.feature_key(fq, fe);
                    (keep[q]
                        && ((kq == key && q < k)
                            || (key.0 == 2 && kq.0 == 1 && (kq.1 == key.1 || kq.2 == key.1))))
                        || closer
                }
            };
            if hidden {
                keep[k] = false;
                break;
            }
        }
    }
    // Carry shear history to the surviving contact when the ball moves from one facet of a
    // wall to its neighbour.
    for k in 0..ne {
        if keep[k] && !entries[k].hist.is_active() {
            if let Some(q) = (0..ne).find(|&q| {
                q != k
                    && !keep[q]
                    && entries[q].wall == entries[k].wall
                    && entries[q].hist.is_active()
            }) {
                entries[k].hist = entries[q].hist;
                entries[k].extra = entries[q].extra;
                entries[q].hist = ContactHistory::default();
            }
        }
    }
    for k in 0..entries.len() {
        let e = &mut entries[k];
        // An active contact that has just opened (out of reach, not hidden by another
        // feature) is evaluated once more so that the energy ledger books the second half of
        // its last dashpot force; `evaluate` then returns no force and resets the history.
        let opening = p.energy && !keep[k] && e.hist.is_active() && hits[k].1 >= r;
        if !keep[k] && !opening {
            forget_wall(e);
            continue;
        }
        let (cp, dist, _) = hits[k];
        let sums = (&mut f_ball, &mut m_ball);
        touching_wall(b, ball, now, e, (cp, dist), opening, p, watch, en, sums);
    }
    (f_ball, m_ball)
}

/// A wall candidate out of reach: no force, and its shear history forgotten (the bond flag
/// kept).
#[inline]
fn forget_wall<D: Dim>(e: &mut WallContact<D>) {
    if !e.hist.is_fresh() {
        e.hist = ContactHistory {
            fs: D::Vector::ZERO,
            flags: e.hist.flags & BONDED,
        };
    }
    e.force = D::Vector::ZERO;
}

/// [`wall_core`] for a ball whose candidates lie on distinct planes, without energy tracking:
/// a plane is one facet, so none of the feature rules or the history hand-over between a
/// wall's facets applies, and each candidate is a contact where it touches. The same
/// operations in the same order as there, so the same bits, without its bookkeeping.
#[inline]
fn plane_contacts<D: Dim>(
    b: usize,
    ball: &BallNow<D>,
    now: &WallsNow<D>,
    entries: &mut [WallContact<D>],
    p: &ForceParams<D>,
    watch: &mut OverlapWatch,
) -> (D::Vector, D::Ang) {
    let mut f_ball = D::Vector::ZERO;
    let mut m_ball = D::Ang::ZERO;
    for e in entries.iter_mut() {
        let Some((nw, pw)) = now.planes[e.wall as usize] else {
            unreachable!("plane_contacts is called for planes only");
        };
        let h = Wall::<D>::plane_hit(nw, pw, ball.x);
        if h.distance < ball.r {
            let sums = (&mut f_ball, &mut m_ball);
            let hit = (h.point, h.distance);
            touching_wall(b, ball, now, e, hit, false, p, watch, &mut [0.0; 4], sums);
        } else {
            forget_wall(e);
        }
    }
    (f_ball, m_ball)
}

/// One touching wall contact (or, with `opening`, one that has just opened, for the energy
/// ledger) at closest point `cp`, `dist` from the ball's centre: its force and moment on the
/// ball added to `sums`, the entry's force and point written.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn touching_wall<D: Dim>(
    b: usize,
    ball: &BallNow<D>,
    now: &WallsNow<D>,
    e: &mut WallContact<D>,
    (cp, dist): (D::Vector, f64),
    opening: bool,
    p: &ForceParams<D>,
    watch: &mut OverlapWatch,
    en: &mut [f64; 4],
    (f_ball, m_ball): (&mut D::Vector, &mut D::Ang),
) {
    let (x, r, m_b) = (ball.x, ball.r, ball.m);
    let wall = &now.walls[e.wall as usize];
    let n = if dist > 0.0 {
        (cp - x) / dist
    } else {
        D::Vector::from3([0.0, 0.0, -1.0])
    };
    let a = cp - x;
    let vb = ball.v + D::cross_av(ball.w, a);
    // Velocity of the wall's material point that is at cp now (t + Δt), taken at mid-step
    // t + ½Δt like the ball's velocity: for a spinning wall that point was at
    // cp − ½Δt ω×(cp − c), so subtract ½Δt ω×(ω×(cp − c)). Without this the relative
    // velocity of a body riding a turntable is off by ½Δt ω² r and it creeps.
    let vw = wall.velocity_at(cp)
        - D::cross_av(
            wall.spin_now,
            D::cross_av(wall.spin_now, cp - wall.center()),
        ) * (0.5 * p.dt);
    let gap = dist - r;
    let ps = PairState::<D> {
        n,
        gap,
        r1: r,
        r2: f64::INFINITY,
        mass: m_b,
        vc: vw - vb,
        dw: wall.spin_now - ball.w,
        spin_n: 0.5 * D::twist(ball.w + wall.spin_now, n),
    };
    let fast = now.linear.as_ref().filter(|_| !e.hist.is_bonded());
    let f = if let Some(t) = fast {
        // The specialised law: no energies (so no opening contact), no rolling moment (the
        // composed law's zero taken from the moment would change no bit: x − (+0) is x).
        let l = t.get(ball.mat, wall.material);
        let (vc, spin_n) = (ps.vc, ps.spin_n);
        let f = linear_force::<D>(
            l,
            n,
            gap,
            r,
            f64::INFINITY,
            vc,
            spin_n,
            || m_b,
            &mut e.hist,
            p.dt,
        );
        *m_ball += D::cross_vv(a, -f);
        f
    } else {
        let model = p.models.get(ball.mat, wall.material);
        let o = evaluate(model, &ps, &mut e.hist, &mut e.extra, p.dt, p.energy);
        if opening {
            en[1] += o.e_dash;
            e.force = D::Vector::ZERO;
            return;
        }
        *m_ball += D::cross_vv(a, -o.f) - o.m;
        if p.energy {
            en[0] += o.e_slip;
            en[1] += o.e_dash;
            en[2] += o.e_strain;
            // Work of the wall on the ball: force on ball · wall velocity × dt.
            en[3] += (-o.f).dot(vw) * p.dt;
        }
        o.f
    };
    // f acts on the wall; the ball gets the opposite.
    *f_ball -= f;
    e.force = f;
    e.point = cp;
    let ratio = -gap / r;
    if ratio > watch.ratio {
        *watch = OverlapWatch {
            ratio,
            ball: b,
            with_wall: true,
        };
    }
}

/// The force pass's per-ball copies as the gather sees them, and what it does with them.
pub(crate) struct Mirrors<'a, D: Dim> {
    pub xr: &'a mut [(D::Vector, f64)],
    pub kin: &'a mut [Kin<D>],
    /// The copies hold a drift that the ball arrays have not taken (position, half-step
    /// velocities); the gather makes them take it.
    pub commit: bool,
    /// Some((Δt, reference positions)): after the second half kick, do the next cycle's
    /// first half kick and drift into the copies (not the ball arrays), measuring the
    /// largest squared displacement from the reference positions (when there is one per ball).
    /// Such a gather defers the ball arrays' end state (see [`gather`]).
    pub drift: Option<(f64, &'a [D::Vector])>,
    /// Per wall-touching ball (at the index of its first wall entry): the wall force and
    /// moment of the last gather with `drift`, and its Σ|F| once the wall contacts were added
    /// (the sum as it ran, so that a replay has its bits), which a replay takes instead of
    /// evaluating the wall contacts (whose histories have advanced) again.
    pub wall_sums: &'a mut Vec<WallSum<D>>,
    /// Redo the last gather, which had `drift`, without it: the error path of a fused cycle.
    pub replay: bool,
    /// With `commit` and `drift`, on the gather for spheres ([`sphere_gather`]): the ball
    /// arrays do not take the held drift's positions and half-step velocities, as no error
    /// can follow this gather (see [`BOUND`]) and nothing else
    /// reads them before the chain's last gather or a list rebuild writes them from the copies.
    /// Three streams fewer to write.
    pub defer: bool,
    /// With `defer`: which per-ball constants are known to be unused, so that the gather
    /// need not read them.
    pub unused: Unused,
}

/// Per-ball constants that every ball has at their neutral value, or that follow from other
/// numbers the gather holds (measured when a chain of fused cycles begins; nothing changes
/// them inside one). A deferring gather does not read those arrays: the gather is bound by
/// the bytes it moves per ball, not by its instructions, and these are 41 of them.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Unused {
    /// Every applied force is +0.0 in each component, bit for bit, so adding a zero register
    /// instead gives the same bits.
    pub applied: bool,
    /// No local damping coefficient is above zero, so no ball takes local damping.
    pub damping: bool,
    /// No ball has a fixed degree of freedom.
    pub fixity: bool,
    /// Every ball's moment of inertia is that of a solid ball of its mass and radius,
    /// `D::INERTIA_FACTOR · m · r · r` evaluated left to right, bit for bit, so forming it
    /// from the mass and radius the gather has at hand gives the same bits.
    pub solid_inertia: bool,
}

/// A ball's summed wall force and moment, and its Σ|F| after them (see
/// [`Mirrors::wall_sums`]).
pub(crate) type WallSum<D> = (<D as Dim>::Vector, <D as Dim>::Ang, f64);

/// What [`gather_block`] reads and writes: the ball arrays (taken out of `Balls` for the
/// pass), the force pass's copies, and the switches.
struct GatherViews<'a, D: Dim> {
    xr: SharedMut<(D::Vector, f64)>,
    kin: SharedMut<Kin<D>>,
    pos: SharedMut<D::Vector>,
    vel: SharedMut<D::Vector>,
    spin: SharedMut<D::Ang>,
    force: SharedMut<D::Vector>,
    moment: SharedMut<D::Ang>,
    sides: SharedMut<u16>,
    mag: SharedMut<f64>,
    walls_of: SharedMut<WallContact<D>>,
    wall_sums: SharedMut<WallSum<D>>,
    energy: SharedMut<[f64; 5]>,
    /// The number of balls (the taken arrays are missing from `balls`).
    n: usize,
    /// The constant per-ball numbers (radius, mass, inertia, material, damping, fixity,
    /// applied force).
    balls: &'a Balls<D>,
    contacts: &'a BallContacts<D>,
    wstart: &'a [u32],
    walls: &'a WallsNow<'a, D>,
    p: &'a ForceParams<'a, D>,
    /// Δt of the next drift and the reference positions (with `DRIFT`).
    drift: (f64, &'a [D::Vector]),
    /// As [`Mirrors::replay`].
    replay: bool,
    /// As [`Mirrors::defer`].
    defer: bool,
    /// As [`Mirrors::unused`] where `defer`, else nothing unused.
    unused: Unused,
}

/// sign(f v) for local damping, 0 where f v = 0. (Formed without a branch: the sign of f v
/// is unpredictable from one ball to the next.)
#[inline(always)]
fn damping_sign(f: f64, v: f64) -> f64 {
    let fv = f * v;
    ((fv > 0.0) as i32 - (fv < 0.0) as i32) as f64
}

/// Cundall's local damping of a force component f acting with velocity component v:
/// f (1 − α sign(f v)), given `c` = (1 − α, 1 + α) ([`damping_factors`]). The factor is
/// picked, not formed: 1 − α·1 is 1 − α, 1 − α·(−1) is 1 + α and 1 − α·0 is 1, each exactly,
/// so the bits are those of the formula.
#[inline(always)]
fn damped(f: f64, v: f64, c: (f64, f64)) -> f64 {
    let fv = f * v;
    let k = if fv > 0.0 { c.0 } else { 1.0 };
    f * if fv < 0.0 { c.1 } else { k }
}

/// The two factors of [`damped`] for a coefficient α (1 − α·(−1) is 1 + α exactly).
#[inline(always)]
fn damping_factors(alpha: f64) -> (f64, f64) {
    (1.0 - alpha, 1.0 + alpha)
}

/// Which factor [`damped`] takes in each degree of freedom of a ball whose force f and
/// moment m act with velocities v and w ([`crate::Balls`]' `damping_sides`): for
/// translational degree k, bit k where f_k v_k > 0 (the factor 1 − α) and bit N + k where
/// f_k v_k < 0 (1 + α); for rotational degree k likewise from bit 2N, `DOF` bits each.
/// Neither bit (a zero or a NaN product): the factor 1.
#[inline(always)]
pub(crate) fn damping_sides<D: Dim>(f: D::Vector, v: D::Vector, m: D::Ang, w: D::Ang) -> u16 {
    let (n, dof) = (D::N, <D::Ang as Vector>::DOF);
    let mut s = 0u16;
    for k in 0..n {
        let fv = f.comp(k) * v.comp(k);
        s |= ((fv > 0.0) as u16) << k | ((fv < 0.0) as u16) << (n + k);
    }
    for k in 0..dof {
        let mw = m.comp(k) * w.comp(k);
        s |= ((mw > 0.0) as u16) << (2 * n + k) | ((mw < 0.0) as u16) << (2 * n + dof + k);
    }
    s
}

/// The factor of [`damped`] that `sides` holds at bits `gt` and `lt`.
#[inline(always)]
fn side_factor(sides: u16, gt: usize, lt: usize, c: (f64, f64)) -> f64 {
    if sides >> lt & 1 != 0 {
        c.1
    } else if sides >> gt & 1 != 0 {
        c.0
    } else {
        1.0
    }
}

/// A ball's damped accelerations from its summed force f and moment m, mass, inertia, local
/// damping coefficient α, fixity and damping sides ([`damping_sides`]), with the operations
/// and so the bits of the gathers: f_k times the factor (picked as [`damped`] picks it),
/// divided by the mass (the inertia), zero in a fixed degree of freedom. The gathers store
/// f, m and the sides; the next cycle's first half kick forms the accelerations again from
/// them.
#[inline(always)]
pub(crate) fn acceleration<D: Dim>(
    f: D::Vector,
    m: D::Ang,
    (mass, inertia): (f64, f64),
    alpha: f64,
    fix: crate::balls::Fixity,
    sides: u16,
) -> (D::Vector, D::Ang) {
    let (n, dof) = (D::N, <D::Ang as Vector>::DOF);
    let (mut fd, mut md) = (f, m);
    if alpha > 0.0 {
        let c = damping_factors(alpha);
        for k in 0..n {
            fd.set_comp(k, f.comp(k) * side_factor(sides, k, n + k, c));
        }
        for k in 0..dof {
            let (gt, lt) = (2 * n + k, 2 * n + dof + k);
            md.set_comp(k, m.comp(k) * side_factor(sides, gt, lt, c));
        }
    }
    let mut a = fd / mass;
    let mut aw = md / inertia;
    if fix != 0 {
        for k in 0..n {
            if fix & (1 << k) != 0 {
                a.set_comp(k, 0.0);
            }
        }
        for k in 0..dof {
            if fix & (1 << (n + k)) != 0 {
                aw.set_comp(k, 0.0);
            }
        }
    }
    (a, aw)
}

/// A gather loop over a range of balls.
///
/// # Safety
/// An AVX2 loop ([`gather_avx2`]) may be called only where the processor has AVX2.
type GatherLoop<D> = unsafe fn(&GatherViews<'_, D>, std::ops::Range<usize>) -> Gathered;

/// What a gather loop reports.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Gathered {
    /// The worst wall overlap.
    pub watch: OverlapWatch,
    /// The first ball that is not finite.
    pub bad: Option<usize>,
    /// The largest squared displacement of the next drift from the reference positions
    /// (0 where the gather was given none).
    pub max_d2: f64,
    /// Whether that drift and the balls' constant numbers are known to lie within [`BOUND`]
    /// (only the gather for spheres measures them; false elsewhere).
    pub bounded: bool,
    /// The largest squared half-step velocity of the next drift (only the gather for
    /// spheres measures it, when given no reference positions, for [`crate::world`]'s
    /// travel bound; 0 elsewhere).
    pub max_v2: f64,
}

impl Gathered {
    /// The report of a loop that measures neither the bounds nor the speeds.
    #[inline(always)]
    fn of_plain((watch, bad, max_d2): (OverlapWatch, Option<usize>, f64)) -> Gathered {
        Gathered {
            watch,
            bad,
            max_d2,
            bounded: false,
            max_v2: 0.0,
        }
    }

    /// Two blocks' reports as one: NaNs are ignored by the maxima, as in the loops.
    fn join(self, o: Gathered) -> Gathered {
        Gathered {
            watch: worse(self.watch, o.watch),
            bad: self.bad.or(o.bad),
            max_d2: self.max_d2.max(o.max_d2),
            bounded: self.bounded && o.bounded,
            max_v2: self.max_v2.max(o.max_v2),
        }
    }
}

impl Default for Gathered {
    fn default() -> Self {
        Gathered {
            watch: OverlapWatch::default(),
            bad: None,
            max_d2: 0.0,
            bounded: true,
            max_v2: 0.0,
        }
    }
}

/// Whether [`gather`] runs the loop for spheres in AVX2 registers ([`gather3`]), which takes
/// the wall contacts from [`WallPass`].
pub(crate) fn sphere_gather<D: Dim>(p: &ForceParams<D>) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !p.energy
            && !p.plain_gather
            && std::any::TypeId::of::<D>() == std::any::TypeId::of::<crate::math::D3>()
            && is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = p;
        false
    }
}

/// Whether [`gather`] runs a loop in vector registers, for spheres ([`gather3`]) or discs
/// ([`gather2`]): then the pair pass runs the wall contacts ([`WallPass`]), and the gather
/// may defer ([`Mirrors::defer`]).
pub(crate) fn vector_gather<D: Dim>(p: &ForceParams<D>) -> bool {
    sphere_gather(p) || disc_gather(p)
}

/// Whether [`gather`] runs the loop for discs in SSE registers ([`gather2`]).
fn disc_gather<D: Dim>(p: &ForceParams<D>) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !p.energy
            && !p.plain_gather
            && std::any::TypeId::of::<D>() == std::any::TypeId::of::<crate::math::D2>()
            && is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = p;
        false
    }
}

/// The gather loop for the mirrors' switches, compiled for AVX2 where the processor has it.
fn gather_loop<D: Dim, const ENERGY: bool, const MAG: bool>(
    commit: bool,
    drift: bool,
    spheres: bool,
    discs: bool,
) -> GatherLoop<D> {
    #[cfg(target_arch = "x86_64")]
    if spheres {
        return match (commit, drift) {
            (false, false) => gather_spheres::<D, MAG, false, false>,
            (false, true) => gather_spheres::<D, MAG, false, true>,
            (true, false) => gather_spheres::<D, MAG, true, false>,
            (true, true) => gather_spheres::<D, MAG, true, true>,
        };
    }
    #[cfg(target_arch = "x86_64")]
    if discs && !ENERGY {
        return match (commit, drift) {
            (false, false) => gather_discs::<D, MAG, false, false>,
            (false, true) => gather_discs::<D, MAG, false, true>,
            (true, false) => gather_discs::<D, MAG, true, false>,
            (true, true) => gather_discs::<D, MAG, true, true>,
        };
    }
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx2") {
        return match (commit, drift) {
            (false, false) => gather_avx2::<D, ENERGY, MAG, false, false>,
            (false, true) => gather_avx2::<D, ENERGY, MAG, false, true>,
            (true, false) => gather_avx2::<D, ENERGY, MAG, true, false>,
            (true, true) => gather_avx2::<D, ENERGY, MAG, true, true>,
        };
    }
    match (commit, drift) {
        (false, false) => gather_plain::<D, ENERGY, MAG, false, false>,
        (false, true) => gather_plain::<D, ENERGY, MAG, false, true>,
        (true, false) => gather_plain::<D, ENERGY, MAG, true, false>,
        (true, true) => gather_plain::<D, ENERGY, MAG, true, true>,
    }
}

/// [`gather3::gather_block`], the gather for spheres in AVX2 registers.
///
/// # Safety
/// D must be [`crate::math::D3`] and the processor must have AVX2.
#[cfg(target_arch = "x86_64")]
unsafe fn gather_spheres<D: Dim, const M: bool, const C: bool, const R: bool>(
    g: &GatherViews<'_, D>,
    range: std::ops::Range<usize>,
) -> Gathered {
    // SAFETY: D is D3 (the caller's condition), so the views have D3's types.
    let g3 = &*(g as *const GatherViews<'_, D> as *const GatherViews<'_, crate::math::D3>);
    gather3::gather_block::<M, C, R>(g3, range)
}

/// [`gather2::gather_block`], the gather for discs in SSE registers.
///
/// # Safety
/// D must be [`crate::math::D2`] and the processor must have AVX2.
#[cfg(target_arch = "x86_64")]
unsafe fn gather_discs<D: Dim, const M: bool, const C: bool, const R: bool>(
    g: &GatherViews<'_, D>,
    range: std::ops::Range<usize>,
) -> Gathered {
    // SAFETY: D is D2 (the caller's condition), so the views have D2's types.
    let g2 = &*(g as *const GatherViews<'_, D> as *const GatherViews<'_, crate::math::D2>);
    gather2::gather_block::<M, C, R>(g2, range)
}

/// [`gather_block`] as compiled for any x86-64 (or other) processor.
///
/// # Safety
/// None beyond the views' own (a plain `unsafe fn` to share the loop's pointer type).
unsafe fn gather_plain<D: Dim, const E: bool, const M: bool, const C: bool, const R: bool>(
    g: &GatherViews<'_, D>,
    range: std::ops::Range<usize>,
) -> Gathered {
    Gathered::of_plain(gather_block::<D, E, M, C, R>(g, range))
}

/// [`gather_block`] compiled with AVX2's three-operand instructions and wider registers: the
/// same IEEE operations in the same order (nothing is fused: Rust does not contract), so the
/// same bits, in fewer instructions.
///
/// # Safety
/// The processor must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gather_avx2<D: Dim, const E: bool, const M: bool, const C: bool, const R: bool>(
    g: &GatherViews<'_, D>,
    range: std::ops::Range<usize>,
) -> Gathered {
    Gathered::of_plain(gather_block::<D, E, M, C, R>(g, range))
}

/// The arrays a gather loop reads per ball, cut to its range, so that their bound checks
/// fold into the loop's.
struct BlockArrays<'a, D: Dim> {
    radius: &'a [f64],
    mass: &'a [f64],
    inertia: &'a [f64],
    material: &'a [u16],
    applied: &'a [D::Vector],
    damp: &'a [f64],
    /// Every ball's coefficient where `damp` is empty.
    damp_all: f64,
    fixity: &'a [u8],
    /// Per ball and one past the last: the first of its shares from earlier blocks.
    xstart: &'a [u32],
    /// Per ball and one past the last: its first wall entry (empty without wall contacts).
    wstart: &'a [u32],
    /// The reference positions of the next drift (empty without `drift` or without them).
    refp: &'a [D::Vector],
}

impl<'a, D: Dim> BlockArrays<'a, D> {
    /// The local damping coefficient of the range's ball o.
    #[inline(always)]
    fn damping(&self, o: usize) -> f64 {
        match self.damp.get(o) {
            Some(&a) => a,
            None => self.damp_all,
        }
    }

    /// What the loops in vector registers rely on, so that their indices need no check of
    /// their own: every per-ball array cut to the `len` balls of the range, the shares from
    /// earlier blocks within the `out` slots, the wall starts there with `walls`, and the
    /// reference positions there with `refp` (or not at all).
    #[inline(always)]
    fn assert_cut(&self, len: usize, out: usize, walls: bool, refp: bool) {
        assert!(self.xstart.len() == len + 1 && self.xstart[len] as usize <= out);
        assert!((self.damp.len() == len || self.damp.is_empty()) && self.fixity.len() == len);
        assert!(self.inertia.len() == len || self.inertia.is_empty());
        assert!(self.applied.len() == len || self.applied.is_empty());
        assert!(self.radius.len() == len && self.mass.len() == len);
        assert!(self.material.len() == len);
        assert!(!walls || self.wstart.len() == len + 1);
        assert!(!refp || self.refp.len() == len);
    }

    fn of(g: &GatherViews<'a, D>, range: std::ops::Range<usize>, drift: bool) -> Self {
        let (b, n, end) = (g.balls, g.n, range.end);
        BlockArrays {
            radius: &b.radius[range.clone()],
            mass: &b.mass[range.clone()],
            inertia: if b.inertia.is_empty() {
                &[]
            } else {
                &b.inertia[range.clone()]
            },
            material: &b.material[range.clone()],
            applied: if b.applied_force.is_empty() {
                &[]
            } else {
                &b.applied_force[range.clone()]
            },
            damp: if b.damp.is_empty() {
                &[]
            } else {
                &b.damp[range.clone()]
            },
            damp_all: b.damp_all,
            fixity: &b.fixity[range.clone()],
            xstart: &g.contacts.xstart[range.start..end + 1],
            wstart: if g.wstart.len() == n + 1 {
                &g.wstart[range.start..end + 1]
            } else {
                &[]
            },
            refp: if drift && g.drift.1.len() == n {
                &g.drift.1[range]
            } else {
                &[]
            },
        }
    }
}

/// The gather of balls `range` (see [`gather`]); `ENERGY`, `MAG`: as the force parameters'
/// `energy` and `magnitudes`; `COMMIT`, `DRIFT`: as the mirrors' `commit` and `drift`.
#[inline(always)]
fn gather_block<
    D: Dim,
    const ENERGY: bool,
    const MAG: bool,
    const COMMIT: bool,
    const DRIFT: bool,
>(
    g: &GatherViews<'_, D>,
    range: std::ops::Range<usize>,
) -> (OverlapWatch, Option<usize>, f64) {
    let (p, c, n) = (g.p, g.contacts, g.n);
    let have_walls = g.wstart.len() == n + 1;
    let have_ref = g.drift.1.len() == n;
    let mut watch = OverlapWatch::default();
    let mut bad = None;
    let mut max_d2 = 0.0f64;
    let (lo, len) = (range.start, range.len());
    let ba = BlockArrays::of(g, range, DRIFT);
    for o in 0..len {
        let b = lo + o;
        // SAFETY (all accesses through the views): index b belongs to this task.
        // With `COMMIT`, the mirrors hold this cycle's drift, which the ball arrays take now:
        // the same values the drift pass would have written. (With `DRIFT` too, the
        // velocities are these half-step ones until the chain's last gather: see [`gather`].)
        // (The copies also hold the radius, mass and material: three streams fewer to read.)
        let (x, v, w, r, mb, mat) = if COMMIT {
            unsafe {
                let (x, r) = *g.xr.get(b);
                let k = &*g.kin.get(b);
                *g.pos.get(b) = x;
                if DRIFT {
                    *g.vel.get(b) = k.vel;
                    *g.spin.get(b) = k.spin;
                }
                (x, k.vel, k.spin, r, k.mass, k.material as u16)
            }
        } else {
            let (x, v, w) = unsafe { (*g.pos.get(b), *g.vel.get(b), *g.spin.get(b)) };
            (x, v, w, ba.radius[o], ba.mass[o], ba.material[o])
        };
        // SAFETY: as above.
        let (mut f, mut m) = unsafe { (*g.force.get(b), *g.moment.get(b)) };
        let mut mag = if MAG { unsafe { *g.mag.get(b) } } else { 0.0 };
        // Shares from pairs whose first ball lies in an earlier block, in pair order.
        for s in &c.out[ba.xstart[o] as usize..ba.xstart[o + 1] as usize] {
            f += s.f;
            m += s.tj;
            if MAG {
                mag += s.f.norm();
            }
        }
        let mut en = [0.0f64; 4];
        if have_walls {
            let (s, e) = (ba.wstart[o] as usize, ba.wstart[o + 1] as usize);
            if e > s && g.replay {
                // SAFETY: ball b owns slot s.
                let (fw, mw, mag_after) = unsafe { *g.wall_sums.get(s) };
                f += fw;
                m += mw;
                if MAG {
                    mag = mag_after;
                }
            } else if e > s {
                // SAFETY: ball b owns entries s..e.
                let ents = unsafe { g.walls_of.range(s, e) };
                let ball = BallNow {
                    x,
                    r,
                    m: mb,
                    v,
                    w,
                    mat,
                };
                let (fw, mw) = ball_wall_contacts(b, &ball, g.walls, ents, p, &mut watch, &mut en);
                f += fw;
                m += mw;
                if MAG {
                    for q in ents.iter() {
                        mag += q.force.norm();
                    }
                }
                if DRIFT {
                    // SAFETY: ball b owns slot s.
                    unsafe { *g.wall_sums.get(s) = (fw, mw, mag) };
                }
            }
        }
        // (No applied forces: zeros, as the array of them held.)
        let fa = ba.applied.get(o).copied().unwrap_or(D::Vector::ZERO);
        let fg = p.gravity * mb + fa;
        f += fg;
        if MAG {
            mag += fg.norm();
        }
        // SAFETY: index b is written only by this task.
        if !DRIFT {
            unsafe {
                *g.force.get(b) = f;
                *g.moment.get(b) = m;
                if MAG {
                    *g.mag.get(b) = mag;
                }
            }
        }
        // Local damping per degree of freedom: F_i (1 − α sign(F_i v_i)).
        let alpha = ba.damping(o);
        let sides = if alpha > 0.0 {
            damping_sides::<D>(f, v, m, w)
        } else {
            0
        };
        // (No inertias stored: every ball's is a solid one's, formed as `Balls::add` does.)
        let inertia = match ba.inertia.get(o) {
            Some(&i) => i,
            None => D::INERTIA_FACTOR * mb * r * r,
        };
        let (a, aw) = acceleration::<D>(f, m, (mb, inertia), alpha, ba.fixity[o], sides);
        let (vn, wn) = if p.kick != 0.0 {
            (v + a * p.kick, w + aw * p.kick)
        } else {
            (v, w)
        };
        // SAFETY: index b is written only by this task.
        if !DRIFT {
            unsafe {
                *g.sides.get(b) = sides;
                *g.vel.get(b) = vn;
                *g.spin.get(b) = wn;
            }
        }
        // A sum of all the numbers is finite when they all are (but for an overflow of the
        // sum itself, which the exact test then clears).
        let all = x.sum_all() + vn.sum_all() + wn.sum_all();
        if bad.is_none()
            && !all.is_finite()
            && !(x.is_finite_vec() && vn.is_finite_vec() && wn.is_finite_vec())
        {
            bad = Some(b);
        }
        if DRIFT {
            // The next cycle's first half kick and drift, as the drift pass does them, into
            // the mirrors only: the ball arrays keep this cycle's end state until the next
            // gather (or a list rebuild) takes them over.
            let dt = g.drift.0;
            let h = 0.5 * dt;
            let vh = vn + a * h;
            let wh = wn + aw * h;
            let xn = x + vh * dt;
            // SAFETY: index b is written only by this task.
            unsafe {
                *g.xr.get(b) = (xn, r);
                *g.kin.get(b) = Kin::new(vh, wh, mb, mat);
            }
            if have_ref {
                max_d2 = max_d2.max((xn - ba.refp[o]).norm2());
            }
        }
        if ENERGY {
            let mut e_loc = 0.0;
            if alpha > 0.0 {
                // Work of the damping force F_d = −α|F_k| sign(v_k): it acts in this cycle's
                // second half kick and the next cycle's first, so its work is exactly
                // F_d·v(t)Δt with the full-step velocity v(t) = v(t−½Δt) + ½Δt a(t) (the
                // sign is taken with the half-step velocity, as in PFC). Booking it with the
                // half-step velocity is wrong by O(Δt) per oscillation.
                for k in 0..D::N {
                    let (fk, vk) = (f.comp(k), v.comp(k));
                    let s = damping_sign(fk, vk);
                    e_loc += alpha * s * fk * (vk + 0.5 * p.dt * a.comp(k));
                }
                for k in 0..<D::Ang as Vector>::DOF {
                    let (mk, wk) = (m.comp(k), w.comp(k));
                    let s = damping_sign(mk, wk);
                    e_loc += alpha * s * mk * (wk + 0.5 * p.dt * aw.comp(k));
                }
            }
            // Local damping dissipates α|F_k v_k| per unit time in each degree of freedom.
            // SAFETY: index b is written only by this task.
            unsafe { *g.energy.get(b) = [en[0], en[1], en[2], en[3], e_loc * p.dt] };
        }
    }
    (watch, bad, max_d2)
}

/// The wall contacts of every ball that has some, for the gather for spheres
/// ([`sphere_gather`]), which takes their sums from `wall_sums` (at each ball's first wall
/// entry). Each ball's contacts are evaluated as the plain gather does them, from the force
/// pass's copies (which hold the ball's state of this cycle). The pair pass runs them in its
/// block tasks, each block's after its pairs: the two write different records, and one
/// parallel region instead of two spares a fork and join per cycle and lets the work of
/// the few blocks that hold the wall-touching balls (the bottom layers, in a grid-ordered
/// packing) be balanced against the pairs of the others. Done before the gather so that the
/// gather knows beforehand whether a wall overlap ends the cycle. (The Σ|F| of a sum is
/// left at 0: the gather for spheres adds the entries' magnitudes itself.)
pub(crate) struct WallPass<'a, D: Dim> {
    start: &'a [u32],
    ents: SharedMut<WallContact<D>>,
    sums: SharedMut<WallSum<D>>,
    walls: WallsNow<'a, D>,
    /// The plane contacts of spheres four at a time, where the processor and the law allow.
    #[cfg(target_arch = "x86_64")]
    planes4: Option<simd::planes::Planes>,
    /// Whether the processor has AVX2 (the other contacts then take an AVX2 build).
    #[cfg(target_arch = "x86_64")]
    avx2: bool,
}

/// What [`WallPass`] is made from: the wall contacts, the walls and the per-entry sums.
pub(crate) type WallInputs<'a, D> = (
    &'a mut WallContacts<D>,
    &'a [Wall<D>],
    &'a mut Vec<WallSum<D>>,
);

impl<'a, D: Dim> WallPass<'a, D> {
    /// None when no ball has a wall contact.
    fn new(
        (wc, walls, wall_sums): WallInputs<'a, D>,
        p: &ForceParams<D>,
        n: usize,
    ) -> Option<Self> {
        wall_sums.resize(wc.entries.len(), (D::Vector::ZERO, D::Ang::ZERO, 0.0));
        if wc.start.len() != n + 1 || wc.entries.is_empty() {
            return None;
        }
        let now = WallsNow::new(walls, p);
        #[cfg(target_arch = "x86_64")]
        let planes4 = (std::any::TypeId::of::<D>() == std::any::TypeId::of::<crate::math::D3>()
            && simd::available()
            && now.plane_path)
            .then(|| now.linear.as_ref().and_then(simd::SimdTable::new))
            .flatten()
            .map(|t| {
                // SAFETY: D is D3 (checked above).
                let w3 = unsafe { &*(walls as *const [Wall<D>] as *const [Wall<crate::math::D3>]) };
                simd::planes::Planes::new(t, w3)
            });
        Some(WallPass {
            start: &wc.start,
            ents: SharedMut::new(&mut wc.entries),
            sums: SharedMut::new(wall_sums.as_mut_slice()),
            walls: now,
            #[cfg(target_arch = "x86_64")]
            planes4,
            #[cfg(target_arch = "x86_64")]
            avx2: is_x86_feature_detected!("avx2"),
        })
    }

    /// The balls of lo..hi that have wall candidates, each with the range of its entries.
    /// Most balls have none: runs of eight such balls are passed over at once.
    fn candidates(&self, lo: usize, hi: usize) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        let st = &self.start[lo..=hi];
        let mut o = 0;
        std::iter::from_fn(move || {
            while o < hi - lo {
                if o + 8 <= hi - lo && st[o] == st[o + 8] {
                    o += 8;
                    continue;
                }
                let (b, s, e) = (lo + o, st[o] as usize, st[o + 1] as usize);
                o += 1;
                if e > s {
                    return Some((b, s, e));
                }
            }
            None
        })
    }

    /// The wall contacts of balls lo..hi; returns their worst overlap and whether every sum
    /// lies within [`BOUND`].
    ///
    /// # Safety
    /// Balls lo..hi (their wall entries and sums) must belong to the calling task alone.
    #[inline(never)]
    unsafe fn run(
        &self,
        xr: &[(D::Vector, f64)],
        kin: &[Kin<D>],
        p: &ForceParams<D>,
        lo: usize,
        hi: usize,
    ) -> (OverlapWatch, bool) {
        #[cfg(target_arch = "x86_64")]
        if let Some(pl) = &self.planes4 {
            // SAFETY: `planes4` is made for D3 alone (so the views have D3's types) where the
            // processor has AVX2; balls lo..hi are this task's (the caller's condition).
            return simd::planes::run(
                &*(self as *const Self as *const WallPass<'_, crate::math::D3>),
                pl,
                &*(xr as *const [(D::Vector, f64)] as *const [(glam::DVec3, f64)]),
                &*(kin as *const [Kin<D>] as *const [Kin<crate::math::D3>]),
                &*(p as *const ForceParams<D> as *const ForceParams<crate::math::D3>),
                lo,
                hi,
            );
        }
        let mut watch = OverlapWatch::default();
        let mut bounded = true;
        for (b, s, e) in self.candidates(lo, hi) {
            let (fw, mw) = self.one_ball(b, s..e, xr, kin, p, &mut watch);
            bounded &= within_bound(fw) && within_bound(mw);
            *self.sums.get(s) = (fw, mw, 0.0);
        }
        (watch, bounded)
    }

    /// Ball b's wall contacts (its entries `ents`) by the scalar path; returns its wall force
    /// and moment.
    ///
    /// # Safety
    /// Ball b's entries must belong to the calling task alone.
    #[inline]
    unsafe fn one_ball(
        &self,
        b: usize,
        ents: std::ops::Range<usize>,
        xr: &[(D::Vector, f64)],
        kin: &[Kin<D>],
        p: &ForceParams<D>,
        watch: &mut OverlapWatch,
    ) -> (D::Vector, D::Ang) {
        let (x, r) = xr[b];
        let k = &kin[b];
        let ball = BallNow {
            x,
            r,
            m: k.mass,
            v: k.vel,
            w: k.spin,
            mat: k.material as u16,
        };
        let ents = self.ents.range(ents.start, ents.end);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: AVX2 is present (`avx2`).
            return one_ball_walls_avx2(b, &ball, &self.walls, ents, p, watch);
        }
        one_ball_walls(b, &ball, &self.walls, ents, p, watch)
    }
}

/// [`one_ball_walls`] compiled for AVX2, with the contacts' geometry and laws inlined (as
/// [`pair_block_avx2`]: the same operations, so the same bits, in fewer instructions).
///
/// # Safety
/// AVX2 must be present.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn one_ball_walls_avx2<D: Dim>(
    b: usize,
    ball: &BallNow<D>,
    walls: &WallsNow<D>,
    ents: &mut [WallContact<D>],
    p: &ForceParams<D>,
    watch: &mut OverlapWatch,
) -> (D::Vector, D::Ang) {
    let mut en = [0.0; 4];
    ball_wall_contacts(b, ball, walls, ents, p, watch, &mut en)
}

/// One ball's wall contacts for [`WallPass`], kept out of its scan.
#[inline(never)]
fn one_ball_walls<D: Dim>(
    b: usize,
    ball: &BallNow<D>,
    walls: &WallsNow<D>,
    ents: &mut [WallContact<D>],
    p: &ForceParams<D>,
    watch: &mut OverlapWatch,
) -> (D::Vector, D::Ang) {
    let mut en = [0.0; 4];
    ball_wall_contacts(b, ball, walls, ents, p, watch, &mut en)
}

/// Gather: per ball, in a fixed order, sum pair outputs and wall contacts, add body forces and
/// apply local damping, giving the damped accelerations; then, with `p.kick` > 0, the second
/// half kick v += a·kick (fused here to spare a pass over the balls), and, as `mirrors` ask,
/// the take-over of a drift held in the copies and the next cycle's drift. Returns the worst
/// wall overlap, the first ball whose position or velocities are not finite, and the largest
/// squared displacement of that next drift (0 without one); (when tracking) fills per-ball
/// energies.
///
/// A gather with that next drift (one inside a chain of fused cycles) defers the end state:
/// the ball arrays take only the drift the copies held (position and the
/// half-step velocities), and keep the force pass's sums in `force` and `moment`; the
/// accelerations, summed forces and end velocities stay in the copies' next drift alone. So
/// the balls' arrays are streamed once less per cycle. The chain's last gather (no next
/// drift) writes the end state whole. Should a deferring gather end in error, a replay
/// (`mirrors.replay`, without the drift) writes the end state that an unfused gather would
/// have: everything it reads is still in place, but for the wall contacts, whose sums it
/// takes from `mirrors.wall_sums`.
///
/// For spheres without energy tracking ([`sphere_gather`]) the loop holds each 3-vector in
/// one AVX2 register ([`gather3`]), takes the wall contacts from [`WallPass`] (run before
/// it), and, where no error can follow ([`Mirrors::defer`]), leaves the positions and
/// velocities of the ball arrays to the chain's end.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gather<D: Dim>(
    balls: &mut Balls<D>,
    c: &BallContacts<D>,
    wc: &mut WallContacts<D>,
    walls: &[Wall<D>],
    p: &ForceParams<D>,
    ball_energy: &mut Vec<[f64; 5]>,
    mirrors: Mirrors<'_, D>,
    schedule: &mut Schedule,
) -> Gathered {
    let n = balls.len();
    let Mirrors {
        xr,
        kin,
        commit,
        drift,
        wall_sums,
        replay,
        defer,
        unused,
    } = mirrors;
    let fused = commit || drift.is_some();
    let (spheres, discs) = (sphere_gather(p), disc_gather(p));
    assert!(!fused || (xr.len() == n && kin.len() == n));
    assert!(!replay || (!fused && wall_sums.len() == wc.entries.len()));
    // The loops in vector registers take their wall sums from the wall pass ([`WallPass`]),
    // and only they defer.
    assert!(!(spheres || discs) || wall_sums.len() == wc.entries.len());
    assert!(!defer || ((spheres || discs) && commit && drift.is_some()));
    if drift.is_some() {
        wall_sums.resize(wc.entries.len(), (D::Vector::ZERO, D::Ang::ZERO, 0.0));
    }
    let mut pos = std::mem::take(&mut balls.pos);
    if p.energy {
        ball_energy.resize(n, [0.0; 5]);
    }
    let mut force = std::mem::take(&mut balls.force);
    let mut moment = std::mem::take(&mut balls.moment);
    let mut sides = std::mem::take(&mut balls.damping_sides);
    let mut fmag = std::mem::take(&mut balls.force_mag);
    let mut vel = std::mem::take(&mut balls.vel);
    let mut spin = std::mem::take(&mut balls.spin);
    let now = WallsNow::new(walls, p);
    let g = GatherViews {
        xr: SharedMut::new(xr),
        kin: SharedMut::new(kin),
        pos: SharedMut::new(&mut pos),
        vel: SharedMut::new(&mut vel),
        spin: SharedMut::new(&mut spin),
        force: SharedMut::new(&mut force),
        moment: SharedMut::new(&mut moment),
        sides: SharedMut::new(&mut sides),
        mag: SharedMut::new(&mut fmag),
        walls_of: SharedMut::new(&mut wc.entries),
        wall_sums: SharedMut::new(wall_sums.as_mut_slice()),
        energy: SharedMut::new(ball_energy.as_mut_slice()),
        n,
        balls: &*balls,
        contacts: c,
        wstart: &wc.start,
        walls: &now,
        p,
        drift: drift.unwrap_or((0.0, &[])),
        replay,
        defer,
        unused: if defer { unused } else { Unused::default() },
    };
    // Each combination of switches gets its own loop, without per-ball tests of them.
    let (c, d) = (commit, drift.is_some());
    let run = match (p.energy, p.magnitudes) {
        (false, false) => gather_loop::<D, false, false>(c, d, spheres, discs),
        (false, true) => gather_loop::<D, false, true>(c, d, spheres, discs),
        (true, false) => gather_loop::<D, true, false>(c, d, spheres, discs),
        (true, true) => gather_loop::<D, true, true>(c, d, spheres, discs),
    };
    // Chunks of 512 balls, shared among the threads by their own times (`Schedule`).
    const CHUNK: usize = 512;
    let parts = schedule.run(n.div_ceil(CHUNK), Pass::Gather, |c| {
        // SAFETY: `gather_loop` picks an AVX2 loop only where the processor has AVX2.
        unsafe { run(&g, c * CHUNK..((c + 1) * CHUNK).min(n)) }
    });
    let watch = parts.into_iter().fold(Gathered::default(), Gathered::join);
    balls.pos = pos;
    balls.vel = vel;
    balls.spin = spin;
    balls.force = force;
    balls.moment = moment;
    balls.damping_sides = sides;
    balls.force_mag = fmag;
    watch
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed values, zeros of both signs and a NaN, in a fixed pseudo-random choice.
    pub(super) fn edge_values(n: usize, seed: u64) -> Vec<f64> {
        let vals = [-3.7, -1e-300, -0.0, 0.0, 2.5e-7, 1.3e5, f64::NAN, 0.9];
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                vals[(s >> 33) as usize % vals.len()]
            })
            .collect()
    }

    /// The accelerations formed again from a ball's force, moment and damping sides have
    /// the bits of the gathers' f_k (1 − α sign(f_k v_k)) / m (moments over the inertia),
    /// zero in a fixed degree of freedom, in both dimensions, for every sign of f and v,
    /// zeros of both signs and a NaN: the first half kick after a stored force evaluation
    /// is the one the stored accelerations gave.
    fn sides_give_the_gathers_accelerations<D: Dim>() {
        let (n, dof) = (D::N, <D::Ang as Vector>::DOF);
        let (mass, inertia) = (0.37, 2.9e-5);
        for case in 0..400u64 {
            let x = edge_values(2 * (n + dof), case);
            let (mut f, mut v, mut m, mut w) =
                (D::Vector::ZERO, D::Vector::ZERO, D::Ang::ZERO, D::Ang::ZERO);
            for k in 0..n {
                f.set_comp(k, x[k]);
                v.set_comp(k, x[n + k]);
            }
            for k in 0..dof {
                m.set_comp(k, x[2 * n + k]);
                w.set_comp(k, x[2 * n + dof + k]);
            }
            let alpha = [0.0, 0.1, 0.7][case as usize % 3];
            let fix = (case % (1 << (n + dof)) as u64) as crate::balls::Fixity;
            let c = damping_factors(alpha);
            let sides = damping_sides::<D>(f, v, m, w);
            let (a, aw) = acceleration::<D>(f, m, (mass, inertia), alpha, fix, sides);
            for k in 0..n {
                let fd = if alpha > 0.0 {
                    damped(f.comp(k), v.comp(k), c)
                } else {
                    f.comp(k)
                };
                let want = if fix & (1 << k) != 0 { 0.0 } else { fd / mass };
                assert_eq!(a.comp(k).to_bits(), want.to_bits(), "case {case} force {k}");
            }
            for k in 0..dof {
                let md = if alpha > 0.0 {
                    damped(m.comp(k), w.comp(k), c)
                } else {
                    m.comp(k)
                };
                let want = if fix & (1 << (n + k)) != 0 {
                    0.0
                } else {
                    md / inertia
                };
                assert_eq!(
                    aw.comp(k).to_bits(),
                    want.to_bits(),
                    "case {case} moment {k}"
                );
            }
        }
    }

    #[test]
    fn sides_give_the_gathers_accelerations_in_3d() {
        sides_give_the_gathers_accelerations::<crate::math::D3>();
    }

    #[test]
    fn sides_give_the_gathers_accelerations_in_2d() {
        sides_give_the_gathers_accelerations::<crate::math::D2>();
    }

    /// The picked damping factor gives the bits of f (1 − α sign(f v)) for every sign of f
    /// and v, zeros of both signs, and a NaN.
    #[test]
    fn damped_force_has_the_bits_of_the_formula() {
        let vals = [-3.7, -1e-300, -0.0, 0.0, 2.5e-7, 1.3e5, f64::NAN];
        for alpha in [0.0, 0.05, 0.1, 0.3, 0.7, 0.999] {
            for &f in &vals {
                for &v in &vals {
                    let want = f * (1.0 - alpha * damping_sign(f, v));
                    let got = damped(f, v, damping_factors(alpha));
                    assert_eq!(got.to_bits(), want.to_bits(), "f {f} v {v} alpha {alpha}");
                }
            }
        }
    }
}
