//! The validator shared by device and scenario files: every check names the file, the
//! field (its dotted path as written), the value and the allowed range, in file units.

use std::fmt;
use std::path::Path;

use crate::error::FileError;
use crate::input::{Num, TOML_LIMIT, read_text, shorten_lines};

/// Longest line of a parser's message quoted in an error (characters).
pub(crate) const MESSAGE_LINE: usize = 160;

/// An allowed interval of a number, printed in file units (`[0, 1e5] N`, `(0, 10]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Range {
    pub(crate) min: f64,
    pub(crate) max: f64,
    /// Whether `min` itself is excluded.
    pub(crate) min_open: bool,
    /// Unit printed after the interval (empty: none).
    pub(crate) unit: &'static str,
}

impl Range {
    /// The same interval, printed with `unit`.
    pub(crate) const fn with_unit(self, unit: &'static str) -> Self {
        Self { unit, ..self }
    }

    /// Whether `v` is finite and inside.
    pub(crate) fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && v <= self.max
            && if self.min_open {
                v > self.min
            } else {
                v >= self.min
            }
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.min_open { '(' } else { '[' };
        write!(f, "{open}{}, {}]", Num(self.min), Num(self.max))?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// `[min, max]`, without unit.
pub(crate) const fn closed(min: f64, max: f64) -> Range {
    Range {
        min,
        max,
        min_open: false,
        unit: "",
    }
}

/// `(0, max]`, without unit.
pub(crate) const fn positive(max: f64) -> Range {
    Range {
        min: 0.0,
        max,
        min_open: true,
        unit: "",
    }
}

/// Reads the text of the file at `path` (a regular file of at most [`TOML_LIMIT`] bytes);
/// `what` names it in the error ("a device file").
pub(crate) fn read(path: &Path, what: &'static str) -> Result<String, FileError> {
    read_text(path, TOML_LIMIT, what).map_err(|reason| FileError::Read {
        path: path.to_path_buf(),
        reason,
    })
}

/// Checks the values read from one file; every error names `path`.
pub(crate) struct Validator<'a> {
    pub(crate) path: &'a Path,
}

impl Validator<'_> {
    /// A TOML parser's error (malformed text, unknown or missing key, wrong type), each
    /// line of its message cut to [`MESSAGE_LINE`] characters.
    pub(crate) fn syntax(&self, e: toml::de::Error) -> FileError {
        FileError::Syntax {
            path: self.path.to_path_buf(),
            message: shorten_lines(e.to_string().trim_end(), MESSAGE_LINE),
        }
    }

    /// `field` = `value` is not allowed; `allowed` says what is.
    pub(crate) fn range(
        &self,
        field: &str,
        value: impl fmt::Display,
        allowed: impl fmt::Display,
    ) -> FileError {
        FileError::Range {
            path: self.path.to_path_buf(),
            field: field.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }

    /// The values are each in range but do not fit together.
    pub(crate) fn geometry(&self, message: impl fmt::Display) -> FileError {
        FileError::Geometry {
            path: self.path.to_path_buf(),
            message: message.to_string(),
        }
    }

    /// `v` if it is finite and in `r`.
    pub(crate) fn num(&self, field: &str, v: f64, r: Range) -> Result<f64, FileError> {
        if r.contains(v) {
            Ok(v)
        } else {
            Err(self.range(field, Num(v), r))
        }
    }

    /// An optional number: `default` when absent, else [`Validator::num`].
    pub(crate) fn opt(
        &self,
        field: &str,
        v: Option<f64>,
        default: f64,
        r: Range,
    ) -> Result<f64, FileError> {
        v.map_or(Ok(default), |v| self.num(field, v, r))
    }

    /// `v` if it is in `[min, max]`.
    pub(crate) fn int(&self, field: &str, v: i64, min: i64, max: i64) -> Result<i64, FileError> {
        if (min..=max).contains(&v) {
            Ok(v)
        } else {
            Err(self.range(field, v, format!("[{min}, {max}]")))
        }
    }

    /// Exactly `N` numbers (a longer or shorter array is an error, never truncated).
    pub(crate) fn array<const N: usize>(
        &self,
        field: &str,
        v: &[f64],
    ) -> Result<[f64; N], FileError> {
        <[f64; N]>::try_from(v).map_err(|_| {
            let shown: Vec<String> = v.iter().take(4).map(|x| Num(*x).to_string()).collect();
            let more = if v.len() > 4 { ", …" } else { "" };
            self.range(
                field,
                format!("[{}{more}] ({} numbers)", shown.join(", "), v.len()),
                format!("exactly {N} numbers"),
            )
        })
    }

    /// `[lo, hi]` with both ends in `r` and `lo < hi`.
    pub(crate) fn interval(&self, field: &str, v: &[f64], r: Range) -> Result<[f64; 2], FileError> {
        let v: [f64; 2] = self.array(field, v)?;
        self.num(&format!("{field}[0]"), v[0], r)?;
        self.num(&format!("{field}[1]"), v[1], r)?;
        if v[0] >= v[1] {
            return Err(self.range(
                field,
                format!("[{}, {}]", Num(v[0]), Num(v[1])),
                "[lo, hi] with lo < hi",
            ));
        }
        Ok(v)
    }
}
