//! summary.json: what the papers report, computed from the state and the histories.

use crate::build::BuildReport;
use crate::deposit::{self, Deposit};
use crate::inputs::Terrain;
use crate::monitors::stride;
use crate::observe::{along, col, mass_centre, quantile};
use crate::stages::{self, Stage};
use crate::state::RunState;
use crate::validate::Scenario;
use talus_core::{Dim, Vector, World};

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Peak {
    pub value_m_s: f64,
    pub time_s: f64,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Travel {
    /// Horizontal distance travelled [m].
    pub horizontal_m: f64,
    /// Drop in elevation [m].
    pub drop_m: f64,
    /// atan(drop / horizontal) [degrees].
    pub travel_angle_deg: f64,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MonitorSummary {
    pub name: String,
    pub id: u32,
    pub peak_speed_m_s: f64,
    pub peak_time_s: f64,
    pub final_displacement_m: f64,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    pub scenario: String,
    pub dimension: u8,
    /// `end_time`, `kinetic_energy` (stayed below the fraction of its peak) or `interrupted`.
    pub stopped_by: String,
    pub finished: bool,
    pub simulated_time_s: f64,
    pub steps: u64,
    pub timestep_s: f64,
    pub balls: usize,
    /// Balls deleted because they fell off the terrain.
    pub balls_lost: usize,
    /// Unit horizontal sliding direction.
    pub sliding_direction: [f64; 2],
    /// Peaks of the mean and the maximum ball speed, at history-row resolution.
    pub peak_mean_speed: Peak,
    pub peak_max_speed: Peak,
    /// Horizontal displacement of the balls since the start of the run: maximum and mean [m].
    pub max_runout_m: f64,
    pub mean_runout_m: f64,
    /// Front (99th percentile of the along-slope coordinate) at the start and now, and its travel [m].
    pub front_initial_m: f64,
    pub front_final_m: f64,
    pub front_travel_m: f64,
    /// Travel of the mass centre.
    pub mass_centre: Travel,
    /// Fahrböschung: from the crest of the source (top of its highest ball) to the deposit
    /// tip (the ball at the 99.5th percentile of the along-slope coordinate, its base).
    pub fahrboeschung: Travel,
    /// Time of the last history row with kinetic energy ≥ the stop fraction of its peak [s].
    pub duration_of_motion_s: f64,
    pub stages: Vec<Stage>,
    /// Thresholds of the stage detection: start and high-speed fractions of the peak mean
    /// speed, and the kinetic-energy fraction that ends motion.
    pub stage_thresholds: [f64; 3],
    pub deposit: Deposit,
    /// Broken / installed bonds; null without `[bonds]`.
    pub bond_breakage_ratio: Option<f64>,
    /// Bonds installed, intact, broken in tension and in shear (cracks); null without bonds.
    pub bonds: Option<talus_core::bonds::BondCounts>,
    pub monitors: Vec<MonitorSummary>,
    pub build: BuildReport,
    pub triggers: Vec<String>,
    /// Hash of positions, velocities, spins and contact shear forces (equal = bit-identical).
    pub state_hash: String,
}

fn angle(h: f64, l: f64) -> f64 {
    h.atan2(l.abs()).to_degrees()
}

/// Computes the summary of the current state.
pub fn compute<D: Dim>(
    sc: &Scenario,
    w: &World<D>,
    st: &RunState,
    terrain: &Terrain,
    stopped_by: &str,
) -> Summary {
    let three = D::N == 3;
    let up = D::N - 1;
    let dir = st.direction;
    let h = &st.history;
    let fraction = if sc.run.stop_ke_fraction > 0.0 {
        sc.run.stop_ke_fraction
    } else {
        0.01
    };
    let peak = |c: usize| {
        h.iter().fold(
            Peak {
                value_m_s: 0.0,
                time_s: 0.0,
            },
            |p, r| {
                if r[c] > p.value_m_s {
                    Peak {
                        value_m_s: r[c],
                        time_s: r[col::T],
                    }
                } else {
                    p
                }
            },
        )
    };
    let b = &w.balls;
    let hd: Vec<f64> = b
        .displacements()
        .map(|d| {
            let d = d.to3();
            if three {
                (d[0] * d[0] + d[1] * d[1]).sqrt()
            } else {
                d[0].abs()
            }
        })
        .collect();
    let n = b.len().max(1) as f64;
    let cm = mass_centre(w);
    let c0 = st.initial.mass_centre;
    let dh = if three {
        ((cm[0] - c0[0]).powi(2) + (cm[1] - c0[1]).powi(2)).sqrt()
    } else {
        (cm[0] - c0[0]).abs()
    };
    let drop = c0[up] - cm[up];
    // Deposit tip.
    let s: Vec<f64> = b.pos.iter().map(|p| along(p.to3(), dir, three)).collect();
    let s_tip = quantile(&mut s.clone(), 0.995);
    let tip = (0..b.len())
        .min_by(|&i, &j| (s[i] - s_tip).abs().total_cmp(&(s[j] - s_tip).abs()))
        .map(|i| (b.pos[i].to3(), b.radius[i]));
    let crest = st.initial.crest;
    let fahr = match tip {
        Some((p, r)) => {
            let l = along(p, dir, three) - along(crest, dir, three);
            let hh = crest[up] - (p[up] - r);
            Travel {
                horizontal_m: l,
                drop_m: hh,
                travel_angle_deg: angle(hh, l),
            }
        }
        None => Travel {
            horizontal_m: 0.0,
            drop_m: 0.0,
            travel_angle_deg: 0.0,
        },
    };
    let k = stride(D::N);
    let monitors = st
        .monitors
        .iter()
        .enumerate()
        .map(|(m, mon)| {
            let base = 1 + m * k;
            let (mut pv, mut pt) = (0.0, 0.0);
            for r in &st.monitor_rows {
                if r[base + 2 * D::N] > pv {
                    pv = r[base + 2 * D::N];
                    pt = r[0];
                }
            }
            let fd = st
                .monitor_rows
                .last()
                .map_or(0.0, |r| r[base + 2 * D::N + 1]);
            MonitorSummary {
                name: mon.name.clone(),
                id: mon.id,
                peak_speed_m_s: pv,
                peak_time_s: pt,
                final_displacement_m: fd,
            }
        })
        .collect();
    let front = crate::observe::front(w, dir);
    Summary {
        scenario: sc.name.clone(),
        dimension: sc.dimension,
        stopped_by: stopped_by.to_string(),
        finished: stopped_by != "interrupted",
        simulated_time_s: w.time,
        steps: st.run_steps,
        timestep_s: w.dt,
        balls: b.len(),
        balls_lost: st.lost,
        sliding_direction: dir,
        peak_mean_speed: peak(col::MEAN_V),
        peak_max_speed: peak(col::MAX_V),
        max_runout_m: hd.iter().cloned().fold(0.0, f64::max),
        mean_runout_m: hd.iter().sum::<f64>() / n,
        front_initial_m: st.initial.front,
        front_final_m: front,
        front_travel_m: front - st.initial.front,
        mass_centre: Travel {
            horizontal_m: dh,
            drop_m: drop,
            travel_angle_deg: angle(drop, dh),
        },
        fahrboeschung: fahr,
        duration_of_motion_s: stages::motion_end(h, fraction),
        stages: stages::detect(h, fraction),
        stage_thresholds: [stages::START, stages::HIGH, fraction],
        deposit: deposit::measure(w, terrain, dir),
        bond_breakage_ratio: sc.bonds.as_ref().map(|_| w.bond_counts().breakage_ratio()),
        bonds: sc.bonds.as_ref().map(|_| w.bond_counts()),
        monitors,
        build: st.build.clone(),
        triggers: st.log.clone(),
        state_hash: format!("{:016x}", w.state_hash()),
    }
}

impl Summary {
    /// Human-readable lines for the terminal.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let area = if self.dimension == 2 {
            "m² (per m width)"
        } else {
            "m²"
        };
        let vol = if self.dimension == 2 {
            "m³ per m width"
        } else {
            "m³"
        };
        s += &format!(
            "scenario            {} ({}D, {} balls{})\n",
            self.scenario,
            self.dimension,
            self.balls,
            if self.balls_lost > 0 {
                format!(", {} fell off the terrain", self.balls_lost)
            } else {
                String::new()
            }
        );
        s += &format!(
            "stopped by          {} at t = {:.2} s after {} cycles (Δt = {:.3e} s)\n",
            self.stopped_by, self.simulated_time_s, self.steps, self.timestep_s
        );
        s += &format!(
            "peak mean speed     {:.2} m/s at {:.2} s\n",
            self.peak_mean_speed.value_m_s, self.peak_mean_speed.time_s
        );
        s += &format!(
            "peak maximum speed  {:.2} m/s at {:.2} s\n",
            self.peak_max_speed.value_m_s, self.peak_max_speed.time_s
        );
        s += &format!(
            "runout of balls     max {:.1} m, mean {:.1} m\n",
            self.max_runout_m, self.mean_runout_m
        );
        s += &format!("front travel        {:.1} m\n", self.front_travel_m);
        s += &format!(
            "mass centre         {:.1} m horizontal, {:.1} m drop, travel angle {:.1}°\n",
            self.mass_centre.horizontal_m,
            self.mass_centre.drop_m,
            self.mass_centre.travel_angle_deg
        );
        s += &format!(
            "fahrböschung        H/L = {:.1}/{:.1} m, {:.1}°\n",
            self.fahrboeschung.drop_m,
            self.fahrboeschung.horizontal_m,
            self.fahrboeschung.travel_angle_deg
        );
        s += &format!("duration of motion  {:.2} s\n", self.duration_of_motion_s);
        if !self.stages.is_empty() {
            let st: Vec<String> = self
                .stages
                .iter()
                .map(|x| {
                    format!(
                        "{} {:.1}–{:.1}",
                        x.name.replace('_', " "),
                        x.start_s,
                        x.end_s
                    )
                })
                .collect();
            s += &format!("stages [s]          {}\n", st.join(", "));
        }
        let d = &self.deposit;
        s += &format!("deposit             length {:.1} m{}, max thickness {:.1} m, plan area {:.4e} {area}, volume {:.4e} {vol}\n", d.length_m, d.width_m.map_or(String::new(), |w| format!(", width {w:.1} m")), d.max_thickness_m, d.plan_area_m2, d.volume_m3);
        s += &format!(
            "bond breakage ratio {}\n",
            self.bond_breakage_ratio
                .map_or("n/a (no bonds)".to_string(), |r| format!("{r:.3}"))
        );
        if let Some(c) = &self.bonds {
            s += &format!(
                "bonds: {} installed, {} intact; cracks: {} tensile, {} shear\n",
                c.initial, c.intact, c.broken_tension, c.broken_shear
            );
        }
        s
    }
}
