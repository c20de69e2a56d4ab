//! TOML text to a tree of plain Rust values with the line and column of
//! every key and value; no Python here, so that `fuzz/` can drive it alone.
//! Parsing is done by the `toml` crate (which refuses nesting beyond its
//! own recursion limit); this module only walks its spanned tree.

use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// A 1-based line and a 1-based column counted in characters.
pub type Place = (usize, usize);

/// Bytes per checkpoint of [`Lines`]: a place is found by counting at most
/// this many bytes, so placing every value of a line is linear in its length.
const BLOCK: usize = 64;

/// Line starts and character counts of a text, to turn a byte offset into a
/// [`Place`] in O(log lines + BLOCK) time.
pub struct Lines<'a> {
    text: &'a str,
    starts: Vec<usize>,
    /// `chars[b]`: the number of characters before byte `b * BLOCK`.
    chars: Vec<usize>,
}

/// Whether a byte starts a character (is not a UTF-8 continuation byte).
fn starts_char(b: u8) -> bool {
    (b & 0xC0) != 0x80
}

impl<'a> Lines<'a> {
    /// Indexes `text` (linear time).
    pub fn new(text: &'a str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        let mut chars = Vec::with_capacity(text.len() / BLOCK + 1);
        let mut seen = 0;
        for block in text.as_bytes().chunks(BLOCK) {
            chars.push(seen);
            seen += block.iter().filter(|&&b| starts_char(b)).count();
        }
        chars.push(seen);
        Self {
            text,
            starts,
            chars,
        }
    }

    /// The number of characters before byte `offset` (a character boundary).
    fn chars_before(&self, offset: usize) -> usize {
        let block = offset / BLOCK;
        let from = block * BLOCK;
        self.chars[block]
            + self.text.as_bytes()[from..offset]
                .iter()
                .filter(|&&b| starts_char(b))
                .count()
    }

    /// The place of byte `offset` (clamped to the text; an offset inside a
    /// multi-byte character is the place of that character).
    pub fn place(&self, offset: usize) -> Place {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let start = self.starts[line];
        (
            line + 1,
            self.chars_before(offset) - self.chars_before(start) + 1,
        )
    }
}

/// A key of a table and where it was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    /// The key's text.
    pub name: String,
    /// Where the key starts.
    pub at: Place,
}

/// A value and where it was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The value.
    pub value: Value,
    /// Where the value starts.
    pub at: Place,
}

/// A TOML value; a date or time is kept as its text.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A string.
    String(String),
    /// An integer that fits an `i64`.
    Integer(i64),
    /// A float (finite, or written as `inf`/`nan`).
    Float(f64),
    /// A boolean.
    Boolean(bool),
    /// A date or time, as written.
    Datetime(String),
    /// An array.
    Array(Vec<Node>),
    /// A table, its keys in document order.
    Table(Vec<(Key, Node)>),
}

/// Why a text is not a TOML document that [`parse`] takes, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// What is wrong.
    pub message: String,
    /// Where.
    pub at: Place,
}

struct Walk<'a> {
    lines: Lines<'a>,
}

impl Walk<'_> {
    fn table(&self, table: &DeTable<'_>) -> Result<Vec<(Key, Node)>, Problem> {
        table
            .iter()
            .map(|(key, value)| {
                let key = Key {
                    name: key.get_ref().to_string(),
                    at: self.lines.place(key.span().start),
                };
                Ok((key, self.value(value)?))
            })
            .collect()
    }

    fn value(&self, value: &Spanned<DeValue<'_>>) -> Result<Node, Problem> {
        let at = self.lines.place(value.span().start);
        let bad = |what: &str| Problem {
            message: format!("{what} out of range"),
            at,
        };
        let value = match value.get_ref() {
            DeValue::String(s) => Value::String(s.to_string()),
            DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
                Ok(i) => Value::Integer(i),
                Err(_) => return Err(bad("integer")),
            },
            DeValue::Float(f) => match f.as_str().parse::<f64>() {
                // `inf` and `nan` as written pass on (the validator names
                // them); digits that overflow to infinity do not
                Ok(x) if x.is_finite() || !f.as_str().chars().any(|c| c.is_ascii_digit()) => {
                    Value::Float(x)
                }
                _ => return Err(bad("floating-point number")),
            },
            DeValue::Boolean(b) => Value::Boolean(*b),
            DeValue::Datetime(d) => Value::Datetime(d.to_string()),
            DeValue::Array(items) => Value::Array(
                items
                    .iter()
                    .map(|item| self.value(item))
                    .collect::<Result<_, _>>()?,
            ),
            DeValue::Table(t) => Value::Table(self.table(t)?),
        };
        Ok(Node { value, at })
    }
}

/// Parses a TOML document into its top-level table, or the first problem.
pub fn parse(text: &str) -> Result<Vec<(Key, Node)>, Problem> {
    let lines = Lines::new(text);
    match DeTable::parse(text) {
        Ok(root) => Walk { lines }.table(root.get_ref()),
        Err(e) => Err(Problem {
            message: e.message().to_string(),
            at: lines.place(e.span().map_or(0, |s| s.start)),
        }),
    }
}
