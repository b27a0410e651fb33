//! Raw scenario → validated `Scenario`: names resolved to indices, defaults filled in,
//! every bad value refused with its location in the file.

use crate::error::{nearest, ScenarioError};
use crate::locate::{KeyPath, Source};
use crate::schema::*;
use std::path::{Path, PathBuf};
use talus_core::{ContactModel, ContactTable, Dashpot, DashpotCoefficients, NormalLaw, Stiffness};

/// A material after validation.
#[derive(Debug, Clone)]
pub struct Material {
    pub name: String,
    /// [kg/m³]; `None` for wall-only materials.
    pub density: Option<f64>,
}

/// Where the terrain comes from.
#[derive(Debug, Clone)]
pub enum TerrainSpec {
    Points(Vec<[f64; 2]>),
    Csv(PathBuf),
    Dxf(PathBuf, Option<String>),
    Stl(PathBuf),
    Obj(PathBuf),
}

/// Where the source balls come from.
#[derive(Debug, Clone)]
pub enum SourceSpec {
    Polygon(Vec<[f64; 2]>),
    PolygonCsv(PathBuf),
    Mesh(PathBuf),
    /// Top mesh, bottom mesh (`None` = the terrain).
    Between(PathBuf, Option<PathBuf>),
    Balls(PathBuf),
    Checkpoint(PathBuf),
}

impl SourceSpec {
    /// Whether the source is a body to be filled with balls.
    pub fn is_body(&self) -> bool {
        matches!(
            self,
            SourceSpec::Polygon(_)
                | SourceSpec::PolygonCsv(_)
                | SourceSpec::Mesh(_)
                | SourceSpec::Between(..)
        )
    }
}

/// A layer region.
#[derive(Debug, Clone)]
pub enum Region {
    Polygon(Vec<[f64; 2]>),
    Elevation(f64, f64),
    Depth(f64, f64),
}

#[derive(Debug, Clone)]
pub struct Layer {
    pub material: Option<u16>,
    pub group: Option<u16>,
    pub region: Region,
}

/// The packing and settling parameters.
#[derive(Debug, Clone)]
pub struct Build {
    pub seed: u64,
    pub radius: Option<(f64, f64)>,
    pub distribution: Distribution,
    pub by: DistributionBy,
    pub sigma: f64,
    pub porosity: f64,
    pub settle: bool,
    pub settle_ratio: f64,
    pub settle_damping: f64,
    pub settle_fix_rotation: bool,
    pub settle_max_steps: u64,
    pub cache: bool,
}

#[derive(Debug, Clone)]
pub struct Run {
    pub end_time: f64,
    pub timestep: Option<f64>,
    pub safety: f64,
    pub local_damping: f64,
    pub stop_ke_fraction: f64,
    pub stop_duration: f64,
}

/// When an event fires.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum When {
    Time(f64),
    On(EventKind, f64),
}

#[derive(Debug, Clone)]
pub struct Event {
    pub name: String,
    pub when: When,
    /// Material pairs the friction/dashpot changes apply to (`None`: all).
    pub pairs: Option<Vec<(u16, u16)>>,
    pub friction_factor: Option<f64>,
    pub friction: Option<f64>,
    pub local_damping: Option<f64>,
    pub damping_normal: Option<f64>,
    pub damping_shear: Option<f64>,
    pub gravity: Option<[f64; 3]>,
}

#[derive(Debug, Clone)]
pub struct Output {
    pub history_interval: f64,
    pub vtk_interval: f64,
    pub vtk: bool,
    pub figures: bool,
    pub snapshots: Vec<f64>,
}

/// A validated scenario. Paths are resolved against the scenario file's folder.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub description: Option<String>,
    pub dimension: u8,
    /// The scenario file and its text (copied into the output folder for `talus resume`).
    pub file: PathBuf,
    pub text: String,
    /// Gravity padded to three components [m/s²].
    pub gravity: [f64; 3],
    /// Unit horizontal sliding direction (2D: [±1, 0]); `None` = from the terrain.
    pub sliding_direction: Option<[f64; 2]>,
    pub materials: Vec<Material>,
    /// Group names; ball group 0 is "none", group k + 1 is `groups[k]`.
    pub groups: Vec<String>,
    pub table: ContactTable,
    pub terrain: TerrainSpec,
    pub terrain_material: u16,
    pub source: SourceSpec,
    pub source_material: u16,
    pub source_group: u16,
    pub layers: Vec<Layer>,
    pub build: Build,
    pub run: Run,
    pub events: Vec<Event>,
    /// `[trigger.earthquake]`, if any.
    pub earthquake: Option<crate::quake::Earthquake>,
    /// `[bonds]`, if any.
    pub bonds: Option<talus_core::bonds::BondSpec>,
    pub monitor_auto: bool,
    pub monitor_points: Vec<(String, [f64; 3])>,
    pub output: Output,
    /// The raw form with defaults as written (hashed for the build cache).
    pub raw: RawScenario,
}

impl Scenario {
    pub fn material_index(&self, name: &str) -> Option<u16> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|k| k as u16)
    }
    pub fn group_name(&self, g: u16) -> &str {
        if g == 0 {
            "none"
        } else {
            self.groups.get(g as usize - 1).map_or("?", |s| s.as_str())
        }
    }
}

/// Collects the first error.
struct V<'a> {
    src: &'a Source,
}

type R<T> = Result<T, ScenarioError>;

impl V<'_> {
    fn err(&self, p: &KeyPath, m: impl Into<String>) -> ScenarioError {
        self.src.error(p, m)
    }
    fn positive(&self, p: &KeyPath, v: f64) -> R<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(p, format!("expected a positive number, got {v}")))
        }
    }
    fn nonneg(&self, p: &KeyPath, v: f64) -> R<f64> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(p, format!("expected a number ≥ 0, got {v}")))
        }
    }
    fn fraction(&self, p: &KeyPath, v: f64) -> R<f64> {
        if v.is_finite() && (0.0..1.0).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(p, format!("expected a number in [0, 1), got {v}")))
        }
    }
    fn path(&self, p: &KeyPath, s: &str) -> R<PathBuf> {
        if s.trim().is_empty() {
            return Err(self.err(p, "expected a file path, got an empty string"));
        }
        let base = self.src.file.parent().unwrap_or(Path::new("."));
        Ok(base.join(s))
    }
    fn material(&self, p: &KeyPath, mats: &[Material], name: &str) -> R<u16> {
        match mats.iter().position(|m| m.name == name) {
            Some(k) => Ok(k as u16),
            None => {
                let e = self.err(
                    p,
                    format!("material `{name}` is not defined in [materials]"),
                );
                Err(match nearest(name, mats.iter().map(|m| m.name.as_str())) {
                    Some(n) => e.hint(format!("did you mean `{n}`?")),
                    None => e.hint(format!(
                        "defined: {}",
                        mats.iter()
                            .map(|m| m.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )),
                })
            }
        }
    }
    fn ball_material(&self, p: &KeyPath, mats: &[Material], name: &str) -> R<u16> {
        let k = self.material(p, mats, name)?;
        if mats[k as usize].density.is_none() {
            return Err(self
                .err(
                    p,
                    format!("material `{name}` is given to balls but has no density"),
                )
                .hint(format!(
                    "add `density = …` [kg/m³] under [materials.{name}]"
                )));
        }
        Ok(k)
    }
    fn group(&self, p: &KeyPath, groups: &[String], name: &str) -> R<u16> {
        match groups.iter().position(|g| g == name) {
            Some(k) => Ok(k as u16 + 1),
            None => {
                let e = self.err(p, format!("group `{name}` is not listed in `groups`"));
                Err(match nearest(name, groups.iter().map(|g| g.as_str())) {
                    Some(n) => e.hint(format!("did you mean `{n}`?")),
                    None => e.hint(format!(
                        "add it: groups = [{}\"{name}\"]",
                        groups
                            .iter()
                            .map(|g| format!("\"{g}\", "))
                            .collect::<String>()
                    )),
                })
            }
        }
    }
    fn polygon(&self, p: &KeyPath, pts: &[[f64; 2]]) -> R<Vec<[f64; 2]>> {
        if pts.len() < 3 {
            return Err(self.err(
                p,
                format!("a polygon needs at least 3 vertices, got {}", pts.len()),
            ));
        }
        for (k, q) in pts.iter().enumerate() {
            if !q[0].is_finite() || !q[1].is_finite() {
                return Err(self.err(&p.idx(k), "vertex is not finite"));
            }
        }
        if crate::geometry::polygon_area(pts).abs() <= 0.0 {
            return Err(self.err(p, "polygon has zero area"));
        }
        Ok(pts.to_vec())
    }
    fn vector(&self, p: &KeyPath, v: &[f64], dim: usize) -> R<[f64; 3]> {
        if v.len() != dim {
            return Err(self.err(
                p,
                format!(
                    "expected {dim} components for a {dim}D model, got {}",
                    v.len()
                ),
            ));
        }
        let mut out = [0.0; 3];
        for (k, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(self.err(&p.idx(k), "component is not finite"));
            }
            out[k] = *x;
        }
        Ok(out)
    }
    /// Exactly one of the named options is present.
    fn one_of(&self, p: &KeyPath, present: &[(&str, bool)], what: &str) -> R<usize> {
        let set: Vec<usize> = present
            .iter()
            .enumerate()
            .filter(|(_, (_, b))| *b)
            .map(|(k, _)| k)
            .collect();
        let names = present
            .iter()
            .map(|(n, _)| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ");
        match set.len() {
            1 => Ok(set[0]),
            0 => Err(self.err(p, format!("{what}: give one of {names}"))),
            _ => Err(self.err(
                &p.key(present[set[1]].0),
                format!(
                    "{what}: give only one of {names}, not both `{}` and `{}`",
                    present[set[0]].0, present[set[1]].0
                ),
            )),
        }
    }
}

/// Merges a pair's overrides onto the default: a pair that gives any stiffness (or dashpot)
/// field replaces that whole group.
fn merge(d: &RawContactModel, p: &RawContactModel) -> RawContactModel {
    let stiff = p.model.is_some()
        || p.emod.is_some()
        || p.kratio.is_some()
        || p.kn.is_some()
        || p.ks.is_some()
        || p.shear_modulus.is_some()
        || p.poisson.is_some();
    let dash = p.damping_normal.is_some()
        || p.damping_shear.is_some()
        || p.dashpot_normal.is_some()
        || p.dashpot_shear.is_some();
    let s = if stiff { p } else { d };
    let q = if dash { p } else { d };
    RawContactModel {
        materials: p.materials.clone(),
        model: s.model,
        emod: s.emod,
        kratio: s.kratio,
        kn: s.kn,
        ks: s.ks,
        shear_modulus: s.shear_modulus,
        poisson: s.poisson,
        friction: p.friction.or(d.friction),
        damping_normal: q.damping_normal,
        damping_shear: q.damping_shear,
        dashpot_normal: q.dashpot_normal,
        dashpot_shear: q.dashpot_shear,
        dashpot_mode: p.dashpot_mode.or(d.dashpot_mode),
        rolling_friction: p.rolling_friction.or(d.rolling_friction),
    }
}

fn contact_model(v: &V, p: &KeyPath, m: &RawContactModel) -> R<ContactModel> {
    let kind = m.model.unwrap_or(ModelKind::Linear);
    let normal = match kind {
        ModelKind::Linear => {
            if m.shear_modulus.is_some() || m.poisson.is_some() {
                return Err(v
                    .err(
                        &p.key(if m.shear_modulus.is_some() {
                            "shear_modulus"
                        } else {
                            "poisson"
                        }),
                        "`shear_modulus`/`poisson` belong to model = \"hertz\"",
                    )
                    .hint("set model = \"hertz\", or give `emod`/`kratio` or `kn`/`ks`"));
            }
            match v.one_of(
                p,
                &[("emod", m.emod.is_some()), ("kn", m.kn.is_some())],
                "linear stiffness",
            )? {
                0 => {
                    if m.ks.is_some() {
                        return Err(v.err(
                            &p.key("ks"),
                            "`ks` goes with `kn`, not with `emod` (use `kratio`)",
                        ));
                    }
                    let emod = v.positive(&p.key("emod"), m.emod.unwrap())?;
                    let kratio = v.positive(&p.key("kratio"), m.kratio.unwrap_or(1.0))?;
                    NormalLaw::Linear(Stiffness::Deformability { emod, kratio })
                }
                _ => {
                    if m.kratio.is_some() {
                        return Err(v.err(
                            &p.key("kratio"),
                            "`kratio` goes with `emod`, not with `kn` (give `ks`)",
                        ));
                    }
                    let kn = v.positive(&p.key("kn"), m.kn.unwrap())?;
                    let Some(ks) = m.ks else {
                        return Err(v.err(p, "`kn` needs `ks` [N/m]"));
                    };
                    let ks = v.nonneg(&p.key("ks"), ks)?;
                    NormalLaw::Linear(Stiffness::Direct { kn, ks })
                }
            }
        }
        ModelKind::Hertz => {
            for (k, b) in [
                ("emod", m.emod.is_some()),
                ("kratio", m.kratio.is_some()),
                ("kn", m.kn.is_some()),
                ("ks", m.ks.is_some()),
            ] {
                if b {
                    return Err(v.err(&p.key(k), format!("`{k}` belongs to the linear model; Hertz takes `shear_modulus` and `poisson`")));
                }
            }
            let (Some(g), Some(nu)) = (m.shear_modulus, m.poisson) else {
                return Err(v.err(
                    p,
                    "model = \"hertz\" needs `shear_modulus` [Pa] and `poisson` [-]",
                ));
            };
            let g = v.positive(&p.key("shear_modulus"), g)?;
            if !(0.0..0.5).contains(&nu) {
                return Err(v.err(
                    &p.key("poisson"),
                    format!("expected a Poisson ratio in [0, 0.5), got {nu}"),
                ));
            }
            NormalLaw::hertz_pfc(g, nu)
        }
    };
    let Some(friction) = m.friction else {
        return Err(v.err(p, "missing `friction` (Coulomb coefficient μ [-])"));
    };
    let friction = v.nonneg(&p.key("friction"), friction)?;
    let ratio = m.damping_normal.is_some() || m.damping_shear.is_some();
    let abs = m.dashpot_normal.is_some() || m.dashpot_shear.is_some();
    if ratio && abs {
        return Err(v.err(&p.key(if m.dashpot_normal.is_some() { "dashpot_normal" } else { "dashpot_shear" }), "give dashpots as critical ratios (`damping_*`) or absolute coefficients (`dashpot_*`), not both"));
    }
    let coefficients = if ratio {
        let n = v.fraction(&p.key("damping_normal"), m.damping_normal.unwrap_or(0.0))?;
        let s = v.fraction(&p.key("damping_shear"), m.damping_shear.unwrap_or(0.0))?;
        DashpotCoefficients::Ratio {
            normal: n,
            shear: s,
        }
    } else if abs {
        let n = v.nonneg(&p.key("dashpot_normal"), m.dashpot_normal.unwrap_or(0.0))?;
        let s = v.nonneg(&p.key("dashpot_shear"), m.dashpot_shear.unwrap_or(0.0))?;
        DashpotCoefficients::Absolute {
            normal: n,
            shear: s,
        }
    } else {
        DashpotCoefficients::None
    };
    let mode = m.dashpot_mode.unwrap_or(1);
    if mode > 3 {
        return Err(v.err(
            &p.key("dashpot_mode"),
            format!("expected 0, 1, 2 or 3, got {mode}"),
        ));
    }
    let mut dp = Dashpot::pfc(0.0, 0.0, mode);
    dp.coefficients = coefficients;
    let rolling = v.nonneg(
        &p.key("rolling_friction"),
        m.rolling_friction.unwrap_or(0.0),
    )?;
    let model = ContactModel::hertz(normal, friction)
        .with_dashpot(dp)
        .with_rolling(rolling);
    model.validate().map_err(|e| v.err(p, e))?;
    Ok(model)
}

/// Reads and validates a scenario file.
pub fn load(path: impl AsRef<Path>) -> Result<Scenario, ScenarioError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)
        .map_err(|e| ScenarioError::new(path, format!("cannot read the scenario: {e}")))?;
    from_text(path, text)
}

/// Validates scenario text; `file` names it in errors and anchors relative paths.
pub fn from_text(file: impl AsRef<Path>, text: String) -> Result<Scenario, ScenarioError> {
    let src = Source::new(file, text);
    let raw = crate::locate::parse(&src)?;
    validate(&src, raw)
}

fn validate(src: &Source, raw: RawScenario) -> R<Scenario> {
    let v = V { src };
    let root = KeyPath::root();
    if raw.name.is_empty()
        || !raw
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        || raw.name.starts_with('.')
    {
        return Err(v.err(&root.key("name"), format!("expected a name of letters, digits, `-`, `_` or `.` (it names the output folder), got {:?}", raw.name)));
    }
    let dim = raw.dimension;
    if dim != 2 && dim != 3 {
        return Err(v.err(
            &root.key("dimension"),
            format!("expected 2 or 3, got {dim}"),
        ));
    }
    let n = dim as usize;
    if raw.joints.is_some() {
        return Err(v
            .err(
                &root.key("joints"),
                "smooth joints are not yet available in talus; this section is reserved",
            )
            .hint("remove [joints]"));
    }
    let gravity = match &raw.gravity {
        Some(g) => v.vector(&root.key("gravity"), g, n)?,
        None => {
            let mut g = [0.0; 3];
            g[n - 1] = -9.81;
            g
        }
    };
    let sliding_direction = match &raw.sliding_direction {
        None => None,
        Some(d) => {
            let p = root.key("sliding_direction");
            let want = n - 1;
            if d.len() != want {
                return Err(v.err(
                    &p,
                    format!(
                        "expected {want} horizontal component(s) for a {dim}D model, got {}",
                        d.len()
                    ),
                ));
            }
            let (x, y) = (d[0], if n == 3 { d[1] } else { 0.0 });
            let len = (x * x + y * y).sqrt();
            if !len.is_finite() || len == 0.0 {
                return Err(v.err(&p, "expected a non-zero direction"));
            }
            Some([x / len, y / len])
        }
    };

    // Materials.
    if raw.materials.is_empty() {
        return Err(v
            .err(&root.key("materials"), "no materials defined")
            .hint("add e.g. [materials.rock] density = 2500"));
    }
    let mut materials = Vec::new();
    for (name, m) in &raw.materials {
        let p = root.key("materials").key(name);
        let density = match m.density {
            Some(d) => Some(v.positive(&p.key("density"), d)?),
            None => None,
        };
        materials.push(Material {
            name: name.clone(),
            density,
        });
    }
    if materials.len() > u16::MAX as usize {
        return Err(v.err(&root.key("materials"), "too many materials"));
    }
    let mut groups = Vec::new();
    for (k, g) in raw.groups.iter().enumerate() {
        if g.is_empty() || groups.contains(g) || g == "none" {
            return Err(v.err(
                &root.key("groups").idx(k),
                format!("group names must be non-empty, unique and not `none`, got {g:?}"),
            ));
        }
        groups.push(g.clone());
    }

    // Contact models.
    let cp = root.key("contact");
    if raw.contact.default.materials.is_some() {
        return Err(v.err(
            &cp.key("default").key("materials"),
            "`materials` belongs in [[contact.pair]], not in [contact.default]",
        ));
    }
    let base = contact_model(&v, &cp.key("default"), &raw.contact.default)?;
    let mut table = ContactTable::uniform(materials.len(), base);
    let mut seen = Vec::new();
    for (k, pr) in raw.contact.pair.iter().enumerate() {
        let p = cp.key("pair").idx(k);
        let Some(ms) = &pr.materials else {
            return Err(v.err(
                &p,
                "missing `materials = [\"a\", \"b\"]` (the pair this entry sets)",
            ));
        };
        if ms.len() != 2 {
            return Err(v.err(
                &p.key("materials"),
                format!("expected two material names, got {}", ms.len()),
            ));
        }
        let a = v.material(&p.key("materials").idx(0), &materials, &ms[0])?;
        let b = v.material(&p.key("materials").idx(1), &materials, &ms[1])?;
        let key = (a.min(b), a.max(b));
        if seen.contains(&key) {
            return Err(v.err(
                &p.key("materials"),
                format!("the pair ({}, {}) is set twice", ms[0], ms[1]),
            ));
        }
        seen.push(key);
        let m = contact_model(&v, &p, &merge(&raw.contact.default, pr))?;
        table.set(a, b, m);
    }

    // Terrain.
    let tp = root.key("terrain");
    let t = &raw.terrain;
    if t.raster.is_some() {
        return Err(v.err(&tp.key("raster"), "elevation rasters are not yet supported as terrain").hint("convert the grid to STL (talus-io Raster::to_trimesh + write_stl_binary) and use `stl`"));
    }
    let which = v.one_of(
        &tp,
        &[
            ("points", t.points.is_some()),
            ("csv", t.csv.is_some()),
            ("dxf", t.dxf.is_some()),
            ("stl", t.stl.is_some()),
            ("obj", t.obj.is_some()),
        ],
        "terrain",
    )?;
    if dim == 2 && which >= 3 {
        return Err(v.err(
            &tp.key(["points", "csv", "dxf", "stl", "obj"][which]),
            "a 2D model needs a profile: `points`, `csv` or `dxf`",
        ));
    }
    if dim == 3 && which < 3 {
        return Err(v.err(
            &tp.key(["points", "csv", "dxf", "stl", "obj"][which]),
            "a 3D model needs a triangle mesh: `stl` or `obj`",
        ));
    }
    if t.dxf_layer.is_some() && t.dxf.is_none() {
        return Err(v.err(&tp.key("dxf_layer"), "`dxf_layer` needs `dxf`"));
    }
    let terrain = match which {
        0 => {
            let pts = t.points.clone().unwrap();
            if pts.len() < 2 {
                return Err(v.err(
                    &tp.key("points"),
                    format!("a profile needs at least 2 points, got {}", pts.len()),
                ));
            }
            if pts.iter().any(|q| !q[0].is_finite() || !q[1].is_finite()) {
                return Err(v.err(&tp.key("points"), "a point is not finite"));
            }
            TerrainSpec::Points(pts)
        }
        1 => TerrainSpec::Csv(v.path(&tp.key("csv"), t.csv.as_ref().unwrap())?),
        2 => TerrainSpec::Dxf(
            v.path(&tp.key("dxf"), t.dxf.as_ref().unwrap())?,
            t.dxf_layer.clone(),
        ),
        3 => TerrainSpec::Stl(v.path(&tp.key("stl"), t.stl.as_ref().unwrap())?),
        _ => TerrainSpec::Obj(v.path(&tp.key("obj"), t.obj.as_ref().unwrap())?),
    };
    let terrain_material = v.material(&tp.key("material"), &materials, &t.material)?;

    // Source.
    let sp = root.key("source");
    let s = &raw.source;
    let which = v.one_of(
        &sp,
        &[
            ("polygon", s.polygon.is_some()),
            ("polygon_csv", s.polygon_csv.is_some()),
            ("mesh", s.mesh.is_some()),
            ("between", s.between.is_some()),
            ("balls", s.balls.is_some()),
            ("checkpoint", s.checkpoint.is_some()),
        ],
        "source body",
    )?;
    let names = [
        "polygon",
        "polygon_csv",
        "mesh",
        "between",
        "balls",
        "checkpoint",
    ];
    if dim == 2 && (which == 2 || which == 3) {
        return Err(v.err(
            &sp.key(names[which]),
            "a 2D source body is a `polygon` (or `polygon_csv`), or `balls`/`checkpoint`",
        ));
    }
    if dim == 3 && which < 2 {
        return Err(v.err(&sp.key(names[which]), "a 3D source body is a closed `mesh` or the volume `between` two meshes, or `balls`/`checkpoint`"));
    }
    let source = match which {
        0 => SourceSpec::Polygon(v.polygon(&sp.key("polygon"), s.polygon.as_ref().unwrap())?),
        1 => {
            SourceSpec::PolygonCsv(v.path(&sp.key("polygon_csv"), s.polygon_csv.as_ref().unwrap())?)
        }
        2 => SourceSpec::Mesh(v.path(&sp.key("mesh"), s.mesh.as_ref().unwrap())?),
        3 => {
            let b = s.between.as_ref().unwrap();
            let bp = sp.key("between");
            let top = v.path(&bp.key("top"), &b.top)?;
            let bottom = if b.bottom == "terrain" {
                None
            } else {
                Some(v.path(&bp.key("bottom"), &b.bottom)?)
            };
            SourceSpec::Between(top, bottom)
        }
        4 => SourceSpec::Balls(v.path(&sp.key("balls"), s.balls.as_ref().unwrap())?),
        _ => SourceSpec::Checkpoint(v.path(&sp.key("checkpoint"), s.checkpoint.as_ref().unwrap())?),
    };
    let source_material = v.ball_material(&sp.key("material"), &materials, &s.material)?;
    let source_group = match &s.group {
        Some(g) => v.group(&sp.key("group"), &groups, g)?,
        None => 0,
    };

    // Layers.
    let mut layers = Vec::new();
    for (k, l) in raw.layers.iter().enumerate() {
        let p = root.key("layers").idx(k);
        let material = match &l.material {
            Some(m) => Some(v.ball_material(&p.key("material"), &materials, m)?),
            None => None,
        };
        let group = match &l.group {
            Some(g) => Some(v.group(&p.key("group"), &groups, g)?),
            None => None,
        };
        if material.is_none() && group.is_none() {
            return Err(v.err(&p, "a layer sets `material`, `group` or both"));
        }
        let region = match v.one_of(
            &p,
            &[
                ("polygon", l.polygon.is_some()),
                ("elevation", l.elevation.is_some()),
                ("depth", l.depth.is_some()),
            ],
            "layer region",
        )? {
            0 => Region::Polygon(v.polygon(&p.key("polygon"), l.polygon.as_ref().unwrap())?),
            w => {
                let (key, [a, b]) = if w == 1 {
                    ("elevation", l.elevation.unwrap())
                } else {
                    ("depth", l.depth.unwrap())
                };
                if !(a.is_finite() && b.is_finite() && a < b) {
                    return Err(v.err(
                        &p.key(key),
                        format!("expected [min, max] with min < max [m], got [{a}, {b}]"),
                    ));
                }
                if w == 1 {
                    Region::Elevation(a, b)
                } else {
                    Region::Depth(a, b)
                }
            }
        };
        layers.push(Layer {
            material,
            group,
            region,
        });
    }

    // Build.
    let bp = root.key("build");
    let b = &raw.build;
    if b.method == Some(FillMethod::Deposition) {
        return Err(v
            .err(&bp.key("method"), "gravity deposition is not yet available")
            .hint("use method = \"expansion\""));
    }
    let radius = match b.radius {
        Some([lo, hi]) => {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                return Err(v.err(
                    &bp.key("radius"),
                    format!("expected [r_min, r_max] with 0 < r_min ≤ r_max [m], got [{lo}, {hi}]"),
                ));
            }
            Some((lo, hi))
        }
        None => None,
    };
    if source.is_body() && radius.is_none() {
        return Err(v.err(
            &bp,
            "filling the source body needs `radius = [r_min, r_max]` [m] in [build]",
        ));
    }
    let porosity = b.porosity.unwrap_or(if dim == 2 { 0.18 } else { 0.40 });
    // Loosest-to-densest random packings: discs ~0.16, spheres ~0.36 (random close packing).
    let (pmin, pmax) = if dim == 2 { (0.14, 0.6) } else { (0.35, 0.7) };
    if !(pmin..=pmax).contains(&porosity) {
        return Err(v.err(&bp.key("porosity"), format!("porosity {porosity} is outside [{pmin}, {pmax}]: denser than random close packing of {} cannot be reached without large overlaps, looser does not hold together", if dim == 2 { "discs" } else { "spheres" })));
    }
    let sigma = v.positive(&bp.key("sigma"), b.sigma.unwrap_or(0.25))?;
    let settle_ratio = v.positive(&bp.key("settle_ratio"), b.settle_ratio.unwrap_or(1e-5))?;
    let settle_damping = v.fraction(&bp.key("settle_damping"), b.settle_damping.unwrap_or(0.7))?;
    let build = Build {
        seed: b.seed.unwrap_or(1),
        radius,
        distribution: b.distribution.unwrap_or_default(),
        by: b.by.unwrap_or_default(),
        sigma,
        porosity,
        settle: b.settle.unwrap_or(true),
        settle_ratio,
        settle_damping,
        settle_fix_rotation: b.settle_fix_rotation.unwrap_or(true),
        settle_max_steps: b.settle_max_steps.unwrap_or(200_000),
        cache: b.cache.unwrap_or(true),
    };

    // Run.
    let rp = root.key("run");
    let r = &raw.run;
    let run = Run {
        end_time: v.positive(&rp.key("end_time"), r.end_time.unwrap_or(60.0))?,
        timestep: match r.timestep {
            Some(dt) => Some(v.positive(&rp.key("timestep"), dt)?),
            None => None,
        },
        safety: {
            let s = r.safety.unwrap_or(0.8);
            if !(s > 0.0 && s <= 1.0) {
                return Err(v.err(
                    &rp.key("safety"),
                    format!("expected a safety factor in (0, 1], got {s}"),
                ));
            }
            s
        },
        local_damping: v.fraction(&rp.key("local_damping"), r.local_damping.unwrap_or(0.0))?,
        stop_ke_fraction: v.fraction(
            &rp.key("stop_ke_fraction"),
            r.stop_ke_fraction.unwrap_or(0.01),
        )?,
        stop_duration: v.nonneg(&rp.key("stop_duration"), r.stop_duration.unwrap_or(2.0))?,
    };
    if r.timestep.is_some() && r.safety.is_some() {
        return Err(v.err(
            &rp.key("safety"),
            "`safety` applies to the automatic timestep; remove it or `timestep`",
        ));
    }

    // Bonds.
    let bonds = match &raw.bonds {
        Some(b) => Some(bonds(
            &v,
            &root.key("bonds"),
            b,
            &materials,
            raw.build.seed.unwrap_or(1),
        )?),
        None => None,
    };

    // Earthquake.
    let earthquake = match &raw.trigger.earthquake {
        Some(q) => Some(earthquake(
            &v,
            &root.key("trigger").key("earthquake"),
            q,
            dim,
        )?),
        None => None,
    };

    // Events.
    let mut events = Vec::new();
    for (k, e) in raw.trigger.events.iter().enumerate() {
        let p = root.key("trigger").key("events").idx(k);
        for (key, has) in [
            ("bond_strength_factor", e.bond_strength_factor.is_some()),
            ("cohesion_factor", e.cohesion_factor.is_some()),
        ] {
            if has {
                return Err(v.err(&p.key(key), format!("`{key}` (strength loss of bonds) is not yet available in scenario triggers")));
            }
        }
        let when = match v.one_of(
            &p,
            &[("time", e.time.is_some()), ("on", e.on.is_some())],
            "event",
        )? {
            0 => {
                if e.delay.is_some() {
                    return Err(v.err(
                        &p.key("delay"),
                        "`delay` goes with `on`; with `time` give the time itself",
                    ));
                }
                When::Time(v.nonneg(&p.key("time"), e.time.unwrap())?)
            }
            _ => {
                let kind = e.on.unwrap();
                if kind == EventKind::PeakBaseAcceleration && earthquake.is_none() {
                    return Err(v
                        .err(
                            &p.key("on"),
                            "`peak_base_acceleration` needs earthquake loading",
                        )
                        .hint("add [trigger.earthquake] with a record"));
                }
                When::On(kind, v.nonneg(&p.key("delay"), e.delay.unwrap_or(0.0))?)
            }
        };
        let pairs = match &e.pairs {
            None => None,
            Some(ps) => {
                let mut out = Vec::new();
                for (j, pr) in ps.iter().enumerate() {
                    let pp = p.key("pairs").idx(j);
                    if pr.len() != 2 {
                        return Err(v.err(
                            &pp,
                            format!("expected a pair of material names, got {} names", pr.len()),
                        ));
                    }
                    out.push((
                        v.material(&pp.idx(0), &materials, &pr[0])?,
                        v.material(&pp.idx(1), &materials, &pr[1])?,
                    ));
                }
                Some(out)
            }
        };
        if e.friction.is_some() && e.friction_factor.is_some() {
            return Err(v.err(
                &p.key("friction_factor"),
                "give `friction` (a residual value) or `friction_factor`, not both",
            ));
        }
        let ev = Event {
            name: e.name.clone().unwrap_or_else(|| format!("event {}", k + 1)),
            when,
            pairs,
            friction_factor: match e.friction_factor {
                Some(f) => Some(v.nonneg(&p.key("friction_factor"), f)?),
                None => None,
            },
            friction: match e.friction {
                Some(f) => Some(v.nonneg(&p.key("friction"), f)?),
                None => None,
            },
            local_damping: match e.local_damping {
                Some(f) => Some(v.fraction(&p.key("local_damping"), f)?),
                None => None,
            },
            damping_normal: match e.damping_normal {
                Some(f) => Some(v.fraction(&p.key("damping_normal"), f)?),
                None => None,
            },
            damping_shear: match e.damping_shear {
                Some(f) => Some(v.fraction(&p.key("damping_shear"), f)?),
                None => None,
            },
            gravity: match &e.gravity {
                Some(g) => Some(v.vector(&p.key("gravity"), g, n)?),
                None => None,
            },
        };
        if ev.friction_factor.is_none()
            && ev.friction.is_none()
            && ev.local_damping.is_none()
            && ev.damping_normal.is_none()
            && ev.damping_shear.is_none()
            && ev.gravity.is_none()
        {
            return Err(v.err(&p, "the event changes nothing").hint("set e.g. `friction`, `friction_factor`, `local_damping`, `damping_normal` or `gravity`"));
        }
        if ev.pairs.is_some()
            && ev.friction.is_none()
            && ev.friction_factor.is_none()
            && ev.damping_normal.is_none()
            && ev.damping_shear.is_none()
        {
            return Err(v.err(
                &p.key("pairs"),
                "`pairs` restricts friction or dashpot changes, and this event makes none",
            ));
        }
        events.push(ev);
    }

    // Monitors.
    let mut monitor_points = Vec::new();
    for (k, m) in raw.monitors.points.iter().enumerate() {
        let p = root.key("monitors").key("points").idx(k);
        if monitor_points
            .iter()
            .any(|(nm, _): &(String, [f64; 3])| nm == &m.name)
            || m.name.is_empty()
        {
            return Err(v.err(
                &p.key("name"),
                format!(
                    "monitor names must be non-empty and unique, got {:?}",
                    m.name
                ),
            ));
        }
        monitor_points.push((m.name.clone(), v.vector(&p.key("at"), &m.at, n)?));
    }

    // Output.
    let op = root.key("output");
    let o = &raw.output;
    let snapshots = match &o.snapshots {
        Some(s) => {
            for (k, t) in s.iter().enumerate() {
                v.nonneg(&op.key("snapshots").idx(k), *t)?;
            }
            s.clone()
        }
        None => (0..4).map(|k| k as f64 * 0.25 * run.end_time).collect(),
    };
    let output = Output {
        history_interval: v.positive(
            &op.key("history_interval"),
            o.history_interval.unwrap_or(0.05),
        )?,
        vtk_interval: v.nonneg(&op.key("vtk_interval"), o.vtk_interval.unwrap_or(1.0))?,
        vtk: o.vtk.unwrap_or(true),
        figures: o.figures.unwrap_or(true),
        snapshots,
    };

    Ok(Scenario {
        name: raw.name.clone(),
        description: raw.description.clone(),
        dimension: dim,
        file: src.file.clone(),
        text: src.text.clone(),
        gravity,
        sliding_direction,
        materials,
        groups,
        table,
        terrain,
        terrain_material,
        source,
        source_material,
        source_group,
        layers,
        build,
        run,
        events,
        earthquake,
        bonds,
        monitor_auto: raw.monitors.auto.unwrap_or(true),
        monitor_points,
        output,
        raw,
    })
}

fn earthquake(v: &V, p: &KeyPath, q: &RawEarthquake, dim: u8) -> R<crate::quake::Earthquake> {
    use crate::quake::{Earthquake, QuakeFile};
    use talus_seismic::{Band, Butterworth, Component, Orientation, Padding, ProcessOptions, Unit};
    let mut files = Vec::new();
    if let Some(r) = &q.record {
        for key in ["ew", "ns", "ud"] {
            let has = match key {
                "ew" => q.ew.is_some(),
                "ns" => q.ns.is_some(),
                _ => q.ud.is_some(),
            };
            if has {
                return Err(v.err(&p.key(key), format!("give `record` (with `component`) or the component files `ew`/`ns`/`ud`, not both `record` and `{key}`")));
            }
        }
        let c = match q.component.unwrap_or(RecordComponent::Ew) {
            RecordComponent::Ew => Component::Ew,
            RecordComponent::Ns => Component::Ns,
            RecordComponent::Ud => Component::Ud,
        };
        files.push(QuakeFile {
            component: c,
            path: v.path(&p.key("record"), r)?,
        });
    } else {
        if q.component.is_some() {
            return Err(v.err(&p.key("component"), "`component` goes with `record`"));
        }
        for (key, c, f) in [
            ("ew", Component::Ew, &q.ew),
            ("ns", Component::Ns, &q.ns),
            ("ud", Component::Ud, &q.ud),
        ] {
            if let Some(f) = f {
                files.push(QuakeFile {
                    component: c,
                    path: v.path(&p.key(key), f)?,
                });
            }
        }
        if files.is_empty() {
            return Err(v.err(p, "an earthquake needs a record: `record = \"file.AT2\"` (with `component`), or `ew`, `ns`, `ud` files"));
        }
    }
    let opt = |key: &str, x: Option<f64>| -> R<Option<f64>> {
        match x {
            Some(x) => Ok(Some(v.positive(&p.key(key), x)?)),
            None => Ok(None),
        }
    };
    let dt = opt("dt", q.dt)?;
    let resample_dt = opt("resample_dt", q.resample_dt)?;
    let window = match q.window {
        Some([a, b]) => {
            if !(a.is_finite() && b.is_finite() && a >= 0.0 && a < b) {
                return Err(v.err(
                    &p.key("window"),
                    format!("expected [t0, t1] with 0 ≤ t0 < t1 [s], got [{a}, {b}]"),
                ));
            }
            Some((a, b))
        }
        None => None,
    };
    let h = opt("target_pga", q.target_pga)?;
    let vert = opt("target_pga_vertical", q.target_pga_vertical)?;
    let angle = |key: &str, x: f64| -> R<f64> {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(v.err(
                &p.key(key),
                format!("expected an azimuth in degrees, got {x}"),
            ))
        }
    };
    let orientation = if dim == 2 {
        if q.x_azimuth.is_some() {
            return Err(v.err(
                &p.key("x_azimuth"),
                "`x_azimuth` is for 3D models; a 2D model uses `azimuth` (the direction of +x)",
            ));
        }
        Orientation::Project2d {
            azimuth_deg: angle("azimuth", q.azimuth.unwrap_or(90.0))?,
        }
    } else {
        if q.azimuth.is_some() {
            return Err(v.err(
                &p.key("azimuth"),
                "`azimuth` is for 2D models; a 3D model uses `x_azimuth` (the azimuth of model +x)",
            ));
        }
        Orientation::Rotate3d {
            x_azimuth_deg: angle("x_azimuth", q.x_azimuth.unwrap_or(90.0))?,
        }
    };
    let filter = match q.band {
        Some([lo, hi]) => {
            if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi >= 0.0)
                || (lo > 0.0 && hi > 0.0 && lo >= hi)
                || (lo == 0.0 && hi == 0.0)
            {
                return Err(v.err(&p.key("band"), format!("expected [low, high] [Hz] with 0 ≤ low < high (0 for an open edge), got [{lo}, {hi}]")));
            }
            let band = if lo == 0.0 {
                Band::LowPass { fc: hi }
            } else if hi == 0.0 {
                Band::HighPass { fc: lo }
            } else {
                Band::BandPass { low: lo, high: hi }
            };
            let order = q.filter_order.unwrap_or(4);
            if !(1..=8).contains(&order) {
                return Err(v.err(
                    &p.key("filter_order"),
                    format!("expected a Butterworth order in 1..=8, got {order}"),
                ));
            }
            Some(Butterworth { band, order })
        }
        None => {
            if q.filter_order.is_some() {
                return Err(v.err(&p.key("filter_order"), "`filter_order` goes with `band`"));
            }
            None
        }
    };
    if let Some(b) = q.baseline_order {
        if b > 6 {
            return Err(v.err(
                &p.key("baseline_order"),
                format!("expected a polynomial order in 0..=6, got {b}"),
            ));
        }
    }
    let unit = q.unit.map(|u| match u {
        RecordUnit::G => Unit::G,
        RecordUnit::MPerS2 => Unit::MPerS2,
        RecordUnit::CmPerS2 => Unit::CmPerS2,
    });
    let process = ProcessOptions {
        resample_dt,
        window,
        target_pga: [h, h, vert],
        orientation,
        baseline_order: q.baseline_order,
        filter,
        // Keep the zero pads: the output grows and starts at rest.
        filter_padding: Padding::ZeroKeep,
    };
    Ok(Earthquake {
        files,
        unit,
        dt,
        process,
        start_time: v.nonneg(&p.key("start_time"), q.start_time.unwrap_or(0.0))?,
        mode: q.mode.unwrap_or_default(),
    })
}

fn bonds(
    v: &V,
    p: &KeyPath,
    b: &RawBonds,
    materials: &[Material],
    seed: u64,
) -> R<talus_core::bonds::BondSpec> {
    use talus_core::bonds::{BondModel, BondRule, BondSpec, StrengthScatter};
    use talus_core::contact::bond::{
        BondStiffness, ContactBondParams, ParallelBondParams, Pfc4ParallelBond,
    };
    if b.pair.is_empty() {
        return Err(v.err(&p.key("pair"), "give at least one `[[bonds.pair]]`"));
    }
    let mut rules = Vec::new();
    for (k, r) in b.pair.iter().enumerate() {
        let pp = p.key("pair").idx(k);
        let mats = match &r.materials {
            None => None,
            Some(ms) if ms.len() == 2 => Some((
                v.material(&pp.key("materials").idx(0), materials, &ms[0])?,
                v.material(&pp.key("materials").idx(1), materials, &ms[1])?,
            )),
            Some(ms) => {
                return Err(v.err(
                    &pp.key("materials"),
                    format!("expected two material names, got {}", ms.len()),
                ))
            }
        };
        let need = |key: &str, x: Option<f64>| -> R<f64> {
            match x {
                Some(x) => v.positive(&pp.key(key), x),
                None => Err(v.err(&pp, format!("missing `{key}`"))),
            }
        };
        let forbid = |keys: &[(&str, bool)], why: &str| -> R<()> {
            match keys.iter().find(|(_, has)| *has) {
                Some((key, _)) => Err(v.err(&pp.key(key), format!("`{key}` {why}"))),
                None => Ok(()),
            }
        };
        let pfc4 = r.radius_factor.is_some() || r.n_strength.is_some() || r.s_strength.is_some();
        let model = match r.model {
            BondKind::Contact => {
                forbid(&[("rmul", r.rmul.is_some()), ("emod", r.emod.is_some()), ("kratio", r.kratio.is_some()), ("kn", r.kn.is_some()), ("ks", r.ks.is_some()), ("ten", r.ten.is_some()), ("coh", r.coh.is_some()), ("fa", r.fa.is_some()), ("mcf", r.mcf.is_some()), ("radius_factor", r.radius_factor.is_some()), ("n_strength", r.n_strength.is_some()), ("s_strength", r.s_strength.is_some())], "is a parallel-bond parameter; a contact bond takes `tensile_force` and `shear_force`")?;
                BondModel::Contact(ContactBondParams {
                    tensile_force: need("tensile_force", r.tensile_force)?,
                    shear_force: need("shear_force", r.shear_force)?,
                })
            }
            BondKind::Parallel if pfc4 => {
                forbid(&[("rmul", r.rmul.is_some()), ("emod", r.emod.is_some()), ("kratio", r.kratio.is_some()), ("ten", r.ten.is_some()), ("coh", r.coh.is_some()), ("fa", r.fa.is_some()), ("mcf", r.mcf.is_some()), ("tensile_force", r.tensile_force.is_some()), ("shear_force", r.shear_force.is_some())], "does not go with the PFC4 form (`radius_factor`, `kn`, `ks`, `n_strength`, `s_strength`)")?;
                BondModel::Parallel(ParallelBondParams::from(Pfc4ParallelBond {
                    radius_factor: need("radius_factor", r.radius_factor)?,
                    kn: need("kn", r.kn)?,
                    ks: need("ks", r.ks)?,
                    n_strength: need("n_strength", r.n_strength)?,
                    s_strength: need("s_strength", r.s_strength)?,
                }))
            }
            BondKind::Parallel => {
                forbid(
                    &[
                        ("tensile_force", r.tensile_force.is_some()),
                        ("shear_force", r.shear_force.is_some()),
                    ],
                    "is a contact-bond parameter",
                )?;
                let stiffness = match (r.emod, r.kratio, r.kn, r.ks) {
                    (Some(e), Some(kr), None, None) => BondStiffness::Deformability { emod: v.positive(&pp.key("emod"), e)?, kratio: v.positive(&pp.key("kratio"), kr)? },
                    (None, None, Some(kn), Some(ks)) => BondStiffness::PerArea { kn: v.positive(&pp.key("kn"), kn)?, ks: v.positive(&pp.key("ks"), ks)? },
                    _ => return Err(v.err(&pp, "a parallel bond's stiffness: give `emod` + `kratio`, or `kn` + `ks` [Pa/m]")),
                };
                let pb = ParallelBondParams {
                    rmul: v.positive(&pp.key("rmul"), r.rmul.unwrap_or(1.0))?,
                    stiffness,
                    ten: need("ten", r.ten)?,
                    coh: need("coh", r.coh)?,
                    fa: v.nonneg(&pp.key("fa"), r.fa.unwrap_or(0.0))?,
                    mcf: v.nonneg(&pp.key("mcf"), r.mcf.unwrap_or(1.0))?,
                };
                pb.validate().map_err(|e| v.err(&pp, e))?;
                BondModel::Parallel(pb)
            }
        };
        let scatter = StrengthScatter {
            ten_sd: v.nonneg(&pp.key("ten_sd"), r.ten_sd.unwrap_or(0.0))?,
            coh_sd: v.nonneg(&pp.key("coh_sd"), r.coh_sd.unwrap_or(0.0))?,
        };
        rules.push(BondRule {
            materials: mats,
            groups: None,
            model,
            scatter,
        });
    }
    Ok(BondSpec {
        rules,
        gap: v.nonneg(&p.key("gap"), b.gap.unwrap_or(0.0))?,
        seed: b.seed.unwrap_or(seed),
    })
}
