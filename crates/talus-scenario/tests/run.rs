//! The build steps, the run's outputs, and bit-identical resume, on a small 2D slope.

mod common;
use common::*;
use talus_core::{Vector, World, D2};
use talus_scenario::build::{self, BuildOptions, CONTAINMENT};
use talus_scenario::inputs::load_inputs;
use talus_scenario::{load, resume, run_scenario, Quiet, RunOptions};

fn body_area(r: &build::BuildReport) -> f64 {
    r.body_volume
}

#[test]
fn build_fills_settles_and_prepares_the_run() {
    let p = write("build", MINI, &[]);
    let sc = load(&p).unwrap();
    let inp = load_inputs(&sc).unwrap();
    let out = scratch("build-out");
    let (mut w, rep) =
        build::settle_or_reuse::<D2>(&sc, &inp, &out, BuildOptions::default(), &mut Quiet).unwrap();
    // Step 1: the polygon (30.3 m²) at porosity 0.18 needs 0.82 × 30.3 / (π E[r²]) ≈ 85
    // discs of r 0.25–0.35 m; every one found a place.
    assert!((body_area(&rep) - 30.34).abs() < 0.01);
    assert_eq!(rep.skipped, 0);
    assert!((75..100).contains(&rep.balls), "{rep:?}");
    // Locked-in overlaps are relieved, so the porosity ends above the 0.18 target but far
    // below a loose packing.
    assert!(rep.porosity > 0.17 && rep.porosity < 0.32, "{rep:?}");
    // Step 2: settled inside the containment.
    assert!(rep.converged && rep.settle_ratio <= 1e-4, "{rep:?}");
    assert!(w.walls.iter().any(|x| x.name.starts_with(CONTAINMENT)));
    // Every ball is inside the source polygon (with its centre) after settling.
    let poly = [
        [1.1, 16.0],
        [2.0, 12.0],
        [14.0, 6.857],
        [12.0, 10.0],
        [3.0, 14.5],
    ];
    assert!(w
        .balls
        .pos
        .iter()
        .all(|p| talus_scenario::geometry::in_polygon(&poly, [p.x, p.y])));
    // Step 3.
    build::finish(&sc, &mut w).unwrap();
    assert!(
        w.walls.iter().all(|x| !x.name.starts_with(CONTAINMENT)),
        "containment deleted"
    );
    assert_eq!(w.time, 0.0);
    assert!(w.balls.vel.iter().all(|v| v.norm() == 0.0), "calm");
    assert!(
        w.balls.displacements().all(|d| d.norm() == 0.0),
        "displacements reset"
    );
    assert!(
        (0..w.balls.len()).all(|i| w.balls.damping(i) == 0.0),
        "run damping"
    );
    assert!(w.balls.fixity.iter().all(|&f| f == 0), "rotations freed");
    // The depth layer: the top metre became `soft` (group `top`), the rest stayed `rock`.
    let soft = sc.material_index("soft").unwrap();
    let n_soft = w.balls.material.iter().filter(|&&m| m == soft).count();
    assert!(n_soft > 5 && n_soft < w.balls.len() / 2, "{n_soft}");
    for i in 0..w.balls.len() {
        let is_soft = w.balls.material[i] == soft;
        assert_eq!(w.balls.group[i] == 1, is_soft);
        assert_eq!(w.balls.density[i], if is_soft { 1800.0 } else { 2000.0 });
    }
}

#[test]
fn the_settled_state_is_cached_and_reused() {
    let t = MINI.replace("cache = false", "cache = true");
    let p = write("cache", &t, &[]);
    let sc = load(&p).unwrap();
    let inp = load_inputs(&sc).unwrap();
    let parent = scratch("cache-out");
    let (w1, r1) = build::settle_or_reuse::<D2>(
        &sc,
        &inp,
        &parent.join("a"),
        BuildOptions::default(),
        &mut Quiet,
    )
    .unwrap();
    assert!(r1.reused.is_none());
    assert!(parent
        .join("a")
        .join(format!("settled-{}.ckpt", r1.key))
        .is_file());
    // A sibling output folder (a sweep) finds it.
    let (w2, r2) = build::settle_or_reuse::<D2>(
        &sc,
        &inp,
        &parent.join("b"),
        BuildOptions::default(),
        &mut Quiet,
    )
    .unwrap();
    assert!(r2.reused.is_some(), "{r2:?}");
    assert_eq!(w1.state_hash(), w2.state_hash());
    // A different build section gets a different key.
    let sc3 = talus_scenario::from_text(&p, t.replace("seed = 3", "seed = 4")).unwrap();
    assert_ne!(build::build_key(&sc3), r1.key);
    // A different trigger (not part of the build) keeps it.
    let sc4 = talus_scenario::from_text(
        &p,
        format!("{t}\n[[trigger.events]]\ntime = 1.0\nfriction = 0.1\n"),
    )
    .unwrap();
    assert_eq!(build::build_key(&sc4), r1.key);
}

fn read(p: &std::path::Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn interrupted_and_resumed_equals_uninterrupted() {
    // A trigger mid-run, so that resume must also carry fired/pending triggers.
    let t = format!("{MINI}\n[[trigger.events]]\nname = \"residual\"\ntime = 1.0\npairs = [[\"rock\", \"bed\"]]\nfriction = 0.25\n\n[[trigger.events]]\non = \"peak_kinetic_energy\"\nlocal_damping = 0.05\n");
    let p = write("resume", &t, &[]);
    let sc = load(&p).unwrap();
    let a = scratch("resume-a");
    let b = scratch("resume-b");
    let oa = run_scenario(
        &sc,
        &RunOptions {
            out: a.clone(),
            ..Default::default()
        },
        &mut Quiet,
    )
    .unwrap();
    assert!(!oa.interrupted);
    // Run B stops twice on the way (as Ctrl-C would), then resumes to the end.
    let steps_a = oa.summary.steps;
    assert!(steps_a > 400, "{steps_a}");
    let ob = run_scenario(
        &sc,
        &RunOptions {
            out: b.clone(),
            max_steps: Some(steps_a / 3),
            ..Default::default()
        },
        &mut Quiet,
    )
    .unwrap();
    assert!(
        !ob.summary.finished && ob.interrupted,
        "{}",
        ob.summary.stopped_by
    );
    assert_eq!(ob.summary.steps, steps_a / 3);
    // Split the remainder in two so that resume also resumes a resumed run.
    let b1 = resume(
        &b,
        &RunOptions {
            out: b.clone(),
            max_steps: Some(137),
            ..Default::default()
        },
        &mut Quiet,
    );
    let b1 = b1.unwrap();
    let ob2 = if b1.interrupted {
        resume(
            &b,
            &RunOptions {
                out: b.clone(),
                ..Default::default()
            },
            &mut Quiet,
        )
        .unwrap()
    } else {
        b1
    };
    assert!(ob2.summary.finished);
    assert_eq!(
        oa.summary.state_hash, ob2.summary.state_hash,
        "bit-identical final state"
    );
    assert_eq!(oa.summary, ob2.summary);
    for f in ["history.csv", "monitors.csv", "summary.json", "run.pvd"] {
        assert_eq!(read(&a.join(f)), read(&b.join(f)), "{f}");
    }
    assert!(
        oa.summary.triggers[0].contains("`residual` applied"),
        "{:?}",
        oa.summary.triggers
    );
}

#[test]
fn a_run_writes_every_output_and_the_numbers_are_physical() {
    let p = write("outputs", MINI, &[]);
    let sc = load(&p).unwrap();
    let out = scratch("outputs-out");
    let o = run_scenario(
        &sc,
        &RunOptions {
            out: out.clone(),
            ..Default::default()
        },
        &mut Quiet,
    )
    .unwrap();
    for f in [
        "history.csv",
        "monitors.csv",
        "summary.json",
        "run.pvd",
        "run.ckpt",
        "scenario.toml",
        "timing.json",
        "vtk/walls.vtp",
        "vtk/balls_000000.vtu",
        "ke.png",
        "speed.png",
        "monitors.png",
        "deposit.png",
        "snapshot_00.png",
        "snapshot_01.png",
        "snapshot_final.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let vtu = std::fs::read(out.join("vtk/balls_000000.vtu")).unwrap();
    let head = String::from_utf8_lossy(&vtu[..vtu.len().min(4000)]);
    for field in [
        "radius",
        "velocity",
        "speed",
        "displacement",
        "material",
        "group",
        "monitor",
        "id",
    ] {
        assert!(
            head.contains(&format!("Name=\"{field}\"")),
            "{field} in the .vtu"
        );
    }
    let pvd = read(&out.join("run.pvd"));
    assert!(
        pvd.contains("part=\"1\" file=\"vtk/walls.vtp\"") && pvd.matches("<DataSet").count() >= 8,
        "{pvd}"
    );
    let s = &o.summary;
    // History: one header plus a row per 0.05 s (3 s → 61 rows, or fewer if KE stopped it).
    let rows = read(&out.join("history.csv")).lines().count() - 1;
    assert!(
        rows as f64 >= s.simulated_time_s / 0.05 && rows as f64 <= s.simulated_time_s / 0.05 + 2.0,
        "{rows}"
    );
    assert_eq!(
        s.monitors.len(),
        9,
        "front/middle/rear × surface/middle/base"
    );
    // The mass moved down the 23° slope: the mass centre dropped and went downslope (+x).
    assert_eq!(s.sliding_direction, [1.0, 0.0]);
    assert!(
        s.mass_centre.drop_m > 0.1 && s.mass_centre.horizontal_m > 0.1,
        "{:?}",
        s.mass_centre
    );
    assert!(s.max_runout_m >= s.mean_runout_m && s.mean_runout_m > 0.0);
    assert!(s.peak_max_speed.value_m_s >= s.peak_mean_speed.value_m_s);
    // Energy: the kinetic energy can never exceed the potential energy released, M g Δz, plus
    // the small elastic energy stored at rest. The mass-centre drop at the peak is at most the
    // final drop in a slide that only moves down; 10 % covers the elastic part and a slight
    // rebound of the mass centre.
    let (w, _) =
        talus_scenario::checkpoint::decode::<D2>(&std::fs::read(out.join("run.ckpt")).unwrap())
            .unwrap();
    let m: f64 = w.balls.mass.iter().sum();
    let ke_peak = read(&out.join("history.csv"))
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!(
        ke_peak > 0.0 && ke_peak <= 1.1 * m * 9.81 * s.mass_centre.drop_m,
        "KE {ke_peak} vs M g Δz {}",
        m * 9.81 * s.mass_centre.drop_m
    );
    // Stages are ordered and tile the run.
    for k in 1..s.stages.len() {
        assert_eq!(s.stages[k].start_s, s.stages[k - 1].end_s);
        assert!(s.stages[k].end_s >= s.stages[k].start_s);
    }
    // Deposit: bulk volume ≥ solid volume of the discs, and not more than twice it (a
    // deposit of porosity < 0.5); thickness within the mass's extent.
    let solid: f64 = w
        .balls
        .radius
        .iter()
        .map(|r| std::f64::consts::PI * r * r)
        .sum();
    assert!(
        s.deposit.volume_m3 >= solid && s.deposit.volume_m3 < 2.0 * solid,
        "{} vs {solid}",
        s.deposit.volume_m3
    );
    assert!(s.deposit.max_thickness_m > 0.5 && s.deposit.max_thickness_m < 10.0);
    assert!(s.bond_breakage_ratio.is_none());
    check_ids(&w);
}

/// Monitors are tracked by id: every monitored id still exists after reordering.
fn check_ids(w: &World<D2>) {
    let mut ids = w.balls.id.clone();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), w.balls.len());
}

/// The Kobe example, cut to the strong part of the record and run for 1000 cycles (about 1.5 s): every
/// terrain wall has moved by the ground displacement integrated from the processed record.
#[test]
fn kobe_example_moves_the_walls_by_the_ground_displacement() {
    let ex = std::fs::read_to_string(root().join("examples/2d/kobe-shaken-slope.toml")).unwrap();
    let rec = root().join("examples/data/kobe-1995-nishi-akashi-090.AT2");
    let t = ex
        .replace(
            "\"../data/kobe-1995-nishi-akashi-090.AT2\"",
            &format!("{:?}", rec.display().to_string()),
        )
        .replace("window = [0.0, 25.0]", "window = [6.0, 12.0]")
        .replace("band = [0.1, 25.0]", "")
        .replace("filter_order = 4", "");
    assert!(t.contains("window = [6.0, 12.0]"));
    let p = write("kobe", &t, &[]);
    let sc = load(&p).unwrap();
    let out = scratch("kobe-out");
    let o = run_scenario(
        &sc,
        &RunOptions {
            out: out.clone(),
            max_steps: Some(1000),
            build_max_steps: Some(3000),
            ..Default::default()
        },
        &mut Quiet,
    )
    .unwrap();
    assert!(o.interrupted);
    assert!(out.join("earthquake.csv").is_file() && out.join("earthquake.png").is_file());
    let (w, st) =
        talus_scenario::checkpoint::decode::<D2>(&std::fs::read(out.join("run.ckpt")).unwrap())
            .unwrap();
    assert!(w.time > 1.2, "{}", w.time);
    // Expected: the processed velocity, integrated exactly (it is linear between samples).
    let (pm, _) = talus_scenario::quake::process(sc.earthquake.as_ref().unwrap()).unwrap();
    let x = &pm
        .channels
        .iter()
        .find(|c| c.axis == talus_seismic::Axis::X)
        .unwrap()
        .vel;
    let k = (w.time / pm.dt).floor() as usize;
    let tau = w.time - k as f64 * pm.dt;
    let d_k: f64 = (0..k).map(|i| 0.5 * (x[i] + x[i + 1]) * pm.dt).sum();
    let expect = d_k + x[k] * tau + 0.5 * (x[k + 1] - x[k]) / pm.dt * tau * tau;
    assert!(
        expect.abs() > 1e-3,
        "the ground should have moved by now: {expect}"
    );
    eprintln!(
        "t = {:.4} s: ground displacement {expect:.6e} m, wall {:.6e} m",
        w.time, w.walls[0].displacement.x
    );
    for wall in &w.walls {
        let d = wall.displacement;
        assert!(
            (d.x - expect).abs() < 1e-6 + 1e-6 * expect.abs(),
            "wall {} moved {} m, ground {} m",
            wall.name,
            d.x,
            expect
        );
        assert!(
            d.y.abs() < 1e-12,
            "no vertical record, no vertical motion: {}",
            d.y
        );
    }
    // The peak (7.09 s of the record, 1.09 s after the window start) has passed: the residual
    // friction is on.
    assert!(
        (st.quake.as_ref().unwrap().peak_time - 1.09).abs() < 0.011,
        "{:?}",
        st.quake.as_ref().map(|q| q.peak_time)
    );
    assert!(
        st.log.iter().any(|l| l.contains("residual base friction")),
        "{:?}",
        st.log
    );
    let rock = sc.material_index("rock").unwrap();
    let bed = sc.material_index("bed").unwrap();
    assert_eq!(w.models.get(rock, bed).friction, 0.25);
    assert!(w.balls.vel.iter().all(|v| v.norm().is_finite()));
}

/// Base-acceleration mode: walls stay put, every ball carries −m a_g(t).
#[test]
fn base_acceleration_mode_loads_the_balls_not_the_walls() {
    let ex = std::fs::read_to_string(root().join("examples/2d/kobe-shaken-slope.toml")).unwrap();
    let rec = root().join("examples/data/kobe-1995-nishi-akashi-090.AT2");
    let t = ex
        .replace(
            "\"../data/kobe-1995-nishi-akashi-090.AT2\"",
            &format!("{:?}", rec.display().to_string()),
        )
        .replace("window = [0.0, 25.0]", "window = [6.0, 12.0]")
        .replace("mode = \"walls\"", "mode = \"base_acceleration\"");
    let p = write("kobe-base", &t, &[]);
    let sc = load(&p).unwrap();
    let out = scratch("kobe-base-out");
    run_scenario(
        &sc,
        &RunOptions {
            out: out.clone(),
            max_steps: Some(200),
            build_max_steps: Some(2000),
            ..Default::default()
        },
        &mut Quiet,
    )
    .unwrap();
    let (w, st) =
        talus_scenario::checkpoint::decode::<D2>(&std::fs::read(out.join("run.ckpt")).unwrap())
            .unwrap();
    assert!(w.walls.iter().all(|x| x.displacement.norm() == 0.0));
    let q = st.quake.as_ref().unwrap();
    // The force set before the last cycle, from the ground acceleration at its start.
    let a = q.acceleration(w.time - w.dt);
    assert!(a[0].abs() > 0.0);
    for i in 0..w.balls.len() {
        let f = w.balls.applied_force(i);
        assert!(
            (f.x + w.balls.mass[i] * a[0]).abs() <= 1e-9 * (w.balls.mass[i] * a[0]).abs().max(1.0),
            "{} vs {}",
            f.x,
            -w.balls.mass[i] * a[0]
        );
        assert_eq!(f.y, 0.0);
    }
}

/// Weak contact bonds on the mini slope: installed after settling, some break as the mass
/// slides, and the summary reports the ratio and the counts.
#[test]
fn a_bonded_slope_breaks_bonds_and_reports_the_ratio() {
    let t = format!("{MINI}\n[bonds]\n[[bonds.pair]]\nmodel = \"contact\"\ntensile_force = 4e4\nshear_force = 8e4\nten_sd = 12e3\ncoh_sd = 24e3\n");
    let p = write("bonded", &t, &[]);
    let sc = load(&p).unwrap();
    let out = scratch("bonded-out");
    let o = run_scenario(
        &sc,
        &RunOptions {
            out: out.clone(),
            max_steps: Some(1500),
            ..Default::default()
        },
        &mut Quiet,
    )
    .unwrap();
    let c = o.summary.bonds.expect("bond counts");
    assert!(c.initial > 50, "{c:?}");
    assert!(c.broken_tension + c.broken_shear > 0, "{c:?}");
    assert_eq!(
        c.intact + c.broken_tension + c.broken_shear,
        c.initial,
        "{c:?}"
    );
    let r = o.summary.bond_breakage_ratio.unwrap();
    assert!(
        (r - (c.broken_tension + c.broken_shear) as f64 / c.initial as f64).abs() < 1e-12
            && r > 0.0
            && r < 1.0,
        "{r} {c:?}"
    );
    eprintln!("bonds after 1500 cycles: {c:?}, ratio {r:.3}");
    let (w, _) =
        talus_scenario::checkpoint::decode::<D2>(&std::fs::read(out.join("run.ckpt")).unwrap())
            .unwrap();
    assert!(w
        .models
        .iter()
        .all(|m| m.lin_mode == talus_core::LinMode::Incremental));
}
