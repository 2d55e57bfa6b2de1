//! The logger's settings: the chunks' compression and size (the module doc
//! of [`super`] gives the default and why).

use mcap::Compression;
use std::fmt;
use std::str::FromStr;

/// How the chunks of a log are compressed (module doc for the default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogCompression {
    /// zstd: the smallest files.
    #[default]
    Zstd,
    /// lz4: larger files than zstd, cheaper to write and read.
    Lz4,
    /// Uncompressed chunks.
    None,
}

impl LogCompression {
    /// The names accepted by [`FromStr`] (`--log-compression`), in the
    /// order of the variants.
    pub const NAMES: [&'static str; 3] = ["zstd", "lz4", "none"];

    /// The name of the compression (`"zstd"`, `"lz4"`, `"none"`).
    pub fn name(self) -> &'static str {
        match self {
            LogCompression::Zstd => "zstd",
            LogCompression::Lz4 => "lz4",
            LogCompression::None => "none",
        }
    }

    pub(super) fn mcap(self) -> Option<Compression> {
        match self {
            LogCompression::Zstd => Some(Compression::Zstd),
            LogCompression::Lz4 => Some(Compression::Lz4),
            LogCompression::None => None,
        }
    }
}

impl fmt::Display for LogCompression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A compression name that is not one of [`LogCompression::NAMES`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownCompression(pub String);

impl fmt::Display for UnknownCompression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown log compression `{}`: expected one of zstd, lz4, none",
            self.0
        )
    }
}

impl std::error::Error for UnknownCompression {}

impl FromStr for LogCompression {
    type Err = UnknownCompression;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "zstd" => Ok(LogCompression::Zstd),
            "lz4" => Ok(LogCompression::Lz4),
            "none" => Ok(LogCompression::None),
            other => Err(UnknownCompression(other.to_owned())),
        }
    }
}

/// Writer settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogOptions {
    /// Uncompressed bytes after which a chunk is closed (default
    /// [`DEFAULT_CHUNK_SIZE`]).
    pub chunk_size_bytes: u64,
    /// The chunks' compression (default [`LogCompression::Zstd`]).
    pub compression: LogCompression,
}

/// The default chunk size (module doc): 1 MiB of uncompressed records.
pub const DEFAULT_CHUNK_SIZE: u64 = 1 << 20;

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            chunk_size_bytes: DEFAULT_CHUNK_SIZE,
            compression: LogCompression::default(),
        }
    }
}
