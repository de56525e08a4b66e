//! `slidecast batch`: many scenes in one process, across cores.
//!
//! Scenes are loaded, then baked, in parallel on one rayon pool of `jobs` threads (each bake's own
//! parallel loops share that pool, so a large scene does not leave cores idle while small ones
//! finish). A scene that fails (bad file, bad bake, even a panic) is reported with its reason and
//! does not stop the others. Two scenes that would write the same file both fail before anything
//! is baked.
//!
//! Sharding: `--shard i/n` (`0 <= i < n`) keeps the scenes at positions `k` of the list with
//! `k mod n = i`, so `n` machines given the same list in the same order bake disjoint parts that
//! together cover it, with no coordination (Slurm job arrays, GNU parallel, Kubernetes indexed
//! jobs).

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use rayon::prelude::*;

use crate::run::{BakeOptions, BakeReport, bake_scene};
use crate::scene::Scene;

/// `i/n`: this process bakes every scene `k` of the list with `k mod n = i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// `i`, this process's shard, `0 <= i < count`.
    pub index: usize,
    /// `n`, the number of shards, at least 1.
    pub count: usize,
}

/// Why a `--shard` value is not usable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Not two whole numbers separated by `/`.
    #[error("`{0}` is not i/n (two whole numbers, e.g. 0/4)")]
    Syntax(String),
    /// `n` is zero.
    #[error("the shard count in `{0}` must be at least 1")]
    ZeroCount(String),
    /// `i` is not below `n` (shards are numbered from 0).
    #[error("the shard index in `{0}` must be below the count (shards are 0..n-1)")]
    IndexTooLarge(String),
}

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Shard, ShardError> {
        let syntax = || ShardError::Syntax(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(syntax)?;
        let index: usize = i.trim().parse().map_err(|_| syntax())?;
        let count: usize = n.trim().parse().map_err(|_| syntax())?;
        if count == 0 {
            return Err(ShardError::ZeroCount(s.to_string()));
        }
        if index >= count {
            return Err(ShardError::IndexTooLarge(s.to_string()));
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// The items of `list` this shard takes (positions `k` with `k mod n = i`), in order.
    pub fn select<'a, T>(&self, list: &'a [T]) -> Vec<&'a T> {
        list.iter()
            .enumerate()
            .filter(|(k, _)| k % self.count == self.index)
            .map(|(_, t)| t)
            .collect()
    }
}

/// Options of a batch.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    /// Write every output into this folder as `<scene stem>.<ext>` instead of each scene's own
    /// `output.file`.
    pub out_dir: Option<PathBuf>,
    /// Threads (`None`: rayon's default, `RAYON_NUM_THREADS` or all cores).
    pub jobs: Option<usize>,
    /// Bake only this shard of the list (`--shard i/n`); `None`: all of it.
    pub shard: Option<Shard>,
    /// Bake every scene without refinement (`--no-refine`), to see what refinement buys.
    pub no_refine: bool,
}

/// Why one scene failed.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// What went wrong, as the report prints it (the scene error's own message, or the panic's).
    pub message: String,
    /// The scene's input is at fault (else the tool: a write failure or a panic).
    pub bad_input: bool,
}

/// What happened to one scene.
#[derive(Clone, Debug)]
pub struct SceneOutcome {
    /// The scene file as given.
    pub scene: PathBuf,
    /// Its bake report, or why it failed.
    pub result: Result<BakeReport, Failure>,
    /// Loading and baking it, wall clock (not the time it waited for a thread).
    pub seconds: f64,
}

/// A whole batch.
#[derive(Clone, Debug)]
pub struct BatchReport {
    /// In the order given (after sharding).
    pub outcomes: Vec<SceneOutcome>,
    /// The whole batch, wall clock, seconds.
    pub seconds: f64,
    /// Threads the pool ran with.
    pub threads: usize,
}

impl BatchReport {
    /// The outcomes that failed, in order.
    pub fn failed(&self) -> Vec<&SceneOutcome> {
        self.outcomes.iter().filter(|o| o.result.is_err()).collect()
    }
}

/// Why a batch could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// The thread pool could not be built (an internal failure).
    #[error("could not start {jobs} threads: {message}")]
    Pool {
        /// The number of threads asked for.
        jobs: usize,
        /// What rayon said.
        message: String,
    },
}

/// Where a scene's output goes: `out_dir/<stem>.<ext of its output.file>`, or its own file.
pub fn output_for(scene_path: &Path, scene: &Scene, out_dir: Option<&Path>) -> PathBuf {
    match out_dir {
        None => scene.output.file.clone(),
        Some(dir) => {
            let stem = scene_path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("scene");
            let ext = scene
                .output
                .file
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("glb");
            dir.join(format!("{stem}.{ext}"))
        }
    }
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    let what = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown".into());
    format!("internal error (panic): {what}")
}

/// Runs `f`, turning a panic into an internal failure.
fn guarded<T>(f: impl FnOnce() -> Result<T, Failure>) -> Result<T, Failure> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
        Err(Failure {
            message: panic_message(p),
            bad_input: false,
        })
    })
}

/// A loaded scene and where it will be written, or why it could not be loaded.
type Loaded = Result<(Scene, PathBuf), Failure>;

/// Bakes `scenes` (those of the shard), calling `done` as each finishes (from any thread).
pub fn run_batch(
    scenes: &[PathBuf],
    options: &BatchOptions,
    done: impl Fn(&SceneOutcome) + Sync,
) -> Result<BatchReport, BatchError> {
    let clock = Instant::now();
    let picked: Vec<&PathBuf> = match options.shard {
        Some(s) => s.select(scenes),
        None => scenes.iter().collect(),
    };
    let jobs = options.jobs.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| BatchError::Pool {
            jobs,
            message: e.to_string(),
        })?;
    let threads = pool.current_num_threads();
    let outcomes = pool.install(|| {
        // 1. Load every scene and decide its output.
        let loaded: Vec<(f64, Loaded)> = picked
            .par_iter()
            .map(|path| {
                let start = Instant::now();
                let r = guarded(|| {
                    let scene = crate::scene::load_scene(path).map_err(|e| Failure {
                        message: e.to_string(),
                        bad_input: true,
                    })?;
                    let out = output_for(path, &scene, options.out_dir.as_deref());
                    Ok((scene, out))
                });
                (start.elapsed().as_secs_f64(), r)
            })
            .collect();
        // 2. Two scenes writing one file both fail.
        let outputs: Vec<Option<&PathBuf>> = loaded
            .iter()
            .map(|(_, r)| r.as_ref().ok().map(|(_, o)| o))
            .collect();
        let clash = |k: usize| -> Option<&PathBuf> {
            let mine = outputs[k]?;
            (0..outputs.len())
                .find(|&j| j != k && outputs[j] == Some(mine))
                .map(|j| picked[j])
        };
        let clashes: Vec<Option<PathBuf>> = (0..loaded.len())
            .map(|k| clash(k).cloned())
            .collect();
        // 3. Bake.
        loaded
            .into_par_iter()
            .zip(clashes)
            .zip(picked.par_iter())
            .map(|(((load_seconds, r), clash), path)| {
                let start = Instant::now();
                let result = r.and_then(|(scene, file)| {
                    if let Some(other) = clash {
                        return Err(Failure {
                            message: format!(
                                "{} would also be written by {}; give the batch -o DIR or distinct output.file",
                                file.display(),
                                other.display()
                            ),
                            bad_input: true,
                        });
                    }
                    guarded(|| {
                        bake_scene(
                            &scene,
                            &BakeOptions {
                                output: Some(file),
                                no_refine: options.no_refine,
                            },
                        )
                        .map_err(|e| Failure {
                            message: e.to_string(),
                            bad_input: e.is_bad_input(),
                        })
                    })
                });
                let outcome = SceneOutcome {
                    scene: (*path).clone(),
                    result,
                    seconds: load_seconds + start.elapsed().as_secs_f64(),
                };
                done(&outcome);
                outcome
            })
            .collect()
    });
    Ok(BatchReport {
        outcomes,
        seconds: clock.elapsed().as_secs_f64(),
        threads,
    })
}

/// The error line of a failed scene: its message, which names the scene file itself when it
/// is the scene's fault (`broken.toml:5: ...`), else the scene file and the message; `None` for
/// a scene that did not fail.
pub fn failure_line(outcome: &SceneOutcome) -> Option<String> {
    let Err(f) = &outcome.result else { return None };
    let scene = outcome.scene.display().to_string();
    let named = f
        .message
        .strip_prefix(scene.as_str())
        .is_some_and(|rest| rest.starts_with(':'));
    Some(if named {
        f.message.clone()
    } else {
        format!("{scene}: {}", f.message)
    })
}

/// The summary table: one line per scene, then the totals.
pub fn summary(report: &BatchReport) -> String {
    let width = report
        .outcomes
        .iter()
        .map(|o| o.scene.display().to_string().chars().count())
        .fold(5, usize::max);
    let mut s = format!(
        "{:<width$} {:<6} {:>5} {:>10} {:>10} {:>11} {:>8}\n",
        "scene", "status", "items", "triangles", "max texel", "bytes", "seconds"
    );
    for o in &report.outcomes {
        let name = o.scene.display().to_string();
        match &o.result {
            Ok(r) => {
                let triangles: usize = r.items.iter().map(|i| i.stats.triangles).sum();
                let worst = r
                    .items
                    .iter()
                    .map(|i| i.stats.error_max)
                    .fold(0.0, f64::max);
                s.push_str(&format!(
                    "{name:<width$} {:<6} {:>5} {triangles:>10} {worst:>10.4} {:>11} {:>8.2}\n",
                    "ok",
                    r.items.len(),
                    r.bytes,
                    o.seconds
                ));
            }
            Err(f) => s.push_str(&format!(
                "{name:<width$} {:<6} {:>5} {:>10} {:>10} {:>11} {:>8.2}  {}\n",
                "FAILED", "-", "-", "-", "-", o.seconds, f.message
            )),
        }
    }
    let n = report.outcomes.len();
    let failed = report.failed().len();
    s.push_str(&format!(
        "{n} scenes, {} baked, {failed} failed, in {:.2} s on {} threads ({:.2} scenes/s)\n",
        n - failed,
        report.seconds,
        report.threads,
        if report.seconds > 0.0 {
            n as f64 / report.seconds
        } else {
            0.0
        }
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_disjoint_and_cover_the_list() {
        let list: Vec<usize> = (0..23).collect();
        for n in 1..6 {
            let mut all: Vec<usize> = (0..n)
                .flat_map(|i| {
                    Shard { index: i, count: n }
                        .select(&list)
                        .into_iter()
                        .copied()
                        .collect::<Vec<_>>()
                })
                .collect();
            all.sort();
            assert_eq!(all, list, "{n} shards");
        }
    }

    #[test]
    fn shard_syntax_and_ranges() {
        assert_eq!("1/4".parse(), Ok(Shard { index: 1, count: 4 }));
        assert!(matches!(
            "3/2".parse::<Shard>(),
            Err(ShardError::IndexTooLarge(_))
        ));
        assert!(matches!(
            "2/2".parse::<Shard>(),
            Err(ShardError::IndexTooLarge(_))
        ));
        assert!(matches!(
            "0/0".parse::<Shard>(),
            Err(ShardError::ZeroCount(_))
        ));
        for bad in ["1", "a/2", "1/b", "-1/2", ""] {
            assert!(
                matches!(bad.parse::<Shard>(), Err(ShardError::Syntax(_))),
                "{bad}"
            );
        }
    }
}
