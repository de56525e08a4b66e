//! `slidecast sweep`: the measured error falls as the tolerance tightens (and what it costs
//! grows); the binary prints the table and writes the SVG plot and CSV next to the output.

mod common;

use slidecast::run::load;
use slidecast::sweep::{SweepOptions, sweep};

#[test]
fn error_column_decreases_as_tolerance_tightens() {
    let mut scene = load(None).unwrap();
    scene.output.frames = 1; // the demo's first frame as a still
    let dir = common::Dir::new();
    let options = SweepOptions {
        tolerances: vec![2.0, 1.0, 0.5, 0.25],
        repeat: 1,
        all_ways: true,
        baselines: false,
    };
    let rows = sweep(&scene, &options, dir.path(), |_| {}).unwrap();
    let mut series: Vec<String> = rows.iter().map(|r| r.series()).collect();
    series.dedup();
    assert_eq!(
        series.len(),
        2,
        "slide/robust and surface/robust: {series:?}"
    );
    for s in &series {
        let r: Vec<_> = rows.iter().filter(|r| &r.series() == s).collect();
        assert_eq!(r.len(), 4);
        for w in r.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert!(
                b.error_max < a.error_max && b.error_p99 < a.error_p99,
                "{s}: tolerance {} -> {}: max {} -> {}, p99 {} -> {}",
                a.tolerance,
                b.tolerance,
                a.error_max,
                b.error_max,
                a.error_p99,
                b.error_p99
            );
            assert!(
                b.triangles > a.triangles && b.bytes > a.bytes,
                "{s}: tighter tolerance, more triangles ({} -> {}) and bytes ({} -> {})",
                a.triangles,
                b.triangles,
                a.bytes,
                b.bytes
            );
        }
        for row in &r {
            assert!(
                row.error_max <= row.tolerance * (1.0 + 1e-9) && row.unconverged == 0,
                "{s}: max {} above tolerance {}",
                row.error_max,
                row.tolerance
            );
            assert!(row.seconds > 0.0);
        }
        // Halving the tolerance three times brings the error down at least fourfold.
        assert!(r[3].error_max * 4.0 < r[0].error_max, "{s}");
    }
}

#[test]
fn binary_prints_the_table_and_writes_svg_and_csv_next_to_the_output() {
    let dir = common::Dir::new();
    let out = dir.slidecast([
        "sweep",
        common::sample("sheet.toml").to_str().unwrap(),
        "--tolerances",
        "2,1",
        "--own-method-only",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 4, "header, two rows and `wrote`: {stdout}");
    assert!(
        lines[3].starts_with("wrote ") && lines[3].contains("sheet.sweep.svg"),
        "{stdout}"
    );
    assert!(lines[0].contains("time ms") && lines[0].contains("max texel"));
    assert!(lines[1].contains("projection:lamp:sheet") && lines[1].contains("slide/robust"));
    let svg = std::fs::read_to_string(dir.path().join("out/sheet.sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("bake time (ms)"));
    let csv = std::fs::read_to_string(dir.path().join("out/sheet.sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    // Bad tolerances are bad input.
    for bad in ["0", "-1", "x"] {
        let out = dir.slidecast(["sweep", "--tolerances", bad]);
        assert_eq!(
            out.status.code(),
            Some(2),
            "--tolerances {bad}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
