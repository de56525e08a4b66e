//! The built-in test card, drawn in code: a grid of [`TEST_CARD_COLUMNS`] x [`TEST_CARD_ROWS`]
//! cells labelled like a spreadsheet (columns `A..`, rows `1..`, `A1` at the top-left), tinted as
//! a checkerboard whose hue turns across the columns and whose brightness falls down the rows, a
//! thick frame, a circle about the centre (any distortion shows at a glance), and a large arrow
//! labelled `UP` whose tip touches the top edge's middle. Nothing about it is left-right or
//! top-bottom symmetric, so a mirrored or upside-down projection is obvious.
//!
//! [`test_card`] lays the card out ([`Layout`]) and draws it back to front in named steps (cells,
//! circle, arrow, labels, title, frame) with the primitives of [`super::draw`].

use ::image::{Rgba, RgbaImage};
use glam::DVec2;

use super::draw::{
    GLYPH_HEIGHT, circle_box, draw_shape, draw_text, fill_rect, sd_box, sd_polygon, text_width,
};
use super::{MAX_IMAGE_SIDE, MIME_PNG, SlideImage, encode_png};

/// Default test card width in pixels (4:3 with [`TEST_CARD_HEIGHT`]).
pub const TEST_CARD_WIDTH: u32 = 1024;
/// Default test card height in pixels.
pub const TEST_CARD_HEIGHT: u32 = 768;
/// Number of cell columns on the test card, labelled `A`, `B`, ... from left to right.
pub const TEST_CARD_COLUMNS: u32 = 8;
/// Number of cell rows on the test card, labelled `1`, `2`, ... from top to bottom.
pub const TEST_CARD_ROWS: u32 = 6;
/// `SlideImage::name` of the built-in test card.
pub const TEST_CARD_NAME: &str = "test-card";

/// Ink of the cell labels and the title (exact: text is drawn as whole pixels).
pub const CARD_INK: Rgba<u8> = Rgba([17, 17, 17, 255]);
/// Fill of the label chips and the circle's ring.
pub const CARD_PAPER: Rgba<u8> = Rgba([255, 255, 255, 255]);
/// Outlines and the frame.
pub const CARD_OUTLINE: Rgba<u8> = Rgba([0, 0, 0, 255]);
/// Fill of the `UP` arrow (no cell tint is this colour).
pub const CARD_ARROW: Rgba<u8> = Rgba([214, 39, 40, 255]);

/// The label of cell (`column`, `row`), both 0-based: `"A1"` for (0, 0), `"C2"` for (2, 1).
/// Columns past `Z` wrap around the alphabet (the card has only [`TEST_CARD_COLUMNS`]).
pub fn cell_label(column: u32, row: u32) -> String {
    let letter = char::from(b'A' + (column % 26) as u8);
    format!("{letter}{}", row + 1)
}

/// The background tint of cell (`column`, `row`) (0-based): hue h = 360 deg * column / columns,
/// value falling linearly from 0.96 (top row) to 0.56 (bottom row); on the checkerboard's dark
/// squares ((column + row) odd) saturation is 0.55 and value is 0.84 times lower, on the light
/// ones saturation is 0.30. All cells differ, and none is grey.
pub fn cell_tint(column: u32, row: u32) -> Rgba<u8> {
    let hue = 360.0 * f64::from(column % TEST_CARD_COLUMNS) / f64::from(TEST_CARD_COLUMNS);
    let row = row % TEST_CARD_ROWS;
    let value = 0.96 - 0.40 * f64::from(row) / f64::from(TEST_CARD_ROWS - 1);
    let (saturation, value) = if (column + row) % 2 == 1 {
        (0.55, value * 0.84)
    } else {
        (0.30, value)
    };
    let [r, g, b] = hsv_to_rgb(hue, saturation, value);
    Rgba([r, g, b, 255])
}

/// HSV (hue in degrees, saturation and value in 0..=1) to 8-bit sRGB.
fn hsv_to_rgb(hue: f64, saturation: f64, value: f64) -> [u8; 3] {
    let h = hue.rem_euclid(360.0) / 60.0;
    let c = value * saturation;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = value - c;
    let to8 = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    [to8(r), to8(g), to8(b)]
}

/// The default test card, [`TEST_CARD_WIDTH`] x [`TEST_CARD_HEIGHT`].
pub fn default_test_card() -> SlideImage {
    test_card(TEST_CARD_WIDTH, TEST_CARD_HEIGHT)
}

/// The built-in test card at `width` x `height` pixels, each side clamped to
/// 1..=[`MAX_IMAGE_SIDE`]; PNG-encoded with the fast settings of [`encode_png`].
///
/// Sizes are relative to the shorter side s = min(width, height): frame s/48, circle radius
/// 0.36 s about the centre, arrow tip at the top edge's middle. The grid always divides the
/// card exactly into [`TEST_CARD_COLUMNS`] x [`TEST_CARD_ROWS`] cells (pixel x lies in column
/// floor(x * columns / width)). Text too small to read at a small size is left out.
pub fn test_card(width: u32, height: u32) -> SlideImage {
    let rgba = render_test_card(
        width.clamp(1, MAX_IMAGE_SIDE),
        height.clamp(1, MAX_IMAGE_SIDE),
    );
    // A well-formed RGBA buffer with both sides >= 1 always encodes to an in-memory PNG.
    let encoded = encode_png(&rgba).expect("PNG encoding of a non-empty RGBA card cannot fail");
    SlideImage {
        rgba,
        encoded,
        mime: MIME_PNG,
        name: TEST_CARD_NAME.to_owned(),
    }
}

/// The card's proportions, all from the shorter side `s` (see [`test_card`]), shared by the
/// drawing steps.
struct Layout {
    width: u32,
    height: u32,
    /// `width` and `height` as numbers.
    w: f64,
    h: f64,
    /// The shorter side.
    s: f64,
    centre: DVec2,
    /// The circle's radius, 0.36 s.
    radius: f64,
    /// Half the width of the circle's white ring.
    ring: f64,
    /// Width of the black edges of the ring and the cross.
    edge: f64,
    /// Half the length of the cross's arms.
    arm: f64,
    /// Width of the black frame, s/48 rounded.
    frame: f64,
}

impl Layout {
    fn new(width: u32, height: u32) -> Layout {
        let (w, h) = (f64::from(width), f64::from(height));
        let s = w.min(h);
        Layout {
            width,
            height,
            w,
            h,
            s,
            centre: DVec2::new(w / 2.0, h / 2.0),
            radius: 0.36 * s,
            ring: 0.008 * s + 0.5,
            edge: (0.004 * s).max(0.75),
            arm: 0.06 * s,
            frame: (s / 48.0).round().max(1.0),
        }
    }
}

/// Draws the card (sides already clamped to 1..=MAX_IMAGE_SIDE), back to front.
fn render_test_card(width: u32, height: u32) -> RgbaImage {
    let card = Layout::new(width, height);
    let mut img = RgbaImage::new(width, height);
    draw_cells(&mut img, &card);
    draw_circle(&mut img, &card);
    draw_arrow(&mut img, &card);
    draw_labels(&mut img, &card);
    draw_title(&mut img, &card);
    draw_frame(&mut img, &card);
    img
}

/// Cells: checkerboard tints, then thin darker lines on the cell borders.
fn draw_cells(img: &mut RgbaImage, card: &Layout) {
    let Layout {
        width,
        height,
        w,
        h,
        s,
        ..
    } = *card;
    let column_of: Vec<u32> = (0..width)
        .map(|x| (u64::from(x) * u64::from(TEST_CARD_COLUMNS) / u64::from(width)) as u32)
        .collect();
    for y in 0..height {
        let row = (u64::from(y) * u64::from(TEST_CARD_ROWS) / u64::from(height)) as u32;
        let tints: Vec<Rgba<u8>> = (0..TEST_CARD_COLUMNS).map(|c| cell_tint(c, row)).collect();
        for (x, &column) in column_of.iter().enumerate() {
            img.put_pixel(x as u32, y, tints[column as usize]);
        }
    }
    let grid_half = (s / 600.0).max(0.5);
    for i in 1..TEST_CARD_COLUMNS {
        let x = w * f64::from(i) / f64::from(TEST_CARD_COLUMNS);
        fill_rect(
            img,
            x - grid_half,
            0.0,
            x + grid_half,
            h,
            CARD_OUTLINE,
            0.25,
        );
    }
    for j in 1..TEST_CARD_ROWS {
        let y = h * f64::from(j) / f64::from(TEST_CARD_ROWS);
        fill_rect(
            img,
            0.0,
            y - grid_half,
            w,
            y + grid_half,
            CARD_OUTLINE,
            0.25,
        );
    }
}

/// The circle: a white ring with black edges, and a cross through the centre.
fn draw_circle(img: &mut RgbaImage, card: &Layout) {
    let Layout {
        s,
        centre,
        radius,
        ring,
        edge,
        arm,
        ..
    } = *card;
    let ring_sdf = |p: DVec2| (p.distance(centre) - radius).abs() - ring;
    draw_shape(
        img,
        circle_box(centre, radius + ring + edge + 1.0),
        |p| ring_sdf(p) - edge,
        CARD_OUTLINE,
    );
    draw_shape(
        img,
        circle_box(centre, radius + ring + 1.0),
        ring_sdf,
        CARD_PAPER,
    );
    let bar = 0.004 * s + 0.5;
    let cross = |p: DVec2| {
        let d = (p - centre).abs();
        sd_box(d, DVec2::new(arm, bar)).min(sd_box(d, DVec2::new(bar, arm)))
    };
    let cross_box = circle_box(centre, arm + edge + 1.0);
    draw_shape(img, cross_box, |p| cross(p) - edge, CARD_OUTLINE);
    draw_shape(img, cross_box, cross, CARD_PAPER);
}

/// The arrow: tip just inside the frame at the top middle, shaft down towards the centre, with
/// "UP" on the shaft just below the head where it fits.
fn draw_arrow(img: &mut RgbaImage, card: &Layout) {
    let Layout {
        s,
        centre,
        edge,
        arm,
        frame,
        ..
    } = *card;
    let outline = (0.006 * s).max(1.0);
    let tip_y = frame + outline + 0.03 * s;
    let head_len = 0.11 * s;
    let head_half = 0.10 * s;
    let shaft_half = 0.05 * s;
    let base_y = centre.y - arm - 2.0 * edge - 0.03 * s;
    let cx = centre.x;
    let arrow = [
        DVec2::new(cx, tip_y),
        DVec2::new(cx + head_half, tip_y + head_len),
        DVec2::new(cx + shaft_half, tip_y + head_len),
        DVec2::new(cx + shaft_half, base_y),
        DVec2::new(cx - shaft_half, base_y),
        DVec2::new(cx - shaft_half, tip_y + head_len),
        DVec2::new(cx - head_half, tip_y + head_len),
    ];
    if base_y <= tip_y + head_len {
        return;
    }
    let arrow_box = [
        cx - head_half - outline - 1.0,
        tip_y - 2.0 * outline - 1.0,
        cx + head_half + outline + 1.0,
        base_y + outline + 1.0,
    ];
    draw_shape(
        img,
        arrow_box,
        |p| sd_polygon(p, &arrow) - outline,
        CARD_OUTLINE,
    );
    draw_shape(img, arrow_box, |p| sd_polygon(p, &arrow), CARD_ARROW);
    let scale = ((1.5 * shaft_half) / f64::from(text_width("UP", 1))).floor() as u32;
    if scale >= 2 {
        let (tw, th) = (text_width("UP", scale), GLYPH_HEIGHT * scale);
        let top = tip_y + head_len + 0.02 * s;
        if top + f64::from(th) < base_y {
            let left = (cx - f64::from(tw) / 2.0).round() as i64;
            draw_text(img, "UP", left, top.round() as i64, scale, CARD_PAPER);
        }
    }
}

/// Cell labels on white chips at a top corner of each cell, clear of the frame: the left corner
/// in the card's left half (so "A1" sits at the card's top-left corner), the right corner in the
/// right half, which keeps the labels off the arrow. Left out where they do not fit.
fn draw_labels(img: &mut RgbaImage, card: &Layout) {
    let Layout { w, h, frame, .. } = *card;
    let cell_w = w / f64::from(TEST_CARD_COLUMNS);
    let cell_h = h / f64::from(TEST_CARD_ROWS);
    let label_scale = (cell_w.min(cell_h) / 30.0).floor() as u32;
    if label_scale < 1 {
        return;
    }
    let pad = (1.5 * f64::from(label_scale)).round();
    let inset = (0.06 * cell_w.min(cell_h)).round();
    let chip_h = f64::from(GLYPH_HEIGHT * label_scale) + 2.0 * pad;
    for row in 0..TEST_CARD_ROWS {
        for column in 0..TEST_CARD_COLUMNS {
            let label = cell_label(column, row);
            let chip_w = f64::from(text_width(&label, label_scale)) + 2.0 * pad;
            let left = (cell_w * f64::from(column)).round().max(frame);
            let right = (cell_w * f64::from(column + 1)).round().min(w - frame);
            let top = (cell_h * f64::from(row)).round().max(frame);
            let bottom = (cell_h * f64::from(row + 1)).round().min(h - frame);
            let x0 = if 2 * column < TEST_CARD_COLUMNS {
                left + inset
            } else {
                right - inset - chip_w
            };
            let y0 = top + inset;
            if x0 < left || x0 + chip_w > right || y0 + chip_h > bottom {
                continue;
            }
            draw_chip(img, x0, y0, chip_w, chip_h, f64::from(label_scale));
            draw_text(
                img,
                &label,
                (x0 + pad) as i64,
                (y0 + pad) as i64,
                label_scale,
                CARD_INK,
            );
        }
    }
}

/// The title along the bottom middle, "SLIDECAST TEST CARD 1024x768", where it fits below the
/// circle.
fn draw_title(img: &mut RgbaImage, card: &Layout) {
    let Layout {
        width,
        height,
        w,
        h,
        s,
        centre,
        radius,
        ring,
        edge,
        frame,
        ..
    } = *card;
    let title = format!("SLIDECAST TEST CARD {width}x{height}");
    let title_scale = (s / 240.0).floor() as u32;
    if title_scale < 1 {
        return;
    }
    let pad = f64::from(2 * title_scale);
    let corner = f64::from(title_scale);
    let chip_w = f64::from(text_width(&title, title_scale)) + 2.0 * pad;
    let chip_h = f64::from(GLYPH_HEIGHT * title_scale) + 2.0 * pad;
    let x0 = ((w - chip_w) / 2.0).round();
    let y0 = (h - frame - 0.03 * s - chip_h).round();
    let circle_bottom = centre.y + radius + ring + edge;
    if chip_w < w - 2.0 * frame && y0 > circle_bottom {
        draw_chip(img, x0, y0, chip_w, chip_h, corner);
        draw_text(
            img,
            &title,
            (x0 + pad) as i64,
            (y0 + pad) as i64,
            title_scale,
            CARD_INK,
        );
    }
}

/// The frame: black, all round.
fn draw_frame(img: &mut RgbaImage, card: &Layout) {
    let Layout { w, h, frame, .. } = *card;
    fill_rect(img, 0.0, 0.0, w, frame, CARD_OUTLINE, 1.0);
    fill_rect(img, 0.0, h - frame, w, h, CARD_OUTLINE, 1.0);
    fill_rect(img, 0.0, 0.0, frame, h, CARD_OUTLINE, 1.0);
    fill_rect(img, w - frame, 0.0, w, h, CARD_OUTLINE, 1.0);
}

/// A white label chip, the box (x0, y0, chip_w, chip_h) with corners rounded by `corner` pixels.
fn draw_chip(img: &mut RgbaImage, x0: f64, y0: f64, chip_w: f64, chip_h: f64, corner: f64) {
    let half = DVec2::new(chip_w, chip_h) / 2.0;
    let mid = DVec2::new(x0, y0) + half;
    let corner = corner.min(half.x).min(half.y);
    let bbox = [x0 - 1.0, y0 - 1.0, x0 + chip_w + 1.0, y0 + chip_h + 1.0];
    draw_shape(
        img,
        bbox,
        |p| sd_box((p - mid).abs(), half - corner) - corner,
        CARD_PAPER,
    );
}

#[cfg(test)]
mod tests {
    use super::super::header::PNG_SIGNATURE;
    use super::*;
    use crate::scene::image::glyph;
    use ::image::ImageFormat;

    /// The card's glyphs as drawn, written out independently of the hex font table.
    fn art(c: char) -> [&'static str; 7] {
        match c {
            'A' => [
                ".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#",
            ],
            'H' => [
                "#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#",
            ],
            '1' => [
                "..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###.",
            ],
            '6' => [
                "..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###.",
            ],
            _ => panic!("no test art for {c:?}"),
        }
    }

    /// `text` as rows of '#' / '.', one column of spacing between glyphs, cropped to its ink.
    fn expected_bitmap(text: &str) -> Vec<String> {
        let rows: Vec<String> = (0..7)
            .map(|j| {
                text.chars()
                    .map(|c| art(c)[j])
                    .collect::<Vec<_>>()
                    .join(".")
            })
            .collect();
        crop(rows)
    }

    fn crop(rows: Vec<String>) -> Vec<String> {
        let grid: Vec<Vec<char>> = rows.iter().map(|r| r.chars().collect()).collect();
        let ink = |c: &char| *c == '#';
        let top = grid.iter().position(|r| r.iter().any(ink)).unwrap();
        let bottom = grid.iter().rposition(|r| r.iter().any(ink)).unwrap();
        let left = (0..grid[0].len())
            .find(|&i| grid.iter().any(|r| ink(&r[i])))
            .unwrap();
        let right = (0..grid[0].len())
            .rev()
            .find(|&i| grid.iter().any(|r| ink(&r[i])))
            .unwrap();
        grid[top..=bottom]
            .iter()
            .map(|r| r[left..=right].iter().collect())
            .collect()
    }

    /// Reads the `CARD_INK` text inside the pixel rectangle [x0, x1) x [y0, y1) back as a module
    /// bitmap: finds the ink's bounding box, infers the module size from the expected bitmap's
    /// shape, and samples each module's centre.
    fn read_ink(img: &RgbaImage, rect: [u32; 4], expected: &[String]) -> Vec<String> {
        let [x0, y0, x1, y1] = rect;
        let mut bbox = [u32::MAX, u32::MAX, 0, 0];
        for y in y0..y1 {
            for x in x0..x1 {
                if *img.get_pixel(x, y) == CARD_INK {
                    bbox = [
                        bbox[0].min(x),
                        bbox[1].min(y),
                        bbox[2].max(x + 1),
                        bbox[3].max(y + 1),
                    ];
                }
            }
        }
        assert!(bbox[0] < bbox[2], "no label ink in {rect:?}");
        let (mw, mh) = (expected[0].len() as u32, expected.len() as u32);
        let (bw, bh) = (bbox[2] - bbox[0], bbox[3] - bbox[1]);
        assert!(
            bw % mw == 0 && bh % mh == 0 && bw / mw == bh / mh,
            "ink box {bw} x {bh} px is not a {mw} x {mh} module grid of square modules"
        );
        let m = bw / mw;
        (0..mh)
            .map(|j| {
                (0..mw)
                    .map(|i| {
                        let p = img.get_pixel(bbox[0] + i * m + m / 2, bbox[1] + j * m + m / 2);
                        if *p == CARD_INK { '#' } else { '.' }
                    })
                    .collect()
            })
            .collect()
    }

    fn cell_rect(w: u32, h: u32, column: u32, row: u32) -> [u32; 4] {
        [
            w * column / TEST_CARD_COLUMNS,
            h * row / TEST_CARD_ROWS,
            w * (column + 1) / TEST_CARD_COLUMNS,
            h * (row + 1) / TEST_CARD_ROWS,
        ]
    }

    #[test]
    fn card_has_requested_size_and_its_png_decodes_to_its_pixels() {
        for (w, h) in [
            (1024, 768),
            (1280, 720),
            (300, 900),
            (1, 1),
            (7, 3),
            (33, 17),
        ] {
            let card = test_card(w, h);
            assert_eq!((card.width(), card.height()), (w, h));
            assert_eq!(card.mime, MIME_PNG);
            assert_eq!(card.name, TEST_CARD_NAME);
            assert!(card.encoded.starts_with(&PNG_SIGNATURE));
            let decoded = ::image::load_from_memory_with_format(&card.encoded, ImageFormat::Png)
                .unwrap()
                .into_rgba8();
            assert!(
                decoded == card.rgba,
                "{w} x {h}: the PNG does not decode to rgba"
            );
        }
        let card = default_test_card();
        assert_eq!(
            (card.width(), card.height()),
            (TEST_CARD_WIDTH, TEST_CARD_HEIGHT)
        );
        assert!(
            (card.aspect() - 4.0 / 3.0).abs() < 1e-12,
            "aspect {}",
            card.aspect()
        );
    }

    #[test]
    fn card_sides_are_clamped_to_the_accepted_range() {
        let card = test_card(0, 0);
        assert_eq!((card.width(), card.height()), (1, 1));
        let card = test_card(MAX_IMAGE_SIDE + 5000, 2);
        assert_eq!((card.width(), card.height()), (MAX_IMAGE_SIDE, 2));
    }

    #[test]
    fn corner_cells_show_their_labels_the_right_way_round() {
        for (w, h) in [(1024, 768), (1280, 720), (640, 480)] {
            let card = test_card(w, h);
            for (column, row, label) in [(0, 0, "A1"), (7, 0, "H1"), (7, 5, "H6"), (0, 5, "A6")] {
                let rect = cell_rect(w, h, column, row);
                let expected = expected_bitmap(label);
                let read = read_ink(&card.rgba, rect, &expected);
                assert_eq!(
                    read,
                    expected,
                    "{w} x {h}: cell {label} reads\n{}",
                    read.join("\n")
                );
            }
            // "A1" sits in the top-left quarter of its cell: the card's top-left corner.
            let [x0, y0, x1, y1] = cell_rect(w, h, 0, 0);
            let ink: Vec<(u32, u32)> = (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| *card.rgba.get_pixel(x, y) == CARD_INK)
                .collect();
            let (mx, my) = ink.iter().fold((0, 0), |(a, b), &(x, y)| (a + x, b + y));
            let n = ink.len() as u32;
            assert!(
                mx / n < (x0 + x1) / 2 && my / n < (y0 + y1) / 2,
                "{w} x {h}: A1's ink centre ({}, {}) is not in the cell's top-left quarter",
                mx / n,
                my / n
            );
        }
    }

    #[test]
    fn arrow_tip_is_at_the_top_middle_and_the_arrow_points_up() {
        for (w, h) in [(1024, 768), (1280, 720), (300, 900), (200, 150)] {
            let card = test_card(w, h);
            let row_span = |y: u32| {
                let xs: Vec<u32> = (0..w)
                    .filter(|&x| *card.rgba.get_pixel(x, y) == CARD_ARROW)
                    .collect();
                xs.first().map(|&a| (a, *xs.last().unwrap()))
            };
            let top = (0..h)
                .find(|&y| row_span(y).is_some())
                .expect("no arrow pixels");
            let bottom = (0..h).rev().find(|&y| row_span(y).is_some()).unwrap();
            let (a, b) = row_span(top).unwrap();
            let tip_x = f64::from(a + b + 1) / 2.0;
            let s = f64::from(w.min(h));
            assert!(
                (tip_x - f64::from(w) / 2.0).abs() <= 0.01 * f64::from(w) + 1.0,
                "{w} x {h}: tip at x = {tip_x}, off the middle by {}",
                tip_x - f64::from(w) / 2.0
            );
            assert!(
                f64::from(top) < 0.1 * f64::from(h),
                "{w} x {h}: tip at y = {top}, not near the top"
            );
            assert!(
                f64::from(top) > s / 48.0,
                "{w} x {h}: tip at y = {top} is under the frame"
            );
            assert!(
                f64::from(bottom - top) > 0.25 * f64::from(h),
                "{w} x {h}: arrow only {} px long",
                bottom - top
            );
            // Pointing up: the head widens downwards from the tip, the shaft below is narrower.
            let width_at = |y: f64| row_span(y.round() as u32).map_or(0, |(a, b)| b - a + 1);
            let near_tip = width_at(f64::from(top) + 0.02 * s);
            let head_base = width_at(f64::from(top) + 0.09 * s);
            let shaft = width_at(f64::from(bottom) - 0.02 * s);
            assert!(
                near_tip < head_base && shaft < head_base,
                "{w} x {h}: widths near tip {near_tip}, head {head_base}, shaft {shaft}"
            );
        }
    }

    #[test]
    fn cell_tints_are_distinct_and_never_an_ink_colour() {
        let mut tints = Vec::new();
        for row in 0..TEST_CARD_ROWS {
            for column in 0..TEST_CARD_COLUMNS {
                let t = cell_tint(column, row);
                for ink in [CARD_INK, CARD_PAPER, CARD_OUTLINE, CARD_ARROW] {
                    assert_ne!(t, ink, "cell {} has an ink colour", cell_label(column, row));
                }
                tints.push((cell_label(column, row), t));
            }
        }
        for (i, (la, a)) in tints.iter().enumerate() {
            for (lb, b) in &tints[i + 1..] {
                let d: i32 = (0..3)
                    .map(|k| (i32::from(a.0[k]) - i32::from(b.0[k])).abs())
                    .sum();
                assert!(
                    d >= 12,
                    "cells {la} and {lb} differ by only {d} (sum of channel differences)"
                );
            }
        }
    }

    /// Hue in degrees of an 8-bit colour.
    fn hue(p: Rgba<u8>) -> f64 {
        let [r, g, b] = [p.0[0], p.0[1], p.0[2]].map(|v| f64::from(v) / 255.0);
        let max = r.max(g).max(b);
        let c = max - r.min(g).min(b);
        let h = if max == r {
            ((g - b) / c).rem_euclid(6.0)
        } else if max == g {
            (b - r) / c + 2.0
        } else {
            (r - g) / c + 4.0
        };
        60.0 * h
    }

    #[test]
    fn cells_are_tinted_hue_across_columns_and_brightness_down_rows() {
        let (w, h) = (1024, 768);
        let card = test_card(w, h);
        for row in 0..TEST_CARD_ROWS {
            for column in 0..TEST_CARD_COLUMNS {
                // Apart from the drawing's own colours, the most common colour of a cell is its tint.
                let [x0, y0, x1, y1] = cell_rect(w, h, column, row);
                let mut counts = std::collections::HashMap::new();
                for y in y0..y1 {
                    for x in x0..x1 {
                        let p = *card.rgba.get_pixel(x, y);
                        if ![CARD_INK, CARD_PAPER, CARD_OUTLINE, CARD_ARROW].contains(&p) {
                            *counts.entry(p.0).or_insert(0u32) += 1;
                        }
                    }
                }
                let mode = counts.into_iter().max_by_key(|&(_, n)| n).unwrap().0;
                assert_eq!(
                    Rgba(mode),
                    cell_tint(column, row),
                    "cell {}",
                    cell_label(column, row)
                );
            }
        }
        for row in 0..TEST_CARD_ROWS {
            let hues: Vec<f64> = (0..TEST_CARD_COLUMNS)
                .map(|c| hue(cell_tint(c, row)))
                .collect();
            for c in 1..hues.len() {
                assert!(
                    hues[c] > hues[c - 1] + 30.0,
                    "row {}: hues {hues:?} do not increase",
                    row + 1
                );
            }
        }
        let luma = |p: Rgba<u8>| {
            0.2126 * f64::from(p.0[0]) + 0.7152 * f64::from(p.0[1]) + 0.0722 * f64::from(p.0[2])
        };
        for column in 0..TEST_CARD_COLUMNS {
            for row in 2..TEST_CARD_ROWS {
                let (above, below) = (
                    luma(cell_tint(column, row - 2)),
                    luma(cell_tint(column, row)),
                );
                assert!(
                    below < above - 5.0,
                    "column {column}: luma {below} at row {} not below {above}",
                    row + 1
                );
            }
        }
    }

    /// Fraction of pixels whose colour differs from the pixel `map` sends them to by more than
    /// 48 (sum of channel differences).
    fn differing_fraction(img: &RgbaImage, map: impl Fn(u32, u32) -> (u32, u32)) -> f64 {
        let mut n = 0u64;
        for (x, y, p) in img.enumerate_pixels() {
            let (mx, my) = map(x, y);
            let q = img.get_pixel(mx, my);
            let d: i32 = (0..3)
                .map(|k| (i32::from(p.0[k]) - i32::from(q.0[k])).abs())
                .sum();
            if d > 48 {
                n += 1;
            }
        }
        n as f64 / f64::from(img.width() * img.height())
    }

    #[test]
    fn card_is_not_symmetric_so_mirroring_shows() {
        for (w, h) in [(1024, 768), (1280, 720), (64, 48)] {
            let img = test_card(w, h).rgba;
            let lr = differing_fraction(&img, |x, y| (w - 1 - x, y));
            let tb = differing_fraction(&img, |x, y| (x, h - 1 - y));
            let rot = differing_fraction(&img, |x, y| (w - 1 - x, h - 1 - y));
            assert!(
                lr > 0.6 && tb > 0.3 && rot > 0.6,
                "{w} x {h}: fraction of pixels changed by mirroring: left-right {lr:.3}, top-bottom {tb:.3}, half turn {rot:.3}"
            );
        }
    }

    #[test]
    fn font_glyphs_are_distinct_and_fit_five_columns() {
        let chars: Vec<char> = ('A'..='Z').chain('0'..='9').chain("x-.:".chars()).collect();
        for (i, &a) in chars.iter().enumerate() {
            let ga = glyph(a).unwrap();
            assert!(ga.iter().all(|&r| r < 32), "{a:?} is wider than 5 pixels");
            assert!(ga.iter().any(|&r| r != 0), "{a:?} is blank");
            for &b in &chars[i + 1..] {
                assert_ne!(ga, glyph(b).unwrap(), "{a:?} and {b:?} look the same");
            }
        }
        assert_eq!(glyph(' '), Some([0; 7]));
        assert_eq!(glyph('a'), None);
    }
}
