//! The `slidecast` command: flags, progress and exit codes; the work is in the library.
//!
//! Exit codes: 0 success, 1 internal failure (e.g. the output could not be written), 2 bad input
//! (scene, image, mesh, flag).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use slidecast::run::{BakeOptions, BakeReport, bake_scene, load};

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
        if item.node.starts_with("illusion:") {
            eprintln!(
                "{}: {} triangles fell back (no P3P solution)",
                item.node, s.p3p_fallbacks
            );
        }
    }
    eprintln!("wrote {} ({} bytes)", report.file.display(), report.bytes);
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
            match bake_scene(&scene, &BakeOptions { output, no_refine }) {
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
