//! Inclined plane (VALIDATION.md §4): rigid-body closed forms for a block, a sphere and a
//! disc on a frictional slope, with the linear contact model, on an analytic plane and on a
//! wall of many small facets.
//!
//! Set-up: R = 0.1 m, ρ = 2500 kg/m³; k_n = k_s = m·(1000 rad/s)² (so ω_n = 1000 rad/s in
//! 2D and 3D; the static overlap m g cos θ/k_n ≈ 1e-5 m = 1e-4 R, so the torque arm R − δ
//! differs from R by 1e-4); Δt = 1e-4 s (ω_n Δt = 0.1); g = 9.81. The ball starts at rest,
//! touching the slope at its static overlap.
//!
//! Measuring the acceleration: the contact starts with no shear force, so for the first
//! few ms the body slides and the shear spring then rings (there is deliberately no shear
//! dashpot). That start-up changes the velocity by a small constant (and may even slip once
//! in the rolling cases), but cannot change the steady acceleration. So a is 2× the t²
//! coefficient of a least-squares fit s(t) = c0 + c1 t + c2 t² over 0.2 s ≤ t ≤ 1 s: a
//! constant offset in velocity or position goes into c1 and c0 and does not bias c2, and
//! the ringing (period 6–10 ms, amplitude ~1e-6 m) averages out of a fit over 0.8 s. The
//! spin is fitted with a straight line in the same window.
//!
//! A small normal dashpot (β_n = 0.3, no tension: `Dashpot::pfc(0.3, 0, 1)`) kills any
//! normal oscillation. It cannot bias the tangential result: its force is along n̂ and
//! proportional to the normal relative velocity, which is zero once the ball moves parallel
//! to the slope, and the Coulomb limit uses the elastic normal force (PFC's rule), which
//! equals m g cos θ in that state.
//!
//! Tolerance 0.5 % (VALIDATION.md §4). Every case is run on `Wall::plane` and on a mesh
//! (3D: 40 × 40 quads of 0.08 m, two triangles each, facets smaller than the 0.2 m ball;
//! 2D: a polyline of 0.05 m segments), and the mesh must meet the same 0.5 %.

use super::common::*;
use talus_core::*;

const G: f64 = 9.81;
const R: f64 = 0.1;
const RHO: f64 = 2500.0;
const DT: f64 = 1e-4;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Surface {
    Plane,
    Mesh,
}

/// A triangulated rectangle: (nu × nv) quads of size h, each split along the same diagonal
/// (so an interior vertex is shared by 6 triangles), lying in the plane spanned by the unit
/// vectors `eu`, `ev` through `origin`, covering u ∈ [u0, u0 + nu h], v ∈ [v0, v0 + nv h].
#[allow(clippy::too_many_arguments)] // a test helper: each argument is one case's number
pub(super) fn grid_mesh(
    origin: DVec3,
    eu: DVec3,
    ev: DVec3,
    u0: f64,
    v0: f64,
    nu: usize,
    nv: usize,
    h: f64,
) -> FacetMesh<D3> {
    let mut verts = Vec::new();
    for j in 0..=nv {
        for i in 0..=nu {
            verts.push(origin + eu * (u0 + i as f64 * h) + ev * (v0 + j as f64 * h));
        }
    }
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let mut facets = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            facets.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            facets.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    FacetMesh::new(verts, facets).unwrap()
}

/// A 2D polyline from u0 to u0 + n h along `eu` through `origin`.
pub(super) fn polyline(origin: DVec2, eu: DVec2, u0: f64, n: usize, h: f64) -> Wall<D2> {
    let pts: Vec<DVec2> = (0..=n).map(|k| origin + eu * (u0 + k as f64 * h)).collect();
    Wall::polyline("line", &pts, false, 0).unwrap()
}

/// A vector in the x–"up" plane: 3D (x, y, z) = (a, 0, b), 2D (x, y) = (a, b).
fn xz<D: Dim>(a: f64, b: f64) -> D::Vector {
    if D::N == 3 {
        D::Vector::from3([a, 0.0, b])
    } else {
        D::Vector::from3([a, b, 0.0])
    }
}

/// The spin component about the axis normal to the x–up plane, sign-free use only.
fn spin_comp<D: Dim>(w: D::Ang) -> f64 {
    let a = w.to3();
    if D::N == 3 {
        a[1]
    } else {
        a[2]
    }
}

#[derive(Clone, Copy, Debug)]
struct Case {
    theta_deg: f64,
    mu: f64,
    mu_r: f64,
    block: bool,
    surface: Surface,
    /// Tilt the wall (gravity vertical) instead of tilting gravity (wall horizontal).
    tilt_wall: bool,
}

struct Outcome {
    /// Fitted downslope acceleration [m/s²] and angular acceleration magnitude [rad/s²].
    a: f64,
    alpha: f64,
    /// Largest |s| over the run and the final downslope speed.
    s_max: f64,
    /// max − min of s over 0.2 s ≤ t ≤ 1 s.
    s_late_range: f64,
    v_end: f64,
    /// The tangential force scale m g sin θ / k_s [m].
    creep: f64,
}

fn run_case<D: Dim>(c: Case) -> Outcome {
    let th = c.theta_deg.to_radians();
    let m = RHO * D::ball_volume(R);
    let k = m * 1.0e6;
    let model = ContactModel::linear(k, k, c.mu)
        .with_dashpot(Dashpot::pfc(0.3, 0.0, 1))
        .with_rolling(c.mu_r);
    let mut w = world::<D>(model, DT);
    // Slope frame: unit normal nrm (into the ball side), downslope unit vector down.
    let (nrm, down) = if c.tilt_wall {
        // Wall rises towards −x: normal (sin θ, cos θ), downslope (cos θ, −sin θ).
        w.gravity = xz::<D>(0.0, -G);
        (xz::<D>(th.sin(), th.cos()), xz::<D>(th.cos(), -th.sin()))
    } else {
        w.gravity = xz::<D>(G * th.sin(), -G * th.cos());
        (xz::<D>(0.0, 1.0), xz::<D>(1.0, 0.0))
    };
    // The path runs from u = 0 to u ≈ +2.8 m downslope.
    match (c.surface, D::N) {
        (Surface::Plane, _) => w.walls.push(Wall::plane("slope", D::Vector::ZERO, nrm, 0)),
        (Surface::Mesh, 3) => {
            let a = nrm.to3();
            let d = down.to3();
            let (n3, d3) = (DVec3::from_array(a), DVec3::from_array(d));
            let mesh = grid_mesh(DVec3::ZERO, d3, n3.cross(d3), -0.2, -1.6, 40, 40, 0.08);
            let wall = Wall::mesh("slope mesh", mesh, 0);
            // Safe: D = D3 in this arm.
            let wall: Wall<D> = *(Box::new(wall) as Box<dyn std::any::Any>)
                .downcast::<Wall<D>>()
                .unwrap();
            w.walls.push(wall);
        }
        (Surface::Mesh, _) => {
            let a = nrm.to3();
            let d = down.to3();
            let _ = a;
            let wall = polyline(DVec2::ZERO, DVec2::new(d[0], d[1]), -0.2, 64, 0.05);
            let wall: Wall<D> = *(Box::new(wall) as Box<dyn std::any::Any>)
                .downcast::<Wall<D>>()
                .unwrap();
            w.walls.push(wall);
        }
    }
    let delta0 = m * G * th.cos() / k;
    // Start off the vertex rows of the mesh (y = 0.013 in 3D): the path then crosses face
    // interiors, diagonal edges and the edges between quads.
    let mut p0 = nrm * (R - delta0);
    if D::N == 3 {
        let mut a = p0.to3();
        a[1] = 0.013;
        p0 = D::Vector::from3(a);
    }
    w.balls.add(p0, R, RHO, 0);
    if c.block {
        for kk in 0..<D::Ang as Vector>::DOF {
            w.balls.fix_rotation(0, kk, true);
        }
    }
    w.skin = 0.02;
    // Least squares over 0.2 ≤ t ≤ 1.0: s = c0 + c1 t + c2 t² and ω = d0 + d1 t.
    let steps = (1.0 / DT).round() as usize;
    let (mut ts, mut ss, mut ws) = (vec![], vec![], vec![]);
    let mut s_max: f64 = 0.0;
    for _ in 0..steps {
        w.step().unwrap();
        let s = (w.balls.pos[0] - p0).dot(down);
        s_max = s_max.max(s.abs());
        if w.time >= 0.2 - 1e-12 {
            ts.push(w.time);
            ss.push(s);
            ws.push(spin_comp::<D>(w.balls.spin[0]));
        }
    }
    // The ball must stay on the slope (one contact, normal overlap ≈ static).
    let ov = -(w.balls.pos[0] - p0).dot(nrm);
    assert!(
        ov.abs() < 0.05 * delta0 + 1e-12,
        "ball left the slope: Δoverlap {ov:e}"
    );
    let a = 2.0 * polyfit2(&ts, &ss)[2];
    let alpha = linfit(&ts, &ws).abs();
    let s_late_range = ss.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - ss.iter().cloned().fold(f64::INFINITY, f64::min);
    Outcome {
        a,
        alpha,
        s_max,
        s_late_range,
        v_end: w.balls.vel[0].dot(down),
        creep: m * G * th.sin() / k,
    }
}

/// Least-squares quadratic fit: returns [c0, c1, c2] (normal equations, t centred).
fn polyfit2(t: &[f64], y: &[f64]) -> [f64; 3] {
    let n = t.len() as f64;
    let tm = t.iter().sum::<f64>() / n;
    let mut s = [0.0f64; 5];
    let mut b = [0.0f64; 3];
    for (&ti, &yi) in t.iter().zip(y) {
        let x = ti - tm;
        let mut p = 1.0;
        for k in 0..5 {
            s[k] += p;
            if k < 3 {
                b[k] += p * yi;
            }
            p *= x;
        }
    }
    // Solve [[s0 s1 s2][s1 s2 s3][s2 s3 s4]] c = b by Cramer's rule.
    let m = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    let mut c = [0.0; 3];
    for k in 0..3 {
        let mut mk = m;
        for r in 0..3 {
            mk[r][k] = b[r];
        }
        c[k] = det(mk) / d;
    }
    // Only c2 is used, and it is unchanged by the centring of t.
    c
}

/// Slope of the least-squares line.
fn linfit(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let tm = t.iter().sum::<f64>() / n;
    let ym = y.iter().sum::<f64>() / n;
    let num: f64 = t.iter().zip(y).map(|(a, b)| (a - tm) * (b - ym)).sum();
    let den: f64 = t.iter().map(|a| (a - tm).powi(2)).sum();
    num / den
}

fn both_surfaces<D: Dim>(label: &str, mut c: Case, a_ref: f64, alpha_ref: Option<f64>) {
    for s in [Surface::Plane, Surface::Mesh] {
        c.surface = s;
        let o = run_case::<D>(c);
        print!(
            "{} {label} {:?}{}: a {:.5} (closed {a_ref:.5}, err {:.1e})",
            D::NAME,
            s,
            if c.tilt_wall { " (tilted wall)" } else { "" },
            o.a,
            rel(o.a, a_ref)
        );
        if let Some(ar) = alpha_ref {
            print!(
                ", α {:.4} (closed {ar:.4}, err {:.1e})",
                o.alpha,
                rel(o.alpha, ar)
            );
            assert!(
                rel(o.alpha, ar) < 5e-3,
                "{label} {s:?}: α {} vs {ar}",
                o.alpha
            );
        }
        println!();
        assert!(
            rel(o.a, a_ref) < 5e-3,
            "{label} {s:?}: a {} vs {a_ref}",
            o.a
        );
    }
}

fn case(theta_deg: f64, mu: f64, block: bool) -> Case {
    Case {
        theta_deg,
        mu,
        mu_r: 0.0,
        block,
        surface: Surface::Plane,
        tilt_wall: false,
    }
}

#[test]
fn block_static_below_friction_angle() {
    // A block (rotation fixed) with tan θ ≤ μ must not move beyond the elastic deflection of
    // its shear spring. Started with no shear force and no shear damping, the spring rings
    // about its equilibrium deflection c = m g sin θ/k_s with amplitude c, reaching 2c.
    // * θ = 10°, μ = 0.5: the peak shear force 2 m g sin θ stays below μ m g cos θ
    //   (2 tan θ = 0.35 < 0.5), so |s| ≤ 2c for all t (1 % slack): any creep fails it.
    // * θ = 20°, μ = 0.5 (the table's row): 2 tan θ = 0.73 > μ, so the start-up peak slips
    //   once, by less than the overshoot (|s| ≤ 4c); afterwards the block must stay put: over
    //   0.2–1 s, s varies by at most the ringing peak-to-peak 2c, and the fitted acceleration
    //   is below 1e-3 g sin θ (a sliding block would show ~g sin θ).
    for s in [Surface::Plane, Surface::Mesh] {
        for dim in ["3D", "2D"] {
            let run = |c: Case| {
                if dim == "3D" {
                    run_case::<D3>(c)
                } else {
                    run_case::<D2>(c)
                }
            };
            let o = run(Case {
                surface: s,
                ..case(10.0, 0.5, true)
            });
            println!(
                "{dim} block static θ 10° {s:?}: max |s| {:.3e} m = {:.3} c, v_end {:.1e}",
                o.s_max,
                o.s_max / o.creep,
                o.v_end
            );
            assert!(
                o.s_max <= 2.01 * o.creep,
                "{dim} {s:?}: block moved {:e}",
                o.s_max
            );
            let o = run(Case {
                surface: s,
                ..case(20.0, 0.5, true)
            });
            println!(
                "{dim} block static θ 20° {s:?}: max |s| {:.3} c, late range {:.3} c, a {:.2e}",
                o.s_max / o.creep,
                o.s_late_range / o.creep,
                o.a
            );
            assert!(
                o.s_max <= 4.0 * o.creep,
                "{dim} {s:?}: block moved {:e}",
                o.s_max
            );
            assert!(
                o.s_late_range <= 2.01 * o.creep,
                "{dim} {s:?}: block creeps"
            );
            assert!(o.a.abs() < 1e-3 * G * 20f64.to_radians().sin());
        }
    }
}

#[test]
fn block_slides_above_friction_angle() {
    let a = G * (30f64.to_radians().sin() - 0.2 * 30f64.to_radians().cos());
    assert!((a - 3.2059).abs() < 1e-4, "VALIDATION.md table");
    both_surfaces::<D3>("block θ 30° μ 0.2", case(30.0, 0.2, true), a, None);
    both_surfaces::<D2>("block θ 30° μ 0.2", case(30.0, 0.2, true), a, None);
}

#[test]
fn sphere_rolls_without_slip() {
    // tan 30° = 0.577 ≤ 3.5 μ = 0.7: rolls, a = 5/7 g sin θ, and the spin follows a/R.
    let a = 5.0 / 7.0 * G * 30f64.to_radians().sin();
    assert!((a - 3.5036).abs() < 1e-4, "VALIDATION.md table");
    both_surfaces::<D3>("sphere θ 30° μ 0.2", case(30.0, 0.2, false), a, Some(a / R));
    // The same case with the wall tilted and gravity vertical (analytic plane and a tilted
    // mesh): the result may not depend on which of the two is rotated.
    both_surfaces::<D3>(
        "sphere θ 30° μ 0.2",
        Case {
            tilt_wall: true,
            ..case(30.0, 0.2, false)
        },
        a,
        Some(a / R),
    );
    // 20°, μ = 0.5 (the table's third row).
    let a20 = 5.0 / 7.0 * G * 20f64.to_radians().sin();
    assert!((a20 - 2.3966).abs() < 1e-4);
    both_surfaces::<D3>(
        "sphere θ 20° μ 0.5",
        case(20.0, 0.5, false),
        a20,
        Some(a20 / R),
    );
}

#[test]
fn sphere_slips_above_rolling_limit() {
    // tan 45° = 1 > 3.5 μ = 0.7: slips, a = g(sin θ − μ cos θ), α = 5 μ g cos θ/(2R).
    let th = 45f64.to_radians();
    let a = G * (th.sin() - 0.2 * th.cos());
    assert!((a - 5.5494).abs() < 1e-4, "VALIDATION.md table");
    both_surfaces::<D3>(
        "sphere θ 45° μ 0.2",
        case(45.0, 0.2, false),
        a,
        Some(5.0 * 0.2 * G * th.cos() / (2.0 * R)),
    );
}

#[test]
fn disc_rolls_and_slips_2d() {
    // Rolling: tan 30° = 0.577 ≤ 3μ = 0.9 (μ = 0.3, clear of the limit so the start-up
    // ringing cannot keep re-slipping): a = 2/3 g sin θ.
    let a = 2.0 / 3.0 * G * 30f64.to_radians().sin();
    assert!((a - 3.2700).abs() < 1e-4, "VALIDATION.md table");
    both_surfaces::<D2>("disc θ 30° μ 0.3", case(30.0, 0.3, false), a, Some(a / R));
    both_surfaces::<D2>(
        "disc θ 30° μ 0.3",
        Case {
            tilt_wall: true,
            ..case(30.0, 0.3, false)
        },
        a,
        Some(a / R),
    );
    // Slipping: tan 45° = 1 > 3μ = 0.6: a = g(sin θ − μ cos θ), α = 2 μ g cos θ/R.
    let th = 45f64.to_radians();
    both_surfaces::<D2>(
        "disc θ 45° μ 0.2",
        case(45.0, 0.2, false),
        G * (th.sin() - 0.2 * th.cos()),
        Some(2.0 * 0.2 * G * th.cos() / R),
    );
}

#[test]
fn rolling_resistance_holds_and_releases() {
    // rrlinear, μ_r = 0.1, μ = 0.5. At rest the rolling moment must carry m g R sin θ, and it
    // can carry μ_r R m g cos θ: the sphere stays iff tan θ ≤ μ_r (exact for this moment law;
    // friction is not limiting since tan θ < μ).
    let mu_r: f64 = 0.1;
    for s in [Surface::Plane, Surface::Mesh] {
        // tan θ = 0.5 μ_r: stays. The centre moves by the shear-spring deflection plus R × the
        // rolling-spring rotation, 2 m g sin θ/k_s at equilibrium (k_r = k_s R²), and the
        // undamped ringing from a zero start doubles that at most: |s| ≤ 4 m g sin θ/k_s.
        let th = (0.5 * mu_r).atan().to_degrees();
        let o = run_case::<D3>(Case {
            mu_r,
            surface: s,
            ..case(th, 0.5, false)
        });
        println!(
            "3D rolling resistance tanθ = μ_r/2 {s:?}: max |s| {:.3e} = {:.3} × m g sinθ/k_s",
            o.s_max,
            o.s_max / o.creep
        );
        assert!(
            o.s_max <= 4.04 * o.creep,
            "{s:?}: the sphere rolled away ({:e} m)",
            o.s_max
        );
    }
    // tan θ = 2 μ_r: rolls with the rolling moment at its limit: m a = m g sin θ − f and
    // (2/5) m R a = f R − μ_r R m g cos θ give a = 5/7 g (sin θ − μ_r cos θ); for the disc
    // (I = ½ m R²) a = 2/3 g (sin θ − μ_r cos θ). Gated at 0.5 %.
    let th = (2.0 * mu_r).atan();
    let a = 5.0 / 7.0 * G * (th.sin() - mu_r * th.cos());
    both_surfaces::<D3>(
        "sphere rolling resistance tanθ = 2μ_r",
        Case {
            mu_r,
            ..case(th.to_degrees(), 0.5, false)
        },
        a,
        Some(a / R),
    );
    both_surfaces::<D2>(
        "disc rolling resistance tanθ = 2μ_r",
        Case {
            mu_r,
            ..case(th.to_degrees(), 0.5, false)
        },
        2.0 / 3.0 * G * (th.sin() - mu_r * th.cos()),
        Some(2.0 / 3.0 * G * (th.sin() - mu_r * th.cos()) / R),
    );
}
