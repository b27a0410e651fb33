//! Energy conservation and the dissipation ledger (world.rs `EnergyReport`).
//!
//! A box (3D: floor + four side planes; 2D: floor + two side lines) holds 64 balls of
//! mixed radii thrown with random velocities under gravity. Over 1e5 steps (tens of
//! thousands of ball–ball and ball–wall impacts):
//! * frictionless, undamped, linear elastic: kinetic (translational + rotational) + strain
//!   + gravitational energy is constant;
//! * with friction and dashpots, and with local damping too: that sum plus the ledger
//!   (slip + dashpot + local damping) is constant.
//!
//! Tolerance 1e-4 of the initial energy (kinetic + gravitational with the floor as datum),
//! the largest deviation over the whole run (sampled every 100 steps). Why this is tight
//! but fair: velocity Verlet conserves a shadow energy, so the elastic error stays bounded,
//! of order (ω_n Δt)²/24 of the energy that is inside contacts at that moment (Δt = t_c/100
//! here, ≈ 4e-4 of the few per cent of the energy that is in contacts), and each contact's
//! start and end (a kink in the force) adds a random ±(ω_n Δt)²/12 of that impact's energy
//! that does not accumulate systematically. A ledger that books a dissipative force with the
//! wrong velocity (the half-step instead of the time-centred one) is wrong by O(ω_n Δt) per
//! impact, which sums to 1e-3 – 1e-2 over the run: the test catches it.

use super::common::*;
use talus_core::*;

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

const L: f64 = 0.2;
const G: f64 = 9.81;

/// Build the box with 64 balls; `up` is the axis gravity acts against (z in 3D, y in 2D).
fn scene<D: Dim>(model: ContactModel, dt: f64) -> World<D> {
    let mut w = world::<D>(model, dt);
    let up = D::N - 1;
    let axis = |k: usize, s: f64| {
        let mut a = [0.0; 3];
        a[k] = s;
        D::Vector::from3(a)
    };
    w.gravity = axis(up, -G);
    w.walls
        .push(Wall::plane("floor", D::Vector::ZERO, axis(up, 1.0), 0));
    for k in 0..up {
        w.walls
            .push(Wall::plane("lo", D::Vector::ZERO, axis(k, 1.0), 0));
        w.walls
            .push(Wall::plane("hi", axis(k, L), axis(k, -1.0), 0));
    }
    let mut rng = Lcg(7);
    // 3D: 4×4×4 lattice; 2D: 8×8.
    let per: usize = if D::N == 3 { 4 } else { 8 };
    let spacing = L / per as f64;
    for n in 0..64usize {
        let mut p = [0.0; 3];
        let mut rest = n;
        for pk in p.iter_mut().take(D::N) {
            let c = rest % per;
            rest /= per;
            *pk = (c as f64 + 0.5) * spacing;
        }
        p[up] += 0.02; // lift off the floor
        let r = 0.007 + 0.004 * rng.next();
        let i = w.balls.add(D::Vector::from3(p), r, 2500.0, 0) as usize;
        let mut v = [0.0; 3];
        for vk in v.iter_mut().take(D::N) {
            *vk = 2.0 * rng.next() - 1.0;
        }
        w.balls.vel[i] = D::Vector::from3(v);
        // Some spin, so that rotational energy and the shear springs take part.
        let mut s = [0.0; 3];
        for sk in &mut s {
            *sk = 100.0 * (2.0 * rng.next() - 1.0);
        }
        w.balls.spin[i] = D::Ang::from3(s);
    }
    w.skin = 0.003;
    w.track_energy = true;
    w
}

/// Run `steps` cycles; return (largest |ΔE|/E0, final ledger, final mechanical energy).
fn run<D: Dim>(w: &mut World<D>, steps: u64) -> (f64, EnergyReport) {
    let e = w.energy_report();
    let e0 = e.total();
    let scale = e.kinetic_translational + e.kinetic_rotational + e.gravitational;
    assert!(e.strain == 0.0, "the scene starts without contacts");
    let mut worst: f64 = 0.0;
    for _ in 0..steps / 100 {
        w.cycle(100).unwrap();
        worst = worst.max((w.energy_report().total() - e0).abs() / scale);
    }
    (worst, w.energy_report())
}

/// Δt = t_c/100 for a ball–ball pair of the smallest balls (m_c = m/2).
fn dt_for(kn: f64, m_small: f64) -> f64 {
    std::f64::consts::PI / (kn / (0.5 * m_small)).sqrt() / 100.0
}

fn report(label: &str, worst: f64, e: &EnergyReport) {
    println!(
        "{label}: max |ΔE|/E0 = {worst:.2e}; KE {:.4e} + rot {:.4e}, PE {:.4e}, strain {:.2e}, slip {:.4e}, dashpot {:.4e}, local {:.4e}",
        e.kinetic_translational, e.kinetic_rotational, e.gravitational, e.strain, e.ledger.slip, e.ledger.dashpot, e.ledger.local_damping
    );
}

const STEPS: u64 = 100_000;

/// Mass of the smallest ball (r = 7 mm) and a stiffness giving the same ω_n in 2D and 3D:
/// kn = 1e4 N/m for the 0.0036 kg sphere (3D), scaled with the mass for the disc of unit
/// thickness (2D). ω_n ≈ 2.4e3 rad/s, overlaps stay below 10 % of the radius.
fn kn_and_mass<D: Dim>() -> (f64, f64) {
    let m3 = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.007f64.powi(3);
    let m = 2500.0 * D::ball_volume(0.007);
    (1e4 * m / m3, m)
}

fn elastic<D: Dim>() {
    let (kn, m) = kn_and_mass::<D>();
    let mut w = scene::<D>(ContactModel::linear(kn, 0.0, 0.0), dt_for(kn, m));
    let (worst, e) = run(&mut w, STEPS);
    report(&format!("{} elastic", D::NAME), worst, &e);
    // Frictionless and undamped: nothing may be booked as dissipated.
    assert_eq!(
        e.ledger.slip + e.ledger.dashpot + e.ledger.local_damping,
        0.0
    );
    assert!(worst < 1e-4, "{}: energy drift {worst:.2e}", D::NAME);
}

fn dissipative<D: Dim>(mode: u8, alpha: f64) -> (f64, EnergyReport) {
    let (kn, m) = kn_and_mass::<D>();
    let model = ContactModel::linear(kn, 0.5 * kn, 0.5).with_dashpot(Dashpot::pfc(0.2, 0.2, mode));
    let mut w = scene::<D>(model, dt_for(kn, m));
    w.set_local_damping(alpha);
    let (worst, e) = run(&mut w, STEPS);
    report(
        &format!(
            "{} friction + dashpot mode {mode}, local damping {alpha}",
            D::NAME
        ),
        worst,
        &e,
    );
    // Each mechanism must really have been exercised, or the check proves nothing.
    assert!(e.ledger.slip > 0.01 * e.ledger.dashpot && e.ledger.dashpot > 0.0);
    if alpha > 0.0 {
        assert!(e.ledger.local_damping > 0.0);
    }
    assert!(
        worst < 1e-4,
        "{}: ledger does not close: {worst:.2e}",
        D::NAME
    );
    (worst, e)
}

#[test]
fn elastic_assembly_conserves_energy_3d() {
    elastic::<D3>();
}

#[test]
fn elastic_assembly_conserves_energy_2d() {
    elastic::<D2>();
}

#[test]
fn friction_and_dashpots_close_the_ledger_3d() {
    dissipative::<D3>(0, 0.0);
    dissipative::<D3>(3, 0.0);
}

#[test]
fn friction_and_dashpots_close_the_ledger_2d() {
    dissipative::<D2>(0, 0.0);
}

#[test]
fn local_damping_closes_the_ledger() {
    dissipative::<D3>(1, 0.1);
    dissipative::<D2>(1, 0.1);
}
