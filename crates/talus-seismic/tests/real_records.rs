//! The real records shipped beside the repository (`shared/data/`) parse to their documented values.

use std::path::PathBuf;

use talus_seismic::{read_at2, read_record_file, read_smc, ReadOptions, Unit, G0};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(name)
}

#[test]
fn kobe_at2_parses_to_documented_values() {
    let r = read_at2(data("kobe-1995-nishi-akashi-090.AT2")).unwrap();
    assert_eq!(r.len(), 4096);
    // dt is written as 0.0100 in the header: exact decimal parse.
    assert_eq!(r.dt, 0.01);
    assert_eq!(r.unit_in, Unit::G);
    assert!(r.name.contains("NISHI-AKASHI"), "{}", r.name);
    // The data README documents "peak about 0.50 g" (two decimals), so the
    // computed peak must round to it: |peak − 0.50| ≤ 0.005 g. The header of
    // an AT2 file states no peak.
    let peak_g = r.pga() / G0;
    assert!((peak_g - 0.50).abs() <= 0.005, "peak {peak_g} g");
}

#[test]
fn mineral_smc_parses_to_documented_values() {
    let path = data("mineral-2011-2516b_a.smc");
    let r = read_smc(&path).unwrap();
    // 41200 samples: integer header entry 17, and 5150 data lines × 8 fields.
    assert_eq!(r.len(), 41200);
    // 200 samples/s from the real header (exactly representable: 1/200 in f64).
    assert_eq!(r.dt, 1.0 / 200.0);
    assert_eq!(r.unit_in, Unit::CmPerS2);
    let peak_cm = r.pga() * 100.0;
    // The text header says "pk acc = 3.91E+1" (three significant figures, so
    // within half a unit in the last place: 0.005/3.91 = 0.13 %).
    let text = std::fs::read_to_string(&path).unwrap();
    let line = text.lines().find(|l| l.contains("pk acc =")).unwrap();
    let stated: f64 = line
        .split("pk acc =")
        .nth(1)
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(
        ((peak_cm - stated) / stated).abs() <= 0.0013,
        "peak {peak_cm} vs header {stated}"
    );
    // And the README's "about 39 cm/s²" (±0.5).
    assert!((peak_cm - 39.0).abs() <= 0.5);
}

#[test]
fn auto_detection_and_unit_override() {
    let recs = read_record_file(
        data("kobe-1995-nishi-akashi-090.AT2"),
        ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(recs.len(), 1);
    // Overriding the unit rescales: a G file read as cm/s² is 980.665× smaller.
    let o = ReadOptions {
        unit: Some(Unit::CmPerS2),
        dt: None,
    };
    let cm = read_record_file(data("kobe-1995-nishi-akashi-090.AT2"), o).unwrap();
    assert!((recs[0].acc[100] / cm[0].acc[100] - 980.665).abs() < 1e-9);
    let smc = read_record_file(data("mineral-2011-2516b_a.smc"), ReadOptions::default()).unwrap();
    assert_eq!(smc[0].len(), 41200);
}

#[test]
fn truncated_real_files_fail_with_the_line() {
    // Cut the Kobe file after 100 lines: the error names the last line read
    // and the expected count.
    let text = std::fs::read_to_string(data("kobe-1995-nishi-akashi-090.AT2")).unwrap();
    let cut: String = text.lines().take(100).map(|l| format!("{l}\n")).collect();
    let e = talus_seismic::parse_at2(&cut, "cut.AT2")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("cut.AT2:100:") && e.contains("expected 4096 values"),
        "{e}"
    );

    // Break the SMC count line: entry 17 of the integer header is on line 14.
    let text = std::fs::read_to_string(data("mineral-2011-2516b_a.smc")).unwrap();
    let bad: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 13 {
                format!("{}\n", l.replacen("41200", "4x200", 1))
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let e = talus_seismic::parse_smc(&bad, "bad.smc")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("bad.smc:14:") && e.contains("4x200"), "{e}");
}
