//! The `slidecast` command: flags, progress and exit codes; the work is in the library.
//!
//! Exit codes: 0 success, 1 internal failure (e.g. the output could not be written), 2 bad input
//! (scene, image, mesh, flag).
//!
//! Streams: what a command reports as its result (bake's report or `--json`, render's `wrote`
//! and diff figures, sweep's table and `wrote`, batch's summary) goes to stdout; errors,
//! warnings and progress bars go to stderr.

mod cli;

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use cli::report::{bake_lines, emit, report_json};
use slidecast::progress::Progress;
use slidecast::run::{BakeOptions, bake_scene_watched, load};

/// The bar appears only once a bake has run this long (short bakes print just their report).
const BAR_DELAY: Duration = Duration::from_millis(400);

/// A progress bar on stderr, drawn only when stderr is a terminal and the bake is not quick.
struct Bar {
    bar: ProgressBar,
    /// The current item's label, which each round's message starts with.
    item: std::sync::Mutex<String>,
    started: Instant,
    wanted: bool,
    shown: AtomicBool,
}

impl Bar {
    fn new(wanted: bool) -> Bar {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{spinner} [{elapsed}] {bar:24} {pos}/{len} items  {msg}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        Bar {
            bar,
            item: std::sync::Mutex::new(String::new()),
            started: Instant::now(),
            wanted: wanted && std::io::stderr().is_terminal(),
            shown: AtomicBool::new(false),
        }
    }

    fn show_if_slow(&self) {
        if self.wanted
            && self.started.elapsed() >= BAR_DELAY
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.bar.enable_steady_tick(Duration::from_millis(120));
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for Bar {
    fn start(&self, items: usize) {
        self.bar.set_length(items as u64);
    }
    fn item(&self, node: &str, frames: usize) {
        let label = if frames > 1 {
            format!("{node} over {frames} frames")
        } else {
            node.to_string()
        };
        self.bar.set_message(label.clone());
        *self.item.lock().unwrap_or_else(|e| e.into_inner()) = label;
        self.show_if_slow();
    }
    fn round(&self, round: u32, triangles: usize) {
        let item = self.item.lock().unwrap_or_else(|e| e.into_inner()).clone();
        self.bar
            .set_message(format!("{item}: round {round}, {triangles} triangles"));
        self.show_if_slow();
    }
    fn rows(&self, done: usize, total: usize) {
        let item = self.item.lock().unwrap_or_else(|e| e.into_inner()).clone();
        self.bar
            .set_message(format!("{item}: texel row {done} of {total}"));
        self.show_if_slow();
    }
    fn item_done(&self) {
        self.bar.inc(1);
        self.show_if_slow();
    }
}

#[derive(Parser)]
#[command(
    name = "slidecast",
    version,
    about = "Bakes projected and reflected pictures onto curved geometry as glTF 2.0"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// The most memory a bake may need (e.g. 4G, 512M; K, M, G, T are powers of 1024): a
    /// scene estimated to need more is refused before any work. Default: half the machine's
    /// memory.
    #[arg(long, global = true, value_name = "BYTES", value_parser = parse_bytes)]
    max_memory: Option<u64>,
}

/// A size in bytes: a number with an optional K, M, G or T (powers of 1024), optionally
/// followed by `B` or `iB`.
fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (number, scale) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let power = match c.to_ascii_uppercase() {
                'K' => 1,
                'M' => 2,
                'G' => 3,
                'T' => 4,
                _ => return Err(format!("`{s}`: unknown unit `{c}`; expected K, M, G or T")),
            };
            (&t[..i], 1024f64.powi(power))
        }
        _ => (t, 1.0),
    };
    let v: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a size (e.g. 4G, 512M, 1000000)"))?;
    let bytes = v * scale;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("`{s}`: expected a size of at least one byte"));
    }
    Ok(bytes as u64)
}

#[derive(Subcommand)]
enum Command {
    /// Bake a scene file (or, with none, the built-in demo) to glTF.
    Bake {
        /// The scene file (TOML); `-`: read it from stdin (named stdin.toml: relative paths
        /// from the current folder, default output out/stdin.glb); omitted: the built-in demo,
        /// written to out/demo.glb.
        scene: Option<PathBuf>,
        /// Override a scene key before the checks, e.g. `--set output.tolerance=0.25` or
        /// `--set projector.0.intensity=100` (repeatable); a key the format lacks is an error.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Print the report as one JSON object on stdout, instead of the text report (see the
        /// README's schema).
        #[arg(long)]
        json: bool,
        /// Output file (.glb or .gltf), instead of the scene's output.file.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Do not refine (shows what refinement buys; the error may exceed the tolerance).
        #[arg(long)]
        no_refine: bool,
        /// Bake only the first N frames of the scene's clip (1: a still of frame 0), for a
        /// quick look at an animation.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
        frames: Option<u32>,
        /// How vertex data is stored, instead of the scene's output.compress: none (f32),
        /// quantize (KHR_mesh_quantization where the texture error stays within the tolerance)
        /// or meshopt (quantize, then EXT_meshopt_compression: three.js with its decoder).
        #[arg(long, value_name = "HOW", value_parser = slidecast::scene::Compress::NAMES)]
        compress: Option<String>,
        /// Print nothing but errors (and the JSON with --json).
        #[arg(short, long)]
        quiet: bool,
    },
    /// Render a bake as the eye sees it (PNG): the rasterized bake, the exact reference, or the
    /// texel-error heat map between them.
    Render {
        /// The scene file (TOML); omitted: the built-in demo.
        scene: Option<PathBuf>,
        /// The frame to render (0-based).
        #[arg(long, default_value_t = 0)]
        frame: u32,
        /// Output PNG; default out/<scene>.png (.reference.png, .diff.png).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Image size WxH in pixels; default 768 wide at the eye's aspect ratio.
        #[arg(long, value_parser = parse_size)]
        size: Option<(u32, u32)>,
        /// Render the exact per-pixel reference instead of the bake.
        #[arg(long, conflicts_with = "diff")]
        reference: bool,
        /// Write the heat map of the texture error (texels) and print its max / p99.
        #[arg(long)]
        diff: bool,
        /// Bake without refinement.
        #[arg(long)]
        no_refine: bool,
        /// Print nothing but errors (and the diff figures).
        #[arg(short, long)]
        quiet: bool,
    },
    /// Bake each item across tolerances (and intersect methods where they apply): a table of
    /// time, triangles, bytes and measured error, and an SVG plot of time against error next to
    /// the scene's output (<output>.sweep.svg, .sweep.csv).
    Sweep {
        /// The scene file (TOML); omitted: the built-in demo.
        scene: Option<PathBuf>,
        /// Tolerances in texels, comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = slidecast::sweep::DEFAULT_TOLERANCES)]
        tolerances: Vec<f64>,
        /// Runs per configuration (the median time is reported).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100))]
        repeat: u32,
        /// Only the item's own method and intersect method.
        #[arg(long, conflicts_with = "baselines")]
        own_method_only: bool,
        /// Also the 2003 baselines (intersect newton / march), which can be very slow.
        #[arg(long)]
        baselines: bool,
        /// The SVG plot's path (the CSV goes beside it); default: next to the scene's output.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Bake many scenes in one process across cores: one progress bar, a summary table; a failed
    /// scene does not stop the others, and the exit code names that some failed.
    Batch {
        /// The scene files (TOML).
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
        /// Write every output into this folder as <scene stem>.glb (or .gltf).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Threads (default: RAYON_NUM_THREADS or all cores).
        #[arg(short, long, value_parser = clap::value_parser!(u32).range(1..=4096))]
        jobs: Option<u32>,
        /// Bake only scenes k with k mod n = i (i/n, 0 <= i < n), for spreading a batch over
        /// machines.
        #[arg(long)]
        shard: Option<slidecast::batch::Shard>,
        /// Do not refine.
        #[arg(long)]
        no_refine: bool,
        /// Print only the failures.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Print a shell completion script on stdout, made from these flags (e.g. `slidecast
    /// completions bash > ~/.local/share/bash-completion/completions/slidecast`).
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Write the man pages made from these flags: slidecast.1 and one per subcommand
    /// (slidecast-bake.1, ...) into DIR with -o, else slidecast.1 on stdout.
    Man {
        /// The folder to write the pages into (created if missing).
        #[arg(short, long, value_name = "DIR")]
        output: Option<PathBuf>,
    },
}

/// `completions` and `man` (see [`cli::docs`]).
fn docs_command(command: Command) -> ExitCode {
    use clap::CommandFactory;
    use std::io::Write;
    let bytes = match command {
        Command::Completions { shell } => cli::docs::completions(&mut Cli::command(), shell),
        Command::Man { output } => {
            let pages = match cli::docs::man_pages(Cli::command()) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("error: rendering the man pages: {e}");
                    return ExitCode::from(1);
                }
            };
            match output {
                None => pages
                    .into_iter()
                    .next()
                    .map(|(_, roff)| roff)
                    .unwrap_or_default(),
                Some(dir) => match cli::docs::write_pages(&dir, &pages) {
                    Ok(written) => {
                        let names: Vec<String> =
                            written.iter().map(|p| p.display().to_string()).collect();
                        format!("wrote {}\n", names.join(", ")).into_bytes()
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::from(1);
                    }
                },
            }
        }
        _ => return ExitCode::from(1),
    };
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(&bytes).and_then(|()| out.flush());
    ExitCode::SUCCESS
}

fn batch_command(
    scenes: Vec<PathBuf>,
    output: Option<PathBuf>,
    jobs: Option<u32>,
    shard: Option<slidecast::batch::Shard>,
    no_refine: bool,
    quiet: bool,
) -> ExitCode {
    use slidecast::batch::{BatchOptions, run_batch, summary};
    use std::io::IsTerminal;
    let options = BatchOptions {
        out_dir: output,
        jobs: jobs.map(|j| j as usize),
        shard,
        no_refine,
    };
    let count = match shard {
        Some(s) => s.select(&scenes).len(),
        None => scenes.len(),
    };
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(count as u64);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} scenes, {elapsed} {msg}")
        {
            bar.set_style(style);
        }
        bar
    });
    let report = run_batch(&scenes, &options, |o| {
        if let Some(bar) = &bar {
            bar.set_message(o.scene.display().to_string());
            bar.inc(1);
        }
    });
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let report = match report {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    if !quiet {
        emit(&[summary(&report).trim_end_matches('\n')]);
    }
    let failed = report.failed();
    if failed.is_empty() {
        return ExitCode::SUCCESS;
    }
    for f in &failed {
        if let Some(line) = slidecast::batch::failure_line(f) {
            eprintln!("error: {line}");
        }
    }
    eprintln!(
        "error: {} of {} scenes failed: {}",
        failed.len(),
        report.outcomes.len(),
        failed
            .iter()
            .map(|f| f.scene.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let all_bad_input = failed
        .iter()
        .all(|f| f.result.as_ref().is_err_and(|e| e.bad_input));
    ExitCode::from(if all_bad_input { 2 } else { 1 })
}

fn sweep_command(
    scene_path: Option<PathBuf>,
    tolerances: Vec<f64>,
    repeat: u32,
    own_method_only: bool,
    baselines: bool,
    output: Option<PathBuf>,
) -> ExitCode {
    use slidecast::sweep::{
        SweepOptions, csv, sweep, sweep_paths, table_header, table_line, write_svg,
    };
    let scene = match load(scene_path.as_deref()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let fail = |e: slidecast::sweep::SweepError| {
        eprintln!("error: {e}");
        ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
    };
    let (csv_path, svg_path) = match output {
        Some(svg) => (svg.with_extension("csv"), svg),
        None => sweep_paths(&scene),
    };
    let scratch = std::env::temp_dir().join(format!("slidecast-sweep-{}", std::process::id()));
    if let Err(e) = std::fs::create_dir_all(&scratch) {
        eprintln!("error: {}: {e}", scratch.display());
        return ExitCode::from(1);
    }
    let options = SweepOptions {
        tolerances,
        repeat: repeat as usize,
        all_ways: !own_method_only,
        baselines,
    };
    emit(&[table_header()]);
    let rows = sweep(&scene, &options, &scratch, |r| emit(&[table_line(r)]));
    let _ = std::fs::remove_dir_all(&scratch);
    let rows = match rows {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    let title = format!(
        "slidecast sweep: {} (time against measured error)",
        scene.path.display()
    );
    if let Err(e) = write_svg(&rows, &svg_path, &title) {
        return fail(e);
    }
    if let Err(e) = std::fs::write(&csv_path, csv(&rows)) {
        eprintln!("error: {}: {e}", csv_path.display());
        return ExitCode::from(1);
    }
    emit(&[format!(
        "wrote {} and {}",
        svg_path.display(),
        csv_path.display()
    )]);
    ExitCode::SUCCESS
}

/// `WxH` with both sides in 1..=MAX_SIDE.
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WxH (e.g. 512x512)"))?;
    let side = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("`{v}` in `{s}` is not a whole number of pixels"))
    };
    let (w, h) = (side(w)?, side(h)?);
    slidecast::render::check_size(w, h).map_err(|e| e.to_string())?;
    Ok((w, h))
}

/// The default output of a render: out/<stem><suffix>.png.
fn render_output(scene: Option<&std::path::Path>, suffix: &str) -> PathBuf {
    let stem = scene
        .and_then(|p| p.file_stem())
        .and_then(|s| s.to_str())
        .unwrap_or("demo");
    PathBuf::from("out").join(format!("{stem}{suffix}.png"))
}

fn render_command(
    scene_path: Option<PathBuf>,
    frame: u32,
    output: Option<PathBuf>,
    size: Option<(u32, u32)>,
    mode: slidecast::render::RenderMode,
    no_refine: bool,
    quiet: bool,
) -> ExitCode {
    use slidecast::render::{RenderMode, RenderOptions, default_size, render, write_png};
    let fail = |e: slidecast::render::RenderError| {
        eprintln!("error: {e}");
        ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
    };
    let scene = match load(scene_path.as_deref()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let (width, height) = match size.map_or_else(|| default_size(&scene, 768), Ok) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    let options = RenderOptions {
        frame,
        width,
        height,
        no_refine,
    };
    let rendered = match render(&scene, mode, &options) {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    let suffix = match mode {
        RenderMode::Raster => "",
        RenderMode::Reference => ".reference",
        RenderMode::Diff => ".diff",
    };
    let file = output.unwrap_or_else(|| render_output(scene_path.as_deref(), suffix));
    if let Some(input) = scene.input_at(&file) {
        eprintln!(
            "error: {}: is {}, which the scene reads; writing the render there would replace \
             that input; expected another output path",
            file.display(),
            input.display()
        );
        return ExitCode::from(2);
    }
    if let Err(e) = write_png(&file, &rendered.image) {
        return fail(e);
    }
    if let Some(d) = &rendered.diff {
        emit(&[format!(
            "texture error max {:.4} / p99 {:.4} texels over {} pixels ({} on silhouettes, measured along the normal; tolerance {}); {} pixels see different items; {} silhouette pixels unresolved (ray difference up to {:.3} texels){}",
            d.max,
            d.p99,
            d.compared,
            d.grazing,
            scene.output.tolerance,
            d.mismatched,
            d.unresolved,
            d.unresolved_max,
            if d.excluded > 0 {
                format!(
                    "; {} pixels on mesh texture nodes not compared (the mesh's own UVs, exact by construction)",
                    d.excluded
                )
            } else {
                String::new()
            }
        )]);
    }
    if !quiet {
        emit(&[format!(
            "wrote {} ({width}x{height}, frame {frame}; bake {:.3} s, raster {:.3} s, reference {:.3} s)",
            file.display(),
            rendered.bake_seconds,
            rendered.raster_seconds,
            rendered.reference_seconds
        )]);
    }
    ExitCode::SUCCESS
}

/// The scene `bake` reads: a file, stdin (`-`) or the demo (`None`), with the `--set`
/// overrides applied (see `slidecast::scene::overrides`).
fn load_input(
    scene: Option<&std::path::Path>,
    sets: &[String],
) -> Result<slidecast::scene::Scene, String> {
    use slidecast::scene::overrides::{OverrideError, apply_overrides};
    use slidecast::scene::{DEMO_SCENE, parse_scene};
    use std::io::Read;
    let (text, path, base) = match scene {
        Some(p) if p.as_os_str() == "-" => {
            let mut text = String::new();
            std::io::stdin()
                .read_to_string(&mut text)
                .map_err(|e| format!("stdin: {e}"))?;
            (text, PathBuf::from("stdin.toml"), PathBuf::from("."))
        }
        Some(p) if sets.is_empty() => return load(Some(p)).map_err(|e| e.to_string()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            let base = p.parent().map(PathBuf::from).unwrap_or_default();
            (text, p.to_path_buf(), base)
        }
        None if sets.is_empty() => return load(None).map_err(|e| e.to_string()),
        None => (
            DEMO_SCENE.to_owned(),
            PathBuf::from("demo.toml"),
            PathBuf::from("."),
        ),
    };
    let text = match apply_overrides(&text, sets) {
        Ok(t) => t,
        // not TOML: the checks say so as without --set, naming the file, line and column
        Err(OverrideError::Text(e)) => {
            return Err(match parse_scene(&text, &path, &base) {
                Err(scene_error) => scene_error.to_string(),
                Ok(_) => format!("{}: {e}", path.display()),
            });
        }
        Err(e) => return Err(e.to_string()),
    };
    parse_scene(&text, &path, &base).map_err(|e| e.to_string())
}

/// On SIGINT or SIGTERM: remove the temporaries being written (an existing output stays as it
/// was) and exit with 128 + the signal's number (130, 143), as a shell reports a process the
/// signal ended. The handler runs on a thread of its own (signal-hook's iterator), not in the
/// signal's context, so it may take locks and remove files.
fn exit_cleanly_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return; // the default action (end the process) stays
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            slidecast::export::files::remove_temporaries_for_exit();
            std::process::exit(128 + signal);
        }
    });
}

fn main() -> ExitCode {
    exit_cleanly_on_signals();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    if let Some(bytes) = cli.max_memory {
        slidecast::scene::budget::set_max_memory(bytes);
    }
    match cli.command {
        c @ (Command::Completions { .. } | Command::Man { .. }) => docs_command(c),
        Command::Batch {
            scenes,
            output,
            jobs,
            shard,
            no_refine,
            quiet,
        } => batch_command(scenes, output, jobs, shard, no_refine, quiet),
        Command::Sweep {
            scene,
            tolerances,
            repeat,
            own_method_only,
            baselines,
            output,
        } => sweep_command(
            scene,
            tolerances,
            repeat,
            own_method_only,
            baselines,
            output,
        ),
        Command::Render {
            scene,
            frame,
            output,
            size,
            reference,
            diff,
            no_refine,
            quiet,
        } => {
            use slidecast::render::RenderMode;
            let mode = match (reference, diff) {
                (_, true) => RenderMode::Diff,
                (true, false) => RenderMode::Reference,
                (false, false) => RenderMode::Raster,
            };
            render_command(scene, frame, output, size, mode, no_refine, quiet)
        }
        Command::Bake {
            scene,
            sets,
            json,
            output,
            no_refine,
            frames,
            compress,
            quiet,
        } => {
            let mut scene = match load_input(scene.as_deref(), &sets) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            if let Some(n) = frames {
                scene.output.frames = scene.output.frames.min(n);
            }
            if let Some(c) = compress
                .as_deref()
                .and_then(slidecast::scene::Compress::from_name)
            {
                scene.output.compress = c;
            }
            let bar = Bar::new(!quiet);
            let result = bake_scene_watched(&scene, &BakeOptions { output, no_refine }, &bar);
            bar.finish();
            match result {
                Ok(report) => {
                    // stdout holds the JSON alone, or the text report
                    if json {
                        emit(&[report_json(&report).to_string()]);
                    } else if !quiet {
                        emit(&bake_lines(&report));
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
                }
            }
        }
    }
}
