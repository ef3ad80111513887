//! The library's error type. Every variant names where the problem is: the file and
//! line:column for syntax, the entity (or material, light, section) and field for invalid
//! values, the path for I/O. Errors are printed once, in `main`.

use std::path::PathBuf;

/// Result alias used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong between a scene file and an image file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The RON text could not be parsed into the scene format.
    #[error("{}:{line}:{col}: {msg}", path.display())]
    Syntax {
        /// Scene file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What the parser expected or found.
        msg: String,
    },
    /// The file parsed, but a value is not acceptable.
    #[error("{}: {context}: {field}: {msg}", path.display())]
    Invalid {
        /// Scene file.
        path: PathBuf,
        /// Which item: `entity "ball"`, `material "glass"`, `render`, `camera`, `light 2`.
        context: String,
        /// The offending field, dotted (`shape.radius`).
        field: String,
        /// What is wrong with it.
        msg: String,
    },
    /// A glTF file is malformed or uses what Kinescope cannot render.
    #[error("{}: {context}: {msg}", path.display())]
    Gltf {
        /// The glTF file.
        path: PathBuf,
        /// Which part: `node "Wheel"`, `accessor 12`, `animation "Run"`, `file`.
        context: String,
        /// What is wrong.
        msg: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error (part of the message, so not also a `source`).
        err: std::io::Error,
    },
    /// Encoding or decoding an image failed.
    #[error("{}: {msg}", path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// A command-line value is not acceptable.
    #[error("{0}")]
    Usage(String),
    /// A user system failed.
    #[error("{}: system {system:?} at frame {frame}: {msg}", path.display())]
    System {
        /// The scene.
        path: PathBuf,
        /// The system's name.
        system: String,
        /// The frame.
        frame: u32,
        /// What it said.
        msg: String,
    },
    /// The worker thread pool could not be created.
    #[error("cannot create the thread pool: {0}")]
    ThreadPool(String),
    /// Files could not be watched (notify).
    #[error("cannot watch files: {0}")]
    Watch(String),
    /// The live view's server could not start.
    #[error("cannot serve the live view on {addr}: {msg}")]
    Serve {
        /// The address asked for.
        addr: String,
        /// Why not.
        msg: String,
    },
    /// Serialising a report (JSON) failed.
    #[error("cannot write the report: {0}")]
    Report(String),
    /// A bug: a panic caught where work must go on (the watcher's render thread).
    #[error("internal error: {0}")]
    Internal(String),
    /// The render was cancelled (a newer scene arrived, or Ctrl-C).
    #[error("render cancelled")]
    Cancelled,
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, err: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            err,
        }
    }
}

/// The most characters of user text (a name, a token, a value) a message repeats.
pub const MAX_ECHO: usize = 48;

/// `s`, cut to its first `max` characters (and an ellipsis) if longer.
pub fn clip(s: &str, max: usize) -> String {
    match s.char_indices().nth(max) {
        None => s.to_string(),
        Some((end, _)) => format!("{}…", &s[..end]),
    }
}

/// `s` quoted for a message, cut to [`MAX_ECHO`] characters: `"ball"`, or
/// `"aaaa…"… (100000000 bytes)` for a long one.
pub fn quoted(s: &str) -> String {
    match s.char_indices().nth(MAX_ECHO) {
        None => format!("{s:?}"),
        Some((end, _)) => format!("{:?}… ({} bytes)", &s[..end], s.len()),
    }
}

/// A parser's message with each `` `quoted` `` token cut to [`MAX_ECHO`] characters (a
/// parser repeats the token it choked on, which may be a whole line of the file).
pub fn clip_tokens(msg: &str) -> String {
    msg.split('`')
        .enumerate()
        .map(|(i, part)| {
            if i % 2 == 1 {
                clip(part, MAX_ECHO)
            } else {
                part.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("`")
}
