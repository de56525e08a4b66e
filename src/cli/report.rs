//! What the commands print as their result, on stdout: `bake`'s report (text lines or, with
//! `--json`, one JSON object) and the helper that writes result lines. Diagnostics (errors,
//! warnings, progress bars) go to stderr, from `main`.

use std::io::Write;

use slidecast::bake::error::PROBE_ACCURACY_TEXELS;
use slidecast::export::QuantizedMesh;
use slidecast::run::{BakeReport, WrittenError};

/// Writes `lines` to stdout, one a line. A closed stdout (`slidecast bake | head -1`) is not an
/// error of the bake, so write errors end the output quietly instead of panicking as
/// `println!` would.
pub fn emit<S: AsRef<str>>(lines: &[S]) {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for l in lines {
        if writeln!(out, "{}", l.as_ref()).is_err() {
            return;
        }
    }
    let _ = out.flush();
}

/// `bake`'s text report: one line per item (an illusion adds its P3P fallbacks), one per
/// quantized mesh, and the `wrote` line with the timings.
pub fn bake_lines(report: &BakeReport) -> Vec<String> {
    let mut lines = Vec::new();
    for item in &report.items {
        if let Some(t) = &item.texture {
            let s = &t.stats;
            let clip = if item.frames > 1 {
                format!(
                    " over {} frames as {} ({} baked, {} reused with unchanged inputs, {} baked to an earlier frame's image)",
                    item.frames,
                    item.encoding.name(),
                    t.frames_baked,
                    t.frames_reused,
                    t.frames_identical
                )
            } else {
                String::new()
            };
            let wrote = match &t.pngs[..] {
                [(one, _)] => one.display().to_string(),
                [(first, _), .., (last, _)] => format!(
                    "{} PNGs {} .. {}",
                    t.pngs.len(),
                    first.display(),
                    last.display()
                ),
                [] => "no PNG".into(),
            };
            lines.push(format!(
                "{}{clip}: {} texels ({} on the charts, {} lit, {} margin), {} shadow rays, {:.2} s; at most {:.2} slide texels per texel where lit (size {} x {} would make it 1); wrote {wrote}",
                item.node,
                s.texels,
                s.chart_texels,
                s.lit_texels,
                s.margin_texels,
                s.shadow_rays,
                s.time.as_secs_f64(),
                s.slide_texels_per_texel,
                s.size_for_one[0],
                s.size_for_one[1],
            ));
            continue;
        }
        let s = &item.stats;
        let verdict = if s.error_max <= item.tolerance {
            "within"
        } else {
            "ABOVE"
        };
        let clip = if item.frames > 1 {
            format!(" over {} frames as {}", item.frames, item.encoding.name())
        } else {
            String::new()
        };
        lines.push(format!(
            "{}{clip}: {} method, {} triangles, texture error max {:.3} / p99 {:.3} texels ({verdict} tolerance {}), {} refinement rounds, {} rays ({} missed){}{}",
            item.node,
            s.method,
            s.triangles,
            s.error_max,
            s.error_p99,
            item.tolerance,
            s.rounds,
            s.rays,
            s.missed_rays,
            match s.stop_reason() {
                Some(why) => format!(", {} triangles unconverged ({why})", s.unconverged),
                None => String::new(),
            },
            if s.error_fallbacks > 0 {
                format!(", {} error samples fell back", s.error_fallbacks)
            } else {
                String::new()
            },
        ));
        if let Some(w) = &item.written {
            lines.push(written_line(&item.node, w));
        }
        if item.node.starts_with("illusion:") {
            lines.push(format!(
                "{}: {} triangles fell back (no P3P solution)",
                item.node, s.p3p_fallbacks
            ));
        }
    }
    lines.extend(quantized_lines(&report.quantized));
    let t = &report.timings;
    lines.push(format!(
        "wrote {} ({} bytes) in {:.2} s: pose {:.2} s, compute {:.2} s, encode {:.2} s, write {:.2} s",
        report.file.display(),
        report.bytes,
        t.total().as_secs_f64(),
        t.pose.as_secs_f64(),
        t.compute.as_secs_f64(),
        t.encode.as_secs_f64(),
        t.write.as_secs_f64()
    ));
    lines
}

/// What writing `f32` added to an item's error and how it was found: the triangles whose bound
/// on the rounding's effect is within the probe's accuracy, and those probed twice.
fn written_line(node: &str, w: &WrittenError) -> String {
    let bounded = if w.skipped > 0 {
        format!(
            "{} triangles (of all frames) not probed again, the f32 rounding's effect bounded by {:.1e} texels, below the probe's accuracy {}; ",
            w.skipped, w.bound, PROBE_ACCURACY_TEXELS
        )
    } else {
        String::new()
    };
    format!(
        "{node}: as written (f32): +{:.3} texels; {bounded}{} triangles probed unrounded and as written",
        w.added, w.probed
    )
}

/// One line per quantized (or, its error too large, unquantized) textured mesh: the texture
/// error re-measured after quantizing.
fn quantized_lines(meshes: &[QuantizedMesh]) -> Vec<String> {
    let mut lines = Vec::new();
    for q in meshes {
        let (Some(added), Some(error)) = (q.added_error_texels, q.error_texels) else {
            continue;
        };
        let what = if q.quantized {
            "quantized"
        } else {
            "kept f32 (quantized, its error would exceed the tolerance)"
        };
        lines.push(format!(
            "{}: {what}: position step {:.3} mm, UVs {}; texture error after quantizing max {error:.3} texels (+{added:.4})",
            q.mesh,
            q.position_step * 1e3,
            if q.uv_quantized { "16-bit" } else { "f32" },
        ));
    }
    lines
}

/// `bake --json`: the report as one JSON object (schema in the README).
pub fn report_json(report: &BakeReport) -> serde_json::Value {
    let items: Vec<serde_json::Value> = report
        .items
        .iter()
        .map(|i| {
            let s = &i.stats;
            let mut item = serde_json::json!({
                "node": i.node,
                "kind": i.node.split(':').next().unwrap_or(""),
                "method": s.method,
                "encoding": i.encoding.name(),
                "frames": i.frames,
                "triangles": s.triangles,
                "error_texels": {"max": s.error_max, "p99": s.error_p99},
                "tolerance": i.tolerance,
                "within_tolerance": s.error_max <= i.tolerance,
            });
            if let Some(w) = &i.written {
                item["written"] = serde_json::json!({
                    "added_texels": w.added,
                    "probed_triangles": w.probed,
                    "bounded_triangles": w.skipped,
                    "bound_texels": w.bound,
                });
            }
            if let Some(t) = &i.texture {
                item["texture"] = serde_json::json!({
                    "pngs": t.pngs.iter().map(|(p, _)| p.display().to_string()).collect::<Vec<_>>(),
                    "frames_baked": t.frames_baked,
                    "frames_reused": t.frames_reused,
                    "frames_identical": t.frames_identical,
                });
            }
            item
        })
        .collect();
    let t = &report.timings;
    serde_json::json!({
        "output": report.file.display().to_string(),
        "bytes": report.bytes,
        "time_s": {
            "total": t.total().as_secs_f64(),
            "pose": t.pose.as_secs_f64(),
            "compute": t.compute.as_secs_f64(),
            "encode": t.encode.as_secs_f64(),
            "write": t.write.as_secs_f64(),
        },
        "items": items,
    })
}
