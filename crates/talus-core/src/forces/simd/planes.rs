//! The wall pass ([`super::super::WallPass`]) for spheres on planes, with the specialised
//! linear law four contacts at a time (AVX2).
//!
//! The scalar wall contact costs about 80 ns, most of it the law, which the pair kernel
//! does for four contacts in about the time of one. Here the balls of a block whose wall
//! candidates all lie on distinct planes, none bonded ([`super::super::plane_contacts`]'s
//! balls), have their touching candidates staged in ball order; the kernel evaluates them
//! four at a time ([`super::law4`], the pair kernel's law), and a last walk in ball order
//! adds each ball's forces and moments as the scalar loop does, writes the entries and keeps
//! the overlap watch. Every other ball takes the scalar path at its place in that walk.
//!
//! Every lane performs `touching_wall`'s IEEE operations in its order (the normal by
//! division by the distance, the wall's velocity at the contact point with the mid-step
//! correction of a spinning wall, the law with an infinite second radius), nothing fused,
//! so the bits are the scalar path's (`plane_contacts_four_at_a_time_take_the_scalar_bits`
//! in the verification tests compares whole runs, wall entries included, with the scalar
//! contacts of `composed_law_only`; the other determinism tests run it too).

use super::super::{forget_wall, within_bound, ForceParams, Kin, OverlapWatch, WallPass};
use super::{
    centres, held4, kinematics, lanes, law4, mul, pick, splat, store4, sub, Contact4, SimdTable, V,
    V3,
};
use crate::lanes::transpose_rows;
use crate::math::D3;
use crate::walls::Wall;
use glam::DVec3;
use std::arch::x86_64::*;

/// What the plane kernel needs beyond the wall pass: the law table in the kernel's form and,
/// per wall, its velocity, spin and centre now as rows of four.
pub(in crate::forces) struct Planes {
    table: SimdTable,
    rows: Vec<[[f64; 4]; 3]>,
}

impl Planes {
    pub(in crate::forces) fn new(table: SimdTable, walls: &[Wall<D3>]) -> Self {
        let row = |v: DVec3| [v.x, v.y, v.z, 0.0];
        Planes {
            table,
            rows: walls
                .iter()
                .map(|w| [row(w.velocity_now), row(w.spin_now), row(w.center())])
                .collect(),
        }
    }
}

/// The touching plane contacts of a block, in ball order, and the kernel's outputs.
#[derive(Default)]
struct PlaneStage {
    /// Per contact: ball, entry, and the closest point with the distance to it.
    ball: Vec<u32>,
    entry: Vec<u32>,
    hit: Vec<[f64; 4]>,
    /// Per group of four: force on the wall (x, y, z) and moment on the ball, lane by lane.
    out: Vec<[[f64; 4]; 6]>,
    /// Per ball with candidates, in order: the ball and how many contacts it staged
    /// (`u32::MAX`: the scalar path).
    balls: Vec<(u32, u32)>,
}

thread_local! {
    static STAGE: std::cell::RefCell<PlaneStage> = std::cell::RefCell::new(PlaneStage::default());
}

const SCALAR: u32 = u32::MAX;

/// The wall pass of balls lo..hi, as [`WallPass::run`].
///
/// # Safety
/// AVX2 must be present; balls lo..hi (their wall entries and sums) must belong to the
/// calling task alone.
#[target_feature(enable = "avx2")]
pub(in crate::forces) unsafe fn run(
    wp: &WallPass<'_, D3>,
    pl: &Planes,
    xr: &[(DVec3, f64)],
    kin: &[Kin<D3>],
    p: &ForceParams<D3>,
    lo: usize,
    hi: usize,
) -> (OverlapWatch, bool) {
    STAGE.with(|s| {
        let s = &mut *s.borrow_mut();
        stage(s, wp, xr, lo, hi);
        let n = s.ball.len();
        if n > 0 {
            // Whole groups: padding lanes repeat the last contact (same inputs, so the same
            // numbers written to the same entry again).
            for _ in n..n.next_multiple_of(4) {
                let last = n - 1;
                s.ball.push(s.ball[last]);
                s.entry.push(s.entry[last]);
                s.hit.push(s.hit[last]);
            }
            s.out.resize(n.div_ceil(4), [[0.0; 4]; 6]);
            for g in 0..n.div_ceil(4) {
                group(s, g, wp, pl, xr, kin, p.dt);
            }
        }
        finish(s, wp, xr, kin, p)
    })
}

/// Stage the touching candidates of the plane balls among lo..hi and forget the others.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn stage(
    s: &mut PlaneStage,
    wp: &WallPass<'_, D3>,
    xr: &[(DVec3, f64)],
    lo: usize,
    hi: usize,
) {
    s.ball.clear();
    s.entry.clear();
    s.hit.clear();
    s.balls.clear();
    let now = &wp.walls;
    for (b, e0, e1) in wp.candidates(lo, hi) {
        // SAFETY: ball b's entries belong to this task.
        let ents = wp.ents.range(e0, e1);
        // As `ball_wall_contacts` and `touching_wall` choose: planes alone, on distinct
        // walls, and the specialised law (no bonded contact).
        let plane = now.plane_path
            && ents
                .iter()
                .all(|e| now.planes[e.wall as usize].is_some() && !e.hist.is_bonded())
            && ents.windows(2).all(|w| w[0].wall < w[1].wall);
        if !plane {
            s.balls.push((b as u32, SCALAR));
            continue;
        }
        let (x, r) = xr[b];
        let before = s.ball.len();
        for (q, e) in ents.iter_mut().enumerate() {
            let (nw, pw) = now.planes[e.wall as usize].unwrap_or_default();
            let h = Wall::<D3>::plane_hit(nw, pw, x);
            if h.distance < r {
                s.ball.push(b as u32);
                s.entry.push((e0 + q) as u32);
                s.hit.push([h.point.x, h.point.y, h.point.z, h.distance]);
            } else {
                forget_wall(e);
            }
        }
        s.balls.push((b as u32, (s.ball.len() - before) as u32));
    }
}

/// Group g of the staged contacts: geometry as `touching_wall`, the law, the new histories
/// written, the force on the wall and the moment on the ball kept for [`finish`].
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn group(
    s: &mut PlaneStage,
    g: usize,
    wp: &WallPass<'_, D3>,
    pl: &Planes,
    xr: &[(DVec3, f64)],
    kin: &[Kin<D3>],
    dt: f64,
) {
    let q = 4 * g;
    let ub: [u32; 4] = s.ball[q..q + 4].try_into().unwrap();
    let ue: [u32; 4] = s.entry[q..q + 4].try_into().unwrap();
    let bb = ub.map(|b| b as usize);
    let t = &pl.table;
    let zero = _mm256_setzero_pd();
    let half = splat(0.5);
    let vdt = splat(dt);
    // The staged entries are this task's balls' (padding lanes repeat one: raw pointers).
    let ents = wp.ents.as_mut_ptr();
    let ent = |l: usize| {
        assert!((ue[l] as usize) < wp.ents.len());
        ents.add(ue[l] as usize)
    };
    let walls: [usize; 4] = std::array::from_fn(|l| (*ent(l)).wall as usize);
    let [x, y, z, r] = centres(xr, ub);
    let (v, w, m) = kinematics(kin, bb);
    let [cx, cy, cz, dist] = rows(std::array::from_fn(|l| s.hit[q + l]));
    let (vel, spin, center) = (
        wall_rows(pl, walls, 0),
        wall_rows(pl, walls, 1),
        wall_rows(pl, walls, 2),
    );
    let law = |l: usize| {
        let mats = (
            kin[bb[l]].material as usize,
            wp.walls.walls[walls[l]].material as usize,
        );
        t.params[if t.n == 1 { 0 } else { mats.0 * t.n + mats.1 }]
    };
    let (l0, l1, l2, l3) = (law(0), law(1), law(2), law(3));
    let mut pv = [zero; 6];
    for (k, p) in pv.iter_mut().enumerate() {
        *p = lanes([l0[k], l1[k], l2[k], l3[k]]);
    }
    let cp = V3 {
        x: cx,
        y: cy,
        z: cz,
    };
    let centre = V3 { x, y, z };
    // n = (cp − x) / dist where dist > 0, else −z.
    let a = cp.sub(centre);
    let positive = _mm256_cmp_pd::<_CMP_GT_OQ>(dist, zero);
    let n = V3 {
        x: pick(zero, _mm256_div_pd(a.x, dist), positive),
        y: pick(zero, _mm256_div_pd(a.y, dist), positive),
        z: pick(splat(-1.0), _mm256_div_pd(a.z, dist), positive),
    };
    let vb = v.add(w.cross(a));
    let rel = cp.sub(center);
    let vw = vel
        .add(spin.cross(rel))
        .sub(spin.cross(spin.cross(rel)).scale(splat(0.5 * dt)));
    let gap = sub(dist, r);
    let vc = vw.sub(vb);
    let spin_n = mul(half, w.add(spin).dot(n));
    let hist = |l: usize| std::ptr::addr_of_mut!((*ent(l)).hist);
    let (fs0, old_flags, was_active) = held4(std::array::from_fn(hist));
    // (The wall passes' table has no rolling resistance: see `LinearTable::with_rolling`.)
    debug_assert!(!t.rolling);
    let none = V3 {
        x: zero,
        y: zero,
        z: zero,
    };
    let contact = Contact4 {
        n,
        gap,
        vc,
        spin_n,
        fs0,
        was_active,
        mr0: none,
        dw: none,
    };
    // The second body is the wall: (r1, r1) for the deformability method, the ball's mass.
    let (f, fs, sliding, _, roll_slip) =
        law4::<false>(t, &pv, contact, vdt, (r, r), || (r, r), || m);
    let moment = a.cross(f.neg());
    let out = &mut s.out[g];
    for (c, x) in [f.x, f.y, f.z, moment.x, moment.y, moment.z]
        .into_iter()
        .enumerate()
    {
        _mm256_storeu_pd(out[c].as_mut_ptr(), x);
    }
    store4(std::array::from_fn(hist), fs, sliding, roll_slip, old_flags);
}

/// Four rows of four turned into columns.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn rows(r: [[f64; 4]; 4]) -> [V; 4] {
    transpose_rows(std::array::from_fn(|l| r[l].as_ptr()))
}

/// Row c (velocity, spin, centre) of four walls, as columns.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn wall_rows(pl: &Planes, walls: [usize; 4], c: usize) -> V3 {
    let [x, y, z, _] = rows(std::array::from_fn(|l| pl.rows[walls[l]][c]));
    V3 { x, y, z }
}

/// The walk in ball order: each plane ball's contacts summed as `plane_contacts` sums them,
/// the entries' forces and points written, the watch kept; the other balls by the scalar
/// path. Returns the worst overlap and whether every sum lies within the bound.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn finish(
    s: &PlaneStage,
    wp: &WallPass<'_, D3>,
    xr: &[(DVec3, f64)],
    kin: &[Kin<D3>],
    p: &ForceParams<D3>,
) -> (OverlapWatch, bool) {
    let mut watch = OverlapWatch::default();
    let mut bounded = true;
    let mut q = 0;
    for &(b, count) in &s.balls {
        let b = b as usize;
        let s0 = wp.start[b] as usize;
        let (fw, mw) = if count == SCALAR {
            wp.one_ball(b, s0..wp.start[b + 1] as usize, xr, kin, p, &mut watch)
        } else {
            let (mut f_ball, mut m_ball) = (DVec3::ZERO, DVec3::ZERO);
            let r = xr[b].1;
            for q in q..q + count as usize {
                let o = &s.out[q / 4];
                let l = q % 4;
                let f = DVec3::new(o[0][l], o[1][l], o[2][l]);
                m_ball += DVec3::new(o[3][l], o[4][l], o[5][l]);
                f_ball -= f;
                let h = s.hit[q];
                // SAFETY: the entry is ball b's.
                let e = wp.ents.get(s.entry[q] as usize);
                e.force = f;
                e.point = DVec3::new(h[0], h[1], h[2]);
                let ratio = -(h[3] - r) / r;
                if ratio > watch.ratio {
                    watch = OverlapWatch {
                        ratio,
                        ball: b,
                        with_wall: true,
                    };
                }
            }
            q += count as usize;
            (f_ball, m_ball)
        };
        bounded &= within_bound(fw) && within_bound(mw);
        // SAFETY: ball b's sum slot belongs to this task.
        *wp.sums.get(s0) = (fw, mw, 0.0);
    }
    (watch, bounded)
}
