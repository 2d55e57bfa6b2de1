//! Configuration errors: one `Copy` type that names the offending field.
//!
//! Constructors validate plain-data configs once and return
//! `Result<_, ConfigError>`; the per-sample path never returns errors. The
//! helper checks below are what every config's `validate` is built from, so
//! the same kind of fault gives the same message everywhere.

use crate::num::Real;
use core::fmt;

/// What is wrong with a configuration field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// NaN or infinite.
    NotFinite,
    /// Must be > 0.
    NotPositive,
    /// Must be >= 0.
    Negative,
    /// Outside the documented range (the message of the field's doc says which).
    OutOfRange,
    /// A lower bound exceeds its upper bound (or an ordered pair is reversed).
    BoundsReversed,
    /// A sequence (thresholds, breakpoints) is not non-decreasing.
    NotSorted,
    /// The parameters give a map that cannot be inverted.
    NotInvertible,
}

impl ErrorKind {
    /// A short human-readable description.
    pub const fn describe(self) -> &'static str {
        match self {
            ErrorKind::NotFinite => "must be finite (not NaN or infinite)",
            ErrorKind::NotPositive => "must be greater than zero",
            ErrorKind::Negative => "must not be negative",
            ErrorKind::OutOfRange => "is outside its allowed range",
            ErrorKind::BoundsReversed => "lower bound exceeds upper bound",
            ErrorKind::NotSorted => "must be non-decreasing",
            ErrorKind::NotInvertible => "gives a map that is not invertible",
        }
    }
}

/// Most levels of nested config sections an error can record.
pub const MAX_SECTIONS: usize = 4;

/// A rejected configuration: which field and what is wrong with it.
///
/// `field` is the field as it appears in the config struct (for example
/// `"b"`, `"bounds_max"` or `"flow.b"`). A config that nests other configs
/// wraps their errors with [`ConfigError::in_section`], so that the full
/// path reads `motion.rls.lambda`; [`fmt::Display`] prints that path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigError {
    /// The offending field, inside the innermost section.
    pub field: &'static str,
    /// What is wrong with it.
    pub kind: ErrorKind,
    /// Innermost first; `None` past `depth` (all-zero, so an error is
    /// cheap to build in place).
    sections: [Option<&'static str>; MAX_SECTIONS],
    depth: u8,
}

impl ConfigError {
    /// Builds an error for `field` (no enclosing section). Never inlined:
    /// it only runs on a refused config, and each refusal would otherwise
    /// build the whole error in place.
    #[inline(never)]
    pub const fn new(field: &'static str, kind: ErrorKind) -> Self {
        Self {
            field,
            kind,
            sections: [None; MAX_SECTIONS],
            depth: 0,
        }
    }

    /// Records that the field sits inside config section `section` (called
    /// from the inside out). Beyond [`MAX_SECTIONS`] levels the outermost
    /// ones are dropped. Never inlined: it only runs on a refused config,
    /// and each `?` of a nested validation would otherwise carry a copy.
    #[inline(never)]
    pub fn in_section(mut self, section: &'static str) -> Self {
        let d = self.depth as usize;
        if d < MAX_SECTIONS {
            if let Some(slot) = self.sections.get_mut(d) {
                *slot = Some(section);
            }
            self.depth += 1;
        }
        self
    }

    /// The enclosing sections, outermost first.
    pub fn sections(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.sections
            .get(..self.depth as usize)
            .unwrap_or(&[])
            .iter()
            .rev()
            .flatten()
            .copied()
    }

    /// True if the dotted path (sections and field) equals `path`.
    pub fn is_at(&self, path: &str) -> bool {
        let mut rest = path;
        for s in self.sections() {
            match rest.strip_prefix(s).and_then(|r| r.strip_prefix('.')) {
                Some(r) => rest = r,
                None => return false,
            }
        }
        rest == self.field
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("invalid `")?;
        for s in self.sections() {
            write!(f, "{s}.")?;
        }
        write!(f, "{}`: {}", self.field, self.kind.describe())
    }
}

/// Wraps the errors of a nested config's validation in `section`.
pub trait InSection<T> {
    /// Adds `section` to the path of the error, if any.
    fn in_section(self, section: &'static str) -> Result<T, ConfigError>;
}

impl<T> InSection<T> for Result<T, ConfigError> {
    fn in_section(self, section: &'static str) -> Result<T, ConfigError> {
        self.map_err(|e| e.in_section(section))
    }
}

impl core::error::Error for ConfigError {}

/// Checks that `x` is finite.
#[inline(never)]
pub fn finite<T: Real>(field: &'static str, x: T) -> Result<T, ConfigError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ConfigError::new(field, ErrorKind::NotFinite))
    }
}

/// Checks that `x` is finite and > 0.
#[inline(never)]
pub fn positive<T: Real>(field: &'static str, x: T) -> Result<T, ConfigError> {
    finite(field, x)?;
    if x > T::zero() {
        Ok(x)
    } else {
        Err(ConfigError::new(field, ErrorKind::NotPositive))
    }
}

/// Checks that `x` is finite and >= 0.
#[inline(never)]
pub fn non_negative<T: Real>(field: &'static str, x: T) -> Result<T, ConfigError> {
    finite(field, x)?;
    if x >= T::zero() {
        Ok(x)
    } else {
        Err(ConfigError::new(field, ErrorKind::Negative))
    }
}

/// Checks that `x` is finite and inside the open interval `(lo, hi)`.
#[inline(never)]
pub fn in_open<T: Real>(field: &'static str, x: T, lo: T, hi: T) -> Result<T, ConfigError> {
    finite(field, x)?;
    if x > lo && x < hi {
        Ok(x)
    } else {
        Err(ConfigError::new(field, ErrorKind::OutOfRange))
    }
}

/// Checks that `x` is finite and inside the closed interval `[lo, hi]`.
#[inline(never)]
pub fn in_closed<T: Real>(field: &'static str, x: T, lo: T, hi: T) -> Result<T, ConfigError> {
    finite(field, x)?;
    if x >= lo && x <= hi {
        Ok(x)
    } else {
        Err(ConfigError::new(field, ErrorKind::OutOfRange))
    }
}

/// Checks that both bounds are finite and `lo <= hi`; the error names
/// `field_lo`/`field_hi` for a non-finite bound and `field_lo` if reversed.
#[inline(never)]
pub fn bounds<T: Real>(
    field_lo: &'static str,
    lo: T,
    field_hi: &'static str,
    hi: T,
) -> Result<(T, T), ConfigError> {
    finite(field_lo, lo)?;
    finite(field_hi, hi)?;
    if lo <= hi {
        Ok((lo, hi))
    } else {
        Err(ConfigError::new(field_lo, ErrorKind::BoundsReversed))
    }
}

/// The first failure of a run of field checks ([`check_fields!`]). Each
/// check is one never-inlined call that records its error unless an earlier
/// check of the run failed, so a validation costs one call per field and one
/// test of the outcome per run, instead of a test, a branch and an error
/// moved out at every field; the first failure in the order written is the
/// one returned, as with `?` after each check.
pub(crate) struct Checks(Result<(), ConfigError>);

/// [`Checks`] methods for the checks of the same names (the value, then
/// the check's other arguments).
macro_rules! value_checks {
    ($($(#[$doc:meta])* $name:ident($($arg:ident),*);)+) => {
        $(
            $(#[$doc])*
            #[inline(never)]
            pub(crate) fn $name<T: Real>(&mut self, field: &'static str, x: T $(, $arg: T)*) {
                if self.0.is_ok() {
                    self.0 = $name(field, x $(, $arg)*).map(drop);
                }
            }
        )+
    };
}

impl Checks {
    /// No check failed yet.
    pub(crate) const fn new() -> Self {
        Self(Ok(()))
    }

    /// The first failure, if any.
    pub(crate) fn done(self) -> Result<(), ConfigError> {
        self.0
    }

    value_checks! {
        /// [`finite`], recorded.
        finite();
        /// [`positive`], recorded.
        positive();
        /// [`non_negative`], recorded.
        non_negative();
        /// [`in_open`], recorded.
        in_open(lo, hi);
        /// [`in_closed`], recorded.
        in_closed(lo, hi);
    }

    /// [`bounds`], recorded.
    #[inline(never)]
    pub(crate) fn bounds<T: Real>(
        &mut self,
        field_lo: &'static str,
        lo: T,
        field_hi: &'static str,
        hi: T,
    ) {
        if self.0.is_ok() {
            self.0 = bounds(field_lo, lo, field_hi, hi).map(drop);
        }
    }

    /// `ConfigError::new(field, kind)` recorded if `refused`.
    #[inline(never)]
    pub(crate) fn refuse(&mut self, refused: bool, field: &'static str, kind: ErrorKind) {
        if self.0.is_ok() && refused {
            self.0 = Err(ConfigError::new(field, kind));
        }
    }

    /// Another validation's outcome, recorded as it is.
    #[inline(never)]
    pub(crate) fn record(&mut self, result: Result<(), ConfigError>) {
        if self.0.is_ok() {
            self.0 = result;
        }
    }

    /// A nested config's validation, its error in `section`, recorded.
    #[inline(never)]
    pub(crate) fn section(&mut self, section: &'static str, result: Result<(), ConfigError>) {
        if self.0.is_ok() {
            self.0 = result.in_section(section);
        }
    }
}

/// The first failure of the checks `run` makes on a fresh [`Checks`].
#[inline(always)]
pub(crate) fn check(run: impl FnOnce(&mut Checks)) -> Result<(), ConfigError> {
    let mut checks = Checks::new();
    run(&mut checks);
    checks.done()
}

/// Checks a config's fields in the order written, each error keyed by the
/// field's own name, and returns the first failure from the enclosing
/// function. Clauses, separated by `;`: `positive: a, b;`,
/// `non_negative: ..;` or `finite: ..;` (the check of that name on each
/// field), `bounds: lo..hi;` ([`bounds`]), `in_closed: x in [lo, hi];`
/// ([`in_closed`] with bounds that are fields too, e.g. `valve.u_min`) and
/// `sections: a, b;` (each nested config's `validate`, in section `a`).
/// The checks of one invocation run through one [`Checks`].
macro_rules! check_fields {
    ($cfg:expr; $($clauses:tt)*) => {{
        let mut checks = $crate::error::Checks::new();
        $crate::error::check_clauses!(checks, $cfg; $($clauses)*);
        checks.done()?;
    }};
}
pub(crate) use check_fields;

/// The clauses of [`check_fields!`], each field one call on `$checks`.
macro_rules! check_clauses {
    ($checks:ident, $cfg:expr; $(;)?) => {};
    ($checks:ident, $cfg:expr; sections: $($s:ident),+ $(; $($rest:tt)*)?) => {
        $($checks.section(stringify!($s), $cfg.$s.validate());)+
        $crate::error::check_clauses!($checks, $cfg; $($($rest)*)?);
    };
    ($checks:ident, $cfg:expr; bounds: $($lo:ident..$hi:ident),+ $(; $($rest:tt)*)?) => {
        $($checks.bounds(stringify!($lo), $cfg.$lo, stringify!($hi), $cfg.$hi);)+
        $crate::error::check_clauses!($checks, $cfg; $($($rest)*)?);
    };
    ($checks:ident, $cfg:expr; in_closed: $($x:ident in [$($lo:ident).+, $($hi:ident).+]),+ $(; $($rest:tt)*)?) => {
        $($checks.in_closed(stringify!($x), $cfg.$x, $cfg.$($lo).+, $cfg.$($hi).+);)+
        $crate::error::check_clauses!($checks, $cfg; $($($rest)*)?);
    };
    ($checks:ident, $cfg:expr; $check:ident: $($f:ident),+ $(; $($rest:tt)*)?) => {
        $($checks.$check(stringify!($f), $cfg.$f);)+
        $crate::error::check_clauses!($checks, $cfg; $($($rest)*)?);
    };
}
pub(crate) use check_clauses;

#[cfg(test)]
mod tests;
