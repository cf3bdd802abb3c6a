//! Hock-Schittkowski test problems written in the plain-math text format.
//!
//! The format is the one of the reference file `hock-schittkowski.md`: one
//! `### NAME` section per problem with a header line
//! (`n = 2, 1 equality, 0 inequality constraints, ...`), a `text` block holding
//! data, definitions, the objective, equality constraints `c(x) = 0`,
//! inequality constraints `g(x) ≥ 0`, bounds, `x0` and the published `f*`,
//! and bullets, among them Ipopt's iteration count. The formula language is
//! described in [`crate::nl::plain_math`]'s grammar; the parser is general
//! (no per-problem code).
//!
//! Each problem becomes a [`ProblemExpr`] with equalities as `g_l = g_u = 0`
//! and inequalities as `[0, ∞)`, equalities first, in the order written.

use crate::nl::expr::{ConstraintExpr, ExprGraph, ProblemExpr, Sense};
use crate::nl::plain_math::{
    describe, parse_expr, tokenize, variable_number, Data, Definition, Env, Parser, Token,
};
use crate::nl::{CompiledNlp, NlError};
use std::collections::HashMap;

/// One parsed test problem.
#[derive(Debug, Clone, PartialEq)]
pub struct HsProblem {
    /// The problem's name, e.g. `"HS71"`.
    pub name: String,
    /// Number of variables.
    pub n: usize,
    /// Number of equality constraints (the first ones of [`ProblemExpr::constraints`]).
    pub n_equality: usize,
    /// Number of inequality constraints (the remaining ones).
    pub n_inequality: usize,
    /// The published starting point (may lie outside the bounds).
    pub x0: Vec<f64>,
    /// Lower variable bounds (`-∞` when absent).
    pub x_lower: Vec<f64>,
    /// Upper variable bounds (`+∞` when absent).
    pub x_upper: Vec<f64>,
    /// The published optimal objective value.
    pub f_star: f64,
    /// Ipopt's iteration count on the reference model, when given.
    pub ipopt_iterations: Option<usize>,
    /// The problem as an expression graph.
    pub expr: ProblemExpr,
}

impl HsProblem {
    /// The problem compiled by the model, with exact sparse derivatives.
    ///
    /// # Errors
    /// [`NlError::Model`] when the model rejects the data.
    pub fn nlp(&self) -> Result<CompiledNlp, NlError> {
        CompiledNlp::new(&self.expr)
    }
}

/// Reads and parses a document in this format from a file.
///
/// # Errors
/// [`NlError::Io`] when the file cannot be read, else as [`parse_document`].
pub fn read_document(path: &std::path::Path) -> Result<Vec<HsProblem>, NlError> {
    let text = std::fs::read_to_string(path).map_err(|e| NlError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_document(&text)
}

/// Parses every `### NAME` problem of a document in this format.
///
/// # Errors
/// [`NlError::PlainMath`] naming the problem and the line of the first
/// malformed statement, or a header whose counts disagree with the body.
pub fn parse_document(text: &str) -> Result<Vec<HsProblem>, NlError> {
    let lines: Vec<&str> = text.lines().collect();
    let table = summary_iterations(&lines);
    let mut problems = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let Some(name) = lines[i].strip_prefix("### ") else {
            i += 1;
            continue;
        };
        let name = name.trim().to_string();
        let start = i + 1;
        let mut end = start;
        while end < lines.len() && !lines[end].starts_with("## ") && !lines[end].starts_with("### ")
        {
            end += 1;
        }
        let section: Vec<(usize, &str)> = (start..end).map(|k| (k + 1, lines[k])).collect();
        let mut p = parse_section(&name, &section)?;
        if p.ipopt_iterations.is_none() {
            p.ipopt_iterations = table.get(&name).copied();
        }
        problems.push(p);
        i = end;
    }
    Ok(problems)
}

/// Iteration counts from the summary table (`| HS1 | ... | 25 |`).
fn summary_iterations(lines: &[&str]) -> HashMap<String, usize> {
    let mut out = HashMap::new();
    let mut iter_col = None;
    for line in lines {
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        if !line.trim_start().starts_with('|') {
            iter_col = None;
            continue;
        }
        if let Some(k) = cells.iter().position(|c| c.contains("iterations")) {
            iter_col = Some(k);
            continue;
        }
        if let (Some(k), Some(name)) = (iter_col, cells.first()) {
            if let Some(Ok(v)) = cells.get(k).map(|c| c.parse::<usize>()) {
                out.insert((*name).to_string(), v);
            }
        }
    }
    out
}

/// What a problem's header line announces.
struct Header {
    n: usize,
    n_eq: usize,
    n_ineq: usize,
}

/// `n = 2, 1 equality, 0 inequality constraints, ...`
fn parse_header(text: &str) -> Option<Header> {
    let mut n = None;
    let mut n_eq = None;
    let mut n_ineq = None;
    for part in text.split(',') {
        let part = part.trim();
        if let Some(v) = part.strip_prefix("n =") {
            n = v.trim().parse().ok();
        } else if let Some((Ok(count), what)) =
            part.split_once(' ').map(|(c, w)| (c.parse::<usize>(), w))
        {
            if what.starts_with("equality") {
                n_eq = Some(count);
            } else if what.starts_with("inequality") {
                n_ineq = Some(count);
            }
        }
    }
    Some(Header {
        n: n?,
        n_eq: n_eq?,
        n_ineq: n_ineq?,
    })
}

/// Which part of the problem block a line belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Block {
    None,
    Data,
    Definitions,
    Equalities,
    Inequalities,
    Bounds,
}

/// A statement of the text block: its first line number and its text,
/// continuation lines joined while brackets are open.
struct Stmt {
    line: usize,
    text: String,
    indented: bool,
}

fn statements(lines: &[(usize, &str)]) -> Vec<Stmt> {
    let mut out: Vec<Stmt> = Vec::new();
    let mut depth = 0i64;
    for &(no, raw) in lines {
        if raw.trim().is_empty() {
            continue;
        }
        if depth > 0 {
            if let Some(last) = out.last_mut() {
                last.text.push(' ');
                last.text.push_str(raw.trim());
                depth += bracket_balance(raw);
                continue;
            }
        }
        depth = bracket_balance(raw).max(0);
        out.push(Stmt {
            line: no,
            text: raw.trim().to_string(),
            indented: raw.starts_with(char::is_whitespace),
        });
    }
    out
}

fn bracket_balance(s: &str) -> i64 {
    s.chars()
        .map(|c| match c {
            '(' | '[' => 1,
            ')' | ']' => -1,
            _ => 0,
        })
        .sum()
}

/// Everything gathered while reading one problem.
struct Builder<'a> {
    name: &'a str,
    env: Env,
    graph: ExprGraph,
    objective: Option<(crate::nl::expr::NodeId, Sense)>,
    equalities: Vec<(crate::nl::expr::NodeId, String)>,
    inequalities: Vec<(crate::nl::expr::NodeId, String)>,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    x0: Option<Vec<f64>>,
    f_star: Option<f64>,
    line: usize,
}

impl Builder<'_> {
    fn err(&self, message: impl Into<String>) -> NlError {
        NlError::PlainMath {
            problem: self.name.to_string(),
            line: self.line,
            message: message.into(),
        }
    }

    fn tokens(&self, text: &str) -> Result<Vec<Token>, NlError> {
        tokenize(text).map_err(|m| self.err(m))
    }

    fn expr(&mut self, tokens: &[Token]) -> Result<crate::nl::expr::NodeId, NlError> {
        let ast = parse_expr(tokens).map_err(|m| self.err(m))?;
        self.env
            .lower(&mut self.graph, &ast)
            .map_err(|m| self.err(m))
    }

    fn constant(&mut self, tokens: &[Token]) -> Result<f64, NlError> {
        let ast = parse_expr(tokens).map_err(|m| self.err(m))?;
        let mut scratch = ExprGraph::new();
        self.env
            .constant(&mut scratch, &ast)
            .map_err(|m| self.err(m))
    }
}

fn parse_section(name: &str, lines: &[(usize, &str)]) -> Result<HsProblem, NlError> {
    let header_line = lines
        .iter()
        .find(|(_, l)| l.trim_start().starts_with("n ="))
        .ok_or_else(|| NlError::PlainMath {
            problem: name.to_string(),
            line: lines.first().map_or(0, |l| l.0),
            message: "no header line `n = ..., k equality, l inequality constraints`".into(),
        })?;
    let header = parse_header(header_line.1).ok_or_else(|| NlError::PlainMath {
        problem: name.to_string(),
        line: header_line.0,
        message: "malformed header line".into(),
    })?;
    let open = lines
        .iter()
        .position(|(_, l)| l.trim_start().starts_with("```text"));
    let close = open.and_then(|o| {
        lines[o + 1..]
            .iter()
            .position(|(_, l)| l.trim_start().starts_with("```"))
            .map(|c| o + 1 + c)
    });
    let (Some(open), Some(close)) = (open, close) else {
        return Err(NlError::PlainMath {
            problem: name.to_string(),
            line: header_line.0,
            message: "no ```text block".into(),
        });
    };
    let mut b = Builder {
        name,
        env: Env {
            n: header.n,
            ..Env::default()
        },
        graph: ExprGraph::new(),
        objective: None,
        equalities: Vec::new(),
        inequalities: Vec::new(),
        x_lower: vec![f64::NEG_INFINITY; header.n],
        x_upper: vec![f64::INFINITY; header.n],
        x0: None,
        f_star: None,
        line: header_line.0,
    };
    let stmts = statements(&lines[open + 1..close]);
    let mut block = Block::None;
    let mut k = 0;
    while k < stmts.len() {
        let s = &stmts[k];
        b.line = s.line;
        k += 1;
        if s.indented && !s.text.starts_with('=') {
            match block {
                Block::Data => {
                    // Matrix rows follow their declaration as `row i: (...)` lines.
                    let mut rows = Vec::new();
                    while k < stmts.len() && is_row_line(&stmts[k].text) {
                        rows.push((stmts[k].line, stmts[k].text.clone()));
                        k += 1;
                    }
                    data_statement(&mut b, &s.text, &rows)?;
                }
                Block::Definitions => definition_statement(&mut b, &s.text)?,
                Block::Equalities => constraint_statement(&mut b, &s.text, true)?,
                Block::Inequalities => constraint_statement(&mut b, &s.text, false)?,
                Block::Bounds => bound_statement(&mut b, &s.text)?,
                Block::None => return Err(b.err(format!("unexpected line `{}`", s.text))),
            }
            continue;
        }
        let t = s.text.as_str();
        let lower = t.to_ascii_lowercase();
        if lower.starts_with("data") {
            block = Block::Data;
        } else if lower.starts_with("definitions") {
            block = Block::Definitions;
        } else if lower.starts_with("minimize") || lower.starts_with("maximize") {
            let sense = if lower.starts_with("minimize") {
                Sense::Minimize
            } else {
                Sense::Maximize
            };
            let body = t
                .split_once('=')
                .map(|(_, r)| r)
                .ok_or_else(|| b.err("expected `minimize f(x) = ...`"))?;
            let tokens = b.tokens(body)?;
            let id = b.expr(&tokens)?;
            b.objective = Some((id, sense));
            block = Block::None;
        } else if lower.contains("inequality constraints") {
            block = if lower.ends_with("none") {
                Block::None
            } else {
                Block::Inequalities
            };
        } else if lower.contains("equality constraints") {
            block = if lower.ends_with("none") {
                Block::None
            } else {
                Block::Equalities
            };
        } else if lower.starts_with("bounds") {
            block = if lower.contains("none") {
                Block::None
            } else {
                Block::Bounds
            };
        } else if lower.starts_with("x0") {
            x0_statement(&mut b, t, header.n)?;
            block = Block::None;
        } else if lower.starts_with("published f*") {
            let body = t
                .split_once('=')
                .map(|(_, r)| r)
                .ok_or_else(|| b.err("expected `published f* = value`"))?;
            let tokens = b.tokens(body)?;
            b.f_star = Some(b.constant(&tokens)?);
        } else if t.starts_with('=') {
            // A restatement of the line above (e.g. x0 evaluated): nothing new.
        } else {
            return Err(b.err(format!("unexpected line `{t}`")));
        }
    }
    let after: Vec<&str> = lines[close + 1..].iter().map(|(_, l)| *l).collect();
    let ipopt_iterations = after.iter().find_map(|l| ipopt_bullet_iterations(l));
    finish(b, &header, ipopt_iterations)
}

fn finish(
    b: Builder<'_>,
    header: &Header,
    ipopt_iterations: Option<usize>,
) -> Result<HsProblem, NlError> {
    let (objective, sense) = b.objective.ok_or_else(|| b.err("no objective"))?;
    let x0 = b.x0.clone().ok_or_else(|| b.err("no x0"))?;
    let f_star = b.f_star.ok_or_else(|| b.err("no published f*"))?;
    if b.equalities.len() != header.n_eq || b.inequalities.len() != header.n_ineq {
        return Err(b.err(format!(
            "header announces {} equalities and {} inequalities, the body has {} and {}",
            header.n_eq,
            header.n_ineq,
            b.equalities.len(),
            b.inequalities.len()
        )));
    }
    let mut constraints = Vec::with_capacity(header.n_eq + header.n_ineq);
    let mut constraint_names = Vec::with_capacity(header.n_eq + header.n_ineq);
    for (body, name) in &b.equalities {
        constraints.push(ConstraintExpr {
            body: *body,
            lower: 0.0,
            upper: 0.0,
        });
        constraint_names.push(name.clone());
    }
    for (body, name) in &b.inequalities {
        constraints.push(ConstraintExpr {
            body: *body,
            lower: 0.0,
            upper: f64::INFINITY,
        });
        constraint_names.push(name.clone());
    }
    let expr = ProblemExpr {
        graph: b.graph,
        n: header.n,
        objective,
        sense,
        constraints,
        constraint_names,
        x_lower: b.x_lower.clone(),
        x_upper: b.x_upper.clone(),
        x0: x0.clone(),
        lambda0: None,
    };
    Ok(HsProblem {
        name: b.name.to_string(),
        n: header.n,
        n_equality: header.n_eq,
        n_inequality: header.n_ineq,
        x0,
        x_lower: b.x_lower,
        x_upper: b.x_upper,
        f_star,
        ipopt_iterations,
        expr,
    })
}

/// `- Ipopt: Solve_Succeeded, 25 iterations, ...` → 25.
fn ipopt_bullet_iterations(line: &str) -> Option<usize> {
    let rest = line.trim_start().strip_prefix("- Ipopt:")?;
    rest.split(',').find_map(|part| {
        let part = part.trim();
        let count = part
            .strip_suffix("iterations")
            .or(part.strip_suffix("iteration"))?;
        count.trim().parse().ok()
    })
}

fn is_row_line(text: &str) -> bool {
    let mut words = text.split_whitespace();
    matches!(words.next(), Some("row" | "column" | "col"))
        && words
            .next()
            .is_some_and(|w| w.trim_end_matches(':').parse::<usize>().is_ok())
}

/// Splits tokens at top-level `for` words: the body and the loop clauses.
fn split_for(tokens: &[Token]) -> (&[Token], Vec<&[Token]>) {
    let mut depth = 0i64;
    let mut cuts = Vec::new();
    for (i, t) in tokens.iter().enumerate() {
        match t {
            Token::Sym('(' | '[') => depth += 1,
            Token::Sym(')' | ']') => depth -= 1,
            Token::Ident(w) if w == "for" && depth == 0 => cuts.push(i),
            _ => {}
        }
    }
    let Some(&first) = cuts.first() else {
        return (tokens, Vec::new());
    };
    let mut clauses = Vec::new();
    for (k, &c) in cuts.iter().enumerate() {
        let end = cuts.get(k + 1).copied().unwrap_or(tokens.len());
        let mut clause = &tokens[c + 1..end];
        if let Some((Token::Sym(','), rest)) = clause.split_last() {
            clause = rest;
        }
        clauses.push(clause);
    }
    (&tokens[..first], clauses)
}

/// A loop clause `VAR (= | in) A..B` → the variable and its values.
fn loop_clause(b: &mut Builder<'_>, clause: &[Token]) -> Result<(String, Vec<i64>), NlError> {
    let mut p = Parser::new(clause);
    let var = p.ident().map_err(|m| b.err(m))?;
    if !p.eat('=') && !p.eat_word("in") {
        return Err(b.err(format!("expected `=` or `in` after `for {var}`")));
    }
    let rest = &clause[p.position()..];
    let dots = rest
        .iter()
        .position(|t| *t == Token::DotDot)
        .ok_or_else(|| b.err("expected a range `a..b`"))?;
    let from = integer(b, &rest[..dots])?;
    let to = integer(b, &rest[dots + 1..])?;
    if to.saturating_sub(from) > 10_000_000 {
        return Err(b.err(format!("range {from}..{to} is too long")));
    }
    Ok((var, (from..=to).collect()))
}

fn integer(b: &mut Builder<'_>, tokens: &[Token]) -> Result<i64, NlError> {
    let ast = parse_expr(tokens).map_err(|m| b.err(m))?;
    let mut scratch = ExprGraph::new();
    b.env.integer(&mut scratch, &ast).map_err(|m| b.err(m))
}

/// All combinations of the loop clauses' values (first clause outermost).
fn loop_points(
    b: &mut Builder<'_>,
    clauses: &[&[Token]],
) -> Result<Vec<Vec<(String, i64)>>, NlError> {
    let mut points = vec![Vec::new()];
    for clause in clauses {
        let (var, values) = loop_clause(b, clause)?;
        let mut next = Vec::with_capacity(points.len() * values.len());
        for p in &points {
            for &v in &values {
                let mut q = p.clone();
                q.push((var.clone(), v));
                next.push(q);
            }
        }
        points = next;
    }
    Ok(points)
}

/// Runs `f` with the loop variables of `point` bound.
fn with_loops<T>(
    b: &mut Builder<'_>,
    point: &[(String, i64)],
    f: impl FnOnce(&mut Builder<'_>) -> Result<T, NlError>,
) -> Result<T, NlError> {
    let depth = b.env.loops.len();
    b.env.loops.extend_from_slice(point);
    let r = f(b);
    b.env.loops.truncate(depth);
    r
}

/// `NAME = E` or `NAME[i] = E for i in a..b`.
fn definition_statement(b: &mut Builder<'_>, text: &str) -> Result<(), NlError> {
    let tokens = b.tokens(text)?;
    let (main, clauses) = split_for(&tokens);
    let eq = main
        .iter()
        .position(|t| *t == Token::Sym('='))
        .ok_or_else(|| b.err("expected `NAME = formula`"))?;
    let (lhs, rhs) = (&main[..eq], &main[eq + 1..]);
    let mut p = Parser::new(lhs);
    let name = p.ident().map_err(|m| b.err(m))?;
    let mut index_asts = Vec::new();
    if p.eat('[') {
        loop {
            index_asts.push(p.expr().map_err(|m| b.err(m))?);
            if !p.eat(',') {
                break;
            }
        }
        p.expect(']').map_err(|m| b.err(m))?;
    }
    if !p.at_end() {
        return Err(b.err(format!(
            "unexpected {} in a definition's name",
            describe(p.peek())
        )));
    }
    if index_asts.is_empty() {
        if !clauses.is_empty() {
            return Err(b.err(format!("`{name}` has a `for` clause but no index")));
        }
        let id = b.expr(rhs)?;
        b.env.defs.insert(name, Definition::Scalar(id));
        return Ok(());
    }
    let rhs_ast = parse_expr(rhs).map_err(|m| b.err(m))?;
    let points = loop_points(b, &clauses)?;
    // Entries become visible one by one, so a recursion `s[i] = s[i-1] + ...` works.
    b.env
        .defs
        .insert(name.clone(), Definition::Indexed(HashMap::new()));
    for point in points {
        let (key, id) = with_loops(b, &point, |b| {
            let mut key = Vec::with_capacity(index_asts.len());
            let mut scratch = ExprGraph::new();
            for a in &index_asts {
                key.push(b.env.integer(&mut scratch, a).map_err(|m| b.err(m))?);
            }
            let id = b.env.lower(&mut b.graph, &rhs_ast).map_err(|m| b.err(m))?;
            Ok((key, id))
        })?;
        if let Some(Definition::Indexed(map)) = b.env.defs.get_mut(&name) {
            map.insert(key, id);
        }
    }
    Ok(())
}

/// `c1(x) = E`, `g3: E` or a family `g5..g8:  E   for j = 1..4`.
fn constraint_statement(b: &mut Builder<'_>, text: &str, equality: bool) -> Result<(), NlError> {
    let tokens = b.tokens(text)?;
    let (main, clauses) = split_for(&tokens);
    let mut p = Parser::new(main);
    let first = p.ident().map_err(|m| b.err(m))?;
    let mut family_end = None;
    if p.peek() == Some(&Token::DotDot) {
        p.expect_dotdot().map_err(|m| b.err(m))?;
        family_end = Some(p.ident().map_err(|m| b.err(m))?);
    }
    if p.eat('(') {
        // `(x)`
        while !p.at_end() && !p.eat(')') {
            p.ident().map_err(|m| b.err(m))?;
        }
    }
    if !p.eat('=') && !p.eat(':') {
        return Err(b.err(format!(
            "expected `{first}(x) = ...` or `{first}: ...`, found {}",
            describe(p.peek())
        )));
    }
    let body = parse_expr(&main[p.position()..]).map_err(|m| b.err(m))?;
    let points = loop_points(b, &clauses)?;
    if let Some(last) = &family_end {
        let count = label_number(&first)
            .zip(label_number(last))
            .map(|(a, z)| z - a + 1);
        if count != Some(points.len() as i64) {
            return Err(b.err(format!(
                "family {first}..{last} has {} members, its loop gives {}",
                count.map_or("an unknown number of".to_string(), |c| c.to_string()),
                points.len()
            )));
        }
    } else if points.len() != 1 {
        return Err(b.err(format!(
            "single constraint `{first}` with a loop of {}",
            points.len()
        )));
    }
    let prefix: String = first.chars().take_while(|c| !c.is_ascii_digit()).collect();
    let start = label_number(&first).unwrap_or(1);
    for (k, point) in points.into_iter().enumerate() {
        let id = with_loops(b, &point, |b| {
            b.env.lower(&mut b.graph, &body).map_err(|m| b.err(m))
        })?;
        let name = format!("{prefix}{}", start + k as i64);
        if equality {
            b.equalities.push((id, name));
        } else {
            b.inequalities.push((id, name));
        }
    }
    Ok(())
}

/// `g12` → 12.
fn label_number(label: &str) -> Option<i64> {
    let digits: String = label.chars().skip_while(|c| !c.is_ascii_digit()).collect();
    digits.parse().ok()
}

/// `x2 >= -1.5`, `-0.5 <= x1 <= 0.5`, `0 <= xk <= 100   for k = 1..2`, `x3 = 1`.
fn bound_statement(b: &mut Builder<'_>, text: &str) -> Result<(), NlError> {
    let tokens = b.tokens(text)?;
    let (main, clauses) = split_for(&tokens);
    // Split at comparison operators.
    let mut parts: Vec<&[Token]> = Vec::new();
    let mut ops: Vec<Token> = Vec::new();
    let mut start = 0;
    for (i, t) in main.iter().enumerate() {
        if matches!(t, Token::Le | Token::Ge | Token::Sym('=' | '<' | '>')) {
            parts.push(&main[start..i]);
            ops.push(t.clone());
            start = i + 1;
        }
    }
    parts.push(&main[start..]);
    let points = loop_points(b, &clauses)?;
    for point in points {
        with_loops(b, &point, |b| {
            let var_pos = parts
                .iter()
                .position(|p| bound_variable(b, p).is_some())
                .ok_or_else(|| b.err("a bound line needs a variable `xk` or `x[k]`"))?;
            let j = bound_variable(b, parts[var_pos]).unwrap_or(0);
            let apply = |b: &mut Builder<'_>, op: &Token, value: f64, var_on_left: bool| {
                // Normalise to `x op value`.
                let op =
                    match (op, var_on_left) {
                        (Token::Le | Token::Sym('<'), true)
                        | (Token::Ge | Token::Sym('>'), false) => '<',
                        (Token::Ge | Token::Sym('>'), true)
                        | (Token::Le | Token::Sym('<'), false) => '>',
                        _ => '=',
                    };
                if op != '>' {
                    b.x_upper[j] = value;
                }
                if op != '<' {
                    b.x_lower[j] = value;
                }
            };
            if var_pos > 0 {
                let value = b.constant(parts[var_pos - 1])?;
                apply(b, &ops[var_pos - 1], value, false);
            }
            if var_pos + 1 < parts.len() {
                let value = b.constant(parts[var_pos + 1])?;
                apply(b, &ops[var_pos], value, true);
            }
            if parts.len() < 2 || parts.len() > 3 {
                return Err(b.err("expected `x op value` or `lo <= x <= hi`"));
            }
            Ok(())
        })?;
    }
    Ok(())
}

/// The 0-based variable a bound's part names, if it is one.
fn bound_variable(b: &mut Builder<'_>, part: &[Token]) -> Option<usize> {
    let k = match part {
        [Token::Ident(name)] => variable_number(name).or_else(|| {
            let rest = name.strip_prefix('x')?;
            b.env
                .loops
                .iter()
                .rev()
                .find(|(v, _)| v == rest)
                .map(|(_, k)| *k)
        })?,
        [Token::Ident(x), Token::Sym('['), inner @ .., Token::Sym(']')] if x == "x" => {
            integer(b, inner).ok()?
        }
        _ => return None,
    };
    let j = usize::try_from(k).ok()?.checked_sub(1)?;
    (j < b.env.n).then_some(j)
}

/// `x0 = (a, b, ...)` or `x0 = all v`.
fn x0_statement(b: &mut Builder<'_>, text: &str, n: usize) -> Result<(), NlError> {
    let body = text
        .split_once('=')
        .map(|(_, r)| r.trim())
        .ok_or_else(|| b.err("expected `x0 = (...)`"))?;
    let values = if let Some(v) = body.strip_prefix("all ") {
        let tokens = b.tokens(v)?;
        vec![b.constant(&tokens)?; n]
    } else {
        let tokens = b.tokens(body)?;
        constant_list(b, &tokens)?
    };
    if values.len() != n {
        return Err(b.err(format!("x0 has {} entries, n = {n}", values.len())));
    }
    b.x0 = Some(values);
    Ok(())
}

/// `(e1, e2, ...)` of constants.
fn constant_list(b: &mut Builder<'_>, tokens: &[Token]) -> Result<Vec<f64>, NlError> {
    let inner = match tokens {
        [Token::Sym('('), inner @ .., Token::Sym(')')] => inner,
        _ => return Err(b.err("expected a parenthesised list `(a, b, ...)`")),
    };
    let mut out = Vec::new();
    for item in split_top_level(inner, ',') {
        out.push(b.constant(item)?);
    }
    Ok(out)
}

/// Splits at `sep` outside brackets.
fn split_top_level(tokens: &[Token], sep: char) -> Vec<&[Token]> {
    let mut out = Vec::new();
    let mut depth = 0i64;
    let mut start = 0;
    for (i, t) in tokens.iter().enumerate() {
        match t {
            Token::Sym('(' | '[') => depth += 1,
            Token::Sym(')' | ']') => depth -= 1,
            Token::Sym(c) if *c == sep && depth == 0 => {
                out.push(&tokens[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    if start < tokens.len() || !out.is_empty() {
        out.push(&tokens[start..]);
    }
    out
}

/// A data statement: scalar, vector, or matrix (by rows, or by entry rules).
fn data_statement(
    b: &mut Builder<'_>,
    text: &str,
    rows: &[(usize, String)],
) -> Result<(), NlError> {
    let (name, body) = text
        .split_once('=')
        .map(|(l, r)| (l.trim().to_string(), r.trim()))
        .ok_or_else(|| b.err("expected `NAME = ...`"))?;
    if let Some((r, c, description)) = matrix_shape(body) {
        let value = matrix_data(b, &name, r, c, description, rows)?;
        b.env.data.insert(name, value);
        return Ok(());
    }
    let tokens = b.tokens(body)?;
    let value = if tokens.first() == Some(&Token::Sym('(')) {
        Data::Vector(constant_list(b, &tokens)?)
    } else {
        Data::Scalar(b.constant(&tokens)?)
    };
    b.env.data.insert(name, value);
    Ok(())
}

/// `10x5 matrix, rows:` → (10, 5, "matrix, rows:").
fn matrix_shape(body: &str) -> Option<(usize, usize, &str)> {
    let (shape, rest) = body.split_once(' ')?;
    let (r, c) = shape.split_once('x')?;
    let (r, c) = (r.parse().ok()?, c.parse().ok()?);
    rest.contains("matrix").then_some((r, c, rest))
}

fn matrix_data(
    b: &mut Builder<'_>,
    name: &str,
    rows: usize,
    cols: usize,
    description: &str,
    row_lines: &[(usize, String)],
) -> Result<Data, NlError> {
    if rows.saturating_mul(cols) > 100_000_000 {
        return Err(b.err(format!("matrix {name} is too large")));
    }
    let symmetric = description.contains("symmetric");
    let mut values = vec![0.0; rows * cols];
    let by_columns = description.contains("columns:");
    if description.trim_end().ends_with("rows:") || by_columns {
        let outer = if by_columns { cols } else { rows };
        let inner = if by_columns { rows } else { cols };
        if row_lines.len() != outer {
            return Err(b.err(format!(
                "matrix {name} needs {outer} row/column lines, found {}",
                row_lines.len()
            )));
        }
        for (line, text) in row_lines {
            b.line = *line;
            let (label, list) = text
                .split_once(':')
                .ok_or_else(|| b.err("expected `row i: (...)`"))?;
            let i: usize = label
                .split_whitespace()
                .nth(1)
                .and_then(|w| w.parse().ok())
                .filter(|i| (1..=outer).contains(i))
                .ok_or_else(|| b.err(format!("bad row/column number in `{label}`")))?;
            let tokens = b.tokens(list)?;
            let entries = constant_list(b, &tokens)?;
            let full = entries.len() == inner;
            let lower_triangle = symmetric && entries.len() == i;
            if !full && !lower_triangle {
                return Err(b.err(format!(
                    "row/column {i} of {name} has {} entries, expected {inner}",
                    entries.len()
                )));
            }
            for (k, v) in entries.into_iter().enumerate() {
                let (r, c) = if by_columns { (k, i - 1) } else { (i - 1, k) };
                values[r * cols + c] = v;
                if lower_triangle {
                    values[c * cols + r] = v;
                }
            }
        }
        return Ok(Data::Matrix { rows, cols, values });
    }
    // Entry rules: `A[i,i] = 1 for i = 1..16, and A[i,j] = 1 for (i,j) in (1,4), ...;
    // all other entries 0`.
    let rules = description
        .split_once(':')
        .map(|(_, r)| r)
        .ok_or_else(|| b.err(format!("matrix {name}: expected `rows:` or entry rules")))?;
    let mut assigned = vec![false; rows * cols];
    let mut default = 0.0;
    for clause in rules.split(';') {
        let clause = clause.trim();
        if let Some(rest) = clause.strip_prefix("all other entries") {
            let word = rest.split_whitespace().next().unwrap_or("0");
            let tokens = b.tokens(word)?;
            default = b.constant(&tokens)?;
            continue;
        }
        let tokens = b.tokens(clause)?;
        for rule in split_words(&tokens, "and") {
            let rule = match rule.split_last() {
                Some((Token::Sym(','), rest)) => rest,
                _ => rule,
            };
            entry_rule(b, name, rule, rows, cols, &mut values, &mut assigned)?;
        }
    }
    for (v, set) in values.iter_mut().zip(&assigned) {
        if !set {
            *v = default;
        }
    }
    Ok(Data::Matrix { rows, cols, values })
}

fn split_words<'t>(tokens: &'t [Token], word: &str) -> Vec<&'t [Token]> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, t) in tokens.iter().enumerate() {
        if matches!(t, Token::Ident(w) if w == word) {
            out.push(&tokens[start..i]);
            start = i + 1;
        }
    }
    out.push(&tokens[start..]);
    out
}

/// `A[i,j] = v for i = a..b` or `A[i,j] = v for (i,j) in (1,4), (1,7)`.
fn entry_rule(
    b: &mut Builder<'_>,
    name: &str,
    rule: &[Token],
    rows: usize,
    cols: usize,
    values: &mut [f64],
    assigned: &mut [bool],
) -> Result<(), NlError> {
    let (main, clauses) = split_for(rule);
    let eq = main
        .iter()
        .position(|t| *t == Token::Sym('='))
        .ok_or_else(|| b.err(format!("matrix {name}: expected `{name}[i,j] = value`")))?;
    let mut p = Parser::new(&main[..eq]);
    let target = p.ident().map_err(|m| b.err(m))?;
    if target != name {
        return Err(b.err(format!("rule for `{target}` inside matrix {name}")));
    }
    p.expect('[').map_err(|m| b.err(m))?;
    let ri = p.expr().map_err(|m| b.err(m))?;
    p.expect(',').map_err(|m| b.err(m))?;
    let ci = p.expr().map_err(|m| b.err(m))?;
    p.expect(']').map_err(|m| b.err(m))?;
    let value_ast = parse_expr(&main[eq + 1..]).map_err(|m| b.err(m))?;
    let points: Vec<Vec<(String, i64)>> = match clauses.as_slice() {
        [clause] if clause.first() == Some(&Token::Sym('(')) => pair_points(b, clause)?,
        _ => loop_points(b, &clauses)?,
    };
    for point in points {
        with_loops(b, &point, |b| {
            let mut scratch = ExprGraph::new();
            let r = b.env.integer(&mut scratch, &ri).map_err(|m| b.err(m))?;
            let c = b.env.integer(&mut scratch, &ci).map_err(|m| b.err(m))?;
            let v = b
                .env
                .constant(&mut scratch, &value_ast)
                .map_err(|m| b.err(m))?;
            let in_range = (1..=rows as i64).contains(&r) && (1..=cols as i64).contains(&c);
            if !in_range {
                return Err(b.err(format!("entry {name}[{r},{c}] outside {rows}x{cols}")));
            }
            let k = (r as usize - 1) * cols + (c as usize - 1);
            values[k] = v;
            assigned[k] = true;
            Ok(())
        })?;
    }
    Ok(())
}

/// `(i,j) in (1,4), (1,7), ...` → loop points binding i and j.
fn pair_points(b: &mut Builder<'_>, clause: &[Token]) -> Result<Vec<Vec<(String, i64)>>, NlError> {
    let in_pos = clause
        .iter()
        .position(|t| matches!(t, Token::Ident(w) if w == "in"))
        .ok_or_else(|| b.err("expected `(i,j) in (r,c), ...`"))?;
    let vars: Vec<String> = clause[..in_pos]
        .iter()
        .filter_map(|t| match t {
            Token::Ident(s) => Some(s.clone()),
            _ => None,
        })
        .collect();
    let mut out = Vec::new();
    for tuple in split_top_level(&clause[in_pos + 1..], ',') {
        let values = constant_list(b, tuple)?;
        if values.len() != vars.len() {
            return Err(b.err(format!(
                "tuple of {} values for {} names",
                values.len(),
                vars.len()
            )));
        }
        let mut point = Vec::new();
        for (v, x) in vars.iter().zip(values) {
            if x.fract() != 0.0 || !x.is_finite() || x.abs() > 1e15 {
                return Err(b.err(format!("index {x} is not an integer")));
            }
            point.push((v.clone(), x as i64));
        }
        out.push(point);
    }
    Ok(out)
}
