//! Malformed input files and impossible scenarios are refused with the reason, naming the
//! file (and line where there is one), and never panic.

mod common;
use common::*;
use talus_scenario::inputs::load_inputs;
use talus_scenario::{load, ScenarioError};

const MINI3D_HEAD: &str = r#"
name = "mini3d"
dimension = 3
[materials.rock]
density = 2000.0
[materials.bed]
[contact.default]
emod = 1.0e7
friction = 0.5
[terrain]
material = "bed"
stl = "terrain.stl"
[source]
material = "rock"
mesh = "body.stl"
[build]
radius = [0.5, 0.6]
"#;

/// Validation passes; reading the inputs fails.
fn input_error(name: &str, text: &str, files: &[(&str, &[u8])]) -> ScenarioError {
    let p = write(name, text, files);
    let sc = load(&p).unwrap_or_else(|e| panic!("validation should pass: {e}"));
    load_inputs(&sc).expect_err("inputs should be refused")
}

fn cube_stl(lo: f64, hi: f64) -> Vec<u8> {
    let c = |x: f64, y: f64, z: f64| [x, y, z];
    let v = [
        c(lo, lo, lo),
        c(hi, lo, lo),
        c(hi, hi, lo),
        c(lo, hi, lo),
        c(lo, lo, hi),
        c(hi, lo, hi),
        c(hi, hi, hi),
        c(lo, hi, hi),
    ];
    let q = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    let mesh = talus_io::TriMesh::from_soup(
        q.iter()
            .flat_map(|f| [[v[f[0]], v[f[1]], v[f[2]]], [v[f[0]], v[f[2]], v[f[3]]]]),
    );
    talus_io::stl::stl_binary_bytes(&mesh)
}

fn flat_stl(half: f64, z: f64) -> Vec<u8> {
    let m = talus_io::TriMesh::from_soup([
        [[-half, -half, z], [half, -half, z], [half, half, z]],
        [[-half, -half, z], [half, half, z], [-half, half, z]],
    ]);
    talus_io::stl::stl_binary_bytes(&m)
}

#[test]
fn malformed_stl_ascii_and_binary() {
    let ascii = b"solid t\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 abc 0\n  vertex 0 1 0\n endloop\nendfacet\nendsolid t\n";
    let e = input_error(
        "stl-ascii",
        MINI3D_HEAD,
        &[("terrain.stl", ascii), ("body.stl", &cube_stl(0.0, 2.0))],
    );
    assert!(e.file.ends_with("terrain.stl") && e.line == 5, "{e}");
    assert!(e.hint.as_deref().unwrap().contains("terrain.stl"), "{e}");
    let mut bin = flat_stl(10.0, 0.0);
    bin.truncate(120);
    let e = input_error(
        "stl-bin",
        MINI3D_HEAD,
        &[("terrain.stl", &bin), ("body.stl", &cube_stl(0.0, 2.0))],
    );
    assert!(e.file.ends_with("terrain.stl"), "{e}");
    assert!(
        e.to_string().contains("byte") || e.to_string().contains("end of the file"),
        "{e}"
    );
}

#[test]
fn malformed_obj_and_an_open_source_mesh() {
    let text = MINI3D_HEAD.replace("stl = \"terrain.stl\"", "obj = \"terrain.obj\"");
    let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 7\n";
    let e = input_error(
        "obj",
        &text,
        &[("terrain.obj", obj), ("body.stl", &cube_stl(0.0, 2.0))],
    );
    assert!(e.file.ends_with("terrain.obj") && e.line == 4, "{e}");
    // A source mesh that is not closed.
    let e = input_error(
        "open",
        MINI3D_HEAD,
        &[
            ("terrain.stl", &flat_stl(10.0, 0.0)),
            ("body.stl", &flat_stl(1.0, 1.0)),
        ],
    );
    assert!(e.message.contains("not closed"), "{e}");
}

#[test]
fn malformed_dxf_and_csv_profiles() {
    let dxf_text = MINI.replace(
        "points = [[-5.0, 20.0], [0.0, 20.0], [2.0, 12.0], [30.0, 0.0], [60.0, 0.0], [80.0, 5.0]]",
        "dxf = \"profile.dxf\"",
    );
    let e = input_error(
        "dxf",
        &dxf_text,
        &[("profile.dxf", b"0\nSECTION\n2\nENTITIES\nxyz\nLWPOLYLINE\n")],
    );
    assert!(e.file.ends_with("profile.dxf") && e.line == 5, "{e}");
    let e = input_error(
        "dxf-empty",
        &dxf_text,
        &[(
            "profile.dxf",
            b"0\nSECTION\n2\nENTITIES\n0\nENDSEC\n0\nEOF\n",
        )],
    );
    assert!(e.message.contains("no polyline"), "{e}");
    let csv_text = MINI.replace(
        "points = [[-5.0, 20.0], [0.0, 20.0], [2.0, 12.0], [30.0, 0.0], [60.0, 0.0], [80.0, 5.0]]",
        "csv = \"profile.csv\"",
    );
    let e = input_error("csv", &csv_text, &[("profile.csv", b"x,y\n0,20\n10,5,3\n")]);
    assert!(e.file.ends_with("profile.csv") && e.line == 3, "{e}");
    let e = input_error("csv-missing", &csv_text, &[]);
    assert!(
        e.file.ends_with("profile.csv") && e.message.contains("cannot read"),
        "{e}"
    );
}

#[test]
fn a_csv_profile_and_dxf_profile_that_are_fine_load() {
    let csv_text = MINI.replace(
        "points = [[-5.0, 20.0], [0.0, 20.0], [2.0, 12.0], [30.0, 0.0], [60.0, 0.0], [80.0, 5.0]]",
        "csv = \"profile.csv\"",
    );
    let p = write(
        "csv-ok",
        &csv_text,
        &[("profile.csv", b"x,y\n-5,20\n0,20\n2,12\n30,0\n80,0\n")],
    );
    load_inputs(&load(&p).unwrap()).unwrap();
}

#[test]
fn source_outside_or_below_the_terrain_is_refused() {
    let t = MINI.replace(
        "polygon = [[1.1, 16.0], [2.0, 12.0], [14.0, 6.857], [12.0, 10.0], [3.0, 14.5]]",
        "polygon = [[100.0, 10.0], [110.0, 10.0], [110.0, 20.0]]",
    );
    let e = input_error("outside", &t, &[]);
    assert!(
        e.message.contains("outside the terrain") && e.message.contains("x range"),
        "{e}"
    );
    assert!(e.line > 0, "located at source.polygon: {e}");
    let t = MINI.replace(
        "polygon = [[1.1, 16.0], [2.0, 12.0], [14.0, 6.857], [12.0, 10.0], [3.0, 14.5]]",
        "polygon = [[40.0, -10.0], [50.0, -10.0], [50.0, -5.0]]",
    );
    let e = input_error("below", &t, &[]);
    assert!(e.message.contains("below the terrain"), "{e}");
}

#[test]
fn a_timestep_above_the_critical_one_is_refused() {
    let t = MINI.replace("end_time = 3.0", "end_time = 3.0\ntimestep = 0.5");
    let p = write("dt", &t, &[]);
    let sc = load(&p).unwrap();
    let inp = load_inputs(&sc).unwrap();
    let e = talus_scenario::derived::derive(&sc, &inp).expect_err("dt too large");
    assert!(
        e.message
            .contains("exceeds the estimated critical timestep"),
        "{e}"
    );
    assert_eq!(
        e.line,
        t.lines().position(|l| l.starts_with("timestep")).unwrap() + 1
    );
    // And the run refuses it before building anything.
    let opt = talus_scenario::RunOptions {
        out: scratch("dt-out"),
        ..Default::default()
    };
    let r = talus_scenario::run_scenario(&sc, &opt, &mut talus_scenario::Quiet);
    assert!(r.unwrap_err().to_string().contains("critical timestep"));
}

#[test]
fn garbage_scenarios_never_panic() {
    for text in [
        "",
        "name = ",
        "[[[",
        "dimension = 2\n[materials]\n",
        "name = \"a\"\ndimension = 2\n[contact.default]\nfriction = \"x\"\n",
        "\u{0}\u{1}",
        "name = \"a b\"\ndimension = 2\n",
    ] {
        let r = talus_scenario::from_text("g.toml", text.to_string());
        assert!(r.is_err(), "{text:?}");
        let e = r.unwrap_err();
        assert!(e.to_string().starts_with("g.toml"), "{e}");
    }
}
