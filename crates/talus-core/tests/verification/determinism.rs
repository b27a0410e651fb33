//! Determinism: the same scene gives bit-identical states with 1 and 2 threads, and matches a
//! committed hash (a change to it is a change of results: review it like a golden file).
//! Regenerate with `TALUS_BLESS=1 cargo test -p talus-core --test verification determinism -- --nocapture`.

use talus_core::*;

/// Golden hash of `scene()` after `STEPS` cycles (x86-64, IEEE f64, no FMA contraction).
const GOLDEN: u64 = 0xc7ca81e8c04be06e;
const STEPS: u64 = 5000;

fn lcg(s: &mut u64) -> f64 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*s >> 11) as f64 / (1u64 << 53) as f64
}

/// 600 polydisperse spheres dropped into a box of planes with a triangulated, tilted floor:
/// friction, dashpots, rolling resistance and local damping all active; balls reordered
/// along the Morton curve every third rebuild.
fn scene() -> World<D3> {
    let model = ContactModel::linear_deformability(1.0e7, 2.0, 0.5)
        .with_dashpot(Dashpot::pfc(0.2, 0.1, 3))
        .with_rolling(0.1);
    let mut w = World::<D3>::new(ContactTable::uniform(1, model));
    w.timestep = Timestep::Auto { safety: 0.5 };
    w.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.skin = 0.002;
    w.reorder_interval = 3;
    let mut s = 42u64;
    for k in 0..600 {
        let (ix, iy, iz) = (k % 6, (k / 6) % 6, k / 36);
        let p = DVec3::new(
            0.02 * ix as f64 - 0.05,
            0.02 * iy as f64 - 0.05,
            0.02 + 0.02 * iz as f64,
        );
        let r = 0.006 + 0.003 * lcg(&mut s);
        let i = w.balls.add(p, r, 2600.0, 0) as usize;
        w.balls.vel[i] = DVec3::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, -1.5 - lcg(&mut s));
    }
    w.set_local_damping(0.1);
    for (name, p, n) in [
        ("x-", DVec3::new(-0.065, 0.0, 0.0), DVec3::X),
        ("x+", DVec3::new(0.065, 0.0, 0.0), -DVec3::X),
        ("y-", DVec3::new(0.0, -0.065, 0.0), DVec3::Y),
        ("y+", DVec3::new(0.0, 0.065, 0.0), -DVec3::Y),
    ] {
        w.walls.push(Wall::plane(name, p, n, 0));
    }
    // A tilted floor of 2 × 8 × 8 triangles.
    let mut v = vec![];
    let mut f = vec![];
    let m = 8;
    for j in 0..=m {
        for i in 0..=m {
            let x = -0.08 + 0.16 * i as f64 / m as f64;
            let y = -0.08 + 0.16 * j as f64 / m as f64;
            v.push(DVec3::new(x, y, 0.1 * x));
        }
    }
    for j in 0..m {
        for i in 0..m {
            let a = (j * (m + 1) + i) as u32;
            let b = a + 1;
            let c = a + (m + 1) as u32;
            f.push([a, b, c + 1]);
            f.push([a, c + 1, c]);
        }
    }
    w.walls
        .push(Wall::mesh("floor", FacetMesh::new(v, f).unwrap(), 0));
    w
}

fn run(threads: usize) -> (u64, u64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut w = scene();
        w.cycle(STEPS).unwrap();
        (
            w.state_hash(),
            w.ball_contacts()
                .hist
                .iter()
                .filter(|h| h.is_active())
                .count() as u64,
        )
    })
}

#[test]
fn one_and_two_threads_are_bit_identical_and_match_golden() {
    let (h1, c1) = run(1);
    let (h2, c2) = run(2);
    assert!(
        c1 > 500,
        "the scene must have many contacts to mean anything: {c1}"
    );
    // Three force blocks of 200 balls: the gather sums shares from earlier blocks too.
    assert_eq!(talus_core::detect::force_block(600), 200);
    assert_eq!(c1, c2);
    assert_eq!(h1, h2, "state differs between 1 and 2 threads");
    if std::env::var("TALUS_BLESS").is_ok() {
        println!("GOLDEN = {h1:#018x}");
        return;
    }
    assert_eq!(h1, GOLDEN, "state hash changed: results differ from the committed ones (TALUS_BLESS=1 to regenerate after review)");
}

#[test]
fn checkpoint_resume_is_bit_identical() {
    let mut a = scene();
    a.cycle(1500).unwrap();
    let bytes = a.to_checkpoint();
    a.cycle(1500).unwrap();
    let mut b = World::<D3>::from_checkpoint(&bytes).unwrap();
    b.cycle(1500).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    assert_eq!(a.time.to_bits(), b.time.to_bits());
    assert!(World::<D2>::from_checkpoint(&bytes)
        .err()
        .unwrap()
        .contains("3D"));
    assert!(World::<D3>::from_checkpoint(b"garbage").is_err());
}

/// A column of n spheres, 10 × 10 wide (2600: three force blocks, so pairs cross block
/// boundaries), collapsing on a floor with linear springs, Coulomb friction and dashpots: the
/// case the specialised linear law serves.
fn column_of(n: usize) -> World<D3> {
    let model = ContactModel::linear(2.0e5, 1.0e5, 0.5).with_dashpot(Dashpot::pfc(0.3, 0.1, 0));
    let mut w = World::<D3>::new(ContactTable::uniform(1, model));
    w.timestep = Timestep::Auto { safety: 0.5 };
    w.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.skin = 0.002;
    w.reorder_interval = 2;
    let mut s = 7u64;
    for k in 0..n {
        let (ix, iy, iz) = (k % 10, (k / 10) % 10, k / 100);
        let p = DVec3::new(0.01 * ix as f64, 0.01 * iy as f64, 0.005 + 0.01 * iz as f64);
        // Nearly touching neighbours with small random velocities: the column settles
        // through many impacts.
        let i = w.balls.add(p, 0.0049 + 0.0001 * lcg(&mut s), 2500.0, 0) as usize;
        w.balls.vel[i] = DVec3::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, -lcg(&mut s)) * 0.2;
    }
    w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
    w
}

fn run_linear(threads: usize, composed: bool) -> (u64, usize) {
    run_column(2600, 1500, threads, composed)
}

/// State hash and touching pairs of an n-ball column after `steps` cycles.
fn run_column(n: usize, steps: u64, threads: usize, composed: bool) -> (u64, usize) {
    run_column_with(n, steps, threads, composed, false)
}

/// As [`run_column`]; `team`: the chain's force passes are served by a spinning team.
fn run_column_with(
    n: usize,
    steps: u64,
    threads: usize,
    composed: bool,
    team: bool,
) -> (u64, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut w = column_of(n);
        w.composed_law_only = composed;
        w.set_spinning_team(team);
        w.cycle(steps).unwrap();
        assert!(
            w.ball_contacts().cross_block_pairs() > 100,
            "pairs must cross force blocks to test the gather: {} of {}",
            w.ball_contacts().cross_block_pairs(),
            w.ball_contacts().len()
        );
        let touching = w
            .ball_contacts()
            .hist
            .iter()
            .filter(|h| h.is_active())
            .count();
        (w.state_hash(), touching)
    })
}

/// The specialised linear law gives the composed law's bits, and the block-wise pair pass
/// (pairs crossing block boundaries included) gives the same bits with 1 and 2 threads.
#[test]
fn specialised_linear_law_and_threads_are_bit_identical() {
    let (a, ca) = run_linear(1, false);
    let (b, _) = run_linear(2, false);
    let (c, _) = run_linear(1, true);
    let (d, _) = run_linear(2, true);
    assert!(
        ca > 400,
        "the column must be in contact to mean anything: {ca}"
    );
    assert_eq!(a, b, "specialised law: 1 and 2 threads differ");
    assert_eq!(a, c, "specialised and composed laws differ");
    assert_eq!(c, d, "composed law: 1 and 2 threads differ");
    // A spinning team shares the passes as the rayon tasks do (list rebuilds, whose
    // parallel parts its helpers take up, included), on two and three threads.
    for threads in [2, 3] {
        for composed in [false, true] {
            let (t, _) = run_column_with(2600, 1500, threads, composed, true);
            assert_eq!(t, a, "{threads} threads with a team (composed: {composed})");
        }
    }
}

/// Rolling resistance in the kernel (`rrlinear`, the moment in the pair's cold record) gives
/// the composed law's bits: the state, every pair's flags (rolling slip included) and
/// rolling moment, with 1 and 2 threads. The column settles through many rolling contacts,
/// some of which slip.
#[test]
fn rolling_resistance_in_the_kernel_gives_the_composed_laws_bits() {
    let run = |threads: usize, composed: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut w = column_of(2600);
            let model = ContactModel::linear(2.0e5, 1.0e5, 0.5)
                .with_dashpot(Dashpot::pfc(0.3, 0.1, 0))
                .with_rolling(0.05);
            w.models = ContactTable::uniform(1, model);
            w.composed_law_only = composed;
            w.cycle(1500).unwrap();
            let c = w.ball_contacts();
            let flags: Vec<u8> = c.hist.iter().map(|h| h.flags).collect();
            let moments: Vec<[u64; 3]> = (0..c.len())
                .map(|k| c.extra_at(k).mr.to_array().map(f64::to_bits))
                .collect();
            (w.state_hash(), flags, moments)
        })
    };
    let a = run(1, false);
    let slipping = (a.1.iter())
        .filter(|f| **f & talus_core::contact::law::ROLL_SLIP != 0)
        .count();
    let turning = a.2.iter().filter(|m| m.iter().any(|&x| x != 0)).count();
    assert!(
        slipping > 5 && turning > 200,
        "the column must roll, and some contacts slip in rolling: {slipping} slipping, {turning} with a moment"
    );
    let c = run(1, true);
    assert!(a.0 == c.0, "kernel and composed law: states differ");
    assert!(a.1 == c.1, "kernel and composed law: flags differ");
    assert!(
        a.2 == c.2,
        "kernel and composed law: rolling moments differ"
    );
    let b = run(2, false);
    assert!(
        a == b,
        "kernel with rolling resistance: 1 and 2 threads differ"
    );
}

/// The kernel for discs gives the composed law's bits, and 1 and 2 threads agree: a 2D
/// column of 2600 discs, 40 wide (four force blocks, so pairs cross block boundaries),
/// collapsing between side walls on a floor with linear springs, Coulomb friction and
/// dashpots by ratio, without and with rolling resistance; the state hash, every pair's
/// flags (sliding and rolling slip included) and rolling moments compared.
#[test]
fn kernel_for_discs_gives_the_composed_laws_bits() {
    use contact::law::{ACTIVE, ROLL_SLIP, SLIDING};
    let run = |threads: usize, composed: bool, rolling: f64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut model =
                ContactModel::linear(2.0e6, 1.0e6, 0.5).with_dashpot(Dashpot::pfc(0.3, 0.1, 0));
            if rolling > 0.0 {
                model = model.with_rolling(rolling);
            }
            let mut w = World::<D2>::new(ContactTable::uniform(1, model));
            w.timestep = Timestep::Auto { safety: 0.5 };
            w.gravity = DVec2::new(0.0, -9.81);
            w.skin = 0.002;
            w.reorder_interval = 2;
            let mut s = 9u64;
            for k in 0..2600 {
                let (ix, iy) = (k % 40, k / 40);
                let p = DVec2::new(0.01 * ix as f64, 0.005 + 0.01 * iy as f64);
                let i = w.balls.add(p, 0.0049 + 0.0001 * lcg(&mut s), 2500.0, 0) as usize;
                w.balls.vel[i] = DVec2::new(lcg(&mut s) - 0.5, -lcg(&mut s)) * 0.2;
                w.balls.spin[i] = 10.0 * (lcg(&mut s) - 0.5);
            }
            w.walls.push(Wall::plane("floor", DVec2::ZERO, DVec2::Y, 0));
            w.walls
                .push(Wall::plane("left", DVec2::new(-0.006, 0.0), DVec2::X, 0));
            w.walls
                .push(Wall::plane("right", DVec2::new(0.396, 0.0), -DVec2::X, 0));
            w.composed_law_only = composed;
            w.cycle(1500).unwrap();
            let c = w.ball_contacts();
            assert!(
                c.cross_block_pairs() > 100,
                "pairs must cross force blocks: {}",
                c.cross_block_pairs()
            );
            let flags: Vec<u8> = c.hist.iter().map(|h| h.flags).collect();
            let moments: Vec<u64> = if rolling > 0.0 {
                (0..c.len()).map(|k| c.extra_at(k).mr.to_bits()).collect()
            } else {
                Vec::new()
            };
            (w.state_hash(), flags, moments)
        })
    };
    for rolling in [0.0, 0.05] {
        let a = run(1, false, rolling);
        let count = |bit: u8| a.1.iter().filter(|f| **f & bit != 0).count();
        let (touching, sliding, roll_slip) = (count(ACTIVE), count(SLIDING), count(ROLL_SLIP));
        assert!(
            touching > 2000 && sliding > 5 && (rolling == 0.0 || roll_slip > 5),
            "the column must be in contact, some of it sliding (and slipping in rolling): \
             {touching} touching, {sliding} sliding, {roll_slip} slipping in rolling"
        );
        let c = run(1, true, rolling);
        assert!(
            a.0 == c.0,
            "kernel and composed law: states differ (μ_r {rolling})"
        );
        assert!(
            a.1 == c.1,
            "kernel and composed law: flags differ (μ_r {rolling})"
        );
        assert!(
            a.2 == c.2,
            "kernel and composed law: moments differ (μ_r {rolling})"
        );
        assert!(
            run(2, false, rolling) == a,
            "kernel for discs: 1 and 2 threads differ"
        );
        assert!(
            run(2, true, rolling) == c,
            "composed law in 2D: 1 and 2 threads differ"
        );
    }
}

/// The bits of everything a cycle leaves in the ball arrays, the counters and the ledger.
fn full_state(w: &World<D3>) -> Vec<u64> {
    let b = &w.balls;
    let mut v = vec![w.state_hash(), w.time.to_bits(), w.steps, w.rebuilds];
    for i in 0..b.len() {
        for x in [b.pos[i], b.vel[i], b.spin[i], b.disp(i)] {
            v.extend(x.to_array().map(f64::to_bits));
        }
    }
    let e = w.energy_report();
    let l = e.ledger;
    v.extend(
        [
            e.kinetic_translational,
            e.kinetic_rotational,
            e.strain,
            l.slip,
            l.dashpot,
        ]
        .map(f64::to_bits),
    );
    v.extend([l.local_damping, l.boundary].map(f64::to_bits));
    for wall in &w.walls {
        v.extend(wall.force.to_array().map(f64::to_bits));
    }
    v
}

/// A chain's gather skips the applied forces, damping coefficients and fixities only where
/// every ball has them neutral, and the moments of inertia only where every ball's is a
/// solid ball's: one ball with one of them set is enough to make the chain read them all,
/// and the chain then gives the bits of single steps (which never skip). Each of the four
/// is set on one ball of a column that has none of them otherwise.
#[test]
fn chains_read_the_constants_one_ball_sets() {
    type Set = fn(&mut World<D3>, usize);
    let setups: [(&str, Set); 4] = [
        ("applied force", |w, i| {
            w.balls.set_applied_force(i, DVec3::new(0.0, 0.0, 1.0e-3))
        }),
        ("local damping", |w, i| w.balls.set_damping(i, 0.7)),
        ("fixity", |w, i| w.balls.fixity[i] = 0b001),
        ("moment of inertia", |w, i| {
            let inertia = w.balls.inertia(i);
            w.balls.set_inertia(i, 1.5 * inertia)
        }),
    ];
    for (what, set) in setups {
        let make = || {
            let mut w = column_of(300);
            set(&mut w, 123);
            w
        };
        let (mut a, mut b) = (make(), make());
        for n in [40, 160] {
            a.cycle(n).unwrap();
            for _ in 0..n {
                b.step().unwrap();
            }
            assert_eq!(
                full_state(&a),
                full_state(&b),
                "{what}: after {} steps",
                a.steps
            );
        }
    }
}

/// `cycle(n)` fuses each cycle's drift into the previous cycle's gather; it must give the
/// bits of n calls of `step`: moving and rotating walls, list rebuilds with reordering, an
/// automatic timestep, local damping and energy tracking included, and with the composed law
/// and the specialised one.
#[test]
fn cycle_gives_the_bits_of_repeated_steps() {
    for (energy, composed) in [(true, true), (false, false)] {
        let make = || {
            let mut w = scene();
            w.track_energy = energy;
            w.composed_law_only = composed;
            w.walls[0].set_motion(WallMotion {
                velocity: Velocity::Constant(DVec3::new(0.05, 0.0, 0.0)),
                spin: DVec3::new(0.0, 0.0, 0.3),
                center: DVec3::new(-0.065, 0.0, 0.0),
            });
            w
        };
        let (mut a, mut b) = (make(), make());
        // Uneven chunks: fused cycles meet unfused ends and starts.
        for n in [1, 7, 300, 2, 690] {
            a.cycle(n).unwrap();
            for _ in 0..n {
                b.step().unwrap();
            }
            assert_eq!(full_state(&a), full_state(&b), "after {} steps", a.steps);
        }
        assert!(
            a.rebuilds > 3,
            "the run must rebuild its lists: {}",
            a.rebuilds
        );
    }
}

/// Two runs of a world that blows up, one through `cycle`, one through `step`, each to its
/// error, which must read the same; returns both worlds and the error.
fn fail_both<D: Dim>(make: impl Fn() -> World<D>) -> (World<D>, World<D>, StepError) {
    let mut a = make();
    let ea = a.cycle(100_000).unwrap_err();
    let mut b = make();
    let eb = loop {
        if let Err(e) = b.step() {
            break e;
        }
    };
    assert_eq!(ea.to_string(), eb.to_string());
    (a, b, ea)
}

/// `make`'s world blows up (overlapping `with`) after a few cycles at the same step, with the
/// same `state`, through `cycle` as through `step`; and the state behind the error is whole
/// (accelerations, summed forces): cycles that go on from it, past the overlap limit, keep
/// the bits of steps.
fn stops_where_step_does<D: Dim>(
    make: impl Fn() -> World<D>,
    with: &str,
    state: fn(&World<D>) -> Vec<u64>,
) {
    let (mut a, mut b, ea) = fail_both(make);
    assert!(ea.to_string().contains(with), "{ea}");
    assert!(
        a.steps > 2,
        "the blow-up should come after a few cycles: {}",
        a.steps
    );
    assert_eq!(state(&a), state(&b));
    let (ra, rb) = (a.ratios(), b.ratios());
    assert_eq!(
        (ra.mean.to_bits(), ra.max.to_bits()),
        (rb.mean.to_bits(), rb.max.to_bits())
    );
    for w in [&mut a, &mut b] {
        w.max_overlap_ratio = 10.0;
    }
    let ga = a.cycle(3).map_err(|e| e.to_string());
    let gb = (0..3).try_for_each(|_| b.step()).map_err(|e| e.to_string());
    assert_eq!(ga, gb);
    assert_eq!(state(&a), state(&b), "cycles after the error ({with})");
}

/// A run that blows up inside `cycle` stops at the same step, with the same ball arrays, as
/// one that calls `step`: a stack whose balls overlap each other too far, and balls spread
/// out that overlap the floor too far (with energy tracking and without it: the plain gather
/// and the one for spheres, whose wall contacts are evaluated before it).
#[test]
fn cycle_stops_on_a_blow_up_where_step_does() {
    for (spread, with, energy) in [
        (false, "another ball", false),
        (true, "a wall", true),
        (true, "a wall", false),
    ] {
        let make = || {
            let mut w = World::<D3>::new(ContactTable::uniform(
                1,
                ContactModel::linear(1.0e6, 1.0e6, 0.5),
            ));
            w.timestep = Timestep::Fixed(2.0e-4);
            w.gravity = DVec3::new(0.0, 0.0, -9.81);
            w.track_energy = energy;
            w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
            for k in 0..40 {
                let (p, v) = if spread {
                    let p = DVec3::new(0.03 * k as f64, 0.0, 0.0101 + 0.0005 * k as f64);
                    (p, DVec3::new(0.1, 0.0, -1.0 - 0.1 * k as f64))
                } else {
                    let p = DVec3::new(0.0, 0.0, 0.0101 + 0.0201 * k as f64);
                    (p, DVec3::new(0.0, 0.0, -2.0))
                };
                let i = w.balls.add(p, 0.01, 2500.0, 0) as usize;
                w.balls.vel[i] = v;
            }
            w
        };
        stops_where_step_does(make, with, full_state);
    }
}

/// Above 16 × 1024 balls the force blocks grow with the assembly (`detect::force_block`): a
/// 20 000-ball column (blocks of 1250) gives the same bits with 1 and 2 threads, and with the
/// specialised and the composed law.
#[test]
fn large_force_blocks_are_bit_identical() {
    let (a, touching) = run_column(20_000, 200, 1, false);
    assert!(touching > 1000, "the column must be in contact: {touching}");
    assert_eq!(
        a,
        run_column(20_000, 200, 2, false).0,
        "1 and 2 threads differ"
    );
    assert_eq!(
        a,
        run_column(20_000, 200, 1, true).0,
        "specialised and composed laws differ"
    );
}

/// `cycle_until` stops after the first cycle whose end time meets the condition, or after n
/// cycles, with the bits of a loop of `step` that tests the same condition after each step.
#[test]
fn cycle_until_stops_where_a_step_loop_would() {
    let (mut a, mut b) = (scene(), scene());
    a.step().unwrap();
    b.step().unwrap();
    for (n, cycles) in [(1000, 40.5), (25, 40.5), (1000, 0.2), (1, 3.0)] {
        let t_stop = a.time + cycles * a.dt;
        let stop = |t: f64| t >= t_stop;
        let ran = a.cycle_until(n, stop).unwrap();
        let mut m = 0;
        loop {
            b.step().unwrap();
            m += 1;
            if stop(b.time) || m == n {
                break;
            }
        }
        assert_eq!(ran, m, "cycles run (n = {n}, {cycles} cycles to the stop)");
        assert_eq!(full_state(&a), full_state(&b), "after {} steps", a.steps);
        // A change from outside between chunks must be seen by the next chunk's first drift
        // (it would be missed had the chunk's last cycle drifted ahead).
        for w in [&mut a, &mut b] {
            w.balls.vel[3] = DVec3::new(0.0, 0.0, 0.1 * cycles);
        }
    }
    assert!(a.steps > 60, "the chunks must have run: {}", a.steps);
}

/// The gather for spheres in AVX2 registers gives the plain gather's bits: balls fixed in
/// some degrees of freedom (translational and rotational), applied forces, local damping,
/// plane and mesh walls, force magnitudes for the unbalanced-force ratios, and fused chains
/// that meet single steps. (`composed_law_only` runs the plain loop; on a processor without
/// AVX2 both runs take it, and the test checks nothing new.)
#[test]
fn sphere_gather_gives_the_plain_gathers_bits() {
    let make = |plain: bool| {
        let mut w = scene();
        w.composed_law_only = plain;
        w.track_ratios = true;
        for i in (0..w.balls.len()).step_by(7) {
            // Never z, so that no fixed ball falls through the floor at its initial speed,
            // and at rest across, so that none runs into a side wall.
            w.balls.fixity[i] = (i % 64) as u8 & !0b100;
            w.balls.vel[i] = DVec3::new(0.0, 0.0, w.balls.vel[i].z);
        }
        for i in (3..w.balls.len()).step_by(11) {
            w.balls
                .set_applied_force(i, DVec3::new(0.01, -0.02, 0.005 * (i % 3) as f64));
        }
        w
    };
    let (mut a, mut b) = (make(false), make(true));
    for n in [1, 40, 3, 400, 1000] {
        a.cycle(n).unwrap();
        b.cycle(n).unwrap();
        a.step().unwrap();
        b.step().unwrap();
        assert_eq!(full_state(&a), full_state(&b), "after {} steps", a.steps);
        let (ra, rb) = (a.ratios(), b.ratios());
        assert_eq!(
            (ra.mean.to_bits(), ra.max.to_bits()),
            (rb.mean.to_bits(), rb.max.to_bits())
        );
    }
    let fixed = (0..a.balls.len())
        .filter(|&i| a.balls.fixity[i] != 0)
        .count();
    let touching = (a.ball_contacts().hist.iter())
        .filter(|h| h.is_active())
        .count();
    assert!(
        fixed > 50 && touching > 100,
        "{fixed} fixed, {touching} touching"
    );
}

/// The bits of everything a cycle leaves in the disc arrays and the counters, and the wall
/// reactions.
fn disc_state(w: &World<D2>) -> Vec<u64> {
    let b = &w.balls;
    let mut v = vec![w.state_hash(), w.time.to_bits(), w.steps, w.rebuilds];
    for i in 0..b.len() {
        for x in [b.pos[i], b.vel[i], b.disp(i)] {
            v.extend(x.to_array().map(f64::to_bits));
        }
        v.push(b.spin[i].to_bits());
    }
    for wall in &w.walls {
        v.extend(wall.force.to_array().map(f64::to_bits));
    }
    v
}

/// As [`cycle_stops_on_a_blow_up_where_step_does`], for discs (whose gather in vector
/// registers defers and takes its wall contacts from the wall pass too): a stack of discs
/// overlapping each other too far, and discs spread out overlapping the floor too far, with
/// energy tracking and without it, stop at the step and with the arrays that `step` gives.
/// (Springs 75 times the 3D test's, as a disc of unit thickness is 75 times a sphere's mass:
/// the timestep is then as far past the critical one.)
#[test]
fn cycle_stops_on_a_blow_up_where_step_does_in_2d() {
    for (spread, with, energy) in [
        (false, "another ball", false),
        (true, "a wall", true),
        (true, "a wall", false),
    ] {
        let make = || {
            let mut w = World::<D2>::new(ContactTable::uniform(
                1,
                ContactModel::linear(7.85e7, 7.85e7, 0.5),
            ));
            w.timestep = Timestep::Fixed(2.0e-4);
            w.gravity = DVec2::new(0.0, -9.81);
            w.track_energy = energy;
            w.walls.push(Wall::plane("floor", DVec2::ZERO, DVec2::Y, 0));
            for k in 0..40 {
                let (p, v) = if spread {
                    let p = DVec2::new(0.03 * k as f64, 0.0101 + 0.0005 * k as f64);
                    (p, DVec2::new(0.1, -1.0 - 0.1 * k as f64))
                } else {
                    (
                        DVec2::new(0.0, 0.0101 + 0.0201 * k as f64),
                        DVec2::new(0.0, -2.0),
                    )
                };
                let i = w.balls.add(p, 0.01, 2500.0, 0) as usize;
                w.balls.vel[i] = v;
            }
            w
        };
        stops_where_step_does(make, with, disc_state);
    }
}

/// The gather for discs in SSE registers gives the plain gather's bits: 900 polydisperse
/// discs falling into a box of two side planes over a tilted polyline floor, with local
/// damping, discs fixed in some degrees of freedom (x, y, spin), applied forces, force
/// magnitudes for the unbalanced-force ratios, and fused chains that meet single steps.
/// (`composed_law_only` runs the plain loop; on a processor without AVX2 both runs take it,
/// and the test checks nothing new.)
#[test]
fn disc_gather_gives_the_plain_gathers_bits() {
    let make = |plain: bool| {
        let model = ContactModel::linear(2.0e6, 1.0e6, 0.5).with_dashpot(Dashpot::pfc(0.3, 0.1, 0));
        let mut w = World::<D2>::new(ContactTable::uniform(1, model));
        w.timestep = Timestep::Auto { safety: 0.5 };
        w.gravity = DVec2::new(0.0, -9.81);
        w.skin = 0.002;
        w.reorder_interval = 3;
        let mut s = 5u64;
        for k in 0..900 {
            let (ix, iy) = (k % 30, k / 30);
            let p = DVec2::new(0.012 * ix as f64 - 0.174, 0.03 + 0.012 * iy as f64);
            let r = 0.004 + 0.0015 * lcg(&mut s);
            let i = w.balls.add(p, r, 2600.0, 0) as usize;
            w.balls.vel[i] = DVec2::new(lcg(&mut s) - 0.5, -1.0 - lcg(&mut s));
            w.balls.spin[i] = 20.0 * (lcg(&mut s) - 0.5);
        }
        w.set_local_damping(0.1);
        for i in (0..w.balls.len()).step_by(7) {
            // Never y, so that no fixed disc falls through the floor, and at rest across, so
            // that none runs into a side wall.
            w.balls.fixity[i] = (i % 8) as u8 & !0b010;
            w.balls.vel[i] = DVec2::new(0.0, w.balls.vel[i].y);
        }
        for i in (3..w.balls.len()).step_by(11) {
            w.balls
                .set_applied_force(i, DVec2::new(0.01, -0.002 * (i % 3) as f64));
        }
        w.walls
            .push(Wall::plane("left", DVec2::new(-0.19, 0.0), DVec2::X, 0));
        w.walls
            .push(Wall::plane("right", DVec2::new(0.19, 0.0), -DVec2::X, 0));
        let floor: Vec<DVec2> = (0..=16)
            .map(|k| {
                let x = -0.2 + 0.025 * k as f64;
                DVec2::new(x, 0.1 * x + 0.002 * (k % 2) as f64)
            })
            .collect();
        w.walls
            .push(Wall::polyline("floor", &floor, false, 0).unwrap());
        w.composed_law_only = plain;
        w.track_ratios = true;
        w
    };
    let state = disc_state;
    let (mut a, mut b) = (make(false), make(true));
    for n in [1, 40, 3, 400, 1000] {
        a.cycle(n).unwrap();
        b.cycle(n).unwrap();
        a.step().unwrap();
        b.step().unwrap();
        assert_eq!(state(&a), state(&b), "after {} steps", a.steps);
        let (ra, rb) = (a.ratios(), b.ratios());
        assert_eq!(
            (ra.mean.to_bits(), ra.max.to_bits()),
            (rb.mean.to_bits(), rb.max.to_bits())
        );
    }
    let fixed = (0..a.balls.len())
        .filter(|&i| a.balls.fixity[i] != 0)
        .count();
    let touching = (a.ball_contacts().hist.iter())
        .filter(|h| h.is_active())
        .count();
    let on_walls = a.walls.iter().filter(|w| w.force.length() > 0.0).count();
    assert!(
        fixed > 50 && touching > 500 && on_walls == 3,
        "{fixed} fixed, {touching} touching, {on_walls} walls pushed"
    );
}

/// The specialised linear law serves wall contacts too, and balls whose candidates are all
/// planes take a short path of their own: both give the bits of the composed law on the
/// general path, which `composed_law_only` keeps. A side wall moves and spins, balls touch
/// planes alone and the mesh floor, fused chains meet single steps, one and two threads.
/// (Mutation-checked: a wrong moment sign in the specialised law, and a distance off by one
/// part in 10¹² on the short path, fail it.)
#[test]
fn wall_contacts_take_the_composed_laws_bits() {
    let make = |composed: bool| {
        let mut w = scene();
        // No rolling resistance, so that the specialised law applies.
        let model = ContactModel::linear_deformability(1.0e7, 2.0, 0.5)
            .with_dashpot(Dashpot::pfc(0.2, 0.1, 3));
        w.models = ContactTable::uniform(1, model);
        w.composed_law_only = composed;
        w.walls[0].set_motion(WallMotion {
            velocity: Velocity::Constant(DVec3::new(0.05, 0.0, 0.0)),
            spin: DVec3::new(0.0, 0.0, 0.3),
            center: DVec3::new(-0.065, 0.0, 0.0),
        });
        w
    };
    let (mut a, mut b) = (make(false), make(true));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for n in [1, 40, 3, 600, 900] {
        two.install(|| a.cycle(n)).unwrap();
        b.cycle(n).unwrap();
        a.step().unwrap();
        b.step().unwrap();
        assert_eq!(full_state(&a), full_state(&b), "after {} steps", a.steps);
    }
    // Balls on the planes (the side walls) and on the mesh, touching now.
    let touching = |wall: u32| {
        (a.wall_contacts().entries.iter())
            .filter(|e| e.wall == wall && e.hist.is_active())
            .count()
    };
    let (sides, floor) = ((0..4).map(touching).sum::<usize>(), touching(4));
    assert!(
        sides > 20 && floor > 20,
        "{sides} on the planes, {floor} on the mesh"
    );
}

/// A state that overflows inside `cycle`, where the fused gathers leave the ball arrays
/// behind while their numbers stay within bounds, stops at the same step and with the same
/// ball arrays as `step` does. Stiff springs (linear, so that the kernel for spheres runs) and
/// light balls, so that the first touching cycle's forces overflow the accelerations: a pair
/// that meets, and balls that meet the floor.
#[test]
fn cycle_stops_on_an_overflow_where_step_does() {
    for floor in [false, true] {
        let make = || {
            let model = ContactModel::linear(1.0e296, 1.0e296, 0.5);
            let mut w = World::<D3>::new(ContactTable::uniform(1, model));
            w.timestep = Timestep::Fixed(1.0e-5);
            w.max_overlap_ratio = f64::MAX;
            w.gravity = DVec3::new(0.0, 0.0, -9.81);
            w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
            // Free flight for about a hundred cycles (the gathers defer), then contact.
            for k in 0..40 {
                let x = 0.03 * k as f64;
                let (z0, z1) = if floor { (0.0105, 0.5) } else { (0.02, 0.0405) };
                w.balls.add(DVec3::new(x, 0.0, z0), 0.01, 1.0e-14, 0);
                let i = w.balls.add(DVec3::new(x, 0.0, z1), 0.01, 1.0e-14, 0) as usize;
                w.balls.vel[i - usize::from(floor)] = DVec3::new(0.0, 0.0, -0.5);
            }
            w
        };
        let (a, b, ea) = fail_both(make);
        assert!(matches!(ea, StepError::NotFinite { .. }), "{ea}");
        assert!(
            a.steps > 50,
            "the overflow should come after many cycles: {}",
            a.steps
        );
        assert_eq!(full_state(&a), full_state(&b), "floor: {floor}");
    }
}

/// Balls of two materials in a box of five planes (one of them moving and spinning) with a
/// table of three materials: the plane contacts that the wall pass evaluates four at a time
/// give the bits of the scalar contacts of `composed_law_only`, on two threads, for both
/// shapes of the linear law (given stiffnesses with absolute dashpots, as the benchmark;
/// the deformability method with damping ratios and no tension).
#[test]
fn plane_contacts_four_at_a_time_take_the_scalar_bits() {
    for shape in 0..2 {
        let law = |k: f64, mu: f64| {
            if shape == 0 {
                ContactModel::linear(k, 0.7 * k, mu).with_dashpot(Dashpot {
                    coefficients: DashpotCoefficients::Absolute {
                        normal: 5e-2 * k.sqrt(),
                        shear: 2e-2 * k.sqrt(),
                    },
                    normal_no_tension: false,
                    shear_slip_limited: false,
                })
            } else {
                ContactModel::linear_deformability(100.0 * k, 1.5, mu)
                    .with_dashpot(Dashpot::pfc(0.3, 0.2, 3))
            }
        };
        let make = |composed: bool| {
            let mut table = ContactTable::uniform(3, law(1e5, 0.5));
            for (a, b, k, mu) in [(0, 1, 2e5, 0.3), (1, 1, 5e4, 0.6), (0, 2, 3e5, 0.4)] {
                table.set(a, b, law(k, mu));
            }
            table.set(1, 2, law(8e4, 0.2));
            let mut w = World::<D3>::new(table);
            w.timestep = Timestep::Auto { safety: 0.5 };
            w.gravity = DVec3::new(0.0, 0.0, -9.81);
            w.skin = 0.002;
            w.composed_law_only = composed;
            let mut s = 11u64;
            for k in 0..400 {
                let (ix, iy, iz) = (k % 6, (k / 6) % 6, k / 36);
                let p = DVec3::new(
                    0.02 * ix as f64 - 0.05,
                    0.02 * iy as f64 - 0.05,
                    0.01 + 0.02 * iz as f64,
                );
                let r = 0.006 + 0.003 * lcg(&mut s);
                let i = w.balls.add(p, r, 2600.0, (k % 2) as u16) as usize;
                w.balls.vel[i] = DVec3::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, -lcg(&mut s));
                w.balls.spin[i] = DVec3::new(lcg(&mut s) - 0.5, lcg(&mut s), -0.3) * 20.0;
            }
            for (name, p, n, mat) in [
                ("floor", DVec3::ZERO, DVec3::Z, 2),
                ("x-", DVec3::new(-0.062, 0.0, 0.0), DVec3::X, 1),
                ("x+", DVec3::new(0.062, 0.0, 0.0), -DVec3::X, 2),
                ("y-", DVec3::new(0.0, -0.062, 0.0), DVec3::Y, 1),
                ("y+", DVec3::new(0.0, 0.062, 0.0), -DVec3::Y, 1),
            ] {
                w.walls.push(Wall::plane(name, p, n, mat));
            }
            w.walls[1].set_motion(WallMotion {
                velocity: Velocity::Constant(DVec3::new(0.02, 0.0, 0.01)),
                spin: DVec3::new(0.1, 0.0, 0.4),
                center: DVec3::new(-0.062, 0.0, 0.05),
            });
            w
        };
        let (mut a, mut b) = (make(false), make(true));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let (mut touching, mut sliding) = (0, 0);
        for n in [1, 30, 4, 500, 700, 1500] {
            two.install(|| a.cycle(n)).unwrap();
            b.cycle(n).unwrap();
            assert_eq!(full_state(&a), full_state(&b), "after {} steps", a.steps);
            let ents = &a.wall_contacts().entries;
            touching = touching.max(ents.iter().filter(|e| e.hist.is_active()).count());
            sliding = sliding.max(ents.iter().filter(|e| e.hist.is_sliding()).count());
            let entry_bits = |w: &World<D3>| -> Vec<u64> {
                (w.wall_contacts().entries.iter())
                    .flat_map(|e| {
                        let v = [e.force, e.point, e.hist.fs];
                        v.into_iter()
                            .flat_map(|x| x.to_array().map(f64::to_bits))
                            .chain([e.hist.flags as u64])
                            .collect::<Vec<_>>()
                    })
                    .collect()
            };
            assert_eq!(
                entry_bits(&a),
                entry_bits(&b),
                "wall entries, step {}",
                a.steps
            );
        }
        assert!(
            touching > 20 && sliding > 5,
            "shape {shape}: {touching} plane contacts touching, {sliding} sliding"
        );
    }
}
