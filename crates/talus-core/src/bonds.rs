//! Bonded assemblies: the bond store, installing parallel and contact bonds and smooth joints
//! on ball pairs (MODELS.md §9), the crack log, breakage counts and fragments.
//!
//! A bond record lives in [`BondStore::bonds`]; a bonded contact holds its index. Records are
//! never removed, so an index stays valid for the run and a broken bond keeps its state
//! (for output); the contact drops the index when a parallel or contact bond breaks, so the
//! pair then behaves as a plain linear contact and may leave the neighbour list.

use crate::contact::bond::{update, BondKinematics};
use crate::contact::bond::{
    Bond, BondKind, BreakInfo, BreakMode, ContactBondParams, ParallelBondParams, BONDED,
};
use crate::contact::joint::{JointSet, SmoothJointParams};
use crate::contact::law::{
    evaluate, ContactExtra, ContactHistory, ContactOutput, PairState, ACTIVE,
};
use crate::contact::law::{linear_stiffness, BONDED as BONDED_FLAG, NO_BOND};
use crate::contact::{ContactModel, NormalLaw};
use crate::detect::{find_pairs, BallContacts, STATE_HIST};
use crate::math::{Dim, Vector};
use crate::world::World;
use serde::{Deserialize, Serialize};

/// One bond failure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crack {
    /// Simulated time [s].
    pub time: f64,
    /// Contact point at failure [m] (2D: z = 0).
    pub pos: [f64; 3],
    pub mode: BreakMode,
    pub kind: BondKind,
    /// Bond radius R̄ [m] (the crack size).
    pub radius: f64,
    /// Materials of the two balls.
    pub mat1: u16,
    pub mat2: u16,
    /// Permanent ids of the two balls.
    pub id1: u32,
    pub id2: u32,
    /// Index of the bond record.
    pub bond: u32,
    pub info: BreakInfo,
}

/// A failure found by the force pass (collected per block, in ball order).
#[derive(Clone, Copy, Debug)]
pub struct BreakEvent<D: Dim> {
    pub bond: u32,
    pub point: D::Vector,
    pub info: BreakInfo,
    /// The elastic energy the break released [J] (with energy tracking; else 0; see
    /// `bonded_pair`).
    pub energy: f64,
}

/// Bond counts at one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BondCounts {
    /// Bonds ever installed (joints installed bonded included).
    pub initial: usize,
    pub intact: usize,
    pub broken_tension: usize,
    pub broken_shear: usize,
}

impl BondCounts {
    /// Bond-breakage ratio broken / initial.
    pub fn breakage_ratio(&self) -> f64 {
        if self.initial == 0 {
            0.0
        } else {
            (self.broken_tension + self.broken_shear) as f64 / self.initial as f64
        }
    }
}

/// All bonds of a world and the crack log.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct BondStore<D: Dim> {
    pub bonds: Vec<Bond<D>>,
    pub cracks: Vec<Crack>,
    /// Bonds that were bonded when installed (the denominator of the breakage ratio).
    pub initial: usize,
    /// Persistent joint sets: pairs that come into range across one of these planes later
    /// (at a neighbour-list rebuild) get an unbonded large-strain smooth joint.
    pub joint_rules: Vec<JointRule<D>>,
}

/// What [`World::install_joints`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JointsInstalled {
    /// Pairs that now carry the set's smooth joint.
    pub joints: usize,
    /// Of those, pairs whose intact parallel or contact bond the joint replaced.
    pub replaced_bonds: usize,
    /// Of those, pairs whose smooth joint from an earlier set the joint replaced.
    pub replaced_joints: usize,
}

/// A persistent joint set (see [`World::install_joints`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct JointRule<D: Dim> {
    pub set: JointSet<D>,
    pub params: SmoothJointParams,
    pub materials: Option<(u16, u16)>,
}

impl<D: Dim> BondStore<D> {
    pub fn len(&self) -> usize {
        self.bonds.len()
    }
    pub fn is_empty(&self) -> bool {
        self.bonds.is_empty()
    }
    pub fn counts(&self) -> BondCounts {
        let mut c = BondCounts {
            initial: self.initial,
            ..Default::default()
        };
        c.intact = self.bonds.iter().filter(|b| b.state == BONDED).count();
        for k in &self.cracks {
            match k.mode {
                BreakMode::Tension => c.broken_tension += 1,
                BreakMode::Shear => c.broken_shear += 1,
            }
        }
        c
    }

    /// Append the failures of one cycle to the crack log, in the order given.
    pub fn record(&mut self, events: &[BreakEvent<D>], time: f64) {
        for e in events {
            let b = &self.bonds[e.bond as usize];
            self.cracks.push(Crack {
                time,
                pos: e.point.to3(),
                mode: e.info.mode,
                kind: b.kind,
                radius: b.geom.radius,
                mat1: b.mat1,
                mat2: b.mat2,
                id1: b.id1,
                id2: b.id2,
                bond: e.bond,
                info: e.info,
            });
        }
    }
}

/// Which bond a rule installs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum BondModel {
    Parallel(ParallelBondParams),
    Contact(ContactBondParams),
}

/// Scatter of the strengths: normal distribution, standard deviations in the strength's unit
/// (Pa for parallel bonds, N for contact bonds); negative draws are redrawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StrengthScatter {
    /// Of the tensile strength (σ̄_c or T_F).
    pub ten_sd: f64,
    /// Of the cohesion (c̄ or S_F).
    pub coh_sd: f64,
}

/// Bond one material pair (or any) among chosen groups.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondRule {
    /// Material pair (order free); `None` matches any pair.
    pub materials: Option<(u16, u16)>,
    /// Both balls must belong to one of these groups; `None` for any.
    pub groups: Option<Vec<u16>>,
    pub model: BondModel,
    pub scatter: StrengthScatter,
}

impl BondRule {
    fn matches(&self, m1: u16, m2: u16, g1: u16, g2: u16) -> bool {
        let mat_ok = match self.materials {
            None => true,
            Some((a, b)) => (a == m1 && b == m2) || (a == m2 && b == m1),
        };
        let grp_ok = match &self.groups {
            None => true,
            Some(gs) => gs.contains(&g1) && gs.contains(&g2),
        };
        mat_ok && grp_ok
    }
}

/// What `install_bonds` bonds: every pair with contact gap ≤ `gap` (PFC `bond gap g`: the
/// interval (−∞, g]) matching the first applicable rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondSpec {
    pub rules: Vec<BondRule>,
    /// Largest contact gap bonded [m]; 0 bonds touching pairs only.
    pub gap: f64,
    /// Seed of the strength draws (the same seed gives the same strengths).
    pub seed: u64,
}

/// PCG-XSH-RR 32-bit generator (O'Neill 2014), seeded; small, portable and reproducible.
#[derive(Clone, Debug)]
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

impl Pcg32 {
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut g = Pcg32 {
            state: 0,
            inc: (stream << 1) | 1,
        };
        g.next_u32();
        g.state = g.state.wrapping_add(seed);
        g.next_u32();
        g
    }
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6364136223846793005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }
    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        let hi = (self.next_u32() as u64) << 21;
        let lo = (self.next_u32() >> 11) as u64;
        (hi | lo) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller, one value per call).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
    /// Normal with mean and standard deviation, redrawn while negative (at most 64 times,
    /// then the mean).
    pub fn normal_nonneg(&mut self, mean: f64, sd: f64) -> f64 {
        if sd <= 0.0 {
            return mean;
        }
        for _ in 0..64 {
            let v = mean + sd * self.normal();
            if v >= 0.0 {
                return v;
            }
        }
        mean
    }
}

/// Connected components of balls linked by intact bonds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Fragments {
    /// Per ball (current index): fragment number, numbered in order of each fragment's first
    /// ball.
    pub label: Vec<u32>,
    /// Per fragment: number of balls.
    pub balls: Vec<usize>,
    /// Per fragment: total ball volume [m³] (2D: area × 1 m).
    pub volume: Vec<f64>,
}

impl Fragments {
    pub fn len(&self) -> usize {
        self.balls.len()
    }
    pub fn is_empty(&self) -> bool {
        self.balls.is_empty()
    }
    /// Equivalent diameter of each fragment: of the disc (2D) or sphere (3D) of its volume [m].
    pub fn equivalent_diameter<D: Dim>(&self) -> Vec<f64> {
        self.volume
            .iter()
            .map(|&v| {
                if D::N == 2 {
                    (4.0 * v / std::f64::consts::PI).sqrt()
                } else {
                    (6.0 * v / std::f64::consts::PI).cbrt()
                }
            })
            .collect()
    }
    /// Fragments with at least `min_balls` balls, largest first (ties: first ball first):
    /// (fragment number, balls, volume).
    pub fn sorted(&self, min_balls: usize) -> Vec<(usize, usize, f64)> {
        let mut v: Vec<(usize, usize, f64)> = (0..self.len())
            .filter(|&f| self.balls[f] >= min_balls)
            .map(|f| (f, self.balls[f], self.volume[f]))
            .collect();
        v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        v
    }
}

/// Point contact k at bond record `idx` (hot flag, cold index, state byte).
fn attach_bond<D: Dim>(c: &mut BallContacts<D>, k: usize, idx: u32) {
    c.ensure_extra();
    c.extra[k].bond = idx;
    c.hist[k].flags |= BONDED_FLAG;
    c.state[k] |= STATE_HIST;
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

impl<D: Dim> World<D> {
    pub fn bonds(&self) -> &BondStore<D> {
        &self.bonds
    }

    /// Bond counts now (intact, broken per mode, initial).
    pub fn bond_counts(&self) -> BondCounts {
        self.bonds.counts()
    }

    /// Map from permanent ball id to current index.
    pub fn id_index(&self) -> Vec<u32> {
        let n = self
            .balls
            .id
            .iter()
            .map(|&i| i as usize + 1)
            .max()
            .unwrap_or(0);
        let mut map = vec![u32::MAX; n];
        for (k, &id) in self.balls.id.iter().enumerate() {
            map[id as usize] = k as u32;
        }
        map
    }

    /// Make sure the contact list holds every pair with gap ≤ `gap` (PFC's proximity: contacts
    /// must exist before they can be bonded). Returns nothing; pairs keep their history.
    fn ensure_pairs_within(&mut self, gap: f64) -> Result<(), String> {
        self.prime_now().map_err(|e| e.to_string())?;
        if gap > 0.0 {
            let skin = self.skin.max(gap * 1.000001);
            let pairs = find_pairs::<D>(&self.balls.pos, &self.balls.radius, skin);
            self.contacts.rebuild(pairs, self.balls.len());
        }
        Ok(())
    }

    /// Install parallel or contact bonds on every pair within `spec.gap` that matches a rule
    /// and carries no intact bond. Bond forces start at zero (MODELS.md §4.3). Strengths are
    /// drawn in pair order (sorted by ball index), so a given seed and specimen give the same
    /// bonds. Returns the number of bonds installed.
    pub fn install_bonds(&mut self, spec: &BondSpec) -> Result<usize, String> {
        for r in &spec.rules {
            if let BondModel::Parallel(p) = &r.model {
                p.validate()?;
            }
        }
        self.ensure_pairs_within(spec.gap)?;
        let mut rng = Pcg32::new(spec.seed, 0x7a105);
        let b = &self.balls;
        let mut added = 0;
        for k in 0..self.contacts.len() {
            let (i, j) = (self.contacts.i[k] as usize, self.contacts.j[k] as usize);
            if self.contacts.extra_at(k).bond != NO_BOND {
                continue;
            }
            let gap = (b.pos[j] - b.pos[i]).norm() - b.radius[i] - b.radius[j];
            if gap > spec.gap {
                continue;
            }
            let (m1, m2) = (b.material[i], b.material[j]);
            let Some(rule) = spec
                .rules
                .iter()
                .find(|r| r.matches(m1, m2, b.group[i], b.group[j]))
            else {
                continue;
            };
            let (r1, r2) = (b.radius[i], b.radius[j]);
            let sc = rule.scatter;
            let mut bond = match rule.model {
                BondModel::Parallel(p) => {
                    let mut p = p;
                    p.ten = rng.normal_nonneg(p.ten, sc.ten_sd);
                    p.coh = rng.normal_nonneg(p.coh, sc.coh_sd);
                    Bond::parallel(&p, r1, r2)
                }
                BondModel::Contact(p) => {
                    let model = self.models.get(m1, m2);
                    let NormalLaw::Linear(ref s) = model.normal else {
                        return Err(format!(
                            "contact bonds need a linear contact model (materials {m1}, {m2})"
                        ));
                    };
                    let (kn, ks) = linear_stiffness::<D>(s, r1, r2);
                    let mut p = p;
                    p.tensile_force = rng.normal_nonneg(p.tensile_force, sc.ten_sd);
                    p.shear_force = rng.normal_nonneg(p.shear_force, sc.coh_sd);
                    Bond::contact(&p, kn, ks, model.friction, r1, r2)
                }
            };
            bond.id1 = b.id[i];
            bond.id2 = b.id[j];
            bond.mat1 = m1;
            bond.mat2 = m2;
            attach_bond(&mut self.contacts, k, self.bonds.bonds.len() as u32);
            self.bonds.bonds.push(bond);
            self.bonds.initial += 1;
            added += 1;
        }
        // The bond stiffness enters the critical timestep: recompute it before the next cycle.
        self.invalidate();
        Ok(added)
    }

    /// Give every pair within `gap` whose centres lie on opposite sides of a plane of `set`
    /// the smooth-joint model (replacing a parallel or contact bond there, which is then
    /// removed without counting as a crack). `materials`: only pairs of this material pair.
    /// A pair that already carries a smooth joint (from an earlier set) takes this one
    /// instead, as PFC's re-installation sets the model anew on every contact in range: where
    /// sets overlap, the later one holds.
    /// The set stays registered: pairs that later come within the neighbour-list range
    /// across it get an unbonded, large-strain smooth joint (active while touching), so that
    /// sliding along the plane keeps joint behaviour beyond the first contacts; there too the
    /// latest set that cuts a pair is the one it gets.
    /// Returns how many joints were installed and what they replaced.
    pub fn install_joints(
        &mut self,
        set: &JointSet<D>,
        p: &SmoothJointParams,
        gap: f64,
        materials: Option<(u16, u16)>,
    ) -> Result<JointsInstalled, String> {
        p.validate()?;
        // (The set is registered after its pairs get their joints: registered first, the
        // priming rebuild of an unprimed world gave them the unbonded large-strain joints of
        // later contacts, and these parameters went unused.)
        self.ensure_pairs_within(gap)?;
        let b = &self.balls;
        let mut done = JointsInstalled::default();
        for k in 0..self.contacts.len() {
            let (i, j) = (self.contacts.i[k] as usize, self.contacts.j[k] as usize);
            let (m1, m2) = (b.material[i], b.material[j]);
            if let Some((a, c)) = materials {
                if !((a == m1 && c == m2) || (a == m2 && c == m1)) {
                    continue;
                }
            }
            let gp = (b.pos[j] - b.pos[i]).norm() - b.radius[i] - b.radius[j];
            if gp > gap {
                continue;
            }
            let Some(jn) = set.cut(b.pos[i], b.pos[j]) else {
                continue;
            };
            let old = self.contacts.extra_at(k).bond;
            if old != NO_BOND {
                let ob = &mut self.bonds.bonds[old as usize];
                if ob.kind == BondKind::Joint {
                    done.replaced_joints += 1;
                } else if ob.is_bonded() {
                    done.replaced_bonds += 1;
                }
                if ob.is_bonded() {
                    self.bonds.initial -= 1;
                }
                ob.state = crate::contact::bond::NEVER;
            }
            let mut bond = Bond::joint(p, jn, b.radius[i], b.radius[j]);
            bond.id1 = b.id[i];
            bond.id2 = b.id[j];
            bond.mat1 = m1;
            bond.mat2 = m2;
            if bond.is_bonded() {
                self.bonds.initial += 1;
            }
            attach_bond(&mut self.contacts, k, self.bonds.bonds.len() as u32);
            self.bonds.bonds.push(bond);
            done.joints += 1;
        }
        self.bonds.joint_rules.push(JointRule {
            set: *set,
            params: *p,
            materials,
        });
        // The bond stiffness enters the critical timestep: recompute it before the next cycle.
        self.invalidate();
        Ok(done)
    }

    /// Called after each neighbour-list rebuild: pairs without a bond that cross a registered
    /// joint set get an unbonded large-strain smooth joint.
    pub(crate) fn attach_registered_joints(&mut self) {
        if self.bonds.joint_rules.is_empty() {
            return;
        }
        let b = &self.balls;
        let c = &mut self.contacts;
        for k in 0..c.i.len() {
            if c.extra_at(k).bond != NO_BOND {
                continue;
            }
            let (i, j) = (c.i[k] as usize, c.j[k] as usize);
            let (m1, m2) = (b.material[i], b.material[j]);
            // The latest set first, as `install_joints` lets a later set hold.
            for rule in self.bonds.joint_rules.iter().rev() {
                if let Some((a, q)) = rule.materials {
                    if !((a == m1 && q == m2) || (a == m2 && q == m1)) {
                        continue;
                    }
                }
                let Some(jn) = rule.set.cut(b.pos[i], b.pos[j]) else {
                    continue;
                };
                let mut p = rule.params;
                p.bonded = false;
                p.large_strain = true;
                let mut bond = Bond::joint(&p, jn, b.radius[i], b.radius[j]);
                bond.id1 = b.id[i];
                bond.id2 = b.id[j];
                bond.mat1 = m1;
                bond.mat2 = m2;
                // A new contact may already touch: the linear force it carried is dropped.
                attach_bond(c, k, self.bonds.bonds.len() as u32);
                self.bonds.bonds.push(bond);
                break;
            }
        }
    }

    /// Fragments: connected components of balls linked by intact bonds (parallel, contact,
    /// bonded joints). Deterministic: union–find in pair order, fragments numbered by their
    /// first ball.
    pub fn fragments(&self) -> Fragments {
        let n = self.balls.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let map = self.id_index();
        for bd in &self.bonds.bonds {
            if !bd.is_bonded() {
                continue;
            }
            let (a, c) = (map.get(bd.id1 as usize), map.get(bd.id2 as usize));
            let (Some(&a), Some(&c)) = (a, c) else {
                continue;
            };
            if a == u32::MAX || c == u32::MAX {
                continue;
            }
            let (ra, rc) = (find(&mut parent, a), find(&mut parent, c));
            if ra != rc {
                // The smaller index becomes the root: labels do not depend on bond order.
                let (lo, hi) = if ra < rc { (ra, rc) } else { (rc, ra) };
                parent[hi as usize] = lo;
            }
        }
        let mut label = vec![u32::MAX; n];
        let mut root_label = vec![u32::MAX; n];
        let mut fr = Fragments::default();
        for (i, li) in label.iter_mut().enumerate() {
            let r = find(&mut parent, i as u32) as usize;
            if root_label[r] == u32::MAX {
                root_label[r] = fr.balls.len() as u32;
                fr.balls.push(0);
                fr.volume.push(0.0);
            }
            let f = root_label[r];
            *li = f;
            fr.balls[f as usize] += 1;
            fr.volume[f as usize] += D::ball_volume(self.balls.radius[i]);
        }
        fr.label = label;
        fr
    }

    /// Bonds as segments between the current ball centres, for output: (centre 1, centre 2,
    /// bond record index). Intact only, or all records (broken ones included).
    pub fn bond_segments(&self, intact_only: bool) -> Vec<(D::Vector, D::Vector, u32)> {
        let map = self.id_index();
        let mut out = Vec::new();
        for (k, bd) in self.bonds.bonds.iter().enumerate() {
            if intact_only && !bd.is_bonded() {
                continue;
            }
            if bd.state == crate::contact::bond::NEVER && bd.kind != BondKind::Joint {
                continue;
            }
            let (Some(&a), Some(&c)) = (map.get(bd.id1 as usize), map.get(bd.id2 as usize)) else {
                continue;
            };
            if a == u32::MAX || c == u32::MAX {
                continue;
            }
            out.push((
                self.balls.pos[a as usize],
                self.balls.pos[c as usize],
                k as u32,
            ));
        }
        out
    }
}

/// The bonded-pair branch of the force pass (called from `forces::pair_pass` for pairs with
/// the BONDED flag, touching or not): the bond for one cycle and, beside a parallel bond, the
/// linear contact while touching. A failure is pushed to `events`; a broken parallel or
/// contact bond then leaves the pair (a smooth joint stays with it).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn bonded_pair<D: Dim>(
    m: &ContactModel,
    ps: &PairState<D>,
    h: &mut ContactHistory<D>,
    x: &mut ContactExtra<D>,
    bond: &mut Bond<D>,
    dt: f64,
    energy: bool,
    point: D::Vector,
    events: &mut Vec<BreakEvent<D>>,
) -> ContactOutput<D> {
    let kin = BondKinematics::from_velocities(ps.n, ps.gap, ps.vc, ps.dw, ps.spin_n, dt);
    let stored = if energy { bond.strain_energy() } else { 0.0 };
    let before = (bond.fn_, bond.fs);
    let bf = update(bond, &kin);
    let idx = x.bond;
    let r = if bf.replaces_linear {
        // The bond stands in for the linear springs, which stay unloaded.
        h.fs = D::Vector::ZERO;
        h.flags &= BONDED_FLAG;
        x.fn_el = 0.0;
        x.mr = D::Ang::ZERO;
        x.fd = D::Vector::ZERO;
        ContactOutput {
            f: bf.f,
            m: bf.m,
            ..Default::default()
        }
    } else {
        let mut r = evaluate(m, ps, h, x, dt, energy);
        r.f += bf.f;
        r.m += bf.m;
        r
    };
    if let Some((fnv, fs)) = bf.handover {
        if ps.gap <= 0.0 {
            h.fs = fs;
            x.fn_el = fnv;
            h.flags |= ACTIVE;
        }
    }
    // What the bond stores after the cycle is the contact's too. A parallel or contact bond
    // that breaks releases, over its last cycle, the mean of what it held before the cycle
    // and with the cycle's increments (the balls' half-kicks on either side of the break
    // see the one and not the other). A contact bond that hands its forces to the linear
    // springs (same stiffnesses) releases less: per spring of stiffness k that held f0
    // before the cycle and f1 with its increments, and hands over h, the half-kicks do the
    // work ½(f0 + h)(f1 − f0)/k and the springs keep h²/2k, so the break releases
    // ½(f0 + h)(f1 − f0)/k + (f0² − h²)/2k, which is the mean above plus h(f1 − f0 − h)/2k
    // to second order in the cycle's increment (and nothing when h = f1, unaltered forces).
    // A smooth joint's springs dissipate where it slides (and dilation feeds its normal
    // spring): over the cycle, the work its force does on the balls, by the trapezoid of
    // its force before and after as the linear law's slip, less the change of what it
    // stores; booked as slip, or as the break's release on its breaking cycle.
    let left = if energy { bond.strain_energy() } else { 0.0 };
    let joint_loss = if energy && bond.kind == BondKind::Joint {
        let f_before = bond.jn * before.0 + before.1;
        -0.5 * (f_before + bf.f).dot(kin.dd) - (left - stored)
    } else {
        0.0
    };
    let mut r = r;
    r.e_strain += left;
    if bf.broke.is_none() {
        r.e_slip += joint_loss;
    }
    if let Some(info) = bf.broke {
        let kept = match bf.handover {
            // (Only a contact bond hands over, and only to a touching pair.)
            Some((fnv, fs)) if energy && ps.gap <= 0.0 => {
                let (f0, f1) = (before, bf.held);
                // (A spring without stiffness holds nothing to hand over.)
                let per = |hf: f64, k: f64| if k > 0.0 { hf / (2.0 * k) } else { 0.0 };
                per(fnv * (f1.0 - f0.0 - fnv), bond.kn) + per(fs.dot(f1.1 - f0.1 - fs), bond.ks)
            }
            _ => 0.0,
        };
        events.push(BreakEvent {
            bond: idx,
            point,
            info,
            energy: match (energy, bond.kind) {
                (false, _) => 0.0,
                (true, BondKind::Joint) => joint_loss,
                (true, _) => 0.5 * (stored + bf.stored) + kept,
            },
        });
        if bond.kind != BondKind::Joint {
            h.flags &= !BONDED_FLAG;
            x.bond = NO_BOND;
        }
    }
    r
}

impl<D: Dim> World<D> {
    /// Bonded pairs' stiffnesses for the critical timestep (MODELS.md §3.3): per intact bond
    /// (ball i, ball j, normal, K̄_n, K̄_s, angular stiffness max(k̄_sJ̄, k̄_nĪ)).
    pub(crate) fn bond_stiffnesses(&self) -> Vec<(usize, usize, D::Vector, f64, f64, f64)> {
        let c = &self.contacts;
        let b = &self.balls;
        let mut out = Vec::new();
        for k in 0..c.i.len() {
            let bi = c.extra_at(k).bond;
            if bi == NO_BOND {
                continue;
            }
            let bd = &self.bonds.bonds[bi as usize];
            let (kn, ks, kt, kb) = bd.stiffness();
            if kn == 0.0 && ks == 0.0 {
                continue;
            }
            let (i, j) = (c.i[k] as usize, c.j[k] as usize);
            let d = b.pos[j] - b.pos[i];
            let dist = d.norm();
            let n = if dist > 0.0 {
                d / dist
            } else {
                D::Vector::from3([1.0, 0.0, 0.0])
            };
            out.push((i, j, n, kn, ks, kt.max(kb)));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::contact::bond::{BondStiffness, ParallelBondParams};
    use crate::contact::{ContactModel, ContactTable};
    use crate::math::{D2, D3};
    use crate::world::Timestep;

    fn spec(ten: f64, coh: f64) -> BondSpec {
        let p = ParallelBondParams {
            rmul: 1.0,
            stiffness: BondStiffness::Deformability {
                emod: 1e9,
                kratio: 2.0,
            },
            ten,
            coh,
            fa: 0.0,
            mcf: 1.0,
        };
        BondSpec {
            rules: vec![BondRule {
                materials: None,
                groups: None,
                model: BondModel::Parallel(p),
                scatter: StrengthScatter::default(),
            }],
            gap: 1e-6,
            seed: 3,
        }
    }

    /// The state hash sees the bonds: their state, force and moments.
    #[test]
    fn state_hash_sees_bonds() {
        let mut w = World::<D3>::new(ContactTable::uniform(
            1,
            ContactModel::linear_deformability(1e9, 2.0, 0.5),
        ));
        w.balls.add(glam::DVec3::ZERO, 0.01, 2000.0, 0);
        w.balls
            .add(glam::DVec3::new(0.02, 0.0, 0.0), 0.01, 2000.0, 0);
        assert_eq!(w.install_bonds(&spec(1e6, 1e6)).unwrap(), 1);
        let h0 = w.state_hash();
        let saved = w.bonds.bonds[0];
        let changes: [fn(&mut Bond<D3>); 4] = [
            |b| b.fn_ += 1e-9,
            |b| b.fs.y = 1e-12,
            |b| b.mb.z = -1e-12,
            |b| b.state = crate::contact::bond::BROKE_TENSION,
        ];
        for change in changes {
            change(&mut w.bonds.bonds[0]);
            assert_ne!(w.state_hash(), h0);
            w.bonds.bonds[0] = saved;
            assert_eq!(w.state_hash(), h0);
        }
    }

    /// Two touching balls, both velocity-fixed, pulled apart along `dir` at speed v: each
    /// cycle the bond force grows by k̄_nĀ v Δt exactly; it breaks in tension on the first
    /// cycle at which F̄ ≥ σ̄_c Ā, and after the break no force remains (the balls are apart).
    fn two_ball_tension<D: Dim>(dir: D::Vector) {
        let r = 0.01;
        let mut w = World::<D>::new(ContactTable::uniform(
            1,
            ContactModel::linear_deformability(1e9, 2.0, 0.5),
        ));
        w.timestep = Timestep::Fixed(1e-6);
        w.balls.add(D::Vector::ZERO, r, 2000.0, 0);
        w.balls.add(dir * (2.0 * r), r, 2000.0, 0);
        for i in 0..2 {
            for k in 0..D::N {
                w.balls.fix_translation(i, k, true);
            }
            for k in 0..<D::Ang as Vector>::DOF {
                w.balls.fix_rotation(i, k, true);
            }
        }
        let ten = 1e6;
        assert_eq!(w.install_bonds(&spec(ten, 1e12)).unwrap(), 1);
        let v = 0.01;
        w.balls.vel[1] = dir * v;
        let bd = w.bonds().bonds[0];
        let step_force = bd.kn * bd.geom.area * v * 1e-6;
        let f_break = ten * bd.geom.area;
        let mut k = 0u64;
        while w.bonds().cracks.is_empty() {
            w.step().unwrap();
            k += 1;
            if k == 10 {
                // Bond stiffness: the force is exactly k̄_nĀ × opening (opening = 10 v Δt).
                let f = w.balls.last_force(1).dot(dir);
                assert!(
                    ((-f) - 10.0 * step_force).abs() < 1e-9 * 10.0 * step_force,
                    "{f} vs {}",
                    10.0 * step_force
                );
            }
            assert!(k < 10 * (f_break / step_force) as u64, "never broke");
        }
        let c = w.bonds().cracks[0];
        assert_eq!(c.mode, BreakMode::Tension);
        // Broke on the first cycle at or past the strength: within one force increment.
        let sigma = c.info.sigma;
        assert!(
            sigma >= ten && sigma < ten + step_force / bd.geom.area * (1.0 + 1e-9),
            "σ at break {sigma}"
        );
        assert_eq!(w.bond_counts().intact, 0);
        w.step().unwrap();
        assert_eq!(w.balls.last_force(1), D::Vector::ZERO);
        // The crack sits at the contact point, midway between the centres.
        let mid = (w.balls.pos[0] + w.balls.pos[1]) * 0.5;
        let cp = D::Vector::from3(c.pos);
        assert!((cp - mid).norm() < 0.05 * r);
    }

    #[test]
    fn two_balls_break_in_tension_at_strength_in_the_world_2d_3d() {
        two_ball_tension::<D2>(glam::DVec2::new(0.6, 0.8));
        two_ball_tension::<D3>(glam::DVec3::new(2.0, -1.0, 2.0) / 3.0);
    }

    /// Two free spheres joined by a parallel bond (strength `ten`), without gravity or
    /// damping, thrown apart along x at `speed` each, sideways and spinning, so that every
    /// part of the bond is loaded: the largest drift of kinetic + strain energy + what the
    /// ledger books (slip, breakage) over `steps`, relative to the kinetic energy at the
    /// start, and the final report. Δt is a thousandth of the bond's axial period T: the
    /// energy so measured then wanders by about (ωΔt)²/4 = 1e-5 of the energy in the bond
    /// (measured: 1.4e-5; 1.0e-5 thrown along x alone; 2.5e-4 at T/200, so the error is the
    /// integrator's, falling as Δt²).
    fn bonded_pair_energy(ten: f64, speed: f64, steps: u64) -> (f64, crate::EnergyReport) {
        use glam::DVec3;
        let r = 0.01;
        let mut w = World::<D3>::new(ContactTable::uniform(
            1,
            ContactModel::linear_deformability(1e9, 2.0, 0.5),
        ));
        // A gap of 50 µm, which the bond spans and the balls never close (their motion
        // is a few µm), so that the bond alone joins them.
        w.balls.add(DVec3::ZERO, r, 2000.0, 0);
        w.balls
            .add(DVec3::new(2.0 * r + 5e-5, 0.0, 0.0), r, 2000.0, 0);
        let spec = BondSpec {
            gap: 1e-4,
            ..spec(ten, 1e12)
        };
        assert_eq!(w.install_bonds(&spec).unwrap(), 1);
        let bd = w.bonds().bonds[0];
        let m = w.balls.mass[0];
        let omega = (bd.kn * bd.geom.area / (0.5 * m)).sqrt();
        w.timestep = Timestep::Fixed(2.0 * std::f64::consts::PI / omega / 1000.0);
        w.track_energy = true;
        w.balls.vel[0] = DVec3::new(-speed, 0.3 * speed, 0.0);
        w.balls.vel[1] = DVec3::new(speed, -0.3 * speed, 0.1 * speed);
        w.balls.spin[0] = DVec3::new(2.0 * speed / r, 0.0, 0.5 * speed / r);
        w.balls.spin[1] = DVec3::new(0.0, -speed / r, 0.0);
        let total = |w: &World<D3>| w.energy_report().total();
        w.cycle(1).unwrap();
        let e0 = total(&w);
        let k0 = w.energy_report().kinetic_translational;
        let mut worst: f64 = 0.0;
        for _ in 0..steps / 10 {
            w.cycle(10).unwrap();
            worst = worst.max((total(&w) - e0).abs() / k0);
        }
        (worst, w.energy_report())
    }

    /// A bond that holds: its strain energy closes the balance to 1e-4, seven times the
    /// integrator's error above (without it, the drift is the whole energy in the bond, up
    /// to all of the kinetic energy).
    #[test]
    fn bond_strain_energy_closes_the_balance() {
        let (worst, e) = bonded_pair_energy(1e12, 0.05, 20_000);
        assert!(worst < 1e-4, "drift {worst:.2e} of the kinetic energy");
        assert!(e.strain > 0.0 && e.ledger.breakage == 0.0);
    }

    /// A bond that breaks in tension: the energy it held is booked as released by the break,
    /// and the balance closes across the break. The bond breaks within its first 30 cycles,
    /// loaded by some 7 % of its energy per cycle; booking the mean of what it held before
    /// and with its last cycle's increments closes the balance to second order (measured:
    /// 2.8e-5 of the kinetic energy, against 1.4e-3 when booking what it held before).
    #[test]
    fn a_breaking_bond_books_the_energy_it_released() {
        let (worst, e) = bonded_pair_energy(2e5, 0.5, 20_000);
        assert_eq!(e.strain, 0.0, "the bond broke and the balls flew apart");
        assert!(
            e.ledger.breakage > 1e-2 * e.kinetic_translational,
            "released {:.3e} J",
            e.ledger.breakage
        );
        assert!(worst < 1e-4, "drift {worst:.2e} of the kinetic energy");
    }

    /// Two free spheres joined at their contact by a contact bond (the linear contact's
    /// stiffnesses, incremental normal force, friction `mu`, S_F = 4 N), without gravity or
    /// damping, thrown together, sideways and spinning, for 20 000 cycles of a thousandth of
    /// the contact's normal period (as [`bonded_pair_energy`]). The bond breaks in shear
    /// while compressed and hands its forces to the linear springs; then the contact slides
    /// and the balls bounce apart. Returns the largest drift of the balance (kinetic, strain,
    /// slip, breakage) relative to the kinetic energy at the start, the final report, the
    /// strain energy just after the break, the crack and the bond's shear stiffness.
    fn contact_bond_handover(mu: f64) -> (f64, crate::EnergyReport, f64, Crack, f64) {
        use crate::contact::bond::ContactBondParams;
        use crate::contact::model::LinMode;
        use glam::DVec3;
        let r = 0.01;
        let model = ContactModel {
            lin_mode: LinMode::Incremental,
            ..ContactModel::linear_deformability(1e9, 2.0, mu)
        };
        let mut w = World::<D3>::new(ContactTable::uniform(1, model));
        w.balls.add(DVec3::ZERO, r, 2000.0, 0);
        w.balls.add(DVec3::new(2.0 * r, 0.0, 0.0), r, 2000.0, 0);
        let spec = BondSpec {
            rules: vec![BondRule {
                materials: None,
                groups: None,
                model: BondModel::Contact(ContactBondParams {
                    tensile_force: 1e6,
                    shear_force: 4.0,
                }),
                scatter: StrengthScatter::default(),
            }],
            gap: 1e-6,
            seed: 3,
        };
        assert_eq!(w.install_bonds(&spec).unwrap(), 1);
        let bd = w.bonds().bonds[0];
        let m = w.balls.mass[0];
        let omega = (bd.kn / (0.5 * m)).sqrt();
        w.timestep = Timestep::Fixed(2.0 * std::f64::consts::PI / omega / 1000.0);
        w.track_energy = true;
        let speed = 0.05;
        w.balls.vel[0] = DVec3::new(speed, 0.5 * speed, -0.3 * speed);
        w.balls.vel[1] = DVec3::new(-speed, -0.5 * speed, 0.2 * speed);
        w.balls.spin[0] = DVec3::new(0.3 * speed / r, 0.0, 0.2 * speed / r);
        w.balls.spin[1] = DVec3::new(0.0, -0.2 * speed / r, 0.0);
        let total = |w: &World<D3>| w.energy_report().total();
        w.cycle(1).unwrap();
        let (e0, k0) = (total(&w), w.energy_report().kinetic_translational);
        let mut worst: f64 = 0.0;
        let mut strain_after_break = 0.0;
        for _ in 0..2000 {
            w.cycle(10).unwrap();
            worst = worst.max((total(&w) - e0).abs() / k0);
            if !w.bonds().cracks.is_empty() && strain_after_break == 0.0 {
                strain_after_break = w.energy_report().strain;
            }
        }
        let crack = *w.bonds().cracks.first().expect("the bond broke");
        assert_eq!(crack.mode, BreakMode::Shear);
        let sigma = crack.info.sigma;
        assert!(sigma < 0.0, "compressed at the break (σ {sigma})");
        let e = w.energy_report();
        assert!(e.ledger.slip > 0.0, "the contact slid after the break");
        assert_eq!(e.strain, 0.0, "the balls bounced apart");
        (worst, e, strain_after_break, crack, bd.ks)
    }

    /// Within the Coulomb limit (μ = 0.5: |F_s| = 4 N against μF_n ≈ 7 N) the forces are
    /// handed over unaltered: the springs hold them on, and the break releases only a
    /// second-order remainder of its last increment. The balance closes to 1e-4, five times
    /// the measured 2.1e-5. (Booking the mean of what the bond held, less what the springs
    /// took, left 2.5e-3: the handed energy was counted twice.)
    #[test]
    fn a_contact_bond_breaking_in_shear_hands_its_forces_over() {
        let (worst, e, strain_after, _, _) = contact_bond_handover(0.5);
        assert!(strain_after > 0.0, "nothing handed over");
        let released = e.ledger.breakage;
        assert!(
            released.abs() < 1e-3 * strain_after,
            "released {released:.3e} J of {strain_after:.3e} J handed over"
        );
        assert!(worst < 1e-4, "drift {worst:.2e} of the kinetic energy");
    }

    /// Past the Coulomb limit (μ = 0.2: μF_n ≈ 2.7 N) the shear force is cut to the limit as
    /// it is handed over, so the break releases the cut's energy, (|F_s|² − (μF_n)²)/2k_s
    /// from the forces at the break, to 1 % (the remainder is second order in the last
    /// increment, 1e-3 of it above), and the balance closes to the same 1e-4 (measured
    /// 2.1e-5).
    #[test]
    fn a_contact_bond_past_the_coulomb_limit_releases_the_cut() {
        let (worst, e, _, crack, ks) = contact_bond_handover(0.2);
        let area = crack.radius * crack.radius * std::f64::consts::PI;
        let (fs, fnv) = (crack.info.tau * area, -crack.info.sigma * area);
        let lim = 0.2 * fnv;
        assert!(
            fs > 1.2 * lim,
            "the cut matters: |F_s| {fs} N, μF_n {lim} N"
        );
        let cut = (fs * fs - lim * lim) / (2.0 * ks);
        let released = e.ledger.breakage;
        assert!(
            (released - cut).abs() < 1e-2 * cut,
            "released {released:.4e} J, the cut {cut:.4e} J"
        );
        assert!(worst < 1e-4, "drift {worst:.2e} of the kinetic energy");
    }

    /// Two joint sets that cut the same pairs: the later install replaces the earlier joint
    /// and says so, the bonded joint it replaces leaves the initial bond count, and a pair
    /// that comes within range later takes the later set's joint too.
    #[test]
    fn a_later_joint_set_replaces_an_earlier_one_where_both_cut() {
        use glam::DVec3;
        let r = 0.01;
        let mut w = World::<D3>::new(ContactTable::uniform(
            1,
            ContactModel::linear_deformability(1e9, 2.0, 0.5),
        ));
        // Pair (0, 1) touches across the plane x = r; balls 2 and 3, further along y, lie
        // across it too, out of the neighbour range (a gap of 2r against a skin of r/2).
        w.balls.add(DVec3::ZERO, r, 2000.0, 0);
        w.balls.add(DVec3::new(2.0 * r, 0.0, 0.0), r, 2000.0, 0);
        w.balls.add(DVec3::new(0.0, 10.0 * r, 0.0), r, 2000.0, 0);
        w.balls
            .add(DVec3::new(4.0 * r, 10.0 * r, 0.0), r, 2000.0, 0);
        w.skin = 0.5 * r;
        let params = |friction: f64, bonded: bool| SmoothJointParams {
            kn: 5e10,
            ks: 2.5e10,
            friction,
            dilation: 0.0,
            bonded,
            ten: if bonded { 1e6 } else { 0.0 },
            coh: if bonded { 1e6 } else { 0.0 },
            fa: 0.0,
            rmul: 1.0,
            large_strain: false,
        };
        let at = DVec3::new(r, 0.0, 0.0);
        let (a, b) = (
            JointSet::plane(90.0, 90.0, at),
            JointSet::plane(80.0, 90.0, at),
        );
        let first = w
            .install_joints(&a, &params(0.3, true), 1e-6, None)
            .unwrap();
        assert_eq!(
            first,
            JointsInstalled {
                joints: 1,
                replaced_bonds: 0,
                replaced_joints: 0
            }
        );
        assert_eq!(w.bond_counts().initial, 1);
        let second = w
            .install_joints(&b, &params(0.6, false), 1e-6, None)
            .unwrap();
        assert_eq!(
            second,
            JointsInstalled {
                joints: 1,
                replaced_bonds: 0,
                replaced_joints: 1
            }
        );
        // The bonded joint of the first set is gone and not a crack; the pair has the second.
        assert_eq!(w.bond_counts().initial, 0);
        let pair = |w: &World<D3>, i: u32, j: u32| {
            (0..w.contacts.len())
                .find(|&k| (w.contacts.i[k], w.contacts.j[k]) == (i, j))
                .expect("the pair is listed")
        };
        let bond_of = |w: &World<D3>, i: u32, j: u32| {
            w.bonds().bonds[w.contacts.extra_at(pair(w, i, j)).bond as usize]
        };
        let held = bond_of(&w, 0, 1);
        assert_eq!(
            (held.kind, held.mu, held.is_bonded()),
            (BondKind::Joint, 0.6, false)
        );
        let normal_b = b.cut(w.balls.pos[0], w.balls.pos[1]).unwrap();
        assert!((held.jn - normal_b / normal_b.norm()).length() < 1e-15);
        // Balls 2 and 3 come within range (a gap of r/10): the rebuild gives their new pair
        // the later set's joint, unbonded and large-strain.
        w.balls.pos[3].x = 2.1 * r;
        w.invalidate();
        w.prime_now().unwrap();
        let later = bond_of(&w, 2, 3);
        assert_eq!(
            (later.kind, later.mu, later.large_strain),
            (BondKind::Joint, 0.6, true)
        );
    }

    /// Two free spheres across an unbonded smooth joint whose plane is normal to their line
    /// of centres (k_nĀ as the contacts above, k_s = k_n/2, μ = 0.3, dilation `psi`), without
    /// gravity or damping, thrown together and sideways, so that the joint slides while it
    /// is compressed; Δt a thousandth of the joint's normal period. Returns the largest drift
    /// of the balance relative to the kinetic energy at the start, and the final report.
    fn sliding_joint_energy(psi: f64) -> (f64, crate::EnergyReport) {
        use glam::DVec3;
        let r = 0.01;
        let mut w = World::<D3>::new(ContactTable::uniform(
            1,
            ContactModel::linear_deformability(1e9, 2.0, 0.5),
        ));
        w.balls.add(DVec3::ZERO, r, 2000.0, 0);
        w.balls.add(DVec3::new(2.0 * r, 0.0, 0.0), r, 2000.0, 0);
        let p = SmoothJointParams {
            kn: 5e10,
            ks: 2.5e10,
            friction: 0.3,
            dilation: psi,
            bonded: false,
            ten: 0.0,
            coh: 0.0,
            fa: 0.0,
            rmul: 1.0,
            large_strain: false,
        };
        let set = JointSet::plane(90.0, 90.0, DVec3::new(r, 0.0, 0.0));
        assert_eq!(w.install_joints(&set, &p, 1e-6, None).unwrap().joints, 1);
        let bd = w.bonds().bonds[0];
        let (kn, _, _, _) = bd.stiffness();
        let omega = (kn / (0.5 * w.balls.mass[0])).sqrt();
        w.timestep = Timestep::Fixed(2.0 * std::f64::consts::PI / omega / 1000.0);
        w.track_energy = true;
        let speed = 0.05;
        w.balls.vel[0] = DVec3::new(speed, 0.6 * speed, -0.2 * speed);
        w.balls.vel[1] = DVec3::new(-speed, -0.6 * speed, 0.3 * speed);
        w.balls.spin[1] = DVec3::new(0.0, 0.0, 0.5 * speed / r);
        let total = |w: &World<D3>| w.energy_report().total();
        w.cycle(1).unwrap();
        let (e0, k0) = (total(&w), w.energy_report().kinetic_translational);
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            w.cycle(10).unwrap();
            worst = worst.max((total(&w) - e0).abs() / k0);
        }
        (worst, w.energy_report())
    }

    /// A smooth joint that slides books its slip: the balance closes to 1e-4 of the kinetic
    /// energy (measured 8.9e-6, the integrator's error, as for the bonds above), without and
    /// with dilation (measured 9.2e-6; its normal force, fed by the sliding, the balls'
    /// rebound takes back, so the net slip is smaller). Without the booking, the slip (6.5 %
    /// of the final kinetic energy here) went missing from the balance.
    #[test]
    fn a_sliding_smooth_joint_books_its_slip() {
        let (worst, e) = sliding_joint_energy(0.0);
        let k = e.kinetic_translational + e.kinetic_rotational;
        assert!(e.ledger.slip > 0.02 * k, "slip {:.3e} J", e.ledger.slip);
        assert!(worst < 1e-4, "drift {worst:.2e} of the kinetic energy");
        let (worst_d, e_d) = sliding_joint_energy(10.0);
        assert!(e_d.ledger.slip > 0.0 && e_d.ledger.slip < e.ledger.slip);
        assert!(
            worst_d < 1e-4,
            "dilating: drift {worst_d:.2e} of the kinetic energy"
        );
    }

    #[test]
    fn bonds_enter_the_timestep_and_fragments_count_components() {
        let r = 0.01;
        let mut w = World::<D2>::new(ContactTable::uniform(
            1,
            ContactModel::linear_deformability(1e9, 2.0, 0.5),
        ));
        // Three touching balls in a row and one apart.
        for x in [0.0, 2.0 * r, 4.0 * r, 10.0 * r] {
            w.balls.add(glam::DVec2::new(x, 0.0), r, 2000.0, 0);
        }
        w.prime_now().unwrap();
        let dt0 = w.critical_timestep();
        assert_eq!(w.install_bonds(&spec(1e6, 1e6)).unwrap(), 2);
        let dt1 = w.critical_timestep();
        assert!(
            dt1 < dt0,
            "bond stiffness must shorten the critical step: {dt1} vs {dt0}"
        );
        let f = w.fragments();
        assert_eq!(f.balls, vec![3, 1]);
        assert_eq!(f.label, vec![0, 0, 0, 1]);
        let d = f.equivalent_diameter::<D2>();
        assert!((d[0] - 2.0 * r * 3f64.sqrt()).abs() < 1e-12);
        // The same seed gives the same strengths.
        let mut s2 = spec(1e6, 1e6);
        if let BondModel::Parallel(_) = s2.rules[0].model {
            s2.rules[0].scatter = StrengthScatter {
                ten_sd: 1e5,
                coh_sd: 1e5,
            };
        }
        let strengths = |seed: u64| {
            let mut w2 = World::<D2>::new(ContactTable::uniform(
                1,
                ContactModel::linear_deformability(1e9, 2.0, 0.5),
            ));
            for x in [0.0, 2.0 * r, 4.0 * r] {
                w2.balls.add(glam::DVec2::new(x, 0.0), r, 2000.0, 0);
            }
            let mut sp = s2.clone();
            sp.seed = seed;
            w2.install_bonds(&sp).unwrap();
            w2.bonds().bonds.iter().map(|b| b.ten).collect::<Vec<_>>()
        };
        assert_eq!(strengths(5), strengths(5));
        assert_ne!(strengths(5), strengths(6));
    }

    #[test]
    fn pcg_is_reproducible_and_normal_has_right_moments() {
        let mut a = Pcg32::new(42, 7);
        let mut b = Pcg32::new(42, 7);
        for _ in 0..10 {
            assert_eq!(a.next_u32(), b.next_u32());
        }
        let mut g = Pcg32::new(1, 1);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| g.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // Standard error of the mean 1/√n ≈ 2.2e-3; of the variance √(2/n) ≈ 3.2e-3: 5σ bounds.
        assert!(mean.abs() < 0.011, "mean {mean}");
        assert!((var - 1.0).abs() < 0.016, "var {var}");
        assert!((0..1000).all(|_| g.normal_nonneg(1.0, 2.0) >= 0.0));
    }
}
