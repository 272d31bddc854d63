//! Parse stage output: the syntax tree of a .flex file, every node with its byte span.

use std::fmt;

/// A byte range in the source text, `start..end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Span {
    /// Byte offset of the first character.
    pub start: usize,
    /// Byte offset one past the last character.
    pub end: usize,
}

impl Span {
    /// The span `start..end`.
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }
    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
}

/// A name as written in the source (parameter, component, field, unit or function), with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name's text.
    pub name: String,
    /// Where the name is written.
    pub span: Span,
}

impl fmt::Display for Ident {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}

/// A prefix operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    /// `-a`
    Neg,
    /// `not a`
    Not,
}

/// An infix operator, arithmetic, comparison or logical.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`
    Mul,
    /// `a / b`
    Div,
    /// `a ^ b`
    Pow,
    /// `a < b`
    Lt,
    /// `a <= b`
    Le,
    /// `a > b`
    Gt,
    /// `a >= b`
    Ge,
    /// `a == b`
    Eq,
    /// `a != b`
    Ne,
    /// `a and b`
    And,
    /// `a or b`
    Or,
}

impl BinOp {
    /// The operator as written in .flex source (`"+"`, `"<="`, `"and"`).
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::And => "and",
            BinOp::Or => "or",
        }
    }
    /// Whether it is one of `<`, `<=`, `>`, `>=`, `==`, `!=`.
    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne
        )
    }
    /// Whether it is `and` or `or`.
    pub fn is_logical(self) -> bool {
        matches!(self, BinOp::And | BinOp::Or)
    }
}

/// The forms of a .flex expression.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A numeric literal, kept as written so that the symbolic stage can read it exactly.
    Num(String),
    /// `l`: a name read in an expression (a parameter, a signal, `t`, `x`, `pi`).
    Name(Ident),
    /// `-a`, `not a`
    Unary(UnOp, Box<Expr>),
    /// `a + b`, `a < b`, `a and b`, …
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `f(a, b)`: a built-in function applied to its arguments.
    Call(Ident, Vec<Expr>),
    /// `if c then a else b`
    If(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `1.61 [m]`, `(a*b) [N*m]`: the value times the unit's SI factor.
    WithUnit(Box<Expr>, Unit),
}

/// An expression node with its source span.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// Which form it is.
    pub kind: ExprKind,
    /// Where it is written.
    pub span: Span,
}

/// `[N*m*s/rad]`: terms multiplied or divided left to right.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    /// The terms in the order written.
    pub terms: Vec<UnitTerm>,
    /// Where the bracketed unit is written, brackets included.
    pub span: Span,
}

/// One factor of a unit, `m` or `s^2`, with its exponent.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitTerm {
    /// The unit name; `None` for the literal `1` of `[1/s]`.
    pub name: Option<Ident>,
    /// Exponent, already negated for terms after `/`.
    pub exp: i32,
    /// Where the term is written.
    pub span: Span,
}

/// The right-hand side of a field: an expression, a list or a discretisation method.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// An expression, `1.2 [kg/m]`.
    Expr(Expr),
    /// `[a, b, c]`, with the span of the whole bracketed list.
    List(Vec<Expr>, Span),
    /// `lumped(joints = 3)`, `modes(4)`, `rigid`
    Method(Method),
}

impl Value {
    /// Where the whole value is written.
    pub fn span(&self) -> Span {
        match self {
            Value::Expr(e) => e.span,
            Value::List(_, s) => *s,
            Value::Method(m) => m.span,
        }
    }
}

/// `lumped(joints = 3, layout = uniform)`, `modes(4)`, `rigid`.
#[derive(Clone, Debug, PartialEq)]
pub struct Method {
    /// The method's name: `lumped`, `modes`, `ritz`, `elements` or `rigid`.
    pub name: Ident,
    /// The bracketed arguments in the order written; empty when there are none.
    pub args: Vec<MethodArg>,
    /// Where the method is written, arguments included.
    pub span: Span,
}

/// One argument of a discretisation method.
#[derive(Clone, Debug, PartialEq)]
pub enum MethodArg {
    /// `joints = 3`
    Named(Ident, Value),
    /// `joints at [l/8, l/2, 7*l/8]`
    At(Ident, Vec<Expr>, Span),
    /// `4` in `modes(4)`
    Positional(Expr),
}

/// `name = value` inside a `link`, `actuator`, `payload` or `experiment` block.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// The field's name.
    pub name: Ident,
    /// The value after `=`.
    pub value: Value,
    /// Where the whole field is written.
    pub span: Span,
}

/// `blade.joint(2).deflection.rate`
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// The dot-separated segments in order.
    pub segs: Vec<PathSeg>,
    /// Where the whole path is written.
    pub span: Span,
}

/// One segment of a path, `joint(2)` or `rate`.
#[derive(Clone, Debug, PartialEq)]
pub struct PathSeg {
    /// The segment's name.
    pub name: Ident,
    /// The bracketed argument, the `2` of `joint(2)`; `None` when absent.
    pub arg: Option<Expr>,
    /// Where the segment is written.
    pub span: Span,
}

impl fmt::Display for Path {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.segs.iter().enumerate() {
            if i > 0 {
                f.write_str(".")?;
            }
            f.write_str(&s.name.name)?;
            match &s.arg {
                Some(Expr {
                    kind: ExprKind::Num(n),
                    ..
                }) => write!(f, "({n})")?,
                Some(_) => f.write_str("(…)")?,
                None => {}
            }
        }
        Ok(())
    }
}

/// One line of an `experiment` block.
#[derive(Clone, Debug, PartialEq)]
pub enum ExpItem {
    /// `duration = 2 [s]`
    Field(Field),
    /// `initial blade.joint(1).angle = 0.1`, with the span of the whole line.
    Initial(Path, Expr, Span),
}

/// The statement forms of a .flex file.
#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// `model name`
    Model(Ident),
    /// `param name = expr`
    Param(Ident, Expr),
    /// `link name { fields }`
    Link(Ident, Vec<Field>),
    /// `actuator name { fields }`
    Actuator(Ident, Vec<Field>),
    /// `payload name { fields }`
    Payload(Ident, Vec<Field>),
    /// `chain = a, b, c`: the components from base to tip.
    Chain(Vec<Ident>),
    /// `gravity = expr`
    Gravity(Expr),
    /// `input name = path`
    Input(Ident, Path),
    /// `output name = path`
    Output(Ident, Path),
    /// `experiment name { items }`
    Experiment(Ident, Vec<ExpItem>),
}

/// One top-level statement with its source span.
#[derive(Clone, Debug, PartialEq)]
pub struct Statement {
    /// Which statement it is.
    pub kind: StmtKind,
    /// Where the statement is written.
    pub span: Span,
}

/// A whole parsed .flex file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct File {
    /// The statements in source order.
    pub statements: Vec<Statement>,
}
