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
    assert_eq!(sc.table.get(rock, bed).normal, sc.table.get(rock, rock).normal);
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
    assert!(s.starts_with(&format!("s.toml:{}:1:", e.line)) && s.contains("densty = 2000.0"), "{s}");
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
    let e = err(&mini_with("materials = [\"rock\", \"bed\"]", "materials = [\"rock\", \"bedrock\"]"));
    assert!(e.message.contains("contact.pair[0].materials[1]") && e.message.contains("`bedrock`"), "{e}");
    // No friction anywhere.
    let e = err(&mini_with("friction = 0.5\n", ""));
    assert!(e.message.contains("missing `friction`"), "{e}");
}

#[test]
fn reserved_sections_are_refused_with_the_reason() {
    let e = err(&format!("{MINI}\n[bonds]\nmodel = \"linearpbond\"\n"));
    assert!(e.message.contains("not yet available"), "{e}");
    assert!(e.line > 0);
    let e = err(&format!("{MINI}\n[trigger.earthquake]\nrecord = \"q.AT2\"\n"));
    assert!(e.message.contains("earthquake") && e.message.contains("not yet"), "{e}");
    let e = err(&mini_with("[terrain]", "[terrain]\nraster = \"dem.asc\""));
    assert!(e.message.contains("rasters are not yet supported"), "{e}");
    let e = err(&mini_with("seed = 3", "seed = 3\nmethod = \"deposition\""));
    assert!(e.message.contains("not yet available"), "{e}");
    let e = err(&format!("{MINI}\n[[trigger.events]]\ntime = 1.0\nbond_strength_factor = 0.5\n"));
    assert!(e.message.contains("needs bonds"), "{e}");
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
    let e = err(&mini_with("kratio = 1.5", "kratio = 1.5\nkn = 1e6\nks = 1e6"));
    assert!(e.message.contains("give only one of `emod`, `kn`"), "{e}");
    // An event that changes nothing.
    let e = err(&format!("{MINI}\n[[trigger.events]]\ntime = 1.0\n"));
    assert!(e.message.contains("changes nothing"), "{e}");
    // Gravity with the wrong number of components.
    let e = err(&mini_with("dimension = 2", "dimension = 2\ngravity = [0.0, 0.0, -9.81]"));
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
    let e = err(&format!("{MINI}\n[[trigger.events]]\non = \"peak_base_acceleration\"\nfriction = 0.2\n"));
    assert!(e.message.contains("needs earthquake loading"), "{e}");
}

#[test]
fn json_schema_documents_fields_and_forbids_unknown_keys() {
    let s: serde_json::Value = serde_json::from_str(&talus_scenario::json_schema()).unwrap();
    assert_eq!(s["additionalProperties"], serde_json::json!(false));
    let text = s.to_string();
    assert!(text.contains("kg/m³"), "density unit in the schema");
    assert!(text.to_lowercase().contains("effective modulus"), "emod documented");
    for key in ["materials", "contact", "terrain", "source", "build", "run", "trigger", "monitors", "output", "bonds"] {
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
        assert!(d.ball_count > 100 && d.critical_timestep_s > 0.0, "{}: {d:?}", f.display());
    }
    let text = std::fs::read_to_string(root().join("examples/2d/taihongcun-idealised.toml")).unwrap();
    assert_eq!(text, talus_scenario::defaults::DEFAULT_SCENARIO, "the embedded default is the example file");
}
