//! A scene at one instant: every expression evaluated at `t = frame / fps`, slide frames built,
//! surfaces placed. Values that become invalid at some frame (non-finite, non-positive sizes,
//! `up` parallel to the viewing direction) are errors naming the key, the frame and `t`.

use glam::DVec3;

use super::*;
use crate::geom::{Similarity, SlideFrame, SlideFrameError};
use crate::surface::{
    BoxSurface, Graph, LocalSurface, MeshSurface, Parametric, PlaneSurface, PosedSurface,
    QuarticGraph, Sphere, Torus,
};

/// The observer at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyePose {
    /// The eye point (world metres): the default framing where the scene gives none.
    pub position: DVec3,
    /// The point looked at (world).
    pub target: DVec3,
    /// The up direction as evaluated: checked not parallel to the viewing direction, not
    /// orthogonalised against it.
    pub up: DVec3,
    /// Vertical field of view, radians.
    pub yfov: f64,
    /// Width / height of the view, positive.
    pub aspect: f64,
}

/// A projector at one instant: the lamp and its slide's frame (orthogonal to `L -> M`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProjectorPose {
    /// The lamp `L` (world metres).
    pub light: DVec3,
    /// The slide's frame, its centre `M` and axes.
    pub frame: SlideFrame,
}

/// Everything at one instant.
#[derive(Debug)]
pub struct Pose {
    /// The frame index `i`.
    pub frame: u32,
    /// The time `t = i / fps`, seconds.
    pub t: f64,
    /// The observer.
    pub eye: EyePose,
    /// One per [`Scene::projectors`], same order.
    pub projectors: Vec<ProjectorPose>,
    /// Frames of slides seen as pictures (those with a `normal`), `None` for the others.
    pub pictures: Vec<Option<SlideFrame>>,
    /// One per [`Scene::surfaces`], same order, placed by their transforms.
    pub surfaces: Vec<PosedSurface>,
}

/// The default eye looks at the scene's centre from this direction (from the front right, above).
const DEFAULT_EYE_DIRECTION: DVec3 = DVec3::new(0.55, -0.75, 0.45);

struct At<'a> {
    scene: &'a Scene,
    frame: u32,
    t: f64,
}

impl At<'_> {
    fn err(&self, line: usize, key: &str, message: impl Into<String>) -> SceneError {
        SceneError::AtFrame {
            path: self.scene.path.clone(),
            line,
            key: key.to_string(),
            frame: self.frame,
            t: self.t,
            message: message.into(),
        }
    }
    fn scalar(&self, s: &Scalar) -> Result<f64, SceneError> {
        let v = s.expr.eval(&[self.t]);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(
                s.line,
                &s.key,
                format!("evaluates to {v}; expected a finite number"),
            ))
        }
    }
    fn positive(&self, s: &Scalar) -> Result<f64, SceneError> {
        let v = self.scalar(s)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(
                s.line,
                &s.key,
                format!("is {v}; expected a positive number"),
            ))
        }
    }
    fn vector(&self, v: &Vector) -> Result<DVec3, SceneError> {
        Ok(DVec3::new(
            self.scalar(&v.xyz[0])?,
            self.scalar(&v.xyz[1])?,
            self.scalar(&v.xyz[2])?,
        ))
    }
    fn direction(&self, v: &Vector) -> Result<DVec3, SceneError> {
        let d = self.vector(v)?;
        d.try_normalize()
            .ok_or_else(|| self.err(v.line, &v.key, "is the zero vector; expected a direction"))
    }
}

impl Scene {
    /// The scene at frame `frame` (`t = frame / fps`).
    pub fn pose(&self, frame: u32) -> Result<Pose, SceneError> {
        let at = At {
            scene: self,
            frame,
            t: self.frame_time(frame),
        };
        let mut surfaces = Vec::with_capacity(self.surfaces.len());
        for s in &self.surfaces {
            surfaces.push(self.pose_surface(&at, s)?);
        }
        let mut projectors = Vec::with_capacity(self.projectors.len());
        for p in &self.projectors {
            let light = at.vector(&p.light)?;
            let slide = &self.slides[p.slide];
            let center = at.vector(&slide.center)?;
            let frame = self.slide_frame(&at, slide, center, center - light).map_err(|e| match e {
                SlideFrameError::ZeroForward => at.err(p.light.line, &p.light.key, format!("the lamp is at the centre of slide \"{}\"", slide.name)),
                SlideFrameError::UpParallel => at.err(slide.up.line, &slide.up.key, format!("is parallel to the projector \"{}\"'s axis L -> M; expected a direction across it", p.name)),
            })?;
            projectors.push(ProjectorPose { light, frame });
        }
        let mut pictures = Vec::with_capacity(self.slides.len());
        for slide in &self.slides {
            let picture = match &slide.normal {
                Some(n) => {
                    let center = at.vector(&slide.center)?;
                    let normal = at.direction(n)?;
                    Some(self.slide_frame(&at, slide, center, -normal).map_err(|_| {
                        at.err(slide.up.line, &slide.up.key, "is parallel to the slide's normal; expected a direction in the picture's plane")
                    })?)
                }
                None => None,
            };
            pictures.push(picture);
        }

        let fov = at.positive(&self.eye.fov)?;
        if fov >= 180.0 {
            return Err(at.err(
                self.eye.fov.line,
                &self.eye.fov.key,
                format!("is {fov} degrees; expected less than 180"),
            ));
        }
        let aspect = at.positive(&self.eye.aspect)?;
        let up = at.direction(&self.eye.up)?;
        let bounds = surfaces
            .iter()
            .fold(crate::geom::Aabb::EMPTY, |b, s| b.union(s.bounds()));
        let target = match &self.eye.target {
            Some(t) => at.vector(t)?,
            None if bounds.is_empty() => DVec3::ZERO,
            None => bounds.center(),
        };
        let position = match &self.eye.position {
            Some(p) => at.vector(p)?,
            None => {
                let radius = 0.5 * bounds.diagonal().max(1.0);
                let half = 0.5 * fov.to_radians() * aspect.min(1.0);
                target + DEFAULT_EYE_DIRECTION.normalize() * (1.15 * radius / half.sin())
            }
        };
        if (target - position).length() == 0.0 {
            return Err(at.err(
                self.eye.position.as_ref().map_or(0, |p| p.line),
                "eye.target",
                "is the eye's position; expected a point to look at",
            ));
        }
        if (target - position).normalize().cross(up).length() < 1e-6 {
            return Err(at.err(
                self.eye.up.line,
                "eye.up",
                format!(
                    "is ({}, {}, {}), parallel to the viewing direction from ({}, {}, {}) to \
                     ({}, {}, {}); expected a direction across it",
                    up.x,
                    up.y,
                    up.z,
                    position.x,
                    position.y,
                    position.z,
                    target.x,
                    target.y,
                    target.z
                ),
            ));
        }
        let eye = EyePose {
            position,
            target,
            up,
            yfov: fov.to_radians(),
            aspect,
        };
        Ok(Pose {
            frame,
            t: at.t,
            eye,
            projectors,
            pictures,
            surfaces,
        })
    }

    fn slide_frame(
        &self,
        at: &At,
        slide: &SlideDef,
        center: DVec3,
        forward: DVec3,
    ) -> Result<SlideFrame, SlideFrameError> {
        let width = at
            .positive(&slide.size[0])
            .map_err(|_| SlideFrameError::ZeroForward);
        let height = at
            .positive(&slide.size[1])
            .map_err(|_| SlideFrameError::ZeroForward);
        let up = at.vector(&slide.up).unwrap_or(DVec3::Z);
        let rotation = at.scalar(&slide.rotation).unwrap_or(0.0).to_radians();
        SlideFrame::new(center, forward, up, rotation, width?, height?)
    }

    /// Checks every frame's values once, before any geometry runs (sizes, directions, finite
    /// expressions), so a bad value at frame 97 fails the bake before frame 0 is computed.
    pub fn check_frames(&self) -> Result<(), SceneError> {
        for frame in 0..self.output.frames {
            let at = At {
                scene: self,
                frame,
                t: self.frame_time(frame),
            };
            for slide in &self.slides {
                at.positive(&slide.size[0])?;
                at.positive(&slide.size[1])?;
                at.vector(&slide.center)?;
                at.vector(&slide.up)?;
                at.scalar(&slide.rotation)?;
            }
            for p in &self.projections {
                let b = at.scalar(&p.brightness)?;
                if !(0.0..=1.0).contains(&b) {
                    return Err(at.err(
                        p.brightness.line,
                        &p.brightness.key,
                        format!("is {b}; expected a number from 0 to 1"),
                    ));
                }
            }
            for s in &self.surfaces {
                self.surface_values(&at, s)?;
            }
            for r in &self.reflections {
                let v = at.scalar(&r.reflectance)?;
                if !(0.0..=1.0).contains(&v) {
                    return Err(at.err(
                        r.reflectance.line,
                        &r.reflectance.key,
                        format!("is {v}; expected a number from 0 to 1"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Evaluates and checks a surface's values without building it.
    fn surface_values(&self, at: &At, s: &SurfaceDef) -> Result<(), SceneError> {
        if let Some(t) = &s.transform {
            at.vector(&t.translate)?;
            at.vector(&t.rotate)?;
            at.positive(&t.scale)?;
        }
        match &s.kind {
            SurfaceKind::Sphere { center, radius } => {
                at.vector(center)?;
                at.positive(radius)?;
            }
            SurfaceKind::Torus {
                center,
                axis,
                major,
                minor,
            } => {
                at.vector(center)?;
                at.direction(axis)?;
                at.positive(major)?;
                at.positive(minor)?;
            }
            SurfaceKind::Plane {
                center,
                normal,
                size,
            } => {
                at.vector(center)?;
                at.direction(normal)?;
                at.positive(&size[0])?;
                at.positive(&size[1])?;
            }
            SurfaceKind::Box { center, size } => {
                at.vector(center)?;
                for s in size {
                    at.positive(s)?;
                }
            }
            SurfaceKind::Quartic { cx, cy, d, .. } => {
                for c in cx.iter().chain(cy) {
                    at.scalar(c)?;
                }
                at.scalar(d)?;
            }
            SurfaceKind::Graph { z, x, y } => {
                // The height must be finite over the whole domain: sample the tessellation grid.
                let [nx, ny] = s.resolution;
                for j in 0..=ny {
                    for i in 0..=nx {
                        let px = x[0] + (x[1] - x[0]) * i as f64 / nx as f64;
                        let py = y[0] + (y[1] - y[0]) * j as f64 / ny as f64;
                        let v = z.eval(&[px, py, at.t]);
                        if !v.is_finite() {
                            return Err(at.err(s.line, &format!("surface \"{}\".z", s.name), format!("is {v} at (x, y) = ({px}, {py}); expected a finite height over the whole domain")));
                        }
                    }
                }
            }
            SurfaceKind::Parametric { xyz, u, v } => {
                let [nu, nv] = s.resolution;
                for j in 0..=nv {
                    for i in 0..=nu {
                        let pu = u[0] + (u[1] - u[0]) * i as f64 / nu as f64;
                        let pv = v[0] + (v[1] - v[0]) * j as f64 / nv as f64;
                        for (c, e) in ["x", "y", "z"].iter().zip(xyz) {
                            let val = e.eval(&[pu, pv, at.t]);
                            if !val.is_finite() {
                                return Err(at.err(s.line, &format!("surface \"{}\".{c}", s.name), format!("is {val} at (u, v) = ({pu}, {pv}); expected a finite coordinate over the whole domain")));
                            }
                        }
                    }
                }
            }
            SurfaceKind::Mesh { .. } => {}
        }
        Ok(())
    }

    fn pose_surface(&self, at: &At, s: &SurfaceDef) -> Result<PosedSurface, SceneError> {
        self.surface_values(at, s)?;
        let transform = match &s.transform {
            Some(t) => Similarity::from_euler_degrees(
                at.vector(&t.translate)?,
                at.vector(&t.rotate)?,
                at.positive(&t.scale)?,
            ),
            None => Similarity::IDENTITY,
        };
        let local: Box<dyn LocalSurface> = match &s.kind {
            SurfaceKind::Graph { z, x, y } => Box::new(
                Graph::try_new(z, at.t, *x, *y, s.resolution)
                    .map_err(|e| out_of_memory(at, s, e))?,
            ),
            SurfaceKind::Parametric { xyz, u, v } => Box::new(Parametric::new(
                [&xyz[0], &xyz[1], &xyz[2]],
                at.t,
                *u,
                *v,
                s.resolution,
            )),
            SurfaceKind::Sphere { center, radius } => Box::new(Sphere {
                center: at.vector(center)?,
                radius: at.positive(radius)?,
            }),
            SurfaceKind::Torus {
                center,
                axis,
                major,
                minor,
            } => Box::new(Torus::new(
                at.vector(center)?,
                at.direction(axis)?,
                at.positive(major)?,
                at.positive(minor)?,
            )),
            SurfaceKind::Plane {
                center,
                normal,
                size,
            } => Box::new(PlaneSurface::new(
                at.vector(center)?,
                at.direction(normal)?,
                at.positive(&size[0])?,
                at.positive(&size[1])?,
            )),
            SurfaceKind::Box { center, size } => Box::new(BoxSurface::new(
                at.vector(center)?,
                DVec3::new(
                    at.positive(&size[0])?,
                    at.positive(&size[1])?,
                    at.positive(&size[2])?,
                ),
            )),
            SurfaceKind::Quartic { cx, cy, d, x, y } => {
                let mut c = [[0.0; 4]; 2];
                for (k, coeffs) in [cx, cy].iter().enumerate() {
                    for i in 0..4 {
                        c[k][i] = at.scalar(&coeffs[i])?;
                    }
                }
                Box::new(
                    QuarticGraph::try_new(c[0], c[1], at.scalar(d)?, *x, *y, s.resolution)
                        .map_err(|e| out_of_memory(at, s, e))?,
                )
            }
            SurfaceKind::Mesh { mesh, .. } => Box::new(MeshSurface::new((**mesh).clone())),
        };
        Ok(PosedSurface::new(s.name.clone(), local, transform))
    }
}

/// The error when memory for surface `s`'s height bounds (sized by its `resolution`) cannot be
/// had: an allocation that fails is an error, never an abort.
fn out_of_memory(at: &At, s: &SurfaceDef, e: std::collections::TryReserveError) -> SceneError {
    let (_, bytes) = crate::surface::heightfield::HeightBounds::estimated_bytes(
        s.resolution,
        crate::surface::HEIGHT_SAMPLES_PER_CELL,
    );
    at.err(
        s.line,
        &format!("surface \"{}\".resolution", s.name),
        format!(
            "{:?}: the height bounds need {} and the memory cannot be had ({e}); expected a \
             smaller resolution",
            s.resolution,
            crate::scene::budget::human_bytes(bytes)
        ),
    )
}
