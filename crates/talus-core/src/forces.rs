//! The force pass: ball–ball contact forces in parallel over pairs, then a per-ball gather in
//! a fixed order (with ball–wall contacts computed per ball), body forces and local damping.

use crate::contact::law::{evaluate, ContactHistory, PairState};
use crate::contact::ContactTable;
use crate::detect::{BallContacts, PairForce, WallContact, WallContacts};
use crate::math::{Dim, Feature, Vector};
use crate::shared::SharedMut;
use crate::walls::Wall;
use crate::balls::Balls;
use rayon::prelude::*;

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

pub(crate) struct ForceParams<'a, D: Dim> {
    pub models: &'a ContactTable,
    pub gravity: D::Vector,
    pub dt: f64,
    pub energy: bool,
}

/// Ball–ball pass: one parallel loop over pairs writing per-pair outputs.
pub(crate) fn pair_pass<D: Dim>(
    balls: &Balls<D>,
    c: &mut BallContacts<D>,
    p: &ForceParams<D>,
    energies: &mut Vec<[f64; 3]>,
) -> OverlapWatch {
    let (pos, vel, spin, rad, mass, mat) =
        (&balls.pos, &balls.vel, &balls.spin, &balls.radius, &balls.mass, &balls.material);
    let dt = p.dt;
    let energy = p.energy;
    if energy {
        energies.resize(c.i.len(), [0.0; 3]);
    }
    let en = SharedMut::new(energies.as_mut_slice());
    let (ci, cj) = (&c.i, &c.j);
    c.hist
        .par_iter_mut()
        .zip(c.out.par_iter_mut())
        .enumerate()
        .with_min_len(256)
        .map(|(k, (h, out))| {
            let (i, j) = (ci[k] as usize, cj[k] as usize);
            let d = pos[j] - pos[i];
            let (ri, rj) = (rad[i], rad[j]);
            let d2 = d.norm2();
            let rs = ri + rj;
            if d2 >= rs * rs {
                if !h.is_fresh() {
                    let bond = h.bond;
                    *h = ContactHistory { bond, ..Default::default() };
                }
                *out = PairForce::default();
                if energy {
                    unsafe { *en.get(k) = [0.0; 3] };
                }
                return OverlapWatch::default();
            }
            let dist = d2.sqrt();
            let n = if dist > 0.0 { d / dist } else { D::Vector::from3([1.0, 0.0, 0.0]) };
            let gap = dist - rs;
            let li = ri + 0.5 * gap;
            let lj = rj + 0.5 * gap;
            let ai = n * li;
            let aj = n * (-lj);
            let vc = (vel[j] + D::cross_av(spin[j], aj)) - (vel[i] + D::cross_av(spin[i], ai));
            let (mi, mj) = (mass[i], mass[j]);
            let ps = PairState::<D> {
                n,
                gap,
                r1: ri,
                r2: rj,
                mass: mi * mj / (mi + mj),
                vc,
                dw: spin[j] - spin[i],
                spin_n: 0.5 * D::twist(spin[i] + spin[j], n),
            };
            let m = p.models.get(mat[i], mat[j]);
            let o = evaluate(m, &ps, h, dt, energy);
            *out = PairForce {
                f: o.f,
                ti: D::cross_vv(ai, -o.f) - o.m,
                tj: D::cross_vv(aj, o.f) + o.m,
            };
            if energy {
                unsafe { *en.get(k) = [o.e_slip, o.e_dash, o.e_strain] };
            }
            let (small, r) = if ri <= rj { (i, ri) } else { (j, rj) };
            OverlapWatch { ratio: -gap / r, ball: small, with_wall: false }
        })
        .reduce(OverlapWatch::default, worse)
}

/// One ball's wall contacts for this cycle, with one contact per shared edge or vertex.
/// Returns (force, moment) on the ball and writes per-entry wall forces.
#[inline]
#[allow(clippy::too_many_arguments)]
fn ball_wall_contacts<D: Dim>(
    b: usize,
    balls: &Balls<D>,
    walls: &[Wall<D>],
    entries: &mut [WallContact<D>],
    p: &ForceParams<D>,
    watch: &mut OverlapWatch,
    en: &mut [f64; 4],
) -> (D::Vector, D::Ang) {
    let mut f_ball = D::Vector::ZERO;
    let mut m_ball = D::Ang::ZERO;
    let x = balls.pos[b];
    let r = balls.radius[b];
    // Closest features of all candidates first (stack buffer; rarely more than a few).
    const MAXC: usize = 48;
    let ne = entries.len().min(MAXC);
    let mut hits: [(D::Vector, f64, Feature); MAXC] = [(D::Vector::ZERO, 0.0, Feature::Face); MAXC];
    let mut keep = [false; MAXC];
    for k in 0..ne {
        let e = &entries[k];
        let h = walls[e.wall as usize].closest(e.facet as usize, x);
        hits[k] = (h.point, h.distance, h.feature);
        keep[k] = h.distance < r;
    }
    // Feature priority within one wall: a face contact hides the edges and vertices of its
    // facet that other facets report; equal edges or vertices count once.
    for k in 0..ne {
        if !keep[k] || hits[k].2 == Feature::Face {
            continue;
        }
        let wk = entries[k].wall;
        let wall = &walls[wk as usize];
        let key = wall.feature_key(entries[k].facet as usize, hits[k].2);
        for q in 0..ne {
            if q == k || !keep[q] || entries[q].wall != wk {
                continue;
            }
            let fq = entries[q].facet as usize;
            let hidden = match hits[q].2 {
                Feature::Face => match key.0 {
                    1 => wall.facet_has_vertex(fq, key.1) && wall.facet_has_vertex(fq, key.2),
                    _ => wall.facet_has_vertex(fq, key.1),
                },
                fe => {
                    let kq = wall.feature_key(fq, fe);
                    (kq == key && q < k) || (key.0 == 2 && kq.0 == 1 && (kq.1 == key.1 || kq.2 == key.1))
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
                q != k && !keep[q] && entries[q].wall == entries[k].wall && entries[q].hist.is_active()
            }) {
                entries[k].hist = entries[q].hist;
                entries[q].hist = ContactHistory::default();
            }
        }
    }
    let m_b = balls.mass[b];
    for k in 0..entries.len() {
        let e = &mut entries[k];
        if k >= ne || !keep[k] {
            if !e.hist.is_fresh() {
                let bond = e.hist.bond;
                e.hist = ContactHistory { bond, ..Default::default() };
            }
            e.force = D::Vector::ZERO;
            continue;
        }
        let wall = &walls[e.wall as usize];
        let (cp, dist, _) = hits[k];
        let n = if dist > 0.0 { (cp - x) / dist } else { D::Vector::from3([0.0, 0.0, -1.0]) };
        let a = cp - x;
        let vb = balls.vel[b] + D::cross_av(balls.spin[b], a);
        let vw = wall.velocity_at(cp);
        let gap = dist - r;
        let ps = PairState::<D> {
            n,
            gap,
            r1: r,
            r2: f64::INFINITY,
            mass: m_b,
            vc: vw - vb,
            dw: wall.spin_now - balls.spin[b],
            spin_n: 0.5 * D::twist(balls.spin[b] + wall.spin_now, n),
        };
        let model = p.models.get(balls.material[b], wall.material);
        let o = evaluate(model, &ps, &mut e.hist, p.dt, p.energy);
        // o.f acts on the wall; the ball gets the opposite.
        f_ball -= o.f;
        m_ball += D::cross_vv(a, -o.f) - o.m;
        e.force = o.f;
        e.point = cp;
        if p.energy {
            en[0] += o.e_slip;
            en[1] += o.e_dash;
            en[2] += o.e_strain;
            // Work of the wall on the ball: force on ball · wall velocity × dt.
            en[3] += (-o.f).dot(vw) * p.dt;
        }
        let ratio = -gap / r;
        if ratio > watch.ratio {
            *watch = OverlapWatch { ratio, ball: b, with_wall: true };
        }
    }
    (f_ball, m_ball)
}

/// Gather: per ball, in a fixed order, sum pair outputs and wall contacts, add body forces and
/// apply local damping, giving the damped accelerations. Returns the worst wall overlap and
/// (when tracking) per-ball energies.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gather<D: Dim>(
    balls: &mut Balls<D>,
    c: &BallContacts<D>,
    wc: &mut WallContacts<D>,
    walls: &[Wall<D>],
    p: &ForceParams<D>,
    ball_energy: &mut Vec<[f64; 5]>,
) -> OverlapWatch {
    let n = balls.len();
    if p.energy {
        ball_energy.resize(n, [0.0; 5]);
    }
    let mut force = std::mem::take(&mut balls.force);
    let mut moment = std::mem::take(&mut balls.moment);
    let mut acc = std::mem::take(&mut balls.acc);
    let mut ang_acc = std::mem::take(&mut balls.ang_acc);
    let mut fmag = std::mem::take(&mut balls.force_mag);
    let sf = SharedMut::new(&mut force);
    let sm = SharedMut::new(&mut moment);
    let sa = SharedMut::new(&mut acc);
    let sw = SharedMut::new(&mut ang_acc);
    let smag = SharedMut::new(&mut fmag);
    let se = SharedMut::new(&mut wc.entries);
    let sen = SharedMut::new(ball_energy.as_mut_slice());
    let bref = &*balls;
    let wstart = &wc.start;
    let have_walls = wstart.len() == n + 1;
    let watch = (0..n)
        .into_par_iter()
        .with_min_len(256)
        .map(|b| {
            let mut f = D::Vector::ZERO;
            let mut m = D::Ang::ZERO;
            let mut mag = 0.0;
            for &e in &c.entries[c.start[b] as usize..c.start[b + 1] as usize] {
                let o = &c.out[(e >> 1) as usize];
                if e & 1 == 0 {
                    f -= o.f;
                    m += o.ti;
                } else {
                    f += o.f;
                    m += o.tj;
                }
                mag += o.f.norm();
            }
            let mut watch = OverlapWatch::default();
            let mut en = [0.0f64; 4];
            if have_walls {
                let (s, e) = (wstart[b] as usize, wstart[b + 1] as usize);
                if e > s {
                    // SAFETY: ball b owns entries s..e.
                    let ents = unsafe { se.range(s, e) };
                    let (fw, mw) = ball_wall_contacts(b, bref, walls, ents, p, &mut watch, &mut en);
                    f += fw;
                    m += mw;
                    for q in ents.iter() {
                        mag += q.force.norm();
                    }
                }
            }
            let mb = bref.mass[b];
            let fg = p.gravity * mb + bref.applied_force[b];
            f += fg;
            mag += fg.norm();
            // SAFETY: index b is written only by this task.
            unsafe {
                *sf.get(b) = f;
                *sm.get(b) = m;
                *smag.get(b) = mag;
                // Local damping per degree of freedom: F_i (1 − α sign(F_i v_i)).
                let alpha = bref.damp[b];
                let fix = bref.fixity[b];
                let v = bref.vel[b];
                let w = bref.spin[b];
                let mut fd = f;
                let mut md = m;
                let mut e_loc = 0.0;
                if alpha > 0.0 {
                    for k in 0..D::N {
                        let fk = f.comp(k);
                        let vk = v.comp(k);
                        let s = (fk * vk).signum() * ((fk * vk != 0.0) as i32 as f64);
                        fd.set_comp(k, fk * (1.0 - alpha * s));
                        e_loc += alpha * s * fk * vk;
                    }
                    for k in 0..<D::Ang as Vector>::DOF {
                        let mk = m.comp(k);
                        let wk = w.comp(k);
                        let s = (mk * wk).signum() * ((mk * wk != 0.0) as i32 as f64);
                        md.set_comp(k, mk * (1.0 - alpha * s));
                        e_loc += alpha * s * mk * wk;
                    }
                }
                let mut a = fd / mb;
                let mut aw = md / bref.inertia[b];
                if fix != 0 {
                    for k in 0..D::N {
                        if fix & (1 << k) != 0 {
                            a.set_comp(k, 0.0);
                        }
                    }
                    for k in 0..<D::Ang as Vector>::DOF {
                        if fix & (1 << (D::N + k)) != 0 {
                            aw.set_comp(k, 0.0);
                        }
                    }
                }
                *sa.get(b) = a;
                *sw.get(b) = aw;
                if p.energy {
                    // Local damping dissipates α|F_k v_k| per unit time in each degree of freedom.
                    *sen.get(b) = [en[0], en[1], en[2], en[3], e_loc * p.dt];
                }
            }
            watch
        })
        .reduce(OverlapWatch::default, worse);
    balls.force = force;
    balls.moment = moment;
    balls.acc = acc;
    balls.ang_acc = ang_acc;
    balls.force_mag = fmag;
    watch
}
