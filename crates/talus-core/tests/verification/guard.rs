//! Blow-up guard: an unstable timestep stops the run with a message naming the ball, the
//! step and the likely cause, instead of producing garbage.

use talus_core::*;

#[test]
fn too_large_timestep_is_reported_with_ball_and_step() {
    let mut w = World::<D3>::new(ContactTable::uniform(
        1,
        ContactModel::linear(1.0e6, 1.0e6, 0.5),
    ));
    // Critical Δt here is √(m/k) ≈ 4.6e-5 s for the wall contact; 1e-2 s is far beyond.
    w.timestep = Timestep::Fixed(1.0e-2);
    w.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
    w.balls.add(DVec3::new(0.0, 0.0, 0.0101), 0.01, 2500.0, 0);
    let id = w.balls.add(DVec3::new(0.0, 0.0, 0.0302), 0.01, 2500.0, 0);
    w.balls.vel[1] = DVec3::new(0.0, 0.0, -3.0);
    let err = w.cycle(1000).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("timestep"), "{msg}");
    match err {
        StepError::Overlap { ball_id, step, .. } => {
            assert!(ball_id == id || ball_id == 0);
            assert!(step < 1000);
            assert!(msg.contains(&format!("ball {ball_id}")), "{msg}");
            assert!(msg.contains(&format!("step {step}")), "{msg}");
        }
        StepError::NotFinite { .. } => {}
    }
}

#[test]
fn nan_input_is_reported() {
    let mut w = World::<D2>::new(ContactTable::uniform(
        1,
        ContactModel::linear(1.0e6, 1.0e6, 0.5),
    ));
    w.timestep = Timestep::Fixed(1e-5);
    w.balls.add(DVec2::new(0.0, 0.0), 0.01, 2500.0, 0);
    w.balls.vel[0] = DVec2::new(f64::NAN, 0.0);
    let err = w.step().unwrap_err();
    assert!(
        matches!(
            err,
            StepError::NotFinite {
                ball_id: 0,
                what: "position",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn critical_timestep_matches_mass_spring() {
    // One sphere resting on a wall with k_n: Δt_crit = √(m/k_n) (MODELS.md §3.3), exact.
    let kn = 2.0e5;
    let mut w = World::<D3>::new(ContactTable::uniform(1, ContactModel::linear(kn, 0.0, 0.0)));
    w.timestep = Timestep::Fixed(1e-6);
    w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
    w.balls.add(DVec3::new(0.0, 0.0, 0.0099), 0.01, 2500.0, 0);
    w.step().unwrap();
    let m = w.balls.mass[0];
    let dt = w.critical_timestep();
    assert!(((dt - (m / kn).sqrt()) / dt).abs() < 1e-12, "{dt}");
    // With a normal dashpot of ratio β the estimate shrinks by (√(1+β²) − β).
    w.models
        .iter_mut()
        .for_each(|m| m.dashpot = Dashpot::pfc(0.5, 0.0, 0));
    let dt2 = w.critical_timestep();
    let f = (1.25f64).sqrt() - 0.5;
    assert!(((dt2 - f * (m / kn).sqrt()) / dt2).abs() < 1e-12, "{dt2}");
}
