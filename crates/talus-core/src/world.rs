//! `World<D>`: owns the model state and runs the cycle in a fixed, documented order.
//!
//! One cycle (velocity Verlet, equivalent to PFC's centred-difference update):
//! 1. half kick v += ½Δt a, then drift x += v Δt (fixed degrees of freedom keep their
//!    prescribed velocity); walls advance;
//! 2. neighbour lists are rebuilt if a ball moved more than half the skin;
//! 3. contact forces (ball–ball in parallel over pairs, then a per-ball gather with the
//!    ball–wall contacts), gravity and applied forces, local damping → a;
//! 4. second half kick v += ½Δt a.
//!
//! Dashpots and local damping see the mid-step velocity v(t+½Δt), as in PFC; velocities
//! reported between cycles are full-step values, as in LAMMPS.

use crate::balls::Balls;
use crate::contact::law::{tangent_stiffness, ContactHistory};
use crate::contact::{ContactTable, DashpotCoefficients};
use crate::detect::{BallContacts, WallContacts};
use crate::forces::{
    gather, pair_pass, vector_gather, within_bound, ForceParams, Mirrors, BOUND, TINY,
};
use crate::math::{det_sum, Dim, Vector};
use crate::travel::Travel;
use crate::walls::Wall;
use rayon::prelude::*;
use std::time::Instant;

/// Checkpoint header; the last byte is the layout version, raised whenever the serialised
/// world changes shape (2: force-block contact lists; 3: displacement origins in place of
/// summed displacements; 4: damping sides in place of the last accelerations), so that an
/// old file is refused instead of being misread.
const CHECKPOINT_MAGIC: &[u8] = b"TALUSCK4";

/// How the timestep is chosen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Timestep {
    /// A fixed timestep [s].
    Fixed(f64),
    /// f × the stiffness-based critical timestep (MODELS.md §3.3), recomputed at rebuilds.
    Auto { safety: f64 },
}

/// The run stopped because the state became unphysical.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("ball {ball_id} has a non-finite {what} at step {step} (t = {time:.6e} s): the timestep ({dt:.3e} s) is probably too large for the contact stiffness")]
    NotFinite {
        ball_id: u32,
        what: &'static str,
        step: u64,
        time: f64,
        dt: f64,
    },
    #[error("ball {ball_id} overlaps {with} by {ratio:.3} of its radius at step {step} (t = {time:.6e} s), above the limit {limit}: the timestep ({dt:.3e} s) is probably too large, or the stiffness too low for the load")]
    Overlap {
        ball_id: u32,
        with: &'static str,
        ratio: f64,
        limit: f64,
        step: u64,
        time: f64,
        dt: f64,
    },
}

/// Running totals of energy (J) when tracking is on.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyLedger {
    /// Dissipated by Coulomb slip and rolling slip.
    pub slip: f64,
    /// Dissipated by dashpots.
    pub dashpot: f64,
    /// Dissipated by local damping.
    pub local_damping: f64,
    /// Work done on the balls by moving walls.
    pub boundary: f64,
    /// Elastic energy released by bonds that broke.
    #[serde(default)]
    pub breakage: f64,
}

/// Energy of the current state [J].
#[derive(Clone, Copy, Debug, Default)]
pub struct EnergyReport {
    pub kinetic_translational: f64,
    pub kinetic_rotational: f64,
    /// Gravitational potential −Σ m g·x (zero at the origin).
    pub gravitational: f64,
    /// Elastic energy stored in contacts and bonds.
    pub strain: f64,
    pub ledger: EnergyLedger,
}

impl EnergyReport {
    /// Mechanical energy plus what was dissipated, minus the boundary work: constant when the
    /// books balance.
    pub fn total(&self) -> f64 {
        self.kinetic_translational
            + self.kinetic_rotational
            + self.gravitational
            + self.strain
            + self.ledger.slip
            + self.ledger.dashpot
            + self.ledger.local_damping
            + self.ledger.breakage
            - self.ledger.boundary
    }
}

/// Wall-clock time spent per stage [s] (for profiling, never asserted).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct StageTimers {
    pub integrate: f64,
    pub detect: f64,
    pub pair_forces: f64,
    pub gather: f64,
    /// `detect` in parts (not checkpointed).
    #[serde(skip)]
    pub rebuild: RebuildTimers,
}

/// Wall-clock time spent in the parts of the neighbour-list rebuilds [s], which `detect`
/// sums: reordering the balls, the pair search, the merge into the pair list (history
/// carried over, list index and slots), the wall candidates, and the rest.
#[derive(Clone, Copy, Debug, Default)]
pub struct RebuildTimers {
    pub reorder: f64,
    pub search: f64,
    pub merge: f64,
    pub walls: f64,
    pub rest: f64,
}

/// Unbalanced-force ratios (MODELS.md §3.4).
#[derive(Clone, Copy, Debug, Default)]
pub struct Ratios {
    /// mean |F_unbalanced| / mean |applied|.
    pub mean: f64,
    /// max |F_unbalanced| / mean |applied|.
    pub max: f64,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct World<D: Dim> {
    pub balls: Balls<D>,
    pub walls: Vec<Wall<D>>,
    pub models: ContactTable,
    /// Gravitational acceleration [m/s²].
    pub gravity: D::Vector,
    /// Simulated time [s].
    pub time: f64,
    pub steps: u64,
    pub timestep: Timestep,
    /// Current timestep [s].
    pub dt: f64,
    /// Verlet skin [m].
    pub skin: f64,
    /// Stop when an overlap exceeds this fraction of the smaller radius.
    pub max_overlap_ratio: f64,
    /// Track dissipated and stored energy (costs a little per contact).
    pub track_energy: bool,
    /// Accumulate the force magnitudes that the unbalanced-force ratios need (a square
    /// root per contact); `solve` switches it on for its own cycles.
    pub track_ratios: bool,
    /// Always run the composed contact law and the plain gather loop, never their
    /// specialised forms (the linear law, the gather for spheres in AVX2 registers), which
    /// give the same bits; this switch exists to check that.
    #[serde(skip)]
    pub composed_law_only: bool,
    pub energy: EnergyLedger,
    #[serde(skip)]
    pub timers: StageTimers,
    /// Number of neighbour-list rebuilds so far.
    pub rebuilds: u64,
    /// Reorder balls by cell (`detect::curve`) every this many rebuilds (0: never), for cache
    /// locality. Ball indices change; ball `id`s do not.
    pub reorder_interval: u64,
    pub(crate) contacts: BallContacts<D>,
    pub(crate) wall_contacts: WallContacts<D>,
    /// Bonds (parallel, contact, smooth joints) and the crack log.
    pub(crate) bonds: crate::bonds::BondStore<D>,
    ref_pos: Vec<D::Vector>,
    primed: bool,
    strain_energy: f64,
    #[serde(skip)]
    pair_energy: Vec<[f64; 3]>,
    #[serde(skip)]
    ball_energy: Vec<[f64; 5]>,
    #[serde(skip)]
    xr: Vec<(D::Vector, f64)>,
    #[serde(skip)]
    kin: Vec<crate::forces::Kin<D>>,
    /// `xr` and `kin` were written by this cycle's drift pass and nothing has changed the
    /// balls since (no rebuild, which may reorder them), so the force pass need not copy them.
    #[serde(skip)]
    mirrors_fresh: bool,
    /// Inside [`World::cycle`]: true when the gather has already done the next cycle's
    /// drift into `xr` and `kin` only, which the ball arrays take at the next gather or
    /// before a list rebuild. Always false between calls.
    #[serde(skip)]
    pending: bool,
    /// How far that drift took the balls from their reference positions.
    #[serde(skip)]
    pending_moved: Moved,
    /// An upper bound on that distance for the balls' current positions (see
    /// [`crate::travel`]); unknown after a load, so that the next test measures.
    #[serde(skip)]
    travel: Travel,
    /// Whether that drift and the balls' constant numbers lie within `forces::BOUND` (as
    /// the gather that did it measured).
    #[serde(skip)]
    pending_bounded: bool,
    /// Whether the balls' constant numbers lie within `forces::BOUND`'s limits, as measured
    /// when the running chain of fused cycles began (nothing changes them inside one).
    #[serde(skip)]
    constants_bounded: bool,
    /// The per-ball constants at their neutral value for every ball, measured with
    /// `constants_bounded`.
    #[serde(skip)]
    unused: crate::forces::Unused,
    /// Per wall-touching ball: its wall sums of this cycle, from the wall pass (for the gather
    /// for spheres) or from the last fused plain gather (for its replay on error).
    #[serde(skip)]
    wall_sums: Vec<crate::forces::WallSum<D>>,
    /// How the force passes' items are shared among the threads (see `forces::Schedule`).
    #[serde(skip)]
    schedule: crate::forces::Schedule,
    /// Whether a chain of cycles serves its force passes by a spinning team of the pool's
    /// threads (`forces::Team`; see [`World::set_spinning_team`]).
    #[serde(skip)]
    spinning_team: bool,
}

/// How far a drift took the balls from their reference positions.
#[derive(Clone, Copy, Debug)]
enum Moved {
    /// Measured: the largest squared displacement.
    Exact(f64),
    /// An upper bound on the largest displacement (see [`crate::travel`]).
    Bound(f64),
}

impl Default for Moved {
    fn default() -> Self {
        Moved::Exact(0.0)
    }
}

impl<D: Dim> World<D> {
    pub fn new(models: ContactTable) -> Self {
        World {
            balls: Balls::default(),
            walls: vec![],
            models,
            gravity: D::Vector::ZERO,
            time: 0.0,
            steps: 0,
            timestep: Timestep::Auto { safety: 0.8 },
            dt: 0.0,
            skin: 0.0,
            max_overlap_ratio: 0.5,
            track_energy: false,
            track_ratios: true,
            composed_law_only: false,
            energy: EnergyLedger::default(),
            timers: StageTimers::default(),
            rebuilds: 0,
            reorder_interval: 0,
            contacts: BallContacts::default(),
            wall_contacts: WallContacts::default(),
            bonds: crate::bonds::BondStore::default(),
            ref_pos: vec![],
            primed: false,
            strain_energy: 0.0,
            pair_energy: vec![],
            ball_energy: vec![],
            xr: vec![],
            kin: vec![],
            mirrors_fresh: false,
            pending: false,
            pending_moved: Moved::Exact(0.0),
            travel: Travel::default(),
            pending_bounded: false,
            constants_bounded: false,
            unused: Default::default(),
            wall_sums: vec![],
            schedule: Default::default(),
            spinning_team: false,
        }
    }

    /// Ball–ball contacts (Verlet pairs; `hist[k].is_active()` tells which touch).
    pub fn ball_contacts(&self) -> &BallContacts<D> {
        &self.contacts
    }
    pub fn wall_contacts(&self) -> &WallContacts<D> {
        &self.wall_contacts
    }

    /// Mark the state as changed from outside (balls added or removed, radii changed):
    /// lists and forces are rebuilt before the next cycle.
    pub fn invalidate(&mut self) {
        self.primed = false;
    }

    fn default_skin(&self) -> f64 {
        if self.skin > 0.0 {
            self.skin
        } else {
            // 10 % of the mean radius: a common choice balancing list size and rebuild rate.
            let n = self.balls.len().max(1) as f64;
            0.2 * self.balls.radius.iter().sum::<f64>() / n
        }
    }

    fn rebuild(&mut self) {
        self.mirrors_fresh = false;
        let t0 = Instant::now();
        let skin = self.default_skin();
        self.skin = skin;
        let rmax = self.balls.radius.iter().cloned().fold(0.0, f64::max);
        for w in &mut self.walls {
            w.prepare(2.0 * (rmax + skin));
        }
        if self.reorder_interval > 0 && self.rebuilds.is_multiple_of(self.reorder_interval) {
            self.reorder(2.0 * rmax + skin);
        }
        let t1 = Instant::now();
        self.contacts.free_derived();
        // The force pass's copies and the reference positions are made again after the
        // rebuild (the ball arrays hold the state: no drift is pending here), so a large
        // model need not hold them through its peak of memory. (A small model's are blocks
        // of the allocator's heaps, which would keep them anyway; see `memory`.)
        debug_assert!(!self.pending);
        if self.balls.len() >= crate::memory::LARGE {
            (self.xr, self.kin, self.ref_pos) = (Vec::new(), Vec::new(), Vec::new());
        }
        let pairs = (self.contacts).find_pairs(&self.balls.pos, &self.balls.radius, skin);
        let t2 = Instant::now();
        // The merge into the pair list is partly serial: the wall candidates, which do not
        // depend on it, are found meanwhile.
        let (nb, contacts, wc) = (
            self.balls.len(),
            &mut self.contacts,
            &mut self.wall_contacts,
        );
        let (merge, walls) = rayon::join(
            || {
                contacts.rebuild(pairs, nb);
                t2.elapsed().as_secs_f64()
            },
            || {
                let t = Instant::now();
                wc.rebuild(&self.balls.pos, &self.balls.radius, &self.walls, skin);
                t.elapsed().as_secs_f64()
            },
        );
        let t4 = Instant::now();
        self.attach_registered_joints();
        // In parallel: for a large model these are fresh pages (see above), whose faults
        // cost more than the copy. The largest |coordinate| is the same in any order.
        self.balls
            .pos
            .par_iter()
            .with_min_len(4096)
            .copied()
            .collect_into_vec(&mut self.ref_pos);
        let reach = (self.ref_pos.par_iter().with_min_len(4096))
            .map(|x| (0..D::N).map(|k| x.comp(k).abs()).fold(0.0, f64::max))
            .reduce(|| 0.0, f64::max);
        self.travel = Travel::at_rebuild(reach);
        for w in &mut self.walls {
            w.mark_rebuilt();
        }
        if self.balls.len() >= crate::memory::LARGE {
            self.contacts.free_room();
            crate::memory::release();
        }
        self.rebuilds += 1;
        let r = &mut self.timers.rebuild;
        r.reorder += (t1 - t0).as_secs_f64();
        r.search += (t2 - t1).as_secs_f64();
        r.merge += merge;
        r.walls += walls;
        r.rest += t4.elapsed().as_secs_f64();
        self.timers.detect += t0.elapsed().as_secs_f64();
    }

    /// Sort balls by cell (along the Morton curve, or in the grid's order for large
    /// assemblies: `detect::curve`) so that neighbours sit close in memory.
    fn reorder(&mut self, cell: f64) {
        let p3: Vec<[f64; 3]> = self.balls.pos.iter().map(|p| p.to3()).collect();
        let order = crate::detect::curve::reorder(&p3, cell, D::N);
        if order.iter().enumerate().all(|(k, &o)| k == o as usize) {
            return;
        }
        let n = order.len();
        let mut map = vec![None; n];
        for (new, &old) in order.iter().enumerate() {
            map[old as usize] = Some(new as u32);
        }
        self.balls.permute(&order);
        // A rebuild follows (`rebuild`).
        self.contacts.remap_for_rebuild(&map);
        self.wall_contacts.remap(&map, n);
    }

    /// Whether balls (largest squared displacement `max_d2` since the last rebuild) and
    /// walls together have moved more than half the skin.
    fn displaced_beyond_skin(&self, max_d2: f64) -> bool {
        self.beyond_skin(max_d2.sqrt())
    }

    /// Whether balls that moved `d` and the walls together have moved more than half the
    /// skin. (Rounding is monotonic, so a bound on `d` that passes passes the exact `d` too.)
    fn beyond_skin(&self, d: f64) -> bool {
        let wall_move = self
            .walls
            .iter()
            .map(|w| w.moved_since_rebuild())
            .fold(0.0, f64::max);
        d + wall_move > 0.5 * self.skin
    }

    /// Whether the balls, as the last drift left them (in the copies when one is pending),
    /// and the walls have moved more than half the skin since the last rebuild; keeps the
    /// travel bound. Measures exactly only where the bound does not settle it, so the
    /// answer is always the exact one.
    fn needs_rebuild(&mut self, moved: Moved) -> bool {
        let d2 = match moved {
            Moved::Exact(d2) => d2,
            Moved::Bound(b) => {
                if !self.beyond_skin(b) {
                    self.travel.advance_to(b);
                    return false;
                }
                self.measure_travel()
            }
        };
        self.travel.measured(d2);
        self.displaced_beyond_skin(d2)
    }

    /// The largest squared displacement from the reference positions of the positions the
    /// copies hold, as the gather would have measured it.
    fn measure_travel(&self) -> f64 {
        let refp = &self.ref_pos;
        (self.xr.par_iter().zip(refp.par_iter()))
            .with_min_len(1024)
            .map(|(xr, r)| (xr.0 - *r).norm2())
            .reduce(|| 0.0, f64::max)
    }

    /// Compute forces and damped accelerations at the current state.
    /// With `kick` > 0, the second half kick v += a·kick is applied too (fused into the
    /// gather) and non-finite states are reported.
    /// With `fuse`, the gather also does the next cycle's first half kick and drift (into the
    /// per-ball copies: see `pending`), sparing that cycle a pass over the balls.
    fn compute_forces(&mut self, kick: f64, fuse: bool) -> Result<(), StepError> {
        let t0 = Instant::now();
        let params = ForceParams::<D> {
            models: &self.models,
            gravity: self.gravity,
            dt: self.dt,
            energy: self.track_energy,
            magnitudes: self.track_ratios,
            overlap_limit: self.max_overlap_ratio,
            kick,
            plain_gather: self.composed_law_only,
        };
        // The gathers in vector registers (spheres, discs) take their wall contacts from
        // the pair pass's wall pass.
        let vector = vector_gather(&params);
        let walls = vector.then_some((
            &mut self.wall_contacts,
            &self.walls[..],
            &mut self.wall_sums,
        ));
        let pass = pair_pass(
            &mut self.balls,
            &mut self.contacts,
            &mut self.bonds.bonds,
            &params,
            &mut self.pair_energy,
            &mut self.xr,
            &mut self.kin,
            std::mem::take(&mut self.mirrors_fresh),
            self.composed_law_only,
            walls,
            &mut self.schedule,
        );
        if !pass.breaks.is_empty() {
            self.bonds.record(&pass.breaks, self.time);
            if self.track_energy {
                // In the breaks' order, which is the pairs' (whatever the thread count).
                self.energy.breakage += pass.breaks.iter().map(|e| e.energy).sum::<f64>();
            }
        }
        let t1 = Instant::now();
        let limit = self.max_overlap_ratio;
        let (w1, shares_bounded) = (pass.found.watch, pass.found.bounded);
        // The gathers in vector registers take their wall contacts from the wall pass.
        let (w_walls, walls_bounded) = (pass.found.wall_watch, pass.found.walls_bounded);
        let commit = std::mem::take(&mut self.pending);
        // A fused gather that cannot end in error need not leave the ball arrays as an error
        // would want them (`Mirrors::defer`): no overlap past the limit so far, and every
        // number it adds within `BOUND` (this cycle's shares and wall sums, and the drift and
        // the constant numbers that the last gather measured).
        let defer = fuse
            && commit
            && vector
            && std::mem::take(&mut self.pending_bounded)
            && shares_bounded
            && walls_bounded
            && w1.ratio <= limit
            && w_walls.ratio <= limit
            && self.constants_bounded
            && within_bound(self.gravity)
            && (0.0..=BOUND).contains(&self.dt);
        // A gather in vector registers measures the next drift's displacement only when the travel
        // bound may reach half the skin by then (see `crate::travel`); otherwise it measures
        // the drift's speed, which extends the bound.
        let measure = !vector || self.beyond_skin(self.travel.predicted());
        let refp: &[D::Vector] = if measure { &self.ref_pos } else { &[] };
        let mirrors = Mirrors {
            xr: &mut self.xr,
            kin: &mut self.kin,
            commit,
            drift: fuse.then_some((self.dt, refp)),
            wall_sums: &mut self.wall_sums,
            replay: false,
            defer,
            unused: self.unused,
        };
        let got = gather(
            &mut self.balls,
            &self.contacts,
            &mut self.wall_contacts,
            &self.walls,
            &params,
            &mut self.ball_energy,
            mirrors,
            &mut self.schedule,
        );
        let (bad, drift_bounded) = (got.bad, got.bounded);
        let moved = if measure {
            Moved::Exact(got.max_d2)
        } else {
            Moved::Bound(self.travel.after_drift(got.max_v2, self.dt))
        };
        // A gather in vector registers took its wall contacts from the wall pass.
        let w2 = if vector { w_walls } else { got.watch };
        // The copies now hold the next drift (taken up only if this cycle ends without
        // error), or this cycle's state, which a later rebuild or an outside change may
        // make stale.
        self.mirrors_fresh = false;
        self.timers.pair_forces += (t1 - t0).as_secs_f64();
        self.timers.gather += t1.elapsed().as_secs_f64();
        // Wall reactions, summed in a fixed order.
        for w in &mut self.walls {
            w.force = D::Vector::ZERO;
            w.moment = D::Ang::ZERO;
        }
        for e in &self.wall_contacts.entries {
            if e.hist.is_active() {
                let w = &mut self.walls[e.wall as usize];
                w.force += e.force;
                let c = w.center();
                w.moment += D::cross_vv(e.point - c, e.force);
            }
        }
        if self.track_energy {
            let pe = det_sum(&self.pair_energy, |e| e[0]);
            let pd = det_sum(&self.pair_energy, |e| e[1]);
            let ps = det_sum(&self.pair_energy, |e| e[2]);
            let be = &self.ball_energy;
            self.energy.slip += pe + det_sum(be, |e| e[0]);
            self.energy.dashpot += pd + det_sum(be, |e| e[1]);
            self.strain_energy = ps + det_sum(be, |e| e[2]);
            self.energy.boundary += det_sum(be, |e| e[3]);
            self.energy.local_damping += det_sum(be, |e| e[4]);
        }
        let over = [(w1, "another ball"), (w2, "a wall")]
            .into_iter()
            .find(|(w, _)| w.ratio > self.max_overlap_ratio);
        let not_finite = bad.filter(|_| kick != 0.0);
        if fuse && (over.is_some() || not_finite.is_some()) {
            debug_assert!(!defer, "a deferring gather ended in error");
            // That gather deferred the end state; write it as an unfused one would have,
            // so that the error leaves the state `step` would. (Wall reactions and energies
            // above are already those of the cycle; the replay changes neither.)
            let replay = Mirrors {
                xr: &mut self.xr,
                kin: &mut self.kin,
                commit: false,
                drift: None,
                wall_sums: &mut self.wall_sums,
                replay: true,
                defer: false,
                unused: Default::default(),
            };
            let p = ForceParams {
                energy: false,
                ..params
            };
            let (walls, e) = (&self.walls, &mut self.ball_energy);
            let (b, c, wc) = (&mut self.balls, &self.contacts, &mut self.wall_contacts);
            gather(b, c, wc, walls, &p, e, replay, &mut self.schedule);
        }
        if let Some((w, with)) = over {
            return Err(StepError::Overlap {
                ball_id: self.balls.id[w.ball],
                with,
                ratio: w.ratio,
                limit: self.max_overlap_ratio,
                step: self.steps,
                time: self.time,
                dt: self.dt,
            });
        }
        match not_finite {
            Some(i) => Err(self.not_finite(i)),
            None => {
                if fuse {
                    self.pending = true;
                    self.pending_moved = moved;
                    self.pending_bounded = drift_bounded;
                    self.mirrors_fresh = true;
                }
                Ok(())
            }
        }
    }

    /// Make the ball arrays take a drift that the gather did into the per-ball copies only.
    fn commit_pending(&mut self) {
        if std::mem::take(&mut self.pending) {
            let b = &mut self.balls;
            let (xr, kin) = (&self.xr, &self.kin);
            b.pos
                .par_iter_mut()
                .zip(b.vel.par_iter_mut().zip(b.spin.par_iter_mut()))
                .enumerate()
                .with_min_len(1024)
                .for_each(|(k, (x, (v, w)))| {
                    *x = xr[k].0;
                    *v = kin[k].vel;
                    *w = kin[k].spin;
                });
        }
    }

    fn prime(&mut self) -> Result<(), StepError> {
        self.rebuild();
        if let Timestep::Auto { safety } = self.timestep {
            self.dt = safety * self.critical_timestep();
        } else if let Timestep::Fixed(dt) = self.timestep {
            self.dt = dt;
        }
        // Forces at the initial state, without advancing history (dt = 0 leaves springs at
        // their current values).
        let dt = self.dt;
        let track = self.track_energy;
        self.track_energy = false;
        // Only the histories that differ from the default are kept aside (bit for bit): at a
        // first priming almost none do, and a full copy was the largest allocation of a
        // 100k-ball set-up.
        let saved_hist: Vec<(usize, ContactHistory<D>)> = (self.contacts.hist.iter().enumerate())
            .filter(|(_, h)| !h.is_untouched())
            .map(|(k, h)| (k, *h))
            .collect();
        let saved_extra = self.contacts.extra.clone();
        let saved_wall: Vec<_> = self
            .wall_contacts
            .entries
            .iter()
            .map(|e| (e.hist, e.extra))
            .collect();
        self.dt = 0.0;
        let r = self.compute_forces(0.0, false);
        self.dt = dt;
        self.track_energy = track;
        // Restore the histories: the priming evaluation must not count as a cycle.
        self.contacts.hist.fill(ContactHistory::default());
        for (k, h) in saved_hist {
            self.contacts.hist[k] = h;
        }
        self.contacts.extra = saved_extra;
        for (e, (h, x)) in self.wall_contacts.entries.iter_mut().zip(saved_wall) {
            e.hist = h;
            e.extra = x;
        }
        // Report the timestep the run will use, not the zero of the priming evaluation.
        r.map_err(|e| match e {
            StepError::Overlap {
                ball_id,
                with,
                ratio,
                limit,
                step,
                time,
                ..
            } => StepError::Overlap {
                ball_id,
                with,
                ratio,
                limit,
                step,
                time,
                dt,
            },
            StepError::NotFinite {
                ball_id,
                what,
                step,
                time,
                ..
            } => StepError::NotFinite {
                ball_id,
                what,
                step,
                time,
                dt,
            },
        })?;
        self.primed = true;
        Ok(())
    }

    /// Build neighbour lists and evaluate the initial forces now (otherwise done by the first
    /// cycle), so that set-up stays outside timed loops.
    pub fn prime_now(&mut self) -> Result<(), StepError> {
        if !self.primed {
            self.prime()?;
        }
        Ok(())
    }

    /// Run one cycle.
    pub fn step(&mut self) -> Result<(), StepError> {
        self.advance(false)
    }

    /// One cycle; with `fuse`, its gather does the next cycle's drift too (see `pending`).
    fn advance(&mut self, fuse: bool) -> Result<(), StepError> {
        if !self.primed {
            self.prime()?;
        }
        let dt = self.dt;
        let t0 = Instant::now();
        let h = 0.5 * dt;
        let have_ref = self.ref_pos.len() == self.balls.len();
        let moved = if self.pending {
            // The last gather did this cycle's drift.
            self.pending_moved
        } else {
            Moved::Exact(self.drift(dt))
        };
        for w in &mut self.walls {
            w.advance(self.time, dt);
        }
        self.time += dt;
        self.steps += 1;
        self.mirrors_fresh = true;
        self.timers.integrate += t0.elapsed().as_secs_f64();
        if !have_ref || self.needs_rebuild(moved) {
            self.commit_pending();
            self.rebuild();
            if let Timestep::Auto { safety } = self.timestep {
                self.dt = safety * self.critical_timestep();
            }
        }
        self.compute_forces(h, fuse)
    }

    /// First half kick and drift over Δt, writing the force pass's copies; returns the largest
    /// squared displacement since the last rebuild (0 without reference positions).
    fn drift(&mut self, dt: f64) -> f64 {
        let h = 0.5 * dt;
        let b = &mut self.balls;
        let refp = &self.ref_pos;
        let have_ref = refp.len() == b.pos.len();
        // The force pass's per-ball copies (centre and radius; velocities, mass and material)
        // are written here, where the new values are at hand, saving it a pass over the balls.
        let n = b.pos.len();
        self.xr.resize(n, (D::Vector::ZERO, 0.0));
        self.kin.resize(n, crate::forces::Kin::default());
        let (radius, mass, material) = (&b.radius, &b.mass, &b.material);
        // The last force evaluation's accelerations, formed again from its forces (see
        // `Balls::damping_sides`).
        let (force, moment, inertia) = (&b.force, &b.moment, &b.inertia);
        let inertia_of = |k: usize| crate::balls::solid_or::<D>(inertia, mass, radius, k);
        let (damp, damp_all) = (&b.damp, b.damp_all);
        let (fixity, sides) = (&b.fixity, &b.damping_sides);
        let max_d2 = b
            .vel
            .par_iter_mut()
            .zip(b.spin.par_iter_mut())
            .zip(b.pos.par_iter_mut())
            .zip(self.xr.par_iter_mut().zip(self.kin.par_iter_mut()))
            .enumerate()
            .with_min_len(1024)
            .map(|(k, (((v, w), x), (xr, kin)))| {
                let (a, aw) = crate::forces::acceleration::<D>(
                    force[k],
                    moment[k],
                    (mass[k], inertia_of(k)),
                    damp.get(k).copied().unwrap_or(damp_all),
                    fixity[k],
                    sides[k],
                );
                *v += a * h;
                *w += aw * h;
                *x += *v * dt;
                *xr = (*x, radius[k]);
                *kin = crate::forces::Kin::new(*v, *w, mass[k], material[k]);
                if have_ref {
                    (*x - refp[k]).norm2()
                } else {
                    0.0
                }
            })
            .reduce(|| 0.0, f64::max);
        max_d2
    }

    /// The error for ball i, whose position or velocities are not finite.
    fn not_finite(&self, i: usize) -> StepError {
        let what = if !self.balls.pos[i].is_finite_vec() {
            "position"
        } else if !self.balls.vel[i].is_finite_vec() {
            "velocity"
        } else {
            "angular velocity"
        };
        StepError::NotFinite {
            ball_id: self.balls.id[i],
            what,
            step: self.steps,
            time: self.time,
            dt: self.dt,
        }
    }

    /// Run n cycles.
    ///
    /// Each cycle's gather also does the next cycle's first half kick and drift (one pass over
    /// the balls instead of two), with the same operations in the same order, so the results
    /// are those of n calls of [`World::step`], bit for bit. Inside the chain the ball arrays
    /// lag behind (the copies carry the state: see `forces::gather`); the last cycle writes
    /// them whole, and a cycle that fails writes them as an unfused one would before it
    /// returns, so an error leaves them as `step` would.
    pub fn cycle(&mut self, n: u64) -> Result<(), StepError> {
        self.begin_chain(n);
        self.with_team(n, |w| {
            for s in 0..n {
                w.advance(s + 1 < n)?;
            }
            debug_assert!(!w.pending);
            Ok(())
        })
    }

    /// Let chains of cycles ([`World::cycle`], [`World::cycle_until`]) serve their force
    /// passes by a team of the pool's threads that spin between the passes, rather than by
    /// rayon tasks, whose idle threads sleep and take microseconds to wake. Spinning keeps
    /// every thread of the pool busy for the chain's length, which pays where the world has
    /// the pool to itself. The process leads one team at a time (see `forces::Team`): where
    /// several worlds cycle at once, the others' chains run on rayon tasks meanwhile. The
    /// results are the same bits either way.
    pub fn set_spinning_team(&mut self, on: bool) {
        self.spinning_team = on;
    }

    /// Run `body` with a spinning team where one is asked for, the chain is long enough for
    /// a wake to matter and the pool has another thread.
    fn with_team<R: Send>(&mut self, n: u64, body: impl FnOnce(&mut Self) -> R + Send) -> R
    where
        D: Send,
    {
        if self.spinning_team && n > 2 && rayon::current_num_threads() > 1 {
            crate::forces::Team::lead(|| {
                self.schedule.led = true;
                let r = body(self);
                self.schedule.led = false;
                r
            })
        } else {
            body(self)
        }
    }

    /// Run at most n cycles (at least one), stopping after the first that ends at a time
    /// for which `stop` holds; returns the number run. Fused as [`World::cycle`], with the
    /// same bits as calls of [`World::step`] until the same condition: the time a cycle ends
    /// at is known before its gather (`time + dt`, the very addition the cycle makes), so the
    /// gather knows whether another cycle follows.
    pub fn cycle_until(
        &mut self,
        n: u64,
        stop: impl Fn(f64) -> bool + Sync,
    ) -> Result<u64, StepError> {
        self.begin_chain(n);
        self.with_team(n, |w| {
            let mut done = 0;
            while done < n.max(1) {
                let last = done + 1 >= n || !w.primed || stop(w.time + w.dt);
                w.advance(!last)?;
                done += 1;
                if stop(w.time) {
                    break;
                }
            }
            debug_assert!(!w.pending);
            Ok(done)
        })
    }

    /// Measure the balls' constants for a chain of n fused cycles: only a chain of three or
    /// more has gathers that can defer (those that both take over a drift and do the next,
    /// see `compute_forces`).
    fn begin_chain(&mut self, n: u64) {
        self.constants_bounded = n > 2 && self.measure_constants();
        let b = &self.balls;
        self.unused = if self.constants_bounded {
            crate::forces::Unused {
                applied: b
                    .applied_force
                    .iter()
                    .all(|f| (0..D::N).all(|k| f.comp(k).to_bits() == 0)),
                // (Where every ball shares one coefficient, that one.)
                damping: !if b.damp.is_empty() {
                    b.damp_all > 0.0
                } else {
                    b.damp.iter().any(|a| *a > 0.0)
                },
                fixity: b.fixity.iter().all(|f| *f == 0),
                solid_inertia: b.inertia.is_empty()
                    || (b.inertia.iter().zip(&b.mass).zip(&b.radius)).all(|((i, m), r)| {
                        i.to_bits() == (D::INERTIA_FACTOR * m * r * r).to_bits()
                    }),
            }
        } else {
            Default::default()
        };
    }

    /// Whether every radius, applied force, mass, inertia and local damping coefficient lies
    /// within the limits that let a fused gather promise finite results (`forces::BOUND`).
    fn measure_constants(&self) -> bool {
        let b = &self.balls;
        let within = |x: &f64| (TINY..=BOUND).contains(x);
        b.radius.iter().all(|r| *r <= BOUND)
            && b.mass.iter().all(within)
            && (0..b.len()).all(|i| within(&b.inertia(i)))
            && b.damp.iter().all(|a| a.abs() <= 1024.0)
            && b.damp_all.abs() <= 1024.0
            && b.applied_force.iter().all(|f| within_bound(*f))
    }

    /// Set the local damping coefficient α of every ball (any time).
    pub fn set_local_damping(&mut self, alpha: f64) {
        self.balls.set_damping_all(alpha);
    }

    /// Zero all translational and angular velocities (`model calm`); fixed degrees of freedom
    /// keep their prescribed velocity.
    pub fn calm(&mut self) {
        let b = &mut self.balls;
        for i in 0..b.len() {
            let fix = b.fixity[i];
            for k in 0..D::N {
                if fix & (1 << k) == 0 {
                    b.vel[i].set_comp(k, 0.0);
                }
            }
            for k in 0..<D::Ang as Vector>::DOF {
                if fix & (1 << (D::N + k)) == 0 {
                    b.spin[i].set_comp(k, 0.0);
                }
            }
        }
    }

    /// Reset displacements to zero: they count from the balls' present positions.
    pub fn reset_displacements(&mut self) {
        let b = &mut self.balls;
        b.disp_origin.clone_from(&b.pos);
    }

    /// Unbalanced-force ratios of the last force evaluation, over balls with a free
    /// translational degree of freedom.
    pub fn ratios(&self) -> Ratios {
        let b = &self.balls;
        let full = (1u8 << D::N) - 1;
        let (mut su, mut sa, mut mx, mut cnt) = (0.0, 0.0, 0.0f64, 0usize);
        for i in 0..b.len() {
            if b.fixity[i] & full == full {
                continue;
            }
            let u = b.force[i].norm();
            su += u;
            sa += b.force_mag.get(i).copied().unwrap_or(0.0);
            mx = mx.max(u);
            cnt += 1;
        }
        if cnt == 0 || sa == 0.0 {
            return Ratios::default();
        }
        let ma = sa / cnt as f64;
        Ratios {
            mean: su / cnt as f64 / ma,
            max: mx / ma,
        }
    }

    /// Cycle until the mean unbalanced-force ratio is at most `mean_ratio` (and, if given,
    /// the maximum ratio at most `max_ratio`), or `max_steps` cycles. Returns the cycles run
    /// and whether the criterion was met.
    pub fn solve(
        &mut self,
        mean_ratio: f64,
        max_ratio: Option<f64>,
        max_steps: u64,
        mut progress: impl FnMut(u64, Ratios),
    ) -> Result<(u64, bool), StepError> {
        let track = self.track_ratios;
        self.track_ratios = true;
        let r = self.solve_loop(mean_ratio, max_ratio, max_steps, &mut progress);
        self.track_ratios = track;
        r
    }

    fn solve_loop(
        &mut self,
        mean_ratio: f64,
        max_ratio: Option<f64>,
        max_steps: u64,
        progress: &mut impl FnMut(u64, Ratios),
    ) -> Result<(u64, bool), StepError> {
        for k in 1..=max_steps {
            self.step()?;
            let r = self.ratios();
            if k % 100 == 0 {
                progress(k, r);
            }
            if k > 10 && r.mean <= mean_ratio && max_ratio.is_none_or(|m| r.max <= m) {
                return Ok((k, true));
            }
        }
        Ok((max_steps, false))
    }

    /// Stiffness-based critical timestep (MODELS.md §3.3): min over balls of
    /// √(m / max_i k^t_i) and √(I / max_i k^r_i), with dashpot-adjusted stiffnesses. A ball with
    /// no contact is estimated against a copy of itself (Hertz: at 1 % overlap).
    pub fn critical_timestep(&self) -> f64 {
        let b = &self.balls;
        let n = b.len();
        let nr = <D::Ang as Vector>::DOF;
        let mut kt = vec![D::Vector::ZERO; n];
        let mut kr = vec![D::Ang::ZERO; n];
        let mut touched = vec![false; n];
        let eff = |k: f64,
                   coef: DashpotCoefficients,
                   ratio_of: fn(DashpotCoefficients) -> f64,
                   mass: f64|
         -> f64 {
            let beta = match coef {
                DashpotCoefficients::None => 0.0,
                DashpotCoefficients::Ratio { .. } => ratio_of(coef),
                DashpotCoefficients::Absolute { .. } => {
                    ratio_of(coef) / (2.0 * (mass * k).sqrt()).max(1e-300)
                }
            };
            k / ((1.0 + beta * beta).sqrt() - beta).powi(2)
        };
        let rn = |c: DashpotCoefficients| match c {
            DashpotCoefficients::Ratio { normal, .. }
            | DashpotCoefficients::Absolute { normal, .. } => normal,
            DashpotCoefficients::None => 0.0,
        };
        let rs = |c: DashpotCoefficients| match c {
            DashpotCoefficients::Ratio { shear, .. }
            | DashpotCoefficients::Absolute { shear, .. } => shear,
            DashpotCoefficients::None => 0.0,
        };
        let mut add = |i: usize, nrm: D::Vector, knv: f64, ksv: f64, krv: f64, r: f64| {
            touched[i] = true;
            for a in 0..D::N {
                let c2 = nrm.comp(a).powi(2);
                let v = kt[i].comp(a) + knv * c2 + ksv * (1.0 - c2);
                kt[i].set_comp(a, v);
            }
            for a in 0..nr {
                let c2 = if D::N == 3 { nrm.comp(a).powi(2) } else { 0.0 };
                let v = kr[i].comp(a) + ksv * r * r * (1.0 - c2) + krv;
                kr[i].set_comp(a, v);
            }
        };
        let c = &self.contacts;
        for k in 0..c.i.len() {
            if !c.hist[k].is_active() {
                continue;
            }
            let (i, j) = (c.i[k] as usize, c.j[k] as usize);
            let d = b.pos[j] - b.pos[i];
            let dist = d.norm();
            let nrm = d / dist;
            let ov = b.radius[i] + b.radius[j] - dist;
            let m = self.models.get(b.material[i], b.material[j]);
            let (kn, ks) = tangent_stiffness::<D>(m, b.radius[i], b.radius[j], ov);
            let mc = b.mass[i] * b.mass[j] / (b.mass[i] + b.mass[j]);
            let kne = eff(kn, m.dashpot.coefficients, rn, mc);
            let kse = if ks > 0.0 {
                eff(ks, m.dashpot.coefficients, rs, mc)
            } else {
                0.0
            };
            let rb = crate::contact::law::effective_radius(b.radius[i], b.radius[j]);
            let krv = if m.rolling_friction > 0.0 {
                ks * rb * rb
            } else {
                0.0
            };
            add(i, nrm, kne, kse, krv, b.radius[i]);
            add(j, nrm, kne, kse, krv, b.radius[j]);
        }
        // Intact bonds add their stiffness (MODELS.md §3.3).
        for (i, j, nrm, kn, ks, kr) in self.bond_stiffnesses() {
            add(i, nrm, kn, ks, kr, b.radius[i]);
            add(j, nrm, kn, ks, kr, b.radius[j]);
        }
        let wc = &self.wall_contacts;
        for bi in 0..wc.start.len().saturating_sub(1) {
            for e in &wc.entries[wc.start[bi] as usize..wc.start[bi + 1] as usize] {
                if !e.hist.is_active() {
                    continue;
                }
                let d = e.point - b.pos[bi];
                let dist = d.norm();
                let nrm = d / dist;
                let m = self
                    .models
                    .get(b.material[bi], self.walls[e.wall as usize].material);
                let (kn, ks) =
                    tangent_stiffness::<D>(m, b.radius[bi], f64::INFINITY, b.radius[bi] - dist);
                let kne = eff(kn, m.dashpot.coefficients, rn, b.mass[bi]);
                let kse = if ks > 0.0 {
                    eff(ks, m.dashpot.coefficients, rs, b.mass[bi])
                } else {
                    0.0
                };
                let krv = if m.rolling_friction > 0.0 {
                    ks * b.radius[bi].powi(2)
                } else {
                    0.0
                };
                add(bi, nrm, kne, kse, krv, b.radius[bi]);
            }
        }
        let mut dt = f64::INFINITY;
        for i in 0..n {
            let (ktm, krm) = if touched[i] {
                let ktm = (0..D::N).map(|a| kt[i].comp(a)).fold(0.0, f64::max);
                let krm = (0..nr).map(|a| kr[i].comp(a)).fold(0.0, f64::max);
                (ktm, krm)
            } else {
                // A virtual contact with an identical ball.
                let m = self.models.get(b.material[i], b.material[i]);
                let r = b.radius[i];
                let (kn, ks) = tangent_stiffness::<D>(m, r, r, 0.01 * r);
                let mc = 0.5 * b.mass[i];
                let kne = eff(kn, m.dashpot.coefficients, rn, mc);
                (kne.max(ks), ks * r * r)
            };
            if ktm > 0.0 {
                dt = dt.min((b.mass[i] / ktm).sqrt());
            }
            if krm > 0.0 {
                dt = dt.min((b.inertia(i) / krm).sqrt());
            }
        }
        if dt.is_finite() {
            dt
        } else {
            1e-3
        }
    }

    /// Energies of the current state. Strain energy and the ledger need `track_energy`.
    pub fn energy_report(&self) -> EnergyReport {
        let b = &self.balls;
        let g = self.gravity;
        EnergyReport {
            kinetic_translational: b.kinetic_energy_translational(),
            kinetic_rotational: b.kinetic_energy_rotational(),
            gravitational: crate::math::det_sum_n(b.len(), |i| -b.mass[i] * g.dot(b.pos[i])),
            strain: self.strain_energy,
            ledger: self.energy,
        }
    }

    /// A 64-bit FNV-1a hash of positions, velocities, spins, contact shear forces and bonds
    /// (state, forces, moments; the number of cracks): equal hashes mean bit-identical
    /// states.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf29ce484222325;
        let mut eat = |x: f64| {
            for byte in x.to_bits().to_le_bytes() {
                h ^= byte as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        };
        let b = &self.balls;
        for i in 0..b.len() {
            for k in 0..D::N {
                eat(b.pos[i].comp(k));
                eat(b.vel[i].comp(k));
            }
            for k in 0..<D::Ang as Vector>::DOF {
                eat(b.spin[i].comp(k));
            }
        }
        for hh in &self.contacts.hist {
            for k in 0..D::N {
                eat(hh.fs.comp(k));
            }
        }
        // Bonds: state and carried forces and moments (a broken bond or a changed force
        // changes the hash), and the length of the crack log. (Nothing without bonds, so
        // that the hash of a bondless state is what it always was.)
        if !self.bonds.bonds.is_empty() {
            eat(self.bonds.cracks.len() as f64);
        }
        for bd in &self.bonds.bonds {
            eat(bd.state as f64);
            eat(bd.fn_);
            for k in 0..D::N {
                eat(bd.fs.comp(k));
            }
            eat(bd.mt);
            for k in 0..<D::Ang as Vector>::DOF {
                eat(bd.mb.comp(k));
            }
        }
        h
    }

    /// The complete state as bytes (balls, walls and their motion, contacts with history,
    /// time, counters): restoring it continues bit-identically.
    pub fn to_checkpoint(&self) -> Vec<u8> {
        let mut out = CHECKPOINT_MAGIC.to_vec();
        out.extend_from_slice(D::NAME.as_bytes());
        out.extend(bincode::serialize(self).expect("world state serialises"));
        out
    }

    /// Restore a state written by [`World::to_checkpoint`].
    pub fn from_checkpoint(bytes: &[u8]) -> Result<Self, String> {
        let head = CHECKPOINT_MAGIC.len();
        if bytes.len() >= head
            && bytes[..head - 1] == CHECKPOINT_MAGIC[..head - 1]
            && bytes[head - 1] != CHECKPOINT_MAGIC[head - 1]
        {
            return Err(format!(
                "checkpoint layout version {} is not this talus' version {}: it was \
                 written by another talus version; rebuild the model from its scenario",
                bytes[head - 1] as char,
                CHECKPOINT_MAGIC[head - 1] as char
            ));
        }
        if bytes.len() < head + 2 || &bytes[..head] != CHECKPOINT_MAGIC {
            return Err("not a talus checkpoint (bad magic bytes)".into());
        }
        let dim = &bytes[head..head + 2];
        if dim != D::NAME.as_bytes() {
            return Err(format!(
                "checkpoint is {} but a {} model was expected",
                String::from_utf8_lossy(dim),
                D::NAME
            ));
        }
        bincode::deserialize(&bytes[head + 2..]).map_err(|e| format!("corrupt checkpoint: {e}"))
    }

    /// Delete walls for which `keep` returns false (e.g. containment after settling).
    pub fn retain_walls(&mut self, keep: impl Fn(&Wall<D>) -> bool) {
        let mut map = vec![None; self.walls.len()];
        let mut k = 0u32;
        for (w, wall) in self.walls.iter().enumerate() {
            if keep(wall) {
                map[w] = Some(k);
                k += 1;
            }
        }
        self.walls.retain(|w| keep(w));
        let wc = &mut self.wall_contacts;
        let mut start = vec![0u32];
        let mut entries = Vec::new();
        for b in 0..wc.start.len().saturating_sub(1) {
            for e in &wc.entries[wc.start[b] as usize..wc.start[b + 1] as usize] {
                if let Some(nw) = map[e.wall as usize] {
                    let mut e2 = *e;
                    e2.wall = nw;
                    entries.push(e2);
                }
            }
            start.push(entries.len() as u32);
        }
        wc.start = start;
        wc.entries = entries;
        self.primed = false;
    }

    /// Delete balls for which `keep` is false, keeping contact history of the rest.
    pub fn retain_balls(&mut self, keep: &[bool]) -> usize {
        let mut map = vec![None; self.balls.len()];
        let mut k = 0u32;
        for (i, &kp) in keep.iter().enumerate() {
            if kp {
                map[i] = Some(k);
                k += 1;
            }
        }
        let removed = self.balls.retain(keep);
        let n = self.balls.len();
        self.contacts.remap(&map, n);
        self.wall_contacts.remap(&map, n);
        self.primed = false;
        removed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::D3;
    use glam::DVec3;

    /// Displacements count from the last reset and follow each ball through the reordering
    /// of list rebuilds: free balls (no contacts, no gravity) at constant velocities have
    /// moved v t, to within the rounding of their coordinates (1e-12 m for coordinates of
    /// order 1 m over a hundred steps); a reset makes every displacement exactly zero.
    #[test]
    fn displacements_count_from_the_last_reset() {
        let mut w = World::<D3>::new(ContactTable::uniform(
            1,
            crate::contact::ContactModel::linear(1e6, 1e6, 0.5),
        ));
        w.timestep = Timestep::Fixed(1e-4);
        w.skin = 0.001;
        w.reorder_interval = 1;
        let mut vel = std::collections::HashMap::new();
        for k in 0..60 {
            let p = DVec3::new(0.1 * (k % 8) as f64, 0.1 * (k / 8) as f64, 0.3);
            // Small balls far apart, which pass each other's rows without touching: the grid
            // order changes at rebuilds.
            let id = w.balls.add(p, 0.001, 2500.0, 0);
            let s = |m: usize| ((k % m) as f64 - 0.5 * m as f64) * 5.0;
            let v = DVec3::new(s(7), s(5), s(3));
            w.balls.vel[k] = v;
            vel.insert(id, v);
        }
        let check = |w: &World<D3>, steps: f64| {
            for i in 0..w.balls.len() {
                let want = vel[&w.balls.id[i]] * (steps * 1e-4);
                let got = w.balls.disp(i);
                assert!((got - want).length() < 1e-12, "ball {i}: {got} vs {want}");
            }
        };
        w.cycle(100).unwrap();
        check(&w, 100.0);
        assert!(
            !w.balls.id.is_sorted() && w.ball_contacts().hist.iter().all(|h| !h.is_active()),
            "the balls must be reordered, and never touch"
        );
        w.reset_displacements();
        assert!(w.balls.displacements().all(|d| d == DVec3::ZERO));
        w.cycle(37).unwrap();
        check(&w, 37.0);
    }

    /// A checkpoint of another layout version is refused with a message that says so, not
    /// misread; a foreign file is refused as such.
    #[test]
    fn checkpoint_of_another_layout_version_is_refused() {
        let w = World::<D3>::new(ContactTable::uniform(
            1,
            crate::contact::ContactModel::linear(1e6, 1e6, 0.5),
        ));
        let mut bytes = w.to_checkpoint();
        assert!(World::<D3>::from_checkpoint(&bytes).is_ok());
        bytes[CHECKPOINT_MAGIC.len() - 1] = b'3';
        let e = World::<D3>::from_checkpoint(&bytes).err().unwrap();
        assert!(
            e.contains("layout version 3") && e.contains("version 4"),
            "{e}"
        );
        let e = World::<D3>::from_checkpoint(b"hello world").err().unwrap();
        assert!(e.contains("not a talus checkpoint"), "{e}");
    }
}
