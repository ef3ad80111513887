//! The bytes behind a glTF document: its buffers (the GLB's binary chunk, files beside
//! it, `data:` URIs) and the typed arrays its accessors describe, every offset, stride
//! and count checked against the bytes that are really there. Nothing here trusts the
//! file: a bad range is an error naming the accessor, never a panic or a huge allocation
//! (an accessor's elements must lie inside its buffer, which the file-size limit bounds).

use base64::Engine as _;
use gltf::accessor::{DataType, Dimensions};

/// What went wrong, for the caller to place (file, item).
pub type Failure = String;

/// Checks a GLB header before the `gltf` crate reads it (it subtracts the header's size
/// from the declared length without checking it first).
pub fn check_glb_header(bytes: &[u8]) -> Result<(), Failure> {
    if bytes.len() < 12 || &bytes[0..4] != b"glTF" {
        return Ok(()); // not a GLB: read as JSON
    }
    let version = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    let length = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    if version != 2 {
        return Err(format!(
            "GLB version {version} (only glTF 2.0 files can be read)"
        ));
    }
    if length < 12 || length > bytes.len() {
        return Err(format!(
            "the GLB header gives a length of {length} bytes, but the file has {}",
            bytes.len()
        ));
    }
    Ok(())
}

/// The JSON and the binary chunk of a GLB file (whose header was checked), or the whole
/// of a `.gltf` file as JSON.
pub fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), Failure> {
    if bytes.len() < 12 || &bytes[0..4] != b"glTF" {
        return Ok((bytes, None));
    }
    let length = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    let mut rest = &bytes[12..length.min(bytes.len())];
    let mut chunk = |what: &str| -> Result<Option<(u32, &[u8])>, Failure> {
        if rest.is_empty() {
            return Ok(None);
        }
        if rest.len() < 8 {
            return Err(format!("the GLB's {what} chunk header is cut short"));
        }
        let len = u32::from_le_bytes([rest[0], rest[1], rest[2], rest[3]]) as usize;
        let ty = u32::from_le_bytes([rest[4], rest[5], rest[6], rest[7]]);
        if len > rest.len() - 8 {
            return Err(format!(
                "the GLB's {what} chunk claims {len} bytes but {} remain",
                rest.len() - 8
            ));
        }
        let data = &rest[8..8 + len];
        rest = &rest[8 + len..];
        Ok(Some((ty, data)))
    };
    const JSON: u32 = 0x4E4F_534A;
    const BIN: u32 = 0x004E_4942;
    let json = match chunk("JSON")? {
        Some((JSON, data)) => data,
        _ => return Err("the GLB does not start with a JSON chunk".into()),
    };
    let bin = match chunk("BIN")? {
        Some((BIN, data)) => Some(data),
        Some(_) => return Err("the GLB's second chunk is not its binary chunk".into()),
        None => None,
    };
    Ok((json, bin))
}

/// Decodes a `data:` URI's payload (base64 only, as glTF requires).
pub fn data_uri(uri: &str) -> Option<Result<Vec<u8>, Failure>> {
    let rest = uri.strip_prefix("data:")?;
    let Some((head, payload)) = rest.split_once(',') else {
        return Some(Err("a data: URI without a comma".into()));
    };
    if !head.ends_with(";base64") {
        return Some(Err("a data: URI that is not base64".into()));
    }
    Some(
        base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .map_err(|e| format!("a data: URI whose base64 is bad ({e})")),
    )
}

/// A relative URI as a path: percent escapes decoded; absolute URIs and parent-less
/// schemes other than files are refused.
pub fn uri_path(uri: &str) -> Result<String, Failure> {
    if uri.contains("://") {
        return Err(format!(
            "{}: only files beside the glTF file (relative URIs) can be read",
            crate::error::clip(uri, 80)
        ));
    }
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok();
            if let Some(v) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8(out).map_err(|_| "a URI that is not UTF-8 once decoded".into())
}

/// The bytes of each buffer of the document, in order.
pub struct Buffers(pub Vec<Vec<u8>>);

impl Buffers {
    /// The bytes of `accessor`'s elements, each `components` values of the accessor's
    /// data type, as `f32` (normalised integers mapped to `[0, 1]` or `[-1, 1]` as glTF
    /// says); `what` names the accessor's use in errors.
    pub fn floats(
        &self,
        accessor: &gltf::Accessor,
        dims: &[Dimensions],
    ) -> Result<(Vec<f32>, usize), Failure> {
        let n = components(accessor.dimensions());
        if !dims.contains(&accessor.dimensions()) {
            return Err(format!(
                "accessor {} is {:?}, expected {}",
                accessor.index(),
                accessor.dimensions(),
                dims.iter()
                    .map(|d| format!("{d:?}"))
                    .collect::<Vec<_>>()
                    .join(" or ")
            ));
        }
        let ty = accessor.data_type();
        let normalized = accessor.normalized();
        if ty != DataType::F32 && !normalized {
            return Err(format!(
                "accessor {} holds {:?} values that are not normalised (floats or normalised integers expected)",
                accessor.index(),
                ty
            ));
        }
        let mut out = Vec::new();
        self.each(accessor, n, |b| {
            out.push(match ty {
                DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                DataType::U8 => b[0] as f32 / 255.0,
                DataType::I8 => (b[0] as i8 as f32 / 127.0).max(-1.0),
                DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
                DataType::I16 => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
                DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
            })
        })?;
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "accessor {} element {} is not a finite number",
                accessor.index(),
                i / n
            ));
        }
        Ok((out, n))
    }

    /// The unsigned integers of a scalar accessor (indices).
    pub fn indices(&self, accessor: &gltf::Accessor) -> Result<Vec<u32>, Failure> {
        if accessor.dimensions() != Dimensions::Scalar {
            return Err(format!(
                "accessor {} (indices) is {:?}, expected Scalar",
                accessor.index(),
                accessor.dimensions()
            ));
        }
        let ty = accessor.data_type();
        let mut out = Vec::new();
        self.each(accessor, 1, |b| {
            out.push(match ty {
                DataType::U8 => b[0] as u32,
                DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as u32,
                DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                // Rejected below, before any element is read.
                _ => 0,
            })
        })
        .and_then(|()| match ty {
            DataType::U8 | DataType::U16 | DataType::U32 => Ok(()),
            _ => Err(format!(
                "accessor {} (indices) holds {ty:?} values (unsigned integers expected)",
                accessor.index()
            )),
        })?;
        Ok(out)
    }

    /// Calls `f` with the bytes of every component of every element, in order; an
    /// accessor with no buffer view reads as zeros (glTF's rule), a sparse one is refused.
    fn each(
        &self,
        accessor: &gltf::Accessor,
        n: usize,
        mut f: impl FnMut(&[u8]),
    ) -> Result<(), Failure> {
        let size = accessor.data_type().size();
        let count = accessor.count();
        let elem = size * n;
        let a = accessor.index();
        if accessor.sparse().is_some() {
            return Err(format!("accessor {a} is sparse (not supported)"));
        }
        let Some(view) = accessor.view() else {
            // All zeros; bounded by what the file could describe sensibly.
            if count > MAX_ZERO_ELEMENTS {
                return Err(format!(
                    "accessor {a} has no data and claims {count} elements"
                ));
            }
            let zero = [0u8; 4];
            for _ in 0..count * n {
                f(&zero[..size]);
            }
            return Ok(());
        };
        let buffer = self
            .0
            .get(view.buffer().index())
            .ok_or_else(|| format!("accessor {a}: buffer {} is missing", view.buffer().index()))?;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(format!(
                "accessor {a}: buffer view {} has a stride of {stride} bytes, less than an element ({elem})",
                view.index()
            ));
        }
        let view_end = view.offset().checked_add(view.length());
        if view_end.is_none_or(|end| end > buffer.len()) {
            return Err(format!(
                "buffer view {} (bytes {}..+{}) runs past the end of buffer {} ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index(),
                buffer.len()
            ));
        }
        if count == 0 {
            return Ok(());
        }
        // The last element must end inside the view.
        let need = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(accessor.offset()))
            .and_then(|x| x.checked_add(elem));
        if need.is_none_or(|need| need > view.length()) {
            return Err(format!(
                "accessor {a}: {count} elements of {elem} bytes every {stride} from offset {} do not fit in buffer view {} ({} bytes)",
                accessor.offset(),
                view.index(),
                view.length()
            ));
        }
        let base = view.offset() + accessor.offset();
        for i in 0..count {
            let start = base + i * stride;
            let e = &buffer[start..start + elem];
            for c in e.chunks_exact(size) {
                f(c);
            }
        }
        Ok(())
    }
}

/// Most elements an accessor without data may claim (it would be all zeros).
const MAX_ZERO_ELEMENTS: usize = 1 << 20;

fn components(d: Dimensions) -> usize {
    match d {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 => 4,
        Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_escapes_decode() {
        assert_eq!(uri_path("my%20mesh.bin").unwrap(), "my mesh.bin");
        assert_eq!(uri_path("a%2").unwrap(), "a%2");
        assert!(uri_path("http://example.com/a.bin").is_err());
    }

    #[test]
    fn data_uris_decode() {
        let d = data_uri("data:application/octet-stream;base64,AAECAw==").unwrap();
        assert_eq!(d.unwrap(), vec![0, 1, 2, 3]);
        assert!(data_uri("data:text/plain,abc").unwrap().is_err());
        assert!(data_uri("mesh.bin").is_none());
    }

    #[test]
    fn glb_headers_are_checked() {
        let mut b = b"glTF".to_vec();
        b.extend(2u32.to_le_bytes());
        b.extend(4u32.to_le_bytes());
        assert!(check_glb_header(&b).unwrap_err().contains("length of 4"));
        b[4] = 1;
        assert!(check_glb_header(&b).unwrap_err().contains("version 1"));
        assert!(check_glb_header(b"{\"asset\":{}}").is_ok());
    }
}
