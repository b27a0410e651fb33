//! The processing chain end to end: steps in order, orientation, wall histories, outputs.

use std::path::PathBuf;

use talus_seismic::{
    displacement_history, process, read_at2, rotate_to_model, velocity_history, write_motion_csv,
    write_motion_png, Axis, Band, Butterworth, Component, Motion, Orientation, ProcessOptions,
    Record, Unit,
};

fn kobe() -> Record {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/kobe-1995-nishi-akashi-090.AT2");
    read_at2(p).unwrap()
}

#[test]
fn full_chain_on_a_real_record() {
    let r = kobe();
    // Component 090 points east: use it as EW; project on a 110° slide (Taihongcun).
    let motion = Motion::single(Component::Ew, r.clone());
    let opts = ProcessOptions {
        resample_dt: Some(0.005),
        window: Some((2.0, 37.0)),
        target_pga: [Some(4.0), None, None],
        orientation: Orientation::Project2d { azimuth_deg: 110.0 },
        baseline_order: Some(2),
        filter: Some(Butterworth {
            band: Band::BandPass {
                low: 0.1,
                high: 25.0,
            },
            order: 4,
        }),
        ..Default::default()
    };
    let (pm, rep) = process(&motion, &opts).unwrap();
    let text = rep.to_string();
    println!("{text}");
    // Steps ran in order and reported.
    assert_eq!(rep.resample[0].dt, (0.01, 0.005));
    assert_eq!(rep.window[0].samples.1, 7001); // 35 s at 0.005 s, inclusive
    assert!((rep.scale[0].pga.1 - 4.0).abs() < 1e-12);
    assert_eq!(rep.orientation.missing, vec!["NS", "UD"]);
    assert_eq!(rep.baseline.len(), 1);
    assert_eq!(rep.filter.len(), 1);
    // x = EW sin 110° after scaling: the projected PGA is 4 sin 110° (before baseline/filter).
    let px = rep.orientation.pga[0].1;
    assert!((px - 4.0 * 110f64.to_radians().sin()).abs() < 1e-9);
    assert_eq!(pm.channels.len(), 1);
    assert_eq!(pm.channels[0].axis, Axis::X);
    // The filter's zero pads (1.5 × 4 / 0.1 Hz = 60 s = 12000 samples each end)
    // are kept: the record starts 60 s into the processed motion.
    assert_eq!(pm.len(), 7001 + 2 * 12000);
    assert!((pm.record_start - 60.0).abs() < 1e-9);
    // With the pads kept, the high-passed motion ends at rest: end velocity
    // under 1 % of the peak, end displacement under 5 % of the peak (the wall
    // does not drift away after the shaking).
    let ch = pm.channel(Axis::X).unwrap();
    let peak = |x: &[f64]| x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(ch.vel.last().unwrap().abs() < 0.01 * peak(&ch.vel));
    assert!(ch.disp.last().unwrap().abs() < 0.05 * peak(&ch.disp));

    // The wall history is the channel velocity; its integral is the displacement.
    let vh = velocity_history(&pm);
    let dh = displacement_history(&pm);
    assert_eq!(vh.len(), pm.len());
    for i in [0, 100, 13000, 31000] {
        assert_eq!(vh[i].1[0], ch.vel[i]);
        assert_eq!(vh[i].1[1], 0.0);
        // Same trapezoid on the same samples: equal to round-off.
        assert!((dh[i].1[0] - ch.disp[i]).abs() < 1e-12);
    }
    // Displacement increments match the average velocity over each step.
    let k = 4321;
    let inc = dh[k + 1].1[0] - dh[k].1[0];
    assert!((inc - 0.5 * pm.dt * (vh[k].1[0] + vh[k + 1].1[0])).abs() < 1e-12);

    // Outputs are written atomically and are readable.
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("seismic-pipeline");
    let _ = std::fs::remove_dir_all(&dir);
    write_motion_csv(&pm, dir.join("motion.csv")).unwrap();
    write_motion_png(&pm, dir.join("motion.png")).unwrap();
    let csv = std::fs::read_to_string(dir.join("motion.csv")).unwrap();
    assert!(csv.starts_with("time_s,acc_x_m_s2,vel_x_m_s,disp_x_m\n"));
    assert_eq!(csv.lines().count(), pm.len() + 1);
    let png = std::fs::read(dir.join("motion.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(!dir.join("motion.csv.tmp").exists());
}

#[test]
fn rotation_3d_matches_per_sample_formula() {
    let n = 50;
    let ew = Record::new(
        "e",
        0.01,
        (0..n).map(|i| (i as f64 * 0.3).sin()).collect(),
        Unit::MPerS2,
    );
    let ns = Record::new(
        "n",
        0.01,
        (0..n).map(|i| (i as f64 * 0.7).cos()).collect(),
        Unit::MPerS2,
    );
    let ud = Record::new(
        "u",
        0.01,
        (0..n).map(|i| 0.1 * i as f64).collect(),
        Unit::MPerS2,
    );
    let motion = Motion::new(Some(ew.clone()), Some(ns.clone()), Some(ud.clone()));
    let beta = 195.0; // Shaziba sliding azimuth
    let opts = ProcessOptions {
        orientation: Orientation::Rotate3d {
            x_azimuth_deg: beta,
        },
        ..Default::default()
    };
    let (pm, _) = process(&motion, &opts).unwrap();
    assert_eq!(
        pm.channels.iter().map(|c| c.axis).collect::<Vec<_>>(),
        vec![Axis::X, Axis::Y, Axis::Z]
    );
    for i in 0..n {
        let m = rotate_to_model([ew.acc[i], ns.acc[i], ud.acc[i]], beta);
        for (k, ch) in pm.channels.iter().enumerate() {
            assert!((ch.acc[i] - m[k]).abs() < 1e-14);
        }
    }
    // A 3D wall history carries all three axes in model order.
    let vh = velocity_history(&pm);
    assert_eq!(vh[10].1[2], pm.channels[2].vel[10]);
}

#[test]
fn mismatched_intervals_need_resampling() {
    let a = Record::new("a", 0.01, vec![0.0; 100], Unit::G);
    let b = Record::new("b", 0.02, vec![0.0; 50], Unit::G);
    let m = Motion::new(Some(a), Some(b), None);
    let e = process(&m, &ProcessOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("resampl"), "{e}");
    let opts = ProcessOptions {
        resample_dt: Some(0.01),
        ..Default::default()
    };
    let (pm, rep) = process(&m, &opts).unwrap();
    assert_eq!(pm.len(), 99);
    assert_eq!(rep.truncated_to, Some(99));
}
