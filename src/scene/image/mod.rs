//! Slide images: the built-in test card and PNG/JPEG files, decoded for the bake and kept encoded
//! for embedding in glTF.
//!
//! A [`SlideImage`] carries the picture twice: `rgba` (8-bit RGBA, row 0 = the picture's top edge,
//! which is also glTF's texture origin) for everything that measures the picture (its size in
//! texels, its aspect ratio), and `encoded` (bytes of `mime` type) for the glTF `image`.
//!
//! * [`test_card`] draws a card in code (its own module: a labelled grid, a circle and an `UP`
//!   arrow, nothing symmetric, so a mirrored or upside-down projection is obvious), with the
//!   drawing primitives and 5 x 7 font of `draw`.
//! * [`load_image`] reads a PNG or JPEG file, recognised by its first bytes, not its extension;
//!   `header` reads the format and the declared size from those bytes, so a picture of a bad size
//!   is refused, with its size, before any pixel memory is allocated.

mod draw;
mod header;
mod test_card;

use std::io::Cursor;
use std::path::{Path, PathBuf};

use ::image::codecs::png::{CompressionType, FilterType, PngEncoder};
use ::image::metadata::Orientation;
use ::image::{
    DynamicImage, ExtendedColorType, ImageDecoder, ImageEncoder, ImageReader, Limits, RgbaImage,
};

use header::{header_dimensions, sniff_format};

pub use draw::{GLYPH_HEIGHT, GLYPH_WIDTH, glyph};
pub use test_card::{
    CARD_ARROW, CARD_INK, CARD_OUTLINE, CARD_PAPER, TEST_CARD_COLUMNS, TEST_CARD_HEIGHT,
    TEST_CARD_NAME, TEST_CARD_ROWS, TEST_CARD_WIDTH, cell_label, cell_tint, default_test_card,
    test_card,
};

/// Largest accepted width or height of a slide image, in pixels (common GPU texture limit).
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// MIME type of PNG bytes in [`SlideImage::encoded`].
pub const MIME_PNG: &str = "image/png";
/// MIME type of JPEG bytes in [`SlideImage::encoded`].
pub const MIME_JPEG: &str = "image/jpeg";

/// PNG compression used for pictures this module encodes (the test card on every bake, and
/// EXIF-rotated files): `Fast` deflate, chosen for encode time over size (see the `image` bench).
pub const PNG_COMPRESSION: CompressionType = CompressionType::Fast;
/// PNG row filter used with [`PNG_COMPRESSION`].
pub const PNG_FILTER: FilterType = FilterType::Adaptive;

/// A slide's picture, decoded and encoded.
#[derive(Clone, Debug)]
pub struct SlideImage {
    /// The picture as 8-bit RGBA, upright (EXIF orientation applied); row 0 is the top edge.
    pub rgba: RgbaImage,
    /// The picture's file bytes for embedding in glTF, of type `mime`: a loaded file's own bytes,
    /// or a PNG this module encoded (the test card, or a file whose EXIF orientation had to be
    /// applied). They decode to exactly `rgba` when this module encoded them.
    pub encoded: Vec<u8>,
    /// [`MIME_PNG`] or [`MIME_JPEG`], the type of `encoded` (glTF `image.mimeType`).
    pub mime: &'static str,
    /// A short name for the glTF `image`: the file stem, or [`TEST_CARD_NAME`].
    pub name: String,
}

impl SlideImage {
    /// Width in pixels (at least 1).
    pub fn width(&self) -> u32 {
        self.rgba.width()
    }

    /// Height in pixels (at least 1).
    pub fn height(&self) -> u32 {
        self.rgba.height()
    }

    /// Aspect ratio width / height (finite and positive: both sides are at least 1 pixel).
    pub fn aspect(&self) -> f64 {
        f64::from(self.width()) / f64::from(self.height())
    }
}

/// Why a slide image file could not be used. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The file does not exist, is a directory, or reading it failed.
    #[error("cannot read image file {}", path.display())]
    Read {
        /// The image file as the scene names it (resolved against the scene's folder).
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The file's first bytes are neither a PNG signature nor a JPEG start-of-image marker
    /// (whatever its extension says). `found` says what it looks like instead.
    #[error("image file {} is not a PNG or JPEG file (its content looks like {found})", path.display())]
    UnsupportedFormat {
        /// The image file.
        path: PathBuf,
        /// What its first bytes look like: another format's name (`GIF`, ...), `an empty file`, or
        /// `neither (unrecognised content)`.
        found: String,
    },
    /// The file starts like a PNG or JPEG but is damaged or truncated, or uses a feature the
    /// decoder lacks (e.g. arithmetic-coded JPEG).
    #[error("cannot decode {format} image file {}", path.display())]
    Decode {
        /// The image file.
        path: PathBuf,
        /// `PNG` or `JPEG`, as its first bytes say.
        format: &'static str,
        /// The decoder's error.
        #[source]
        source: ::image::ImageError,
    },
    /// The file's header declares a width or height of 0 (a JPEG height of 0, which defers the
    /// height to a later DNL marker, counts too: it is not supported).
    #[error("image file {} has zero size ({width} x {height} px)", path.display())]
    ZeroSize {
        /// The image file.
        path: PathBuf,
        /// The declared width, pixels.
        width: u32,
        /// The declared height, pixels.
        height: u32,
    },
    /// The picture is wider or taller than [`MAX_IMAGE_SIDE`] pixels.
    #[error("image file {} is too large: {width} x {height} px, at most {max} px per side", path.display())]
    TooLarge {
        /// The image file.
        path: PathBuf,
        /// The declared width, pixels.
        width: u32,
        /// The declared height, pixels.
        height: u32,
        /// The limit, [`MAX_IMAGE_SIDE`].
        max: u32,
    },
    /// Re-encoding an EXIF-rotated picture as PNG failed (not expected once it has decoded).
    #[error("cannot re-encode image file {} as PNG after applying its EXIF orientation", path.display())]
    Encode {
        /// The image file.
        path: PathBuf,
        /// The PNG encoder's error.
        #[source]
        source: ::image::ImageError,
    },
}

/// Encodes `rgba` as PNG with this module's fast settings ([`PNG_COMPRESSION`], [`PNG_FILTER`]).
///
/// Fails only for a picture the PNG format cannot hold (a side of 0 pixels).
pub fn encode_png(rgba: &RgbaImage) -> Result<Vec<u8>, ::image::ImageError> {
    // Raw RGBA at about 1/4 size is a fair first guess for the card's flat colours.
    let mut out = Vec::with_capacity(rgba.as_raw().len() / 4);
    PngEncoder::new_with_quality(&mut out, PNG_COMPRESSION, PNG_FILTER).write_image(
        rgba.as_raw(),
        rgba.width(),
        rgba.height(),
        ExtendedColorType::Rgba8,
    )?;
    Ok(out)
}

/// Checks a picture's size against 1..=[`MAX_IMAGE_SIDE`] per side.
fn check_size(path: &Path, width: u32, height: u32) -> Result<(), ImageError> {
    if width == 0 || height == 0 {
        return Err(ImageError::ZeroSize {
            path: path.to_owned(),
            width,
            height,
        });
    }
    if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(ImageError::TooLarge {
            path: path.to_owned(),
            width,
            height,
            max: MAX_IMAGE_SIDE,
        });
    }
    Ok(())
}

/// Loads a PNG or JPEG slide image of any size up to [`MAX_IMAGE_SIDE`] per side.
///
/// The format is recognised from the content, not the extension. Any pixel format (grey, palette,
/// 16-bit, CMYK JPEG, ...) is converted to 8-bit RGBA. An EXIF orientation is applied to `rgba`;
/// since glTF viewers disagree about EXIF orientation, such a file is then embedded as a PNG of
/// the upright picture instead of its own bytes. Otherwise `encoded` holds the file's bytes as
/// they are, with `mime` from the detected format. `name` is the file stem.
pub fn load_image(path: &Path) -> Result<SlideImage, ImageError> {
    let bytes = std::fs::read(path).map_err(|source| ImageError::Read {
        path: path.to_owned(),
        source,
    })?;
    let format = sniff_format(&bytes).map_err(|found| ImageError::UnsupportedFormat {
        path: path.to_owned(),
        found,
    })?;
    if let Some((width, height)) = header_dimensions(&bytes, format) {
        check_size(path, width, height)?;
    }

    let decode_err = |source| ImageError::Decode {
        path: path.to_owned(),
        format: format.label(),
        source,
    };
    let mut reader = ImageReader::with_format(Cursor::new(&bytes[..]), format.image_format());
    // The size is bounded by MAX_IMAGE_SIDE, so the allocation is too; the default 512 MiB
    // allocation cap would refuse large but accepted pictures.
    let mut limits = Limits::no_limits();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    reader.limits(limits);
    let mut decoder = reader.into_decoder().map_err(decode_err)?;
    let (width, height) = decoder.dimensions();
    check_size(path, width, height)?;
    // A damaged EXIF block should not cost the picture: read it as "no orientation".
    let orientation = decoder.orientation().unwrap_or(Orientation::NoTransforms);
    let mut picture = DynamicImage::from_decoder(decoder).map_err(decode_err)?;
    picture.apply_orientation(orientation);
    let rgba = picture.into_rgba8();

    let (encoded, mime) = if orientation == Orientation::NoTransforms {
        (bytes, format.mime())
    } else {
        let png = encode_png(&rgba).map_err(|source| ImageError::Encode {
            path: path.to_owned(),
            source,
        })?;
        (png, MIME_PNG)
    };
    let name = path
        .file_stem()
        .map(|stem| stem.to_string_lossy().into_owned())
        .filter(|stem| !stem.is_empty())
        .unwrap_or_else(|| "image".to_owned());
    Ok(SlideImage {
        rgba,
        encoded,
        mime,
        name,
    })
}

#[cfg(test)]
mod tests {
    use super::header::SlideFormat;
    use super::*;
    use crate::math::rng::SplitMix64;
    use ::image::codecs::jpeg::JpegEncoder;
    use ::image::{GrayImage, ImageBuffer, ImageFormat, Luma, RgbImage, Rgba};

    fn noise_rgba(w: u32, h: u32, seed: u64) -> RgbaImage {
        let mut rng = SplitMix64::new(seed);
        ImageBuffer::from_fn(w, h, |_, _| {
            let v = rng.next_u64().to_le_bytes();
            Rgba([v[0], v[1], v[2], v[3]])
        })
    }

    fn png_bytes(img: &RgbaImage) -> Vec<u8> {
        let mut out = Vec::new();
        PngEncoder::new(&mut out)
            .write_image(
                img.as_raw(),
                img.width(),
                img.height(),
                ExtendedColorType::Rgba8,
            )
            .unwrap();
        out
    }

    /// A smooth RGB picture (JPEG keeps it well) and its JPEG bytes, with an optional EXIF block.
    fn jpeg_picture(w: u32, h: u32, exif: Option<Vec<u8>>) -> (RgbImage, Vec<u8>) {
        let img = RgbImage::from_fn(w, h, |x, y| {
            ::image::Rgb([
                (x * 255 / w) as u8,
                (y * 255 / h) as u8,
                ((x + y) * 127 / (w + h)) as u8,
            ])
        });
        let mut out = Vec::new();
        let mut enc = JpegEncoder::new_with_quality(&mut out, 95);
        if let Some(exif) = exif {
            enc.set_exif_metadata(exif).unwrap();
        }
        enc.write_image(img.as_raw(), w, h, ExtendedColorType::Rgb8)
            .unwrap();
        (img, out)
    }

    /// A big-endian TIFF/EXIF block holding only an orientation tag (1..=8).
    fn exif_orientation(value: u16) -> Vec<u8> {
        let mut e = b"MM\0\x2a\0\0\0\x08".to_vec();
        e.extend_from_slice(&1u16.to_be_bytes()); // one IFD entry
        e.extend_from_slice(&0x0112u16.to_be_bytes()); // Orientation
        e.extend_from_slice(&3u16.to_be_bytes()); // SHORT
        e.extend_from_slice(&1u32.to_be_bytes()); // count
        e.extend_from_slice(&value.to_be_bytes());
        e.extend_from_slice(&[0, 0]);
        e.extend_from_slice(&0u32.to_be_bytes()); // no next IFD
        e
    }

    /// Mean and largest absolute channel difference (RGB) between two equally sized pictures.
    fn rgb_error(a: &RgbaImage, b: &RgbImage) -> (f64, u8) {
        assert_eq!(a.dimensions(), b.dimensions());
        let (mut sum, mut max) = (0u64, 0u8);
        for (p, q) in a.pixels().zip(b.pixels()) {
            assert_eq!(p.0[3], 255, "a JPEG pixel is not opaque");
            for k in 0..3 {
                let d = p.0[k].abs_diff(q.0[k]);
                sum += u64::from(d);
                max = max.max(d);
            }
        }
        (sum as f64 / (3 * a.width() * a.height()) as f64, max)
    }

    fn assert_names_path(err: &ImageError, path: &Path) {
        let msg = err.to_string();
        assert!(
            msg.contains(&path.display().to_string()),
            "message {msg:?} does not name {}",
            path.display()
        );
    }

    #[test]
    fn png_round_trip_keeps_pixels_and_original_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let img = noise_rgba(37, 23, 7);
        let bytes = png_bytes(&img);
        let path = dir.path().join("slide.png");
        std::fs::write(&path, &bytes).unwrap();
        let slide = load_image(&path).unwrap();
        assert_eq!(slide.rgba.dimensions(), (37, 23));
        assert!(
            slide.rgba == img,
            "decoded pixels differ from the written ones"
        );
        assert_eq!(slide.encoded, bytes);
        assert_eq!(slide.mime, MIME_PNG);
        assert_eq!(slide.name, "slide");
    }

    #[test]
    fn jpeg_round_trip_keeps_pixels_close_and_original_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let (img, bytes) = jpeg_picture(64, 48, None);
        let path = dir.path().join("photo.jpeg");
        std::fs::write(&path, &bytes).unwrap();
        let slide = load_image(&path).unwrap();
        assert_eq!(slide.rgba.dimensions(), (64, 48));
        let (mean, max) = rgb_error(&slide.rgba, &img);
        assert!(
            mean < 2.0 && max < 24,
            "JPEG error mean {mean:.3}, max {max}"
        );
        assert_eq!(slide.encoded, bytes);
        assert_eq!(slide.mime, MIME_JPEG);
        assert_eq!(slide.name, "photo");
        assert_eq!(header_dimensions(&bytes, SlideFormat::Jpeg), Some((64, 48)));
    }

    #[test]
    fn format_is_detected_by_content_not_extension() {
        let dir = tempfile::tempdir().unwrap();
        let png_as_jpg = dir.path().join("really-png.jpg");
        std::fs::write(&png_as_jpg, png_bytes(&noise_rgba(5, 4, 1))).unwrap();
        assert_eq!(load_image(&png_as_jpg).unwrap().mime, MIME_PNG);
        let jpg_as_png = dir.path().join("really-jpeg.png");
        std::fs::write(&jpg_as_png, jpeg_picture(16, 8, None).1).unwrap();
        assert_eq!(load_image(&jpg_as_png).unwrap().mime, MIME_JPEG);
        let no_extension = dir.path().join("slide");
        std::fs::write(&no_extension, png_bytes(&noise_rgba(3, 3, 2))).unwrap();
        assert_eq!(load_image(&no_extension).unwrap().name, "slide");
    }

    #[test]
    fn grey_16_bit_png_becomes_rgba8() {
        let dir = tempfile::tempdir().unwrap();
        let img: ImageBuffer<Luma<u16>, Vec<u16>> =
            ImageBuffer::from_fn(9, 4, |x, y| Luma([(x * 7000 + y * 1000) as u16]));
        let path = dir.path().join("grey16.png");
        DynamicImage::ImageLuma16(img.clone()).save(&path).unwrap();
        let slide = load_image(&path).unwrap();
        for (x, y, p) in slide.rgba.enumerate_pixels() {
            let v = (f64::from(img.get_pixel(x, y).0[0]) / 257.0).round() as u8;
            assert!(
                p.0 == [v, v, v, 255],
                "({x}, {y}): {p:?}, expected grey {v}"
            );
        }
        let grey8 = GrayImage::from_fn(3, 2, |x, _| Luma([x as u8 * 100]));
        let path = dir.path().join("grey8.png");
        grey8.save(&path).unwrap();
        assert_eq!(
            load_image(&path).unwrap().rgba.get_pixel(2, 1).0,
            [200, 200, 200, 255]
        );
    }

    #[test]
    fn exif_orientation_is_applied_and_embedded_as_png() {
        let dir = tempfile::tempdir().unwrap();
        // Orientation 6: the stored picture must be turned 90 degrees clockwise to stand upright.
        let (img, bytes) = jpeg_picture(64, 48, Some(exif_orientation(6)));
        assert_eq!(header_dimensions(&bytes, SlideFormat::Jpeg), Some((64, 48)));
        let path = dir.path().join("portrait.jpg");
        std::fs::write(&path, &bytes).unwrap();
        let slide = load_image(&path).unwrap();
        assert_eq!(slide.rgba.dimensions(), (48, 64));
        let upright = ::image::imageops::rotate90(&img);
        let (mean, max) = rgb_error(&slide.rgba, &upright);
        assert!(
            mean < 2.0 && max < 24,
            "rotated JPEG error mean {mean:.3}, max {max}"
        );
        assert_eq!(slide.mime, MIME_PNG);
        let embedded =
            ::image::load_from_memory_with_format(&slide.encoded, ImageFormat::Png).unwrap();
        assert!(
            embedded.into_rgba8() == slide.rgba,
            "embedded PNG differs from rgba"
        );
        // Orientation 1 means "as stored": the JPEG bytes are kept.
        let (_, bytes) = jpeg_picture(64, 48, Some(exif_orientation(1)));
        std::fs::write(&path, &bytes).unwrap();
        let slide = load_image(&path).unwrap();
        assert_eq!((slide.rgba.dimensions(), slide.mime), ((64, 48), MIME_JPEG));
        assert_eq!(slide.encoded, bytes);
    }

    #[test]
    fn missing_or_unreadable_file_is_a_read_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.png");
        let err = load_image(&missing).unwrap_err();
        assert!(matches!(err, ImageError::Read { .. }), "{err:?}");
        assert_names_path(&err, &missing);
        let err = load_image(dir.path()).unwrap_err();
        assert!(
            matches!(err, ImageError::Read { .. }),
            "a directory: {err:?}"
        );
        assert_names_path(&err, dir.path());
    }

    #[test]
    fn other_formats_are_unsupported_whatever_the_extension() {
        let dir = tempfile::tempdir().unwrap();
        for (name, content, looks_like) in [
            (
                "anim.png",
                &b"GIF89a\x01\x00\x01\x00\x00\x00\x00;"[..],
                "GIF",
            ),
            (
                "notes.jpg",
                &b"just some text, not a picture"[..],
                "unrecognised",
            ),
            ("empty.png", &b""[..], "empty"),
            ("bitmap.jpeg", &b"BM\x3a\0\0\0\0\0\0\0\x36\0\0\0"[..], "BMP"),
        ] {
            let path = dir.path().join(name);
            std::fs::write(&path, content).unwrap();
            let err = load_image(&path).unwrap_err();
            let ImageError::UnsupportedFormat { found, .. } = &err else {
                panic!("{name}: {err:?}")
            };
            assert!(
                found.contains(looks_like),
                "{name}: found {found:?}, expected {looks_like:?}"
            );
            assert_names_path(&err, &path);
        }
    }

    #[test]
    fn damaged_files_are_decode_errors_naming_them() {
        let dir = tempfile::tempdir().unwrap();
        let png = png_bytes(&noise_rgba(40, 30, 3));
        let (_, jpeg) = jpeg_picture(40, 30, None);
        let mut flipped_png = png.clone();
        let n = flipped_png.len();
        flipped_png[n / 2] ^= 0xff; // breaks the IDAT checksum
        for (name, content, format) in [
            ("cut.png", png[..60].to_vec(), "PNG"),
            ("bad-crc.png", flipped_png, "PNG"),
            ("cut.jpg", jpeg[..jpeg.len() / 3].to_vec(), "JPEG"),
            ("soi-only.jpg", vec![0xff, 0xd8, 0xff, 0xd9], "JPEG"),
        ] {
            let path = dir.path().join(name);
            std::fs::write(&path, &content).unwrap();
            let err = load_image(&path).unwrap_err();
            let ImageError::Decode { format: f, .. } = &err else {
                panic!("{name}: {err:?}")
            };
            assert_eq!(*f, format, "{name}");
            assert_names_path(&err, &path);
        }
    }

    /// `bytes` with the header's width and height replaced (PNG IHDR or JPEG SOF0).
    fn with_header_size(mut bytes: Vec<u8>, format: SlideFormat, w: u32, h: u32) -> Vec<u8> {
        match format {
            SlideFormat::Png => {
                bytes[16..20].copy_from_slice(&w.to_be_bytes());
                bytes[20..24].copy_from_slice(&h.to_be_bytes());
            }
            SlideFormat::Jpeg => {
                let sof = bytes.windows(2).position(|m| m == [0xff, 0xc0]).unwrap();
                bytes[sof + 5..sof + 7].copy_from_slice(&(h as u16).to_be_bytes());
                bytes[sof + 7..sof + 9].copy_from_slice(&(w as u16).to_be_bytes());
            }
        }
        assert_eq!(header_dimensions(&bytes, format), Some((w, h)));
        bytes
    }

    #[test]
    fn zero_and_oversized_pictures_are_refused_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let png = png_bytes(&noise_rgba(8, 6, 4));
        let (_, jpeg) = jpeg_picture(16, 8, None);
        let cases = [
            (png.clone(), SlideFormat::Png, 0, 6),
            (png.clone(), SlideFormat::Png, 8, 0),
            (png.clone(), SlideFormat::Png, MAX_IMAGE_SIDE + 1, 6),
            (png.clone(), SlideFormat::Png, 8, 100_000),
            (jpeg.clone(), SlideFormat::Jpeg, 16, 0),
            (jpeg.clone(), SlideFormat::Jpeg, 0, 8),
            (jpeg.clone(), SlideFormat::Jpeg, 20_000, 8),
            (jpeg.clone(), SlideFormat::Jpeg, 16, 65_535),
        ];
        for (i, (bytes, format, w, h)) in cases.into_iter().enumerate() {
            let path = dir
                .path()
                .join(format!("case{i}.{}", format.label().to_lowercase()));
            std::fs::write(&path, with_header_size(bytes, format, w, h)).unwrap();
            let err = load_image(&path).unwrap_err();
            match err {
                ImageError::ZeroSize { width, height, .. } if w == 0 || h == 0 => {
                    assert_eq!((width, height), (w, h));
                }
                ImageError::TooLarge {
                    width, height, max, ..
                } if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE => {
                    assert_eq!((width, height, max), (w, h, MAX_IMAGE_SIDE));
                }
                ref other => panic!("{w} x {h} {}: {other:?}", format.label()),
            }
            assert_names_path(&err, &path);
        }
        // The largest accepted side passes the size check (it then fails to decode: no data).
        assert!(check_size(Path::new("x"), MAX_IMAGE_SIDE, 1).is_ok());
    }
}
