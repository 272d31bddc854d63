//! Parse stage: .flex text to the AST (pest grammar in `grammar.pest`), with located syntax errors.

use crate::ast::*;
use crate::diag::{Diagnostic, Diagnostics};
use pest::Parser as _;
use pest::iterators::Pair;

/// The pest parser generated from `grammar.pest`; its rules are the variants of `Rule`.
#[derive(Debug, pest_derive::Parser)]
#[grammar = "grammar.pest"]
pub struct FlexParser;

/// Deepest nesting of brackets and sub-expressions accepted; deeper input is refused with
/// an error rather than risking the stack.
pub const MAX_NESTING: usize = 32;

/// Deepest recursion of the syntax-tree builder (two or three levels per bracket or
/// operator); bounded so that it fits a 2 MB thread stack in debug builds too.
const MAX_BUILD_DEPTH: usize = 256;

/// Longest chain of operators in one expression (`a + b + …`, `- - x`): a chain becomes a
/// nested tree, and every later stage walks trees recursively.
pub const MAX_CHAIN: usize = 256;

/// Deepest syntax tree accepted, brackets and chains together.
pub const MAX_TREE_DEPTH: usize = 256;

/// Depth of a syntax tree, without recursion (the tree may be the deep one being refused).
fn tree_depth(e: &Expr) -> usize {
    let mut stack = vec![(e, 1usize)];
    let mut max = 0;
    while let Some((e, d)) = stack.pop() {
        max = max.max(d);
        match &e.kind {
            ExprKind::Num(_) | ExprKind::Name(_) => {}
            ExprKind::Unary(_, a) | ExprKind::WithUnit(a, _) => stack.push((a, d + 1)),
            ExprKind::Binary(_, a, b) => {
                stack.push((a, d + 1));
                stack.push((b, d + 1));
            }
            ExprKind::Call(_, args) => stack.extend(args.iter().map(|a| (a, d + 1))),
            ExprKind::If(c, a, b) => {
                stack.push((c, d + 1));
                stack.push((a, d + 1));
                stack.push((b, d + 1));
            }
        }
    }
    max
}

/// Parse a whole file. Each top-level statement is parsed on its own, so one syntax error
/// does not hide the others; the AST holds every statement that did parse.
pub fn parse(src: &str) -> (File, Diagnostics) {
    let mut diags = Diagnostics::default();
    let mut file = File::default();
    // Track the tokens each failed attempt expected, for "expected `=`" messages.
    pest::set_error_detail(true);
    for Piece {
        start,
        end,
        closers,
    } in split_statements(src, &mut diags)
    {
        let mut flat = flatten_brackets(&src[start..end]);
        if !closers.is_empty() {
            // On a line of its own: a `}` closes a block only there or after a field.
            flat.push('\n');
            flat.push_str(&closers);
        }
        let text = flat.as_str();
        // pest descends once per `^` and per `if`: refuse a statement with more of them than
        // a syntax tree may be deep before pest's own recursion can exhaust the stack.
        if let Some(d) = recursion_bound(text, start) {
            diags.push(d);
            continue;
        }
        match FlexParser::parse(Rule::statement_only, text) {
            Ok(mut pairs) => {
                let Some(top) = pairs.next() else { continue };
                let mut b = Builder {
                    offset: start,
                    end,
                    diags: &mut diags,
                    depth: 0,
                };
                for p in top.into_inner() {
                    if p.as_rule() == Rule::EOI {
                        continue;
                    }
                    if let Some(s) = b.statement(p) {
                        file.statements.push(s);
                    }
                }
            }
            Err(e) => {
                let mut d = syntax_error(&e, text, start, src.len());
                // An error in the appended brackets is one at the statement's end.
                d.span = Span::new(d.span.start.min(end), d.span.end.min(end));
                diags.push(d);
            }
        }
    }
    for d in &mut diags.0 {
        d.category = crate::diag::Category::Syntax;
    }
    (file, diags)
}

/// The words that start a top-level statement. None can start a field or continue an
/// expression, so a line that starts with one while a bracket is open means the bracket was
/// never closed.
const STATEMENT_KEYWORDS: &[&str] = &[
    "model",
    "param",
    "link",
    "actuator",
    "payload",
    "chain",
    "gravity",
    "input",
    "output",
    "experiment",
];

/// Whether the line starting at `src[from..]` begins with a statement keyword.
fn starts_statement(src: &str, from: usize) -> bool {
    let line = src[from..].trim_start_matches([' ', '\t']);
    let word: &str = line
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .next()
        .unwrap_or("");
    STATEMENT_KEYWORDS.contains(&word)
        && line[word.len()..]
            .chars()
            .next()
            .is_some_and(|c| c == ' ' || c == '\t')
}

/// One top-level statement's text, and the closing brackets it lacks (appended before
/// parsing, so that its contents are still checked; the missing bracket is reported).
struct Piece {
    start: usize,
    end: usize,
    closers: String,
}

/// The error for brackets left open at the end of a statement: at the outermost one, which
/// says what it opened (`link blade {`).
fn unclosed(src: &str, start: usize, open: &[(char, usize)], diags: &mut Diagnostics) -> String {
    let Some(&(c, at)) = open.first() else {
        return String::new();
    };
    let close = |c: char| match c {
        '(' => ')',
        '[' => ']',
        _ => '}',
    };
    let head: String = src[start..=at]
        .lines()
        .last()
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let (what, help) = if c == '{' {
        (
            format!("`{head}` is not closed"),
            "end the block with `}` (on its own line or after the last field)",
        )
    } else {
        (
            format!("`{c}` is not closed"),
            "close the bracket before the end of the statement",
        )
    };
    diags.push(
        Diagnostic::error(
            Span::new(at, at + 1),
            format!("{what}: expected `{}` before the next statement", close(c)),
            format!("this `{c}` has no matching `{}`", close(c)),
        )
        .with_help(help),
    );
    open.iter().rev().map(|&(c, _)| close(c)).collect()
}

/// Cut the text into top-level statements: at newlines and `;` outside brackets and
/// comments, and not after a trailing `,` (a chain may continue on the next line). A bracket
/// still open where a line starts with a statement keyword (or at the end of the file) is
/// reported there, and the statement is closed for parsing, so that one missing `}` does
/// not swallow the statements after it.
fn split_statements(src: &str, diags: &mut Diagnostics) -> Vec<Piece> {
    let mut out = Vec::new();
    let mut open: Vec<(char, usize)> = Vec::new();
    let mut start = 0;
    let mut in_comment = false;
    let mut last_sig: Option<char> = None;
    let mut too_deep_reported = false;
    for (i, c) in src.char_indices() {
        if in_comment {
            if c == '\n' {
                in_comment = false;
            } else {
                continue;
            }
        }
        match c {
            '#' => in_comment = true,
            '(' | '[' | '{' => {
                open.push((c, i));
                if open.len() > MAX_NESTING && !too_deep_reported {
                    too_deep_reported = true;
                    diags.push(Diagnostic::error(
                        Span::new(i, i + 1),
                        format!("brackets nested more than {MAX_NESTING} deep"),
                        format!("nesting limit of {MAX_NESTING} exceeded here"),
                    ));
                }
            }
            ')' | ']' | '}' => {
                open.pop();
            }
            '\n' if !open.is_empty() && starts_statement(src, i + 1) => {
                let closers = unclosed(src, start, &open, diags);
                open.clear();
                out.push(Piece {
                    start,
                    end: i,
                    closers,
                });
                start = i + 1;
            }
            '\n' | ';' if open.is_empty() && last_sig != Some(',') => {
                if has_content(&src[start..i]) {
                    out.push(Piece {
                        start,
                        end: i,
                        closers: String::new(),
                    });
                }
                start = i + c.len_utf8();
            }
            _ => {}
        }
        if !c.is_whitespace() && c != '#' {
            last_sig = Some(c);
        }
    }
    if has_content(&src[start..]) {
        let closers = if too_deep_reported {
            String::new()
        } else {
            unclosed(src, start, &open, diags)
        };
        out.push(Piece {
            start,
            end: src.len(),
            closers,
        });
    }
    if too_deep_reported {
        out.clear();
    }
    out
}

/// The error for a statement with more than [`MAX_TREE_DEPTH`] `^` or `if` (outside
/// comments), at the first one past the limit. Brackets are bounded by [`MAX_NESTING`] and
/// chains of `+`, `*`, `-` are repetitions in the grammar, not recursion; `^` (right
/// associative) and `if … else if …` are the grammar's only unbounded recursion.
fn recursion_bound(text: &str, offset: usize) -> Option<Diagnostic> {
    let (mut pows, mut ifs) = (0usize, 0usize);
    let mut in_comment = false;
    let mut prev: Option<char> = None;
    let word = |c: Option<char>| c.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_');
    for (i, c) in text.char_indices() {
        match c {
            '\n' => in_comment = false,
            '#' => in_comment = true,
            _ if in_comment => {}
            '^' => pows += 1,
            'i' if !word(prev)
                && text[i..].starts_with("if")
                && !word(text[i + 2..].chars().next()) =>
            {
                ifs += 1
            }
            _ => {}
        }
        prev = Some(c);
        let what = if pows > MAX_TREE_DEPTH {
            "`^`"
        } else if ifs > MAX_TREE_DEPTH {
            "`if`"
        } else {
            continue;
        };
        let len = if what == "`if`" { 2 } else { 1 };
        let at = offset + i;
        return Some(Diagnostic::error(
            Span::new(at, at + len),
            format!("more than {MAX_TREE_DEPTH} {what} in one statement"),
            format!("the limit of {MAX_TREE_DEPTH} is exceeded here; split it into parameters"),
        ));
    }
    None
}

/// Inside `( )` and `[ ]` a line break is only layout: turn it (and any comment) into spaces,
/// byte for byte, so that spans stay valid. Inside `{ }` line breaks separate fields.
fn flatten_brackets(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut stack: Vec<char> = Vec::new();
    let mut in_comment = false;
    for c in text.chars() {
        let inside = matches!(stack.last(), Some('(' | '['));
        if in_comment {
            if c == '\n' {
                in_comment = false;
            } else {
                if inside {
                    out.extend(std::iter::repeat_n(' ', c.len_utf8()));
                } else {
                    out.push(c);
                }
                continue;
            }
        }
        match c {
            '#' => {
                in_comment = true;
                out.push(if inside { ' ' } else { c });
                continue;
            }
            '(' | '[' | '{' => stack.push(c),
            ')' | ']' | '}' => {
                stack.pop();
            }
            '\n' | '\r' if inside => {
                out.push(' ');
                continue;
            }
            _ => {}
        }
        out.push(c);
    }
    out
}

fn has_content(s: &str) -> bool {
    s.lines().any(|l| {
        let l = l.split('#').next().unwrap_or("");
        !l.trim().is_empty() && l.trim() != ";"
    })
}

fn describe(rule: &Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::ident => "a name",
        Rule::number => "a number",
        Rule::expr
        | Rule::if_expr
        | Rule::or_expr
        | Rule::and_expr
        | Rule::not_expr
        | Rule::cmp_expr
        | Rule::sum
        | Rule::product
        | Rule::unary
        | Rule::power
        | Rule::postfix
        | Rule::paren
        | Rule::call
        | Rule::neg
        | Rule::not_op => "an expression",
        Rule::add | Rule::sub | Rule::mul | Rule::div | Rule::pow => "an operator",
        Rule::cmp_op => "a comparison",
        Rule::or_op | Rule::and_op => "`and`/`or`",
        Rule::unit => "a unit in brackets",
        Rule::unit_name | Rule::unit_one => "a unit name",
        Rule::unit_op => "`*` or `/`",
        Rule::unit_exp => "an integer exponent",
        Rule::model_stmt
        | Rule::param_stmt
        | Rule::link_stmt
        | Rule::actuator_stmt
        | Rule::payload_stmt
        | Rule::chain_stmt
        | Rule::gravity_stmt
        | Rule::input_stmt
        | Rule::output_stmt
        | Rule::experiment_stmt => {
            "a statement (model, param, link, actuator, payload, chain, gravity, input, output or experiment)"
        }
        Rule::block | Rule::exp_block => "a `{ … }` block",
        Rule::field | Rule::plain_field | Rule::discretize => "a field `name = value`",
        Rule::initial => "`initial PATH = value`",
        Rule::list => "a list `[ … ]`",
        Rule::method | Rule::method_name => "a method (lumped, modes, ritz, elements or rigid)",
        Rule::marg | Rule::marg_at | Rule::marg_named => "a method argument",
        Rule::path | Rule::path_seg => "a path such as `motor.angle`",
        Rule::EOI => "end of the statement",
        _ => return None,
    })
}

fn syntax_error(
    e: &pest::error::Error<Rule>,
    text: &str,
    offset: usize,
    full_len: usize,
) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let mut pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let mut expected: Vec<String> = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => positives
            .iter()
            .filter_map(describe)
            .map(String::from)
            .collect(),
        ErrorVariant::CustomError { .. } => Vec::new(),
    };
    if let Some(att) = e.parse_attempts() {
        pos = att.max_position;
        expected.clear();
        // pest exports neither its attempt nor its token type; both print their content.
        let mut described = Vec::new();
        for cs in &att.call_stacks {
            let deepest = format!("{:?}", cs.deepest);
            let name = deepest.trim_start_matches("Rule(").trim_end_matches(')');
            described.push(match name {
                "ident" => "a name",
                "or_expr" | "and_expr" | "cmp_expr" | "sum" | "product" | "power" => "an operator",
                "unit_name" | "unit_one" => "a unit name",
                "unit_op" => "`*`, `/` or `]`",
                "method_name" | "method" => "a method (lumped, modes, ritz, elements or rigid)",
                "path" | "path_seg" => "a path such as `motor.angle`",
                "list" => "a list `[ … ]`",
                _ => "an expression",
            });
        }
        let expression = described.contains(&"an expression");
        let operator = described.contains(&"an operator");
        let mut keyword: Option<String> = None;
        for t in att.expected_tokens() {
            let token = t.to_string();
            let keep = match token.as_str() {
                "=" | "," | ")" | "]" | "{" | "}" => true,
                ";" => {
                    expected.push("`;` or a line break".into());
                    false
                }
                "(" | "[" => !expression,
                // An `if` that lacks its `then` or `else`: say so first, in words.
                "then" | "else" => {
                    keyword = Some(token.clone());
                    false
                }
                _ => false,
            };
            if keep && !(operator && token == "]") {
                expected.push(format!("`{token}`"));
            }
        }
        let equals = expected.iter().any(|e| e == "`=`");
        let unit_op = described.contains(&"`*`, `/` or `]`");
        expected.retain(|e| !(unit_op && e == "`]`"));
        expected.extend(
            described
                .iter()
                .filter(|d| !(equals && **d == "an expression"))
                .map(|d| d.to_string()),
        );
        if let Some(k) = keyword {
            // Only the keyword and operators can follow a complete `if` condition or branch.
            expected.retain(|e| e == "an operator" || e == "a comparison" || e == "`and`/`or`");
            expected.insert(0, format!("`{k}`"));
        }
        if pos == 0 {
            expected = vec![
                "a statement (model, param, link, actuator, payload, chain, gravity, input, output or experiment)"
                    .into(),
            ];
        }
    }
    let found = match found_at(text, pos) {
        // A statement's text ends at its line break; the file may go on.
        f if f == "end of file" && offset + text.len() < full_len => "end of line".to_string(),
        f => f,
    };
    let len = match found.as_str() {
        "end of line" | "end of file" => 0,
        _ => found.trim_matches('`').len().max(1),
    };
    let pos = pos.min(text.len());
    let span = Span::new(offset + pos, offset + pos + len.min(text.len() - pos));
    expected.sort_unstable();
    expected.dedup();
    // The statement forms swamp every other hint once any statement has begun.
    if expected.len() > 1 {
        expected.retain(|s| !s.starts_with("a statement"));
    }
    if expected.len() > 8 {
        expected.truncate(8);
        expected.push("…".into());
    }
    let expected = match expected.as_slice() {
        [] => "valid syntax".to_string(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    };
    Diagnostic::error(
        span,
        format!("syntax error: expected {expected}, found {found}"),
        format!("expected {expected}"),
    )
}

fn found_at(text: &str, pos: usize) -> String {
    let rest = text.get(pos..).unwrap_or("");
    let Some(c) = rest.chars().next() else {
        return "end of file".into();
    };
    if c == '\n' || c == '\r' {
        return "end of line".into();
    }
    let word: String = if c.is_alphanumeric() || c == '_' {
        rest.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '.')
            .collect()
    } else {
        c.to_string()
    };
    format!("`{word}`")
}

struct Builder<'d> {
    offset: usize,
    /// End of the statement in the file (its text may have had brackets appended).
    end: usize,
    diags: &'d mut Diagnostics,
    depth: usize,
}

type P<'i> = Pair<'i, Rule>;

impl Builder<'_> {
    fn span(&self, p: &P) -> Span {
        let s = p.as_span();
        Span::new(
            (self.offset + s.start()).min(self.end),
            (self.offset + s.end()).min(self.end),
        )
    }

    fn ident(&self, p: P) -> Ident {
        Ident {
            name: p.as_str().to_string(),
            span: self.span(&p),
        }
    }

    // statement = model_stmt | param_stmt | link_stmt | ...
    fn statement(&mut self, p: P) -> Option<Statement> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut it = p.into_inner();
        let kind = match rule {
            Rule::model_stmt => StmtKind::Model(self.ident(it.next()?)),
            Rule::param_stmt => {
                let name = self.ident(it.next()?);
                StmtKind::Param(name, self.expr(it.next()?)?)
            }
            Rule::link_stmt | Rule::actuator_stmt | Rule::payload_stmt => {
                let name = self.ident(it.next()?);
                let fields = self.block(it.next()?);
                match rule {
                    Rule::link_stmt => StmtKind::Link(name, fields),
                    Rule::actuator_stmt => StmtKind::Actuator(name, fields),
                    _ => StmtKind::Payload(name, fields),
                }
            }
            Rule::chain_stmt => StmtKind::Chain(it.map(|i| self.ident(i)).collect()),
            Rule::gravity_stmt => StmtKind::Gravity(self.expr(it.next()?)?),
            Rule::input_stmt | Rule::output_stmt => {
                let name = self.ident(it.next()?);
                let path = self.path(it.next()?)?;
                if rule == Rule::input_stmt {
                    StmtKind::Input(name, path)
                } else {
                    StmtKind::Output(name, path)
                }
            }
            Rule::experiment_stmt => {
                let name = self.ident(it.next()?);
                let mut items = Vec::new();
                for item in it.next()?.into_inner() {
                    let s = self.span(&item);
                    match item.as_rule() {
                        Rule::initial => {
                            let mut ii = item.into_inner();
                            let path = self.path(ii.next()?)?;
                            let e = self.expr(ii.next()?)?;
                            items.push(ExpItem::Initial(path, e, s));
                        }
                        _ => {
                            if let Some(f) = self.field(item) {
                                items.push(ExpItem::Field(f));
                            }
                        }
                    }
                }
                StmtKind::Experiment(name, items)
            }
            _ => return None,
        };
        Some(Statement { kind, span })
    }

    // block = "{" field* "}"
    fn block(&mut self, p: P) -> Vec<Field> {
        p.into_inner().filter_map(|f| self.field(f)).collect()
    }

    // field = discretize | plain_field
    fn field(&mut self, p: P) -> Option<Field> {
        let span = self.span(&p);
        let inner = p.into_inner().next()?;
        match inner.as_rule() {
            Rule::discretize => {
                let kw_span = Span::new(span.start, span.start + "discretize".len());
                let m = self.method(inner.into_inner().next()?)?;
                Some(Field {
                    name: Ident {
                        name: "discretize".into(),
                        span: kw_span,
                    },
                    value: Value::Method(m),
                    span,
                })
            }
            _ => {
                let mut it = inner.into_inner();
                let name = self.ident(it.next()?);
                let value = self.value(it.next()?)?;
                Some(Field { name, value, span })
            }
        }
    }

    // value = list | expr
    fn value(&mut self, p: P) -> Option<Value> {
        match p.as_rule() {
            Rule::list => {
                let span = self.span(&p);
                let items = p.into_inner().filter_map(|e| self.expr(e)).collect();
                Some(Value::List(items, span))
            }
            _ => Some(Value::Expr(self.expr(p)?)),
        }
    }

    // method = method_name ("(" marg,* ")")?
    fn method(&mut self, p: P) -> Option<Method> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let name = self.ident(it.next()?);
        let mut args = Vec::new();
        for a in it {
            let a = a.into_inner().next()?;
            match a.as_rule() {
                Rule::marg_at => {
                    let s = self.span(&a);
                    let mut ai = a.into_inner();
                    let n = self.ident(ai.next()?);
                    let list = ai.next()?;
                    let items = list.into_inner().filter_map(|e| self.expr(e)).collect();
                    args.push(MethodArg::At(n, items, s));
                }
                Rule::marg_named => {
                    let mut ai = a.into_inner();
                    let n = self.ident(ai.next()?);
                    let v = self.value(ai.next()?)?;
                    args.push(MethodArg::Named(n, v));
                }
                _ => args.push(MethodArg::Positional(self.expr(a)?)),
            }
        }
        Some(Method { name, args, span })
    }

    // path = ident ("." path_seg)*
    fn path(&mut self, p: P) -> Option<Path> {
        let span = self.span(&p);
        let mut segs = Vec::new();
        for s in p.into_inner() {
            let sspan = self.span(&s);
            match s.as_rule() {
                Rule::ident => segs.push(PathSeg {
                    name: self.ident(s),
                    arg: None,
                    span: sspan,
                }),
                _ => {
                    let mut si = s.into_inner();
                    let name = self.ident(si.next()?);
                    let arg = match si.next() {
                        Some(e) => Some(self.expr(e)?),
                        None => None,
                    };
                    segs.push(PathSeg {
                        name,
                        arg,
                        span: sspan,
                    });
                }
            }
        }
        Some(Path { segs, span })
    }

    fn expr(&mut self, p: P) -> Option<Expr> {
        // Precedence levels with a single child only wrap it: step through them in a loop, so
        // that recursion (and its stack) grows with real nesting, not with grammar levels.
        let mut p = p;
        while matches!(
            p.as_rule(),
            Rule::expr
                | Rule::paren
                | Rule::or_expr
                | Rule::and_expr
                | Rule::not_expr
                | Rule::cmp_expr
                | Rule::sum
                | Rule::product
                | Rule::unary
                | Rule::power
                | Rule::postfix
        ) {
            let mut inner = p.clone().into_inner();
            match (inner.next(), inner.next()) {
                (Some(only), None) => p = only,
                _ => break,
            }
        }
        self.depth += 1;
        let r = if self.depth > MAX_BUILD_DEPTH {
            if self.depth == MAX_BUILD_DEPTH + 1 {
                self.diags.push(Diagnostic::error(
                    self.span(&p),
                    format!("expression nested more than {MAX_BUILD_DEPTH} levels deep"),
                    "nesting limit exceeded here; split it into parameters",
                ));
            }
            None
        } else {
            let span = self.span(&p);
            let e = self.expr_inner(p);
            match e {
                // Checked once, at the top of each expression.
                Some(e) if self.depth == 1 && tree_depth(&e) > MAX_TREE_DEPTH => {
                    self.diags.push(Diagnostic::error(
                        span,
                        format!("expression nested more than {MAX_TREE_DEPTH} levels deep"),
                        "split it into parameters",
                    ));
                    None
                }
                e => e,
            }
        };
        self.depth -= 1;
        r
    }

    fn expr_inner(&mut self, p: P) -> Option<Expr> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mk = |kind| Some(Expr { kind, span });
        match rule {
            // Wrappers with a single child pass through.
            Rule::expr | Rule::paren => self.expr(p.into_inner().next()?),
            Rule::if_expr => {
                let mut it = p.into_inner();
                let c = self.expr(it.next()?)?;
                let a = self.expr(it.next()?)?;
                let b = self.expr(it.next()?)?;
                mk(ExprKind::If(Box::new(c), Box::new(a), Box::new(b)))
            }
            // Left-associative chains: operand (op operand)*
            Rule::or_expr | Rule::and_expr | Rule::sum | Rule::product | Rule::cmp_expr => {
                let mut it = p.into_inner();
                let mut acc = self.expr(it.next()?)?;
                let mut chain = 0;
                while let Some(op) = it.next() {
                    chain += 1;
                    if chain > MAX_CHAIN {
                        self.diags.push(Diagnostic::error(
                            span,
                            format!("more than {MAX_CHAIN} operators in a row"),
                            "split this expression into parameters",
                        ));
                        return None;
                    }
                    let op = match op.as_rule() {
                        Rule::or_op => BinOp::Or,
                        Rule::and_op => BinOp::And,
                        Rule::add => BinOp::Add,
                        Rule::sub => BinOp::Sub,
                        Rule::mul => BinOp::Mul,
                        Rule::div => BinOp::Div,
                        _ => match op.as_str() {
                            "<" => BinOp::Lt,
                            "<=" => BinOp::Le,
                            ">" => BinOp::Gt,
                            ">=" => BinOp::Ge,
                            "==" => BinOp::Eq,
                            _ => BinOp::Ne,
                        },
                    };
                    let rhs = self.expr(it.next()?)?;
                    let s = acc.span.join(rhs.span);
                    acc = Expr {
                        kind: ExprKind::Binary(op, Box::new(acc), Box::new(rhs)),
                        span: s,
                    };
                }
                Some(acc)
            }
            // Prefix operators: op* operand
            Rule::not_expr | Rule::unary => {
                let mut ops = Vec::new();
                let mut operand = None;
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::not_op => ops.push((UnOp::Not, self.span(&c))),
                        Rule::neg => ops.push((UnOp::Neg, self.span(&c))),
                        _ => operand = Some(c),
                    }
                }
                if ops.len() > MAX_CHAIN {
                    self.diags.push(Diagnostic::error(
                        span,
                        format!("more than {MAX_CHAIN} prefix operators in a row"),
                        "remove the repeated `-` or `not`",
                    ));
                    return None;
                }
                let mut e = self.expr(operand?)?;
                for (op, s) in ops.into_iter().rev() {
                    let s = s.join(e.span);
                    e = Expr {
                        kind: ExprKind::Unary(op, Box::new(e)),
                        span: s,
                    };
                }
                Some(e)
            }
            // power = postfix ("^" unary)?   (right-associative through unary)
            Rule::power => {
                let mut it = p.into_inner();
                let base = self.expr(it.next()?)?;
                match (it.next(), it.next()) {
                    (Some(_), Some(exp)) => {
                        let exp = self.expr(exp)?;
                        mk(ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(exp)))
                    }
                    _ => Some(base),
                }
            }
            // postfix = primary unit?
            Rule::postfix => {
                let mut it = p.into_inner();
                let e = self.expr(it.next()?)?;
                match it.next() {
                    Some(u) => {
                        let unit = self.unit(u);
                        mk(ExprKind::WithUnit(Box::new(e), unit))
                    }
                    None => Some(e),
                }
            }
            Rule::number => mk(ExprKind::Num(p.as_str().to_string())),
            Rule::ident => mk(ExprKind::Name(self.ident(p))),
            Rule::call => {
                let mut it = p.into_inner();
                let f = self.ident(it.next()?);
                let mut args = Vec::new();
                for a in it {
                    args.push(self.expr(a)?);
                }
                mk(ExprKind::Call(f, args))
            }
            _ => None,
        }
    }

    // unit = "[" unit_term (unit_op unit_term)* "]"
    fn unit(&mut self, p: P) -> Unit {
        let span = self.span(&p);
        let mut terms = Vec::new();
        let mut divide = false;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::unit_op => divide = c.as_str() == "/",
                _ => {
                    let tspan = self.span(&c);
                    let mut name = None;
                    let mut exp: i32 = 1;
                    for t in c.into_inner() {
                        match t.as_rule() {
                            Rule::unit_name => name = Some(self.ident(t)),
                            Rule::unit_exp => {
                                exp = match t.as_str().parse::<i32>() {
                                    Ok(v) if v.abs() <= 64 => v,
                                    _ => {
                                        self.diags.push(Diagnostic::error(
                                            self.span(&t),
                                            "unit exponent out of range",
                                            "expected an integer between -64 and 64",
                                        ));
                                        1
                                    }
                                }
                            }
                            _ => {}
                        }
                    }
                    terms.push(UnitTerm {
                        name,
                        exp: if divide { -exp } else { exp },
                        span: tspan,
                    });
                }
            }
        }
        Unit { terms, span }
    }
}

#[cfg(test)]
mod tests;
