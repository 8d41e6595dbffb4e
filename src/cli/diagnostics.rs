//! Errors as the user sees them: miette reports with the spec's source and a label at the fault.

use miette::{Diagnostic, NamedSource, Report, SourceSpan};
use muplace_spec::SpecError;

/// A failed command: the exit code (2 for bad input, 1 otherwise) and the report to print.
pub struct Failure {
    /// Exit code.
    pub code: u8,
    /// The rendered report.
    pub report: Report,
}

#[derive(Debug, thiserror::Error, Diagnostic)]
#[error("{message}")]
struct Located {
    message: String,
    #[source_code]
    source_code: NamedSource<String>,
    #[label("{label}")]
    span: SourceSpan,
    label: String,
}

#[derive(Debug, thiserror::Error, Diagnostic)]
#[error("{message}")]
struct Plain {
    message: String,
    #[help]
    help: Option<String>,
}

impl Failure {
    /// Bad arguments (exit 2).
    pub fn usage(message: String) -> Self {
        Self { code: 2, report: Report::new(Plain { message, help: None }) }
    }

    /// An internal failure (exit 1).
    pub fn internal(e: impl std::fmt::Display) -> Self {
        Self { code: 1, report: Report::new(Plain { message: e.to_string(), help: None }) }
    }

    /// A file that could not be written (exit 1); `e` already names the file.
    pub fn write(e: &dyn std::fmt::Display) -> Self {
        Self {
            code: 1,
            report: Report::new(Plain {
                message: e.to_string(),
                help: Some("check that the folder exists and is writable".to_owned()),
            }),
        }
    }
}

impl From<SpecError> for Failure {
    fn from(e: SpecError) -> Self {
        let code = if e.is_input_error() { 2 } else { 1 };
        let report = match (e.location(), e.source_text()) {
            (Some(location), Some(text)) => {
                let label = match &e {
                    SpecError::Invalid { message, .. } | SpecError::Syntax { message, .. } => message.clone(),
                    _ => String::new(),
                };
                let span = location.span.clone();
                let len = span.end.saturating_sub(span.start);
                Report::new(Located {
                    message: e.to_string(),
                    source_code: NamedSource::new(location.file.clone(), text.to_owned()),
                    span: (span.start, len).into(),
                    label,
                })
            }
            _ => Report::new(Plain { message: e.to_string(), help: None }),
        };
        Self { code, report }
    }
}
