//! Chung & Ooi (2011) single-impact benchmarks 1–8 with the Hertz–Mindlin law
//! (VALIDATION.md §1). No gravity, fixed timestep Δt = t_c/200 (t_c the Hertz contact
//! duration of the normal impact, so Δt ≤ t_c/50 as the reviewer's rule asks).
//!
//! Frame used throughout: the contact normal is z. A ball hitting the plane z = 0 moves
//! with (v_t, 0, −v_n) and spins about y. Its contact point (at −R ẑ) then slides with
//! v_t − ω_y R along x. Kratos (the source of the digitised data) writes the same
//! quantity as v_t + ω'R with ω' = −ω_y, so its spins are the negatives of ours: every
//! number compared with the digitised tables is converted to the Kratos sign first.
//!
//! A rigid plane is a wall of infinite modulus: `hertz_from_materials(E, ν, ∞, ν₂)` gives
//! E* = E/(1−ν²) and G* = G/(2−ν), exactly the rigid-body limits.

use super::common::*;
use talus_core::contact::restitution::hertz_ratio_for_restitution;
use talus_core::*;

const PI: f64 = std::f64::consts::PI;

#[derive(Clone, Copy, Debug)]
struct Mat {
    e: f64,
    nu: f64,
    rho: f64,
}
const GLASS: Mat = Mat {
    e: 48e9,
    nu: 0.20,
    rho: 2800.0,
};
const LIMESTONE: Mat = Mat {
    e: 20e9,
    nu: 0.25,
    rho: 2500.0,
};
const AL_ALLOY: Mat = Mat {
    e: 70e9,
    nu: 0.30,
    rho: 2699.0,
};
const MG_ALLOY: Mat = Mat {
    e: 40e9,
    nu: 0.35,
    rho: 1800.0,
};
const AL_OXIDE: Mat = Mat {
    e: 380e9,
    nu: 0.23,
    rho: 4000.0,
};
const CAST_IRON: Mat = Mat {
    e: 100e9,
    nu: 0.25,
    rho: 7000.0,
};
/// The Al alloy of tests 4, 6, 7 and 8 (ν = 0.33, ρ = 2700; test 2 uses ν = 0.30, ρ = 2699).
const AL_ALLOY_33: Mat = Mat {
    e: 70e9,
    nu: 0.33,
    rho: 2700.0,
};
const STEEL: Mat = Mat {
    e: 208e9,
    nu: 0.30,
    rho: 7850.0,
};
const POLYETHYLENE: Mat = Mat {
    e: 1e9,
    nu: 0.40,
    rho: 1400.0,
};
const NYLON: Mat = Mat {
    e: 2.5e9,
    nu: 0.40,
    rho: 1000.0,
};
const COPPER: Mat = Mat {
    e: 120e9,
    nu: 0.35,
    rho: 8900.0,
};

fn sphere_mass(m: Mat, r: f64) -> f64 {
    m.rho * 4.0 / 3.0 * PI * r.powi(3)
}

/// Hertz closed form (VALIDATION.md §1, test 1): (δmax, Fmax, t_c) for effective modulus
/// E*, radius R*, mass m* and approach speed v.
fn hertz_peak(e_star: f64, r_star: f64, m_star: f64, v: f64) -> (f64, f64, f64) {
    let d = (15.0 * m_star * v * v / (16.0 * e_star * r_star.sqrt())).powf(0.4);
    let f = 4.0 / 3.0 * e_star * r_star.sqrt() * d.powf(1.5);
    (d, f, 2.9432 * d / v)
}

fn e_star_of(law: NormalLaw) -> f64 {
    match law {
        NormalLaw::Hertz { e_star, .. } => e_star,
        _ => unreachable!(),
    }
}

/// What one impact produced.
#[derive(Clone, Debug, Default)]
struct Impact {
    /// Velocity and spin of ball 0 (and ball 1, when there is one) after separation.
    v: Vec<DVec3>,
    w: Vec<DVec3>,
    /// Largest overlap and largest contact force seen while stepping.
    dmax: f64,
    fmax: f64,
    /// Contact duration from the interpolated zero crossings of the overlap.
    tc: f64,
    /// (overlap, force) of every step in contact.
    curve: Vec<(f64, f64)>,
}

/// Step until the contact has opened again. `overlap` is computed from the positions and
/// the force is the engine's contact force (wall reaction or pair force on ball 1).
fn run(
    w: &mut World<D3>,
    overlap: impl Fn(&World<D3>) -> f64,
    force: impl Fn(&World<D3>) -> f64,
) -> Impact {
    let mut imp = Impact::default();
    let mut hist: Vec<(f64, f64)> = vec![(w.time, overlap(w))];
    let mut seen = false;
    for _ in 0..200_000 {
        w.step().unwrap();
        let d = overlap(w);
        hist.push((w.time, d));
        if d > 0.0 {
            seen = true;
            let f = force(w);
            imp.dmax = imp.dmax.max(d);
            imp.fmax = imp.fmax.max(f);
            imp.curve.push((d, f));
        } else if seen {
            break;
        }
    }
    assert!(seen, "no contact");
    // Zero crossings of the overlap, linearly interpolated between steps (O(Δt²)).
    let first = hist.iter().position(|x| x.1 > 0.0).unwrap();
    let last = hist.iter().rposition(|x| x.1 > 0.0).unwrap();
    let cross = |a: (f64, f64), b: (f64, f64)| a.0 + (b.0 - a.0) * a.1 / (a.1 - b.1);
    imp.tc = cross(hist[last], hist[last + 1]) - cross(hist[first - 1], hist[first]);
    imp.v = w.balls.vel.clone();
    imp.w = w.balls.spin.clone();
    imp
}

/// A sphere of material `m`, radius r, hitting the rigid plane z = 0 with velocity v0 and
/// spin w0. `e` sets the Hertz dashpot (no-tension normal, `Dashpot::pfc(β, 0, 1)`).
fn on_plane(m: Mat, r: f64, v0: DVec3, w0: DVec3, mu: f64, e: f64, basis: FrictionBasis) -> Impact {
    let law = NormalLaw::hertz_from_materials(m.e, m.nu, f64::INFINITY, 0.25);
    let mass = sphere_mass(m, r);
    let (_, _, tc) = hertz_peak(e_star_of(law), r, mass, -v0.z);
    let dt = tc / 200.0;
    let mut model = ContactModel::hertz(law, mu);
    model.friction_basis = basis;
    if e < 1.0 {
        model = model.with_dashpot(Dashpot::pfc(hertz_ratio_for_restitution(e), 0.0, 1));
    }
    let mut w = world::<D3>(model, dt);
    w.walls.push(Wall::plane("plane", DVec3::ZERO, DVec3::Z, 0));
    // Start 2.5 steps of travel above the plane.
    w.balls
        .add(DVec3::new(0.0, 0.0, r - 2.5 * v0.z * dt), r, m.rho, 0);
    w.balls.vel[0] = v0;
    w.balls.spin[0] = w0;
    w.skin = 0.1 * r;
    run(
        &mut w,
        move |w| r - w.balls.pos[0].z,
        |w| {
            w.wall_contacts()
                .entries
                .iter()
                .map(|e| e.force.length())
                .fold(0.0, f64::max)
        },
    )
}

/// Two spheres meeting along z: ball 0 (radius r1) above ball 1 (radius r2), which sits
/// at the origin. Velocities and spins are given per ball.
#[allow(clippy::too_many_arguments)]
fn two_spheres(
    law: NormalLaw,
    mu: f64,
    e: f64,
    b0: (Mat, f64, DVec3, DVec3),
    b1: (Mat, f64, DVec3, DVec3),
    dt: f64,
) -> Impact {
    let mut model = ContactModel::hertz(law, mu);
    if e < 1.0 {
        model = model.with_dashpot(Dashpot::pfc(hertz_ratio_for_restitution(e), 0.0, 1));
    }
    let (r1, r2) = (b0.1, b1.1);
    let vrel = (b0.2 - b1.2).z;
    let mut w = world::<D3>(model, dt);
    w.balls.add(
        DVec3::new(0.0, 0.0, r1 + r2 - 2.5 * vrel * dt),
        r1,
        b0.0.rho,
        0,
    );
    w.balls.add(DVec3::ZERO, r2, b1.0.rho, 0);
    w.balls.vel[0] = b0.2;
    w.balls.spin[0] = b0.3;
    w.balls.vel[1] = b1.2;
    w.balls.spin[1] = b1.3;
    w.skin = 0.1 * r1.min(r2);
    run(
        &mut w,
        move |w| r1 + r2 - (w.balls.pos[0] - w.balls.pos[1]).length(),
        |w| w.balls.last_force(1).length(),
    )
}

/// Tests 1 and 2 share this check: the engine's peak overlap and force equal the Hertz
/// closed form within 1 % (the reviewer's rule; at Δt = t_c/200 the sampled peak is below
/// the true one by ≈ (πΔt/t_c)²/2 ≈ 1e-4, so 1 % has room but catches a wrong E*, R* or
/// m*, all of which enter at the 2/5 power or more), the duration from the interpolated
/// zero crossings within 1 %, and the rebound speed within 0.1 % (e = 1: velocity Verlet
/// with a force that depends on the position only returns the energy to O(Δt²)).
/// Every sampled (δ, F) pair lies on F = 4/3 E*√R* δ^{3/2} to round-off (1e-9 relative).
#[allow(clippy::too_many_arguments)] // a test helper: each argument is one case's number
fn check_peak(
    label: &str,
    imp: &Impact,
    e_star: f64,
    r_star: f64,
    m_star: f64,
    v: f64,
    v_out: f64,
    table: (f64, f64, f64),
) {
    let (d, f, tc) = hertz_peak(e_star, r_star, m_star, v);
    println!(
        "{label}: δmax {:.4e} (Hertz {:.4e}, err {:.2e}), Fmax {:.4e} (Hertz {:.4e}, err {:.2e}), t_c {:.4e} (Hertz {:.4e}, err {:.2e}), rebound err {:.2e}",
        imp.dmax, d, rel(imp.dmax, d), imp.fmax, f, rel(imp.fmax, f), imp.tc, tc, rel(imp.tc, tc), rel(v_out, v)
    );
    assert!(rel(imp.dmax, d) < 0.01, "{label}: δmax");
    assert!(rel(imp.fmax, f) < 0.01, "{label}: Fmax");
    assert!(rel(imp.tc, tc) < 0.01, "{label}: t_c");
    assert!(
        rel(v_out, v) < 1e-3,
        "{label}: rebound speed {v_out} vs {v}"
    );
    for &(dd, ff) in &imp.curve {
        let fh = 4.0 / 3.0 * e_star * r_star.sqrt() * dd.powf(1.5);
        assert!(
            rel(ff, fh) < 1e-9,
            "{label}: F(δ) off the Hertz curve at δ = {dd}"
        );
    }
    // The published table (4 significant figures, E* and m* rounded to 3–4): the closed
    // form computed here must reproduce it to 0.5 %, which checks the formulas and the
    // material inputs of this file rather than the engine.
    assert!(
        rel(d, table.0) < 5e-3,
        "{label}: table δmax {} vs {d}",
        table.0
    );
    assert!(
        rel(f, table.1) < 5e-3,
        "{label}: table Fmax {} vs {f}",
        table.1
    );
    assert!(
        rel(tc, table.2) < 5e-3,
        "{label}: table t_c {} vs {tc}",
        table.2
    );
}

#[test]
fn test1_two_identical_spheres_normal_impact() {
    let r = 0.010;
    for (label, m, table) in [
        ("glass", GLASS, (274.1e-6, 10.70e3, 40.3e-6)),
        ("limestone", LIMESTONE, (368.3e-6, 7.11e3, 54.2e-6)),
    ] {
        let law = NormalLaw::hertz_from_materials(m.e, m.nu, m.e, m.nu);
        let e_star = e_star_of(law);
        let mass = sphere_mass(m, r);
        let (m_star, r_star) = (mass / 2.0, r / 2.0);
        let (_, _, tc) = hertz_peak(e_star, r_star, m_star, 20.0);
        // Ball 0 moves −z at 10 m/s, ball 1 +z at 10 m/s: relative speed 20 m/s.
        let imp = two_spheres(
            law,
            0.35,
            1.0,
            (m, r, DVec3::new(0.0, 0.0, -10.0), DVec3::ZERO),
            (m, r, DVec3::new(0.0, 0.0, 10.0), DVec3::ZERO),
            tc / 200.0,
        );
        let v_out = (imp.v[0] - imp.v[1]).z;
        check_peak(
            &format!("test 1 {label}"),
            &imp,
            e_star,
            r_star,
            m_star,
            20.0,
            v_out,
            table,
        );
        if label == "glass" {
            // Digitised F(δ) curve [D] (good to 1–3 %): report every point; gate the ones
            // above a quarter of δmax within 5 % (below that the digitising error of a
            // 0.45 kN reading on a 10 kN axis is itself > 5 %: the first point is 22 % off
            // the exact Hertz curve).
            for (d_um, f_kn) in [
                (29.0, 0.45),
                (94.3, 2.18),
                (148.1, 4.23),
                (200.9, 6.71),
                (251.4, 9.37),
                (265.2, 10.18),
            ] {
                let f = 4.0 / 3.0 * e_star * r_star.sqrt() * (d_um * 1e-6f64).powf(1.5);
                println!(
                    "  digitised δ {d_um} µm: paper {f_kn} kN, talus {:.3} kN ({:+.1} %)",
                    f / 1e3,
                    100.0 * (f / 1e3 / f_kn - 1.0)
                );
                if d_um * 1e-6 > 0.25 * imp.dmax {
                    assert!(rel(f / 1e3, f_kn) < 0.05, "digitised point {d_um}");
                }
            }
        }
    }
}

#[test]
fn test2_sphere_on_rigid_plane_normal_impact() {
    let r = 0.10;
    let v = 0.2;
    for (label, m, table) in [
        ("Al alloy", AL_ALLOY, (49.7e-6, 11.37e3, 732e-6)),
        ("Mg alloy", MG_ALLOY, (52.1e-6, 7.23e3, 767e-6)),
    ] {
        let imp = on_plane(
            m,
            r,
            DVec3::new(0.0, 0.0, -v),
            DVec3::ZERO,
            0.0,
            1.0,
            FrictionBasis::Elastic,
        );
        let e_star = m.e / (1.0 - m.nu * m.nu);
        check_peak(
            &format!("test 2 {label}"),
            &imp,
            e_star,
            r,
            sphere_mass(m, r),
            v,
            imp.v[0].z,
            table,
        );
        if label == "Al alloy" {
            // Digitised end point [D] (49.99 µm, 11.33 kN): it lies 1.2 % below the Hertz
            // curve at the same δ (and within 0.6 % of our δmax and Fmax), so it is checked
            // at the digitising accuracy VALIDATION.md gives, 3 %.
            let f = 4.0 / 3.0 * e_star * r.sqrt() * 49.99e-6f64.powf(1.5);
            println!("  digitised end (49.99 µm, 11.33 kN): Hertz {:.3} kN; δmax/δ_end {:.4}, Fmax/F_end {:.4}", f / 1e3, imp.dmax / 49.99e-6, imp.fmax / 11.33e3);
            assert!(rel(f, 11.33e3) < 0.03);
            assert!(rel(imp.dmax, 49.99e-6) < 0.03 && rel(imp.fmax, 11.33e3) < 0.03);
        }
    }
}

/// Test 3: e = −v_out/v_in against the input e. The Hertz dashpot c = 2β√(m k_t), with
/// β from `hertz_ratio_for_restitution` and the no-tension limit (dp_mode 1), has a
/// restitution that depends on β only, so the measured e must be the input e for both
/// materials. e = 0 is the β → ∞ limit of this dashpot (no finite ratio gives it), so the
/// sweep starts at 0.2 and the limit is checked only as "more damping, less rebound".
/// Tolerance: |e_meas − e| ≤ 0.01 (the reviewer's figure) and 1 % relative. The dashpot
/// sees the half-step velocity of the Verlet scheme, an O(Δt/t_c) lag; at Δt = t_c/200
/// that is a few 1e-3 of e, inside both bounds.
#[test]
fn test3_restitution_sweep() {
    let r = 0.0025;
    let v = 3.9;
    for (label, m, table) in [
        ("Al oxide", AL_OXIDE, (8.09e-6, 0.615e3, 6.10e-6)),
        ("cast iron", CAST_IRON, (17.19e-6, 0.507e3, 12.97e-6)),
    ] {
        let e_star = m.e / (1.0 - m.nu * m.nu);
        let (d, f, tc) = hertz_peak(e_star, r, sphere_mass(m, r), v);
        assert!(
            rel(d, table.0) < 5e-3 && rel(f, table.1) < 5e-3 && rel(tc, table.2) < 5e-3,
            "{label}: elastic peak table"
        );
        let mut last = f64::NEG_INFINITY;
        for e in [0.2, 0.4, 0.6, 0.8, 1.0] {
            let imp = on_plane(
                m,
                r,
                DVec3::new(0.0, 0.0, -v),
                DVec3::ZERO,
                0.0,
                e,
                FrictionBasis::Elastic,
            );
            let e_meas = imp.v[0].z / v;
            println!(
                "test 3 {label}: e_in {e}, e_meas {e_meas:.5}, |Δ| {:.2e}, rel {:.2e}",
                (e_meas - e).abs(),
                rel(e_meas, e)
            );
            assert!(
                (e_meas - e).abs() <= 0.01,
                "{label} e = {e}: measured {e_meas}"
            );
            assert!(
                rel(e_meas, e) <= 0.01,
                "{label} e = {e}: measured {e_meas} (relative)"
            );
            assert!(e_meas > last, "less damping must rebound more");
            last = e_meas;
        }
    }
}

/// Result of an oblique impact in the Kratos sign convention.
struct Oblique {
    /// Tangential restitution v_t'/v_t (test 4) or contact-point ratio β (tests 6, 8).
    vt_out: f64,
    vn_out: f64,
    /// ω' in the Kratos sign (= −ω_y here).
    omega: f64,
    /// Largest overlap over the radius.
    dmax_over_r: f64,
}

#[allow(clippy::too_many_arguments)] // a test helper: each argument is one case's number
fn oblique(
    m: Mat,
    r: f64,
    vn: f64,
    vt: f64,
    spin_y: f64,
    mu: f64,
    e: f64,
    basis: FrictionBasis,
) -> Oblique {
    let imp = on_plane(
        m,
        r,
        DVec3::new(vt, 0.0, -vn),
        DVec3::new(0.0, spin_y, 0.0),
        mu,
        e,
        basis,
    );
    // Nothing may leave the x–z plane.
    assert!(
        imp.v[0].y.abs() < 1e-12 * vn.max(vt)
            && imp.w[0].x.abs() < 1e-9 * vn / r
            && imp.w[0].z.abs() < 1e-9 * vn / r
    );
    Oblique {
        vt_out: imp.v[0].x,
        vn_out: imp.v[0].z,
        omega: -imp.w[0].y,
        dmax_over_r: imp.dmax / r,
    }
}

/// Test 4: |V| = 3.9 m/s at incidence θ from the normal, μ = 0.092, e = 0.98.
/// Gross sliding (tan θ > 3.5 μ (1+e), θ > 32.5°): e_t = 1 − μ(1+e)/tan θ and
/// |ω'| = 5/2 μ(1+e) v_n/R exactly for any contact law, gated at 1 % for θ ≥ 40°.
///
/// The closed form assumes that the friction impulse is μ times the whole normal impulse.
/// With a dashpot that holds only for `FrictionBasis::Total` (limit μ(F_el + F_dash)):
/// PFC's `Elastic` basis uses the spring force only, whose impulse differs from the total
/// by the dashpot impulse. That variant is run too and its deviation reported (it is a
/// property of the model choice, not an error).
/// Below 32.5° the result depends on tangential compliance; those points are reported
/// against the digitised Al-oxide curve [D] (see the assertion comment for what is gated).
/// ω' is ≈ 0.1–0.4 % below the closed form because the torque arm is R − δ (test 5).
#[test]
fn test4_oblique_impact_angle_sweep() {
    let (r, v, mu, e) = (0.0025, 3.9, 0.092, 0.98);
    // Digitised Al-oxide reference [D]: θ, e_t, ω' (Kratos sign), rebound angle.
    let reference = [
        (5.0f64, 0.948, -19.3, 3.76),
        (10.0, 0.687, -213.0, -1.56),
        (15.0, 0.624, -377.8, -5.54),
        (20.0, 0.616, -510.6, -7.54),
        (25.0, 0.634, -599.4, -7.54),
        (30.0, 0.684, -616.5, -3.55),
        (35.0, 0.737, -582.3, 3.43),
        (40.0, 0.781, -544.8, 11.57),
        (50.0, 0.845, -457.0, 29.35),
        (60.0, 0.893, -357.5, 47.79),
        (70.0, 0.932, -246.2, 64.58),
        (80.0, 0.966, -126.3, 78.70),
        (85.0, 0.983, -63.1, 84.52),
    ];
    for (label, m) in [("Al oxide", AL_OXIDE), ("Al alloy", AL_ALLOY_33)] {
        for &(th_deg, et_ref, w_ref, ang_ref) in &reference {
            let th = th_deg.to_radians();
            let (vn, vt) = (v * th.cos(), v * th.sin());
            let o = oblique(m, r, vn, vt, 0.0, mu, e, FrictionBasis::Total);
            let et = o.vt_out / vt;
            let rebound = ((o.vt_out + o.omega * r) / o.vn_out).atan().to_degrees();
            let sliding = th.tan() > 3.5 * mu * (1.0 + e);
            if sliding {
                let et_cf = 1.0 - mu * (1.0 + e) / th.tan();
                let w_cf = -2.5 * mu * (1.0 + e) * vn / r;
                let ang_cf = ((vt - 3.5 * mu * (1.0 + e) * vn) / (e * vn))
                    .atan()
                    .to_degrees();
                let o_el = oblique(m, r, vn, vt, 0.0, mu, e, FrictionBasis::Elastic);
                println!(
                    "test 4 {label} θ {th_deg}: e_t {et:.5} (closed {et_cf:.5}, err {:.1e}; paper {et_ref}), ω' {:.2} (closed {w_cf:.2}, err {:.1e}; paper {w_ref}), rebound {rebound:.2}° (closed {ang_cf:.2}°; paper {ang_ref}); Elastic basis: e_t err {:.1e}, ω' err {:.1e}",
                    rel(et, et_cf), o.omega, rel(o.omega, w_cf), rel(o_el.vt_out / vt, et_cf), rel(o_el.omega, w_cf)
                );
                if th_deg >= 40.0 {
                    assert!(
                        rel(et, et_cf) < 0.01,
                        "{label} θ {th_deg}: e_t {et} vs {et_cf}"
                    );
                    assert!(
                        rel(o.omega, w_cf) < 0.01,
                        "{label} θ {th_deg}: ω' {} vs {w_cf}",
                        o.omega
                    );
                }
            } else {
                println!(
                    "test 4 {label} θ {th_deg} (no-slip region, reported): e_t {et:.4} (paper {et_ref}, {:+.1} %), ω' {:.1} (paper {w_ref}, {:+.1} %), rebound {rebound:.2}° (paper {ang_ref})",
                    100.0 * (et / et_ref - 1.0),
                    o.omega,
                    100.0 * (o.omega / w_ref - 1.0)
                );
                // Loose sanity gate where this model should follow the paper: Hertz +
                // no-slip Mindlin spring with Coulomb cap reproduces the Mindlin–Deresiewicz
                // curve within a few % in the partial-slip band 15°–30° (the digitised
                // material, Al oxide). At 5° and 10° the result is dominated by the
                // tangential elastic recoil, where the simplified spring (no unloading
                // scaling, PFC hz_mode 0) is known to differ: reported only.
                if label == "Al oxide" && th_deg >= 15.0 {
                    assert!(
                        rel(et, et_ref) < 0.05,
                        "{label} θ {th_deg}: e_t {et} vs paper {et_ref}"
                    );
                    assert!(
                        rel(o.omega, w_ref) < 0.05,
                        "{label} θ {th_deg}: ω' {} vs paper {w_ref}",
                        o.omega
                    );
                }
            }
        }
    }
}

/// Test 5: v_n = 5 m/s, tangential speed varied, e = 1, μ = 0.3, R = 10 µm.
/// Sliding regime (ψ1 ≥ 3.5(1+e) = 7 guarantees gross sliding), ψ1 ∈ {8, 10, 13}:
/// * the tangential impulse: v_t − v_t' = μ(1+e)v_n within 1 % (it involves no arm);
/// * spin plateau rω'/(μ v_n) = −5 and recoil ψ2 = ψ1 − 7 within 1 % for steel, ψ2 at
///   ψ1 = 10 and 13 (VALIDATION.md's points; at ψ1 = 8 the line value 1 is a difference of
///   two O(7) terms).
///
/// The torque arm of a ball–facet contact is |x_c − x| = R − δ (the contact point is the
/// closest point of the facet, PFC's rule), and these tiny spheres overlap a lot: δmax/R is
/// 6.5e-3 for steel and 2.7e-2 for polyethylene. So the spin is below 5 by a fraction
/// between 0 and δmax/R, and ψ2 is above the line by between 0 and 5·δmax/R: that bracket
/// (plus 1e-3 slack) is gated for both materials; the rigid-body 1 % cannot hold for
/// polyethylene and is not applied there. The other digitised points are reported.
#[test]
fn test5_oblique_impact_tangential_speed() {
    let (r, vn, mu, e) = (1.0e-5, 5.0, 0.3, 1.0);
    for (label, m) in [("steel", STEEL), ("polyethylene", POLYETHYLENE)] {
        for psi1 in [0.06, 0.33, 2.0, 4.0, 6.0, 8.0, 9.99, 12.96] {
            let vt = psi1 * mu * vn;
            let o = oblique(m, r, vn, vt, 0.0, mu, e, FrictionBasis::Elastic);
            let spin = r * o.omega / (mu * vn);
            let psi2 = (o.vt_out + o.omega * r) / (mu * o.vn_out);
            println!(
                "test 5 {label} ψ1 {psi1}: spin {spin:.4}, ψ2 {psi2:.4}, δmax/R {:.2e}",
                o.dmax_over_r
            );
            if psi1 >= 7.0 {
                let psi2_cf = (psi1 - 3.5 * (1.0 + e)) / e;
                let jt = (vt - o.vt_out) / (mu * (1.0 + e) * vn);
                println!("   closed form: J_t/(μ(1+e)m v_n) {jt:.6}, spin −5 (err {:.1e}), ψ2 {psi2_cf:.4} (err {:.1e}, abs {:.4})", rel(spin, -5.0), rel(psi2, psi2_cf), psi2 - psi2_cf);
                assert!(
                    rel(jt, 1.0) < 0.01,
                    "{label} ψ1 {psi1}: tangential impulse {jt}"
                );
                let arm = o.dmax_over_r;
                assert!(
                    spin / -5.0 <= 1.0 + 1e-3 && spin / -5.0 >= 1.0 - arm - 1e-3,
                    "{label} ψ1 {psi1}: spin {spin}"
                );
                assert!(
                    psi2 - psi2_cf >= -1e-3 && psi2 - psi2_cf <= 5.0 * arm + 1e-3,
                    "{label} ψ1 {psi1}: ψ2 {psi2}"
                );
                if label == "steel" {
                    assert!(
                        rel(spin, -2.5 * (1.0 + e)) < 0.01,
                        "{label} ψ1 {psi1}: spin {spin}"
                    );
                    if psi1 > 9.0 {
                        assert!(
                            rel(psi2, psi2_cf) < 0.01,
                            "{label} ψ1 {psi1}: ψ2 {psi2} vs {psi2_cf}"
                        );
                    }
                }
            }
        }
    }
    println!("test 5 digitised [D]: spin −0.11 @0.06, −2.52 @2.0, −4.84 @4.0, −5.00 for ψ1 ≥ 5; recoil (steel) −0.28 @0.33, −1.53 @2.0, −2.79 @4.0, −1.01 @6.0, +3.01 @9.99, +6.01 @12.96");
}

/// The contact-point ratio β = −v_ct'/v_ct for a sphere given spin only (v_t = 0), with
/// v_ct = v_t − ωR in the Kratos sign, i.e. v_t − ω_y R here.
fn beta_of(vt_out: f64, omega_kratos: f64, r: f64, vct: f64) -> f64 {
    -(vt_out + omega_kratos * r) / vct
}

/// The sliding-branch checks shared by tests 6 and 8. `vc_out` is the contact-point
/// velocity after the impact, `dvt` the change of the small sphere's centre velocity
/// (J_t = m·dvt), `en` the measured normal restitution. Prints, gates and returns
/// J_t/(μ J_n).
///
/// * Rotation coupling, any law: a tangential impulse J_t at arm R changes the contact-point
///   velocity by J_t/m + J_t R²/I = 3.5 J_t/m. So 1 + β = 3.5·dvt/v_ct, gated at 1e-3
///   (the arm is R − δ, δ/R ≤ 5e-4 here).
/// * Coulomb impulse: the closed form β = χ − 1 also needs J_t = μ J_n (sliding throughout,
///   friction limited by the total normal force). Gated at 1 % (the reviewer's figure, on β
///   for χ ≤ 0.6 where |β| ≥ 0.4 and on 1 + β = χ for every χ < 1) wherever `gate`.
#[allow(clippy::too_many_arguments)] // a test helper: each argument is one case's number
fn sliding_checks(
    label: &str,
    chi: f64,
    vct: f64,
    vc_out: f64,
    dvt: f64,
    jn_over_m: f64,
    mu: f64,
    gate: bool,
) -> f64 {
    let beta = -vc_out / vct;
    let ratio = dvt.abs() / (mu * jn_over_m);
    println!(
        "{label} χ {chi}: β {beta:.5} (closed {:.5}, err in 1+β {:.1e}), J_t/(μJ_n) {ratio:.5}",
        chi - 1.0,
        rel(1.0 + beta, chi)
    );
    assert!(
        rel(1.0 + beta, 3.5 * dvt.abs() / vct) < 1e-3,
        "{label} χ {chi}: rotation coupling"
    );
    if gate {
        assert!(
            rel(1.0 + beta, chi) < 0.01,
            "{label} χ {chi}: 1+β = {}",
            1.0 + beta
        );
        if chi <= 0.6 {
            assert!(rel(beta, chi - 1.0) < 0.01, "{label} χ {chi}: β {beta}");
        }
    }
    ratio
}

/// Test 6: v_n = 0.2 m/s, R = 0.1 m on a rigid plane, pre-spin only, μ = 0.4.
///
/// Sliding branch (χ = 3.5μ(1+e)v_n/v_ct < 1): β = χ − 1 for rigid bodies (see
/// `sliding_checks`).
/// * e = 1 (no dashpot): gated at 1 % for all five χ: this is the exact check of the
///   friction/rotation coupling.
/// * e = 0.5 (the benchmark's value; Hertz dashpot, `FrictionBasis::Total` so that the
///   Coulomb limit is μ × the whole normal force): the Hertz dashpot force c ∝ δ^{1/4}·δ̇
///   dominates the first steps of contact, where the Mindlin spring k_s ∝ √δ is still too
///   soft to reach μF_n, so the contact sticks briefly (the spring lags the limit) and
///   J_t/(μJ_n) comes out below 1 by an amount that grows as v_ct falls: 0.4 % at χ = 0.19,
///   1.1 % at 0.55, more towards χ = 1. That is the model (it does not shrink with Δt), not a
///   rigid-body property, so the reviewer's 1 % gates only χ ≤ 0.36 here and the rest is
///   reported with J_t/(μJ_n). With PFC's `Elastic` basis the deficit is the dashpot's share
///   of the normal impulse, ≈ 5 % for e = 0.5 (printed too).
///
/// No-slip branch (χ > 1): reported against the digitised curve [D].
#[test]
fn test6_pre_spin_on_plane() {
    let (r, vn, mu) = (0.10, 0.2, 0.4);
    let sliding = [0.187, 0.358, 0.551, 0.765, 0.979];
    let sliding_ref = [-0.815, -0.626, -0.439, -0.238, -0.017];
    let noslip = [1.21, 1.49, 2.09, 2.99, 4.51, 7.84, 11.9, 24.0];
    let noslip_ref = [0.096, 0.111, 0.058, -0.049, -0.139, -0.204, -0.259, -0.339];
    for (label, m) in [("Al alloy", AL_ALLOY_33), ("nylon", NYLON)] {
        for e in [1.0, 0.5] {
            for (k, &chi) in sliding.iter().chain(noslip.iter()).enumerate() {
                let vct = 3.5 * mu * (1.0 + e) * vn / chi;
                // v_ct = −ω_y R with v_t = 0.
                let o = oblique(m, r, vn, 0.0, -vct / r, mu, e, FrictionBasis::Total);
                let vc_out = o.vt_out + o.omega * r;
                if chi < 1.0 {
                    let jn = vn + o.vn_out;
                    let gate = e == 1.0 || chi < 0.4;
                    let tag = format!("test 6 {label} e {e} (paper β {})", sliding_ref[k]);
                    sliding_checks(&tag, chi, vct, vc_out, o.vt_out, jn, mu, gate);
                    if e < 1.0 && k == 2 {
                        let oe = oblique(m, r, vn, 0.0, -vct / r, mu, e, FrictionBasis::Elastic);
                        println!(
                            "   Elastic basis at χ {chi}: J_t/(μJ_n) {:.4}",
                            oe.vt_out.abs() / (mu * (vn + oe.vn_out))
                        );
                    }
                } else if e < 1.0 {
                    let beta = beta_of(o.vt_out, o.omega, r, vct);
                    let rf = noslip_ref[k - sliding.len()];
                    println!(
                        "test 6 {label} e {e} χ {chi} (no-slip, reported): β {beta:.4}, paper {rf}"
                    );
                }
            }
        }
    }
}

/// Test 7: two identical spheres, v_n = ±0.2 m/s, spins ω and −ω about the same axis, so
/// the contact points move together and no tangential force may develop: the final spins
/// equal the initial ones to 1e-6 relative and the tangential velocities stay 0 (1e-12 of
/// v_n: round-off). A sign error in V_c or in the torque arms gives an O(1) change.
#[test]
fn test7_equal_and_opposite_spins() {
    let (r, vn, mu, e) = (0.10, 0.2, 0.4, 0.5);
    for (label, m) in [("Al alloy", AL_ALLOY_33), ("copper", COPPER)] {
        let law = NormalLaw::hertz_from_materials(m.e, m.nu, m.e, m.nu);
        let mass = sphere_mass(m, r);
        let (_, _, tc) = hertz_peak(e_star_of(law), r / 2.0, mass / 2.0, 2.0 * vn);
        for omega in [0.175, 1.0, 5.0, 22.86] {
            let w0 = DVec3::new(0.0, omega, 0.0);
            let imp = two_spheres(
                law,
                mu,
                e,
                (m, r, DVec3::new(0.0, 0.0, -vn), w0),
                (m, r, DVec3::new(0.0, 0.0, vn), -w0),
                tc / 200.0,
            );
            let dw = ((imp.w[0] - w0).length() / omega).max((imp.w[1] + w0).length() / omega);
            let vt = imp.v[0]
                .truncate()
                .length()
                .max(imp.v[1].truncate().length());
            println!(
                "test 7 {label} ω {omega}: spin change {dw:.2e}, v_t' {vt:.2e}, e_n {:.4}",
                (imp.v[0].z - imp.v[1].z) / (2.0 * vn)
            );
            assert!(dw < 1e-6, "{label} ω {omega}: spin changed by {dw}");
            assert!(
                vt < 1e-12 * vn,
                "{label} ω {omega}: tangential velocity {vt}"
            );
        }
    }
}

/// Test 8: a sphere R1 = 0.1 m against a sphere R2 = 5 R1 of 1000× the density (PySPH's
/// set-up; the paper's case A/B definitions are [M]: here case A has both spheres of the
/// same material, case B a large sphere of infinite modulus). Pre-spin only, v_n = 0.2 m/s,
/// μ = 0.4, e = 1 and the benchmark's e = 0.5. The sliding branch β = χ − 1 is exact up to
/// the mass ratio m1/m2 = 8e-6; gated as in test 6 (and for the same reason only χ < 0.4
/// at e = 0.5). The no-slip branch is reported.
#[test]
fn test8_sphere_against_large_sphere() {
    let (r1, vn, mu) = (0.10, 0.2, 0.4);
    let r2 = 5.0 * r1;
    for (label, m) in [("Al alloy", AL_ALLOY_33), ("nylon", NYLON)] {
        let big = Mat {
            rho: 1000.0 * m.rho,
            ..m
        };
        for (case, e2) in [("A", m.e), ("B", f64::INFINITY)] {
            let law = NormalLaw::hertz_from_materials(m.e, m.nu, e2, m.nu);
            let r_star = r1 * r2 / (r1 + r2);
            let (m1, m2) = (sphere_mass(m, r1), sphere_mass(big, r2));
            let (_, _, tc) = hertz_peak(e_star_of(law), r_star, m1 * m2 / (m1 + m2), vn);
            for e in [1.0, 0.5] {
                for chi in [0.187, 0.358, 0.551, 0.979, 2.09, 7.84, 24.0] {
                    let vct = 3.5 * mu * (1.0 + e) * vn / chi;
                    let imp = {
                        let mut model = ContactModel::hertz(law, mu);
                        if e < 1.0 {
                            model = model.with_dashpot(Dashpot::pfc(
                                hertz_ratio_for_restitution(e),
                                0.0,
                                1,
                            ));
                        }
                        model.friction_basis = FrictionBasis::Total;
                        let dt = tc / 200.0;
                        let mut w = world::<D3>(model, dt);
                        w.balls
                            .add(DVec3::new(0.0, 0.0, r1 + r2 + 2.5 * vn * dt), r1, m.rho, 0);
                        w.balls.add(DVec3::ZERO, r2, big.rho, 0);
                        w.balls.vel[0] = DVec3::new(0.0, 0.0, -vn);
                        w.balls.spin[0] = DVec3::new(0.0, -vct / r1, 0.0);
                        w.skin = 0.1 * r1;
                        run(
                            &mut w,
                            move |w| r1 + r2 - (w.balls.pos[0] - w.balls.pos[1]).length(),
                            |w| w.balls.last_force(1).length(),
                        )
                    };
                    // Contact-point velocity of ball 0 relative to ball 1's contact point.
                    let vc0 = imp.v[0].x - imp.w[0].y * r1;
                    let vc1 = imp.v[1].x + imp.w[1].y * r2;
                    let tag = format!("test 8 {label} case {case} e {e}");
                    if chi < 1.0 {
                        let jn = vn + (imp.v[0].z - imp.v[1].z);
                        sliding_checks(
                            &tag,
                            chi,
                            vct,
                            vc0 - vc1,
                            imp.v[0].x - imp.v[1].x,
                            jn,
                            mu,
                            e == 1.0 || chi < 0.4,
                        );
                    } else if e < 1.0 {
                        let beta = -(vc0 - vc1) / vct;
                        println!("{tag} χ {chi} (no-slip, reported): β {beta:.4} (paper: case A ≈ test 6 up to χ ≈ 5.8; case B plateaus near −0.105 for χ > 7.8)");
                    }
                }
            }
        }
    }
}
