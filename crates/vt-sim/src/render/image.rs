//! An RGB8 image and its atomic PNG output.

use crate::{Result, SimError};
use std::io::Write;
use std::path::Path;

/// An RGB8 picture, row-major, top row first: pixel (x, y) is `data[3 * (y * width + x)..][..3]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl Image {
    /// A `width`×`height` image filled with `color`.
    pub fn new(width: u32, height: u32, color: [u8; 3]) -> Self {
        let n = width as usize * height as usize;
        let mut data = Vec::with_capacity(3 * n);
        for _ in 0..n {
            data.extend_from_slice(&color);
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// Width (pixels).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height (pixels).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The RGB bytes, row-major, top row first.
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    /// The colour at (x, y) (x right, y down); `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        (x < self.width && y < self.height).then(|| {
            let i = 3 * (y as usize * self.width as usize + x as usize);
            [self.data[i], self.data[i + 1], self.data[i + 2]]
        })
    }

    /// Sets the colour at (x, y); ignored outside the image.
    pub fn set_pixel(&mut self, x: u32, y: u32, color: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = 3 * (y as usize * self.width as usize + x as usize);
            self.data[i..i + 3].copy_from_slice(&color);
        }
    }

    /// Images side by side, left to right, top-aligned, on a `gap`-pixel strip of `background`
    /// between them (shorter images are padded below with `background`). Used for multi-view
    /// pictures (e.g. an oblique view beside a view along the palm normal).
    pub fn hstack(images: &[Image], gap: u32, background: [u8; 3]) -> Image {
        let gaps = gap * images.len().saturating_sub(1) as u32;
        let width = images.iter().map(|i| i.width).sum::<u32>() + gaps;
        let height = images.iter().map(|i| i.height).max().unwrap_or(0);
        let mut out = Image::new(width, height, background);
        let mut x0 = 0usize;
        for img in images {
            let row = 3 * img.width as usize;
            for y in 0..img.height as usize {
                let dst = 3 * (y * width as usize + x0);
                out.data[dst..dst + row].copy_from_slice(&img.data[y * row..(y + 1) * row]);
            }
            x0 += (img.width + gap) as usize;
        }
        out
    }

    /// Encodes the image as PNG (RGB8) into `out`.
    pub fn encode_png(&self, out: impl Write) -> std::io::Result<()> {
        let mut enc = png::Encoder::new(out, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(to_io)?;
        writer.write_image_data(&self.data).map_err(to_io)?;
        writer.finish().map_err(to_io)
    }

    /// Writes the image as a PNG file, atomically: a temporary file in the same directory is
    /// written, flushed and renamed over `path`, so that readers never see half a picture and
    /// a failed write leaves nothing behind.
    ///
    /// Errors: [`SimError::Write`] naming `path` (missing directory, permissions, `path` is a
    /// directory, disk full, ...).
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let err = |source| SimError::Write {
            path: path.to_owned(),
            source,
        };
        let name = path.file_name().ok_or_else(|| {
            err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "the path names no file",
            ))
        })?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let tmp = dir.join(format!(
            ".{}.{}.tmp",
            name.to_string_lossy(),
            std::process::id()
        ));
        let result = (|| {
            let file = std::fs::File::create(&tmp)?;
            let mut buf = std::io::BufWriter::new(file);
            self.encode_png(&mut buf)?;
            let file = buf.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            std::fs::rename(&tmp, path)
        })();
        if result.is_err() {
            // Best effort: the temp file may not exist (e.g. the directory is missing).
            let _ = std::fs::remove_file(&tmp);
        }
        result.map_err(err)
    }
}

fn to_io(e: png::EncodingError) -> std::io::Error {
    match e {
        png::EncodingError::IoError(e) => e,
        other => std::io::Error::other(other),
    }
}
