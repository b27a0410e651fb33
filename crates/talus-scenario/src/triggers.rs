//! Triggers: timed or event-driven changes to friction (strength loss, residual friction),
//! dashpots, local damping and gravity; `peak_base_acceleration` follows `[trigger.earthquake]`
//! (see `quake`).

use crate::state::RunState;
use crate::validate::{Event, Scenario, When};
use talus_core::{ContactModel, DashpotCoefficients, Dim, Vector, World};

/// Marks event-driven triggers due once their event is seen (called at each history row,
/// after `state.ke_peak_passed` is updated).
pub fn watch(sc: &Scenario, st: &mut RunState, now: f64) {
    for (k, e) in sc.events.iter().enumerate() {
        if st.fired[k] || st.due[k].is_some() {
            continue;
        }
        match e.when {
            When::On(crate::schema::EventKind::PeakKineticEnergy, delay) => {
                if st.ke_peak_passed {
                    st.due[k] = Some(now + delay);
                }
            }
            // Switches after the time of the peak absolute base acceleration (known from the
            // processed record up front).
            When::On(crate::schema::EventKind::PeakBaseAcceleration, delay) => {
                if let Some(q) = &st.quake {
                    st.due[k] = Some(q.peak_time + delay);
                }
            }
            When::Time(_) => {}
        }
    }
}

fn change(m: &mut ContactModel, e: &Event) {
    if let Some(f) = e.friction_factor {
        m.friction *= f;
    }
    if let Some(f) = e.friction {
        m.friction = f;
    }
    if e.damping_normal.is_some() || e.damping_shear.is_some() {
        let (n0, s0) = match m.dashpot.coefficients {
            DashpotCoefficients::Ratio { normal, shear } => (normal, shear),
            _ => (0.0, 0.0),
        };
        m.dashpot.coefficients = DashpotCoefficients::Ratio {
            normal: e.damping_normal.unwrap_or(n0),
            shear: e.damping_shear.unwrap_or(s0),
        };
    }
}

/// Applies every trigger that is due at the world's current time; returns log lines.
pub fn apply_due<D: Dim>(sc: &Scenario, st: &mut RunState, w: &mut World<D>) -> Vec<String> {
    let mut log = Vec::new();
    for (k, e) in sc.events.iter().enumerate() {
        if st.fired[k] {
            continue;
        }
        let due = match e.when {
            When::Time(t) => Some(t),
            When::On(..) => st.due[k],
        };
        let Some(t) = due else { continue };
        if w.time + 1e-12 < t {
            continue;
        }
        match &e.pairs {
            None => w.models.iter_mut().for_each(|m| change(m, e)),
            Some(pairs) => {
                for &(a, b) in pairs {
                    let mut m = *w.models.get(a, b);
                    change(&mut m, e);
                    w.models.set(a, b, m);
                }
            }
        }
        if let Some(alpha) = e.local_damping {
            w.set_local_damping(alpha);
        }
        if let Some(g) = e.gravity {
            w.gravity = D::Vector::from3(g);
        }
        st.fired[k] = true;
        let line = format!("t = {:.4} s: trigger `{}` applied", w.time, e.name);
        st.log.push(line.clone());
        log.push(line);
    }
    log
}
