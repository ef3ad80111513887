//! Previews of a rendered sequence: an animated GIF (the image crate's encoder) or an
//! MP4 (the `ffmpeg` on PATH, H.264), made from the frame files on disk after the
//! render, so frames a resumed run skipped are in them too. Frames are read from the
//! 8-bit PNGs when the run wrote them, else the 16-bit PNGs, else the EXRs (through the
//! view transform); transparent pixels are shown over black.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::error::{Error, Result};
use crate::film::{Film, View};
use crate::frames::FrameList;
use crate::math::Vec3A;
use crate::output::{Format, Outputs, write_atomic};

/// An 8-bit sRGB RGB frame.
pub struct Frame8 {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGB bytes, row-major.
    pub rgb: Vec<u8>,
}

fn image_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Image {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

/// Frame `frame` of `outputs` as 8-bit sRGB, read back from its file.
pub fn read_frame(outputs: &Outputs, frame: u32, view: &View) -> Result<Frame8> {
    let pick = [Format::Png, Format::Png16, Format::Exr]
        .into_iter()
        .find(|f| outputs.formats.contains(f))
        .ok_or_else(|| Error::Usage("no frame files to make a preview of".into()))?;
    let path = outputs.naming.path(frame, pick);
    if pick == Format::Exr {
        return read_exr(&path, view);
    }
    let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| image_error(&path, e))?
        .into_rgba16();
    let (width, height) = img.dimensions();
    let mut rgb = Vec::with_capacity(width as usize * height as usize * 3);
    for p in img.pixels() {
        let a = p[3] as u32;
        for &c in &p.0[..3] {
            // Over black: colour times alpha, 16 to 8 bits rounded.
            let v = (c as u64 * a as u64 + 32767) / 65535;
            rgb.push(((v * 255 + 32767) / 65535) as u8);
        }
    }
    Ok(Frame8 { width, height, rgb })
}

/// An EXR written by Kinescope as 8-bit sRGB through `view` (premultiplied colour: over
/// black).
fn read_exr(path: &Path, view: &View) -> Result<Frame8> {
    use exr::prelude::read_first_rgba_layer_from_file;
    struct Pixels {
        width: usize,
        data: Vec<Vec3A>,
    }
    let image = read_first_rgba_layer_from_file(
        path,
        |size, _| Pixels {
            width: size.width(),
            data: vec![Vec3A::ZERO; size.area()],
        },
        |p: &mut Pixels, at, (r, g, b, _a): (f32, f32, f32, f32)| {
            p.data[at.y() * p.width + at.x()] = Vec3A::new(r, g, b);
        },
    )
    .map_err(|e| image_error(path, e))?;
    let size = image.layer_data.size;
    let film = Film::from_pixels(
        size.width() as u32,
        size.height() as u32,
        image.layer_data.channel_data.pixels.data,
    );
    Ok(Frame8 {
        width: film.width,
        height: film.height,
        rgb: film.to_display8(view),
    })
}

/// Writes an animated GIF of `frames` at `fps` to `path` (atomically), looping.
pub fn write_gif(
    path: &Path,
    outputs: &Outputs,
    frames: &FrameList,
    fps: f32,
    view: &View,
) -> Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let mut bytes = Vec::new();
    {
        // Speed 10: NeuQuant sampling every tenth pixel, fast and still clean.
        let mut enc = GifEncoder::new_with_speed(&mut bytes, 10);
        enc.set_repeat(Repeat::Infinite)
            .map_err(|e| image_error(path, e))?;
        let delay = image::Delay::from_saturating_duration(Duration::from_secs_f64(
            1.0 / fps.max(1e-3) as f64,
        ));
        for f in frames.iter() {
            let fr = read_frame(outputs, f, view)?;
            let rgba: Vec<u8> = fr
                .rgb
                .chunks_exact(3)
                .flat_map(|c| [c[0], c[1], c[2], 255])
                .collect();
            let img = image::RgbaImage::from_raw(fr.width, fr.height, rgba)
                .ok_or_else(|| image_error(path, "frame buffer of the wrong size"))?;
            enc.encode_frame(image::Frame::from_parts(img, 0, 0, delay))
                .map_err(|e| image_error(path, e))?;
        }
    }
    write_atomic(path, &bytes)
}

/// The `ffmpeg` to run: `KINESCOPE_FFMPEG` if set, else `ffmpeg` on PATH.
fn ffmpeg() -> std::ffi::OsString {
    std::env::var_os("KINESCOPE_FFMPEG").unwrap_or_else(|| "ffmpeg".into())
}

/// Checks that ffmpeg can be run (before a render, so a missing one fails at once).
pub fn check_ffmpeg() -> Result<()> {
    match Command::new(ffmpeg())
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
    {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => Err(Error::Usage(format!(
            "--mp4 needs ffmpeg, and `ffmpeg -version` failed ({s}): check the installation, or use --gif"
        ))),
        Err(e) => Err(Error::Usage(match std::env::var_os("KINESCOPE_FFMPEG") {
            Some(p) => format!(
                "--mp4: KINESCOPE_FFMPEG names {}, which cannot be run ({e})",
                Path::new(&p).display()
            ),
            None => "--mp4 needs ffmpeg on PATH, and there is none: install it (apt-get install ffmpeg, brew install ffmpeg) or use --gif".into(),
        })),
    }
}

/// Encodes `frames` at `fps` as H.264 in an MP4 at `path` with ffmpeg (through a temp
/// file in the same folder, then a rename).
pub fn write_mp4(
    path: &Path,
    outputs: &Outputs,
    frames: &FrameList,
    fps: f32,
    view: &View,
) -> Result<()> {
    let (_, tmp) = crate::output::temp_file_for(path)?;
    let first = read_frame(outputs, frames.first(), view)?;
    let mut child = Command::new(ffmpeg())
        .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo"])
        .args(["-pix_fmt", "rgb24", "-s"])
        .arg(format!("{}x{}", first.width, first.height))
        .arg("-framerate")
        .arg(format!("{fps}"))
        .args(["-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18"])
        .args(["-movflags", "+faststart", "-f", "mp4"])
        .arg(tmp.path())
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| Error::Usage(format!("could not run ffmpeg: {e}")))?;
    let mut stdin = child
        .stdin
        .take()
        .ok_or_else(|| Error::Internal("ffmpeg without stdin".into()))?;
    let fed = (|| -> Result<()> {
        for (i, f) in frames.iter().enumerate() {
            let fr = if i == 0 {
                Frame8 {
                    width: first.width,
                    height: first.height,
                    rgb: first.rgb.clone(),
                }
            } else {
                read_frame(outputs, f, view)?
            };
            if (fr.width, fr.height) != (first.width, first.height) {
                return Err(Error::Usage(format!(
                    "frame {f} is {}x{}, frame {} {}x{}: an MP4's frames share one size",
                    fr.width,
                    fr.height,
                    frames.first(),
                    first.width,
                    first.height
                )));
            }
            if stdin.write_all(&fr.rgb).is_err() {
                break; // ffmpeg stopped: its status and message say why.
            }
        }
        Ok(())
    })();
    drop(stdin);
    let out = child
        .wait_with_output()
        .map_err(|e| Error::Usage(format!("ffmpeg: {e}")))?;
    fed?;
    if !out.status.success() {
        let msg = String::from_utf8_lossy(&out.stderr);
        return Err(Error::Usage(format!(
            "ffmpeg failed ({}): {}",
            out.status,
            crate::error::clip(msg.trim(), 400)
        )));
    }
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}
