//! Scene tables that more than one test file bakes, as TOML text (scene-format.md), so that each
//! is written once. A test adds the tables that are its own (an eye, an output, other surfaces)
//! around them; where a test names a line of the text in an error message, the line numbers
//! below are part of the contract of that test.

/// The small sheet under the straight lamp: the slide `card` (4 x 3, centred at (0, -6, 5.5)),
/// the projector `lamp` at (0, -11, 10), the graph `sheet` `z = <z>` over [-8, 8] x [-6, 6] on an
/// 8 x 8 grid, and its projection at `projection_resolution` (`"[8, 8]"`). Nineteen lines, the
/// first `[[slide]]`, each ending in a newline (`tests/cli_errors.rs` expects its messages to
/// name lines of it: keep the order).
pub fn small_sheet(z: &str, projection_resolution: &str) -> String {
    format!(
        r#"[[slide]]
name = "card"
size = [4, 3]
center = [0, -6, 5.5]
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
resolution = [8, 8]
[[projection]]
projector = "lamp"
surface = "sheet"
resolution = {projection_resolution}
"#
    )
}

/// The tilted lamp of the property tests: the slide `card` (4 x 3, centred at
/// (0.3, -6.05, 5.5), turned 12 degrees) and the projector `lamp` at (0.2, -11, 10) that throws
/// it. Starts and ends with a newline.
pub const TILTED_LAMP: &str = r#"
[[slide]]
name = "card"
size = [4, 3]
center = [0.3, -6.05, 5.5]
rotation = 12
[[projector]]
name = "lamp"
light = [0.2, -11, 10]
slide = "card"
"#;

/// The keys of the wavy sheet the property tests bake under [`TILTED_LAMP`] (to go under a
/// `[[surface]]` header and a name): the graph `z = 0.6 sin(0.8 x) + 0.4 cos(0.9 y)` over
/// [-8, 8] x [-6, 6] on a 32 x 24 grid. No trailing newline.
pub const WAVY_SHEET: &str = "kind = \"graph\"\nz = \"0.6*sin(0.8*x) + 0.4*cos(0.9*y)\"\nx = [-8, 8]\ny = [-6, 6]\nresolution = [32, 24]";

/// Two clips in one scene, after an `[output]` table that names `frames` and `fps`: a waving
/// sheet under a still lamp, `projection:l1:sheet` by the slide method (moving vertices: morph
/// targets), and a still floor under a moving lamp, `projection:l2:floor` by the surface method
/// (moving UVs: a flipbook). Starts with a newline.
pub const TWO_CLIPS: &str = r#"
[eye]
position = [30, -60, 40]
target = [30, 0, 0]

[[slide]]
name = "c1"
size = [4, 3]
center = [0, -6.05, 5.5]
[[slide]]
name = "c2"
size = [4, 3]
center = [60, -6.05, 5.5]

[[projector]]
name = "l1"
light = [0, -11, 10]
slide = "c1"
[[projector]]
name = "l2"
light = ["60 + 0.5*t", -11, 10]
slide = "c2"

[[surface]]
name = "sheet"
kind = "graph"
z = "0.3*sin(x + 2*t)"
x = [-16, 16]
y = [-14, 26]
resolution = [8, 8]
[[surface]]
name = "floor"
kind = "graph"
z = "0.3*cos(y)"
x = [44, 76]
y = [-14, 26]
resolution = [8, 8]

[[projection]]
projector = "l1"
surface = "sheet"
method = "slide"
resolution = [8, 8]
[[projection]]
projector = "l2"
surface = "floor"
method = "surface"
"#;
