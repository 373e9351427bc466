//! Errors that point at the file, the key path and, where known, line:column.

use std::fmt;

/// A mistake in a robot file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelError {
    /// The file as the user named it.
    pub file: String,
    /// 1-based line, where the parser knows it.
    pub line: Option<usize>,
    /// 1-based column, where the parser knows it.
    pub column: Option<usize>,
    /// Key path, e.g. `joints[2].sigma`; empty for the whole file.
    pub key: String,
    /// What is wrong.
    pub message: String,
    /// Further mistakes found in the same pass, in file order: validation
    /// reports all it finds, not only the first.
    pub more: Box<[ModelError]>,
}

impl ModelError {
    /// A mistake in `file` at the key path `key` (empty: the whole file).
    pub fn new(file: &str, key: impl Into<String>, message: impl Into<String>) -> Self {
        ModelError {
            file: file.to_string(),
            line: None,
            column: None,
            key: key.into(),
            message: message.into(),
            more: Box::default(),
        }
    }

    /// The mistakes of one pass as one error (the first in file order
    /// carries the others), or `None` when there are none.
    /// Past [`MAX_MISTAKES`](crate::limits::MAX_MISTAKES), the rest are
    /// counted in a last mistake of their own.
    pub(crate) fn collected(mut all: Vec<ModelError>) -> Option<ModelError> {
        all.sort_by_key(|e| (e.line.unwrap_or(usize::MAX), e.column.unwrap_or(0)));
        let max = crate::limits::MAX_MISTAKES;
        if all.len() > max {
            let file = all[0].file.clone();
            let rest = all.len() - max;
            all.truncate(max);
            all.push(ModelError::new(
                &file,
                "",
                format!("{rest} more mistakes of the same pass not listed (the first {max} are)"),
            ));
        }
        let mut all = all.into_iter();
        let mut first = all.next()?;
        first.more = all.collect();
        Some(first)
    }

    /// This mistake and the further ones, each on its own.
    pub fn all(&self) -> impl Iterator<Item = &ModelError> {
        std::iter::once(self).chain(self.more.iter())
    }

    /// The same, at 1-based `(line, column)` when known.
    pub fn at(mut self, pos: Option<(usize, usize)>) -> Self {
        if let Some((l, c)) = pos {
            self.line = Some(l);
            self.column = Some(c);
        }
        self
    }
}

impl fmt::Display for ModelError {
    /// One line per mistake: `file:line:column: `key`: message`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.fmt_one(f)?;
        for e in &self.more {
            writeln!(f)?;
            e.fmt_one(f)?;
        }
        Ok(())
    }
}

impl ModelError {
    fn fmt_one(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        if self.key.is_empty() {
            write!(f, ": {}", self.message)
        } else {
            write!(f, ": `{}`: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for ModelError {}
