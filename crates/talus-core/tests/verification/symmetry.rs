//! Symmetry and objectivity of every contact model, on the law itself over a sequence of
//! cycles (so that history is exercised): swapping the two pieces gives the opposite force and
//! moment; rotating the frame rotates force, moment and stored history.
//!
//! Tolerance 1e-12 relative: both checks are exact identities of the formulas, so only
//! round-off (a few ulps through sqrt and the plane-following rotation) may differ.

use talus_core::contact::law::{evaluate, ContactExtra, ContactHistory, PairState};
use talus_core::*;

fn models() -> Vec<(&'static str, ContactModel)> {
    vec![
        ("linear", ContactModel::linear(1e6, 4e5, 0.5)),
        (
            "deformability",
            ContactModel::linear_deformability(1e8, 2.0, 0.3),
        ),
        (
            "linear+dashpots",
            ContactModel::linear(1e6, 4e5, 0.5).with_dashpot(Dashpot::pfc(0.3, 0.2, 0)),
        ),
        (
            "linear+dp mode 3",
            ContactModel::linear(1e6, 4e5, 0.5).with_dashpot(Dashpot::pfc(0.3, 0.2, 3)),
        ),
        (
            "rrlinear",
            ContactModel::linear(1e6, 4e5, 0.5).with_rolling(0.2),
        ),
        (
            "hertz",
            ContactModel::hertz(NormalLaw::hertz_from_materials(7e10, 0.3, 7e10, 0.3), 0.4),
        ),
        (
            "hertz+dashpot",
            ContactModel::hertz(NormalLaw::hertz_pfc(2e10, 0.25), 0.4)
                .with_dashpot(Dashpot::pfc(0.2, 0.0, 1)),
        ),
    ]
}

/// A contact whose normal turns and whose pieces slide, spin and approach over 40 cycles.
fn kinematics(k: usize) -> (DVec3, f64, DVec3, DVec3) {
    let t = k as f64 * 0.05;
    let n = DVec3::new(0.2 * t.sin(), 0.1 * t.cos(), 1.0).normalize();
    let gap = -1e-4 - 2e-5 * (3.0 * t).sin();
    let vc = DVec3::new(0.3 * t.cos(), -0.2, -0.01 + 0.02 * t.sin());
    let dw = DVec3::new(1.5, -0.5 * t, 0.7);
    (n, gap, vc, dw)
}

fn state(n: DVec3, gap: f64, vc: DVec3, dw: DVec3) -> PairState<D3> {
    PairState {
        n,
        gap,
        r1: 0.01,
        r2: 0.012,
        mass: 0.004,
        vc,
        dw,
        spin_n: 0.3 * dw.dot(n),
    }
}

fn close(a: DVec3, b: DVec3, scale: f64) -> bool {
    (a - b).length() <= 1e-12 * scale.max(1e-30)
}

#[test]
fn swapping_the_pieces_reverses_the_force() {
    for (name, m) in models() {
        let mut h1 = ContactHistory::<D3>::default();
        let mut h2 = ContactHistory::<D3>::default();
        let (mut x1, mut x2) = (ContactExtra::<D3>::default(), ContactExtra::<D3>::default());
        for k in 0..40 {
            let (n, gap, vc, dw) = kinematics(k);
            let a = evaluate(&m, &state(n, gap, vc, dw), &mut h1, &mut x1, 1e-5, false);
            // Swapped: piece 2 becomes piece 1, so the normal, the relative velocity and the
            // relative spin change sign; the radii swap; the mean spin ½(ω1+ω2) is unchanged,
            // so its component along the (flipped) normal changes sign.
            let s1 = state(n, gap, vc, dw);
            let mut s = state(-n, gap, -vc, -dw);
            std::mem::swap(&mut s.r1, &mut s.r2);
            s.spin_n = -s1.spin_n;
            let b = evaluate(&m, &s, &mut h2, &mut x2, 1e-5, false);
            let scale = a.f.length();
            assert!(scale > 0.0, "{name}: no force");
            assert!(
                close(a.f, -b.f, scale),
                "{name} step {k}: {:?} vs {:?}",
                a.f,
                b.f
            );
            assert!(
                close(a.m, -b.m, a.m.length() + 1e-20),
                "{name} step {k}: moment"
            );
        }
    }
}

#[test]
fn rotating_the_frame_rotates_the_force() {
    let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 0.9);
    for (name, m) in models() {
        let mut h1 = ContactHistory::<D3>::default();
        let mut h2 = ContactHistory::<D3>::default();
        let (mut x1, mut x2) = (ContactExtra::<D3>::default(), ContactExtra::<D3>::default());
        for k in 0..40 {
            let (n, gap, vc, dw) = kinematics(k);
            let a = evaluate(&m, &state(n, gap, vc, dw), &mut h1, &mut x1, 1e-5, false);
            let b = evaluate(
                &m,
                &state(q * n, gap, q * vc, q * dw),
                &mut h2,
                &mut x2,
                1e-5,
                false,
            );
            let scale = a.f.length();
            assert!(
                close(q * a.f, b.f, scale),
                "{name} step {k}: {:?} vs {:?}",
                q * a.f,
                b.f
            );
            assert!(
                close(q * a.m, b.m, a.m.length() + 1e-20),
                "{name} step {k}: moment"
            );
            assert!(
                close(q * h1.fs, h2.fs, h1.fs.length() + 1e-20),
                "{name} step {k}: history"
            );
        }
    }
}

#[test]
fn swapping_the_pieces_in_2d() {
    for (name, m) in models() {
        let mut h1 = ContactHistory::<D2>::default();
        let mut h2 = ContactHistory::<D2>::default();
        let (mut x1, mut x2) = (ContactExtra::<D2>::default(), ContactExtra::<D2>::default());
        for k in 0..40 {
            let (n3, gap, v3, w3) = kinematics(k);
            let n = DVec2::new(n3.x, n3.z).normalize();
            let vc = DVec2::new(v3.x, v3.z);
            let s1 = PairState::<D2> {
                n,
                gap,
                r1: 0.01,
                r2: 0.012,
                mass: 0.004,
                vc,
                dw: w3.y,
                spin_n: 0.0,
            };
            let s2 = PairState::<D2> {
                n: -n,
                vc: -vc,
                dw: -w3.y,
                r1: 0.012,
                r2: 0.01,
                ..s1
            };
            let a = evaluate(&m, &s1, &mut h1, &mut x1, 1e-5, false);
            let b = evaluate(&m, &s2, &mut h2, &mut x2, 1e-5, false);
            assert!(
                (a.f + b.f).length() <= 1e-12 * a.f.length(),
                "{name} step {k}"
            );
            assert!(
                (a.m + b.m).abs() <= 1e-12 * (a.m.abs() + 1e-20),
                "{name} step {k}"
            );
        }
    }
}
