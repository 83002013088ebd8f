//! Readers and writers of animated-mesh files.
#![forbid(unsafe_code)]
