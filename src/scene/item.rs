//! The baked items of a scene: what each `[[projection]]`, `[[reflection]]`, `[[illusion]]` and
//! `[[texture]]` becomes, decided once for everyone who needs it (the bake and its report, the reference
//! render, the checks).
//!
//! An [`Item`] is one table's baked output: its [`ItemKind`] (which table, which entry), the node
//! it is written as ([`Item::node_name`], scene-format.md: `projection:<projector>:<surface>`,
//! `reflection:<slide>:<mirror>`, `illusion:<projector>:<surface>`), the slide whose image it
//! shows, and the [`Input`]s its bake reads. It moves over the clip ([`Item::moves`]) when any of
//! its inputs does, that is when an expression the input is made of depends on `t`; a moving item
//! is baked at every frame, a still one once. The rule is conservative: an input whose
//! expressions depend on `t` counts as moving even where their values happen to agree at every
//! frame (the frames are then identical and written as a still, design.md).
//!
//! [`Scene::items`] lists the items in the order they are baked and written: the projections
//! (but those onto a surface with a `[[texture]]`, which the texture carries), then the
//! reflections, the illusions and the textures (`texture:<surface>`), each in file order. Node names join scene names with
//! `:`, so two items can be written as one node (two tables with the same projector and surface,
//! or projector `a:b` on surface `c` and projector `a` on surface `b:c`);
//! [`Scene::check_unique_nodes`] finds that when the scene is loaded (`scene::check`), before
//! anything is baked.

use super::{Scene, SceneError, SlideDef};

/// Which table an item comes from, with its index in that table (0-based, file order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ItemKind {
    /// `[[projection]]` `i`: a projector's slide on a surface.
    Projection(usize),
    /// `[[reflection]]` `i`: a picture seen in a mirror from the eye.
    Reflection(usize),
    /// `[[illusion]]` `i`: the cloud of slide triangles that looks like a projection from the eye.
    Illusion(usize),
    /// `[[texture]]` `i`: the projections onto a surface baked into its own UV texture.
    Texture(usize),
}

impl ItemKind {
    /// The table's name: `projection`, `reflection`, `illusion` (the node name's first part and
    /// the `kind` in the node's extras).
    pub fn name(self) -> &'static str {
        match self {
            ItemKind::Projection(_) => "projection",
            ItemKind::Reflection(_) => "reflection",
            ItemKind::Illusion(_) => "illusion",
            ItemKind::Texture(_) => "texture",
        }
    }

    /// The index in its table.
    pub fn index(self) -> usize {
        match self {
            ItemKind::Projection(i)
            | ItemKind::Reflection(i)
            | ItemKind::Illusion(i)
            | ItemKind::Texture(i) => i,
        }
    }
}

/// Something a bake reads that may change over the clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// Surface `i`'s shape or placement.
    Surface(usize),
    /// Projector `i`: its lamp and its slide's frame (centre, up, rotation, size; a projector's
    /// slide faces the lamp, so its `normal` is not read).
    Projector(usize),
    /// Slide `i` seen as a picture: its frame (centre, normal, up, rotation, size).
    Picture(usize),
    /// Projection `i`'s `brightness`.
    Brightness(usize),
    /// Reflection `i`'s `reflectance`.
    Reflectance(usize),
    /// The eye's position, where a reflection is seen from: its expression, or, when the
    /// position is left to frame the scene, the surfaces it frames.
    EyePosition,
    /// The eye's whole view, whose frustum limits an illusion: position, target, up, field of
    /// view and aspect, and the surfaces when the position or the target frames them.
    EyeView,
}

impl Input {
    /// Whether the input changes with time (see the module doc).
    pub fn moves(self, scene: &Scene) -> bool {
        let any_surface_moves = || scene.surfaces.iter().any(|s| s.moves());
        match self {
            Input::Surface(i) => scene.surfaces[i].moves(),
            Input::Projector(i) => scene.projector_moves(i),
            Input::Picture(i) => picture_moves(&scene.slides[i]),
            Input::Brightness(i) => scene.projections[i].brightness.moves(),
            Input::Reflectance(i) => scene.reflections[i].reflectance.moves(),
            Input::EyePosition => match &scene.eye.position {
                Some(p) => p.moves(),
                None => any_surface_moves(),
            },
            Input::EyeView => {
                let eye = &scene.eye;
                let framing = eye.position.is_none() || eye.target.is_none();
                eye.position.as_ref().is_some_and(|p| p.moves())
                    || eye.target.as_ref().is_some_and(|t| t.moves())
                    || eye.up.moves()
                    || eye.fov.moves()
                    || eye.aspect.moves()
                    || (framing && any_surface_moves())
            }
        }
    }
}

/// Whether a slide seen as a picture changes with time.
fn picture_moves(s: &SlideDef) -> bool {
    s.center.moves()
        || s.normal.as_ref().is_some_and(|n| n.moves())
        || s.up.moves()
        || s.rotation.moves()
        || s.size.iter().any(|x| x.moves())
}

/// One baked item of a scene (see the module doc).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Item {
    kind: ItemKind,
    /// The scene names its node joins, after the kind: `[projector, surface]`, `[slide, mirror]`.
    names: Vec<String>,
    node: String,
    slide: usize,
    line: usize,
    inputs: Vec<Input>,
    moves: bool,
}

impl Item {
    /// The item of `[[projection]]` `i`.
    pub fn projection(scene: &Scene, i: usize) -> Item {
        let p = &scene.projections[i];
        let names = [
            &scene.projectors[p.projector].name,
            &scene.surfaces[p.surface].name,
        ];
        let inputs = vec![
            Input::Surface(p.surface),
            Input::Projector(p.projector),
            Input::Brightness(i),
        ];
        let slide = scene.projectors[p.projector].slide;
        Item::new(
            scene,
            ItemKind::Projection(i),
            &names,
            slide,
            p.line,
            inputs,
        )
    }

    /// The item of `[[reflection]]` `i`.
    pub fn reflection(scene: &Scene, i: usize) -> Item {
        let r = &scene.reflections[i];
        let names = [&scene.slides[r.slide].name, &scene.surfaces[r.mirror].name];
        let inputs = vec![
            Input::EyePosition,
            Input::Surface(r.mirror),
            Input::Picture(r.slide),
            Input::Reflectance(i),
        ];
        Item::new(
            scene,
            ItemKind::Reflection(i),
            &names,
            r.slide,
            r.line,
            inputs,
        )
    }

    /// The item of `[[illusion]]` `i`: the inputs of the projection it imitates, and the view.
    pub fn illusion(scene: &Scene, i: usize) -> Item {
        let il = &scene.illusions[i];
        let p = &scene.projections[il.projection];
        let names = [
            &scene.projectors[p.projector].name,
            &scene.surfaces[p.surface].name,
        ];
        let inputs = vec![
            Input::Surface(p.surface),
            Input::Projector(p.projector),
            Input::Brightness(il.projection),
            Input::EyeView,
        ];
        let slide = scene.projectors[p.projector].slide;
        Item::new(scene, ItemKind::Illusion(i), &names, slide, il.line, inputs)
    }

    /// The item of `[[texture]]` `i`: the surface and every projection it bakes (their lamps,
    /// slides and brightness). Its slide is the first projection's (the texture shows them all).
    pub fn texture(scene: &Scene, i: usize) -> Item {
        let t = &scene.textures[i];
        let names = [&scene.surfaces[t.surface].name];
        let mut inputs = vec![Input::Surface(t.surface)];
        for &p in &t.projections {
            inputs.push(Input::Projector(scene.projections[p].projector));
            inputs.push(Input::Brightness(p));
        }
        let slide = scene.projectors[scene.projections[t.projections[0]].projector].slide;
        Item::new(scene, ItemKind::Texture(i), &names, slide, t.line, inputs)
    }

    /// The item of `kind`, its node `<kind>:<names joined by ':'>`, judged on `scene`.
    fn new(
        scene: &Scene,
        kind: ItemKind,
        names: &[&String],
        slide: usize,
        line: usize,
        inputs: Vec<Input>,
    ) -> Item {
        let names: Vec<String> = names.iter().map(|n| n.to_string()).collect();
        let node = std::iter::once(kind.name())
            .chain(names.iter().map(String::as_str))
            .collect::<Vec<_>>()
            .join(":");
        let moves = inputs.iter().any(|i| i.moves(scene));
        Item {
            kind,
            names,
            node,
            slide,
            line,
            inputs,
            moves,
        }
    }

    /// Which table and entry it is.
    pub fn kind(&self) -> ItemKind {
        self.kind
    }

    /// The node (and mesh) it is written as; a flipbook's or a chunked morph's nodes add
    /// `/<first frame>`.
    pub fn node_name(&self) -> &str {
        &self.node
    }

    /// Index of the slide whose image it shows.
    pub fn slide(&self) -> usize {
        self.slide
    }

    /// The table's key in messages, e.g. `projection[0]`.
    pub fn key(&self) -> String {
        format!("{}[{}]", self.kind.name(), self.kind.index())
    }

    /// The line of its table in the scene file.
    pub fn line(&self) -> usize {
        self.line
    }

    /// What its bake reads.
    pub fn inputs(&self) -> &[Input] {
        &self.inputs
    }

    /// Whether it changes over the clip: baked at every frame, or once.
    pub fn moves(&self) -> bool {
        self.moves
    }
}

impl Scene {
    /// Every baked item, in the order they are baked and written (see the module doc). A
    /// projection onto a surface that has a `[[texture]]` is no item of its own: the texture
    /// carries it.
    pub fn items(&self) -> Vec<Item> {
        let projections = (0..self.projections.len())
            .filter(|&i| !self.is_textured(self.projections[i].surface))
            .map(|i| Item::projection(self, i));
        let reflections = (0..self.reflections.len()).map(|i| Item::reflection(self, i));
        let illusions = (0..self.illusions.len()).map(|i| Item::illusion(self, i));
        let textures = (0..self.textures.len()).map(|i| Item::texture(self, i));
        projections
            .chain(reflections)
            .chain(illusions)
            .chain(textures)
            .collect()
    }

    /// Whether surface `i` has a `[[texture]]` (its decals and grey copy are not written).
    pub fn is_textured(&self, i: usize) -> bool {
        self.textures.iter().any(|t| t.surface == i)
    }

    /// Bad input when two items would be written as one node: the error names the later
    /// table's key and line and the earlier one's.
    pub fn check_unique_nodes(&self) -> Result<(), SceneError> {
        let items = self.items();
        for (k, later) in items.iter().enumerate() {
            if let Some(earlier) = items[..k].iter().find(|e| e.node == later.node) {
                let colon = [earlier, later]
                    .iter()
                    .any(|i| i.names.iter().any(|n| n.contains(':')));
                let why = if colon {
                    " (its names are joined with ':', and a ':' in a name makes them run together)"
                } else {
                    ""
                };
                return Err(SceneError::Invalid {
                    path: self.path.clone(),
                    line: later.line,
                    key: later.key(),
                    message: format!(
                        "is written as node \"{}\", as `{}` (line {}) is{why}; each baked item \
                         needs a node of its own",
                        later.node,
                        earlier.key(),
                        earlier.line
                    ),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_scene;
    use std::path::Path;

    /// A scene with a lamp `lamp` on slide `card`, a picture `poster`, surfaces `sheet` (a
    /// graph, whose height is `z`) and `ball`, an eye at `eye`, and the tables `tables`.
    fn scene(z: &str, eye: &str, tables: &str) -> Scene {
        try_scene(z, eye, tables).unwrap()
    }

    /// The text of [`scene`].
    fn scene_text(z: &str, eye: &str, tables: &str) -> String {
        format!(
            r#"
[output]
frames = 4
[eye]
position = {eye}
target = [0, 0, 0]
[[slide]]
name = "card"
size = [4, 3]
center = [0, -6, 5.5]
[[slide]]
name = "poster"
size = [4, 3]
center = [0, 8, 2]
normal = [0, -1, 0]
[[projector]]
name = "lamp"
light = [0, -11, 10]
slide = "card"
[[surface]]
name = "sheet"
kind = "graph"
z = "{z}"
x = [-8, 8]
y = [-6, 6]
[[surface]]
name = "ball"
kind = "sphere"
center = [0, 0, 3]
radius = 1
{tables}
"#
        )
    }

    /// [`scene`], or why it does not load.
    fn try_scene(z: &str, eye: &str, tables: &str) -> Result<Scene, SceneError> {
        let text = scene_text(z, eye, tables);
        parse_scene(&text, Path::new("t.toml"), Path::new("."))
    }

    const ALL: &str = r#"
[[projection]]
projector = "lamp"
surface = "sheet"
[[reflection]]
mirror = "ball"
slide = "poster"
[[illusion]]
projection = 0
"#;

    #[test]
    fn items_are_named_as_scene_format_md_says_in_bake_order() {
        let s = scene("0", "[10, -10, 5]", ALL);
        let items = s.items();
        let names: Vec<&str> = items.iter().map(Item::node_name).collect();
        assert_eq!(
            names,
            [
                "projection:lamp:sheet",
                "reflection:poster:ball",
                "illusion:lamp:sheet"
            ]
        );
        let keys: Vec<String> = items.iter().map(Item::key).collect();
        assert_eq!(keys, ["projection[0]", "reflection[0]", "illusion[0]"]);
        // each shows its slide: the lamp's card, the mirror's poster, the imitated projection's
        assert_eq!(items.iter().map(Item::slide).collect::<Vec<_>>(), [0, 1, 0]);
        assert!(items.iter().all(|i| !i.moves()), "nothing depends on t");
    }

    #[test]
    fn an_item_moves_exactly_when_an_input_it_reads_moves() {
        // the sheet waves: the projection and its illusion move, the reflection in the ball not
        let s = scene("sin(x + t)", "[10, -10, 5]", ALL);
        let moves: Vec<bool> = s.items().iter().map(Item::moves).collect();
        assert_eq!(moves, [true, false, true]);
        // the eye moves: what is seen from it moves, the projection not
        let s = scene("0", "[\"10 + t\", -10, 5]", ALL);
        let moves: Vec<bool> = s.items().iter().map(Item::moves).collect();
        assert_eq!(moves, [false, true, true]);
        // and each item's own parameters
        let tables = ALL
            .replace(
                "surface = \"sheet\"",
                "surface = \"sheet\"\nbrightness = \"0.5 + 0.1*t\"",
            )
            .replace(
                "slide = \"poster\"",
                "slide = \"poster\"\nreflectance = \"t\"",
            );
        let s = scene("0", "[10, -10, 5]", &tables);
        let moves: Vec<bool> = s.items().iter().map(Item::moves).collect();
        assert_eq!(moves, [true, true, true]);
    }

    /// Whether `input` has a different value at pose `p` than at pose `q`.
    fn differs(
        s: &Scene,
        input: Input,
        p: &crate::scene::pose::Pose,
        q: &crate::scene::pose::Pose,
    ) -> bool {
        let points = |pose: &crate::scene::pose::Pose, i: usize| -> Vec<glam::DVec3> {
            let t = pose.surfaces[i].tessellate([8, 8]);
            t.vertices.iter().map(|v| v.point).collect()
        };
        match input {
            Input::Surface(i) => points(p, i) != points(q, i),
            Input::Projector(i) => p.projectors[i] != q.projectors[i],
            Input::Picture(i) => p.pictures[i] != q.pictures[i],
            Input::Brightness(i) => {
                let b = &s.projections[i].brightness.expr;
                b.eval(&[p.t]) != b.eval(&[q.t])
            }
            Input::Reflectance(i) => {
                let r = &s.reflections[i].reflectance.expr;
                r.eval(&[p.t]) != r.eval(&[q.t])
            }
            Input::EyePosition => p.eye.position != q.eye.position,
            Input::EyeView => p.eye != q.eye,
        }
    }

    #[test]
    fn an_item_said_not_to_move_reads_the_same_inputs_at_every_frame() {
        // Baking a still item once is only right when every input it reads is the same at every
        // frame: evaluate them all and compare. (The converse need not hold: see the module doc.)
        let eyes = ["[10, -10, 5]", "[\"10 + t\", -10, 5]"];
        let heights = ["0", "sin(x + t)"];
        let own = ALL
            .replace(
                "surface = \"sheet\"",
                "surface = \"sheet\"\nbrightness = \"0.6 + 0.1*t\"",
            )
            .replace(
                "slide = \"poster\"",
                "slide = \"poster\"\nreflectance = \"1 - 0.1*t\"",
            );
        let mut seen_moving = 0;
        for tables in [ALL.to_string(), own] {
            for eye in eyes {
                for z in heights {
                    let s = scene(z, eye, &tables);
                    let poses: Vec<_> = (0..s.output.frames).map(|f| s.pose(f).unwrap()).collect();
                    for item in s.items() {
                        let changed = poses[1..].iter().any(|p| {
                            item.inputs()
                                .iter()
                                .any(|&input| differs(&s, input, p, &poses[0]))
                        });
                        assert!(
                            item.moves() || !changed,
                            "{} with z = {z}, eye {eye}: said still, but an input changes",
                            item.node_name()
                        );
                        seen_moving += usize::from(changed);
                    }
                }
            }
        }
        assert!(
            seen_moving > 6,
            "the test scenes hardly move: {seen_moving}"
        );
    }

    #[test]
    fn two_tables_written_as_one_node_are_bad_input_naming_both() {
        let twice = "[[projection]]\nprojector = \"lamp\"\nsurface = \"sheet\"\n";
        let e = try_scene("0", "[10, -10, 5]", &format!("{twice}{twice}"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("projection[1]")
                && e.contains("projection[0]")
                && e.contains("projection:lamp:sheet"),
            "{e}"
        );
        // both lines: the second table's first, the first table's in the message
        let text = scene_text("0", "[10, -10, 5]", &format!("{twice}{twice}"));
        let header = |k: usize| {
            text.lines()
                .enumerate()
                .filter(|(_, l)| *l == "[[projection]]")
                .nth(k)
                .map(|(i, _)| i + 1)
                .unwrap()
        };
        let (first, second) = (header(0), header(1));
        assert!(first < second, "{first} {second}");
        assert!(
            e.starts_with(&format!("t.toml:{second}:")) && e.contains(&format!("(line {first})")),
            "{e}"
        );
        assert!(scene("0", "[10, -10, 5]", ALL).check_unique_nodes().is_ok());
    }

    #[test]
    fn names_with_a_colon_can_run_together_and_are_caught() {
        // projector "a:b" on surface "c" and projector "a" on surface "b:c": both
        // "projection:a:b:c"
        let text = r#"
[[slide]]
name = "card"
size = [4, 3]
center = [0, -6, 5.5]
[[projector]]
name = "a:b"
light = [0, -11, 10]
slide = "card"
[[projector]]
name = "a"
light = [0, -11, 9]
slide = "card"
[[surface]]
name = "c"
kind = "sphere"
center = [0, 0, 0]
radius = 1
[[surface]]
name = "b:c"
kind = "sphere"
center = [0, 0, 4]
radius = 1
[[projection]]
projector = "a:b"
surface = "c"
[[projection]]
projector = "a"
surface = "b:c"
"#;
        // both items would be written as "projection:a:b:c"
        let e = parse_scene(text, Path::new("t.toml"), Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("projection[1]")
                && e.contains("projection[0]")
                && e.contains("run together"),
            "{e}"
        );
    }
}
