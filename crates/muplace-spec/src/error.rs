//! The error type of muplace-spec: every fault located in its file.

use std::ops::Range;
use std::sync::Arc;

use crate::options::Setting;

/// Where a fault sits in a spec file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file's name as the user gave it (or `<string>` for text).
    pub file: String,
    /// 1-based line (`u32`, as editors and language servers count: it keeps the error small).
    pub line: u32,
    /// 1-based column (characters).
    pub column: u32,
    /// Byte range in the source.
    pub span: Range<usize>,
}

impl Location {
    /// The location of byte range `span` in `source`.
    #[must_use]
    pub fn new(file: &str, source: &str, span: Range<usize>) -> Self {
        let start = span.start.min(source.len());
        let before = source.get(..start).unwrap_or("");
        let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX).saturating_add(1);
        let line = count(before.matches('\n').count());
        let column = count(before.rsplit('\n').next().map_or(0, |l| l.chars().count()));
        Self { file: file.to_owned(), line, column, span }
    }
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

/// A lower crate's error kept inside a located [`SpecError::Invalid`]: one pointer wide, so that the error
/// stays small; its text and its sources are the inner error's.
#[derive(Debug)]
pub struct Cause(pub Box<dyn std::error::Error + Send + Sync>);

impl std::fmt::Display for Cause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for Cause {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// Everything that can be wrong with a spec, or go wrong while running it.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum SpecError {
    /// The file cannot be read.
    #[error("cannot read spec `{file}`: {reason}")]
    Io {
        /// The file.
        file: String,
        /// Why, in words.
        reason: String,
    },
    /// The TOML does not parse, or does not have the spec's structure (unknown key, wrong type, missing key).
    #[error("{location}: {message}")]
    Syntax {
        /// Where.
        location: Location,
        /// What the TOML reader said.
        message: String,
        /// The source text, for rendering.
        source_text: Arc<str>,
    },
    /// A value has the right type but is not valid.
    #[error("{location}: `{key}`: {message}")]
    Invalid {
        /// Where.
        location: Location,
        /// The dotted key, e.g. `part[2].radius`.
        key: String,
        /// What is wrong and what would be right.
        message: String,
        /// The source text, for rendering.
        source_text: Arc<str>,
        /// The lower crate's error that `message` reports at the key (a shape's constructor, a mesh or
        /// trajectory reader, a family's parameters, a name's parser), kept with its type; `None` when the spec
        /// reader found the fault itself.
        #[source]
        cause: Option<Arc<Cause>>,
    },
    /// An option's value is out of its range or not of its kind (a flag, a query parameter, a Python argument;
    /// the spec reader turns it into [`SpecError::Invalid`] at the key). See [`crate::options`].
    #[error("`{}` must be {}, found {found}", setting.name(), setting.expected())]
    Value {
        /// The option.
        setting: Setting,
        /// The value as given.
        found: String,
    },
    /// A fault that belongs to the whole spec rather than one value.
    #[error("{file}: {message}")]
    Spec {
        /// The file.
        file: String,
        /// What is wrong and what would be right.
        message: String,
    },
    /// A sweep's table or journal cannot be read or written (docs/sweeps.md#resuming).
    #[error("`{file}`: {message}")]
    Table {
        /// The table or journal.
        file: String,
        /// What is wrong and what would be right.
        message: String,
    },
    /// A figure could not be built or drawn (not the spec's fault).
    #[cfg(feature = "figure")]
    #[error("cannot draw the figure: {source}")]
    Figure {
        /// muplace-viz's error.
        #[source]
        source: Arc<muplace_viz::VizError>,
    },
    /// A device asked for by name (`muplace compare --devices`) is not in the catalogue.
    #[error("{source}")]
    Device {
        /// muplace-core's error, which lists the catalogue.
        #[source]
        source: muplace_core::CoreError,
    },
    /// The EW cannot be sampled at the resolution: past the sampling caps (`GeometryError::TooManySamples`,
    /// which says the resolution that would fit), or no sample inside.
    #[error("{file}: {source}")]
    Sampling {
        /// The spec's file.
        file: String,
        /// muplace-geometry's error.
        #[source]
        source: Arc<muplace_geometry::GeometryError>,
    },
    /// The optimiser refused its problem or failed (not the spec's fault).
    #[error("the optimiser failed: {source}")]
    Optimiser {
        /// muplace-optim's error.
        #[source]
        source: muplace_optim::OptimError,
    },
    /// The run itself failed (not the spec's fault).
    #[error("{message}")]
    Run {
        /// What went wrong.
        message: String,
    },
}

#[cfg(feature = "figure")]
impl From<muplace_viz::VizError> for SpecError {
    fn from(source: muplace_viz::VizError) -> Self {
        Self::Figure { source: Arc::new(source) }
    }
}

impl SpecError {
    /// The location of the fault, when it has one.
    #[must_use]
    pub fn location(&self) -> Option<&Location> {
        match self {
            Self::Syntax { location, .. } | Self::Invalid { location, .. } => Some(location),
            _ => None,
        }
    }

    /// The lower crate's error that a located fault reports ([`SpecError::Invalid`]'s `cause`), with its type, to
    /// downcast; `None` for faults the spec reader found itself and for the other variants (whose sources are
    /// their `source` fields).
    ///
    /// ```
    /// let text = "[[part]]\nshape = \"box\"\nsize = [10.0, 10.0, 10.0]\n[evaluate]\nindex = \"speed\"\n";
    /// let err = muplace_spec::Spec::from_toml(text, "s.toml", ".".as_ref()).expect_err("an unknown index");
    /// assert!(err.to_string().starts_with("s.toml:5:9: `evaluate.index`"), "{err}");
    /// let core = err.cause().and_then(|c| c.downcast_ref::<muplace_core::CoreError>());
    /// assert!(core.is_some(), "the parser's own error is kept: {err:?}");
    /// ```
    #[must_use]
    pub fn cause(&self) -> Option<&(dyn std::error::Error + Send + Sync + 'static)> {
        match self {
            Self::Invalid { cause, .. } => cause.as_deref().map(|c| &*c.0),
            _ => None,
        }
    }

    /// The source text the location refers to, when there is one.
    #[must_use]
    pub fn source_text(&self) -> Option<&str> {
        match self {
            Self::Syntax { source_text, .. } | Self::Invalid { source_text, .. } => Some(source_text),
            _ => None,
        }
    }

    /// Whether the fault is the user's input (exit code 2) rather than a failure of the run (exit code 1).
    #[must_use]
    pub fn is_input_error(&self) -> bool {
        match self {
            Self::Run { .. } | Self::Optimiser { .. } => false,
            #[cfg(feature = "figure")]
            Self::Figure { .. } => false,
            _ => true,
        }
    }
}
