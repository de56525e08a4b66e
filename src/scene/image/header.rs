//! What a slide file's first bytes say: its format ([`sniff_format`]: PNG or JPEG by signature,
//! whatever the extension) and the width and height its header declares ([`header_dimensions`]),
//! read without decoding.
//!
//! [`super::load_image`] checks the declared size before it builds a decoder, so that a picture
//! of a bad size is refused as [`super::ImageError::ZeroSize`] or
//! [`super::ImageError::TooLarge`], with the size it declares. The decoders cannot say that for
//! every such file: `png` refuses a zero side in IHDR, and `zune-jpeg` a zero side in the frame
//! header, with a decoding error that does not give the size, and `png` checks the IHDR checksum
//! before the size. With this module's check removed, six of the eight bad sizes of the test
//! `zero_and_oversized_pictures_are_refused_naming_the_file` become "cannot decode" errors (all
//! four PNG ones, their IHDR rewritten without its checksum, and both zero JPEG sides); only the
//! two oversized JPEGs are still refused by the size check after the decoder's header read.

use super::{MIME_JPEG, MIME_PNG};
use ::image::ImageFormat;

/// The two formats a slide may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum SlideFormat {
    Png,
    Jpeg,
}

impl SlideFormat {
    pub(super) fn label(self) -> &'static str {
        match self {
            SlideFormat::Png => "PNG",
            SlideFormat::Jpeg => "JPEG",
        }
    }

    pub(super) fn mime(self) -> &'static str {
        match self {
            SlideFormat::Png => MIME_PNG,
            SlideFormat::Jpeg => MIME_JPEG,
        }
    }

    pub(super) fn image_format(self) -> ImageFormat {
        match self {
            SlideFormat::Png => ImageFormat::Png,
            SlideFormat::Jpeg => ImageFormat::Jpeg,
        }
    }
}

/// The 8-byte PNG file signature.
pub(super) const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
/// A JPEG file starts with the SOI marker `FF D8` followed by the next marker's `FF`.
const JPEG_SIGNATURE: [u8; 3] = [0xff, 0xd8, 0xff];

/// Recognises PNG and JPEG by their first bytes; otherwise says what the content looks like.
pub(super) fn sniff_format(bytes: &[u8]) -> Result<SlideFormat, String> {
    if bytes.starts_with(&PNG_SIGNATURE) {
        return Ok(SlideFormat::Png);
    }
    if bytes.starts_with(&JPEG_SIGNATURE) {
        return Ok(SlideFormat::Jpeg);
    }
    if bytes.is_empty() {
        return Err("an empty file".to_owned());
    }
    Err(match ::image::guess_format(bytes) {
        Ok(format) => format!("{format:?}").to_uppercase(),
        Err(_) => "neither (unrecognised content)".to_owned(),
    })
}

/// The width and height a file's header declares, read without decoding, so that a bad size is
/// reported before any pixel memory is allocated. `None` when the header is damaged or missing
/// (the decoder then reports the damage).
pub(super) fn header_dimensions(bytes: &[u8], format: SlideFormat) -> Option<(u32, u32)> {
    let be16 = |i: usize| -> Option<u32> {
        let b = bytes.get(i..i + 2)?;
        Some(u32::from(u16::from_be_bytes([b[0], b[1]])))
    };
    match format {
        SlideFormat::Png => {
            // Signature (8), then the IHDR chunk: length (4), "IHDR" (4), width (4), height (4).
            if bytes.get(12..16)? != b"IHDR" {
                return None;
            }
            let be32 = |i: usize| -> Option<u32> {
                let b = bytes.get(i..i + 4)?;
                Some(u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
            };
            Some((be32(16)?, be32(20)?))
        }
        SlideFormat::Jpeg => {
            // Walk the marker segments after SOI up to the first start-of-frame (SOF0..SOF15,
            // except DHT C4, JPG C8 and DAC CC): length (2), precision (1), height (2), width (2).
            let mut i = 2;
            loop {
                if *bytes.get(i)? != 0xff {
                    return None;
                }
                while *bytes.get(i)? == 0xff {
                    i += 1; // fill bytes
                }
                let marker = *bytes.get(i)?;
                i += 1;
                match marker {
                    0x01 | 0xd0..=0xd8 => continue, // TEM, RSTn, SOI: no length field
                    0xd9 | 0xda => return None,     // EOI or SOS before any frame header
                    0xc0..=0xcf if !matches!(marker, 0xc4 | 0xc8 | 0xcc) => {
                        return Some((be16(i + 5)?, be16(i + 3)?));
                    }
                    _ => {
                        let length = be16(i)? as usize;
                        if length < 2 {
                            return None;
                        }
                        i += length;
                    }
                }
            }
        }
    }
}
