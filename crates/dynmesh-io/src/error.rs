//! The one error type of this crate, [`IoError`].
//!
//! Every error names the file it is about and, where it applies, the place in it: a
//! line (text formats), a frame or a byte offset (binary formats). Its [`ErrorKind`]
//! lets a caller branch on the kind of failure (for example [`ErrorKind::UnknownFormat`]
//! to try another reader).

use std::fmt;
use std::path::{Path, PathBuf};

use dynmesh::SequenceError;

/// What kind of failure an [`IoError`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The operating system failed to read, write, list or create a file.
    Io,
    /// A text file does not follow its format (bad keyword, missing or bad number).
    Syntax,
    /// A face refers to a vertex that does not exist.
    IndexOutOfRange,
    /// A coordinate is NaN or infinite.
    NonFinite,
    /// The file is shorter than its header says.
    Truncated,
    /// The file is longer than its header says.
    TrailingData,
    /// A header claims sizes that cannot be right (negative, or beyond the limits).
    BadHeader,
    /// Frames disagree: vertex count or face list differs from the first frame, or a
    /// point cache and its mesh have different vertex counts.
    Inconsistent,
    /// A directory holds no frame files.
    NoFrames,
    /// A directory holds frame files of more than one format, or several candidates.
    Ambiguous,
    /// The path is not a format this crate reads or writes (for example `.dmc`, which
    /// the command-line tool handles itself).
    UnknownFormat,
    /// A point cache needs a mesh file for its faces and none was given or found.
    MissingMesh,
    /// A variant of a format this crate does not read (for example binary OFF).
    Unsupported,
    /// The data read do not make a valid [`dynmesh::Sequence`].
    InvalidSequence,
    /// A directory writer would leave stale frame files behind.
    StaleFrames,
    /// A glTF file has no animation clip (or not the one asked for).
    NoAnimation,
    /// A glTF file has no mesh in its scene (or not the one asked for).
    NoMesh,
}

/// Where in a file an error is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Location {
    /// The file as a whole.
    File,
    /// A line of a text file (from 1).
    Line(usize),
    /// A frame of a point cache (from 0).
    Frame(usize),
    /// A byte offset of a binary file (from 0).
    Byte(u64),
}

/// An error of a reader or writer: kind, file, place in the file and message.
#[derive(Debug)]
pub struct IoError {
    kind: ErrorKind,
    path: PathBuf,
    location: Location,
    message: String,
    source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

impl IoError {
    /// A new error about `path` (no place within it yet).
    pub fn new(kind: ErrorKind, path: &Path, message: impl Into<String>) -> Self {
        IoError {
            kind,
            path: path.to_path_buf(),
            location: Location::File,
            message: message.into(),
            source: None,
        }
    }

    /// The same error placed at line `line` (from 1).
    pub fn at_line(mut self, line: usize) -> Self {
        self.location = Location::Line(line);
        self
    }

    /// The same error placed at frame `frame` (from 0).
    pub fn at_frame(mut self, frame: usize) -> Self {
        self.location = Location::Frame(frame);
        self
    }

    /// The same error placed at byte offset `offset`.
    pub fn at_byte(mut self, offset: u64) -> Self {
        self.location = Location::Byte(offset);
        self
    }

    /// An operating-system error while doing `what` (e.g. "cannot read") to `path`.
    pub fn io(path: &Path, what: &str, err: std::io::Error) -> Self {
        IoError {
            kind: ErrorKind::Io,
            path: path.to_path_buf(),
            location: Location::File,
            message: format!("{what}: {err}"),
            source: Some(Box::new(err)),
        }
    }

    /// A [`SequenceError`] of the sequence built from `path`.
    pub fn sequence(path: &Path, err: SequenceError) -> Self {
        let kind = match err {
            SequenceError::IndexOutOfRange { .. } => ErrorKind::IndexOutOfRange,
            SequenceError::NonFinite { .. } => ErrorKind::NonFinite,
            SequenceError::FrameVertexCount { .. } => ErrorKind::Inconsistent,
            _ => ErrorKind::InvalidSequence,
        };
        IoError {
            kind,
            path: path.to_path_buf(),
            location: Location::File,
            message: err.to_string(),
            source: Some(Box::new(err)),
        }
    }

    /// The kind of failure.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The file (or directory) the error is about.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where in the file.
    pub fn location(&self) -> Location {
        self.location
    }

    /// The message, without file name and place.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        match self.location {
            Location::File => {}
            Location::Line(l) => write!(f, ":{l}")?,
            Location::Frame(fr) => write!(f, ": frame {fr}")?,
            Location::Byte(b) => write!(f, ": byte {b}")?,
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for IoError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_ref()
            .map(|e| e.as_ref() as &(dyn std::error::Error + 'static))
    }
}

/// Reads a whole file, mapping the failure.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|e| IoError::io(path, "cannot read", e))
}

/// Writes a whole file, mapping the failure.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    std::fs::write(path, bytes).map_err(|e| IoError::io(path, "cannot write", e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_file_and_place() {
        let p = Path::new("horse/0003.obj");
        let e = IoError::new(
            ErrorKind::IndexOutOfRange,
            p,
            "face index 9000 out of range (8431 vertices)",
        )
        .at_line(17);
        assert_eq!(
            e.to_string(),
            "horse/0003.obj:17: face index 9000 out of range (8431 vertices)"
        );
        let e = IoError::new(ErrorKind::Truncated, Path::new("a.pc2"), "x").at_byte(32);
        assert_eq!(e.to_string(), "a.pc2: byte 32: x");
        let e = IoError::new(ErrorKind::Truncated, Path::new("a.mdd"), "x").at_frame(3);
        assert_eq!(e.to_string(), "a.mdd: frame 3: x");
        assert_eq!(e.kind(), ErrorKind::Truncated);
    }

    #[test]
    fn sequence_errors_keep_the_file_name() {
        let e = IoError::sequence(Path::new("m.obj"), SequenceError::NoVertices);
        assert_eq!(e.to_string(), "m.obj: the sequence has no vertices");
        assert!(std::error::Error::source(&e).is_some());
    }
}
