//! Scene loading errors: each names the file, the place in it and the field.

use std::fmt;

/// A 1-based line and column in a scene file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineCol {
    /// Line, from 1.
    pub line: usize,
    /// Column (in characters), from 1.
    pub col: usize,
}

impl LineCol {
    /// The line and column of byte offset `offset` in `src`.
    pub fn at(src: &str, offset: usize) -> Self {
        let offset = offset.min(src.len());
        let before = src.get(..offset).unwrap_or(src);
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let col = before[line_start..].chars().count() + 1;
        Self { line, col }
    }
}

/// `file:line:col` or just `file` when the position is unknown.
struct Where<'a>(&'a str, Option<LineCol>);

impl fmt::Display for Where<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.1 {
            Some(lc) => write!(f, "{}:{}:{}", self.0, lc.line, lc.col),
            None => write!(f, "{}", self.0),
        }
    }
}

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// `Scene::builtin` was given a name it does not know.
    #[error("unknown builtin scene `{name}` (available: {available})")]
    UnknownBuiltin {
        /// The name asked for.
        name: String,
        /// The builtin names, comma-separated.
        available: String,
    },
    /// The file could not be read.
    #[error("{path}: cannot read scene file: {source}")]
    Io {
        /// The path as given.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The TOML is malformed or does not fit the schema (syntax error, unknown field, wrong
    /// type, missing field).
    #[error("{}: {message}", Where(origin, *location))]
    Toml {
        /// File name (or other origin label).
        origin: String,
        /// Where the parser stopped, when known.
        location: Option<LineCol>,
        /// The parser's message (names the field for unknown or missing fields).
        message: String,
    },
    /// The TOML parsed but a value is inconsistent.
    #[error("{}: {place}: field `{field}`: {reason}", Where(origin, *location))]
    Invalid {
        /// File name (or other origin label).
        origin: String,
        /// Start of the table holding the bad value, when known.
        location: Option<LineCol>,
        /// Which table, e.g. `shapes[3] "sofa"`.
        place: String,
        /// Which field, e.g. `z_min_m`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
}

impl SceneError {
    /// The field an [`SceneError::Invalid`] error names.
    pub fn field(&self) -> Option<&str> {
        match self {
            SceneError::Invalid { field, .. } => Some(field),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_from_one() {
        let src = "a = 1\nbb = 2\n";
        assert_eq!(LineCol::at(src, 0), LineCol { line: 1, col: 1 });
        assert_eq!(LineCol::at(src, 6), LineCol { line: 2, col: 1 });
        assert_eq!(LineCol::at(src, 8), LineCol { line: 2, col: 3 });
        assert_eq!(LineCol::at(src, 999), LineCol { line: 3, col: 1 });
    }
}
