//! Diagnostics of every stage: located messages about the model file, rendered with
//! codespan-reporting (rustc's layout: `--> file:line:col`, the line, a caret under the text).

mod excerpt;

pub use crate::ast::Span;
use codespan_reporting::diagnostic::{Diagnostic as Report, Label};
use codespan_reporting::term::{self, Chars, Config};
use excerpt::{Excerpt, LineTable};
pub use excerpt::{MAX_SHOWN_CHARS, escape};
use std::fmt;
use std::sync::OnceLock;

/// Most diagnostics printed for one file; the rest are counted in one line. A file of
/// garbage has one error per line, and nobody reads the ten-thousandth.
pub const MAX_RENDERED: usize = 50;

/// How serious a diagnostic is; errors stop the pipeline, warnings do not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The file cannot be used as written.
    Error,
    /// The file is used, but something is suspect.
    Warning,
}

/// What kind of problem a diagnostic reports, for callers that treat some differently
/// (never for the text: that is the message).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Category {
    /// The text does not follow the grammar (or is not UTF-8).
    Syntax,
    /// A name that no definition provides.
    UnknownName,
    /// A required statement is missing (`model`, `chain`).
    MissingStatement,
    /// A link, actuator or payload that is defined but not in the chain.
    NotInChain,
    /// Every other finding: dimensions, values, limits, duplicates, cycles, ….
    #[default]
    Model,
}

impl Category {
    /// Whether a finding of this kind may be only an echo of a syntax error elsewhere: a
    /// statement that did not parse defines nothing, so what it defined is unknown, missing
    /// or unused where the rest of the file refers to it.
    pub fn may_echo_syntax_error(self) -> bool {
        matches!(
            self,
            Category::UnknownName | Category::MissingStatement | Category::NotInChain
        )
    }
}

/// One message about the model file: what is wrong, where, and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Whether it is an error or a warning.
    pub severity: Severity,
    /// What kind of problem it is.
    pub category: Category,
    /// The headline, what is wrong.
    pub message: String,
    /// Where in the source the caret goes.
    pub span: Span,
    /// Text under the caret; usually what was expected.
    pub label: String,
    /// Secondary locations (e.g. the first definition of a duplicate).
    pub related: Vec<(Span, String)>,
    /// A hint on how to fix it, printed after the source excerpt.
    pub help: Option<String>,
}

impl Diagnostic {
    /// An error at `span` with a message and the text under the caret, category `Model`.
    pub fn error(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Error,
            category: Category::Model,
            message: message.into(),
            span,
            label: label.into(),
            related: Vec::new(),
            help: None,
        }
    }
    /// A warning at `span` with a message and the text under the caret, category `Model`.
    pub fn warning(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(span, message, label)
        }
    }
    /// The same with this category.
    pub fn with_category(mut self, category: Category) -> Self {
        self.category = category;
        self
    }
    /// The same with a help note.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    /// The same with a secondary location and its label.
    pub fn with_related(mut self, span: Span, label: impl Into<String>) -> Self {
        self.related.push((span, label.into()));
        self
    }
    /// Whether its severity is `Error`.
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// A set of diagnostics; the stages collect into one so that every error is reported at once.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// Add one diagnostic.
    pub fn push(&mut self, d: Diagnostic) {
        self.0.push(d);
    }
    /// Whether any of them is an error.
    pub fn has_errors(&self) -> bool {
        self.0.iter().any(Diagnostic::is_error)
    }
    /// The errors, in stored order.
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.0.iter().filter(|d| d.is_error())
    }
    /// The warnings, in stored order.
    pub fn warnings(&self) -> impl Iterator<Item = &Diagnostic> {
        self.0.iter().filter(|d| !d.is_error())
    }
    /// Append all of `other`.
    pub fn extend(&mut self, other: Diagnostics) {
        self.0.extend(other.0);
    }
    /// Source order, errors before warnings at the same place.
    pub fn sort(&mut self) {
        self.0
            .sort_by_key(|d| (d.span.start, d.span.end, d.severity));
        self.0.dedup();
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// How many there are, errors and warnings.
    pub fn len(&self) -> usize {
        self.0.len()
    }
}

/// A source file as the diagnostics see it.
#[derive(Clone, Debug)]
pub struct SourceFile {
    /// The file name shown after `-->`.
    pub name: String,
    /// The whole file's text; spans are byte offsets into it.
    pub text: String,
    /// Line starts, computed on first use (so that each lookup is a binary search).
    lines: OnceLock<LineTable>,
}

impl SourceFile {
    /// A source file from its display name and text.
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Self {
        SourceFile {
            name: name.into(),
            text: text.into(),
            lines: OnceLock::new(),
        }
    }

    /// The line table of the text (made again if the text was changed since).
    fn table(&self) -> std::borrow::Cow<'_, LineTable> {
        match self.lines.get_or_init(|| LineTable::new(&self.text)) {
            t if t.fits(&self.text) => std::borrow::Cow::Borrowed(t),
            _ => std::borrow::Cow::Owned(LineTable::new(&self.text)),
        }
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = floor_char_boundary(&self.text, offset.min(self.text.len()));
        let table = self.table();
        let line = table.line(offset);
        let start = table.range(&self.text, line).start.min(offset);
        let col = self.text[start..offset].chars().count() + 1;
        (line + 1, col)
    }

    /// `file:line:col: message` — one line per diagnostic, for compile errors and logs.
    pub fn short(&self, d: &Diagnostic) -> String {
        let (line, col) = self.line_col(d.span.start);
        let kind = match d.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        format!(
            "{}:{line}:{col}: {kind}: {}",
            escape(&self.name),
            escape(&d.message)
        )
    }

    /// The full report: header, `--> file:line:col`, the line, a caret under the text, and
    /// what was expected. Plain text (no colour), so that it reads the same in a log.
    ///
    /// Only the lines the diagnostic points at are read (see [`excerpt`] for the escaping of
    /// control characters and the window on long lines), so the cost does not grow with
    /// the file.
    pub fn render(&self, d: &Diagnostic) -> String {
        let text = self.text.as_str();
        let clamp = |s: Span| {
            let start = floor_char_boundary(text, s.start.min(text.len()));
            let mut end = floor_char_boundary(text, s.end.min(text.len())).max(start);
            // An empty span inside a line gets its character, so that the caret shows.
            if end == start
                && let Some(c) = text[start..].chars().next()
                && c != '\n'
                && c != '\r'
            {
                end = start + c.len_utf8();
            }
            start..end
        };
        let spans: Vec<std::ops::Range<usize>> = std::iter::once(d.span)
            .chain(d.related.iter().map(|(s, _)| *s))
            .map(clamp)
            .collect();
        let table = self.table();
        let name = escape(&self.name);
        let file = Excerpt::new(&name, text, &table, &spans);
        let shown = |r: &std::ops::Range<usize>| {
            let start = file.map(&table, r.start);
            start..file.map(&table, r.end).max(start)
        };
        let mut labels = vec![Label::primary((), shown(&spans[0])).with_message(escape(&d.label))];
        for ((_, l), r) in d.related.iter().zip(&spans[1..]) {
            labels.push(Label::secondary((), shown(r)).with_message(escape(l)));
        }
        let report = match d.severity {
            Severity::Error => Report::error(),
            Severity::Warning => Report::warning(),
        }
        .with_message(escape(&d.message))
        .with_labels(labels)
        .with_notes(
            d.help
                .iter()
                .map(|h| format!("help: {}", escape(h)))
                .collect(),
        );
        let config = Config {
            chars: Chars::ascii(),
            ..Config::default()
        };
        match term::emit_into_string(&config, &file, &report) {
            Ok(s) => s
                .trim_end()
                .lines()
                .map(str::trim_end)
                .collect::<Vec<_>>()
                .join("\n"),
            // Only an out-of-range span can fail here; fall back to the one-line form.
            Err(_) => self.short(d),
        }
    }

    /// The diagnostics in source order, at most [`MAX_RENDERED`] of them (the rest counted
    /// in one line), followed by a count line.
    pub fn render_all(&self, ds: &Diagnostics) -> String {
        let mut ds = ds.clone();
        ds.sort();
        let mut out = String::new();
        for d in ds.0.iter().take(MAX_RENDERED) {
            out.push_str(&self.render(d));
            out.push_str("\n\n");
        }
        if ds.len() > MAX_RENDERED {
            let rest = &ds.0[MAX_RENDERED..];
            let (e, w) = (
                rest.iter().filter(|d| d.is_error()).count(),
                rest.iter().filter(|d| !d.is_error()).count(),
            );
            let count =
                |n: usize, what: &str| format!("{n} more {what}{}", if n == 1 { "" } else { "s" });
            let what = match (e, w) {
                (0, w) => count(w, "warning"),
                (e, 0) => count(e, "error"),
                (e, w) => format!("{} and {}", count(e, "error"), count(w, "warning")),
            };
            out.push_str(&format!(
                "… and {what} (only the first {MAX_RENDERED} are shown)\n\n"
            ));
        }
        let (e, w) = (ds.errors().count(), ds.warnings().count());
        let name = escape(&self.name);
        if e > 0 {
            out.push_str(&format!(
                "{}: {e} error{} found\n",
                name,
                if e == 1 { "" } else { "s" }
            ));
        } else if w > 0 {
            out.push_str(&format!(
                "{}: {w} warning{}\n",
                name,
                if w == 1 { "" } else { "s" }
            ));
        }
        out
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.message)
    }
}

/// "did you mean `x`?" for a misspelt name: the closest candidate within edit distance 2.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    candidates
        .into_iter()
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, c)| *d <= 2 && *d < c.len().max(2))
        .min()
        .map(|(_, c)| format!("did you mean `{c}`?"))
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_characters() {
        let f = SourceFile::new("a.flex", "model x\nparam é = 1 [m]\n");
        assert_eq!(f.line_col(0), (1, 1));
        assert_eq!(f.line_col(8), (2, 1));
        // byte 17 is `=`, after the 8 characters (9 bytes) of "param é ".
        assert_eq!(f.line_col(17), (2, 9));
    }

    #[test]
    fn suggestions() {
        assert_eq!(
            did_you_mean("lenght", ["length", "mass"]).as_deref(),
            Some("did you mean `length`?")
        );
        assert_eq!(did_you_mean("zzz", ["length", "mass"]), None);
    }
}
