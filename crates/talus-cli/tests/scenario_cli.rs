//! `talus run`, `check`, `resume` and `scenario` end to end: every example runs a few steps
//! (the CI smoke test), bad input exits non-zero with a located message.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn talus(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("talus runs")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("talus-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn examples() -> Vec<PathBuf> {
    let mut v = vec![];
    for d in ["examples/2d", "examples/3d"] {
        for e in std::fs::read_dir(root().join(d)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

#[test]
fn every_example_runs_a_few_steps() {
    let dir = scratch("smoke");
    for ex in examples() {
        let out = dir.join(ex.file_stem().unwrap());
        let o = talus(
            &[
                "run",
                ex.to_str().unwrap(),
                "--smoke",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            &dir,
        );
        assert!(o.status.success(), "{}: {}", ex.display(), text(&o));
        assert!(
            out.join("summary.json").is_file() && out.join("run.ckpt").is_file(),
            "{}",
            ex.display()
        );
        assert!(
            text(&o).contains("talus resume"),
            "an interrupted smoke run says how to resume"
        );
    }
}

#[test]
fn run_without_a_scenario_uses_the_embedded_default() {
    let dir = scratch("default");
    let o = talus(&["run", "--smoke", "--quiet"], &dir);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("built-in example"));
    assert!(
        dir.join("talus-out/taihongcun-idealised/summary.json")
            .is_file(),
        "default output folder"
    );
}

#[test]
fn max_steps_then_resume_finishes() {
    let dir = scratch("resume");
    let sc = dir.join("mini.toml");
    let ex = std::fs::read_to_string(root().join("examples/2d/taihongcun-idealised.toml")).unwrap();
    // The default example, shortened to 0.3 s with a quick settle, so that the test is fast.
    let short = ex
        .replace("end_time = 60.0", "end_time = 0.3")
        .replace("settle_ratio = 1e-5", "settle_ratio = 1e-2")
        .replace(
            "snapshots = [0.0, 5.0, 10.0, 20.0, 30.0]",
            "snapshots = [0.0]",
        );
    std::fs::write(&sc, short).unwrap();
    let out = dir.join("out");
    let o = talus(
        &[
            "run",
            sc.to_str().unwrap(),
            "--max-steps",
            "50",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("interrupted"), "{}", text(&o));
    let o = talus(&["resume", out.to_str().unwrap(), "--quiet"], &dir);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("stopped by          end_time"),
        "{}",
        text(&o)
    );
}

#[test]
fn check_reports_the_derived_quantities() {
    let dir = scratch("check");
    let ex = root().join("examples/2d/taihongcun-idealised.toml");
    let o = talus(&["check", ex.to_str().unwrap()], &dir);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for k in [
        "OK",
        "critical timestep",
        "balls (estimate)",
        "memory (estimate)",
    ] {
        assert!(t.contains(k), "{k}: {t}");
    }
    let o = talus(&["check", ex.to_str().unwrap(), "--json"], &dir);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["critical_timestep_s"].as_f64().unwrap() > 0.0
            && v["ball_count"].as_u64().unwrap() > 1000
    );
}

#[test]
fn bad_scenarios_exit_non_zero_with_a_located_message() {
    let dir = scratch("bad");
    let ex = std::fs::read_to_string(root().join("examples/2d/taihongcun-idealised.toml")).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, ex.replace("porosity = 0.18", "porosty = 0.18")).unwrap();
    let o = talus(&["check", bad.to_str().unwrap()], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let line = ex.lines().position(|l| l.starts_with("porosity")).unwrap() + 1;
    let t = text(&o);
    assert!(
        t.contains(&format!("bad.toml:{line}:1: unknown field `porosty`"))
            && t.contains("did you mean `porosity`?"),
        "{t}"
    );
    let o = talus(&["run", bad.to_str().unwrap(), "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(1));
    // A missing file, and a terrain file that is not a mesh.
    let o = talus(&["check", dir.join("nope.toml").to_str().unwrap()], &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("cannot read the scenario"));
    let o = talus(&["resume", dir.to_str().unwrap()], &dir);
    assert_eq!(
        o.status.code(),
        Some(1),
        "resume without a run in the folder"
    );
}

#[test]
fn scenario_prints_the_schema_and_the_example() {
    let dir = scratch("schema");
    let o = talus(&["scenario", "--schema"], &dir);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["title"], "RawScenario");
    let o = talus(&["scenario", "--example"], &dir);
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        std::fs::read_to_string(root().join("examples/2d/taihongcun-idealised.toml")).unwrap()
    );
}

#[cfg(unix)]
#[test]
fn ctrl_c_writes_a_checkpoint_and_the_outputs_so_far() {
    let dir = scratch("ctrlc");
    let sc = dir.join("long.toml");
    let ex = std::fs::read_to_string(root().join("examples/2d/taihongcun-idealised.toml")).unwrap();
    std::fs::write(
        &sc,
        ex.replace("settle_ratio = 1e-5", "settle_ratio = 1e-2"),
    )
    .unwrap();
    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_talus"))
        .args([
            "run",
            sc.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The walls file is written when the run loop starts; interrupt soon after.
    let t0 = std::time::Instant::now();
    while !out.join("vtk/walls.vtp").is_file() {
        assert!(t0.elapsed().as_secs() < 300, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["stopped_by"], "interrupted");
    assert!(
        out.join("run.ckpt").is_file()
            && out.join("history.csv").is_file()
            && out.join("snapshot_interrupted.png").is_file()
    );
    let o = talus(
        &[
            "resume",
            out.to_str().unwrap(),
            "--max-steps",
            "10",
            "--quiet",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", text(&o));
}
