//! `slidecast sweep`: what a tolerance costs. Each baked item is baked on its own (the scene with
//! only that item, no untextured surfaces) at each tolerance and with each way of baking it that
//! applies (projection: the slide method with the exact or robust intersect its surface
//! supports, and the surface method with the item's own intersect method for its shadow rays;
//! with [`SweepOptions::baselines`] also the 2003 `newton` and `march`), timing the
//! whole bake (pose, bake, write) and reading back the triangles, bytes written and the bake's
//! own measured texture error.
//!
//! Time is the median of `repeat` runs (wall clock, all threads rayon is given). The plot is time
//! (ms, log) against measured max error (texels, log), one line per item and way, points from
//! loose to tight tolerance.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::run::{BakeError, BakeOptions, bake_scene};
use crate::scene::{ProjectionMethod, Scene};
use crate::surface::IntersectMethod;

/// Tolerances swept by default, texels (each half the one before).
pub const DEFAULT_TOLERANCES: [f64; 5] = [2.0, 1.0, 0.5, 0.25, 0.125];
/// Errors are drawn at least at this many texels (a log axis has no zero).
pub const PLOT_MIN_ERROR: f64 = 1e-3;

/// Why a sweep failed.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A bake failed (see [`BakeError`]).
    #[error(transparent)]
    Bake(#[from] BakeError),
    /// A tolerance is not a positive finite number, or none was given: bad input.
    #[error("tolerances must be positive numbers of texels; got {0:?}")]
    Tolerances(Vec<f64>),
    /// The scene has nothing this version can sweep (only illusions / reflections): bad input.
    #[error("{0}: no [[projection]] to sweep")]
    Nothing(PathBuf),
    /// Writing the table or plot failed: an internal failure.
    #[error("{path}: {message}")]
    Write {
        /// The file that could not be written.
        path: PathBuf,
        /// What the file system or the encoder said.
        message: String,
    },
}

impl SweepError {
    /// Whether the user's input is at fault (exit code 2) rather than the tool (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            SweepError::Bake(e) => e.is_bad_input(),
            SweepError::Write { .. } => false,
            _ => true,
        }
    }
}

/// What to sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// The tolerances to bake at, texels (each a row per way of baking).
    pub tolerances: Vec<f64>,
    /// Runs per configuration; the median time is reported.
    pub repeat: usize,
    /// Also every other way of baking the item (else only its own method and intersect).
    pub all_ways: bool,
    /// Include the 2003 baselines `newton` and `march` (slow where they fail: on the demo's sheet
    /// the 2003 Newton misses so often that refinement runs to a million triangles).
    pub baselines: bool,
}

impl Default for SweepOptions {
    fn default() -> SweepOptions {
        SweepOptions {
            tolerances: DEFAULT_TOLERANCES.to_vec(),
            repeat: 1,
            all_ways: true,
            baselines: false,
        }
    }
}

/// One configuration's measurements.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    /// The projection's node name.
    pub item: String,
    /// `slide` / `surface`.
    pub method: &'static str,
    /// The intersection method (`exact`, `robust`, `newton`, `march`).
    pub intersect: &'static str,
    /// The tolerance baked to, texels.
    pub tolerance: f64,
    /// Median wall time of the whole bake, seconds.
    pub seconds: f64,
    /// Triangles in the result.
    pub triangles: usize,
    /// Size of the file written (the item, its slide image, camera and light).
    pub bytes: u64,
    /// Largest measured texture error, texels.
    pub error_max: f64,
    /// 99th percentile of the sampled texture errors, texels.
    pub error_p99: f64,
    /// Triangles still above the tolerance when refinement stopped.
    pub unconverged: usize,
}

impl SweepRow {
    /// The line of the plot this row belongs to.
    pub fn series(&self) -> String {
        format!("{} {}/{}", self.item, self.method, self.intersect)
    }
}

fn method_name(m: ProjectionMethod) -> &'static str {
    match m {
        ProjectionMethod::Slide => "slide",
        ProjectionMethod::Surface => "surface",
    }
}

/// The ways of baking projection `i` the sweep tries: its own first.
fn ways(
    scene: &Scene,
    i: usize,
    all: bool,
    baselines: bool,
) -> Vec<(ProjectionMethod, IntersectMethod)> {
    let p = &scene.projections[i];
    let mut out = vec![(p.method, p.intersect)];
    if !all {
        return out;
    }
    let kind = &scene.surfaces[p.surface].kind;
    let mut intersects = Vec::new();
    if kind.has_exact() {
        intersects.push(IntersectMethod::Exact);
    }
    intersects.push(IntersectMethod::Robust);
    if kind.has_implicit() && baselines {
        intersects.extend([IntersectMethod::Newton, IntersectMethod::March]);
    }
    for m in intersects {
        out.push((ProjectionMethod::Slide, m));
    }
    out.push((ProjectionMethod::Surface, p.intersect));
    let mut seen = Vec::new();
    out.retain(|w| {
        let new = !seen.contains(w);
        seen.push(*w);
        new
    });
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// Sweeps every projection of `scene` (see the module docs), writing the bakes into `scratch`
/// (a folder the caller removes).
pub fn sweep(
    scene: &Scene,
    options: &SweepOptions,
    scratch: &Path,
    mut progress: impl FnMut(&SweepRow),
) -> Result<Vec<SweepRow>, SweepError> {
    if options.tolerances.is_empty()
        || !options.tolerances.iter().all(|t| *t > 0.0 && t.is_finite())
    {
        return Err(SweepError::Tolerances(options.tolerances.clone()));
    }
    if scene.projections.is_empty() {
        return Err(SweepError::Nothing(scene.path.clone()));
    }
    let mut rows = Vec::new();
    for i in 0..scene.projections.len() {
        let item = crate::run::projection_node(scene, i);
        for (method, intersect) in ways(scene, i, options.all_ways, options.baselines) {
            for &tolerance in &options.tolerances {
                let mut one = scene.clone();
                one.projections = vec![scene.projections[i].clone()];
                one.projections[0].method = method;
                one.projections[0].intersect = intersect;
                one.output.tolerance = tolerance;
                one.output.surfaces = false;
                one.illusions.clear();
                one.reflections.clear();
                let file = scratch.join(format!("sweep-{i}.glb"));
                let bake = BakeOptions {
                    output: Some(file.clone()),
                    no_refine: false,
                };
                let mut times = Vec::new();
                let mut last = None;
                for _ in 0..options.repeat.max(1) {
                    let clock = Instant::now();
                    let report = bake_scene(&one, &bake)?;
                    times.push(clock.elapsed().as_secs_f64());
                    last = Some(report);
                }
                let _ = std::fs::remove_file(&file);
                let report = last.expect("at least one run");
                let s = &report.items[0].stats;
                let row = SweepRow {
                    item: item.clone(),
                    method: method_name(method),
                    intersect: intersect.name(),
                    tolerance,
                    seconds: median(times),
                    triangles: s.triangles,
                    bytes: report.bytes,
                    error_max: s.error_max,
                    error_p99: s.error_p99,
                    unconverged: s.unconverged,
                };
                progress(&row);
                rows.push(row);
            }
        }
    }
    Ok(rows)
}

/// The table header and one line per row (fixed-width columns).
pub fn table_header() -> String {
    format!(
        "{:<28} {:<16} {:>9} {:>10} {:>10} {:>11} {:>10} {:>10} {:>6}",
        "item",
        "method",
        "tolerance",
        "time ms",
        "triangles",
        "bytes",
        "max texel",
        "p99 texel",
        "unconv"
    )
}

/// One row of the table (see [`table_header`]).
pub fn table_line(r: &SweepRow) -> String {
    format!(
        "{:<28} {:<16} {:>9} {:>10.1} {:>10} {:>11} {:>10.4} {:>10.4} {:>6}",
        r.item,
        format!("{}/{}", r.method, r.intersect),
        r.tolerance,
        r.seconds * 1e3,
        r.triangles,
        r.bytes,
        r.error_max,
        r.error_p99,
        r.unconverged
    )
}

/// The rows as CSV.
pub fn csv(rows: &[SweepRow]) -> String {
    let mut s = String::from(
        "item,method,intersect,tolerance,seconds,triangles,bytes,error_max,error_p99,unconverged\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{:.6},{},{},{:.6},{:.6},{}\n",
            r.item,
            r.method,
            r.intersect,
            r.tolerance,
            r.seconds,
            r.triangles,
            r.bytes,
            r.error_max,
            r.error_p99,
            r.unconverged
        ));
    }
    s
}

/// Where the sweep's table and plot go: next to the scene's output, `<stem>.sweep.csv/.svg`.
pub fn sweep_paths(scene: &Scene) -> (PathBuf, PathBuf) {
    let out = &scene.output.file;
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
    let dir = out.parent().unwrap_or(Path::new(""));
    (
        dir.join(format!("{stem}.sweep.csv")),
        dir.join(format!("{stem}.sweep.svg")),
    )
}

/// Writes the plot of time against measured max error (log-log) as SVG.
pub fn write_svg(rows: &[SweepRow], path: &Path, title: &str) -> Result<(), SweepError> {
    use plotters::prelude::*;
    let err = |m: String| SweepError::Write {
        path: path.to_path_buf(),
        message: m,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
    }
    let x = |r: &SweepRow| r.error_max.max(PLOT_MIN_ERROR);
    let y = |r: &SweepRow| (r.seconds * 1e3).max(PLOT_MIN_ERROR);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for r in rows {
        (x0, x1) = (x0.min(x(r)), x1.max(x(r)));
        (y0, y1) = (y0.min(y(r)), y1.max(y(r)));
    }
    if rows.is_empty() {
        (x0, x1, y0, y1) = (0.1, 1.0, 1.0, 10.0);
    }
    let (x0, x1, y0, y1) = (x0 / 1.5, x1 * 1.5, y0 / 1.5, y1 * 1.5);
    let mut series: Vec<String> = Vec::new();
    for r in rows {
        if !series.contains(&r.series()) {
            series.push(r.series());
        }
    }
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("measured max texture error (texels)")
            .y_desc("bake time (ms)")
            .draw()?;
        for (k, name) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| &r.series() == name)
                .map(|r| (x(r), y(r)))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?
                .label(name.as_str())
                .legend(move |(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], color));
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_graph_sweeps_every_slide_intersect_it_supports_and_the_surface_method() {
        let scene = crate::run::load(None).unwrap();
        let w = ways(&scene, 0, true, true);
        let names: Vec<String> = w
            .iter()
            .map(|(m, i)| format!("{}/{}", method_name(*m), i.name()))
            .collect();
        assert_eq!(
            names,
            [
                "slide/robust",
                "slide/newton",
                "slide/march",
                "surface/robust"
            ]
        );
        assert_eq!(ways(&scene, 0, false, true).len(), 1);
        assert_eq!(ways(&scene, 0, true, false).len(), 2);
    }
}
