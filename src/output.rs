//! Output files: frame naming in one place, and atomic writes (a temp file in the same
//! folder, then a rename), so a viewer or a crash never sees half a PNG and a failed
//! write leaves the previous file untouched.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use image::ImageEncoder;
use image::codecs::png::PngEncoder;

use crate::error::{Error, Result};

/// The file name of frame `frame`: `frame_0007.png`.
pub fn frame_file_name(frame: u32) -> String {
    format!("frame_{frame:04}.png")
}

/// The path of frame `frame` in `dir`.
pub fn frame_path(dir: &Path, frame: u32) -> PathBuf {
    dir.join(frame_file_name(frame))
}

/// Writes `bytes` to `path` atomically: a temp file in the same folder, then a rename.
/// On failure the temp file is removed and any previous file at `path` is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Unique per process and call, so concurrent writers of one path never share a temp.
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
    let result = (|| {
        let mut file = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        file.write_all(bytes).map_err(|e| Error::io(&tmp, e))?;
        // Data on disk before the rename makes it visible (no empty file after a crash).
        file.sync_all().map_err(|e| Error::io(&tmp, e))?;
        drop(file);
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes 8-bit RGB `pixels` as a PNG at `path`, atomically.
pub fn write_png_atomic(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<()> {
    let expected = width as usize * height as usize * 3;
    if pixels.len() != expected {
        return Err(Error::Image {
            path: path.to_path_buf(),
            msg: format!(
                "{} bytes given for a {width}x{height} RGB image ({expected} needed)",
                pixels.len()
            ),
        });
    }
    let mut png = Vec::with_capacity(expected / 2 + 1024);
    PngEncoder::new(&mut png)
        .write_image(pixels, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::Image {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })?;
    write_atomic(path, &png)
}
