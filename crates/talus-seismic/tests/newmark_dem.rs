//! A rigid block on a frictional inclined wall, shaken by the same base motion as a Newmark
//! analysis, slides the Newmark displacement (VALIDATION.md §3).
//!
//! The block is one disc with its rotation fixed (so it slides, it cannot roll) on a 2D plane
//! wall tilted at δ; the wall moves along the slope with the ground velocity (the integral of
//! the record). Relative to the wall the block then obeys exactly Newmark's equation, except
//! for contact compliance: the shear spring deflects by m·a/k_s (≈ 1e-4 m here) and the
//! normal spring rings briefly. Tolerance 2 % (VALIDATION.md: "within a few per cent").

use talus_core::walls::{Velocity, WallMotion};
use talus_core::*;
use talus_seismic::newmark;

const G: f64 = 9.81;

/// Sliding of the DEM block relative to the wall [m], downslope positive, for an upslope
/// ground acceleration history `acc` (interval `dt_rec`) that starts at `t_start`.
fn dem_sliding(slope_deg: f64, mu: f64, acc: &[f64], dt_rec: f64, t_start: f64, t_end: f64) -> f64 {
    let d = slope_deg.to_radians();
    let up = DVec2::new(d.cos(), d.sin()); // upslope direction
    let n = DVec2::new(-d.sin(), d.cos()); // wall normal, towards the block
    let (r, rho, kn) = (0.1, 2500.0, 1.0e7);
    let mut model = ContactModel::linear(kn, kn, mu).with_dashpot(Dashpot::pfc(0.5, 0.0, 1));
    model.activation_correction = false;
    let mut w = World::<D2>::new(ContactTable::uniform(1, model));
    w.timestep = Timestep::Fixed(1.0e-4);
    w.gravity = DVec2::new(0.0, -G);
    let mut wall = Wall::plane("slope", DVec2::ZERO, n, 0);
    // Ground velocity along the slope: trapezoidal integral of the record, zero before it.
    let mut times = vec![0.0, t_start];
    let mut values = vec![DVec2::ZERO, DVec2::ZERO];
    let mut v = 0.0;
    for k in 1..acc.len() {
        v += 0.5 * (acc[k - 1] + acc[k]) * dt_rec;
        times.push(t_start + k as f64 * dt_rec);
        values.push(up * v);
    }
    wall.set_motion(WallMotion {
        velocity: Velocity::History { times, values },
        ..Default::default()
    });
    w.walls.push(wall);
    let m = rho * std::f64::consts::PI * r * r;
    let static_overlap = m * G * d.cos() / kn;
    w.balls.add(n * (r - static_overlap), r, rho, 0);
    w.balls.fix_rotation(0, 0, true);
    w.skin = 0.02;
    let rel = |w: &World<D2>| (w.balls.pos[0] - w.walls[0].displacement).dot(-up);
    // Let the contact settle before the shaking starts.
    while w.time < 0.9 * t_start {
        w.step().unwrap();
    }
    let s0 = rel(&w);
    while w.time < t_end {
        w.step().unwrap();
    }
    rel(&w) - s0
}

#[test]
fn rectangular_pulse_matches_newmark() {
    let (slope, mu) = (20.0f64, 0.5);
    let fs = mu / slope.to_radians().tan();
    let a_c = (fs - 1.0) * G * slope.to_radians().sin();
    // 0.5 g for 0.2 s, sampled at 1 ms, with a second of quiet after it.
    let dt = 1.0e-3;
    let acc: Vec<f64> = (0..=1200)
        .map(|k| if k <= 200 { 0.5 * G } else { 0.0 })
        .collect();
    let nm = newmark(&acc, dt, a_c).unwrap().positive.total;
    let a = 0.5 * G;
    let closed = a * (a - a_c) * 0.2f64.powi(2) / (2.0 * a_c);
    // The sampled pulse ramps over one sample at its end: Newmark's own input differs from
    // the ideal pulse by O(dt/t0) = 0.5 %.
    assert!(
        ((nm - closed) / closed).abs() < 1e-2,
        "newmark {nm} vs closed form {closed}"
    );
    let dem = dem_sliding(slope, mu, &acc, dt, 0.3, 0.3 + 1.4);
    eprintln!("pulse: closed form {closed:.5} m, Newmark {nm:.5} m, DEM {dem:.5} m");
    assert!(
        ((dem - nm) / nm).abs() < 0.02,
        "DEM {dem} m vs Newmark {nm} m"
    );
}

#[test]
fn kobe_record_matches_newmark() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/kobe-1995-nishi-akashi-090.AT2"
    );
    let rec = talus_seismic::read_at2(path).unwrap();
    // The first 15 s hold the strong motion; keep the test short.
    let n = (15.0 / rec.dt) as usize;
    let acc = &rec.acc[..n.min(rec.acc.len())];
    let (slope, mu) = (20.0f64, 0.5);
    let fs = mu / slope.to_radians().tan();
    let a_c = (fs - 1.0) * G * slope.to_radians().sin();
    let nm = newmark(acc, rec.dt, a_c).unwrap().positive.total;
    assert!(nm > 0.01, "the record must make the block slide: {nm}");
    let dem = dem_sliding(slope, mu, acc, rec.dt, 0.3, 0.3 + 15.0 + 2.0);
    eprintln!("Kobe 0-15 s: Newmark {nm:.5} m, DEM {dem:.5} m");
    assert!(
        ((dem - nm) / nm).abs() < 0.03,
        "DEM {dem} m vs Newmark {nm} m"
    );
}
