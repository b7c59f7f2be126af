//! Diagnostics for TOML files: a [`SourceFile`] keeps the text so that any error, from the TOML
//! parser, from serde or from our own validation, can be reported as `file:line: key: message`.

use std::fmt;
use std::path::{Path, PathBuf};

/// Any problem with a shoal TOML file, located as precisely as we can.
#[derive(Debug, thiserror::Error)]
pub enum SchemaError {
    /// The file could not be read at all.
    #[error("{}: cannot read the file: {source}", file.display())]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file was read but something in it is wrong.
    #[error("{}", Located { file, line: *line, key, message })]
    Invalid {
        file: PathBuf,
        /// 1-based line, when known.
        line: Option<usize>,
        /// Dotted key path (`pattern.lasers[2].direction`), when known.
        key: String,
        /// What is wrong and what to change.
        message: String,
    },
}

struct Located<'a> {
    file: &'a Path,
    line: Option<usize>,
    key: &'a str,
    message: &'a str,
}

impl fmt::Display for Located<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

/// The text of a TOML file and its name, for locating keys in errors.
#[derive(Debug, Clone)]
pub struct SourceFile {
    pub path: PathBuf,
    pub text: String,
}

impl SourceFile {
    /// Read a file from disk.
    pub fn read(path: &Path) -> Result<Self, SchemaError> {
        let text = std::fs::read_to_string(path).map_err(|source| SchemaError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            text,
        })
    }

    /// A file held in memory (tests, worlds built in code).
    pub fn from_text(path: impl Into<PathBuf>, text: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            text: text.into(),
        }
    }

    /// 1-based line of a byte offset.
    #[must_use]
    pub fn line_of(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        self.text.as_bytes()[..end].split(|&b| b == b'\n').count()
    }

    /// The 1-based line where the value at a key path starts, if the path exists. Path elements
    /// are table keys, or array indices written as decimal numbers (`["pattern", "lasers", "2"]`).
    #[must_use]
    pub fn line_of_key(&self, path: &[&str]) -> Option<usize> {
        let table = toml::de::DeTable::parse(&self.text).ok()?;
        let span = table.span();
        let root = toml::Spanned::new(span, toml::de::DeValue::Table(table.into_inner()));
        let mut node = &root;
        for part in path {
            let next = match part.parse::<usize>() {
                Ok(index) if node.get_ref().is_array() => node.get_ref().get(index),
                _ => node.get_ref().get(*part),
            };
            node = next?;
        }
        Some(self.line_of(node.span().start))
    }

    /// An error at a key path (dotted for display), with its line looked up.
    #[must_use]
    pub fn error_at(&self, path: &[&str], message: impl Into<String>) -> SchemaError {
        // Walk up the path until something exists, so a missing key points at its parent table.
        let mut line = None;
        for n in (0..=path.len()).rev() {
            if let Some(l) = self.line_of_key(&path[..n]) {
                line = Some(l);
                break;
            }
        }
        SchemaError::Invalid {
            file: self.path.clone(),
            line,
            key: dotted(path),
            message: message.into(),
        }
    }

    /// Deserialize the whole file with serde, turning the TOML parser's and serde's errors into a
    /// located [`SchemaError`].
    pub fn parse<T: serde::de::DeserializeOwned>(&self) -> Result<T, SchemaError> {
        toml::from_str(&self.text).map_err(|err| self.from_toml_error(&err))
    }

    /// Convert a `toml` error (syntax, wrong type, unknown key, missing key) into a located error.
    #[must_use]
    pub fn from_toml_error(&self, err: &toml::de::Error) -> SchemaError {
        let line = err.span().map(|span| self.line_of(span.start));
        let message = err.message().trim().replace('\n', " ");
        let key = unknown_or_missing_key(&message).unwrap_or_default();
        SchemaError::Invalid {
            file: self.path.clone(),
            line,
            key,
            message: hint(&message),
        }
    }
}

/// Render a key path as `a.b[2].c`.
#[must_use]
pub fn dotted(path: &[&str]) -> String {
    let mut out = String::new();
    for part in path {
        if part.parse::<usize>().is_ok() {
            out.push('[');
            out.push_str(part);
            out.push(']');
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(part);
        }
    }
    out
}

/// serde's messages name the key in backticks: "unknown field `foo`, expected ...".
fn unknown_or_missing_key(message: &str) -> Option<String> {
    let start = message.find('`')? + 1;
    let len = message[start..].find('`')?;
    Some(message[start..start + len].to_string())
}

/// Add a short fix to serde's most common messages.
fn hint(message: &str) -> String {
    if message.starts_with("unknown field") {
        format!("{message}; remove it or fix its spelling")
    } else if message.starts_with("missing field") {
        format!("{message}; add it")
    } else if message.starts_with("invalid type") {
        format!("{message}; change the value's type")
    } else {
        message.to_string()
    }
}

/// Check that a number is finite, else a located error.
pub fn finite(src: &SourceFile, path: &[&str], value: f64) -> Result<f64, SchemaError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(src.error_at(
            path,
            format!("{value} is not a finite number; give a real value"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_lines_are_found() {
        let src = SourceFile::from_text(
            "t.toml",
            "[camera]\nwidth = 3\n\n[pattern]\n[[pattern.lasers]]\norigin = [0.0, 0.0, 0.0]\n\
             [[pattern.lasers]]\norigin = [1.0, 0.0, 0.0]\n",
        );
        assert_eq!(src.line_of_key(&["camera", "width"]), Some(2));
        assert_eq!(
            src.line_of_key(&["pattern", "lasers", "1", "origin"]),
            Some(8)
        );
        assert_eq!(src.line_of_key(&["pattern", "nope"]), None);
        let err = src.error_at(&["pattern", "lasers", "1", "direction"], "missing");
        assert_eq!(
            err.to_string(),
            "t.toml:7: `pattern.lasers[1].direction`: missing"
        );
    }

    #[test]
    fn serde_errors_are_located() {
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct T {
            a: f64,
        }
        let t: T = SourceFile::from_text("x.toml", "a = 1.5\n")
            .parse()
            .unwrap();
        assert!((t.a - 1.5).abs() < 1e-15);
        let src = SourceFile::from_text("x.toml", "a = 1.0\nb = 2\n");
        let err = src.parse::<T>().unwrap_err().to_string();
        assert!(err.starts_with("x.toml:2: `b`: unknown field `b`"), "{err}");
        let src = SourceFile::from_text("x.toml", "a = \"s\"\n");
        let err = src.parse::<T>().unwrap_err().to_string();
        assert!(err.starts_with("x.toml:1:"), "{err}");
    }
}
