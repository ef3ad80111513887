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

/// A file format of rendered frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Format {
    /// 8-bit sRGB PNG through the view transform.
    Png,
    /// 16-bit sRGB PNG through the view transform.
    Png16,
    /// Linear scene-referred OpenEXR with the first-hit layers.
    Exr,
}

impl Format {
    /// The name `--format` takes.
    pub fn name(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Png16 => "png16",
            Format::Exr => "exr",
        }
    }

    /// Whether the format is display-referred (through the view transform).
    pub fn is_display(self) -> bool {
        matches!(self, Format::Png | Format::Png16)
    }

    /// The file extension (without the dot).
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png | Format::Png16 => "png",
            Format::Exr => "exr",
        }
    }

    /// Parses a `--format` name (any case).
    pub fn parse(s: &str) -> std::result::Result<Format, String> {
        match s.to_ascii_lowercase().as_str() {
            "png" => Ok(Format::Png),
            "png16" => Ok(Format::Png16),
            "exr" => Ok(Format::Exr),
            _ => Err(format!("`{s}`: the formats are png, png16 and exr")),
        }
    }
}

/// What a render writes for each frame: a file per format, named by `naming`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outputs {
    /// Where and under which names.
    pub naming: Naming,
    /// The formats, each at most once (png and png16 not together: same names).
    pub formats: Vec<Format>,
    /// EXR colour in 32-bit float rather than half.
    pub exr_float: bool,
    /// EXR files carry the first-hit layers.
    pub aovs: bool,
}

impl Outputs {
    /// 8-bit PNGs `frame_NNNN.png` in `dir` (what `render` writes by default).
    pub fn png_folder(dir: impl Into<PathBuf>) -> Outputs {
        Outputs {
            naming: Naming::folder(dir),
            formats: vec![Format::Png],
            exr_float: false,
            aovs: false,
        }
    }

    /// The file names of `frame`, one per format.
    pub fn file_names(&self, frame: u32) -> Vec<String> {
        self.formats
            .iter()
            .map(|&f| self.naming.file_name(frame, f))
            .collect()
    }
}

/// How a sequence's files are named: a folder of `frame_NNNN.<ext>` files, or a pattern
/// such as `shots/sc010_####.exr`, where the run of `#` is the frame number padded with
/// zeros to that many digits (more digits when the number needs them), as Blender writes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Naming {
    dir: PathBuf,
    prefix: String,
    digits: usize,
    suffix: String,
    /// One file without a frame number (`--out shot.png`), for a one-frame render: its
    /// name is the prefix and the extension.
    single: bool,
}

impl Naming {
    /// `frame_NNNN.<ext>` files in `dir`.
    pub fn folder(dir: impl Into<PathBuf>) -> Naming {
        Naming {
            dir: dir.into(),
            prefix: "frame_".into(),
            digits: 4,
            suffix: String::new(),
            single: false,
        }
    }

    /// The naming `--out` asks for: a pattern when the last component holds `#`, one
    /// file when it ends in `.png` or `.exr` without `#` (for a one-frame render: see
    /// [`Naming::single_file`]), else a folder; with the format its extension names, if
    /// any.
    pub fn parse(out: &Path) -> std::result::Result<(Naming, Option<Format>), String> {
        let Some(name) = out.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            return Ok((Naming::folder(out), None));
        };
        let parent = out.parent().unwrap_or(Path::new(""));
        if parent.to_string_lossy().contains('#') {
            return Err(format!(
                "`{}`: the # of the frame number go in the file name, not in a folder",
                out.display()
            ));
        }
        let lower = name.to_ascii_lowercase();
        let dir = out
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !name.contains('#') {
            let format = if lower.ends_with(".exr") {
                Some(Format::Exr)
            } else if lower.ends_with(".png") {
                Some(Format::Png)
            } else {
                None
            };
            if let Some(format) = format {
                if name.len() == 4 {
                    return Err(format!(
                        "`{}` names no file before its extension",
                        out.display()
                    ));
                }
                return Ok((
                    Naming {
                        dir: dir.to_path_buf(),
                        prefix: name[..name.len() - 4].to_string(),
                        digits: 0,
                        suffix: name[name.len() - 4..].to_string(),
                        single: true,
                    },
                    Some(format),
                ));
            }
            // A folder may have a dot in its name, but not an image file's extension.
            if let Some((_, ext)) = name.rsplit_once('.')
                && OTHER_IMAGE_EXTENSIONS.contains(&ext.to_ascii_lowercase().as_str())
            {
                return Err(not_ours(out, ext));
            }
            return Ok((Naming::folder(out), None));
        }
        let start = name.find('#').unwrap_or(0);
        let digits = name[start..].bytes().take_while(|&b| b == b'#').count();
        let rest = &name[start + digits..];
        if rest.contains('#') {
            return Err(format!(
                "`{}`: the frame number is one run of # (sc010_####.exr)",
                out.display()
            ));
        }
        let lower = rest.to_ascii_lowercase();
        let (suffix, format) = if lower.ends_with(".exr") {
            (&rest[..rest.len() - 4], Some(Format::Exr))
        } else if lower.ends_with(".png") {
            (&rest[..rest.len() - 4], Some(Format::Png))
        } else {
            // Another image extension is a mistake, not part of the name.
            if let Some((_, ext)) = rest.rsplit_once('.')
                && (OTHER_IMAGE_EXTENSIONS.contains(&ext.to_ascii_lowercase().as_str())
                    || (2..=4).contains(&ext.len()) && ext.bytes().all(|b| b.is_ascii_alphabetic()))
            {
                return Err(not_ours(out, ext));
            }
            (rest, None)
        };
        Ok((
            Naming {
                dir: dir.to_path_buf(),
                prefix: name[..start].to_string(),
                digits,
                suffix: suffix.to_string(),
                single: false,
            },
            format,
        ))
    }

    /// Whether this names one file (`--out still.png`), not a file per frame.
    pub fn is_single(&self) -> bool {
        self.single
    }

    /// For a naming of one file (`out`, as `--out shot.png` gave it), the error a
    /// render of `frames` frames gets when that is more than one.
    pub fn single_file(&self, out: &Path, frames: u64) -> std::result::Result<(), String> {
        if !self.single || frames <= 1 {
            return Ok(());
        }
        let (stem, ext) = (&self.prefix, &self.suffix);
        Err(format!(
            "`{}` names one file, and {frames} frames need one each: write the frame number as # ({stem}_####{ext}) or give a folder",
            out.display(),
        ))
    }

    /// The folder the files go in (and its manifest).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// What the names of this naming's manifests start with: nothing for a folder of
    /// `frame_NNNN` files, the pattern and a dot (`sc010_####.`) for a pattern.
    pub fn manifest_prefix(&self) -> String {
        if *self == Naming::folder(&self.dir) {
            String::new()
        } else if self.single {
            format!("{}.", self.prefix)
        } else {
            format!("{}{}{}.", self.prefix, "#".repeat(self.digits), self.suffix)
        }
    }

    /// The naming as the user writes it: the folder, or the pattern.
    pub fn display(&self) -> String {
        if self.manifest_prefix().is_empty() {
            self.dir.display().to_string()
        } else if self.single {
            self.dir
                .join(format!("{}{}", self.prefix, self.suffix))
                .display()
                .to_string()
        } else {
            self.dir
                .join(format!(
                    "{}{}{}",
                    self.prefix,
                    "#".repeat(self.digits),
                    self.suffix
                ))
                .display()
                .to_string()
        }
    }

    /// The file name of `frame` in `format`.
    pub fn file_name(&self, frame: u32, format: Format) -> String {
        if self.single {
            // The extension as written, for the format it names (`STILL.PNG`).
            let ext = match self.suffix.get(1..) {
                Some(e) if e.eq_ignore_ascii_case(format.extension()) => e,
                _ => format.extension(),
            };
            return format!("{}.{ext}", self.prefix);
        }
        format!(
            "{}{frame:0digits$}{}.{}",
            self.prefix,
            self.suffix,
            format.extension(),
            digits = self.digits
        )
    }

    /// The path of `frame` in `format`.
    pub fn path(&self, frame: u32, format: Format) -> PathBuf {
        self.dir.join(self.file_name(frame, format))
    }
}

/// Extensions of image and video files that Kinescope does not write as frames: an
/// `--out` folder named like one is a mistake.
const OTHER_IMAGE_EXTENSIONS: &[&str] = &[
    "jpg", "jpeg", "tif", "tiff", "bmp", "gif", "webp", "tga", "hdr", "ppm", "avif", "jxl", "mp4",
    "mov",
];

/// The error for `--out` naming a file of extension `ext`, which frames are not.
fn not_ours(out: &Path, ext: &str) -> String {
    let animation = matches!(ext.to_ascii_lowercase().as_str(), "gif" | "mp4" | "mov");
    format!(
        "`{}`: Kinescope writes frames as .png and .exr files, not .{ext}{}",
        out.display(),
        if animation {
            " (for an animation of the frames, give --gif FILE or --mp4 FILE)"
        } else {
            ""
        }
    )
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

/// A new temp file beside `path` (its folder created if need be) that will be renamed
/// over it, and that folder: `.<name>.<random>.kinescope.tmp`, with a random name created
/// exclusively (writers on several hosts sharing the folder never share a temp file) and
/// the permissions of any new file (0666 less the umask, not tempfile's private 0600:
/// frames are for sharing).
pub fn temp_file_for(path: &Path) -> Result<(&Path, tempfile::NamedTempFile)> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let file = builder
        .prefix(&format!(".{name}."))
        .suffix(TEMP_SUFFIX)
        .tempfile_in(dir)
        .map_err(|e| Error::io(dir, e))?;
    Ok((dir, file))
}

/// Writes `bytes` to `path` atomically: a temp file with a random name in the same
/// folder, synced, renamed over `path`, then the folder synced (so the rename survives a
/// crash). On failure the temp file is removed and any previous file at `path` is
/// untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let (dir, mut file) = temp_file_for(path)?;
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

/// 8-bit RGB `pixels` as PNG bytes (`path` names the image in errors).
pub fn encode_png(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<Vec<u8>> {
    encode_png_as(path, width, height, pixels, image::ExtendedColorType::Rgb8)
}

/// `bytes` of colour type `color` (8- or 16-bit RGB or RGBA; 16-bit samples in native
/// byte order) as PNG bytes: the one encoder of every PNG Kinescope writes or
/// serves (`path` names the image in errors).
pub fn encode_png_as(
    path: &Path,
    width: u32,
    height: u32,
    bytes: &[u8],
    color: image::ExtendedColorType,
) -> Result<Vec<u8>> {
    let expected = width as usize * height as usize * color.bits_per_pixel() as usize / 8;
    if bytes.len() != expected {
        return Err(Error::Image {
            path: path.to_path_buf(),
            msg: format!(
                "{} bytes given for a {width}x{height} {color:?} image ({expected} needed)",
                bytes.len()
            ),
        });
    }
    let mut png = Vec::with_capacity(expected / 2 + 1024);
    PngEncoder::new(&mut png)
        .write_image(bytes, width, height, color)
        .map_err(|e| Error::Image {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })?;
    Ok(png)
}
