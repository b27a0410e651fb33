//! `talus bench collapse` prints the figures the side-by-side scripts read on its last lines,
//! and refuses bad input with a message naming the file and line.

use std::process::Command;

fn write_column(path: &std::path::Path, with_velocity: bool) {
    let mut s = String::from("# a small settled-looking column: x y z r [vx vy vz wx wy wz]\n");
    for k in 0..300 {
        let (i, j, l) = (k % 6, (k / 6) % 5, k / 30);
        let (x, y, z) = (
            0.0101 * i as f64 - 0.025,
            0.0101 * j as f64 - 0.02,
            0.005 + 0.0101 * l as f64,
        );
        if with_velocity {
            s += &format!("{x} {y} {z} 0.005 0.1 0 -0.2 0 5 0\n");
        } else {
            s += &format!("{x} {y} {z} 0.005\n");
        }
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn collapse_prints_ns_per_ball_step_and_kinetic_energy_last() {
    let dir = std::env::temp_dir().join(format!("talus-bench-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (vel, walls) in [(false, None), (true, Some("0.05"))] {
        let f = dir.join("col.xyz");
        write_column(&f, vel);
        let mut args = vec![
            "bench",
            "collapse",
            "--input",
            f.to_str().unwrap(),
            "--steps",
            "200",
            "--threads",
            "2",
        ];
        if let Some(hw) = walls {
            args.extend(["--side-walls", hw]);
        }
        let o = Command::new(env!("CARGO_BIN_EXE_talus"))
            .args(&args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = String::from_utf8_lossy(&o.stdout);
        let lines: Vec<&str> = out.lines().collect();
        let n = lines.len();
        let ns: f64 = lines[n - 2]
            .strip_prefix("ns_per_ball_step ")
            .unwrap()
            .parse()
            .unwrap();
        let ke: f64 = lines[n - 1]
            .strip_prefix("kinetic_energy_j ")
            .unwrap()
            .parse()
            .unwrap();
        assert!(ns > 0.0 && ns.is_finite());
        // Falling under gravity from rest (or moving), the column has kinetic energy.
        assert!(ke > 0.0 && ke.is_finite(), "{out}");
    }
    // A malformed line is reported with file and line.
    let bad = dir.join("bad.xyz");
    std::fs::write(&bad, "0 0 0.005 0.005\n0 0 zero 0.005\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args([
            "bench",
            "collapse",
            "--input",
            bad.to_str().unwrap(),
            "--steps",
            "10",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.xyz") && err.contains("line 2"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The kinetic energy on the bench's last line (`kinetic_energy_j <value>`).
fn last_kinetic_energy(out: &str) -> f64 {
    let line = out.lines().last().unwrap();
    line.strip_prefix("kinetic_energy_j ")
        .unwrap_or_else(|| panic!("no kinetic energy on the last line: {out}"))
        .parse()
        .unwrap()
}

/// The kinetic energy `talus bench collapse` prints after 200 steps of the moving column at
/// one thread, with `extra` arguments.
fn collapse_ke(f: &std::path::Path, extra: &[&str]) -> f64 {
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["bench", "collapse", "--input", f.to_str().unwrap()])
        .args(["--steps", "200", "--threads", "1"])
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    last_kinetic_energy(&String::from_utf8_lossy(&o.stdout))
}

/// `--rolling-friction` times the law with rolling resistance: the spinning balls on the
/// floor feel it, so the run differs from the peers' physics; a coefficient that is not
/// positive is refused, naming the flag.
#[test]
fn rolling_friction_runs_rolling_resistance_and_refuses_bad_coefficients() {
    let dir = std::env::temp_dir().join(format!("talus-bench-roll-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("col.xyz");
    write_column(&f, true);
    let plain = collapse_ke(&f, &[]);
    let rolling = collapse_ke(&f, &["--rolling-friction", "0.3"]);
    assert!(plain > 0.0 && rolling > 0.0);
    assert!(
        ((rolling - plain) / plain).abs() > 1e-9,
        "rolling resistance left the run as it was: {plain} {rolling}"
    );
    for bad in ["-0.1", "0", "nan"] {
        let o = Command::new(env!("CARGO_BIN_EXE_talus"))
            .args(["bench", "collapse", "--input", f.to_str().unwrap()])
            .args(["--steps", "10", &format!("--rolling-friction={bad}")])
            .output()
            .unwrap();
        assert!(!o.status.success(), "{bad} was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--rolling-friction"), "{bad}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A reader that stops early (`| head`) ends the program quietly: killed by SIGPIPE, as any
/// Unix tool, or done before it noticed; never a panic. The pipe's reading end is closed
/// right after the start, long before the first line (printed after the file is read and
/// 50 steps run), so that the first print meets a closed pipe.
#[cfg(unix)]
#[test]
fn a_closed_standard_output_ends_the_bench_quietly() {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let dir = std::env::temp_dir().join(format!("talus-bench-pipe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("col.xyz");
    write_column(&f, false);
    let mut child = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["bench", "collapse", "--input", f.to_str().unwrap()])
        .args(["--steps", "50", "--threads", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        status.success() || status.signal() == Some(SIGPIPE),
        "{status:?}: {err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// SIGPIPE's number (13 on every Unix that talus builds for).
#[cfg(unix)]
const SIGPIPE: i32 = 13;

/// `--dim 2` runs discs of unit thickness: a lattice of discs held clear of the floor and of
/// each other falls freely, so after n steps of dt = 1e-5 s its kinetic energy is
/// N · ½ πr²ρ (g n dt)², the disc's mass (not the sphere's 4/3 πr³ρ, 150 times smaller
/// at r = 5 mm) under gravity along −y. The centred-difference update makes velocity
/// exactly g n dt after n steps from rest, so only rounding is left: 1e-9 relative. The same
/// lattice set on the floor (y = r) touches it and loses energy to the dashpot; a 3D ball file
/// and a dimension other than 2 or 3 are refused, naming the line or the flag.
#[test]
fn dim_2_runs_discs_of_unit_thickness_under_gravity_along_minus_y() {
    let dir = std::env::temp_dir().join(format!("talus-bench-2d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (r, rho, g, dt) = (0.005_f64, 2500.0_f64, 9.81_f64, 1.0e-5_f64);
    let lattice = |y0: f64, dy: f64| {
        let mut s = String::from("# x y r\n");
        for k in 0..60 {
            let (i, j) = (k % 10, k / 10);
            s += &format!("{} {} {r}\n", 0.0102 * i as f64, y0 + dy * j as f64);
        }
        s
    };
    let ke_of = |text: String, steps: &str| {
        let f = dir.join("discs.xy");
        std::fs::write(&f, text).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_talus"))
            .args([
                "bench",
                "collapse",
                "--dim",
                "2",
                "--input",
                f.to_str().unwrap(),
            ])
            .args(["--steps", steps, "--threads", "2"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains("balls 60"), "{out}");
        last_kinetic_energy(&out)
    };
    let n = 300.0;
    let free = ke_of(lattice(0.5, 0.0102), "300");
    let want = 60.0 * 0.5 * std::f64::consts::PI * r * r * rho * (g * n * dt).powi(2);
    assert!(
        ((free - want) / want).abs() < 1e-9,
        "free fall: {free} J, want {want} J"
    );
    // Stacked in touching columns on the floor, the discs are held up: far less kinetic
    // energy than in free fall (a tenth is a loose bound for 300 steps of settling).
    let resting = ke_of(lattice(r, 2.0 * r), "300");
    assert!(
        resting >= 0.0 && resting < 0.1 * want,
        "{resting} vs {want}"
    );
    // A 3D ball file (four columns) is not a disc file.
    let f3 = dir.join("balls.xyz");
    std::fs::write(&f3, "0 0 0.5 0.005\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args([
            "bench",
            "collapse",
            "--dim",
            "2",
            "--input",
            f3.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("balls.xyz") && err.contains("line 1"), "{err}");
    let o = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args([
            "bench",
            "collapse",
            "--dim",
            "4",
            "--input",
            f3.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--dim"));
    std::fs::remove_dir_all(&dir).ok();
}
