//! Building a specimen (MODELS.md §9): polydisperse balls placed without overlap at a reduced
//! size in a box of plane walls, grown to the target porosity in stages, settled with local
//! damping, brought to a seating stress by servo-controlled walls, then bonded.
//!
//! Axis convention: the loading (vertical) axis is the last one (y in 2D, z in 3D).

use std::collections::HashMap;
use talus_core::bonds::{BondRule, BondSpec, Pcg32};
use talus_core::contact::ContactModel;
use talus_core::{ContactTable, Dim, Timestep, Vector, Velocity, Wall, World};

use crate::material::Material;
use crate::LabError;

/// Material index of the balls.
pub const BALL_MAT: u16 = 0;
/// Material index of the walls (frictionless platens).
pub const WALL_MAT: u16 = 1;

/// A specimen in a box of plane walls: `lo[a]`/`hi[a]` are the wall indices bounding axis a.
pub struct Specimen<D: Dim> {
    pub world: World<D>,
    /// Initial box lengths per axis [m] (unused axes 1).
    pub size: [f64; 3],
    /// Initial wall coordinates: (lower, upper) per axis.
    pub bounds: [(f64, f64); 3],
    pub lo: [usize; 3],
    pub hi: [usize; 3],
    pub rmin: f64,
    pub rmax: f64,
    /// Progress notes for the report.
    pub log: Vec<String>,
}

/// The contact table: linear deformability between balls, frictionless and twice as stiff
/// (L = R) against walls.
pub fn contact_table(m: &Material) -> ContactTable {
    let c = &m.contact;
    let ball = ContactModel::linear_deformability(c.emod, c.kratio, c.friction);
    let wall = ContactModel::linear_deformability(c.emod, c.kratio, 0.0);
    let mut t = ContactTable::uniform(2, ball);
    t.set(BALL_MAT, WALL_MAT, wall);
    t
}

fn unit<D: Dim>(axis: usize, s: f64) -> D::Vector {
    let mut v = D::Vector::ZERO;
    v.set_comp(axis, s);
    v
}

impl<D: Dim> Specimen<D> {
    /// Current coordinate of the wall bounding axis `a` on side `upper`.
    pub fn wall_coord(&self, a: usize, upper: bool) -> f64 {
        let (w, p0) = if upper {
            (self.hi[a], self.bounds[a].1)
        } else {
            (self.lo[a], self.bounds[a].0)
        };
        p0 + self.world.walls[w].displacement.comp(a)
    }
    /// Current box length along axis a [m].
    pub fn length(&self, a: usize) -> f64 {
        self.wall_coord(a, true) - self.wall_coord(a, false)
    }
    /// Current area of the face normal to axis a [m²] (2D: × 1 m).
    pub fn face_area(&self, a: usize) -> f64 {
        (0..D::N)
            .filter(|&b| b != a)
            .map(|b| self.length(b))
            .product()
    }
    /// Compressive stress on the wall bounding axis `a` on side `upper` [Pa].
    pub fn wall_stress(&self, a: usize, upper: bool, area: f64) -> f64 {
        let w = if upper { self.hi[a] } else { self.lo[a] };
        let f = self.world.walls[w].force.comp(a);
        // The balls push the lower wall towards −a and the upper wall towards +a.
        (if upper { f } else { -f }) / area
    }
    /// Set the velocity of a wall along its axis (positive = inward).
    pub fn set_wall_speed(&mut self, a: usize, upper: bool, inward: f64) {
        let w = if upper { self.hi[a] } else { self.lo[a] };
        let v = unit::<D>(a, if upper { -inward } else { inward });
        self.world.walls[w].motion.velocity = Velocity::Constant(v);
    }

    /// Servo velocity (inward positive) for the wall on axis a toward `target` stress:
    /// v = α A (σ_target − σ)/(k Δt), k the summed normal stiffness of the wall's contacts
    /// (PFC-style gain, α = 0.5), capped at 1e-3 R_min per step.
    pub fn servo_speed(&self, a: usize, upper: bool, target: f64, area: f64, kn_wall: f64) -> f64 {
        let coord = self.wall_coord(a, upper);
        let b = &self.world.balls;
        let nc = (0..b.len())
            .filter(|&i| (b.pos[i].comp(a) - coord).abs() < b.radius[i])
            .count()
            .max(1);
        let dt = self.world.dt.max(1e-300);
        let s = self.wall_stress(a, upper, area);
        let v = 0.5 * area * (target - s) / (nc as f64 * kn_wall * dt);
        let vmax = 1e-3 * self.rmin / dt;
        v.clamp(-vmax, vmax)
    }

    /// Normal stiffness of one ball–wall contact at the mean radius [N/m].
    pub fn kn_wall(&self, m: &Material) -> f64 {
        let r = 0.5 * (self.rmin + self.rmax);
        D::contact_area(r) * m.contact.emod / r
    }

    /// Drive the walls of `axes` by servo to the stresses `targets` (others held still),
    /// cycling until every stress is within `tol` of its target and the mean unbalanced-force
    /// ratio is below 5e-3, or `max_steps`. Returns whether it converged.
    pub fn servo_to(
        &mut self,
        m: &Material,
        axes: &[usize],
        targets: &[f64],
        tol: f64,
        max_steps: u64,
    ) -> Result<bool, LabError> {
        let kw = self.kn_wall(m);
        for step in 0..max_steps {
            for (&a, &t) in axes.iter().zip(targets) {
                let area = self.face_area(a);
                for upper in [false, true] {
                    let v = self.servo_speed(a, upper, t, area, kw);
                    self.set_wall_speed(a, upper, v);
                }
            }
            self.world.step()?;
            if step % 50 == 49 {
                let ok = axes.iter().zip(targets).all(|(&a, &t)| {
                    let area = self.face_area(a);
                    [false, true]
                        .iter()
                        .all(|&u| (self.wall_stress(a, u, area) - t).abs() <= tol * t)
                });
                if ok && self.world.ratios().mean < 5e-3 {
                    self.stop_walls();
                    return Ok(true);
                }
            }
        }
        self.stop_walls();
        Ok(false)
    }

    pub fn stop_walls(&mut self) {
        for w in &mut self.world.walls {
            w.motion.velocity = Velocity::Constant(D::Vector::ZERO);
        }
    }

    /// Bond every pair within the material's gap (MODELS.md §9 step 4–5), zero velocities
    /// and displacements. Returns the number of bonds.
    pub fn bond(&mut self, m: &Material, seed: u64) -> Result<usize, LabError> {
        let (model, scatter, gap_ratio) = m.bond.to_model()?;
        let spec = BondSpec {
            rules: vec![BondRule {
                materials: Some((BALL_MAT, BALL_MAT)),
                groups: None,
                model,
                scatter,
            }],
            gap: gap_ratio * self.rmin,
            seed,
        };
        self.world.models = contact_table(m);
        let n = self
            .world
            .install_bonds(&spec)
            .map_err(LabError::Material)?;
        self.world.calm();
        self.world.reset_displacements();
        self.world.invalidate();
        self.log
            .push(format!("{n} bonds installed (gap ≤ {:.3e} m)", spec.gap));
        Ok(n)
    }
}

/// Generate a specimen filling a box of lengths `size` (first `D::N` used) at the material's
/// porosity, settled and seated at `seat_stress` [Pa] on all walls (not yet bonded).
pub fn build_box<D: Dim>(
    m: &Material,
    size: [f64; 3],
    seed: u64,
    seat_stress: f64,
) -> Result<Specimen<D>, LabError> {
    let p = &m.particles;
    let porosity = if D::N == 2 {
        p.porosity_2d
    } else {
        p.porosity_3d
    };
    let (rmin, rmax) = (p.radius_min, p.radius_min * p.radius_ratio);
    let vol_box: f64 = size[..D::N].iter().product();
    let mut rng = Pcg32::new(seed, 0x5eed);
    // Final radii, uniform in [rmin, rmax], until the solid volume reaches (1 − n)·V.
    let mut radii = Vec::new();
    let mut vs = 0.0;
    while vs < (1.0 - porosity) * vol_box {
        let r = rmin + (rmax - rmin) * rng.uniform();
        vs += D::ball_volume(r);
        radii.push(r);
    }
    if radii.len() > 2_000_000 {
        return Err(LabError::Material(format!(
            "specimen would need {} balls; enlarge the balls or shrink the specimen",
            radii.len()
        )));
    }
    // Place at a reduced size (solid fraction 0.3 in 2D, 0.15 in 3D) without overlap.
    let phi0: f64 = if D::N == 2 { 0.30 } else { 0.15 };
    let shrink = (phi0 / (1.0 - porosity)).min(1.0).powf(1.0 / D::N as f64);
    let cell = 2.0 * rmax * shrink;
    let key = |x: [f64; 3]| -> (i64, i64, i64) {
        (
            (x[0] / cell).floor() as i64,
            (x[1] / cell).floor() as i64,
            if D::N == 3 {
                (x[2] / cell).floor() as i64
            } else {
                0
            },
        )
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    let mut pos: Vec<[f64; 3]> = Vec::with_capacity(radii.len());
    let mut forced = 0usize;
    for &rf in &radii {
        let r = rf * shrink;
        let mut chosen = None;
        for attempt in 0..2000 {
            let mut x = [0.0; 3];
            for a in 0..D::N {
                x[a] = r + (size[a] - 2.0 * r) * rng.uniform();
            }
            let (ci, cj, ck) = key(x);
            let mut ok = true;
            'outer: for di in -1..=1 {
                for dj in -1..=1 {
                    for dk in if D::N == 3 { -1..=1 } else { 0..=0 } {
                        if let Some(v) = grid.get(&(ci + di, cj + dj, ck + dk)) {
                            for &q in v {
                                let y = pos[q as usize];
                                let rq = radii[q as usize] * shrink;
                                let d2: f64 = (0..D::N).map(|a| (x[a] - y[a]).powi(2)).sum();
                                if d2 < (r + rq) * (r + rq) {
                                    ok = false;
                                    break 'outer;
                                }
                            }
                        }
                    }
                }
            }
            if ok || attempt == 1999 {
                if !ok {
                    forced += 1;
                }
                chosen = Some(x);
                break;
            }
        }
        let x = chosen.expect("a position is always chosen");
        grid.entry(key(x)).or_default().push(pos.len() as u32);
        pos.push(x);
    }
    let mut world = World::<D>::new(contact_table(m));
    world.timestep = Timestep::Auto { safety: 0.8 };
    world.skin = 0.2 * rmin;
    for (x, &r) in pos.iter().zip(&radii) {
        world
            .balls
            .add(D::Vector::from3(*x), r * shrink, p.density, BALL_MAT);
    }
    world.set_local_damping(p.damping);
    // Frictionless genesis packs densely (a jammed, well-connected assembly, as after PFC's
    // isotropic-stress installation); the material's friction is restored before bonding.
    for cm in world.models.iter_mut() {
        cm.friction = 0.0;
    }
    let mut lo = [0; 3];
    let mut hi = [0; 3];
    let mut bounds = [(0.0, 1.0); 3];
    for a in 0..D::N {
        lo[a] = world.walls.len();
        world.walls.push(Wall::plane(
            &format!("lo{a}"),
            D::Vector::ZERO,
            unit::<D>(a, 1.0),
            WALL_MAT,
        ));
        hi[a] = world.walls.len();
        world.walls.push(Wall::plane(
            &format!("hi{a}"),
            unit::<D>(a, size[a]),
            unit::<D>(a, -1.0),
            WALL_MAT,
        ));
        bounds[a] = (0.0, size[a]);
    }
    let mut s = Specimen {
        world,
        size,
        bounds,
        lo,
        hi,
        rmin,
        rmax,
        log: vec![],
    };
    s.log.push(format!(
        "{} balls, radii {:.3e}–{:.3e} m, target porosity {porosity}; {forced} placed with overlap",
        radii.len(),
        rmin,
        rmax
    ));
    // Grow to the final radii in stages, relaxing in between.
    let stages = 8;
    for k in 1..=stages {
        let f = shrink.powf(1.0 - k as f64 / stages as f64);
        for (i, r) in radii.iter().enumerate() {
            s.world.balls.set_radius(i, r * f);
        }
        s.world.invalidate();
        s.world.solve(1e-2, None, 4000, |_, _| {})?;
        s.world.calm();
    }
    let (nsteps, ok) = s.world.solve(1e-4, None, 20_000, |_, _| {})?;
    s.log.push(format!(
        "settled in {nsteps} cycles (ratio 1e-4 {})",
        if ok { "reached" } else { "not reached" }
    ));
    let axes: Vec<usize> = (0..D::N).collect();
    let targets = vec![seat_stress; D::N];
    // Seating needs no precision (the specimen is bonded afterwards): 5 %.
    let ok = s.servo_to(m, &axes, &targets, 0.05, 60_000)?;
    s.log.push(format!(
        "seated at {seat_stress:.3e} Pa ({})",
        if ok { "converged" } else { "not converged" }
    ));
    Ok(s)
}
