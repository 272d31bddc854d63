//! Parse stage output: the syntax tree of a .flex file, every node with its byte span.

use std::fmt;

/// A byte range in the source text, `start..end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }
    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

impl fmt::Display for Ident {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    Neg,
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

impl BinOp {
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
    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne
        )
    }
    pub fn is_logical(self) -> bool {
        matches!(self, BinOp::And | BinOp::Or)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A numeric literal, kept as written so that the symbolic stage can read it exactly.
    Num(String),
    Name(Ident),
    Unary(UnOp, Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Call(Ident, Vec<Expr>),
    If(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `1.61 [m]`, `(a*b) [N*m]`: the value times the unit's SI factor.
    WithUnit(Box<Expr>, Unit),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

/// `[N*m*s/rad]`: terms multiplied or divided left to right.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    pub terms: Vec<UnitTerm>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct UnitTerm {
    /// The unit name; `None` for the literal `1` of `[1/s]`.
    pub name: Option<Ident>,
    /// Exponent, already negated for terms after `/`.
    pub exp: i32,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Expr(Expr),
    List(Vec<Expr>, Span),
    Method(Method),
}

impl Value {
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
    pub name: Ident,
    pub args: Vec<MethodArg>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum MethodArg {
    Named(Ident, Value),
    /// `joints at [l/8, l/2, 7*l/8]`
    At(Ident, Vec<Expr>, Span),
    Positional(Expr),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub name: Ident,
    pub value: Value,
    pub span: Span,
}

/// `blade.joint(2).deflection.rate`
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    pub segs: Vec<PathSeg>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PathSeg {
    pub name: Ident,
    pub arg: Option<Expr>,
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

#[derive(Clone, Debug, PartialEq)]
pub enum ExpItem {
    Field(Field),
    Initial(Path, Expr, Span),
}

#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    Model(Ident),
    Param(Ident, Expr),
    Link(Ident, Vec<Field>),
    Actuator(Ident, Vec<Field>),
    Payload(Ident, Vec<Field>),
    Chain(Vec<Ident>),
    Gravity(Expr),
    Input(Ident, Path),
    Output(Ident, Path),
    Experiment(Ident, Vec<ExpItem>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Statement {
    pub kind: StmtKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Default)]
pub struct File {
    pub statements: Vec<Statement>,
}
