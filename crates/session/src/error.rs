//! Typed errors of the session crate. Every variant names the file it is
//! about, and where a line or field is known, that too.

use std::path::PathBuf;

/// Anything that can go wrong reading or writing sessions and rig files.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An operating-system error on a named file. The OS error is part of
    /// the message and on purpose not returned as `source()` too: with
    /// both, a printed chain (`{:#}`) repeated it.
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },

    /// A TOML file (rig description or `session.toml`) that does not parse
    /// or does not fit its schema.
    #[error("{path}:{line}:{column}: {key_note}{message}", key_note = key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default())]
    Toml {
        path: PathBuf,
        line: usize,
        column: usize,
        key: Option<String>,
        message: String,
    },

    /// A Parquet table that cannot be read or written, or whose columns are
    /// not what the session format says.
    #[error("{path}: {message}")]
    Table { path: PathBuf, message: String },

    /// The append-only journal is damaged in a way recovery cannot skip
    /// (a foreign or truncated header).
    #[error("{path}: {message}")]
    Journal { path: PathBuf, message: String },

    /// A row of an imported file that cannot be used.
    #[error("{path}:{line}: {message}")]
    BadRow {
        path: PathBuf,
        line: usize,
        message: String,
    },

    /// A row of a spreadsheet (`.xlsx`, `.xls`, `.ods`) that cannot be
    /// used; rows are numbered as the spreadsheet program shows them.
    #[error("{path}: sheet `{sheet}`, row {row}: {message}")]
    BadSheetRow {
        path: PathBuf,
        sheet: String,
        row: usize,
        message: String,
    },

    /// An input file or an option that is wrong as a whole.
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },

    /// A session directory in a state that does not allow the operation.
    #[error("{path}: {message}")]
    State { path: PathBuf, message: String },
}

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            error,
        }
    }

    pub(crate) fn table(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        Error::Table {
            path: path.into(),
            message: message.to_string(),
        }
    }

    pub(crate) fn invalid(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        Error::Invalid {
            path: path.into(),
            message: message.to_string(),
        }
    }

    pub(crate) fn state(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        Error::State {
            path: path.into(),
            message: message.to_string(),
        }
    }

    /// Turns a `toml` error into one that names the file, the line and
    /// column (1-based) and, where it can be read off the source, the key.
    pub(crate) fn from_toml(
        path: impl Into<PathBuf>,
        source_text: &str,
        err: &toml::de::Error,
    ) -> Self {
        let (line, column, key) = match err.span() {
            Some(span) => {
                let (line, column) = line_column(source_text, span.start);
                (line, column, key_at(source_text, span))
            }
            None => (0, 0, None),
        };
        Error::Toml {
            path: path.into(),
            line,
            column,
            key,
            message: err.message().trim().to_string(),
        }
    }
}

/// 1-based line and column of a byte offset.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..floor_char_boundary(text, offset)];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

fn floor_char_boundary(text: &str, mut offset: usize) -> usize {
    while offset > 0 && !text.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

/// The key an error span points at: the span itself when it covers a bare
/// key, else the left-hand side of the `key = value` line it sits on.
fn key_at(text: &str, span: std::ops::Range<usize>) -> Option<String> {
    let start = floor_char_boundary(text, span.start.min(text.len()));
    let end = floor_char_boundary(text, span.end.min(text.len())).max(start);
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let line = &text[line_start..line_end];
    let spanned = text[start..end].trim();
    if let Some((lhs, _)) = line.split_once('=') {
        let lhs = lhs.trim();
        if !lhs.is_empty() && !lhs.starts_with('[') {
            return Some(lhs.trim_matches('"').to_string());
        }
    }
    let bare = spanned.trim_matches(|c| c == '[' || c == ']' || c == '"');
    (!bare.is_empty() && bare.len() < 80).then(|| bare.to_string())
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_are_one_based() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 6), (2, 1));
        assert_eq!(line_column(text, 9), (2, 3));
        assert_eq!(line_column(text, 1000).0, 3);
    }
}
