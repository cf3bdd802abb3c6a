//! The plain-math formula language of the Hock-Schittkowski reference file.
//!
//! Grammar (lowest to highest precedence):
//!
//! ```text
//! expr    := term  (('+' | '-') term)*
//! term    := unary (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := primary ('^' exponent)?          right-associative
//! exponent:= ('-' | '+') exponent | power
//! primary := number | name | name '[' expr (',' expr)* ']'
//!          | func '(' expr ')' | ('sum' | 'prod') '(' expr 'for' name 'in' expr '..' expr ')'
//!          | '(' expr ')'
//! ```
//!
//! `^` binds tighter than unary minus (`-x1^2 = -(x1^2)`). Formulas are first
//! parsed into a small syntax tree ([`Ast`]) and then *lowered* into an
//! [`ExprGraph`] under an environment of data, definitions and integer loop
//! variables; comprehensions and indices are resolved during lowering.

use super::expr::{BinaryOp, ExprGraph, NodeId, UnaryOp};
use std::collections::HashMap;

/// A lexical token.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Token {
    /// A number literal.
    Num(f64),
    /// A name: letters, digits, `_`, `*` after the first letter is not allowed.
    Ident(String),
    /// `..`
    DotDot,
    /// `<=`
    Le,
    /// `>=`
    Ge,
    /// Any other single character: `+ - * / ^ ( ) [ ] , : = < > ;`.
    Sym(char),
}

/// Splits a formula into tokens.
pub(crate) fn tokenize(text: &str) -> Result<Vec<Token>, String> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(&c) = chars.get(i) {
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            let start = i;
            while chars.get(i).is_some_and(|d| d.is_ascii_digit()) {
                i += 1;
            }
            if chars.get(i) == Some(&'.') && chars.get(i + 1) != Some(&'.') {
                i += 1;
                while chars.get(i).is_some_and(|d| d.is_ascii_digit()) {
                    i += 1;
                }
            }
            if matches!(chars.get(i), Some('e' | 'E')) {
                let mut j = i + 1;
                if matches!(chars.get(j), Some('+' | '-')) {
                    j += 1;
                }
                if chars.get(j).is_some_and(|d| d.is_ascii_digit()) {
                    i = j;
                    while chars.get(i).is_some_and(|d| d.is_ascii_digit()) {
                        i += 1;
                    }
                }
            }
            let s: String = chars[start..i].iter().collect();
            let v: f64 = s.parse().map_err(|_| format!("bad number `{s}`"))?;
            out.push(Token::Num(v));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while chars
                .get(i)
                .is_some_and(|d| d.is_alphanumeric() || *d == '_')
            {
                i += 1;
            }
            out.push(Token::Ident(chars[start..i].iter().collect()));
        } else {
            let next = chars.get(i + 1).copied();
            match (c, next) {
                ('.', Some('.')) => {
                    out.push(Token::DotDot);
                    i += 2;
                }
                ('<', Some('=')) => {
                    out.push(Token::Le);
                    i += 2;
                }
                ('>', Some('=')) => {
                    out.push(Token::Ge);
                    i += 2;
                }
                ('*', Some('*')) => {
                    out.push(Token::Sym('^'));
                    i += 2;
                }
                (
                    '+' | '-' | '*' | '/' | '^' | '(' | ')' | '[' | ']' | ',' | ':' | '=' | '<'
                    | '>' | ';',
                    _,
                ) => {
                    out.push(Token::Sym(c));
                    i += 1;
                }
                _ => return Err(format!("unexpected character `{c}`")),
            }
        }
    }
    Ok(out)
}

/// Kind of comprehension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reduce {
    /// `sum(...)`.
    Sum,
    /// `prod(...)`.
    Prod,
}

/// The syntax tree of a formula.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Ast {
    /// A number.
    Num(f64),
    /// A bare name.
    Name(String),
    /// `name[i]` or `name[i, j]`.
    Index(String, Vec<Ast>),
    /// `f(a)` or `f(a, b)`.
    Call(String, Vec<Ast>),
    /// `sum(body for var in from..to)` / `prod(...)`.
    Reduce {
        /// Sum or product.
        kind: Reduce,
        /// The summand.
        body: Box<Ast>,
        /// The loop variable.
        var: String,
        /// First value (inclusive).
        from: Box<Ast>,
        /// Last value (inclusive).
        to: Box<Ast>,
    },
    /// `-a`.
    Neg(Box<Ast>),
    /// `a op b`.
    Bin(BinaryOp, Box<Ast>, Box<Ast>),
}

/// A recursive-descent parser over a token slice.
pub(crate) struct Parser<'a> {
    tokens: &'a [Token],
    pos: usize,
}

impl<'a> Parser<'a> {
    /// A parser at the start of `tokens`.
    pub(crate) fn new(tokens: &'a [Token]) -> Self {
        Self { tokens, pos: 0 }
    }

    /// The current token.
    pub(crate) fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.pos)
    }

    /// Position of the next token.
    pub(crate) fn position(&self) -> usize {
        self.pos
    }

    /// Whether all tokens are consumed.
    pub(crate) fn at_end(&self) -> bool {
        self.pos >= self.tokens.len()
    }

    fn bump(&mut self) -> Option<Token> {
        let t = self.tokens.get(self.pos).cloned();
        self.pos += 1;
        t
    }

    /// Consumes `sym` if it is next.
    pub(crate) fn eat(&mut self, sym: char) -> bool {
        if self.peek() == Some(&Token::Sym(sym)) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    /// Consumes `sym` or fails.
    pub(crate) fn expect(&mut self, sym: char) -> Result<(), String> {
        if self.eat(sym) {
            Ok(())
        } else {
            Err(format!("expected `{sym}`, found {}", describe(self.peek())))
        }
    }

    /// Consumes the keyword `word` if it is next.
    pub(crate) fn eat_word(&mut self, word: &str) -> bool {
        if matches!(self.peek(), Some(Token::Ident(s)) if s == word) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    /// Consumes a name or fails.
    pub(crate) fn ident(&mut self) -> Result<String, String> {
        match self.bump() {
            Some(Token::Ident(s)) => Ok(s),
            other => Err(format!(
                "expected a name, found {}",
                describe(other.as_ref())
            )),
        }
    }

    /// Consumes `..` or fails.
    pub(crate) fn expect_dotdot(&mut self) -> Result<(), String> {
        match self.bump() {
            Some(Token::DotDot) => Ok(()),
            other => Err(format!("expected `..`, found {}", describe(other.as_ref()))),
        }
    }

    /// Parses an expression.
    pub(crate) fn expr(&mut self) -> Result<Ast, String> {
        let mut lhs = self.term()?;
        loop {
            let op = if self.eat('+') {
                BinaryOp::Add
            } else if self.eat('-') {
                BinaryOp::Sub
            } else {
                return Ok(lhs);
            };
            let rhs = self.term()?;
            lhs = Ast::Bin(op, Box::new(lhs), Box::new(rhs));
        }
    }

    fn term(&mut self) -> Result<Ast, String> {
        let mut lhs = self.unary()?;
        loop {
            let op = if self.eat('*') {
                BinaryOp::Mul
            } else if self.eat('/') {
                BinaryOp::Div
            } else {
                return Ok(lhs);
            };
            let rhs = self.unary()?;
            lhs = Ast::Bin(op, Box::new(lhs), Box::new(rhs));
        }
    }

    fn unary(&mut self) -> Result<Ast, String> {
        if self.eat('-') {
            Ok(Ast::Neg(Box::new(self.unary()?)))
        } else if self.eat('+') {
            self.unary()
        } else {
            self.power()
        }
    }

    fn power(&mut self) -> Result<Ast, String> {
        let base = self.primary()?;
        if self.eat('^') {
            let exponent = self.exponent()?;
            Ok(Ast::Bin(BinaryOp::Pow, Box::new(base), Box::new(exponent)))
        } else {
            Ok(base)
        }
    }

    fn exponent(&mut self) -> Result<Ast, String> {
        if self.eat('-') {
            Ok(Ast::Neg(Box::new(self.exponent()?)))
        } else if self.eat('+') {
            self.exponent()
        } else {
            self.power()
        }
    }

    fn primary(&mut self) -> Result<Ast, String> {
        match self.bump() {
            Some(Token::Num(v)) => Ok(Ast::Num(v)),
            Some(Token::Sym('(')) => {
                let e = self.expr()?;
                self.expect(')')?;
                Ok(e)
            }
            Some(Token::Ident(name)) => {
                if self.eat('[') {
                    let mut args = vec![self.expr()?];
                    while self.eat(',') {
                        args.push(self.expr()?);
                    }
                    self.expect(']')?;
                    Ok(Ast::Index(name, args))
                } else if self.eat('(') {
                    if name == "sum" || name == "prod" {
                        let body = self.expr()?;
                        if !self.eat_word("for") {
                            return Err(format!("expected `for` in `{name}(...)`"));
                        }
                        let var = self.ident()?;
                        if !self.eat_word("in") && !self.eat('=') {
                            return Err("expected `in` after the loop variable".into());
                        }
                        let from = self.expr()?;
                        self.expect_dotdot()?;
                        let to = self.expr()?;
                        self.expect(')')?;
                        let kind = if name == "sum" {
                            Reduce::Sum
                        } else {
                            Reduce::Prod
                        };
                        return Ok(Ast::Reduce {
                            kind,
                            body: Box::new(body),
                            var,
                            from: Box::new(from),
                            to: Box::new(to),
                        });
                    }
                    let mut args = vec![self.expr()?];
                    while self.eat(',') {
                        args.push(self.expr()?);
                    }
                    self.expect(')')?;
                    Ok(Ast::Call(name, args))
                } else {
                    Ok(Ast::Name(name))
                }
            }
            other => Err(format!(
                "expected a number, name or `(`, found {}",
                describe(other.as_ref())
            )),
        }
    }
}

/// A token for messages.
pub(crate) fn describe(t: Option<&Token>) -> String {
    match t {
        None => "the end of the formula".into(),
        Some(Token::Num(v)) => format!("number {v}"),
        Some(Token::Ident(s)) => format!("`{s}`"),
        Some(Token::DotDot) => "`..`".into(),
        Some(Token::Le) => "`<=`".into(),
        Some(Token::Ge) => "`>=`".into(),
        Some(Token::Sym(c)) => format!("`{c}`"),
    }
}

/// Parses a whole token slice as one expression.
pub(crate) fn parse_expr(tokens: &[Token]) -> Result<Ast, String> {
    let mut p = Parser::new(tokens);
    let e = p.expr()?;
    if !p.at_end() {
        return Err(format!(
            "unexpected {} after the formula",
            describe(p.peek())
        ));
    }
    Ok(e)
}

/// Numeric data of a problem: scalars, vectors and matrices (1-based).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Data {
    /// A number.
    Scalar(f64),
    /// A vector, stored 0-based.
    Vector(Vec<f64>),
    /// A dense matrix, row-major, stored 0-based.
    Matrix {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
        /// Row-major entries.
        values: Vec<f64>,
    },
}

/// An intermediate quantity defined in terms of the variables.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Definition {
    /// `NAME = E`.
    Scalar(NodeId),
    /// `NAME[i] = E for i in a..b` (keys are the integer indices).
    Indexed(HashMap<Vec<i64>, NodeId>),
}

/// What names mean while lowering.
#[derive(Debug, Default)]
pub(crate) struct Env {
    /// Number of variables (also available as the name `n`).
    pub n: usize,
    /// Data by name.
    pub data: HashMap<String, Data>,
    /// Definitions by name.
    pub defs: HashMap<String, Definition>,
    /// Bound loop variables, innermost last.
    pub loops: Vec<(String, i64)>,
}

impl Env {
    fn loop_value(&self, name: &str) -> Option<i64> {
        self.loops
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }

    /// Lowers `ast` into `graph`.
    pub(crate) fn lower(&mut self, graph: &mut ExprGraph, ast: &Ast) -> Result<NodeId, String> {
        match ast {
            Ast::Num(v) => Ok(graph.constant(*v)),
            Ast::Name(name) => self.lower_name(graph, name),
            Ast::Index(name, args) => {
                let mut idx = Vec::with_capacity(args.len());
                for a in args {
                    idx.push(self.integer(graph, a)?);
                }
                self.lower_index(graph, name, &idx)
            }
            Ast::Call(name, args) => {
                let mut ids = Vec::with_capacity(args.len());
                for a in args {
                    ids.push(self.lower(graph, a)?);
                }
                match (UnaryOp::from_name(name), ids.as_slice()) {
                    (Some(op), [a]) => Ok(graph.unary(op, *a)),
                    (None, [a, b]) if name == "atan2" => Ok(graph.binary(BinaryOp::Atan2, *a, *b)),
                    _ => Err(format!(
                        "unknown function `{name}` of {} argument(s)",
                        ids.len()
                    )),
                }
            }
            Ast::Reduce {
                kind,
                body,
                var,
                from,
                to,
            } => {
                let a = self.integer(graph, from)?;
                let b = self.integer(graph, to)?;
                if b.saturating_sub(a) > 10_000_000 {
                    return Err(format!("range {a}..{b} is too long"));
                }
                let mut terms = Vec::new();
                for k in a..=b {
                    self.loops.push((var.clone(), k));
                    let t = self.lower(graph, body);
                    self.loops.pop();
                    terms.push(t?);
                }
                Ok(match kind {
                    Reduce::Sum => graph.sum(&terms),
                    Reduce::Prod => graph.product(&terms),
                })
            }
            Ast::Neg(a) => {
                let a = self.lower(graph, a)?;
                Ok(graph.neg(a))
            }
            Ast::Bin(op, a, b) => {
                let a = self.lower(graph, a)?;
                let b = self.lower(graph, b)?;
                Ok(graph.binary(*op, a, b))
            }
        }
    }

    /// Lowers `ast` and requires an integer constant (an index or a range end).
    pub(crate) fn integer(&mut self, graph: &mut ExprGraph, ast: &Ast) -> Result<i64, String> {
        let id = self.lower(graph, ast)?;
        let v = graph
            .constant_value(id)
            .ok_or_else(|| "an index or range must not depend on x".to_string())?;
        if v.fract() != 0.0 || !v.is_finite() || v.abs() > 1e15 {
            return Err(format!("index {v} is not an integer"));
        }
        // Exact: v is an integer below 2^53 in magnitude.
        Ok(v as i64)
    }

    /// Lowers `ast` and requires a constant (a bound, a data entry).
    pub(crate) fn constant(&mut self, graph: &mut ExprGraph, ast: &Ast) -> Result<f64, String> {
        let id = self.lower(graph, ast)?;
        graph
            .constant_value(id)
            .ok_or_else(|| "expected a constant, found a formula in x".to_string())
    }

    fn variable(&self, graph: &mut ExprGraph, k: i64) -> Result<NodeId, String> {
        if k < 1 || k > self.n as i64 {
            return Err(format!("variable x{k} outside x1..x{}", self.n));
        }
        Ok(graph.var((k - 1) as usize))
    }

    fn lower_name(&mut self, graph: &mut ExprGraph, name: &str) -> Result<NodeId, String> {
        if let Some(v) = self.loop_value(name) {
            return Ok(graph.constant(v as f64));
        }
        match self.defs.get(name) {
            Some(Definition::Scalar(id)) => return Ok(*id),
            Some(Definition::Indexed(_)) => {
                return Err(format!("`{name}` is indexed: write `{name}[i]`"))
            }
            None => {}
        }
        match self.data.get(name) {
            Some(Data::Scalar(v)) => return Ok(graph.constant(*v)),
            Some(_) => return Err(format!("`{name}` is a vector or matrix: index it")),
            None => {}
        }
        if let Some(k) = variable_number(name) {
            return self.variable(graph, k);
        }
        // `xk` with `k` a loop variable.
        if let Some(rest) = name.strip_prefix('x') {
            if let Some(k) = self.loop_value(rest) {
                return self.variable(graph, k);
            }
        }
        match name {
            "pi" => Ok(graph.constant(std::f64::consts::PI)),
            "n" => Ok(graph.constant(self.n as f64)),
            "inf" | "infinity" => Ok(graph.constant(f64::INFINITY)),
            _ => Err(format!("unknown name `{name}`")),
        }
    }

    fn lower_index(
        &mut self,
        graph: &mut ExprGraph,
        name: &str,
        idx: &[i64],
    ) -> Result<NodeId, String> {
        if name == "x" {
            return match idx {
                [k] => self.variable(graph, *k),
                _ => Err("x takes one index".into()),
            };
        }
        if let Some(def) = self.defs.get(name) {
            return match def {
                Definition::Indexed(map) => map
                    .get(idx)
                    .copied()
                    .ok_or_else(|| format!("`{name}{idx:?}` is not defined")),
                Definition::Scalar(_) => Err(format!("`{name}` is not indexed")),
            };
        }
        let value = match (self.data.get(name), idx) {
            (Some(Data::Vector(v)), [i]) => one_based(*i, v.len()).and_then(|i| v.get(i)),
            (Some(Data::Matrix { rows, cols, values }), [i, j]) => {
                match (one_based(*i, *rows), one_based(*j, *cols)) {
                    (Some(i), Some(j)) => values.get(i * cols + j),
                    _ => None,
                }
            }
            (Some(_), _) => return Err(format!("wrong number of indices for `{name}`")),
            (None, _) => return Err(format!("unknown vector, matrix or definition `{name}`")),
        };
        let v = value.ok_or_else(|| format!("index {idx:?} out of range for `{name}`"))?;
        Ok(graph.constant(*v))
    }
}

/// The 0-based position of a 1-based index `k ≤ len`.
fn one_based(k: i64, len: usize) -> Option<usize> {
    let k = usize::try_from(k).ok()?;
    (1..=len).contains(&k).then(|| k - 1)
}

/// `x12` → 12.
pub(crate) fn variable_number(name: &str) -> Option<i64> {
    let digits = name.strip_prefix('x')?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(text: &str, x: &[f64]) -> f64 {
        let tokens = tokenize(text).unwrap();
        let ast = parse_expr(&tokens).unwrap();
        let mut env = Env {
            n: x.len(),
            ..Env::default()
        };
        let mut g = ExprGraph::new();
        let id = env.lower(&mut g, &ast).unwrap();
        g.eval(id, x)
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(eval("-x1^2", &[3.0]), -9.0);
        assert_eq!(eval("2^3^2", &[]), 512.0);
        assert_eq!(eval("2/3*3", &[]), 2.0);
        assert_eq!(eval("x1^-2", &[2.0]), 0.25);
        assert_eq!(eval("1 - 2 - 3", &[]), -4.0);
        assert!((eval("log(x1)^2", &[std::f64::consts::E]) - 1.0).abs() < 1e-15);
        assert_eq!(eval("x[1+1]*x2", &[1.0, 3.0]), 9.0);
    }

    #[test]
    fn comprehensions() {
        assert_eq!(eval("sum(i^2 for i in 1..3)", &[]), 14.0);
        assert_eq!(eval("sum(i for i in 3..2)", &[]), 0.0);
        assert_eq!(eval("prod(x[i] for i in 1..3)", &[2.0, 3.0, 4.0]), 24.0);
        assert_eq!(
            eval("sum(sum(i*j for i in 1..j) for j in 1..2)", &[]),
            1.0 + 2.0 + 4.0
        );
    }

    #[test]
    fn range_dots_after_integers() {
        let t = tokenize("1..99").unwrap();
        assert_eq!(t, vec![Token::Num(1.0), Token::DotDot, Token::Num(99.0)]);
        let t = tokenize("1e-5 2.5E3 .5").unwrap();
        assert_eq!(
            t,
            vec![Token::Num(1e-5), Token::Num(2500.0), Token::Num(0.5)]
        );
    }

    #[test]
    fn errors_are_messages() {
        assert!(tokenize("x1 $ 2").is_err());
        assert!(parse_expr(&tokenize("x1 +").unwrap()).is_err());
        let mut env = Env {
            n: 2,
            ..Env::default()
        };
        let mut g = ExprGraph::new();
        let ast = parse_expr(&tokenize("x3").unwrap()).unwrap();
        assert!(env.lower(&mut g, &ast).is_err());
        let ast = parse_expr(&tokenize("foo(x1)").unwrap()).unwrap();
        assert!(env.lower(&mut g, &ast).is_err());
    }
}
