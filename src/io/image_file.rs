//! Caricature images through the image crate: JPEG, PNG, WebP, BMP, GIF;
//! EXIF orientation applied; decoded size limited against decompression bombs.

use std::path::{Path, PathBuf};

/// Largest accepted width or height (pixels).
pub const MAX_DIMENSION: u32 = 16_384;
/// Largest accepted decoded size (bytes).
pub const MAX_DECODED_BYTES: u64 = 512 * 1024 * 1024;
/// Largest image file read (bytes); a bigger file is refused unread.
pub const MAX_IMAGE_FILE_BYTES: u64 = 256 * 1024 * 1024;

/// Errors of reading an image.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("{path}: cannot read ({source})")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {size} bytes is too large for an image file (at most {MAX_IMAGE_FILE_BYTES})")]
    FileTooLarge { path: PathBuf, size: u64 },
    #[error("{path}: not a readable image ({what})")]
    Decode { path: PathBuf, what: String },
    #[error(
        "{path}: the image is too large ({width}x{height}; at most {MAX_DIMENSION} pixels a side)"
    )]
    TooLarge {
        path: PathBuf,
        width: u32,
        height: u32,
    },
}

/// Reads an image as RGBA8 (EXIF orientation applied); files over
/// [`MAX_IMAGE_FILE_BYTES`] are refused unread.
pub fn load_image(path: &Path) -> Result<image::RgbaImage, ImageError> {
    let bytes = crate::io::landmarks::read_limited(
        path,
        MAX_IMAGE_FILE_BYTES,
        |source| ImageError::Read {
            path: path.to_path_buf(),
            source,
        },
        |size| ImageError::FileTooLarge {
            path: path.to_path_buf(),
            size,
        },
    )?;
    decode_image(&bytes, path)
}

/// Decodes image bytes; `path` names the file in errors. The entry point of
/// the image fuzz target.
pub fn decode_image(bytes: &[u8], path: &Path) -> Result<image::RgbaImage, ImageError> {
    use image::ImageDecoder;
    let derr = |e: image::ImageError| ImageError::Decode {
        path: path.to_path_buf(),
        what: e.to_string(),
    };
    // A PNG states its size in its first chunk: refuse a huge one before any
    // decoding (a decompression bomb needs only a few bytes of header).
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() >= 24 && &bytes[12..16] == b"IHDR" {
        let width = u32::from_be_bytes(bytes[16..20].try_into().expect("4 bytes"));
        let height = u32::from_be_bytes(bytes[20..24].try_into().expect("4 bytes"));
        if width > MAX_DIMENSION || height > MAX_DIMENSION {
            return Err(ImageError::TooLarge {
                path: path.to_path_buf(),
                width,
                height,
            });
        }
    }
    // JPEG decoders accept a file cut short and fill the rest with grey; a
    // complete JPEG ends with the EOI marker (trailing padding aside).
    if bytes.starts_with(&[0xFF, 0xD8]) {
        let end = bytes.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
        if end < 4
            || bytes[..end]
                .windows(2)
                .rev()
                .take(64)
                .all(|w| w != [0xFF, 0xD9])
        {
            return Err(ImageError::Decode {
                path: path.to_path_buf(),
                what: "truncated JPEG (no end-of-image marker)".into(),
            });
        }
    }
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| ImageError::Decode {
            path: path.to_path_buf(),
            what: e.to_string(),
        })?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_DIMENSION);
    limits.max_image_height = Some(MAX_DIMENSION);
    limits.max_alloc = Some(MAX_DECODED_BYTES);
    let mut decoder = reader.into_decoder().map_err(derr)?;
    let (width, height) = decoder.dimensions();
    if width > MAX_DIMENSION || height > MAX_DIMENSION {
        return Err(ImageError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    if width == 0 || height == 0 {
        return Err(ImageError::Decode {
            path: path.to_path_buf(),
            what: "the image is empty".into(),
        });
    }
    decoder.set_limits(limits).map_err(|e| match e {
        image::ImageError::Limits(_) => ImageError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
        },
        other => derr(other),
    })?;
    let orientation = decoder
        .orientation()
        .unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut img = image::DynamicImage::from_decoder(decoder).map_err(derr)?;
    img.apply_orientation(orientation);
    Ok(img.to_rgba8())
}

/// The bilinear sample of `image` (RGBA, channels 0-255) at `p_in_image`, a
/// point in landmark coordinates (the top-left pixel's centre at (0, 0); see
/// [`crate::landmarks`]): a point at a pixel's centre gives exactly that
/// pixel; points outside take the nearest edge pixel. What the texture and
/// eyeball bakes read the caricature with.
pub fn sample_bilinear(image: &image::RgbaImage, p_in_image: [f64; 2]) -> [f64; 4] {
    let (w, h) = (image.width(), image.height());
    if w == 0 || h == 0 {
        return [0.0; 4];
    }
    let x = p_in_image[0].clamp(0.0, f64::from(w - 1));
    let y = p_in_image[1].clamp(0.0, f64::from(h - 1));
    // Both are clamped to >= 0, where truncation is floor (and `floor` is a
    // library call in the baseline x86-64 build).
    let (x0, y0) = (x as u32, y as u32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - f64::from(x0), y - f64::from(y0));
    let px = |xx, yy| image.get_pixel(xx, yy).0.map(f64::from);
    let (a, b, c, d) = (px(x0, y0), px(x1, y0), px(x0, y1), px(x1, y1));
    std::array::from_fn(|k| {
        a[k] * (1.0 - fx) * (1.0 - fy)
            + b[k] * fx * (1.0 - fy)
            + c[k] * (1.0 - fx) * fy
            + d[k] * fx * fy
    })
}
