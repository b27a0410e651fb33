//! Walls made of many facets, and moving walls.
//!
//! A mesh that represents a flat surface must behave exactly like the analytic plane: one
//! contact per touching feature (a face, or a shared edge or vertex counted once), shear
//! history carried from facet to facet, and no bumps at edges. Moving walls carry what
//! rests on them with their velocity, and their facets move rigidly (`to_world`).
//!
//! Common set-up: ball R = 0.1 m, ρ = 2500 kg/m³, linear model with k_n = k_s =
//! m·(1000 rad/s)², Δt = 1e-4 s, g = 9.81 m/s² unless stated. A ball "at rest" is placed at
//! its static overlap m g/k_n so that it starts in equilibrium.

use super::common::*;
use super::inclined_plane::{grid_mesh, polyline};
use talus_core::*;

const G: f64 = 9.81;
const R: f64 = 0.1;
const RHO: f64 = 2500.0;
const DT: f64 = 1e-4;

fn mass<D: Dim>() -> f64 {
    RHO * D::ball_volume(R)
}

/// 40 × 40 quads of 0.08 m in the plane z = 0, x ∈ [−0.2, 3.0], y ∈ [−1.6, 1.6] (grid lines
/// at y = 0 and every 0.08 m).
fn floor_mesh() -> FacetMesh<D3> {
    grid_mesh(DVec3::ZERO, DVec3::X, DVec3::Y, -0.2, -1.6, 40, 40, 0.08)
}

fn active_wall_contacts<D: Dim>(w: &World<D>) -> usize {
    w.wall_contacts()
        .entries
        .iter()
        .filter(|e| e.hist.is_active())
        .count()
}

/// Roll a ball across the floor (mesh or plane) for 1 s at 1 m/s along `dir` (unit, in
/// the floor plane) starting at `start`, rolling without slip. Returns the speed history
/// extremes (min, max) and the largest number of simultaneous wall contacts.
fn roll_3d(mesh: bool, start: DVec3, dir: DVec3) -> (f64, f64, usize) {
    let m = mass::<D3>();
    let k = m * 1e6;
    let mut w = world::<D3>(ContactModel::linear(k, k, 0.5), DT);
    w.gravity = DVec3::new(0.0, 0.0, -G);
    if mesh {
        w.walls.push(Wall::mesh("floor", floor_mesh(), 0));
    } else {
        w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
    }
    let d0 = m * G / k;
    w.balls.add(start + DVec3::new(0.0, 0.0, R - d0), R, RHO, 0);
    let v = 1.0;
    w.balls.vel[0] = dir * v;
    // Rolling: the contact point (at −(R − δ) ẑ) is at rest: v + ω × (−(R−δ)ẑ) = 0.
    w.balls.spin[0] = DVec3::Z.cross(dir) * (v / (R - d0));
    w.skin = 0.02;
    let (mut lo, mut hi, mut nmax) = (f64::INFINITY, 0.0f64, 0);
    for _ in 0..10_000 {
        w.step().unwrap();
        let s = w.balls.vel[0].length();
        lo = lo.min(s);
        hi = hi.max(s);
        nmax = nmax.max(active_wall_contacts(&w));
    }
    (lo, hi, nmax)
}

/// Speed change < 1e-3 relative over 1 s (the task's figure) on the mesh, and the same on
/// the analytic plane, which is the reference: any double contact at an edge or vertex
/// doubles the normal force for a step and kicks the ball up (the vertical speed then shows
/// in |v|), and a lost shear history at a facet change makes the contact slip. Both paths
/// cross ≥ 25 facet edges: along the grid line y = 0 the contact point runs along shared
/// edges and through a shared vertex every 0.08 m; the skew path (20°) crosses face
/// interiors, diagonal and quad edges.
#[test]
fn ball_rolls_across_mesh_without_bumps() {
    for (label, start, dir) in [
        ("along a vertex row", DVec3::new(0.0, 0.0, 0.0), DVec3::X),
        (
            "skew 20°",
            DVec3::new(0.0, 0.013, 0.0),
            DVec3::new(20f64.to_radians().cos(), 20f64.to_radians().sin(), 0.0),
        ),
    ] {
        let (plo, phi, pn) = roll_3d(false, start, dir);
        let (mlo, mhi, mn) = roll_3d(true, start, dir);
        println!("3D rolling {label}: plane speed range [{plo:.7}, {phi:.7}], mesh [{mlo:.7}, {mhi:.7}], max contacts {pn}/{mn}");
        assert_eq!(pn, 1);
        assert_eq!(mn, 1, "{label}: more than one contact at once");
        assert!(
            (phi - plo) < 1e-3 && (mhi - mlo) < 1e-3,
            "{label}: speed changed"
        );
        assert!(
            (mhi - phi).abs() < 1e-3 && (mlo - plo).abs() < 1e-3,
            "{label}: mesh differs from plane"
        );
    }
}

/// 2D: a disc rolling across a polyline of 64 segments of 0.05 m (vertex every 0.05 m),
/// same criteria as in 3D.
#[test]
fn disc_rolls_across_polyline_without_bumps() {
    let run = |mesh: bool| {
        let m = mass::<D2>();
        let k = m * 1e6;
        let mut w = world::<D2>(ContactModel::linear(k, k, 0.5), DT);
        w.gravity = DVec2::new(0.0, -G);
        if mesh {
            w.walls
                .push(polyline(DVec2::ZERO, DVec2::X, -0.2, 64, 0.05));
        } else {
            w.walls.push(Wall::plane("floor", DVec2::ZERO, DVec2::Y, 0));
        }
        let d0 = m * G / k;
        w.balls.add(DVec2::new(0.0, R - d0), R, RHO, 0);
        w.balls.vel[0] = DVec2::new(1.0, 0.0);
        w.balls.spin[0] = -1.0 / (R - d0);
        w.skin = 0.02;
        let (mut lo, mut hi, mut nmax) = (f64::INFINITY, 0.0f64, 0);
        for _ in 0..10_000 {
            w.step().unwrap();
            let s = w.balls.vel[0].length();
            lo = lo.min(s);
            hi = hi.max(s);
            nmax = nmax.max(active_wall_contacts(&w));
        }
        (lo, hi, nmax)
    };
    let (plo, phi, _) = run(false);
    let (mlo, mhi, mn) = run(true);
    println!("2D rolling: plane speed range [{plo:.7}, {phi:.7}], polyline [{mlo:.7}, {mhi:.7}], max contacts {mn}");
    assert_eq!(mn, 1);
    assert!((phi - plo) < 1e-3 && (mhi - mlo) < 1e-3);
    assert!((mhi - phi).abs() < 1e-3 && (mlo - plo).abs() < 1e-3);
}

/// A ball at rest exactly above an interior vertex shared by 6 triangles, and one above the
/// midpoint of an edge shared by 2: each must get ONE contact carrying m g (not 6× or 2×).
/// It starts at its static overlap, so the force is m g from the first step; checked every
/// step for 0.2 s to 1e-9 relative (round-off of k_n δ).
#[test]
fn shared_vertex_and_edge_give_one_contact() {
    let mesh = floor_mesh();
    // Vertex (x, y) = (0.12, 0.0) is grid point i = 4, j = 20: interior.
    let vid = mesh
        .vertices
        .iter()
        .position(|v| (*v - DVec3::new(0.12, 0.0, 0.0)).length() < 1e-12)
        .unwrap() as u32;
    let sharing = mesh.facets.iter().filter(|f| f.contains(&vid)).count();
    assert_eq!(sharing, 6, "the test vertex must be shared by 6 triangles");
    for (label, at) in [
        ("vertex", DVec3::new(0.12, 0.0, 0.0)),
        ("edge", DVec3::new(0.16, 0.04, 0.0)),
    ] {
        let m = mass::<D3>();
        let k = m * 1e6;
        let mut w = world::<D3>(
            ContactModel::linear(k, k, 0.5).with_dashpot(Dashpot::pfc(0.3, 0.0, 1)),
            DT,
        );
        w.gravity = DVec3::new(0.0, 0.0, -G);
        w.walls.push(Wall::mesh("floor", mesh.clone(), 0));
        w.balls
            .add(at + DVec3::new(0.0, 0.0, R - m * G / k), R, RHO, 0);
        w.skin = 0.02;
        for _ in 0..2000 {
            w.step().unwrap();
            assert_eq!(active_wall_contacts(&w), 1, "{label}: contacts");
            let f: DVec3 = w.wall_contacts().entries.iter().map(|e| e.force).sum();
            assert!(
                rel(f.z, -m * G) < 1e-9 && f.truncate().length() < 1e-9 * m * G,
                "{label}: force {f:?}, m g = {}",
                m * G
            );
            assert!(rel(w.walls[0].force.z, -m * G) < 1e-9);
        }
        println!(
            "{label}: one contact, force {:?} (m g = {:.6})",
            w.walls[0].force,
            m * G
        );
    }
}

/// A frictionless ball settling in a V-shaped valley of two faces inclined at ±30° (each a
/// quad of two triangles, sharing the valley edge): two contacts, each pushing along its
/// face normal with N = m g/(2 cos α), and the centre on the valley axis at height
/// (R − N/k_n)/cos α. Settled with a normal dashpot (β = 0.5) for 2 s; the residual motion
/// is then < 1e-9 m/s, so 1e-6 relative on N and 1e-9 m on position are round-off-free
/// margins: a missing or duplicated contact is wrong by 100 %.
#[test]
fn concave_valley_gives_two_contacts_and_equilibrium() {
    let alpha = 30f64.to_radians();
    let (lx, wy) = (0.5, 0.4);
    let zt = wy * alpha.tan();
    let verts = vec![
        DVec3::new(-lx, 0.0, 0.0),
        DVec3::new(lx, 0.0, 0.0),
        DVec3::new(lx, wy, zt),
        DVec3::new(-lx, wy, zt),
        DVec3::new(lx, -wy, zt),
        DVec3::new(-lx, -wy, zt),
    ];
    let facets = vec![[0, 1, 2], [0, 2, 3], [1, 0, 5], [1, 5, 4]];
    let m = mass::<D3>();
    let k = m * 1e6;
    let mut w = world::<D3>(
        ContactModel::linear(k, k, 0.0).with_dashpot(Dashpot::pfc(0.5, 0.0, 1)),
        DT,
    );
    w.gravity = DVec3::new(0.0, 0.0, -G);
    w.walls.push(Wall::mesh(
        "valley",
        FacetMesh::new(verts, facets).unwrap(),
        0,
    ));
    // Start slightly off-axis and above the equilibrium, touching nothing.
    w.balls
        .add(DVec3::new(0.013, 0.002, R / alpha.cos() + 0.001), R, RHO, 0);
    w.skin = 0.02;
    w.cycle(20_000).unwrap();
    let n_eq = m * G / (2.0 * alpha.cos());
    let z_eq = (R - n_eq / k) / alpha.cos();
    let ents: Vec<_> = w
        .wall_contacts()
        .entries
        .iter()
        .filter(|e| e.hist.is_active())
        .cloned()
        .collect();
    println!(
        "valley: {} contacts, forces {:?}, N_eq {n_eq:.6}; centre {:?}, z_eq {z_eq:.9}",
        ents.len(),
        ents.iter().map(|e| e.force.length()).collect::<Vec<_>>(),
        w.balls.pos[0]
    );
    assert_eq!(ents.len(), 2);
    for e in &ents {
        assert!(
            rel(e.force.length(), n_eq) < 1e-6,
            "force {}",
            e.force.length()
        );
        // Along the face normal (the ball pushes the face outward, −n̂_face).
        let nf = if e.point.y > 0.0 {
            DVec3::new(0.0, -alpha.sin(), alpha.cos())
        } else {
            DVec3::new(0.0, alpha.sin(), alpha.cos())
        };
        assert!(
            (e.force.normalize() + nf).length() < 1e-6,
            "direction {:?}",
            e.force
        );
    }
    assert!(w.balls.pos[0].y.abs() < 1e-9 && (w.balls.pos[0].z - z_eq).abs() < 1e-9);
    assert!(w.balls.vel[0].length() < 1e-6);
}

/// A block (rotation fixed) resting on a moving floor mesh is carried with the floor's
/// velocity. Friction μ = 0.5, shear and normal dashpots β = 0.3 (they act on the relative
/// velocity only, which is zero when carried, so they cannot bias the result; they damp the
/// ringing of the shear spring after the stick).
/// * Constant velocity 0.5 m/s from t = 0: the block slips (a = μ g) for ≈ 0.1 s, then
///   sticks; at t = 0.5 s its velocity equals the wall's to 1e-6 relative.
/// * A sampled history (0 → (0.5, 0) → (0.5, 0.3) → 0 over 0.6 s, accelerations ≤ 2.5 m/s²
///   < μ g so it never slips): mid-segment velocities equal the wall's to 1e-4 m/s (a
///   change of acceleration rings the spring by ~a/ω_n = 2.5e-3 m/s, damped within
///   ≈ 5 ms), and after the wall stops the block has moved exactly with it: displacement
///   within 1e-5 m of the wall's (the spring deflection m a/k_s is 2.5e-6 m).
#[test]
fn moving_wall_carries_resting_block() {
    let m = mass::<D3>();
    let k = m * 1e6;
    let setup = |motion: WallMotion<D3>| {
        let mut w = world::<D3>(
            ContactModel::linear(k, k, 0.5).with_dashpot(Dashpot::pfc(0.3, 0.3, 1)),
            DT,
        );
        w.gravity = DVec3::new(0.0, 0.0, -G);
        let mut wall = Wall::mesh("belt", floor_mesh(), 0);
        wall.set_motion(motion);
        w.walls.push(wall);
        w.balls.add(DVec3::new(0.5, 0.3, R - m * G / k), R, RHO, 0);
        for a in 0..3 {
            w.balls.fix_rotation(0, a, true);
        }
        w.skin = 0.02;
        w
    };
    let u = DVec3::new(0.5, 0.0, 0.0);
    let mut w = setup(WallMotion {
        velocity: Velocity::Constant(u),
        ..Default::default()
    });
    w.cycle(5000).unwrap();
    println!("constant belt: block velocity {:?}", w.balls.vel[0]);
    assert!((w.balls.vel[0] - u).length() < 1e-6 * u.length());

    let times = vec![0.0, 0.2, 0.4, 0.6];
    let values = vec![
        DVec3::ZERO,
        DVec3::new(0.5, 0.0, 0.0),
        DVec3::new(0.5, 0.3, 0.0),
        DVec3::ZERO,
    ];
    let hist = Velocity::<D3>::History {
        times: times.clone(),
        values: values.clone(),
    };
    let mut w = setup(WallMotion {
        velocity: hist.clone(),
        ..Default::default()
    });
    let x0 = w.balls.pos[0];
    for t_check in [0.1, 0.3, 0.5, 0.8] {
        while w.time < t_check - 1e-9 {
            w.step().unwrap();
        }
        let vw = hist.at(w.time);
        println!(
            "history belt t {:.3}: block {:?}, wall {:?}",
            w.time, w.balls.vel[0], vw
        );
        assert!(
            (w.balls.vel[0] - vw).length() < 1e-4,
            "t {}: block {:?} vs wall {vw:?}",
            w.time,
            w.balls.vel[0]
        );
    }
    let moved = w.balls.pos[0] - x0;
    println!(
        "history belt: block moved {moved:?}, wall moved {:?}",
        w.walls[0].displacement
    );
    assert!((moved - w.walls[0].displacement).length() < 1e-5);
}

/// A spinning wall (WallMotion spin about a centre that also translates): its facets are
/// where the rigid motion puts them, its surface velocity is ω × (x − c) + u, and a block
/// resting on a turntable co-moves with it.
/// * Geometry: after 1 s, `to_world` of every mesh vertex equals c0 + u t + R(ω t)(v − c0)
///   to 1e-9 m (the quaternion is advanced step by step, so round-off accumulates slowly),
///   and `to_local(to_world(v)) = v`.
/// * Kinematics: a block at r = 0.5 m on a turntable spinning at ω = 1 rad/s about z
///   (centripetal ω² r = 0.5 m/s² < μ g) sticks after a short slip; then its velocity is
///   ω × (x − c) to 1e-4 relative and its position in the wall's frame stays fixed to 1e-5 m
///   over the last 0.5 s (the elastic deflection is m ω² r/k_s = 5e-7 m).
#[test]
fn rotating_wall_moves_facets_consistently() {
    let m = mass::<D3>();
    let k = m * 1e6;
    let omega = DVec3::new(0.0, 0.0, 1.0);
    // Geometry with translation + spin about a tilted axis.
    {
        let mut w = world::<D3>(ContactModel::linear(k, k, 0.5), DT);
        let c0 = DVec3::new(0.3, -0.2, 0.1);
        let u = DVec3::new(0.1, 0.05, 0.0);
        let spin = DVec3::new(0.2, -0.4, 1.0);
        let mut wall = Wall::mesh("turntable", floor_mesh(), 0);
        wall.set_motion(WallMotion {
            velocity: Velocity::Constant(u),
            spin,
            center: c0,
        });
        w.walls.push(wall);
        w.balls.add(DVec3::new(0.0, 0.0, 5.0), R, RHO, 0); // a bystander, far away
        w.cycle(10_000).unwrap();
        let t = w.time;
        let q = DQuat::from_axis_angle(spin.normalize(), spin.length() * t);
        let wall = &w.walls[0];
        let talus_core::walls::WallShape::Mesh(mesh) = &wall.shape else {
            unreachable!()
        };
        let mut worst: f64 = 0.0;
        for v in &mesh.vertices {
            let want = c0 + u * t + q * (*v - c0);
            worst = worst.max((wall.to_world(*v) - want).length());
            assert!((wall.to_local(wall.to_world(*v)) - *v).length() < 1e-12);
        }
        println!("rotating wall after {t:.4} s: worst vertex error {worst:.2e} m");
        assert!(worst < 1e-9);
        let p = DVec3::new(1.0, 0.5, 0.2);
        let want = u + spin.cross(p - (c0 + u * t));
        assert!((wall.velocity_at(p) - want).length() < 1e-9, "velocity_at");
    }
    // A block on a turntable.
    let mut w = world::<D3>(
        ContactModel::linear(k, k, 0.5).with_dashpot(Dashpot::pfc(0.3, 0.3, 1)),
        DT,
    );
    w.gravity = DVec3::new(0.0, 0.0, -G);
    let mut wall = Wall::mesh(
        "turntable",
        grid_mesh(DVec3::ZERO, DVec3::X, DVec3::Y, -1.2, -1.2, 30, 30, 0.08),
        0,
    );
    wall.set_motion(WallMotion {
        spin: omega,
        ..Default::default()
    });
    w.walls.push(wall);
    w.balls.add(DVec3::new(0.5, 0.0, R - m * G / k), R, RHO, 0);
    for a in 0..3 {
        w.balls.fix_rotation(0, a, true);
    }
    w.skin = 0.02;
    w.cycle(10_000).unwrap();
    let local0 = w.walls[0].to_local(w.balls.pos[0]);
    w.cycle(5_000).unwrap();
    let x = w.balls.pos[0];
    let want = omega.cross(x);
    let local1 = w.walls[0].to_local(x);
    println!(
        "turntable: block v {:?}, ω×x {:?}, drift in wall frame {:.2e} m",
        w.balls.vel[0],
        want,
        (local1 - local0).length()
    );
    assert!((w.balls.vel[0] - want).length() < 1e-4 * want.length());
    assert!((local1 - local0).length() < 1e-5);
}

/// Terrain meshes of 10^6 facets are normal: a 1000 × 500-quad surface (10^6 triangles) with
/// gentle relief carries a handful of balls, placed on facet interiors and on shared edges.
/// Each comes to rest with the wall forces summing to its weight (to 1e-4: the static state
/// settles under strong damping, while a double-counted or missing contact is off by 100 %); a ball on a concave crease touches the two faces, one on a
/// face or convex edge touches once.
#[test]
fn million_facet_terrain() {
    let (nx, ny, h) = (1000usize, 500usize, 1.0);
    let z = |x: f64, y: f64| 0.02 * (x * 0.05).sin() * (y * 0.07).cos();
    let mut v = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (i as f64 * h, j as f64 * h);
            v.push(DVec3::new(x, y, z(x, y)));
        }
    }
    let mut f = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let a = (j * (nx + 1) + i) as u32;
            let b = a + 1;
            let c = a + (nx + 1) as u32;
            f.push([a, b, c + 1]);
            f.push([a, c + 1, c]);
        }
    }
    assert_eq!(f.len(), 1_000_000);
    let model = ContactModel::linear(1e7, 1e7, 0.9).with_dashpot(Dashpot::pfc(0.7, 0.7, 0));
    let mut w = World::<D3>::new(ContactTable::uniform(1, model));
    w.timestep = Timestep::Fixed(2e-4);
    w.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.walls
        .push(Wall::mesh("terrain", FacetMesh::new(v, f).unwrap(), 0));
    let r = 0.4;
    for (x, y) in [(10.3, 20.7), (500.5, 250.5), (999.1, 10.2), (321.0, 479.6)] {
        w.balls
            .add(DVec3::new(x, y, z(x, y) + r - 1e-4), r, 2500.0, 0);
    }
    w.set_local_damping(0.7);
    // Spheres would roll down the gentle slopes; fix their rotation so they come to rest.
    for b in 0..w.balls.len() {
        for k in 0..3 {
            w.balls.fix_rotation(b, k, true);
        }
    }
    w.cycle(3000).unwrap();
    for b in 0..w.balls.len() {
        let s = w.wall_contacts().start[b] as usize;
        let e = w.wall_contacts().start[b + 1] as usize;
        let active: Vec<_> = w.wall_contacts().entries[s..e]
            .iter()
            .filter(|c| c.hist.is_active())
            .collect();
        assert!(
            (1..=2).contains(&active.len()),
            "ball {b}: {} contacts",
            active.len()
        );
        let mg = w.balls.mass[b] * 9.81;
        let total: DVec3 = active.iter().map(|c| c.force).sum();
        assert!(
            (total - DVec3::new(0.0, 0.0, -mg)).length() < 1e-4 * mg,
            "ball {b}: {total:?} vs {mg}"
        );
    }
}
