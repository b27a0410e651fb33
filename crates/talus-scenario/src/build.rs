//! Building the model, PFC style: 1. fill the source body (placement at reduced size, radius
//! expansion); 2. settle under gravity inside the containment walls with local damping until
//! the mean unbalanced-force ratio is small; 3. assign materials (layers), delete the
//! containment walls, calm, reset displacements; 4. the settled state (after step 2) is cached
//! as a checkpoint keyed by everything that shaped it, and reused by reruns and sweeps.

use crate::error::{Error, Result, ScenarioError};
use crate::fill::{self, Rng};
use crate::inputs::{Body, Inputs, Terrain};
use crate::layers;
use crate::locate::{KeyPath, Source};
use crate::progress::Observer;
use crate::validate::{Scenario, SourceSpec, TerrainSpec};
use std::path::{Path, PathBuf};
use talus_core::{Dim, FacetMesh, Timestep, Vector, Wall, World};

/// Walls whose name starts with this are deleted after settling.
pub const CONTAINMENT: &str = "containment";

/// What the build did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuildReport {
    /// The build key (hash of every input that shapes the settled state).
    pub key: String,
    /// The cached settled state used instead of settling, if any.
    pub reused: Option<String>,
    pub balls: usize,
    /// Balls that found no place in the body and were left out.
    pub skipped: usize,
    /// Volume of the source body [m³] (2D: m² per metre), 0 for ball files.
    pub body_volume: f64,
    /// Solid volume of the balls / body volume, subtracted from 1 [-].
    pub porosity: f64,
    pub settle_steps: u64,
    /// Mean unbalanced-force ratio at the end of settling [-].
    pub settle_ratio: f64,
    pub converged: bool,
    /// Whether settling was cut short by `--max-steps` (then nothing is cached).
    pub truncated: bool,
}

/// Limits for smoke runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct BuildOptions {
    /// At most this many cycles of expansion + settling.
    pub max_steps: Option<u64>,
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x100000001b3);
    }
}

/// The build key: FNV-1a over the scenario parts that shape the settled state (dimension,
/// gravity, materials, contact models, terrain, source, build, timestep safety) and the
/// bytes of the files they name.
pub fn build_key(sc: &Scenario) -> String {
    let r = &sc.raw;
    let mut h: u64 = 0xcbf29ce484222325;
    fnv(&mut h, b"talus-build-v1");
    let parts = serde_json::json!({
        "dimension": r.dimension, "gravity": sc.gravity, "materials": r.materials, "contact": r.contact,
        "terrain": r.terrain, "source": r.source, "build": r.build, "safety": r.run.safety,
    });
    fnv(&mut h, parts.to_string().as_bytes());
    let mut files: Vec<&Path> = Vec::new();
    match &sc.terrain {
        TerrainSpec::Csv(p)
        | TerrainSpec::Dxf(p, _)
        | TerrainSpec::Stl(p)
        | TerrainSpec::Obj(p) => files.push(p),
        TerrainSpec::Points(_) => {}
    }
    match &sc.source {
        SourceSpec::PolygonCsv(p)
        | SourceSpec::Mesh(p)
        | SourceSpec::Balls(p)
        | SourceSpec::Checkpoint(p) => files.push(p),
        SourceSpec::Between(t, b) => {
            files.push(t);
            if let Some(b) = b {
                files.push(b);
            }
        }
        SourceSpec::Polygon(_) => {}
    }
    for f in files {
        fnv(&mut h, &std::fs::read(f).unwrap_or_default());
    }
    format!("{h:016x}")
}

fn v3<D: Dim>(a: [f64; 3]) -> D::Vector {
    D::Vector::from3(a)
}

fn mesh_wall<D: Dim>(name: &str, m: &talus_io::TriMesh, material: u16) -> Result<Wall<D>> {
    let verts = m.vertices.iter().map(|&p| v3::<D>(p)).collect();
    let facets = m.triangles.iter().map(|t| D::facet_from(t)).collect();
    let fm =
        FacetMesh::<D>::new(verts, facets).map_err(|e| Error::Io(format!("wall `{name}`: {e}")))?;
    Ok(Wall::mesh(name, fm, material))
}

fn polyline_wall<D: Dim>(
    name: &str,
    pts: &[[f64; 2]],
    closed: bool,
    material: u16,
) -> Result<Wall<D>> {
    let p: Vec<D::Vector> = pts.iter().map(|q| v3::<D>([q[0], q[1], 0.0])).collect();
    Wall::polyline(name, &p, closed, material).map_err(|e| Error::Io(format!("wall `{name}`: {e}")))
}

/// The terrain walls.
pub fn terrain_walls<D: Dim>(sc: &Scenario, t: &Terrain) -> Result<Vec<Wall<D>>> {
    match t {
        Terrain::Lines(lines) => lines
            .iter()
            .enumerate()
            .map(|(k, l)| {
                polyline_wall::<D>(
                    &if lines.len() == 1 {
                        "terrain".to_string()
                    } else {
                        format!("terrain-{k}")
                    },
                    l,
                    false,
                    sc.terrain_material,
                )
            })
            .collect(),
        Terrain::Mesh(m) => Ok(vec![mesh_wall::<D>(
            "terrain",
            &m.mesh,
            sc.terrain_material,
        )?]),
    }
}

fn containment_walls<D: Dim>(sc: &Scenario, body: &Body) -> Result<Vec<Wall<D>>> {
    let m = sc.terrain_material;
    Ok(match body {
        Body::Polygon(p) => vec![polyline_wall::<D>(CONTAINMENT, p, true, m)?],
        Body::Closed(mi) => vec![mesh_wall::<D>(CONTAINMENT, &mi.mesh, m)?],
        Body::Between {
            top,
            bottom,
            skirt,
            bottom_is_terrain,
        } => {
            let mut w = vec![
                mesh_wall::<D>(&format!("{CONTAINMENT}-top"), &top.mesh, m)?,
                mesh_wall::<D>(&format!("{CONTAINMENT}-sides"), &skirt.mesh, m)?,
            ];
            if !bottom_is_terrain {
                w.push(mesh_wall::<D>(
                    &format!("{CONTAINMENT}-bottom"),
                    &bottom.mesh,
                    m,
                )?);
            }
            w
        }
    })
}

/// Looks for `settled-<key>.ckpt` in `out` and its sibling folders.
fn find_cached(out: &Path, key: &str) -> Option<PathBuf> {
    let name = format!("settled-{key}.ckpt");
    let own = out.join(&name);
    if own.is_file() {
        return Some(own);
    }
    let parent = out.parent()?;
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(parent)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    dirs.into_iter()
        .map(|d| d.join(&name))
        .find(|p| p.is_file())
}

fn new_world<D: Dim>(sc: &Scenario) -> World<D> {
    let mut w = World::<D>::new(sc.table.clone());
    w.gravity = v3::<D>(sc.gravity);
    // Expansion and settling always use the automatic timestep; a fixed run timestep is
    // checked against the critical one after the build.
    w.timestep = Timestep::Auto {
        safety: sc.run.safety,
    };
    w.reorder_interval = 10;
    w
}

/// Fixes or frees every ball's rotational degrees of freedom.
fn set_rotation_fixed<D: Dim>(w: &mut World<D>, fixed: bool) {
    for i in 0..w.balls.len() {
        for k in 0..<D::Ang as Vector>::DOF {
            w.balls.fix_rotation(i, k, fixed);
        }
    }
}

/// Mean overlap of touching ball pairs relative to the smaller radius [-].
pub fn mean_overlap<D: Dim>(w: &World<D>) -> f64 {
    let c = w.ball_contacts();
    let b = &w.balls;
    let (mut sum, mut n) = (0.0, 0usize);
    for k in 0..c.i.len() {
        let (i, j) = (c.i[k] as usize, c.j[k] as usize);
        let ov = b.radius[i] + b.radius[j] - (b.pos[i] - b.pos[j]).norm();
        if ov > 0.0 {
            sum += ov / b.radius[i].min(b.radius[j]);
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// Fills and settles (steps 1–2), or reuses the cached settled state.
pub fn settle_or_reuse<D: Dim>(
    sc: &Scenario,
    inp: &Inputs,
    out: &Path,
    opt: BuildOptions,
    obs: &mut dyn Observer,
) -> Result<(World<D>, BuildReport)> {
    let key = build_key(sc);
    if sc.build.cache && opt.max_steps.is_none() {
        if let Some(p) = find_cached(out, &key) {
            let bytes =
                std::fs::read(&p).map_err(|e| Error::Io(format!("{}: {e}", p.display())))?;
            if let (Ok(w), Ok(rep)) = (
                World::<D>::from_checkpoint(&bytes),
                std::fs::read(p.with_extension("json"))
                    .map_err(|e| e.to_string())
                    .and_then(|b| {
                        serde_json::from_slice::<BuildReport>(&b).map_err(|e| e.to_string())
                    }),
            ) {
                obs.info(&format!(
                    "build: reusing the settled state {} ({} balls)",
                    p.display(),
                    w.balls.len()
                ));
                let mut rep = rep;
                rep.reused = Some(p.display().to_string());
                return Ok((w, rep));
            }
            obs.info(&format!("build: ignoring unreadable cache {}", p.display()));
        }
    }
    let mut w = new_world::<D>(sc);
    w.walls.extend(terrain_walls::<D>(sc, &inp.terrain)?);
    let density = sc.materials[sc.source_material as usize]
        .density
        .expect("validated: source material has a density");
    let mut rep = BuildReport {
        key: key.clone(),
        ..Default::default()
    };
    let mut budget = opt.max_steps.unwrap_or(u64::MAX);
    let dim = sc.dimension;
    if let Some(body) = &inp.body {
        // 1. Fill: place at 60 % size, then expand.
        w.walls.extend(containment_walls::<D>(sc, body)?);
        let mut rng = Rng::new(sc.build.seed);
        let vol = body.volume();
        rep.body_volume = vol;
        let radii = fill::sample_radii(&sc.build, dim, vol, &mut rng)
            .map_err(|e| Error::Scenario(ScenarioError::new(&sc.file, e)))?;
        const SCALE: f64 = 0.6;
        let placed = fill::place(body, dim, &radii, SCALE, &mut rng);
        rep.skipped = placed.skipped;
        if placed.pos.is_empty() {
            let src = Source::new(&sc.file, sc.text.clone());
            return Err(src
                .error(
                    &KeyPath::root().key("build").key("radius"),
                    "no ball fits in the source body: the radius range is too large for it",
                )
                .into());
        }
        for (p, &r) in placed.pos.iter().zip(&placed.radius) {
            let i = w.balls.len();
            w.balls
                .add(v3::<D>(*p), SCALE * r, density, sc.source_material);
            w.balls.group[i] = sc.source_group;
        }
        w.set_local_damping(sc.build.settle_damping);
        obs.info(&format!(
            "build: placed {} balls ({} left out) in a body of {:.4e} m{}; expanding",
            placed.pos.len(),
            placed.skipped,
            vol,
            if dim == 2 { "² (per m)" } else { "³" }
        ));
        // Radius expansion without gravity or friction (a dense packing), calming often.
        let saved_models = w.models.clone();
        let saved_g = w.gravity;
        w.models.iter_mut().for_each(|m| m.friction = 0.0);
        w.gravity = D::Vector::ZERO;
        const STAGES: usize = 12;
        const CYCLES: u64 = 250;
        // A target denser than the packing can jam at leaves large locked-in overlaps:
        // relieve them by shrinking all radii by the mean overlap until it is below RELIEVED
        // of the radius, so that deleting the containment releases no stored elastic energy
        // beyond what gravity puts in. The porosity reached is reported.
        const RELIEVED: f64 = 1e-4;
        let cycle =
            |w: &mut World<D>, n: u64, budget: &mut u64, rep: &mut BuildReport| -> Result<bool> {
                for c in 0..n {
                    if *budget == 0 {
                        rep.truncated = true;
                        return Ok(false);
                    }
                    w.step()?;
                    *budget -= 1;
                    rep.settle_steps += 1;
                    if c + 1 == n {
                        w.calm();
                    }
                }
                Ok(true)
            };
        let mut factor = SCALE;
        for s in 1..=STAGES {
            factor = SCALE + (1.0 - SCALE) * s as f64 / STAGES as f64;
            for i in 0..w.balls.len() {
                let id = w.balls.id[i] as usize;
                w.balls.set_radius(i, placed.radius[id] * factor);
            }
            w.invalidate();
            if !cycle(&mut w, CYCLES, &mut budget, &mut rep)? {
                break;
            }
        }
        for _ in 0..40 {
            let m = mean_overlap(&w);
            if m <= RELIEVED || rep.truncated {
                break;
            }
            factor *= 1.0 - m;
            for i in 0..w.balls.len() {
                let id = w.balls.id[i] as usize;
                w.balls.set_radius(i, placed.radius[id] * factor);
            }
            w.invalidate();
            if !cycle(&mut w, 100, &mut budget, &mut rep)? {
                break;
            }
        }
        w.calm();
        w.models = saved_models;
        w.gravity = saved_g;
        let solid: f64 = w
            .balls
            .radius
            .iter()
            .map(|&r| fill::ball_volume(dim, r))
            .sum();
        rep.porosity = 1.0 - solid / vol;
    } else if let Some(b) = &inp.balls {
        for i in 0..b.pos.len() {
            if !(b.radius[i] > 0.0 && b.radius[i].is_finite()) {
                return Err(Error::Scenario(ScenarioError::new(
                    &sc.file,
                    format!(
                        "ball {} of the source has radius {}; radii must be positive",
                        i + 1,
                        b.radius[i]
                    ),
                )));
            }
            w.balls
                .add(v3::<D>(b.pos[i]), b.radius[i], density, sc.source_material);
            w.balls.group[i] = sc.source_group;
            w.balls.vel[i] = v3::<D>(b.vel[i]);
            w.balls.spin[i] = <D::Ang as Vector>::from3(b.spin[i]);
        }
        w.set_local_damping(sc.build.settle_damping);
    }
    rep.balls = w.balls.len();
    // 2. Settle under gravity.
    if sc.build.settle && !rep.truncated {
        if sc.build.settle_fix_rotation {
            set_rotation_fixed(&mut w, true);
        }
        let target = sc.build.settle_ratio;
        let max = sc.build.settle_max_steps.min(budget);
        obs.info(&format!("build: settling {} balls under gravity, local damping {}, until the mean unbalanced-force ratio < {:.1e}", w.balls.len(), sc.build.settle_damping, target));
        let (n, ok) = w.solve(target, None, max, |k, r| obs.settle(k, r.mean, target))?;
        rep.settle_steps += n;
        rep.converged = ok;
        rep.settle_ratio = w.ratios().mean;
        if !ok {
            if max < sc.build.settle_max_steps {
                rep.truncated = true;
            } else {
                obs.info(&format!("build: warning: settling stopped after {n} cycles at ratio {:.2e} (target {target:.1e}); raise build.settle_max_steps for a better equilibrium", rep.settle_ratio));
            }
        }
    } else {
        rep.converged = !rep.truncated;
        rep.settle_ratio = w.ratios().mean;
    }
    // 4. Cache the settled state.
    if sc.build.cache && !rep.truncated {
        std::fs::create_dir_all(out).map_err(|e| Error::Io(format!("{}: {e}", out.display())))?;
        let p = out.join(format!("settled-{key}.ckpt"));
        talus_io::write_atomic(&p, &w.to_checkpoint())?;
        talus_io::write_atomic(
            p.with_extension("json"),
            serde_json::to_string_pretty(&rep).unwrap().as_bytes(),
        )?;
        obs.info(&format!("build: settled state saved to {}", p.display()));
    }
    Ok((w, rep))
}

/// Step 3: layers, delete the containment, calm, reset displacements and the clock, set the
/// run's damping and timestep.
pub fn finish<D: Dim>(sc: &Scenario, w: &mut World<D>) -> Result<()> {
    set_rotation_fixed(w, false);
    layers::assign::<D>(sc, w);
    w.retain_walls(|wall| !wall.name.starts_with(CONTAINMENT));
    if let Some(spec) = &sc.bonds {
        // The PFC workflow: bond the settled packing, switch the linear contacts to the
        // incremental normal law (so bonding locks in no force jump), then calm and reset.
        w.invalidate();
        w.prime_now()?;
        let n = w
            .install_bonds(spec)
            .map_err(|e| Error::Io(format!("installing bonds: {e}")))?;
        if n == 0 {
            let src = Source::new(&sc.file, sc.text.clone());
            return Err(src
                .error(
                    &KeyPath::root().key("bonds"),
                    "no pair of balls matched a bond rule within the installation gap",
                )
                .into());
        }
        w.models
            .iter_mut()
            .for_each(|m| m.lin_mode = talus_core::LinMode::Incremental);
    }
    w.calm();
    w.reset_displacements();
    w.time = 0.0;
    w.steps = 0;
    w.set_local_damping(sc.run.local_damping);
    w.timestep = match sc.run.timestep {
        Some(dt) => Timestep::Fixed(dt),
        None => Timestep::Auto {
            safety: sc.run.safety,
        },
    };
    w.invalidate();
    w.prime_now()?;
    if let Some(dt) = sc.run.timestep {
        let crit = w.critical_timestep();
        if dt > crit {
            let src = Source::new(&sc.file, sc.text.clone());
            return Err(src
                .error(&KeyPath::root().key("run").key("timestep"), format!("the timestep {dt:.4e} s exceeds the critical timestep {crit:.4e} s of the settled model; the run would be unstable"))
                .hint(format!("use at most {:.3e} s, or remove `timestep` for the automatic one (0.8 × critical)", 0.8 * crit))
                .into());
        }
    }
    Ok(())
}
