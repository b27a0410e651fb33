//! Small scene builders shared by the verification cases.

use talus_core::*;

/// A world with one material and the given model, fixed timestep, no gravity.
pub fn world<D: Dim>(model: ContactModel, dt: f64) -> World<D> {
    let mut w = World::<D>::new(ContactTable::uniform(1, model));
    w.timestep = Timestep::Fixed(dt);
    w
}

/// Run until the contact list has no active contact after having had one, or `max` steps.
/// Returns the number of steps in contact.
pub fn run_impact<D: Dim>(w: &mut World<D>, max: u64) -> u64 {
    let mut in_contact = 0;
    let mut seen = false;
    for _ in 0..max {
        w.step().unwrap();
        let active = w.ball_contacts().hist.iter().any(|h| h.is_active())
            || w.wall_contacts().entries.iter().any(|e| e.hist.is_active());
        if active {
            seen = true;
            in_contact += 1;
        } else if seen {
            // A few more steps to be sure we are clear.
            break;
        }
    }
    assert!(seen, "no contact happened");
    in_contact
}

pub fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}
