//! Output files: frame naming in one place, and atomic writes (a temp file in the same
//! folder, then a rename), so a viewer or a crash never sees half a PNG and a failed
//! write leaves the previous file untouched.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, SystemTime};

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

/// The suffix of every temp file Kinescope writes (`.<target name>.<random>.kinescope.tmp`).
pub const TEMP_SUFFIX: &str = ".kinescope.tmp";

/// Temp files older than this when a render starts in their folder are left over from an
/// interrupted run (writing one takes seconds) and are removed; younger ones may belong
/// to another process (another host of a farm) writing into the same folder.
pub const STALE_TEMP_AGE: Duration = Duration::from_secs(600);

/// Temp files being written now, so an abrupt exit (a second Ctrl-C) can remove them.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn in_flight() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    IN_FLIGHT.lock().unwrap_or_else(|p| p.into_inner())
}

/// Removes the temp files being written right now (call just before exiting abruptly).
pub fn remove_temps_in_flight() {
    for path in in_flight().drain(..) {
        let _ = std::fs::remove_file(path);
    }
}

/// Whether `name` is a temp file of ours: this version's form, or the
/// `.<name>.<pid>.<n>.tmp` form of earlier versions.
pub fn is_our_temp(name: &str) -> bool {
    if !name.starts_with('.') {
        return false;
    }
    if name.ends_with(TEMP_SUFFIX) {
        return true;
    }
    let Some(rest) = name.strip_suffix(".tmp") else {
        return false;
    };
    let mut parts = rest.rsplitn(3, '.');
    let digits =
        |s: Option<&str>| s.is_some_and(|s| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()));
    digits(parts.next())
        && digits(parts.next())
        && parts.next().is_some_and(|s| s.ends_with(".png"))
}

/// Removes temp files of ours in `dir` last modified more than [`STALE_TEMP_AGE`]
/// before `now` (left by a run that was killed); returns how many. A missing folder has
/// none.
pub fn remove_stale_temps(dir: &Path, now: SystemTime) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        if !is_our_temp(&name.to_string_lossy()) {
            continue;
        }
        let stale = entry
            .metadata()
            .ok()
            .filter(|m| m.is_file())
            .and_then(|m| m.modified().ok())
            .and_then(|t| now.duration_since(t).ok())
            .is_some_and(|age| age > STALE_TEMP_AGE);
        if stale && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Writes `bytes` to `path` atomically: a temp file with a random name in the same
/// folder, synced, renamed over `path`, then the folder synced (so the rename survives a
/// crash). On failure the temp file is removed and any previous file at `path` is
/// untouched.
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
    // Random names (created exclusively): writers on several hosts sharing the folder
    // never share a temp file.
    let mut builder = tempfile::Builder::new();
    // Frames are for sharing: the permissions of any new file (0666 less the umask),
    // not tempfile's private 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut file = builder
        .prefix(&format!(".{name}."))
        .suffix(TEMP_SUFFIX)
        .tempfile_in(dir)
        .map_err(|e| Error::io(dir, e))?;
    // Named as the folder was given (tempfile makes the path absolute).
    let tmp = match file.path().file_name() {
        Some(n) => dir.join(n),
        None => file.path().to_path_buf(),
    };
    in_flight().push(tmp.clone());
    let result = (|| {
        file.as_file_mut()
            .write_all(bytes)
            .map_err(|e| Error::io(&tmp, e))?;
        // Data on disk before the rename makes it visible (no empty file after a crash).
        file.as_file().sync_all().map_err(|e| Error::io(&tmp, e))?;
        // On failure the returned temp file is dropped, which removes it.
        file.persist(path).map_err(|e| Error::io(path, e.error))?;
        sync_dir(dir);
        Ok(())
    })();
    in_flight().retain(|p| *p != tmp);
    result
}

/// Syncs a folder's entries (the rename) to disk; best effort (not every file system
/// or platform can open a folder).
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Writes 8-bit RGB `pixels` as a PNG at `path`, atomically.
pub fn write_png_atomic(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<()> {
    write_atomic(path, &encode_png(path, width, height, pixels)?)
}

/// 8-bit RGB `pixels` as PNG bytes (the one encoder of every PNG Kinescope writes or
/// serves; `path` names the image in errors).
pub fn encode_png(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<Vec<u8>> {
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
    Ok(png)
}
