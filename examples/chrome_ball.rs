//! The chrome ball benchmark of the reflection bake: bake time against texture error for a
//! unit ball reflecting a 512 x 512 picture, at several tolerances, and (with `--pov DIR`) the
//! POV-Ray 3.7 scene of the same view, 512 x 512, written to `DIR/ball.pov` (with the picture
//! as `DIR/poster.png`) for timing POV-Ray beside it.
//!
//! ```text
//! RAYON_NUM_THREADS=1 cargo run --release --example chrome_ball [-- --pov /tmp/pov]
//! (cd /tmp/pov && povray +Iball.pov +Oball.png +W512 +H512 +WT1 -D)
//! cargo run --release --example chrome_ball -- --runs 1 --check-pov /tmp/pov
//! ```
//!
//! `--check-pov DIR` projects every baked vertex into POV-Ray's camera and compares the rendered
//! pixel with the poster's texel at the vertex's UV (on uniform areas of the poster): the two
//! show the same view.
//!
//! Each line: tolerance, median wall time of the bake over the runs (one thread when
//! `RAYON_NUM_THREADS=1`), CPU time per run (all threads, averaged over the runs), triangles,
//! measured max / p99 error (texels), refinement rounds. `--tolerance T` bakes only at `T`,
//! `--runs N` sets the runs per tolerance (default 21).

use std::time::Instant;

use glam::{DVec2, DVec3};
use slidecast::bake::reflection::{ReflectionInput, bake_reflection};
use slidecast::geom::{Similarity, SlideFrame};
use slidecast::surface::{PosedSurface, Sphere};

/// The view: eye, the ball, the picture (size, centre, normal, up) and the camera target.
pub struct View {
    pub eye: DVec3,
    pub target: DVec3,
    pub center: DVec3,
    pub radius: f64,
    pub picture: SlideFrame,
}

pub fn view() -> View {
    let center = DVec3::ZERO;
    let normal = DVec3::new(0.0, 3.0, -4.0).normalize();
    let picture = SlideFrame::new(DVec3::new(0.0, -3.0, 4.0), -normal, DVec3::Z, 0.0, 4.0, 4.0)
        .expect("picture frame");
    View {
        eye: DVec3::new(0.0, -5.0, 1.0),
        target: center,
        center,
        radius: 1.0,
        picture,
    }
}

fn ball(v: &View) -> PosedSurface {
    PosedSurface::new(
        "ball",
        Box::new(Sphere {
            center: v.center,
            radius: v.radius,
        }),
        Similarity::IDENTITY,
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let v = view();
    let mirror = ball(&v);
    let runs: usize = arg(&args, "--runs").unwrap_or(21.0) as usize;
    // the ball's starting tessellation: longitude x latitude cells
    let res = match arg(&args, "--resolution") {
        Some(n) => [n as u32, (n as u32 / 2).max(1)],
        None => [24, 12],
    };
    let tolerances: Vec<f64> = match arg(&args, "--tolerance") {
        Some(t) => vec![t],
        None => vec![4.0, 2.0, 1.0, 0.5, 0.25],
    };
    println!("tolerance  median_ms  cpu_ms  triangles  error_max  error_p99  rounds");
    for tolerance in tolerances {
        let input = ReflectionInput {
            mirror: &mirror,
            eye: v.eye,
            picture: v.picture,
            texels: DVec2::new(512.0, 512.0),
            resolution: res,
            reflectance: 1.0,
            tolerance,
            refine: true,
        };
        let mut times = Vec::new();
        let mut last = None;
        let cpu0 = cpu_seconds();
        for _ in 0..runs {
            let t0 = Instant::now();
            let m = bake_reflection(&input);
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            last = Some(m);
        }
        let cpu = (cpu_seconds() - cpu0) / runs as f64 * 1e3;
        times.sort_by(f64::total_cmp);
        let m = last.expect("one run");
        println!(
            "{tolerance:9}  {:9.2}  {cpu:6.2}  {:9}  {:9.3}  {:9.3}  {:6}",
            times[times.len() / 2],
            m.stats.triangles,
            m.stats.error_max,
            m.stats.error_p99,
            m.stats.rounds
        );
    }
    if let Some(i) = args.iter().position(|a| a == "--pov") {
        let dir = std::path::PathBuf::from(args.get(i + 1).expect("--pov DIR"));
        std::fs::create_dir_all(&dir).expect("create the POV-Ray folder");
        write_pov(&v, &dir);
        println!("wrote {}", dir.join("ball.pov").display());
    }
    if let Some(i) = args.iter().position(|a| a == "--check-pov") {
        let dir = std::path::PathBuf::from(args.get(i + 1).expect("--check-pov DIR"));
        check_pov(&v, &mirror, &dir);
    }
}

/// Compares POV-Ray's render (`DIR/ball.png`, 512 x 512) with the bake: each baked vertex is
/// projected into POV-Ray's camera and the rendered pixel compared with the poster's texel at the
/// vertex's UV (the same view shows the same texel there).
fn check_pov(v: &View, mirror: &PosedSurface, dir: &std::path::Path) {
    let render = image::open(dir.join("ball.png"))
        .expect("ball.png")
        .to_rgb8();
    let poster = image::open(dir.join("poster.png"))
        .expect("poster.png")
        .to_rgb8();
    let input = ReflectionInput {
        mirror,
        eye: v.eye,
        picture: v.picture,
        texels: DVec2::new(512.0, 512.0),
        resolution: [24, 12],
        reflectance: 1.0,
        tolerance: 0.5,
        refine: true,
    };
    let m = bake_reflection(&input);
    let d = (v.target - v.eye).normalize();
    let right = d.cross(DVec3::Z).normalize();
    let up = right.cross(d);
    let half = (15.0f64).to_radians().tan();
    let (mut agree, mut total) = (0, 0);
    for vert in &m.vertices {
        let p = vert.at.point - v.eye;
        let (x, y) = (p.dot(right) / p.dot(d), p.dot(up) / p.dot(d));
        let (px, py) = (
            (0.5 + x / (2.0 * half)) * 512.0,
            (0.5 - y / (2.0 * half)) * 512.0,
        );
        let (tx, ty) = (vert.uv.x * 511.0, vert.uv.y * 511.0);
        if !(2.0..510.0).contains(&px) || !(2.0..510.0).contains(&py) {
            continue;
        }
        // only where the poster is uniform around the texel (no edge to blur the comparison)
        let c = poster.get_pixel(tx as u32, ty as u32).0;
        let uniform = [(-3i32, 0i32), (3, 0), (0, -3), (0, 3)]
            .iter()
            .all(|(dx, dy)| {
                let q = poster
                    .get_pixel(
                        (tx as i32 + dx).clamp(0, 511) as u32,
                        (ty as i32 + dy).clamp(0, 511) as u32,
                    )
                    .0;
                q == c
            });
        if !uniform {
            continue;
        }
        let r = render.get_pixel(px as u32, py as u32).0;
        let dist = (0..3)
            .map(|k| (r[k] as f64 - c[k] as f64).abs())
            .fold(0.0, f64::max);
        total += 1;
        if dist <= 24.0 {
            agree += 1;
        }
    }
    println!(
        "POV-Ray check: {agree} of {total} baked vertices (on uniform poster areas) show the poster's colour in POV-Ray's render"
    );
}

fn arg(args: &[String], name: &str) -> Option<f64> {
    let i = args.iter().position(|a| a == name)?;
    args.get(i + 1)?.parse().ok()
}

/// CPU time of the whole process (all threads), seconds: utime + stime of /proc/self/stat
/// (Linux, 100 ticks per second; average over many runs for a per-run figure).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| {
        fields
            .get(i)
            .and_then(|s| s.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // fields after the command: state is 0, utime is 11, stime is 12
    (tick(11) + tick(12)) / 100.0
}

/// POV-Ray is left-handed with y up: a slidecast point (x, y, z) is written as <x, z, y>.
fn pov(p: DVec3) -> String {
    format!("<{:.9}, {:.9}, {:.9}>", p.x, p.z, p.y)
}

fn write_pov(v: &View, dir: &std::path::Path) {
    let poster = slidecast::scene::image::test_card(512, 512).rgba;
    poster
        .save(dir.join("poster.png"))
        .expect("write poster.png");
    let f = &v.picture;
    // the image's unit square mapped onto the picture: POV's image_map lies in x, y of [0, 1]^2
    // with y up; u along `right`, (1 - v) along `up`.
    let origin = f.point_at(DVec2::new(0.0, 1.0));
    let ex = f.right * f.width;
    let ey = f.up * f.height;
    let ez = ex.cross(ey).normalize();
    let m = |a: DVec3| format!("{:.9}, {:.9}, {:.9}", a.x, a.z, a.y);
    let pov_text = format!(
        "// The chrome ball of examples/chrome_ball.rs, as POV-Ray sees it (512 x 512).
#version 3.7;
global_settings {{ assumed_gamma 1.0 max_trace_level 5 }}
camera {{ perspective location {eye} look_at {target} right x up y angle 30 }}
background {{ color rgb 0 }}
sphere {{ {center}, {radius} texture {{ pigment {{ color rgb 0 }} finish {{ reflection 1 ambient 0 diffuse 0 }} }} }}
box {{ <0, 0, 0>, <1, 1, 0.0001>
  texture {{ pigment {{ image_map {{ png \"poster.png\" once interpolate 2 }} }} finish {{ ambient 1 diffuse 0 emission 0 }} }}
  matrix < {mx}, {my}, {mz}, {o} >
}}
",
        eye = pov(v.eye),
        target = pov(v.target),
        center = pov(v.center),
        radius = v.radius,
        mx = m(ex),
        my = m(ey),
        mz = m(ez * 1.0),
        o = m(origin),
    );
    std::fs::write(dir.join("ball.pov"), pov_text).expect("write ball.pov");
}
