//! Linear spring–dashpot restitution and contact duration (MODELS.md §2):
//! e = exp(−πβ/√(1−β²)), t_c = π/(ω_n√(1−β²)), ω_n = √(k_n/m_c).
//!
//! Tolerances: e within 0.5 % and t_c within 1 % (the figures). With Δt = t_c/2000
//! the integration error of velocity Verlet is O((ωΔt)²) ≈ 1e-6 and the contact end is found
//! to within one step (5e-4 of t_c), so both margins are wide but meaningful: using the
//! wrong mass (m instead of m_c) or a factor 2 in the coefficient fails them by far.
//! β = 0.9 gives e = 0.0015, so there the step is made proportionally finer (see below).

use super::common::*;
use talus_core::contact::restitution::{linear_contact_duration, linear_restitution};
use talus_core::*;

fn ball_wall(beta: f64) -> (f64, f64, f64) {
    let kn = 1.0e5;
    let r: f64 = 0.005;
    let rho = 2500.0;
    let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let tc = linear_contact_duration(kn, m, beta);
    let model = ContactModel::linear(kn, 0.0, 0.0).with_dashpot(Dashpot::pfc(beta, 0.0, 0));
    // The first and last steps of a contact are only partly in contact; the dashpot impulse
    // error there is O(c v Δt), which must stay small against the rebound speed e·v, so the
    // step shrinks with e for the heavily damped cases.
    let e_ref = linear_restitution(beta);
    let mut w = world::<D3>(model, tc / 2000.0 * (e_ref / 0.1).min(1.0));
    w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
    w.balls.add(DVec3::new(0.0, 0.0, r + 1e-5), r, rho, 0);
    w.balls.vel[0] = DVec3::new(0.0, 0.0, -1.0);
    w.skin = 0.002;
    let steps = run_impact(&mut w, 200_000);
    (w.balls.vel[0].z, steps as f64 * w.dt, tc)
}

#[test]
fn linear_ball_wall_restitution_sweep() {
    for k in 0..=9 {
        let beta = 0.1 * k as f64;
        let (v_out, t_meas, tc) = ball_wall(beta);
        let e = v_out / 1.0;
        let e_ref = linear_restitution(beta);
        assert!(
            rel(e, e_ref) < 5e-3,
            "β = {beta}: e = {e}, expected {e_ref}"
        );
        assert!(
            rel(t_meas, tc) < 1e-2,
            "β = {beta}: t_c = {t_meas}, expected {tc}"
        );
    }
}

#[test]
fn linear_ball_ball_restitution_uses_contact_mass() {
    // Two unequal balls: m_c = m1 m2/(m1+m2) sets both the damping and the duration.
    let kn = 2.0e5;
    let beta = 0.3;
    let (r1, r2, rho) = (0.004, 0.006, 2000.0);
    let vol = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let (m1, m2) = (rho * vol(r1), rho * vol(r2));
    let mc = m1 * m2 / (m1 + m2);
    let tc = linear_contact_duration(kn, mc, beta);
    let model = ContactModel::linear(kn, 0.0, 0.0).with_dashpot(Dashpot::pfc(beta, 0.0, 0));
    let mut w = world::<D3>(model, tc / 2000.0);
    w.balls.add(DVec3::new(-r1 - 1e-6, 0.0, 0.0), r1, rho, 0);
    w.balls.add(DVec3::new(r2 + 1e-6, 0.0, 0.0), r2, rho, 0);
    w.balls.vel[0] = DVec3::new(0.5, 0.0, 0.0);
    w.balls.vel[1] = DVec3::new(-0.5, 0.0, 0.0);
    w.skin = 0.001;
    let steps = run_impact(&mut w, 200_000);
    let e = (w.balls.vel[1].x - w.balls.vel[0].x) / 1.0;
    assert!(rel(e, linear_restitution(beta)) < 5e-3, "e = {e}");
    assert!(rel(steps as f64 * w.dt, tc) < 1e-2);
    // Momentum is conserved to round-off.
    let p = m1 * w.balls.vel[0].x + m2 * w.balls.vel[1].x;
    assert!((p - (m1 - m2) * 0.5).abs() < 1e-12 * m2);
}

#[test]
fn absolute_coefficient_equals_ratio_form() {
    // c_n = 2β√(m k): the peers' absolute coefficient 3.48609 N·s/m with k = 1e5 N/m on the
    // 1.309e-3 kg sphere against a wall is β = 0.1524 → e = 0.616 (peers/README.md).
    let kn = 1.0e5;
    let r: f64 = 0.005;
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let cn = 3.48609;
    let beta = cn / (2.0 * (m * kn).sqrt());
    let model = ContactModel::linear(kn, 0.0, 0.0).with_dashpot(Dashpot {
        coefficients: DashpotCoefficients::Absolute {
            normal: cn,
            shear: 0.0,
        },
        normal_no_tension: false,
        shear_slip_limited: false,
    });
    let tc = linear_contact_duration(kn, m, beta);
    let mut w = world::<D3>(model, tc / 2000.0);
    w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
    w.balls.add(DVec3::new(0.0, 0.0, r + 1e-6), r, 2500.0, 0);
    w.balls.vel[0] = DVec3::new(0.0, 0.0, -1.0);
    w.skin = 0.001;
    run_impact(&mut w, 200_000);
    let e = w.balls.vel[0].z;
    assert!(rel(e, linear_restitution(beta)) < 5e-3);
    assert!((e - 0.616).abs() < 2e-3, "e = {e}");
}

#[test]
fn disc_restitution_2d() {
    let kn = 1.0e6;
    let beta = 0.5;
    let r = 0.1;
    let m = 1000.0 * std::f64::consts::PI * r * r;
    let tc = linear_contact_duration(kn, m, beta);
    let model = ContactModel::linear(kn, 0.0, 0.0).with_dashpot(Dashpot::pfc(beta, 0.0, 0));
    let mut w = world::<D2>(model, tc / 2000.0);
    w.walls.push(
        Wall::polyline(
            "floor",
            &[DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0)],
            false,
            0,
        )
        .unwrap(),
    );
    w.balls.add(DVec2::new(0.0, r + 1e-6), r, 1000.0, 0);
    w.balls.vel[0] = DVec2::new(0.0, -2.0);
    w.skin = 0.01;
    run_impact(&mut w, 200_000);
    assert!(rel(w.balls.vel[0].y / 2.0, linear_restitution(beta)) < 5e-3);
}
