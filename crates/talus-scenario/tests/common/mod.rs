//! Shared helpers: a small, fast 2D scenario and scratch folders.

#![allow(dead_code)]

use std::path::PathBuf;

/// A 2D slope with ~120 discs: settles in a few thousand cycles and runs 3 s in ~1000.
pub const MINI: &str = r#"
name = "mini"
dimension = 2
groups = ["top"]

[materials.rock]
density = 2000.0
[materials.soft]
density = 1800.0
[materials.bed]

[contact.default]
emod = 1.0e7
kratio = 1.5
friction = 0.5
damping_normal = 0.3
rolling_friction = 0.1

[[contact.pair]]
materials = ["rock", "bed"]
friction = 0.35

[terrain]
material = "bed"
points = [[-5.0, 20.0], [0.0, 20.0], [2.0, 12.0], [30.0, 0.0], [60.0, 0.0], [80.0, 5.0]]

[source]
material = "rock"
polygon = [[1.1, 16.0], [2.0, 12.0], [14.0, 6.857], [12.0, 10.0], [3.0, 14.5]]

[[layers]]
depth = [0.0, 1.0]
material = "soft"
group = "top"

[build]
seed = 3
radius = [0.25, 0.35]
settle_ratio = 1e-4
settle_max_steps = 20000
cache = false

[run]
end_time = 3.0

[output]
history_interval = 0.05
vtk_interval = 1.0
snapshots = [0.0, 1.5]
"#;

/// A fresh scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("talus-scenario-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `text` as `scenario.toml` (plus optional extra files) in a scratch folder and
/// returns the scenario path.
pub fn write(name: &str, text: &str, files: &[(&str, &[u8])]) -> PathBuf {
    let d = scratch(name);
    for (f, b) in files {
        std::fs::write(d.join(f), b).unwrap();
    }
    let p = d.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}
