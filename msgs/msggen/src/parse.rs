//! The ROS 2 `.msg` format: its syntax tree and a parser that accepts what
//! `rosidl_adapter` (the first stage of `rosidl_generate_interfaces`) accepts.
//!
//! One line holds one element:
//! - a field: `TYPE NAME [DEFAULT]`, e.g. `float64 w 1` or `int32[] ids [1, 2]`;
//! - a constant: `TYPE NAME=VALUE`, e.g. `uint8 STATIC=0` (primitive or `string` types only).
//!
//! `TYPE` is a primitive (`bool byte char float32 float64 int8 uint8 … uint64 string`), a
//! bounded string `string<=N`, or a message `pkg/Type` (`Type` alone means the same
//! package), optionally followed by `[]` (sequence), `[N]` (fixed array) or `[<=N]`
//! (bounded sequence). `#` starts a comment anywhere on a line, as in `rosidl_adapter`,
//! so a `#` cannot appear inside a string value.
//!
//! Comments become documentation, following `rosidl_adapter`: the `#` lines at the top of
//! the file document the message; comment lines above an element and a comment at the
//! end of its line document that element; an indented comment line documents the element
//! above it.

use std::fmt;

use crate::Error;

/// A primitive (non-string) ROS 2 type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    /// `bool`: 1 byte, 0 or 1.
    Bool,
    /// `byte`: an opaque octet (IDL `octet`).
    Byte,
    /// `char`: an unsigned 8-bit character (IDL `uint8`).
    Char,
    /// `float32`.
    Float32,
    /// `float64`.
    Float64,
    /// `int8`.
    Int8,
    /// `uint8`.
    UInt8,
    /// `int16`.
    Int16,
    /// `uint16`.
    UInt16,
    /// `int32`.
    Int32,
    /// `uint32`.
    UInt32,
    /// `int64`.
    Int64,
    /// `uint64`.
    UInt64,
}

impl Primitive {
    /// Every primitive, in the order of the ROS 2 documentation.
    pub const ALL: [Primitive; 13] = [
        Primitive::Bool,
        Primitive::Byte,
        Primitive::Char,
        Primitive::Float32,
        Primitive::Float64,
        Primitive::Int8,
        Primitive::UInt8,
        Primitive::Int16,
        Primitive::UInt16,
        Primitive::Int32,
        Primitive::UInt32,
        Primitive::Int64,
        Primitive::UInt64,
    ];

    /// The `.msg` spelling, e.g. `"uint32"`.
    pub fn msg_name(self) -> &'static str {
        match self {
            Primitive::Bool => "bool",
            Primitive::Byte => "byte",
            Primitive::Char => "char",
            Primitive::Float32 => "float32",
            Primitive::Float64 => "float64",
            Primitive::Int8 => "int8",
            Primitive::UInt8 => "uint8",
            Primitive::Int16 => "int16",
            Primitive::UInt16 => "uint16",
            Primitive::Int32 => "int32",
            Primitive::UInt32 => "uint32",
            Primitive::Int64 => "int64",
            Primitive::UInt64 => "uint64",
        }
    }

    /// The Rust type: `byte` and `char` are `u8`, as in rclcpp and rclpy.
    pub fn rust_name(self) -> &'static str {
        match self {
            Primitive::Bool => "bool",
            Primitive::Byte | Primitive::Char | Primitive::UInt8 => "u8",
            Primitive::Float32 => "f32",
            Primitive::Float64 => "f64",
            Primitive::Int8 => "i8",
            Primitive::Int16 => "i16",
            Primitive::UInt16 => "u16",
            Primitive::Int32 => "i32",
            Primitive::UInt32 => "u32",
            Primitive::Int64 => "i64",
            Primitive::UInt64 => "u64",
        }
    }

    fn from_msg_name(name: &str) -> Option<Primitive> {
        Primitive::ALL.into_iter().find(|p| p.msg_name() == name)
    }

    /// The inclusive integer range of an integer-like type (`byte` and `char` are 0..=255).
    fn int_range(self) -> Option<(i128, i128)> {
        let bits_signed = |bits: u32| (-(1i128 << (bits - 1)), (1i128 << (bits - 1)) - 1);
        let bits_unsigned = |bits: u32| (0, (1i128 << bits) - 1);
        Some(match self {
            Primitive::Byte | Primitive::Char | Primitive::UInt8 => bits_unsigned(8),
            Primitive::Int8 => bits_signed(8),
            Primitive::Int16 => bits_signed(16),
            Primitive::UInt16 => bits_unsigned(16),
            Primitive::Int32 => bits_signed(32),
            Primitive::UInt32 => bits_unsigned(32),
            Primitive::Int64 => bits_signed(64),
            Primitive::UInt64 => bits_unsigned(64),
            Primitive::Bool | Primitive::Float32 | Primitive::Float64 => return None,
        })
    }
}

/// The element type of a field, without its array part.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum BaseType {
    /// A primitive number or `bool`.
    Primitive(Primitive),
    /// `string` (UTF-8), or `string<=N` with at most `N` bytes.
    String {
        /// The upper bound on the length, if any.
        bound: Option<usize>,
    },
    /// A message type; `package` is filled in for same-package references.
    Message {
        /// The package, e.g. `std_msgs`.
        package: String,
        /// The type name, e.g. `Header`.
        name: String,
    },
}

impl BaseType {
    /// `pkg/Type` for a message, `None` for primitives and strings.
    pub fn message_ref(&self) -> Option<String> {
        match self {
            BaseType::Message { package, name } => Some(format!("{package}/{name}")),
            _ => None,
        }
    }
}

impl fmt::Display for BaseType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BaseType::Primitive(p) => f.write_str(p.msg_name()),
            BaseType::String { bound: None } => f.write_str("string"),
            BaseType::String { bound: Some(n) } => write!(f, "string<={n}"),
            BaseType::Message { package, name } => write!(f, "{package}/{name}"),
        }
    }
}

/// Whether a field is a single value or which kind of array.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Array {
    /// A single value: `T`.
    Single,
    /// A sequence of any length: `T[]`.
    Unbounded,
    /// A sequence of at most `N` elements: `T[<=N]`.
    Bounded(usize),
    /// Exactly `N` elements: `T[N]`.
    Fixed(usize),
}

/// The full type of a field.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct FieldType {
    /// The element type.
    pub base: BaseType,
    /// The array part.
    pub array: Array,
}

impl fmt::Display for FieldType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.base)?;
        match self.array {
            Array::Single => Ok(()),
            Array::Unbounded => f.write_str("[]"),
            Array::Bounded(n) => write!(f, "[<={n}]"),
            Array::Fixed(n) => write!(f, "[{n}]"),
        }
    }
}

/// A constant or default value, already checked against its type.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `true` / `false` (also written `1` / `0`).
    Bool(bool),
    /// Any integer type, range-checked.
    Int(i128),
    /// `float32` / `float64` (may be `inf` or `nan`).
    Float(f64),
    /// A string, outer quotes removed.
    String(String),
    /// The default of an array field.
    Array(Vec<Value>),
}

/// A constant: `TYPE NAME=VALUE`.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    /// A primitive or unbounded `string`.
    pub ty: BaseType,
    /// Upper case, e.g. `STATIC`.
    pub name: String,
    /// The value, of type `ty`.
    pub value: Value,
    /// Comment lines, `#` removed.
    pub doc: Vec<String>,
    /// 1-based line in the file.
    pub line: usize,
}

/// A field: `TYPE NAME [DEFAULT]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// The type.
    pub ty: FieldType,
    /// Lower snake case, e.g. `heading_rate`.
    pub name: String,
    /// The default value, if the line gives one (primitive types only).
    pub default: Option<Value>,
    /// Comment lines, `#` removed.
    pub doc: Vec<String>,
    /// 1-based line in the file.
    pub line: usize,
}

/// One parsed `.msg` file.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageSpec {
    /// The package, e.g. `hcas_msgs`.
    pub package: String,
    /// The type name, e.g. `UavState` (the file name without `.msg`).
    pub name: String,
    /// The file-level comment lines.
    pub doc: Vec<String>,
    /// Constants, in file order.
    pub constants: Vec<Constant>,
    /// Fields, in file order: the order is the CDR wire layout.
    pub fields: Vec<Field>,
    /// The file's text, verbatim (it goes into `ros2msg` schemas).
    pub text: String,
    /// Where the text came from, for error messages.
    pub file: String,
}

impl MessageSpec {
    /// `pkg/Type` of every message type the fields use, each once, sorted.
    pub fn dependencies(&self) -> std::collections::BTreeSet<String> {
        self.fields
            .iter()
            .filter_map(|f| f.ty.base.message_ref())
            .collect()
    }
}

/// `^(?!.*__)(?!.*_$)[a-z][a-z0-9_]*$`: package and field names.
fn is_valid_snake_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some('a'..='z'))
        && chars.all(|c| matches!(c, 'a'..='z' | '0'..='9' | '_'))
        && !name.contains("__")
        && !name.ends_with('_')
}

/// `^[A-Z][A-Za-z0-9]*$`: message names.
pub fn is_valid_message_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some('A'..='Z')) && chars.all(|c| c.is_ascii_alphanumeric())
}

/// `^[A-Z]([A-Z0-9_]?[A-Z0-9]+)*$`: constant names (no `__`, no trailing `_`).
fn is_valid_constant_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some('A'..='Z'))
        && chars.all(|c| matches!(c, 'A'..='Z' | '0'..='9' | '_'))
        && !name.contains("__")
        && !name.ends_with('_')
}

/// Parses a positive decimal array or string bound.
fn parse_bound(text: &str, what: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if n > 0 && text.bytes().all(|b| b.is_ascii_digit()) => Ok(n),
        _ => Err(format!(
            "the {what} `{text}` must be an integer greater than 0"
        )),
    }
}

/// Parses a type string such as `float64`, `string<=8`, `std_msgs/Header[]`, `State2D[<=5]`.
pub fn parse_type(text: &str, package: &str) -> Result<FieldType, String> {
    let (base_text, array) = match text.strip_suffix(']') {
        None => (text, Array::Single),
        Some(rest) => {
            let open = rest
                .rfind('[')
                .ok_or_else(|| format!("type `{text}` ends with `]` but has no `[`"))?;
            let inside = &rest[open + 1..];
            let array = if inside.is_empty() {
                Array::Unbounded
            } else if let Some(bound) = inside.strip_prefix("<=") {
                Array::Bounded(parse_bound(bound, "array bound")?)
            } else {
                Array::Fixed(parse_bound(inside, "array size")?)
            };
            (&rest[..open], array)
        }
    };
    let base = parse_base_type(base_text, package)?;
    Ok(FieldType { base, array })
}

fn parse_base_type(text: &str, package: &str) -> Result<BaseType, String> {
    if let Some(p) = Primitive::from_msg_name(text) {
        return Ok(BaseType::Primitive(p));
    }
    if text == "string" {
        return Ok(BaseType::String { bound: None });
    }
    if let Some(bound) = text.strip_prefix("string<=") {
        return Ok(BaseType::String {
            bound: Some(parse_bound(bound, "string bound")?),
        });
    }
    if text == "wstring" || text.starts_with("wstring<=") {
        return Err("`wstring` (UTF-16) is not supported by hcas_msggen; use `string`".into());
    }
    if text == "time" || text == "duration" {
        return Err(format!(
            "`{text}` is a ROS 1 type; use `builtin_interfaces/{}`",
            if text == "time" { "Time" } else { "Duration" }
        ));
    }
    let (pkg, name) = match text.split('/').collect::<Vec<_>>()[..] {
        [name] => (package, name),
        [pkg, name] => (pkg, name),
        _ => return Err(format!("type `{text}` must be `Type` or `package/Type`")),
    };
    if !is_valid_snake_name(pkg) {
        return Err(format!(
            "`{pkg}` in type `{text}` is not a valid package name (lower snake case)"
        ));
    }
    if !is_valid_message_name(name) {
        return Err(format!(
            "`{name}` in type `{text}` is neither a primitive type nor a valid message name (CamelCase)"
        ));
    }
    Ok(BaseType::Message {
        package: pkg.to_string(),
        name: name.to_string(),
    })
}

/// Parses an integer as Python's `int(s)` then `int(s, 0)` do: decimal, `0x`, `0o`, `0b`.
fn parse_int(text: &str) -> Option<i128> {
    let (negative, digits) = match text.as_bytes().first() {
        Some(b'-') => (true, &text[1..]),
        Some(b'+') => (false, &text[1..]),
        _ => (false, text),
    };
    let lower = digits.to_ascii_lowercase();
    let (radix, digits) = if let Some(d) = lower.strip_prefix("0x") {
        (16, d)
    } else if let Some(d) = lower.strip_prefix("0o") {
        (8, d)
    } else if let Some(d) = lower.strip_prefix("0b") {
        (2, d)
    } else {
        (10, lower.as_str())
    };
    if digits.is_empty() || !digits.chars().all(|c| c.is_digit(radix)) {
        return None;
    }
    let magnitude = i128::from_str_radix(digits, radix).ok()?;
    Some(if negative { -magnitude } else { magnitude })
}

/// Removes one pair of matching outer quotes, as `rosidl_adapter` does; an inner quote of
/// the same kind must be escaped as `\"` (or `\'`).
fn unquote(text: &str) -> Result<String, String> {
    for quote in ['"', '\''] {
        if text.len() >= 2 && text.starts_with(quote) && text.ends_with(quote) {
            let inner = &text[1..text.len() - 1];
            let mut previous = None;
            for c in inner.chars() {
                if c == quote && previous != Some('\\') {
                    return Err(format!(
                        "the string {text} has an unescaped {quote} inside its quotes"
                    ));
                }
                previous = Some(c);
            }
            return Ok(inner.replace(&format!("\\{quote}"), &quote.to_string()));
        }
    }
    Ok(text.to_string())
}

/// Parses a single (non-array) value of a primitive or string type.
fn parse_scalar(base: &BaseType, text: &str) -> Result<Value, String> {
    match base {
        BaseType::Primitive(Primitive::Bool) => match text.to_ascii_lowercase().as_str() {
            "true" | "1" => Ok(Value::Bool(true)),
            "false" | "0" => Ok(Value::Bool(false)),
            _ => Err(format!("`{text}` is not a bool: write true, false, 1 or 0")),
        },
        BaseType::Primitive(p @ (Primitive::Float32 | Primitive::Float64)) => text
            .parse::<f64>()
            .map(Value::Float)
            .map_err(|_| format!("`{text}` is not a {} number", p.msg_name())),
        BaseType::Primitive(p) => {
            let (lo, hi) = p.int_range().expect("integer type");
            match parse_int(text) {
                Some(v) if (lo..=hi).contains(&v) => Ok(Value::Int(v)),
                Some(_) => Err(format!(
                    "{text} is out of range for {} ({lo} to {hi})",
                    p.msg_name()
                )),
                None => Err(format!("`{text}` is not an integer ({})", p.msg_name())),
            }
        }
        BaseType::String { bound } => {
            let s = unquote(text)?;
            match bound {
                Some(n) if s.len() > *n => Err(format!(
                    "the string {text} is longer than its bound of {n} bytes"
                )),
                _ => Ok(Value::String(s)),
            }
        }
        BaseType::Message { .. } => Err(format!(
            "`{base}` is a message type: only primitive and string fields take a default value"
        )),
    }
}

/// Splits the inside of `[...]` of a string-array default at commas outside quotes.
fn split_string_elements(inside: &str) -> Result<Vec<String>, String> {
    let mut elements = Vec::new();
    let mut rest = inside.trim_start();
    while !rest.is_empty() {
        let element;
        if let Some(quote) = rest.chars().next().filter(|c| *c == '"' || *c == '\'') {
            let mut end = None;
            let mut escaped = false;
            for (i, c) in rest.char_indices().skip(1) {
                if c == quote && !escaped {
                    end = Some(i);
                    break;
                }
                escaped = c == '\\';
            }
            let end = end.ok_or_else(|| format!("unterminated {quote} in `[{inside}]`"))?;
            element = rest[..=end].to_string();
            rest = &rest[end + 1..];
        } else {
            let end = rest.find(',').unwrap_or(rest.len());
            element = rest[..end].trim_end().to_string();
            rest = &rest[end..];
        }
        elements.push(element);
        rest = rest.trim_start();
        if let Some(after) = rest.strip_prefix(',') {
            rest = after.trim_start();
            if rest.is_empty() {
                return Err(format!("trailing `,` in `[{inside}]`"));
            }
        } else if !rest.is_empty() {
            return Err(format!("expected `,` before `{rest}` in `[{inside}]`"));
        }
    }
    Ok(elements)
}

/// Parses a default value (or a constant value) for `ty`.
pub fn parse_value(ty: &FieldType, text: &str) -> Result<Value, String> {
    if ty.array == Array::Single {
        return parse_scalar(&ty.base, text);
    }
    if let BaseType::Message { .. } = ty.base {
        return parse_scalar(&ty.base, text);
    }
    let inside = text
        .strip_prefix('[')
        .and_then(|t| t.strip_suffix(']'))
        .ok_or_else(|| format!("the default of array type `{ty}` must be written `[a, b, ...]`"))?;
    let elements: Vec<String> = if let BaseType::String { .. } = ty.base {
        split_string_elements(inside)?
    } else if inside.trim().is_empty() {
        Vec::new()
    } else {
        inside.split(',').map(|e| e.trim().to_string()).collect()
    };
    match ty.array {
        Array::Fixed(n) if elements.len() != n => {
            return Err(format!(
                "`{ty}` needs exactly {n} elements, the default has {}",
                elements.len()
            ))
        }
        Array::Bounded(n) if elements.len() > n => {
            return Err(format!(
                "`{ty}` holds at most {n} elements, the default has {}",
                elements.len()
            ))
        }
        _ => {}
    }
    elements
        .iter()
        .map(|e| parse_scalar(&ty.base, e))
        .collect::<Result<_, _>>()
        .map(Value::Array)
}

/// Tidies comment lines as `rosidl_adapter` does: drops leading, trailing and repeated
/// empty lines and removes the common indentation.
fn tidy_comment(lines: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for line in lines {
        let line = line.trim_end().to_string();
        if line.is_empty() && out.last().is_none_or(|l| l.is_empty()) {
            continue;
        }
        out.push(line);
    }
    while out.last().is_some_and(|l| l.is_empty()) {
        out.pop();
    }
    let indent = out
        .iter()
        .filter(|l| !l.is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()
        .unwrap_or(0);
    out.into_iter()
        .map(|l| l.get(indent..).unwrap_or("").to_string())
        .collect()
}

/// The element most recently parsed, so that an indented comment can be attached to it.
enum Last {
    None,
    Field,
    Constant,
}

/// Parses the text of `package/msg/<name>.msg`; `file` names it in errors.
pub fn parse_message(
    package: &str,
    name: &str,
    text: &str,
    file: &str,
) -> Result<MessageSpec, Error> {
    let err = |line: usize, message: String| Error {
        file: file.to_string(),
        line,
        message,
    };
    if !is_valid_snake_name(package) {
        return Err(err(
            0,
            format!("`{package}` is not a valid package name (lower snake case)"),
        ));
    }
    if !is_valid_message_name(name) {
        return Err(err(
            0,
            format!("`{name}` is not a valid message name (CamelCase, letters and digits)"),
        ));
    }
    let expanded = text.replace('\t', " ");
    let lines: Vec<&str> = expanded.lines().collect();
    let header_len = lines.iter().take_while(|l| l.starts_with('#')).count();
    let doc = lines[..header_len]
        .iter()
        .map(|l| l.trim_start_matches('#').to_string())
        .collect();

    let mut spec = MessageSpec {
        package: package.to_string(),
        name: name.to_string(),
        doc: tidy_comment(doc),
        constants: Vec::new(),
        fields: Vec::new(),
        text: text.to_string(),
        file: file.to_string(),
    };
    let mut pending_comments: Vec<String> = Vec::new();
    let mut last = Last::None;

    for (index, raw) in lines.iter().enumerate().skip(header_len) {
        let number = index + 1;
        let mut line = raw.trim_end();
        if line.is_empty() {
            continue;
        }
        if let Some(hash) = line.find('#') {
            let comment = line[hash..].trim_start_matches('#').to_string();
            line = &line[..hash];
            if !line.is_empty() && line.trim().is_empty() {
                // An indented comment line continues the documentation of the element above.
                match last {
                    Last::Field => spec.fields.last_mut().unwrap().doc.push(comment),
                    Last::Constant => spec.constants.last_mut().unwrap().doc.push(comment),
                    Last::None => {}
                }
                continue;
            }
            pending_comments.push(comment);
            line = line.trim_end();
            if line.is_empty() {
                continue;
            }
        }
        if line.starts_with(' ') {
            return Err(err(
                number,
                "an element must start at the beginning of the line (rosidl rejects indentation)"
                    .into(),
            ));
        }
        let (type_text, rest) = line.split_once(' ').unwrap_or((line, ""));
        let rest = rest.trim_start();
        if rest.is_empty() {
            return Err(err(
                number,
                format!("expected `TYPE NAME` or `TYPE NAME=VALUE`, found `{line}`"),
            ));
        }
        let ty = parse_type(type_text, package).map_err(|m| err(number, m))?;
        let doc = std::mem::take(&mut pending_comments);

        if let Some((const_name, value_text)) = rest.split_once('=') {
            let const_name = const_name.trim_end();
            let value_text = value_text.trim_start();
            let scalar = matches!(
                (&ty.base, ty.array),
                (
                    BaseType::Primitive(_) | BaseType::String { bound: None },
                    Array::Single
                )
            );
            if !scalar {
                return Err(err(
                    number,
                    format!("constant `{const_name}` has type `{ty}`: constants must be primitive or `string`"),
                ));
            }
            if !is_valid_constant_name(const_name) {
                return Err(err(
                    number,
                    format!("`{const_name}` is not a valid constant name (UPPER_CASE)"),
                ));
            }
            if spec.constants.iter().any(|c| c.name == const_name) {
                return Err(err(
                    number,
                    format!("constant `{const_name}` is defined twice"),
                ));
            }
            let value = parse_value(&ty, value_text)
                .map_err(|m| err(number, format!("constant `{const_name}`: {m}")))?;
            spec.constants.push(Constant {
                ty: ty.base,
                name: const_name.to_string(),
                value,
                doc,
                line: number,
            });
            last = Last::Constant;
        } else {
            let (field_name, default_text) = rest.split_once(' ').unwrap_or((rest, ""));
            let default_text = default_text.trim_start();
            if !is_valid_snake_name(field_name) {
                return Err(err(
                    number,
                    format!("`{field_name}` is not a valid field name (lower snake case)"),
                ));
            }
            if spec.fields.iter().any(|f| f.name == field_name) {
                return Err(err(
                    number,
                    format!("field `{field_name}` is defined twice"),
                ));
            }
            let default = if default_text.is_empty() {
                None
            } else {
                Some(
                    parse_value(&ty, default_text)
                        .map_err(|m| err(number, format!("default of `{field_name}`: {m}")))?,
                )
            };
            spec.fields.push(Field {
                ty,
                name: field_name.to_string(),
                default,
                doc,
                line: number,
            });
            last = Last::Field;
        }
    }
    for field in &mut spec.fields {
        field.doc = tidy_comment(std::mem::take(&mut field.doc));
    }
    for constant in &mut spec.constants {
        constant.doc = tidy_comment(std::mem::take(&mut constant.doc));
    }
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> MessageSpec {
        parse_message("pkg", "Msg", text, "pkg/msg/Msg.msg").unwrap_or_else(|e| panic!("{e}"))
    }

    /// The error's `Display`, which must start with `file:line:`.
    fn error(text: &str) -> String {
        parse_message("pkg", "Msg", text, "pkg/msg/Msg.msg")
            .expect_err("the text should not parse")
            .to_string()
    }

    fn field_type(text: &str) -> FieldType {
        parse(&format!("{text} f")).fields[0].ty.clone()
    }

    #[test]
    fn every_primitive_type() {
        for p in Primitive::ALL {
            let spec = parse(&format!("{} value", p.msg_name()));
            assert_eq!(spec.fields[0].ty.base, BaseType::Primitive(p));
            assert_eq!(spec.fields[0].ty.array, Array::Single);
        }
        assert_eq!(Primitive::Byte.rust_name(), "u8");
        assert_eq!(Primitive::Char.rust_name(), "u8");
        assert_eq!(Primitive::Float32.rust_name(), "f32");
        assert_eq!(Primitive::Int64.rust_name(), "i64");
    }

    #[test]
    fn strings_and_bounded_strings() {
        assert_eq!(field_type("string").base, BaseType::String { bound: None });
        assert_eq!(
            field_type("string<=10").base,
            BaseType::String { bound: Some(10) }
        );
    }

    #[test]
    fn arrays_of_every_kind() {
        assert_eq!(field_type("float64[]").array, Array::Unbounded);
        assert_eq!(field_type("float64[3]").array, Array::Fixed(3));
        assert_eq!(field_type("float64[<=5]").array, Array::Bounded(5));
        let t = field_type("string<=4[<=2]");
        assert_eq!(t.base, BaseType::String { bound: Some(4) });
        assert_eq!(t.array, Array::Bounded(2));
        assert_eq!(t.to_string(), "string<=4[<=2]");
    }

    #[test]
    fn nested_types_with_and_without_package() {
        let spec = parse("std_msgs/Header header\nState2D[] points\npkg/Other other");
        let refs: Vec<_> = spec
            .fields
            .iter()
            .map(|f| f.ty.base.message_ref().unwrap())
            .collect();
        assert_eq!(refs, ["std_msgs/Header", "pkg/State2D", "pkg/Other"]);
        assert_eq!(spec.fields[1].ty.array, Array::Unbounded);
        let deps: Vec<_> = spec.dependencies().into_iter().collect();
        assert_eq!(deps, ["pkg/Other", "pkg/State2D", "std_msgs/Header"]);
    }

    #[test]
    fn constants_of_each_kind() {
        let spec = parse(
            "uint8 A=0\nint32 NEG = -7\nuint16 HEX=0x1F\nfloat64 PI=3.5\nbool ON=True\n\
             string S=\"with \\\"quotes\\\"\"\nstring BARE=plain text\nchar C=65\nbyte B=0b101",
        );
        let values: Vec<(&str, &Value)> = spec
            .constants
            .iter()
            .map(|c| (c.name.as_str(), &c.value))
            .collect();
        assert_eq!(
            values,
            [
                ("A", &Value::Int(0)),
                ("NEG", &Value::Int(-7)),
                ("HEX", &Value::Int(31)),
                ("PI", &Value::Float(3.5)),
                ("ON", &Value::Bool(true)),
                ("S", &Value::String("with \"quotes\"".into())),
                ("BARE", &Value::String("plain text".into())),
                ("C", &Value::Int(65)),
                ("B", &Value::Int(5)),
            ]
        );
        assert!(spec.fields.is_empty());
        assert_eq!(spec.constants[1].line, 2);
    }

    #[test]
    fn default_values() {
        let spec = parse(
            "float64 w 1\nbool b false\nint8 i -128\nstring s 'it\\'s'\nstring t \"a # not a comment\"\n\
             float32[2] f [1.5, -inf]\nint32[<=3] some [1, 2]\nstring[] words [\"a,b\", c]\nuint8[] none []",
        );
        let defaults: Vec<_> = spec.fields.iter().map(|f| f.default.clone()).collect();
        assert_eq!(defaults[0], Some(Value::Float(1.0)));
        assert_eq!(defaults[1], Some(Value::Bool(false)));
        assert_eq!(defaults[2], Some(Value::Int(-128)));
        // One pair of outer quotes is removed and `\'` unescaped.
        assert_eq!(defaults[3], Some(Value::String("it's".into())));
        // `#` always starts a comment, as in rosidl: the default is cut there.
        assert_eq!(defaults[4], Some(Value::String("\"a".into())));
        assert_eq!(
            defaults[5],
            Some(Value::Array(vec![
                Value::Float(1.5),
                Value::Float(f64::NEG_INFINITY)
            ]))
        );
        assert_eq!(
            defaults[6],
            Some(Value::Array(vec![Value::Int(1), Value::Int(2)]))
        );
        assert_eq!(
            defaults[7],
            Some(Value::Array(vec![
                Value::String("a,b".into()),
                Value::String("c".into())
            ]))
        );
        assert_eq!(defaults[8], Some(Value::Array(vec![])));
    }

    #[test]
    fn comments_document_the_message_and_its_elements() {
        let spec = parse(
            "# The message.\n#   indented second line\n\n# above a\n\n# still above a\nfloat64 a  # [m] trailing\n  \
             # indented: continues a\nuint8 K=1 # the constant\nfloat64 b\n# at the end: dropped\n",
        );
        // `#` removed, then the common indentation.
        assert_eq!(spec.doc, ["The message.", "  indented second line"]);
        assert_eq!(
            spec.fields[0].doc,
            [
                "above a",
                "still above a",
                "[m] trailing",
                "indented: continues a"
            ]
        );
        assert_eq!(spec.constants[0].doc, ["the constant"]);
        assert!(spec.fields[1].doc.is_empty());
        assert_eq!(spec.fields[1].line, 10);
        assert!(spec.text.starts_with("# The message.\n"));
    }

    #[test]
    fn tabs_count_as_spaces() {
        let spec = parse("float64\tx\t# tab-separated");
        assert_eq!(spec.fields[0].name, "x");
        assert_eq!(spec.fields[0].doc, ["tab-separated"]);
    }

    #[test]
    fn errors_name_file_and_line() {
        let cases = [
            ("float64 x\nfloat65 y", "pkg/msg/Msg.msg:2: `float65` in type `float65` is neither"),
            ("float64", "pkg/msg/Msg.msg:1: expected `TYPE NAME`"),
            ("\n\nfloat64 X", "pkg/msg/Msg.msg:3: `X` is not a valid field name"),
            ("float64 a\nint32 a", "pkg/msg/Msg.msg:2: field `a` is defined twice"),
            ("uint8 lower=1", "pkg/msg/Msg.msg:1: `lower` is not a valid constant name"),
            ("uint8 A=1\nuint8 A=2", "pkg/msg/Msg.msg:2: constant `A` is defined twice"),
            ("uint8 A=256", "pkg/msg/Msg.msg:1: constant `A`: 256 is out of range for uint8 (0 to 255)"),
            ("char c -1", "pkg/msg/Msg.msg:1: default of `c`: -1 is out of range for char"),
            ("int32 A=one", "pkg/msg/Msg.msg:1: constant `A`: `one` is not an integer (int32)"),
            ("bool b yes", "pkg/msg/Msg.msg:1: default of `b`: `yes` is not a bool"),
            ("float64 x abc", "pkg/msg/Msg.msg:1: default of `x`: `abc` is not a float64 number"),
            ("int32[] A=1", "pkg/msg/Msg.msg:1: constant `A` has type `int32[]`"),
            ("string<=3 A=x", "pkg/msg/Msg.msg:1: constant `A` has type `string<=3`"),
            ("float64[0] x", "pkg/msg/Msg.msg:1: the array size `0` must be an integer greater than 0"),
            ("float64[<=n] x", "pkg/msg/Msg.msg:1: the array bound `n` must be"),
            ("string<=0 s", "pkg/msg/Msg.msg:1: the string bound `0` must be"),
            ("float64] x", "pkg/msg/Msg.msg:1: type `float64]` ends with `]` but has no `[`"),
            ("a/b/C x", "pkg/msg/Msg.msg:1: type `a/b/C` must be `Type` or `package/Type`"),
            ("Bad_Pkg/Type x", "pkg/msg/Msg.msg:1: `Bad_Pkg` in type `Bad_Pkg/Type` is not a valid package name"),
            ("std_msgs/Header h 1", "pkg/msg/Msg.msg:1: default of `h`: `std_msgs/Header` is a message type"),
            ("int32[2] a [1]", "pkg/msg/Msg.msg:1: default of `a`: `int32[2]` needs exactly 2 elements, the default has 1"),
            ("int32[<=1] a [1, 2]", "pkg/msg/Msg.msg:1: default of `a`: `int32[<=1]` holds at most 1 elements"),
            ("int32[] a 1", "pkg/msg/Msg.msg:1: default of `a`: the default of array type `int32[]` must be written"),
            ("string<=2 s abc", "pkg/msg/Msg.msg:1: default of `s`: the string abc is longer than its bound of 2 bytes"),
            ("string s \"a\"b\"", "pkg/msg/Msg.msg:1: default of `s`: the string \"a\"b\" has an unescaped \" inside"),
            ("string[] s [\"a]", "pkg/msg/Msg.msg:1: default of `s`: unterminated \" in `[\"a]`"),
            ("x\n float64 y", "pkg/msg/Msg.msg:1: expected `TYPE NAME`"),
            ("float64 x\n float64 y", "pkg/msg/Msg.msg:2: an element must start at the beginning of the line"),
            ("wstring w", "pkg/msg/Msg.msg:1: `wstring` (UTF-16) is not supported"),
            ("time t", "pkg/msg/Msg.msg:1: `time` is a ROS 1 type; use `builtin_interfaces/Time`"),
        ];
        for (text, expected) in cases {
            let message = error(text);
            assert!(
                message.starts_with(expected),
                "for {text:?}\n  got:      {message}\n  expected: {expected}…"
            );
        }
    }

    #[test]
    fn file_level_errors_name_the_file() {
        let e = parse_message("pkg", "lower", "", "x/lower.msg").unwrap_err();
        assert_eq!(e.line, 0);
        assert!(e
            .to_string()
            .starts_with("x/lower.msg: `lower` is not a valid message name"));
        assert!(parse_message("Pkg", "Msg", "", "x.msg").is_err());
    }

    #[test]
    fn empty_file_is_a_message_without_fields() {
        let spec = parse("# only a comment\n");
        assert!(spec.fields.is_empty() && spec.constants.is_empty());
        assert_eq!(spec.doc, ["only a comment"]);
    }
}
