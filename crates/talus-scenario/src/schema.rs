//! The raw scenario file: serde types that mirror the TOML one to one, every field documented
//! with its unit. Unknown keys are errors (`deny_unknown_fields`); values are checked in
//! `validate`, which also fills in the defaults that depend on the dimension.
//!
//! Conventions: SI units (m, s, kg, Pa, N); 2D models live in the x–y plane with y up and
//! discs of unit thickness (1 m); 3D models have z up. Paths are relative to the scenario file.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A talus scenario: one landslide run, from terrain and source body to deposit.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Name of the run; outputs go to `talus-out/<name>` unless `--out` is given.
    /// Letters, digits, `-`, `_` and `.` only.
    pub name: String,
    /// What the scenario models, and how it departs from the real case (printed at start).
    #[serde(default)]
    pub description: Option<String>,
    /// 2 (discs of unit thickness in the x–y plane, y up) or 3 (spheres, z up).
    pub dimension: u8,
    /// Gravitational acceleration vector [m/s²]. Default `[0, -9.81]` (2D) or `[0, 0, -9.81]` (3D).
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
    /// Horizontal sliding direction used for front/rear, monitors and travel distances
    /// (2D: `[1]` or `[-1]`; 3D: `[dx, dy]`, normalised). Default: downslope of the terrain
    /// under the source body.
    #[serde(default)]
    pub sliding_direction: Option<Vec<f64>>,
    /// Materials by name. Ball materials need a `density`; wall materials need none.
    pub materials: BTreeMap<String, RawMaterial>,
    /// Names of ball groups (layers, regions) that `source.group` and `[[layers]]` may use.
    #[serde(default)]
    pub groups: Vec<String>,
    /// Contact models and parameters per material pair.
    pub contact: RawContact,
    /// The terrain: fixed walls the balls slide on.
    pub terrain: RawTerrain,
    /// The source body: where the balls come from.
    pub source: RawSource,
    /// Material layers assigned after settling, in order (a later layer overrides an earlier one).
    #[serde(default)]
    pub layers: Vec<RawLayer>,
    /// Building the model: fill, settle, cache (the PFC workflow).
    #[serde(default)]
    pub build: RawBuild,
    /// Run control: timestep, end time, stop criterion, damping.
    #[serde(default)]
    pub run: RawRun,
    /// What sets the slide off, and when.
    #[serde(default)]
    pub trigger: RawTrigger,
    /// Monitored balls.
    #[serde(default)]
    pub monitors: RawMonitors,
    /// Outputs: histories, VTK, figures.
    #[serde(default)]
    pub output: RawOutput,
    /// Bonds (parallel or contact bonds per material pair), installed after settling.
    #[serde(default)]
    pub bonds: Option<RawBonds>,
    /// Reserved for smooth joints: not yet available, rejected.
    #[serde(default)]
    pub joints: Option<serde_json::Value>,
}

/// A material.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawMaterial {
    /// Particle (grain) density [kg/m³]; required for materials given to balls. 2D discs have
    /// the mass of a disc 1 m thick.
    #[serde(default)]
    pub density: Option<f64>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
}

/// Contact models: `default` applies to every pair, `[[contact.pair]]` entries override it.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawContact {
    /// Parameters for every material pair not listed in `pair` (and the base that pairs
    /// override field by field).
    pub default: RawContactModel,
    /// Overrides for particular pairs (ball–ball or ball–wall): set `materials = [a, b]`.
    #[serde(default)]
    pub pair: Vec<RawContactModel>,
}

/// Contact-model family.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// PFC `linear` (with `rolling_friction` > 0 it is `rrlinear`).
    Linear,
    /// Simplified Hertz–Mindlin (no slip).
    Hertz,
}

/// Parameters of one contact model. Give the stiffness one way: `emod` + `kratio`
/// (deformability method), or `kn` + `ks`; for Hertz, `shear_modulus` + `poisson`.
/// Give dashpots as critical ratios (`damping_normal`, `damping_shear`) or absolute
/// coefficients (`dashpot_normal`, `dashpot_shear`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawContactModel {
    /// The two materials of the pair (only in `[[contact.pair]]`).
    #[serde(default)]
    pub materials: Option<Vec<String>>,
    /// `linear` (default) or `hertz`.
    #[serde(default)]
    pub model: Option<ModelKind>,
    /// Effective modulus E* of the deformability method [Pa]: k_n = A E*/L.
    #[serde(default)]
    pub emod: Option<f64>,
    /// Normal-to-shear stiffness ratio κ* = k_n/k_s [-] (with `emod`).
    #[serde(default)]
    pub kratio: Option<f64>,
    /// Normal stiffness of the pair [N/m] (with `ks`).
    #[serde(default)]
    pub kn: Option<f64>,
    /// Shear stiffness of the pair [N/m] (with `kn`).
    #[serde(default)]
    pub ks: Option<f64>,
    /// Hertz shear modulus G [Pa].
    #[serde(default)]
    pub shear_modulus: Option<f64>,
    /// Hertz Poisson ratio ν [-].
    #[serde(default)]
    pub poisson: Option<f64>,
    /// Coulomb friction coefficient μ [-].
    #[serde(default)]
    pub friction: Option<f64>,
    /// Normal dashpot, critical damping ratio β_n [-].
    #[serde(default)]
    pub damping_normal: Option<f64>,
    /// Shear dashpot, critical damping ratio β_s [-].
    #[serde(default)]
    pub damping_shear: Option<f64>,
    /// Normal dashpot, absolute coefficient c_n [N·s/m].
    #[serde(default)]
    pub dashpot_normal: Option<f64>,
    /// Shear dashpot, absolute coefficient c_s [N·s/m].
    #[serde(default)]
    pub dashpot_shear: Option<f64>,
    /// PFC `dp_mode` 0–3: 0 full, 1 no-tension normal (default), 2 slip-limited shear, 3 both.
    #[serde(default)]
    pub dashpot_mode: Option<u8>,
    /// Rolling-resistance coefficient μ_r [-] (PFC `rrlinear`; 0 = off).
    #[serde(default)]
    pub rolling_friction: Option<f64>,
}

/// The terrain. 2D: a polyline given inline (`points`), from a CSV profile (`csv`) or from
/// DXF polylines (`dxf`). 3D: a triangle mesh from STL (ASCII or binary) or OBJ. Exactly one.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawTerrain {
    /// 2D polyline vertices `[[x, y], …]` [m].
    #[serde(default)]
    pub points: Option<Vec<[f64; 2]>>,
    /// 2D profile CSV, one `x,y` point per line [m].
    #[serde(default)]
    pub csv: Option<String>,
    /// 2D: ASCII DXF file; its LWPOLYLINE/POLYLINE entities become wall segments [m].
    #[serde(default)]
    pub dxf: Option<String>,
    /// Only DXF polylines on this layer.
    #[serde(default)]
    pub dxf_layer: Option<String>,
    /// 3D: STL triangle mesh (ASCII or binary) [m].
    #[serde(default)]
    pub stl: Option<String>,
    /// 3D: Wavefront OBJ triangle mesh [m].
    #[serde(default)]
    pub obj: Option<String>,
    /// Reserved: elevation rasters (ESRI ASCII grid, GeoTIFF) come later; rejected for now.
    #[serde(default)]
    pub raster: Option<String>,
    /// Wall material (a name from `[materials]`).
    pub material: String,
}

/// The volume between two meshes (3D): balls fill where `bottom` < z < `top`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawBetween {
    /// Upper surface: STL or OBJ [m].
    pub top: String,
    /// Lower surface: STL or OBJ, or `"terrain"` for the terrain mesh.
    pub bottom: String,
}

/// The source body. Exactly one of `polygon`/`polygon_csv` (2D), `mesh` or `between` (3D),
/// `balls` or `checkpoint` (either dimension).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawSource {
    /// 2D closed polygon `[[x, y], …]` [m] (the last vertex joins the first).
    #[serde(default)]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// 2D polygon vertices from a CSV file (`x,y` per line) [m].
    #[serde(default)]
    pub polygon_csv: Option<String>,
    /// 3D closed triangle mesh (STL or OBJ) [m].
    #[serde(default)]
    pub mesh: Option<String>,
    /// 3D: the volume between two meshes.
    #[serde(default)]
    pub between: Option<RawBetween>,
    /// Balls from a text file: `x y r [vx vy w]` (2D) or `x y z r [vx vy vz wx wy wz]` (3D) [m, m/s, rad/s].
    #[serde(default)]
    pub balls: Option<String>,
    /// Balls from another run's checkpoint file (`settled-*.ckpt` or `run.ckpt`).
    #[serde(default)]
    pub checkpoint: Option<String>,
    /// Material of the source balls (until `[[layers]]` say otherwise).
    pub material: String,
    /// Group of the source balls (a name from `groups`); default: none (group 0).
    #[serde(default)]
    pub group: Option<String>,
}

/// A material layer: balls whose centre falls in the region get `material` and/or `group`.
/// Exactly one region: `polygon` (2D: x–y; 3D: plan x–y), `elevation` or `depth`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawLayer {
    /// Material for balls in the region.
    #[serde(default)]
    pub material: Option<String>,
    /// Group for balls in the region.
    #[serde(default)]
    pub group: Option<String>,
    /// Polygon `[[x, y], …]` [m].
    #[serde(default)]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// Elevation band `[min, max]` of the ball centre [m].
    #[serde(default)]
    pub elevation: Option<[f64; 2]>,
    /// Depth band `[min, max]` of the ball centre below the top surface of the settled mass [m].
    #[serde(default)]
    pub depth: Option<[f64; 2]>,
}

/// Radius distribution.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Distribution {
    /// Uniform between the two radii.
    #[default]
    Uniform,
    /// Log-normal (median √(r_min r_max), `sigma` of ln r), truncated to the range.
    Lognormal,
}

/// Whether the distribution counts balls or ball volume.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum DistributionBy {
    /// Radii of balls are drawn from the distribution.
    #[default]
    Number,
    /// The distribution is of solid volume per radius (fewer large balls than by number).
    Volume,
}

/// How the source body is packed.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum FillMethod {
    /// Place balls at reduced size without overlap, then grow them to the target porosity.
    #[default]
    Expansion,
    /// Reserved: rain balls in under gravity (not yet available).
    Deposition,
}

/// Building the model (the PFC workflow).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawBuild {
    /// Random seed of the packing.
    #[serde(default)]
    pub seed: Option<u64>,
    /// Ball radius range `[r_min, r_max]` [m] (required when the source is a body to fill).
    #[serde(default)]
    pub radius: Option<[f64; 2]>,
    /// `uniform` (default) or `lognormal`.
    #[serde(default)]
    pub distribution: Option<Distribution>,
    /// `number` (default) or `volume`.
    #[serde(default)]
    pub by: Option<DistributionBy>,
    /// Standard deviation of ln r for `lognormal` [-] (default 0.25).
    #[serde(default)]
    pub sigma: Option<f64>,
    /// Target porosity of the packing [-] (default 0.18 in 2D, 0.40 in 3D).
    #[serde(default)]
    pub porosity: Option<f64>,
    /// `expansion` (default).
    #[serde(default)]
    pub method: Option<FillMethod>,
    /// Settle under gravity inside the containment walls (default true).
    #[serde(default)]
    pub settle: Option<bool>,
    /// Settle until the mean unbalanced-force ratio is below this [-] (default 1e-5).
    #[serde(default)]
    pub settle_ratio: Option<f64>,
    /// Local damping α while settling [-] (default 0.7).
    #[serde(default)]
    pub settle_damping: Option<f64>,
    /// Hold ball rotations fixed while settling (default true): discs and spheres that cannot
    /// roll lock into a stable packing instead of creeping at their low angle of repose;
    /// rotations are freed before the run.
    #[serde(default)]
    pub settle_fix_rotation: Option<bool>,
    /// Give up settling after this many cycles (default 200000); the run goes on with a warning.
    #[serde(default)]
    pub settle_max_steps: Option<u64>,
    /// Reuse a settled state with the same build key from this or a sibling output folder (default true).
    #[serde(default)]
    pub cache: Option<bool>,
}

/// Run control.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    /// Stop at this simulated time after the build [s] (default 60).
    #[serde(default)]
    pub end_time: Option<f64>,
    /// Fixed timestep [s]; default: automatic, `safety` × the critical timestep.
    #[serde(default)]
    pub timestep: Option<f64>,
    /// Safety factor on the critical timestep [-] (default 0.8).
    #[serde(default)]
    pub safety: Option<f64>,
    /// Local damping α during the run [-] (default 0; triggers may change it).
    #[serde(default)]
    pub local_damping: Option<f64>,
    /// Stop when the kinetic energy stays below this fraction of its peak [-] (default 0.01; 0 = never).
    #[serde(default)]
    pub stop_ke_fraction: Option<f64>,
    /// … for this long [s] (default 2).
    #[serde(default)]
    pub stop_duration: Option<f64>,
}

/// Triggers: timed or event-driven changes, and (reserved) earthquake loading.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawTrigger {
    /// Changes applied at a time or on an event, in order.
    #[serde(default)]
    pub events: Vec<RawEvent>,
    /// Earthquake loading from an accelerogram (processed by talus-seismic).
    #[serde(default)]
    pub earthquake: Option<RawEarthquake>,
}

/// How the earthquake acts on the model.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum QuakeMode {
    /// Every terrain wall moves with the ground velocity (the integrated, processed record).
    #[default]
    Walls,
    /// Walls stay put; every ball feels the uniform inertial force −m a_g(t) (the model is
    /// seen in the frame of the moving ground).
    BaseAcceleration,
}

/// Record units.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq)]
pub enum RecordUnit {
    /// Multiples of standard gravity (9.80665 m/s²).
    #[serde(rename = "g")]
    G,
    /// m/s².
    #[serde(rename = "m/s2")]
    MPerS2,
    /// cm/s² (gal).
    #[serde(rename = "cm/s2")]
    CmPerS2,
}

/// Recorded component of a single-record earthquake.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum RecordComponent {
    /// East–west (positive east).
    Ew,
    /// North–south (positive north).
    Ns,
    /// Up–down (positive up).
    Ud,
}

/// Earthquake loading: one to three recorded components (PEER `.AT2`, USGS `.smc`, or text
/// columns), processed in the fixed order resample → window → scale → orient → baseline →
/// filter → integrate. Give `record` (+ `component`) or any of `ew`, `ns`, `ud`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawEarthquake {
    /// A single record file.
    #[serde(default)]
    pub record: Option<String>,
    /// The component `record` holds: `ew` (default), `ns` or `ud`.
    #[serde(default)]
    pub component: Option<RecordComponent>,
    /// East–west record file (positive east).
    #[serde(default)]
    pub ew: Option<String>,
    /// North–south record file (positive north).
    #[serde(default)]
    pub ns: Option<String>,
    /// Vertical record file (positive up).
    #[serde(default)]
    pub ud: Option<String>,
    /// Unit of the values: `"g"`, `"m/s2"` or `"cm/s2"`; overrides the header of AT2/SMC
    /// files; text columns default to g.
    #[serde(default)]
    pub unit: Option<RecordUnit>,
    /// Sample interval of single-column text files [s].
    #[serde(default)]
    pub dt: Option<f64>,
    /// Resample to this interval [s] (linear interpolation).
    #[serde(default)]
    pub resample_dt: Option<f64>,
    /// Keep the record between these times `[t0, t1]` [s].
    #[serde(default)]
    pub window: Option<[f64; 2]>,
    /// Scale each horizontal component to this peak acceleration [m/s²].
    #[serde(default)]
    pub target_pga: Option<f64>,
    /// Scale the vertical component to this peak acceleration [m/s²].
    #[serde(default)]
    pub target_pga_vertical: Option<f64>,
    /// 2D: azimuth of the model's +x direction [degrees clockwise from north]; the horizontal
    /// acceleration is a_H = a_EW sin(az) + a_NS cos(az) (default 90: +x is east).
    #[serde(default)]
    pub azimuth: Option<f64>,
    /// 3D: azimuth of model +x [degrees clockwise from north] (default 90: x east, y north).
    #[serde(default)]
    pub x_azimuth: Option<f64>,
    /// Remove a least-squares polynomial of this order from each model component.
    #[serde(default)]
    pub baseline_order: Option<usize>,
    /// Zero-phase Butterworth band `[low, high]` [Hz]; 0 for `low` is a low-pass, 0 for
    /// `high` a high-pass.
    #[serde(default)]
    pub band: Option<[f64; 2]>,
    /// Butterworth order (default 4).
    #[serde(default)]
    pub filter_order: Option<usize>,
    /// Simulated time at which the processed motion starts [s] (default 0).
    #[serde(default)]
    pub start_time: Option<f64>,
    /// `walls` (default) or `base_acceleration`.
    #[serde(default)]
    pub mode: Option<QuakeMode>,
}

/// An event that fires the trigger.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The first moment the kinetic energy falls below 90 % of its running peak.
    PeakKineticEnergy,
    /// At the time of the peak absolute base acceleration (any model component) of
    /// `[trigger.earthquake]`.
    PeakBaseAcceleration,
}

/// One change. Give `time` or `on`; then one or more changes.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawEvent {
    /// Label shown in the log.
    #[serde(default)]
    pub name: Option<String>,
    /// Simulated time at which it applies [s].
    #[serde(default)]
    pub time: Option<f64>,
    /// Or: the event it follows.
    #[serde(default)]
    pub on: Option<EventKind>,
    /// Delay after the event [s] (default 0).
    #[serde(default)]
    pub delay: Option<f64>,
    /// Restrict friction changes to these material pairs (default: all pairs).
    #[serde(default)]
    pub pairs: Option<Vec<Vec<String>>>,
    /// Multiply the friction coefficient by this factor [-] (strength loss).
    #[serde(default)]
    pub friction_factor: Option<f64>,
    /// Set the friction coefficient to this (residual) value [-].
    #[serde(default)]
    pub friction: Option<f64>,
    /// Set local damping α of all balls [-] (e.g. 0.7 → 0).
    #[serde(default)]
    pub local_damping: Option<f64>,
    /// Set the normal dashpot critical ratio of the pairs [-].
    #[serde(default)]
    pub damping_normal: Option<f64>,
    /// Set the shear dashpot critical ratio of the pairs [-].
    #[serde(default)]
    pub damping_shear: Option<f64>,
    /// Set gravity [m/s²].
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
    /// Reserved (bonds not yet available): scale bond strengths.
    #[serde(default)]
    pub bond_strength_factor: Option<f64>,
    /// Reserved (bonds not yet available): scale bond cohesion.
    #[serde(default)]
    pub cohesion_factor: Option<f64>,
}

/// A monitor at the ball nearest to a point.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawMonitorPoint {
    /// Label in histories and figures.
    pub name: String,
    /// Point `[x, y]` (2D) or `[x, y, z]` (3D) [m], in the settled state.
    pub at: Vec<f64>,
}

/// Monitored balls.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawMonitors {
    /// Lay out nine monitors as the papers do: front/middle/rear along the sliding direction
    /// × surface/middle/base (default true).
    #[serde(default)]
    pub auto: Option<bool>,
    /// Monitors at the balls nearest to given points.
    #[serde(default)]
    pub points: Vec<RawMonitorPoint>,
}

/// Outputs.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    /// Interval of history rows [s] (default 0.05).
    #[serde(default)]
    pub history_interval: Option<f64>,
    /// Interval of VTK frames [s] (default 1; 0 = only the first and last frames).
    #[serde(default)]
    pub vtk_interval: Option<f64>,
    /// Write VTK files for ParaView (default true).
    #[serde(default)]
    pub vtk: Option<bool>,
    /// Write PNG figures (default true).
    #[serde(default)]
    pub figures: Option<bool>,
    /// Times of the speed-coloured snapshots [s] (default: 0, ¼, ½ and ¾ of `end_time`, and the final state).
    #[serde(default)]
    pub snapshots: Option<Vec<f64>>,
}

/// Bond model family.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum BondKind {
    /// PFC parallel bond (`linearpbond`).
    #[default]
    Parallel,
    /// PFC contact bond (`linearcbond`).
    Contact,
}

/// Bonds, installed after settling (the PFC workflow: bond the touching pairs, switch the
/// linear contacts to the incremental normal law, calm, reset displacements).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawBonds {
    /// Largest contact gap bonded [m] (default 0: touching pairs only).
    #[serde(default)]
    pub gap: Option<f64>,
    /// Seed of the strength scatter (default: the build seed).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Bond rules; the first that matches a pair applies.
    pub pair: Vec<RawBondPair>,
}

/// Bond parameters for one material pair (or every pair without `materials`). Parallel bonds
/// take the PFC5 form (`rmul`, `emod` + `kratio` or `kn` + `ks`, `ten`, `coh`, `fa`, `mcf`) or
/// the older PFC4 form (`radius_factor`, `kn`, `ks`, `n_strength`, `s_strength`); contact
/// bonds take `tensile_force` and `shear_force`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, Default)]
#[serde(deny_unknown_fields)]
pub struct RawBondPair {
    /// The two materials (default: any pair).
    #[serde(default)]
    pub materials: Option<Vec<String>>,
    /// `parallel` or `contact`.
    pub model: BondKind,
    /// PFC5 radius multiplier λ̄ [-] (default 1).
    #[serde(default)]
    pub rmul: Option<f64>,
    /// PFC5 bond effective modulus Ē* [Pa] (with `kratio`).
    #[serde(default)]
    pub emod: Option<f64>,
    /// PFC5 bond stiffness ratio κ̄* [-].
    #[serde(default)]
    pub kratio: Option<f64>,
    /// Bond normal stiffness per unit area [Pa/m] (PFC5 `pb_kn` or PFC4 `pb_kn`).
    #[serde(default)]
    pub kn: Option<f64>,
    /// Bond shear stiffness per unit area [Pa/m].
    #[serde(default)]
    pub ks: Option<f64>,
    /// PFC5 tensile strength σ̄_c [Pa].
    #[serde(default)]
    pub ten: Option<f64>,
    /// PFC5 cohesion c̄ [Pa].
    #[serde(default)]
    pub coh: Option<f64>,
    /// PFC5 friction angle φ̄ [degrees] (default 0).
    #[serde(default)]
    pub fa: Option<f64>,
    /// PFC5 moment contribution factor β̄ [-] (default 1).
    #[serde(default)]
    pub mcf: Option<f64>,
    /// PFC4 bond radius factor λ̄ [-].
    #[serde(default)]
    pub radius_factor: Option<f64>,
    /// PFC4 normal strength σ̄_c [Pa].
    #[serde(default)]
    pub n_strength: Option<f64>,
    /// PFC4 shear strength τ̄_c [Pa].
    #[serde(default)]
    pub s_strength: Option<f64>,
    /// Contact bond tensile strength T_F [N].
    #[serde(default)]
    pub tensile_force: Option<f64>,
    /// Contact bond shear strength S_F [N].
    #[serde(default)]
    pub shear_force: Option<f64>,
    /// Standard deviation of the tensile strength (Pa or N) [default 0].
    #[serde(default)]
    pub ten_sd: Option<f64>,
    /// Standard deviation of the cohesion / shear strength (Pa or N) [default 0].
    #[serde(default)]
    pub coh_sd: Option<f64>,
}
