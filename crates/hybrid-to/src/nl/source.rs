//! Token sources for the two `.nl` encodings: text (`g`) and binary (`b`).
//!
//! Both expose the same primitive reads, so the segment parser is written
//! once. Errors carry the line (text) or the byte offset (binary).

use super::NlError;

/// Primitive reads of an `.nl` body.
pub(crate) trait Source {
    /// The next single character (segment letter, expression kind, bound code).
    fn read_char(&mut self) -> Result<u8, NlError>;
    /// A non-negative integer.
    fn read_uint(&mut self) -> Result<usize, NlError>;
    /// A signed integer.
    fn read_int(&mut self) -> Result<i64, NlError>;
    /// A real number.
    fn read_double(&mut self) -> Result<f64, NlError>;
    /// A number written as a short integer (`s` constants).
    fn read_short(&mut self) -> Result<f64, NlError>;
    /// A number written as a long integer (`l` constants).
    fn read_long(&mut self) -> Result<f64, NlError>;
    /// A name (suffix or function).
    fn read_name(&mut self) -> Result<String, NlError>;
    /// Skips to the start of the next line (text) or does nothing (binary).
    fn end_line(&mut self) -> Result<(), NlError>;
    /// Whether only whitespace (text) or nothing (binary) is left.
    fn at_end(&mut self) -> bool;
    /// An error at the current position.
    fn error(&self, message: String) -> NlError;
}

/// The text encoding: one item per line, `#` comments.
pub(crate) struct TextSource<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> TextSource<'a> {
    /// A source over `data` whose first byte is on line `line` (1-based).
    pub(crate) fn new(data: &'a [u8], line: usize) -> Self {
        Self { data, pos: 0, line }
    }

    fn peek(&self) -> Option<u8> {
        self.data.get(self.pos).copied()
    }

    fn skip_blanks(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\r')) {
            self.pos += 1;
        }
    }

    /// The bytes of the current whitespace-delimited word.
    fn word(&mut self) -> &'a [u8] {
        self.skip_blanks();
        let start = self.pos;
        while let Some(c) = self.peek() {
            if c.is_ascii_whitespace() || c == b'#' {
                break;
            }
            self.pos += 1;
        }
        &self.data[start..self.pos]
    }

    fn parse_word<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, NlError> {
        let w = self.word();
        std::str::from_utf8(w)
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| {
                self.error(format!(
                    "expected {what}, found `{}`",
                    String::from_utf8_lossy(w)
                ))
            })
    }
}

impl Source for TextSource<'_> {
    fn read_char(&mut self) -> Result<u8, NlError> {
        // Blank lines between items are tolerated.
        while let Some(c) = self.peek() {
            if c == b'\n' {
                self.line += 1;
                self.pos += 1;
            } else if c.is_ascii_whitespace() {
                self.pos += 1;
            } else {
                self.pos += 1;
                return Ok(c);
            }
        }
        Err(self.error("unexpected end of file".into()))
    }

    fn read_uint(&mut self) -> Result<usize, NlError> {
        self.skip_blanks();
        let start = self.pos;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.pos += 1;
        }
        let digits = &self.data[start..self.pos];
        std::str::from_utf8(digits)
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| self.error("expected a non-negative integer".into()))
    }

    fn read_int(&mut self) -> Result<i64, NlError> {
        self.parse_word("an integer")
    }

    fn read_double(&mut self) -> Result<f64, NlError> {
        let w = self.word();
        let s = std::str::from_utf8(w).unwrap_or("");
        let v = match s {
            "Infinity" | "inf" | "Inf" => Some(f64::INFINITY),
            "-Infinity" | "-inf" | "-Inf" => Some(f64::NEG_INFINITY),
            _ => s.parse::<f64>().ok(),
        };
        v.filter(|v| !v.is_nan())
            .ok_or_else(|| self.error(format!("expected a number, found `{s}`")))
    }

    fn read_short(&mut self) -> Result<f64, NlError> {
        Ok(self.read_int()? as f64)
    }

    fn read_long(&mut self) -> Result<f64, NlError> {
        Ok(self.read_int()? as f64)
    }

    fn read_name(&mut self) -> Result<String, NlError> {
        let w = self.word();
        if w.is_empty() {
            return Err(self.error("expected a name".into()));
        }
        Ok(String::from_utf8_lossy(w).into_owned())
    }

    fn end_line(&mut self) -> Result<(), NlError> {
        while let Some(c) = self.peek() {
            self.pos += 1;
            if c == b'\n' {
                self.line += 1;
                return Ok(());
            }
        }
        // A last line without a newline is accepted.
        Ok(())
    }

    fn at_end(&mut self) -> bool {
        while let Some(c) = self.peek() {
            if !c.is_ascii_whitespace() {
                return false;
            }
            if c == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        true
    }

    fn error(&self, message: String) -> NlError {
        NlError::Text {
            line: self.line,
            message,
        }
    }
}

/// The binary encoding: native 4-byte integers and 8-byte doubles.
pub(crate) struct BinarySource<'a> {
    data: &'a [u8],
    pos: usize,
    /// Offset of `data[0]` in the file.
    base: usize,
    /// Whether the writer's byte order differs from little-endian.
    swap: bool,
}

impl<'a> BinarySource<'a> {
    /// A source over `data`, which starts at byte `base` of the file.
    pub(crate) fn new(data: &'a [u8], base: usize, big_endian: bool) -> Self {
        Self {
            data,
            pos: 0,
            base,
            swap: big_endian,
        }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], NlError> {
        let bytes = self
            .data
            .get(self.pos..self.pos + N)
            .ok_or_else(|| self.error("unexpected end of file".into()))?;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        if self.swap {
            out.reverse();
        }
        self.pos += N;
        Ok(out)
    }

    fn read_i32(&mut self) -> Result<i32, NlError> {
        Ok(i32::from_le_bytes(self.take::<4>()?))
    }
}

impl Source for BinarySource<'_> {
    fn read_char(&mut self) -> Result<u8, NlError> {
        let c = self
            .data
            .get(self.pos)
            .copied()
            .ok_or_else(|| self.error("unexpected end of file".into()))?;
        self.pos += 1;
        Ok(c)
    }

    fn read_uint(&mut self) -> Result<usize, NlError> {
        let v = self.read_i32()?;
        usize::try_from(v).map_err(|_| {
            self.pos -= 4;
            self.error(format!("expected a non-negative integer, found {v}"))
        })
    }

    fn read_int(&mut self) -> Result<i64, NlError> {
        Ok(i64::from(self.read_i32()?))
    }

    fn read_double(&mut self) -> Result<f64, NlError> {
        let v = f64::from_le_bytes(self.take::<8>()?);
        if v.is_nan() {
            self.pos -= 8;
            return Err(self.error("NaN where a number is expected".into()));
        }
        Ok(v)
    }

    fn read_short(&mut self) -> Result<f64, NlError> {
        Ok(f64::from(i16::from_le_bytes(self.take::<2>()?)))
    }

    fn read_long(&mut self) -> Result<f64, NlError> {
        Ok(f64::from(self.read_i32()?))
    }

    fn read_name(&mut self) -> Result<String, NlError> {
        let len = self.read_uint()?;
        let bytes = self
            .data
            .get(self.pos..self.pos.saturating_add(len))
            .ok_or_else(|| self.error(format!("string of {len} bytes past the end")))?;
        self.pos += len;
        Ok(String::from_utf8_lossy(bytes).into_owned())
    }

    fn end_line(&mut self) -> Result<(), NlError> {
        Ok(())
    }

    fn at_end(&mut self) -> bool {
        self.pos >= self.data.len()
    }

    fn error(&self, message: String) -> NlError {
        NlError::Binary {
            offset: self.base + self.pos,
            message,
        }
    }
}
