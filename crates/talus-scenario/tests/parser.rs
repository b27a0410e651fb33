//! The scenario parser and validation: located errors with suggestions, reserved sections,
//! the JSON schema, and every shipped example.

mod common;
use common::*;
use talus_scenario::{from_text, ScenarioError};

fn err(text: &str) -> ScenarioError {
    from_text("s.toml", text.to_string()).expect_err("should be refused")
}

/// Replaces the first occurrence of `a` in MINI by `b`.
fn mini_with(a: &str, b: &str) -> String {
    assert!(MINI.contains(a), "{a}");
    MINI.replacen(a, b, 1)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn mini_is_valid() {
    let sc = from_text("s.toml", MINI.to_string()).unwrap();
    assert_eq!(sc.dimension, 2);
    assert_eq!(sc.materials.len(), 3);
    assert_eq!(sc.layers.len(), 1);
    // Pair override: friction only; stiffness inherited from the default.
    let rock = sc.material_index("rock").unwrap();
    let bed = sc.material_index("bed").unwrap();
    assert_eq!(sc.table.get(rock, bed).friction, 0.35);
    assert_eq!(sc.table.get(rock, rock).friction, 0.5);
    assert_eq!(
        sc.table.get(rock, bed).normal,
        sc.table.get(rock, rock).normal
    );
    assert_eq!(sc.gravity, [0.0, -9.81, 0.0]);
}

#[test]
fn unknown_key_is_located_and_the_nearest_key_suggested() {
    let t = mini_with("density = 2000.0", "densty = 2000.0");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "densty"), "{e}");
    assert_eq!(e.col, 1);
    assert!(e.message.contains("unknown field `densty`"), "{e}");
    assert_eq!(e.hint.as_deref(), Some("did you mean `density`?"));
    let s = e.to_string();
    assert!(
        s.starts_with(&format!("s.toml:{}:1:", e.line)) && s.contains("densty = 2000.0"),
        "{s}"
    );
    // A top-level typo.
    let e = err(&mini_with("[build]", "[biuld]"));
    assert_eq!(e.hint.as_deref(), Some("did you mean `build`?"), "{e}");
}

#[test]
fn unknown_value_and_wrong_type_are_located() {
    let t = mini_with("seed = 3", "seed = 3\ndistribution = \"lognorml\"");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "lognorml"), "{e}");
    assert_eq!(e.hint.as_deref(), Some("did you mean `lognormal`?"), "{e}");
    let t = mini_with("end_time = 3.0", "end_time = \"long\"");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "\"long\""), "{e}");
    assert!(e.message.contains("expected"), "{e}");
}

#[test]
fn missing_or_misnamed_materials_are_refused() {
    let t = mini_with("material = \"rock\"", "material = \"rok\"");
    let e = err(&t);
    assert_eq!(e.line, line_of(&t, "\"rok\""), "{e}");
    assert!(e.message.contains("material `rok` is not defined"), "{e}");
    assert_eq!(e.hint.as_deref(), Some("did you mean `rock`?"));
    // A wall material given to balls: no density.
    let e = err(&mini_with("material = \"rock\"", "material = \"bed\""));
    assert!(e.message.contains("has no density"), "{e}");
    // A pair naming an unknown material.
    let e = err(&mini_with(
        "materials = [\"rock\", \"bed\"]",
        "materials = [\"rock\", \"bedrock\"]",
    ));
    assert!(
        e.message.contains("contact.pair[0].materials[1]") && e.message.contains("`bedrock`"),
        "{e}"
    );
    // No friction anywhere.
    let e = err(&mini_with("friction = 0.5\n", ""));
    assert!(e.message.contains("missing `friction`"), "{e}");
}

#[test]
fn reserved_sections_are_refused_with_the_reason() {
    let e = err(&format!("{MINI}\n[joints]\nmodel = \"smoothjoint\"\n"));
    assert!(e.message.contains("not yet available"), "{e}");
    assert!(e.line > 0);
    let e = err(&mini_with("[terrain]", "[terrain]\nraster = \"dem.asc\""));
    assert!(e.message.contains("rasters are not yet supported"), "{e}");
    let e = err(&mini_with("seed = 3", "seed = 3\nmethod = \"deposition\""));
    assert!(e.message.contains("not yet available"), "{e}");
    let e = err(&format!(
        "{MINI}\n[[trigger.events]]\ntime = 1.0\nbond_strength_factor = 0.5\n"
    ));
    assert!(e.message.contains("not yet available"), "{e}");
}

#[test]
fn inconsistent_choices_are_refused() {
    // Two terrain sources.
    let e = err(&mini_with("[terrain]", "[terrain]\ncsv = \"p.csv\""));
    assert!(e.message.contains("give only one of"), "{e}");
    // 3D with a 2D polygon source and profile.
    let e = err(&mini_with("dimension = 2", "dimension = 3"));
    assert!(e.message.contains("3D model needs a triangle mesh"), "{e}");
    // Bad dimension.
    let e = err(&mini_with("dimension = 2", "dimension = 4"));
    assert!(e.message.contains("expected 2 or 3"), "{e}");
    // Porosity that cannot be packed.
    let e = err(&mini_with("seed = 3", "seed = 3\nporosity = 0.05"));
    assert!(e.message.contains("random close packing"), "{e}");
    // Both stiffness forms.
    let e = err(&mini_with(
        "kratio = 1.5",
        "kratio = 1.5\nkn = 1e6\nks = 1e6",
    ));
    assert!(e.message.contains("give only one of `emod`, `kn`"), "{e}");
    // An event that changes nothing.
    let e = err(&format!("{MINI}\n[[trigger.events]]\ntime = 1.0\n"));
    assert!(e.message.contains("changes nothing"), "{e}");
    // Gravity with the wrong number of components.
    let e = err(&mini_with(
        "dimension = 2",
        "dimension = 2\ngravity = [0.0, 0.0, -9.81]",
    ));
    assert!(e.message.contains("expected 2 components"), "{e}");
    // Unknown group.
    let e = err(&mini_with("group = \"top\"", "group = \"tpo\""));
    assert_eq!(e.hint.as_deref(), Some("did you mean `top`?"), "{e}");
}

#[test]
fn events_are_validated_and_resolved() {
    let t = format!("{MINI}\n[[trigger.events]]\nname = \"strength loss\"\ntime = 0.5\npairs = [[\"rock\", \"bed\"]]\nfriction = 0.2\n\n[[trigger.events]]\non = \"peak_kinetic_energy\"\nlocal_damping = 0.1\n");
    let sc = from_text("s.toml", t).unwrap();
    assert_eq!(sc.events.len(), 2);
    assert_eq!(sc.events[0].friction, Some(0.2));
    assert_eq!(sc.events[0].pairs.as_ref().unwrap().len(), 1);
    let e = err(&format!(
        "{MINI}\n[[trigger.events]]\non = \"peak_base_acceleration\"\nfriction = 0.2\n"
    ));
    assert!(e.message.contains("needs earthquake loading"), "{e}");
}

#[test]
fn earthquakes_are_validated_and_resolved() {
    use talus_scenario::schema::QuakeMode;
    use talus_seismic::{Band, Component, Orientation};
    let q = "[trigger.earthquake]\nrecord = \"q.AT2\"\ncomponent = \"ew\"\nazimuth = 120.0\nwindow = [1.0, 9.0]\ntarget_pga = 2.5\nbaseline_order = 1\nband = [0.1, 20.0]\nstart_time = 0.5\nmode = \"base_acceleration\"\n";
    let t = format!("{MINI}\n[[trigger.events]]\non = \"peak_base_acceleration\"\ndelay = 0.2\nfriction = 0.2\n\n{q}");
    let sc = from_text("s.toml", t).unwrap();
    let e = sc.earthquake.as_ref().unwrap();
    assert_eq!(e.files.len(), 1);
    assert_eq!(e.files[0].component, Component::Ew);
    assert!(e.files[0].path.ends_with("q.AT2"));
    assert_eq!(
        e.process.orientation,
        Orientation::Project2d { azimuth_deg: 120.0 }
    );
    assert_eq!(e.process.window, Some((1.0, 9.0)));
    assert_eq!(e.process.target_pga, [Some(2.5), Some(2.5), None]);
    assert_eq!(e.process.baseline_order, Some(1));
    assert_eq!(
        e.process.filter.unwrap().band,
        Band::BandPass {
            low: 0.1,
            high: 20.0
        }
    );
    assert_eq!(e.process.filter.unwrap().order, 4);
    assert_eq!((e.start_time, e.mode), (0.5, QuakeMode::BaseAcceleration));
    assert_eq!(sc.events.len(), 1);
    // Refusals, located.
    let e = err(&format!("{MINI}\n[trigger.earthquake]\nmode = \"walls\"\n"));
    assert!(e.message.contains("needs a record"), "{e}");
    let e = err(&format!(
        "{MINI}\n[trigger.earthquake]\nrecord = \"q.AT2\"\new = \"e.AT2\"\n"
    ));
    assert!(e.message.contains("not both"), "{e}");
    let e = err(&format!(
        "{MINI}\n[trigger.earthquake]\nrecord = \"q.AT2\"\nx_azimuth = 10.0\n"
    ));
    assert!(e.message.contains("3D models"), "{e}");
    let e = err(&format!(
        "{MINI}\n[trigger.earthquake]\nrecord = \"q.AT2\"\nband = [5.0, 1.0]\n"
    ));
    assert!(e.message.contains("low < high") && e.line > 0, "{e}");
    let e = err(&format!(
        "{MINI}\n[trigger.earthquake]\nrecord = \"q.AT2\"\nmode = \"shake\"\n"
    ));
    assert!(e.line > 0, "{e}");
    // Three components and open band edges.
    let sc = from_text("s.toml", format!("{MINI}\n[trigger.earthquake]\new = \"e.AT2\"\nns = \"n.AT2\"\nud = \"u.AT2\"\nband = [0.0, 10.0]\nunit = \"cm/s2\"\n")).unwrap();
    let e = sc.earthquake.unwrap();
    assert_eq!(
        e.files.iter().map(|f| f.component).collect::<Vec<_>>(),
        vec![Component::Ew, Component::Ns, Component::Ud]
    );
    assert_eq!(e.process.filter.unwrap().band, Band::LowPass { fc: 10.0 });
    assert_eq!(e.mode, QuakeMode::Walls);
}

#[test]
fn bonds_are_validated_and_resolved() {
    use talus_core::bonds::BondModel;
    let t = format!("{MINI}\n[bonds]\ngap = 0.01\n[[bonds.pair]]\nmaterials = [\"rock\", \"rock\"]\nmodel = \"parallel\"\nemod = 1e7\nkratio = 1.5\nten = 1e5\ncoh = 1e5\nfa = 30.0\nten_sd = 1e4\n[[bonds.pair]]\nmodel = \"parallel\"\nradius_factor = 1.0\nkn = 1e8\nks = 5e7\nn_strength = 2e5\ns_strength = 3e5\n[[bonds.pair]]\nmaterials = [\"soft\", \"rock\"]\nmodel = \"contact\"\ntensile_force = 100.0\nshear_force = 200.0\n");
    let sc = from_text("s.toml", t).unwrap();
    let b = sc.bonds.as_ref().unwrap();
    assert_eq!((b.gap, b.seed, b.rules.len()), (0.01, 3, 3));
    let rock = sc.material_index("rock").unwrap();
    assert_eq!(b.rules[0].materials, Some((rock, rock)));
    assert_eq!(b.rules[0].scatter.ten_sd, 1e4);
    match &b.rules[1].model {
        // PFC4: constant shear strength → c̄ = τ̄_c, φ̄ = 0.
        BondModel::Parallel(p) => assert_eq!((p.ten, p.coh, p.fa), (2e5, 3e5, 0.0)),
        m => panic!("{m:?}"),
    }
    assert!(b.rules[1].materials.is_none());
    assert!(matches!(b.rules[2].model, BondModel::Contact(c) if c.tensile_force == 100.0));
    let e = err(&format!("{MINI}\n[bonds]\n[[bonds.pair]]\nmodel = \"contact\"\ntensile_force = 1.0\nshear_force = 1.0\nten = 5.0\n"));
    assert!(
        e.message.contains("parallel-bond parameter") && e.line > 0,
        "{e}"
    );
    let e = err(&format!(
        "{MINI}\n[bonds]\n[[bonds.pair]]\nmodel = \"parallel\"\nten = 1.0\ncoh = 1.0\n"
    ));
    assert!(e.message.contains("stiffness"), "{e}");
}

#[test]
fn the_kobe_example_loads() {
    let sc = talus_scenario::load(root().join("examples/2d/kobe-shaken-slope.toml")).unwrap();
    let e = sc.earthquake.as_ref().unwrap();
    assert!(e.files[0].path.is_file(), "{:?}", e.files[0].path);
    assert_eq!(
        e.process.orientation,
        talus_seismic::Orientation::Project2d { azimuth_deg: 90.0 }
    );
    let (pm, _) = talus_scenario::quake::process(e).unwrap();
    let pga = pm.channels[0]
        .acc
        .iter()
        .fold(0.0f64, |m, a| m.max(a.abs()));
    // About 0.50 g before filtering; the band-pass changes it a little.
    assert!((pga / 9.80665 - 0.50).abs() < 0.05, "{pga}");
}

#[test]
fn json_schema_documents_fields_and_forbids_unknown_keys() {
    let s: serde_json::Value = serde_json::from_str(&talus_scenario::json_schema()).unwrap();
    assert_eq!(s["additionalProperties"], serde_json::json!(false));
    let text = s.to_string();
    assert!(text.contains("kg/m³"), "density unit in the schema");
    assert!(
        text.to_lowercase().contains("effective modulus"),
        "emod documented"
    );
    for key in [
        "materials",
        "contact",
        "terrain",
        "source",
        "build",
        "run",
        "trigger",
        "monitors",
        "output",
        "bonds",
    ] {
        assert!(s["properties"].get(key).is_some(), "{key} in the schema");
    }
}

#[test]
fn every_example_and_the_embedded_default_validate_with_their_files() {
    let mut files = vec![];
    for dir in ["examples/2d", "examples/3d"] {
        for e in std::fs::read_dir(root().join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 2, "a 2D and a 3D example");
    for f in &files {
        let sc = talus_scenario::load(f).unwrap_or_else(|e| panic!("{e}"));
        let inp = talus_scenario::inputs::load_inputs(&sc).unwrap_or_else(|e| panic!("{e}"));
        let d = talus_scenario::derived::derive(&sc, &inp).unwrap();
        assert!(
            d.ball_count > 100 && d.critical_timestep_s > 0.0,
            "{}: {d:?}",
            f.display()
        );
    }
    let text =
        std::fs::read_to_string(root().join("examples/2d/taihongcun-idealised.toml")).unwrap();
    assert_eq!(
        text,
        talus_scenario::defaults::DEFAULT_SCENARIO,
        "the embedded default is the example file"
    );
}
