//! The run loop: build, then cycle with triggers, histories, VTK frames and snapshots until
//! the end time or the kinetic-energy stop; on interruption (Ctrl-C, `--max-steps`) write the
//! outputs so far and a checkpoint from which `resume` continues bit-identically.

use crate::build::{self, BuildOptions};
use crate::checkpoint;
use crate::deposit;
use crate::error::{Error, Result};
use crate::figures;
use crate::inputs::{load_inputs, Terrain};
use crate::monitors;
use crate::observe::{self, along, col, HISTORY_COLUMNS};
use crate::output_vtk;
use crate::progress::{Observer, Progress};
use crate::state::{Initial, RunState};
use crate::summary::{self, Summary};
use crate::triggers;
use crate::validate::{self, Scenario, When};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use talus_core::{Dim, Vector, World, D2, D3};
use talus_io::csv::HistoryWriter;

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Stop after this many cycles of the run in this invocation, writing a resumable
    /// checkpoint (as Ctrl-C does).
    pub max_steps: Option<u64>,
    /// Cut the build (expansion + settling) after this many cycles; nothing is cached then
    /// (smoke tests).
    pub build_max_steps: Option<u64>,
    /// Set from outside (Ctrl-C) to stop after the current cycle with a checkpoint.
    pub stop: Option<Arc<AtomicBool>>,
}

/// How a run ended.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub summary: Summary,
    /// Whether it can be resumed (interrupted).
    pub interrupted: bool,
    pub out: PathBuf,
    pub wall_seconds: f64,
}

/// File of the run checkpoint in the output folder.
pub const CHECKPOINT: &str = "run.ckpt";
/// Copy of the scenario in the output folder.
pub const SCENARIO_COPY: &str = "scenario.toml";

fn io<E: std::fmt::Display>(p: &Path) -> impl FnOnce(E) -> Error + '_ {
    move |e| Error::Io(format!("{}: {e}", p.display()))
}

/// Builds and runs a validated scenario.
pub fn run_scenario(sc: &Scenario, opt: &RunOptions, obs: &mut dyn Observer) -> Result<Outcome> {
    match sc.dimension {
        2 => run_dim::<D2>(sc, opt, obs),
        _ => run_dim::<D3>(sc, opt, obs),
    }
}

/// Continues an interrupted run in `out`.
pub fn resume(out: &Path, opt: &RunOptions, obs: &mut dyn Observer) -> Result<Outcome> {
    let scp = out.join(SCENARIO_COPY);
    let sc = validate::load(&scp)?;
    let ck = out.join(CHECKPOINT);
    let bytes = std::fs::read(&ck).map_err(io(&ck))?;
    let mut opt = opt.clone();
    opt.out = out.to_path_buf();
    match sc.dimension {
        2 => resume_dim::<D2>(&sc, &bytes, &opt, obs),
        _ => resume_dim::<D3>(&sc, &bytes, &opt, obs),
    }
}

fn resume_dim<D: Dim>(
    sc: &Scenario,
    bytes: &[u8],
    opt: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<Outcome> {
    let (mut w, mut st) = checkpoint::decode::<D>(bytes)
        .map_err(|e| Error::Io(format!("{}: {e}", opt.out.join(CHECKPOINT).display())))?;
    obs.info(&format!(
        "resume: t = {:.4} s, {} cycles done",
        w.time, st.run_steps
    ));
    run_loop(sc, &mut w, &mut st, opt, obs)
}

/// Horizontal downslope direction of the terrain under the mass.
fn auto_direction<D: Dim>(terrain: &Terrain, w: &World<D>) -> [f64; 2] {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in &w.balls.pos {
        let p = p.to3();
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let d = match terrain {
        Terrain::Lines(lines) => {
            let mut sx = 0.0;
            for l in lines {
                for s in l.windows(2) {
                    let (a, b) = (s[0], s[1]);
                    let mx = 0.5 * (a[0] + b[0]);
                    if mx < lo[0] || mx > hi[0] {
                        continue;
                    }
                    // Upward normal (−dy, dx) or its opposite: its x points downslope.
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let (nx, ny) = (-dy, dx);
                    sx += if ny >= 0.0 { nx } else { -nx };
                }
            }
            [sx, 0.0]
        }
        Terrain::Mesh(m) => m.downslope(lo, hi),
    };
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if len > 0.0 {
        if D::N == 2 {
            [d[0].signum(), 0.0]
        } else {
            [d[0] / len, d[1] / len]
        }
    } else {
        [1.0, 0.0]
    }
}

fn run_dim<D: Dim>(sc: &Scenario, opt: &RunOptions, obs: &mut dyn Observer) -> Result<Outcome> {
    let inp = load_inputs(sc)?;
    crate::derived::derive(sc, &inp)?;
    let out = &opt.out;
    std::fs::create_dir_all(out.join("vtk")).map_err(io(out))?;
    talus_io::write_atomic(out.join(SCENARIO_COPY), rebase(sc).as_bytes())?;
    let (mut w, rep) = build::settle_or_reuse::<D>(
        sc,
        &inp,
        out,
        BuildOptions {
            max_steps: opt.build_max_steps,
        },
        obs,
    )?;
    build::finish(sc, &mut w)?;
    let terrain = deposit::terrain_of_world(&w);
    let dir = sc
        .sliding_direction
        .unwrap_or_else(|| auto_direction(&terrain, &w));
    let three = D::N == 3;
    let mut s: Vec<f64> = w
        .balls
        .pos
        .iter()
        .map(|p| along(p.to3(), dir, three))
        .collect();
    let up = D::N - 1;
    let top = (0..w.balls.len()).max_by(|&i, &j| {
        (w.balls.pos[i].to3()[up] + w.balls.radius[i])
            .total_cmp(&(w.balls.pos[j].to3()[up] + w.balls.radius[j]))
    });
    let mut crest = [0.0; 3];
    if let Some(i) = top {
        crest = w.balls.pos[i].to3();
        crest[up] += w.balls.radius[i];
    }
    let cm = observe::mass_centre(&w);
    let rmax = w.balls.radius.iter().cloned().fold(0.0, f64::max);
    let initial = Initial {
        front: observe::quantile(&mut s, 0.99),
        rear: observe::quantile(&mut s, 0.01),
        mass_centre: cm,
        crest,
        surface: deposit::surface_profile(&w, dir, cm, 2.0 * rmax),
        balls: w.balls.len(),
    };
    let mons = monitors::pick(sc, &w, dir);
    obs.info(&format!(
        "run: {} balls, Δt = {:.3e} s{}, sliding direction [{:.3}, {:.3}], {} monitors, end time {} s",
        w.balls.len(),
        w.dt,
        if sc.run.timestep.is_some() { " (fixed)" } else { " (auto)" },
        dir[0],
        dir[1],
        mons.len(),
        sc.run.end_time
    ));
    let mut st = RunState {
        build: rep,
        direction: dir,
        monitors: mons,
        snapshots_done: vec![false; sc.output.snapshots.len()],
        fired: vec![false; sc.events.len()],
        due: vec![None; sc.events.len()],
        initial,
        ..Default::default()
    };
    if let Some(q) = &sc.earthquake {
        let (pm, report) = crate::quake::process(q)?;
        for line in report.to_string().lines() {
            obs.info(&format!("earthquake: {line}"));
        }
        crate::quake::write_outputs(&pm, out, sc.output.figures)?;
        let qs = crate::quake::install(q, &pm, &mut w);
        obs.info(&format!(
            "earthquake: {} samples of {} s from t = {} s, {}; peak |a| {:.3} m/s² at t = {:.3} s",
            pm.len(),
            pm.dt,
            q.start_time,
            if q.mode == crate::schema::QuakeMode::Walls {
                format!("moving {} terrain wall(s)", w.walls.len())
            } else {
                "as base acceleration on every ball".to_string()
            },
            qs.peak,
            qs.peak_time
        ));
        st.quake = Some(qs);
        triggers::watch(sc, &mut st, 0.0);
    }
    output_vtk::write_walls(out, "vtk/walls.vtp", &w)?;
    run_loop(sc, &mut w, &mut st, opt, obs)
}

/// The scenario text for the output folder: relative file paths still resolve from there
/// only if they are rewritten, so the copy notes the original location in a comment. (The
/// copy is only read back by `resume`, which needs no input files.)
fn rebase(sc: &Scenario) -> String {
    format!(
        "# Copy of {} made by `talus run`; read by `talus resume`.\n{}",
        sc.file.display(),
        sc.text
    )
}

/// Deletes balls that fell off the terrain: centre below its lowest point by more than
/// ten of the largest radii. Returns how many.
fn delete_fallen<D: Dim>(w: &mut World<D>, floor: f64) -> usize {
    let up = D::N - 1;
    let keep: Vec<bool> = w.balls.pos.iter().map(|p| p.to3()[up] >= floor).collect();
    if keep.iter().all(|&k| k) {
        return 0;
    }
    w.retain_balls(&keep)
}

fn sample<D: Dim>(
    sc: &Scenario,
    w: &World<D>,
    st: &mut RunState,
    hist: &mut HistoryWriter,
    mon: &mut HistoryWriter,
) -> Result<()> {
    let row = observe::history_row(w, st.direction);
    hist.push(&row)?;
    let mr = monitors::row(w, &st.monitors);
    mon.push(&mr)?;
    st.history.push(row);
    st.monitor_rows.push(mr);
    let ke = row[col::KE];
    if ke > st.ke_peak {
        st.ke_peak = ke;
        st.ke_peak_time = w.time;
    } else if st.ke_peak > 0.0 && ke < 0.9 * st.ke_peak {
        st.ke_peak_passed = true;
    }
    triggers::watch(sc, st, w.time);
    let f = sc.run.stop_ke_fraction;
    if f > 0.0 && st.ke_peak > 0.0 {
        if ke < f * st.ke_peak {
            let since = *st.ke_low_since.get_or_insert(w.time);
            if w.time - since >= sc.run.stop_duration - 1e-12 {
                st.finished = Some("kinetic_energy".into());
            }
        } else {
            st.ke_low_since = None;
        }
    }
    Ok(())
}

fn frame<D: Dim>(out: &Path, w: &World<D>, st: &mut RunState, record: bool) -> Result<()> {
    let k = st.vtk_frames.len();
    let rel = if record {
        format!("vtk/balls_{k:06}.vtu")
    } else {
        "vtk/balls_interrupted.vtu".to_string()
    };
    output_vtk::write_balls(out, &rel, w, &st.monitors)?;
    let mut frames = st.vtk_frames.clone();
    frames.push((w.time, rel));
    output_vtk::write_pvd(out, &frames, "vtk/walls.vtp")?;
    if record {
        st.vtk_frames = frames;
    }
    Ok(())
}

fn ground<D: Dim>(terrain: &Terrain, st: &RunState, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    match terrain {
        Terrain::Lines(lines) => {
            let mut pts: Vec<(f64, f64)> = Vec::new();
            for l in lines {
                for p in l {
                    if pts.last() != Some(&(p[0], p[1])) {
                        pts.push((p[0], p[1]));
                    }
                }
            }
            pts
        }
        Terrain::Mesh(_) => deposit::terrain_profile(
            terrain,
            st.direction,
            st.initial.mass_centre,
            lo,
            hi,
            400,
            D::N == 3,
        ),
    }
}

/// Cycles run at most between two looks at the loop's outputs, triggers and stop request.
const CHUNK: u64 = 16;

/// Whether the run loop has something to do at time t besides cycling: a history row, a
/// VTK frame or a snapshot, a trigger that is due, or the end (the loop's own tests).
fn event_at(sc: &Scenario, st: &RunState, end: f64, t: f64) -> bool {
    let reached = |at: f64| t >= at - 1e-12;
    if reached(end) || reached(st.next_history) || (sc.output.vtk && reached(st.next_vtk)) {
        return true;
    }
    if sc.output.figures {
        let snaps = sc.output.snapshots.iter().enumerate();
        if snaps
            .filter(|(k, _)| !st.snapshots_done[*k])
            .any(|(_, &s)| reached(s))
        {
            return true;
        }
    }
    sc.events.iter().enumerate().any(|(k, e)| {
        let due = match e.when {
            When::Time(d) => Some(d),
            When::On(..) => st.due[k],
        };
        // `triggers::apply_due`'s test.
        !st.fired[k]
            && due.is_some_and(|d| (t + 1e-12).partial_cmp(&d) != Some(std::cmp::Ordering::Less))
    })
}

fn run_loop<D: Dim>(
    sc: &Scenario,
    w: &mut World<D>,
    st: &mut RunState,
    opt: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<Outcome> {
    let t_wall = Instant::now();
    // Each chunk's force passes are served by a spinning team (one per process at a time).
    w.set_spinning_team(true);
    let out = &opt.out;
    let dim = D::N;
    let mcols = monitors::columns(&st.monitors, dim);
    let mcols: Vec<&str> = mcols.iter().map(|s| s.as_str()).collect();
    // Rewrite the histories from the state (a resumed run continues exactly from its rows).
    let mut hist = HistoryWriter::create(out.join("history.csv"), &HISTORY_COLUMNS)?;
    let mut mon = HistoryWriter::create(out.join("monitors.csv"), &mcols)?;
    for r in &st.history {
        hist.push(r)?;
    }
    for r in &st.monitor_rows {
        mon.push(r)?;
    }
    let terrain = deposit::terrain_of_world(w);
    let s_axis: Vec<f64> = st.initial.surface.iter().map(|p| p.0).collect();
    let (lo, hi) = (
        s_axis.iter().cloned().fold(f64::INFINITY, f64::min),
        s_axis.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    );
    let span = (hi - lo).max(1.0);
    let (glo, ghi) = (lo - span, hi + 2.0 * span);
    let gr = ground::<D>(&terrain, st, glo, ghi);
    let floor = {
        let up = D::N - 1;
        let zmin = w
            .walls
            .iter()
            .filter_map(|wall| match &wall.shape {
                talus_core::walls::WallShape::Mesh(m) => Some(
                    m.vertices
                        .iter()
                        .map(|v| wall.to_world(*v).to3()[up])
                        .fold(f64::INFINITY, f64::min),
                ),
                _ => None,
            })
            .fold(f64::INFINITY, f64::min);
        zmin - 10.0 * w.balls.radius.iter().cloned().fold(0.0, f64::max)
    };
    let end = sc.run.end_time;
    let mut budget = opt.max_steps.unwrap_or(u64::MAX);
    let mut interrupted = false;
    let (mut last_wall, mut last_steps) = (Instant::now(), st.run_steps);
    loop {
        // Observe the state (idempotent at a given time: resume re-enters here).
        if w.time >= st.next_history - 1e-12 {
            let gone = delete_fallen(w, floor);
            if gone > 0 {
                st.lost += gone;
                obs.info(&format!(
                    "t = {:.3} s: {gone} ball(s) fell off the terrain and were deleted ({} so far)",
                    w.time, st.lost
                ));
            }
            sample(sc, w, st, &mut hist, &mut mon)?;
            while st.next_history <= w.time + 1e-12 {
                st.next_history += sc.output.history_interval;
            }
        }
        if sc.output.vtk && w.time >= st.next_vtk - 1e-12 {
            frame(out, w, st, true)?;
            if sc.output.vtk_interval > 0.0 {
                while st.next_vtk <= w.time + 1e-12 {
                    st.next_vtk += sc.output.vtk_interval;
                }
            } else {
                st.next_vtk = f64::INFINITY;
            }
        }
        if sc.output.figures {
            for (k, &t) in sc.output.snapshots.iter().enumerate() {
                if !st.snapshots_done[k] && w.time >= t - 1e-12 {
                    figures::snapshot(
                        &out.join(format!("snapshot_{k:02}.png")),
                        &format!("{} at t = {:.2} s", sc.name, w.time),
                        w,
                        st.direction,
                        st.initial.mass_centre,
                        &gr,
                    )?;
                    st.snapshots_done[k] = true;
                }
            }
        }
        if w.time >= end - 1e-12 && st.finished.is_none() {
            st.finished = Some("end_time".into());
        }
        if st.finished.is_some() {
            break;
        }
        if budget == 0 || opt.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst)) {
            interrupted = true;
            break;
        }
        for line in triggers::apply_due(sc, st, w) {
            obs.info(&line);
        }
        if let Some(q) = &st.quake {
            crate::quake::apply_base(q, w);
        }
        // Cycles up to the next thing the loop above does (an output, a trigger, the end), in
        // chunks that keep the progress line and the stop request live. A quake moves the
        // terrain every cycle, so it goes one cycle at a time. The cycles of a chunk are fused
        // (one pass over the balls fewer each) and give the bits of single steps.
        let chunk = if st.quake.is_some() {
            1
        } else {
            budget.min(CHUNK)
        };
        let before = w.steps;
        let ran = {
            let st = &*st;
            w.cycle_until(chunk, |t| event_at(sc, st, end, t))
        };
        let done = w.steps - before;
        match ran {
            Ok(_) => {
                st.run_steps += done;
                budget -= done;
            }
            Err(e) => {
                // The failed cycle is not counted, as before.
                st.run_steps += done.saturating_sub(1);
                hist.flush()?;
                mon.flush()?;
                return Err(e.into());
            }
        }
        if last_wall.elapsed().as_secs_f64() > 0.25 {
            let dtw = last_wall.elapsed().as_secs_f64();
            let ke = st.history.last().map_or(0.0, |r| r[col::KE]);
            obs.progress(&Progress {
                time: w.time,
                end_time: end,
                steps: st.run_steps,
                steps_per_second: (st.run_steps - last_steps) as f64 / dtw,
                kinetic_energy: ke,
                peak_kinetic_energy: st.ke_peak,
                dt: w.dt,
            });
            last_wall = Instant::now();
            last_steps = st.run_steps;
        }
    }
    obs.done();
    hist.flush()?;
    mon.flush()?;
    let stopped_by = if interrupted {
        "interrupted".to_string()
    } else {
        st.finished.clone().unwrap()
    };
    // Final frame and snapshot.
    if sc.output.vtk && (interrupted || st.vtk_frames.last().map_or(true, |f| f.0 < w.time)) {
        frame(out, w, st, !interrupted)?;
    }
    let summary = summary::compute(sc, w, st, &terrain, &stopped_by);
    if sc.output.figures {
        figures::snapshot(
            &out.join(if interrupted {
                "snapshot_interrupted.png"
            } else {
                "snapshot_final.png"
            }),
            &format!("{} at t = {:.2} s", sc.name, w.time),
            w,
            st.direction,
            st.initial.mass_centre,
            &gr,
        )?;
        figures::line_figures(out, &sc.name, st, &summary.stages, dim)?;
        let fin = deposit::surface_profile(
            w,
            st.direction,
            st.initial.mass_centre,
            2.0 * w.balls.radius.iter().cloned().fold(0.0, f64::max),
        );
        let all: Vec<f64> = fin
            .iter()
            .chain(st.initial.surface.iter())
            .map(|p| p.0)
            .collect();
        let (a, b) = (
            all.iter().cloned().fold(f64::INFINITY, f64::min),
            all.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        );
        let pad = 0.1 * (b - a).max(1.0);
        let tp: Vec<(f64, f64)> = match &terrain {
            Terrain::Lines(_) => gr
                .iter()
                .copied()
                .filter(|p| p.0 >= a - pad && p.0 <= b + pad)
                .collect(),
            Terrain::Mesh(_) => deposit::terrain_profile(
                &terrain,
                st.direction,
                st.initial.mass_centre,
                a - pad,
                b + pad,
                300,
                true,
            ),
        };
        let xl = if dim == 2 {
            "x [m]"
        } else {
            "distance along the sliding direction [m]"
        };
        figures::deposit_figure(
            out,
            &sc.name,
            xl,
            tp,
            st.initial.surface.clone(),
            fin,
            w.time,
        )?;
    }
    talus_io::write_atomic(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap().as_bytes(),
    )?;
    talus_io::write_atomic(out.join(CHECKPOINT), &checkpoint::encode(w, st))?;
    let wall = t_wall.elapsed().as_secs_f64();
    let timing = serde_json::json!({ "wall_seconds_this_invocation": wall, "cycles_total": st.run_steps, "threads": rayon::current_num_threads() });
    talus_io::write_atomic(
        out.join("timing.json"),
        serde_json::to_string_pretty(&timing).unwrap().as_bytes(),
    )?;
    Ok(Outcome {
        summary,
        interrupted,
        out: out.clone(),
        wall_seconds: wall,
    })
}
