//! The `slidecast` command: flags, progress and exit codes; the work is in the library.
//!
//! Exit codes: 0 success, 1 internal failure (e.g. the output could not be written), 2 bad input
//! (scene, image, mesh, flag).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use slidecast::progress::Progress;
use slidecast::run::{BakeOptions, BakeReport, bake_scene_watched, load};

/// The bar appears only once a bake has run this long (short bakes print just their report).
const BAR_DELAY: Duration = Duration::from_millis(400);

/// A progress bar on stderr, drawn only when stderr is a terminal and the bake is not quick.
struct Bar {
    bar: ProgressBar,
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
        self.bar.set_message(if frames > 1 {
            format!("{node} over {frames} frames")
        } else {
            node.to_string()
        });
        self.show_if_slow();
    }
    fn round(&self, round: u32, triangles: usize) {
        let message = self.bar.message();
        let node = message.split(": round").next().unwrap_or_default();
        self.bar
            .set_message(format!("{node}: round {round}, {triangles} triangles"));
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
}

#[derive(Subcommand)]
enum Command {
    /// Bake a scene file (or, with none, the built-in demo) to glTF.
    Bake {
        /// The scene file (TOML); omitted: the built-in demo, written to out/demo.glb.
        scene: Option<PathBuf>,
        /// Output file (.glb or .gltf), instead of the scene's output.file.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Do not refine (shows what refinement buys; the error may exceed the tolerance).
        #[arg(long)]
        no_refine: bool,
        /// Print nothing but errors.
        #[arg(short, long)]
        quiet: bool,
    },
}

fn print_report(report: &BakeReport) {
    for item in &report.items {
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
        eprintln!(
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
            if s.unconverged > 0 {
                format!(", {} triangles unconverged", s.unconverged)
            } else {
                String::new()
            },
            if s.error_fallbacks > 0 {
                format!(", {} error samples fell back", s.error_fallbacks)
            } else {
                String::new()
            },
        );
    }
    let t = &report.timings;
    eprintln!(
        "wrote {} ({} bytes) in {:.2} s: pose {:.2} s, compute {:.2} s, encode {:.2} s, write {:.2} s",
        report.file.display(),
        report.bytes,
        t.total().as_secs_f64(),
        t.pose.as_secs_f64(),
        t.compute.as_secs_f64(),
        t.encode.as_secs_f64(),
        t.write.as_secs_f64()
    );
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cli.command {
        Command::Bake {
            scene,
            output,
            no_refine,
            quiet,
        } => {
            let scene = match load(scene.as_deref()) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let bar = Bar::new(!quiet);
            let result = bake_scene_watched(&scene, &BakeOptions { output, no_refine }, &bar);
            bar.finish();
            match result {
                Ok(report) => {
                    if !quiet {
                        print_report(&report);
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
