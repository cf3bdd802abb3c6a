//! The `.nl` reader: header, segments and expression trees, in both the
//! text (`g`) and the binary (`b`) encodings.
//!
//! Supported: continuous variables with bounds, algebraic constraints with
//! ranges, one objective (the first of several) with its sense and constant,
//! common expressions (defined variables, `V` segments), linear parts
//! (`J`/`G`), initial primal (`x`) and dual (`d`) guesses, column counts
//! (`k`/`K`), suffixes (`S`, read and ignored). Operators: `+ - * /`, `pow`
//! (and its forms `x^c`, `x^2`, `c^x`), unary minus, `abs`, `sqrt`, `exp`,
//! `log`, `log10`, the trigonometric and hyperbolic functions and their
//! inverses, `atan2` and n-ary sums.
//!
//! Rejected with [`NlError::Unsupported`] naming the construct: integer and
//! binary variables, logical constraints, complementarity constraints,
//! imported functions, strings, and the logical, relational, conditional and
//! non-smooth operators (`if`, `and`, `<`, `min`, `floor`, ...).

use super::expr::{BinaryOp, ConstraintExpr, ExprGraph, NodeId, ProblemExpr, Sense, UnaryOp};
use super::source::{BinarySource, Source, TextSource};
use super::NlError;

/// The ten header lines of an `.nl` file.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NlHeader {
    /// Binary (`b`) rather than text (`g`) encoding.
    pub binary: bool,
    /// The option words of line 1 (`g3 1 1 0` → `[1, 1, 0]`), echoed in the `.sol` file.
    pub options: Vec<i64>,
    /// Number of variables.
    pub n: usize,
    /// Number of algebraic constraints.
    pub m: usize,
    /// Number of objectives.
    pub n_objectives: usize,
    /// Number of range constraints (`l ≤ g ≤ u`, `l < u` finite).
    pub n_ranges: usize,
    /// Number of equality constraints.
    pub n_equalities: usize,
    /// Number of logical constraints.
    pub n_logical: usize,
    /// Number of nonlinear constraints.
    pub n_nonlinear_constraints: usize,
    /// Number of nonlinear objectives.
    pub n_nonlinear_objectives: usize,
    /// Number of complementarity conditions (linear + nonlinear).
    pub n_complementarity: usize,
    /// Number of imported functions.
    pub n_functions: usize,
    /// Floating-point arithmetic of the writer (1 little-endian IEEE, 2 big-endian).
    pub arith: usize,
    /// Number of binary and integer variables, all kinds.
    pub n_discrete: usize,
    /// Non-zeros of the Jacobian, as announced.
    pub jacobian_nonzeros: usize,
    /// Non-zeros of the objective gradients, as announced.
    pub gradient_nonzeros: usize,
    /// Number of common expressions (defined variables), all kinds.
    pub n_common: usize,
}

/// An `.nl` problem: the header and the problem as an expression graph.
#[derive(Debug, Clone, PartialEq)]
pub struct NlModel {
    /// What the header announced.
    pub header: NlHeader,
    /// The problem, objective in its own sense, `λ0` in the model's
    /// convention (`L = σ f + λᵀ g` for the minimisation of `σ f`).
    pub problem: ProblemExpr,
}

/// Reads an `.nl` file (text or binary) from its bytes.
///
/// # Errors
/// [`NlError::Text`] with the line, [`NlError::Binary`] with the byte offset
/// of the first malformed item, or [`NlError::Unsupported`] naming a
/// construct the solvers cannot handle. Never panics on malformed input.
pub fn read_nl(data: &[u8]) -> Result<NlModel, NlError> {
    let (header, body_start) = read_header(data)?;
    let body = data.get(body_start..).unwrap_or(&[]);
    let mut reader = SegmentReader::new(&header, data.len());
    if header.binary {
        let big_endian = match header.arith {
            0 | 1 => false,
            2 => true,
            other => {
                return Err(NlError::Text {
                    line: 6,
                    message: format!("unknown floating-point arithmetic {other}"),
                })
            }
        };
        let mut src = BinarySource::new(body, body_start, big_endian);
        reader.read_segments(&mut src)?;
        reader.finish(header, &src)
    } else {
        let mut src = TextSource::new(body, 11);
        reader.read_segments(&mut src)?;
        reader.finish(header, &src)
    }
}

/// The integers of a header line (up to its `#` comment).
fn header_ints(line: &str, number: usize) -> Result<Vec<usize>, NlError> {
    let content = line.split('#').next().unwrap_or("");
    content
        .split_whitespace()
        .map(|w| {
            w.parse::<usize>().map_err(|_| NlError::Text {
                line: number,
                message: format!("expected a non-negative integer in the header, found `{w}`"),
            })
        })
        .collect()
}

fn read_header(data: &[u8]) -> Result<(NlHeader, usize), NlError> {
    let mut lines: Vec<&str> = Vec::with_capacity(10);
    let mut pos = 0;
    while lines.len() < 10 {
        let rest = data.get(pos..).unwrap_or(&[]);
        let Some(len) = rest.iter().position(|&b| b == b'\n') else {
            return Err(NlError::Text {
                line: lines.len() + 1,
                message: "the header has fewer than 10 lines".into(),
            });
        };
        let line = std::str::from_utf8(&rest[..len]).map_err(|_| NlError::Text {
            line: lines.len() + 1,
            message: "the header is not text".into(),
        })?;
        lines.push(line);
        pos += len + 1;
    }
    let first = lines[0].trim_start();
    let binary = match first.bytes().next() {
        Some(b'g') => false,
        Some(b'b') => true,
        _ => {
            return Err(NlError::Text {
                line: 1,
                message: "an .nl file starts with `g` (text) or `b` (binary)".into(),
            })
        }
    };
    // `g3 1 1 0`: the count of option words, then the words.
    let options: Vec<i64> = first
        .get(1..)
        .unwrap_or("")
        .split('#')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .skip(1)
        .map_while(|w| w.parse().ok())
        .collect();
    let get = |values: &[usize], k: usize, line: usize| -> Result<usize, NlError> {
        values.get(k).copied().ok_or_else(|| NlError::Text {
            line,
            message: format!("header line {line} needs at least {} numbers", k + 1),
        })
    };
    let l2 = header_ints(lines[1], 2)?;
    let l3 = header_ints(lines[2], 3)?;
    let l6 = header_ints(lines[5], 6)?;
    let l7 = header_ints(lines[6], 7)?;
    let l8 = header_ints(lines[7], 8)?;
    let l10 = header_ints(lines[9], 10)?;
    // Lines 4, 5 and 9 are checked for form only.
    for (k, line) in [(3, lines[3]), (4, lines[4]), (8, lines[8])] {
        header_ints(line, k + 1)?;
    }
    let header = NlHeader {
        binary,
        options,
        n: get(&l2, 0, 2)?,
        m: get(&l2, 1, 2)?,
        n_objectives: get(&l2, 2, 2)?,
        n_ranges: l2.get(3).copied().unwrap_or(0),
        n_equalities: l2.get(4).copied().unwrap_or(0),
        n_logical: l2.get(5).copied().unwrap_or(0),
        n_nonlinear_constraints: get(&l3, 0, 3)?,
        n_nonlinear_objectives: get(&l3, 1, 3)?,
        n_complementarity: l3.get(2).copied().unwrap_or(0) + l3.get(3).copied().unwrap_or(0),
        n_functions: l6.get(1).copied().unwrap_or(0),
        arith: l6.get(2).copied().unwrap_or(0),
        n_discrete: l7.iter().sum(),
        jacobian_nonzeros: get(&l8, 0, 8)?,
        gradient_nonzeros: get(&l8, 1, 8)?,
        n_common: l10.iter().sum(),
    };
    if header.n_discrete > 0 {
        return Err(NlError::Unsupported {
            construct: format!(
                "integer or binary variables ({} declared on header line 7)",
                header.n_discrete
            ),
        });
    }
    if header.n_logical > 0 {
        return Err(NlError::Unsupported {
            construct: format!("logical constraints ({})", header.n_logical),
        });
    }
    if header.n_complementarity > 0 {
        return Err(NlError::Unsupported {
            construct: format!("complementarity constraints ({})", header.n_complementarity),
        });
    }
    if header.n_functions > 0 {
        return Err(NlError::Unsupported {
            construct: format!("imported functions ({})", header.n_functions),
        });
    }
    // Every variable, constraint and common expression takes at least one
    // byte of the file: larger counts are corrupt, not worth allocating for.
    let limit = data.len();
    if header.n > limit
        || header.m > limit
        || header.n_common > limit
        || header.n_objectives > limit
    {
        return Err(NlError::Text {
            line: 2,
            message: "sizes in the header exceed what the file can hold".into(),
        });
    }
    Ok((header, pos))
}

/// One operator waiting for its arguments.
struct Frame {
    op: PendingOp,
    need: usize,
    args: Vec<NodeId>,
}

#[derive(Clone, Copy)]
enum PendingOp {
    Unary(UnaryOp),
    Binary(BinaryOp),
    Square,
    Asinh,
    Acosh,
    Atanh,
    Sum,
}

/// The names of the opcodes that are recognised but not supported.
fn unsupported_opcode(op: usize) -> Option<&'static str> {
    Some(match op {
        4 => "remainder (`mod`)",
        6 => "`less`",
        11 => "`min`",
        12 => "`max`",
        13 => "`floor`",
        14 => "`ceil`",
        20 => "logical `or`",
        21 => "logical `and`",
        22 => "relational `<`",
        23 => "relational `<=`",
        24 => "relational `=`",
        28 => "relational `>=`",
        29 => "relational `>`",
        30 => "relational `!=`",
        34 => "logical `not`",
        35 => "conditional `if-then-else`",
        55 => "integer division `div`",
        56 => "`precision`",
        57 => "`round`",
        58 => "`trunc`",
        59 => "`count`",
        60 | 61 => "`numberof`",
        62 => "`atleast`",
        63 => "`atmost`",
        64 => "piecewise-linear term",
        65 => "symbolic `if`",
        66 => "`exactly`",
        67 => "`!atleast`",
        68 => "`!atmost`",
        69 => "`!exactly`",
        70 => "logical `forall`",
        71 => "logical `exists`",
        72 => "implication `==>`",
        73 => "logical `<==>`",
        74 => "`alldiff`",
        75 => "`!alldiff`",
        79 => "imported function call",
        81 => "string",
        _ => return None,
    })
}

/// Accumulates segments into the problem.
struct SegmentReader {
    n: usize,
    m: usize,
    n_objectives: usize,
    n_common: usize,
    graph: ExprGraph,
    var_nodes: Vec<Option<NodeId>>,
    common: Vec<Option<NodeId>>,
    con_body: Vec<Option<NodeId>>,
    con_linear: Vec<Vec<(usize, f64)>>,
    obj_body: Vec<Option<NodeId>>,
    obj_sense: Vec<Sense>,
    obj_linear: Vec<Vec<(usize, f64)>>,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    g_lower: Vec<f64>,
    g_upper: Vec<f64>,
    x0: Vec<f64>,
    duals: Option<Vec<f64>>,
    seen_b: bool,
    seen_r: bool,
    file_len: usize,
}

impl SegmentReader {
    fn new(h: &NlHeader, file_len: usize) -> Self {
        Self {
            n: h.n,
            m: h.m,
            n_objectives: h.n_objectives,
            n_common: h.n_common,
            graph: ExprGraph::new(),
            var_nodes: vec![None; h.n],
            common: vec![None; h.n_common],
            con_body: vec![None; h.m],
            con_linear: vec![Vec::new(); h.m],
            obj_body: vec![None; h.n_objectives],
            obj_sense: vec![Sense::Minimize; h.n_objectives],
            obj_linear: vec![Vec::new(); h.n_objectives],
            x_lower: vec![f64::NEG_INFINITY; h.n],
            x_upper: vec![f64::INFINITY; h.n],
            g_lower: vec![f64::NEG_INFINITY; h.m],
            g_upper: vec![f64::INFINITY; h.m],
            x0: vec![0.0; h.n],
            duals: None,
            seen_b: false,
            seen_r: false,
            file_len,
        }
    }

    fn index<S: Source>(src: &mut S, limit: usize, what: &str) -> Result<usize, NlError> {
        let i = src.read_uint()?;
        if i >= limit {
            return Err(src.error(format!("{what} index {i} out of range 0..{limit}")));
        }
        Ok(i)
    }

    fn count<S: Source>(&self, src: &mut S, what: &str) -> Result<usize, NlError> {
        let k = src.read_uint()?;
        if k > self.file_len {
            return Err(src.error(format!("{what} count {k} exceeds the file size")));
        }
        Ok(k)
    }

    fn read_segments<S: Source>(&mut self, src: &mut S) -> Result<(), NlError> {
        while !src.at_end() {
            let c = src.read_char()?;
            match c {
                b'C' => {
                    let i = Self::index(src, self.m, "constraint")?;
                    src.end_line()?;
                    let e = self.read_expr(src)?;
                    if self.con_body[i].replace(e).is_some() {
                        return Err(src.error(format!("constraint {i} defined twice")));
                    }
                }
                b'O' => {
                    let i = Self::index(src, self.n_objectives, "objective")?;
                    let sigma = src.read_uint()?;
                    src.end_line()?;
                    let e = self.read_expr(src)?;
                    if self.obj_body[i].replace(e).is_some() {
                        return Err(src.error(format!("objective {i} defined twice")));
                    }
                    self.obj_sense[i] = if sigma == 0 {
                        Sense::Minimize
                    } else {
                        Sense::Maximize
                    };
                }
                b'V' => self.read_common(src)?,
                b'J' => {
                    let i = Self::index(src, self.m, "constraint")?;
                    let terms = self.read_linear(src)?;
                    self.con_linear[i].extend(terms);
                }
                b'G' => {
                    let i = Self::index(src, self.n_objectives, "objective")?;
                    let terms = self.read_linear(src)?;
                    self.obj_linear[i].extend(terms);
                }
                b'b' => {
                    src.end_line()?;
                    for j in 0..self.n {
                        let (lo, hi) = read_bound(src, false)?;
                        self.x_lower[j] = lo;
                        self.x_upper[j] = hi;
                    }
                    self.seen_b = true;
                }
                b'r' => {
                    src.end_line()?;
                    for i in 0..self.m {
                        let (lo, hi) = read_bound(src, true)?;
                        self.g_lower[i] = lo;
                        self.g_upper[i] = hi;
                    }
                    self.seen_r = true;
                }
                b'x' => {
                    let k = self.count(src, "initial value")?;
                    src.end_line()?;
                    for _ in 0..k {
                        let j = Self::index(src, self.n, "variable")?;
                        self.x0[j] = src.read_double()?;
                        src.end_line()?;
                    }
                }
                b'd' => {
                    let k = self.count(src, "initial dual")?;
                    src.end_line()?;
                    let duals = self.duals.get_or_insert_with(|| vec![0.0; self.m]);
                    for _ in 0..k {
                        let i = Self::index(src, self.m, "constraint")?;
                        duals[i] = src.read_double()?;
                        src.end_line()?;
                    }
                }
                b'k' | b'K' => {
                    let k = src.read_uint()?;
                    if k + 1 != self.n.max(1) {
                        return Err(src.error(format!(
                            "column-count segment has {k} entries, expected {}",
                            self.n.saturating_sub(1)
                        )));
                    }
                    src.end_line()?;
                    for _ in 0..k {
                        src.read_uint()?;
                        src.end_line()?;
                    }
                }
                b'S' => self.skip_suffix(src)?,
                b'F' => {
                    return Err(NlError::Unsupported {
                        construct: "imported functions (`F` segment)".into(),
                    })
                }
                b'L' => {
                    return Err(NlError::Unsupported {
                        construct: "logical constraints (`L` segment)".into(),
                    })
                }
                other => {
                    return Err(src.error(format!(
                        "unknown segment `{}`",
                        char::from(other).escape_default()
                    )))
                }
            }
        }
        Ok(())
    }

    fn read_linear<S: Source>(&self, src: &mut S) -> Result<Vec<(usize, f64)>, NlError> {
        let k = self.term_count(src)?;
        src.end_line()?;
        self.read_terms(src, k)
    }

    fn term_count<S: Source>(&self, src: &mut S) -> Result<usize, NlError> {
        let k = src.read_uint()?;
        if k > self.n {
            return Err(src.error(format!("{k} linear terms for {} variables", self.n)));
        }
        Ok(k)
    }

    fn read_terms<S: Source>(&self, src: &mut S, k: usize) -> Result<Vec<(usize, f64)>, NlError> {
        let mut terms = Vec::with_capacity(k);
        for _ in 0..k {
            let j = Self::index(src, self.n, "variable")?;
            let a = src.read_double()?;
            src.end_line()?;
            terms.push((j, a));
        }
        Ok(terms)
    }

    /// `V k nlin position`, `nlin` linear terms, then the expression.
    fn read_common<S: Source>(&mut self, src: &mut S) -> Result<(), NlError> {
        let k = src.read_uint()?;
        if k < self.n || k >= self.n + self.n_common {
            return Err(src.error(format!(
                "defined variable v{k} outside v{}..v{}",
                self.n,
                self.n + self.n_common
            )));
        }
        let nlin = self.term_count(src)?;
        src.read_uint()?;
        src.end_line()?;
        let terms = self.read_terms(src, nlin)?;
        let e = self.read_expr(src)?;
        let linear = self.linear_sum(&terms);
        let value = self.graph.sum(&[e, linear]);
        let slot = &mut self.common[k - self.n];
        if slot.replace(value).is_some() {
            return Err(src.error(format!("defined variable v{k} defined twice")));
        }
        Ok(())
    }

    fn skip_suffix<S: Source>(&mut self, src: &mut S) -> Result<(), NlError> {
        let info = src.read_uint()?;
        if info > 7 {
            return Err(src.error(format!("suffix kind {info} is invalid")));
        }
        let items = match info & 3 {
            0 => self.n,
            1 => self.m,
            2 => self.n_objectives,
            _ => 1,
        };
        let k = src.read_uint()?;
        if k > items {
            return Err(src.error(format!("suffix with {k} values for {items} items")));
        }
        src.read_name()?;
        src.end_line()?;
        for _ in 0..k {
            Self::index(src, items, "suffix item")?;
            if info & 4 != 0 {
                src.read_double()?;
            } else {
                src.read_int()?;
            }
            src.end_line()?;
        }
        Ok(())
    }

    fn var_node(&mut self, j: usize) -> NodeId {
        if let Some(Some(id)) = self.var_nodes.get(j) {
            return *id;
        }
        let id = self.graph.var(j);
        if let Some(slot) = self.var_nodes.get_mut(j) {
            *slot = Some(id);
        }
        id
    }

    fn reference<S: Source>(&mut self, src: &S, k: usize) -> Result<NodeId, NlError> {
        if k < self.n {
            return Ok(self.var_node(k));
        }
        match self.common.get(k - self.n) {
            Some(Some(id)) => Ok(*id),
            Some(None) => {
                Err(src.error(format!("defined variable v{k} used before its definition")))
            }
            None => Err(src.error(format!(
                "reference v{k} beyond the {} variables and {} defined variables",
                self.n, self.n_common
            ))),
        }
    }

    fn linear_sum(&mut self, terms: &[(usize, f64)]) -> NodeId {
        let mut ids = Vec::with_capacity(terms.len());
        for &(j, a) in terms {
            let x = self.var_node(j);
            let c = self.graph.constant(a);
            ids.push(self.graph.mul(c, x));
        }
        self.graph.sum(&ids)
    }

    /// Reads one expression tree without recursion (deep trees are fine).
    fn read_expr<S: Source>(&mut self, src: &mut S) -> Result<NodeId, NlError> {
        let mut stack: Vec<Frame> = Vec::new();
        loop {
            let c = src.read_char()?;
            let mut value = match c {
                b'n' => {
                    let v = src.read_double()?;
                    src.end_line()?;
                    Some(self.graph.constant(v))
                }
                b's' => {
                    let v = src.read_short()?;
                    src.end_line()?;
                    Some(self.graph.constant(v))
                }
                b'l' => {
                    let v = src.read_long()?;
                    src.end_line()?;
                    Some(self.graph.constant(v))
                }
                b'v' => {
                    let k = src.read_uint()?;
                    let r = self.reference(src, k)?;
                    src.end_line()?;
                    Some(r)
                }
                b'o' => {
                    let op = src.read_uint()?;
                    let frame = self.frame(src, op)?;
                    if frame.need == 0 {
                        Some(self.graph.constant(0.0))
                    } else {
                        stack.push(frame);
                        None
                    }
                }
                b'f' => {
                    return Err(NlError::Unsupported {
                        construct: "imported function call".into(),
                    })
                }
                b'h' => {
                    return Err(NlError::Unsupported {
                        construct: "string argument".into(),
                    })
                }
                other => {
                    return Err(src.error(format!(
                        "expected an expression (n, v, o), found `{}`",
                        char::from(other).escape_default()
                    )))
                }
            };
            while let Some(v) = value.take() {
                let Some(top) = stack.last_mut() else {
                    return Ok(v);
                };
                top.args.push(v);
                if top.args.len() == top.need {
                    if let Some(done) = stack.pop() {
                        value = Some(self.apply(done));
                    }
                }
            }
        }
    }

    fn frame<S: Source>(&self, src: &mut S, op: usize) -> Result<Frame, NlError> {
        let (pending, need) = match op {
            0 => (PendingOp::Binary(BinaryOp::Add), 2),
            1 => (PendingOp::Binary(BinaryOp::Sub), 2),
            2 => (PendingOp::Binary(BinaryOp::Mul), 2),
            3 => (PendingOp::Binary(BinaryOp::Div), 2),
            5 | 76 | 78 => (PendingOp::Binary(BinaryOp::Pow), 2),
            48 => (PendingOp::Binary(BinaryOp::Atan2), 2),
            77 => (PendingOp::Square, 1),
            15 => (PendingOp::Unary(UnaryOp::Abs), 1),
            16 => (PendingOp::Unary(UnaryOp::Neg), 1),
            37 => (PendingOp::Unary(UnaryOp::Tanh), 1),
            38 => (PendingOp::Unary(UnaryOp::Tan), 1),
            39 => (PendingOp::Unary(UnaryOp::Sqrt), 1),
            40 => (PendingOp::Unary(UnaryOp::Sinh), 1),
            41 => (PendingOp::Unary(UnaryOp::Sin), 1),
            42 => (PendingOp::Unary(UnaryOp::Log10), 1),
            43 => (PendingOp::Unary(UnaryOp::Log), 1),
            44 => (PendingOp::Unary(UnaryOp::Exp), 1),
            45 => (PendingOp::Unary(UnaryOp::Cosh), 1),
            46 => (PendingOp::Unary(UnaryOp::Cos), 1),
            47 => (PendingOp::Atanh, 1),
            49 => (PendingOp::Unary(UnaryOp::Atan), 1),
            50 => (PendingOp::Asinh, 1),
            51 => (PendingOp::Unary(UnaryOp::Asin), 1),
            52 => (PendingOp::Acosh, 1),
            53 => (PendingOp::Unary(UnaryOp::Acos), 1),
            54 => (PendingOp::Sum, 0),
            other => {
                return Err(match unsupported_opcode(other) {
                    Some(name) => NlError::Unsupported {
                        construct: format!("operator {name} (opcode o{other})"),
                    },
                    None => src.error(format!("unknown opcode o{other}")),
                })
            }
        };
        src.end_line()?;
        let need = if matches!(pending, PendingOp::Sum) {
            let k = self.count(src, "sum argument")?;
            src.end_line()?;
            k
        } else {
            need
        };
        Ok(Frame {
            op: pending,
            need,
            args: Vec::with_capacity(need.min(64)),
        })
    }

    fn apply(&mut self, frame: Frame) -> NodeId {
        let g = &mut self.graph;
        let a = frame.args.first().copied().unwrap_or(NodeId(0));
        let b = frame.args.get(1).copied().unwrap_or(a);
        match frame.op {
            PendingOp::Unary(op) => g.unary(op, a),
            PendingOp::Binary(op) => g.binary(op, a, b),
            PendingOp::Square => {
                let two = g.constant(2.0);
                g.binary(BinaryOp::Pow, a, two)
            }
            PendingOp::Asinh => g.unary(UnaryOp::Asinh, a),
            PendingOp::Acosh => g.unary(UnaryOp::Acosh, a),
            PendingOp::Atanh => g.unary(UnaryOp::Atanh, a),
            PendingOp::Sum => g.sum(&frame.args),
        }
    }

    fn finish<S: Source>(mut self, header: NlHeader, src: &S) -> Result<NlModel, NlError> {
        if self.n > 0 && !self.seen_b {
            return Err(src.error("segment `b` (variable bounds) missing".into()));
        }
        if self.m > 0 && !self.seen_r {
            return Err(src.error("segment `r` (constraint bounds) missing".into()));
        }
        let mut constraints = Vec::with_capacity(self.m);
        for i in 0..self.m {
            let terms = std::mem::take(&mut self.con_linear[i]);
            let linear = self.linear_sum(&terms);
            let body = match self.con_body[i] {
                Some(nl) => self.graph.sum(&[nl, linear]),
                None => linear,
            };
            constraints.push(ConstraintExpr {
                body,
                lower: self.g_lower[i],
                upper: self.g_upper[i],
            });
        }
        let (objective, sense) = if self.n_objectives == 0 {
            (self.graph.constant(0.0), Sense::Minimize)
        } else {
            let terms = std::mem::take(&mut self.obj_linear[0]);
            let linear = self.linear_sum(&terms);
            let body = match self.obj_body[0] {
                Some(nl) => self.graph.sum(&[nl, linear]),
                None => linear,
            };
            (body, self.obj_sense[0])
        };
        let sign = match sense {
            Sense::Minimize => 1.0,
            Sense::Maximize => -1.0,
        };
        // AMPL duals are d(objective)/d(rhs): λ = -σ y.
        let lambda0 = self
            .duals
            .map(|d| d.into_iter().map(|y| -sign * y).collect());
        Ok(NlModel {
            header,
            problem: ProblemExpr {
                graph: self.graph,
                n: self.n,
                objective,
                sense,
                constraints,
                constraint_names: Vec::new(),
                x_lower: self.x_lower,
                x_upper: self.x_upper,
                x0: self.x0,
                lambda0,
            },
        })
    }
}

/// One bound line: `0 l u`, `1 u`, `2 l`, `3`, `4 c` (and `5 k i` for
/// constraints: complementarity, rejected).
fn read_bound<S: Source>(src: &mut S, constraint: bool) -> Result<(f64, f64), NlError> {
    let code = src.read_char()?;
    let bounds = match code {
        b'0' => {
            let lo = src.read_double()?;
            let hi = src.read_double()?;
            (lo, hi)
        }
        b'1' => (f64::NEG_INFINITY, src.read_double()?),
        b'2' => (src.read_double()?, f64::INFINITY),
        b'3' => (f64::NEG_INFINITY, f64::INFINITY),
        b'4' => {
            let c = src.read_double()?;
            (c, c)
        }
        b'5' if constraint => {
            return Err(NlError::Unsupported {
                construct: "complementarity constraints (bound type 5)".into(),
            })
        }
        other => {
            return Err(src.error(format!(
                "expected a bound type 0-4, found `{}`",
                char::from(other).escape_default()
            )))
        }
    };
    src.end_line()?;
    Ok(bounds)
}
