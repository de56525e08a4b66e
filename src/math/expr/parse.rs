//! The recursive-descent parser of the grammar in the module doc of [`super`]: characters in,
//! a simplified [`Node`] tree out, or an [`ExprError`] with the character position where the
//! input stopped making sense. Nesting is counted against [`MAX_DEPTH`].

use super::simplify::{add, div, f1, f2, mul, neg, pow, sub};
use super::tree::{FUNCTIONS, Func, Node, Node::*};
use super::{ExprError, ExprErrorKind, MAX_DEPTH};

/// The parser's state: the source's characters, the position, the allowed variable names and
/// the current nesting depth.
pub(super) struct Parser<'a> {
    chars: Vec<char>,
    pos: usize,
    vars: &'a [&'a str],
    depth: usize,
}

fn is_name_start(ch: char) -> bool {
    ch.is_ascii_alphabetic() || ch == '_'
}

fn is_name_char(ch: char) -> bool {
    ch.is_ascii_alphanumeric() || ch == '_'
}

impl<'a> Parser<'a> {
    /// A parser of `source` with the variables `vars` (matched by index).
    pub(super) fn new(source: &str, vars: &'a [&'a str]) -> Parser<'a> {
        Parser {
            chars: source.chars().collect(),
            pos: 0,
            vars,
            depth: 0,
        }
    }

    fn peek(&self) -> Option<char> {
        self.chars.get(self.pos).copied()
    }

    fn skip_ws(&mut self) {
        while self.peek().is_some_and(char::is_whitespace) {
            self.pos += 1;
        }
    }

    /// Describes the token at `self.pos` for messages.
    fn found(&self) -> String {
        match self.peek() {
            None => "end of expression".to_string(),
            Some(ch) if is_name_char(ch) || ch == '.' => {
                let word: String = self.chars[self.pos..]
                    .iter()
                    .take_while(|&&ch| is_name_char(ch) || ch == '.')
                    .collect();
                format!("`{word}`")
            }
            Some(ch) => format!("`{ch}`"),
        }
    }

    fn enter(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(ExprError::new(
                ExprErrorKind::TooDeep,
                self.pos,
                format!("expression nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        Ok(())
    }

    /// The whole source as one expression (nothing may follow it).
    pub(super) fn parse_all(&mut self) -> Result<Node, ExprError> {
        self.skip_ws();
        if self.peek().is_none() {
            return Err(ExprError::new(ExprErrorKind::Empty, 0, "empty expression"));
        }
        let node = self.expr()?;
        self.skip_ws();
        match self.peek() {
            None => Ok(node),
            Some(')') => Err(ExprError::new(
                ExprErrorKind::UnbalancedParentheses,
                self.pos,
                "`)` without a matching `(`",
            )),
            Some(_) => Err(ExprError::new(
                ExprErrorKind::TrailingInput,
                self.pos,
                format!(
                    "unexpected {} after a complete expression (expected an operator)",
                    self.found()
                ),
            )),
        }
    }

    /// Each link of an operator chain deepens the tree by one, so it counts as a nesting
    /// level until the chain ends.
    fn expr(&mut self) -> Result<Node, ExprError> {
        let outer = self.depth;
        let mut lhs = self.term()?;
        loop {
            self.skip_ws();
            match self.peek() {
                Some('+') => {
                    self.enter()?;
                    self.pos += 1;
                    lhs = add(lhs, self.term()?);
                }
                Some('-') => {
                    self.enter()?;
                    self.pos += 1;
                    lhs = sub(lhs, self.term()?);
                }
                _ => break,
            }
        }
        self.depth = outer;
        Ok(lhs)
    }

    fn term(&mut self) -> Result<Node, ExprError> {
        let outer = self.depth;
        let mut lhs = self.unary()?;
        loop {
            self.skip_ws();
            match self.peek() {
                Some('*') => {
                    self.enter()?;
                    self.pos += 1;
                    lhs = mul(lhs, self.unary()?);
                }
                Some('/') => {
                    self.enter()?;
                    self.pos += 1;
                    lhs = div(lhs, self.unary()?);
                }
                _ => break,
            }
        }
        self.depth = outer;
        Ok(lhs)
    }

    fn unary(&mut self) -> Result<Node, ExprError> {
        self.skip_ws();
        self.enter()?;
        let node = match self.peek() {
            Some('-') => {
                self.pos += 1;
                neg(self.unary()?)
            }
            Some('+') => {
                self.pos += 1;
                self.unary()?
            }
            _ => self.power()?,
        };
        self.depth -= 1;
        Ok(node)
    }

    fn power(&mut self) -> Result<Node, ExprError> {
        let base = self.primary()?;
        self.skip_ws();
        if self.peek() == Some('^') {
            self.pos += 1;
            let exponent = self.unary()?;
            Ok(pow(base, exponent))
        } else {
            Ok(base)
        }
    }

    fn primary(&mut self) -> Result<Node, ExprError> {
        self.skip_ws();
        let start = self.pos;
        match self.peek() {
            Some(ch) if ch.is_ascii_digit() || ch == '.' => self.number(),
            Some(ch) if is_name_start(ch) => {
                while self.peek().is_some_and(is_name_char) {
                    self.pos += 1;
                }
                let name: String = self.chars[start..self.pos].iter().collect();
                self.skip_ws();
                if self.peek() == Some('(') {
                    self.call(&name, start)
                } else {
                    self.name(&name, start)
                }
            }
            Some('(') => {
                self.enter()?;
                self.pos += 1;
                self.skip_ws();
                if self.peek() == Some(')') {
                    return Err(ExprError::new(
                        ExprErrorKind::Empty,
                        start,
                        "empty parentheses",
                    ));
                }
                let inner = self.expr()?;
                self.skip_ws();
                match self.peek() {
                    Some(')') => self.pos += 1,
                    None => {
                        return Err(ExprError::new(
                            ExprErrorKind::UnbalancedParentheses,
                            start,
                            "`(` is never closed",
                        ));
                    }
                    Some(_) => {
                        return Err(ExprError::new(
                            ExprErrorKind::Unexpected,
                            self.pos,
                            format!("expected an operator or `)`, found {}", self.found()),
                        ));
                    }
                }
                self.depth -= 1;
                Ok(inner)
            }
            _ => Err(ExprError::new(
                ExprErrorKind::Unexpected,
                start,
                format!(
                    "expected a number, variable, function or `(`, found {}",
                    self.found()
                ),
            )),
        }
    }

    fn number(&mut self) -> Result<Node, ExprError> {
        let start = self.pos;
        let digits = |p: &mut Self| {
            let s = p.pos;
            while p.peek().is_some_and(|ch| ch.is_ascii_digit()) {
                p.pos += 1;
            }
            p.pos - s
        };
        let mut mantissa_digits = digits(self);
        if self.peek() == Some('.') {
            self.pos += 1;
            mantissa_digits += digits(self);
        }
        let mut ok = mantissa_digits > 0;
        if matches!(self.peek(), Some('e' | 'E')) {
            // An exponent marker directly after a number always belongs to it ("2e" is no
            // product in this language).
            self.pos += 1;
            if matches!(self.peek(), Some('+' | '-')) {
                self.pos += 1;
            }
            ok &= digits(self) > 0;
        }
        // Glued-on digits or dots make the whole word a bad number ("1.2.3", "1e5.5"); a glued
        // letter ends the number ("2x" is then trailing input).
        if self
            .peek()
            .is_some_and(|ch| ch.is_ascii_digit() || ch == '.')
        {
            ok = false;
            while self
                .peek()
                .is_some_and(|ch| ch.is_ascii_digit() || ch == '.')
            {
                self.pos += 1;
            }
        }
        let text: String = self.chars[start..self.pos].iter().collect();
        let value = if ok { text.parse::<f64>().ok() } else { None };
        match value {
            Some(v) if v.is_finite() => Ok(Const(v)),
            Some(_) => Err(ExprError::new(
                ExprErrorKind::BadNumber,
                start,
                format!("number `{text}` is out of range"),
            )),
            None => Err(ExprError::new(
                ExprErrorKind::BadNumber,
                start,
                format!("bad number `{text}`"),
            )),
        }
    }

    fn name(&mut self, name: &str, start: usize) -> Result<Node, ExprError> {
        if let Some(i) = self.vars.iter().position(|v| *v == name) {
            return Ok(Var(i));
        }
        match name {
            "pi" => return Ok(Const(std::f64::consts::PI)),
            "e" => return Ok(Const(std::f64::consts::E)),
            _ => {}
        }
        if FUNCTIONS.iter().any(|(n, _)| *n == name) {
            return Err(ExprError::new(
                ExprErrorKind::Unexpected,
                start,
                format!("function `{name}` must be followed by its arguments in parentheses"),
            ));
        }
        let message = if self.vars.is_empty() {
            format!("unknown variable `{name}`; no variables are allowed here")
        } else {
            format!(
                "unknown variable `{name}`; expected one of {}",
                self.vars.join(", ")
            )
        };
        Err(ExprError::new(
            ExprErrorKind::UnknownVariable,
            start,
            message,
        ))
    }

    /// Parses `( args )` after the function name `name` that starts at `start`.
    fn call(&mut self, name: &str, start: usize) -> Result<Node, ExprError> {
        let Some(&(_, func)) = FUNCTIONS.iter().find(|(n, _)| *n == name) else {
            let names: Vec<&str> = FUNCTIONS.iter().map(|(n, _)| *n).collect();
            return Err(ExprError::new(
                ExprErrorKind::UnknownFunction,
                start,
                format!(
                    "unknown function `{name}`; expected one of {}",
                    names.join(", ")
                ),
            ));
        };
        self.enter()?;
        let open = self.pos;
        self.pos += 1; // '('
        let mut args = Vec::new();
        self.skip_ws();
        if self.peek() == Some(')') {
            self.pos += 1;
        } else {
            loop {
                args.push(self.expr()?);
                self.skip_ws();
                match self.peek() {
                    Some(',') => self.pos += 1,
                    Some(')') => {
                        self.pos += 1;
                        break;
                    }
                    None => {
                        return Err(ExprError::new(
                            ExprErrorKind::UnbalancedParentheses,
                            open,
                            format!("`(` of `{name}(` is never closed"),
                        ));
                    }
                    Some(_) => {
                        return Err(ExprError::new(
                            ExprErrorKind::Unexpected,
                            self.pos,
                            format!("expected `,` or `)`, found {}", self.found()),
                        ));
                    }
                }
            }
        }
        self.depth -= 1;
        let expected = match func {
            Func::One(_) => 1,
            Func::Two(_) => 2,
        };
        if args.len() != expected {
            return Err(ExprError::new(
                ExprErrorKind::ArgumentCount,
                start,
                format!(
                    "function `{name}` takes {expected} argument{}, found {}",
                    if expected == 1 { "" } else { "s" },
                    args.len()
                ),
            ));
        }
        let mut args = args.into_iter();
        let a = args.next().unwrap_or(Const(f64::NAN));
        Ok(match func {
            Func::One(f) => f1(f, a),
            Func::Two(f) => f2(f, a, args.next().unwrap_or(Const(f64::NAN))),
        })
    }
}
