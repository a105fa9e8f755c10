//! Finding the non-finite numbers (`NaN`, `Infinity`, `1e999`) of a body that is JSON but for them.

use super::{pointer_token, FieldError};

/// Deeper nesting than serde_json's own limit is not worth reading.
const MAX_DEPTH: usize = 256;

/// The first `NaN`, `Infinity`, `-Infinity` or overflowing number literal in
/// `body`, as an error at its pointer; `None` if there is none, or if the body
/// would still not be JSON with all of them replaced by `null`.
pub(super) fn first_non_finite(body: &[u8]) -> Option<FieldError> {
    let mut s = Scanner {
        b: body,
        i: 0,
        out: Vec::with_capacity(body.len()),
        path: Vec::new(),
        found: Vec::new(),
    };
    s.value(0)?;
    s.ws();
    if s.i != body.len() || s.found.is_empty() {
        return None;
    }
    // The scanner is lenient about details (escapes, number forms); serde_json
    // has the last word on whether the rest is JSON.
    serde_json::from_slice::<serde::de::IgnoredAny>(&s.out).ok()?;
    s.found.into_iter().next()
}

struct Scanner<'a> {
    b: &'a [u8],
    i: usize,
    out: Vec<u8>,
    path: Vec<String>,
    found: Vec<FieldError>,
}

impl Scanner<'_> {
    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    fn ws(&mut self) {
        while let Some(c @ (b' ' | b'\t' | b'\n' | b'\r')) = self.peek() {
            self.out.push(c);
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> Option<()> {
        (self.peek()? == c).then(|| {
            self.out.push(c);
            self.i += 1;
        })
    }

    fn literal(&mut self, word: &[u8]) -> bool {
        self.b[self.i..].starts_with(word)
    }

    fn pointer(&self) -> String {
        self.path
            .iter()
            .map(|k| format!("/{}", pointer_token(k)))
            .collect()
    }

    fn bad(&mut self, len: usize, what: String) {
        self.found.push(FieldError::new(
            self.pointer(),
            format!("not a finite number ({what}); JSON numbers must be finite"),
        ));
        self.i += len;
        self.out.extend_from_slice(b"null");
    }

    fn value(&mut self, depth: usize) -> Option<()> {
        if depth > MAX_DEPTH {
            return None;
        }
        self.ws();
        match self.peek()? {
            b'{' => self.object(depth),
            b'[' => self.array(depth),
            b'"' => self.string().map(|_| ()),
            _ if self.literal(b"NaN") => {
                self.bad(3, "NaN".into());
                Some(())
            }
            _ if self.literal(b"Infinity") => {
                self.bad(8, "Infinity".into());
                Some(())
            }
            _ if self.literal(b"-Infinity") => {
                self.bad(9, "-Infinity".into());
                Some(())
            }
            _ if self.literal(b"true") || self.literal(b"null") => {
                self.out.extend_from_slice(&self.b[self.i..self.i + 4]);
                self.i += 4;
                Some(())
            }
            _ if self.literal(b"false") => {
                self.out.extend_from_slice(b"false");
                self.i += 5;
                Some(())
            }
            b'-' | b'0'..=b'9' => self.number(),
            _ => None,
        }
    }

    fn number(&mut self) -> Option<()> {
        let start = self.i;
        while matches!(
            self.peek(),
            Some(b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E')
        ) {
            self.i += 1;
        }
        let token = std::str::from_utf8(&self.b[start..self.i]).ok()?;
        let value: f64 = token.parse().ok()?;
        if value.is_finite() {
            self.out.extend_from_slice(token.as_bytes());
        } else {
            let token = token.to_string();
            self.i = start;
            self.bad(token.len(), format!("{token} overflows a 64-bit float"));
        }
        Some(())
    }

    /// A string, copied; returns its raw text including the quotes.
    fn string(&mut self) -> Option<&[u8]> {
        let start = self.i;
        self.eat(b'"')?;
        loop {
            let c = self.peek()?;
            self.out.push(c);
            self.i += 1;
            match c {
                b'"' => return Some(&self.b[start..self.i]),
                b'\\' => {
                    self.out.push(self.peek()?);
                    self.i += 1;
                }
                _ => {}
            }
        }
    }

    fn object(&mut self, depth: usize) -> Option<()> {
        self.eat(b'{')?;
        self.ws();
        if self.eat(b'}').is_some() {
            return Some(());
        }
        loop {
            self.ws();
            let raw = self.string()?;
            let key = serde_json::from_slice::<String>(raw)
                .unwrap_or_else(|_| String::from_utf8_lossy(&raw[1..raw.len() - 1]).into());
            self.ws();
            self.eat(b':')?;
            self.path.push(key);
            self.value(depth + 1)?;
            self.path.pop();
            self.ws();
            if self.eat(b',').is_none() {
                return self.eat(b'}');
            }
        }
    }

    fn array(&mut self, depth: usize) -> Option<()> {
        self.eat(b'[')?;
        self.ws();
        if self.eat(b']').is_some() {
            return Some(());
        }
        let mut index = 0usize;
        loop {
            self.path.push(index.to_string());
            self.value(depth + 1)?;
            self.path.pop();
            self.ws();
            if self.eat(b',').is_none() {
                return self.eat(b']');
            }
            index += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::request::{flat, from_json, FieldError, PlanRequest, ReadError};

    fn non_finite_at(body: &str) -> FieldError {
        match from_json::<PlanRequest>(body.as_bytes()) {
            Err(ReadError::Type(e)) => e,
            other => panic!("{body}: {other:?}"),
        }
    }

    #[test]
    fn nan_and_infinite_numbers_are_invalid_values_at_their_pointer() {
        // What Python's json.dumps writes for float('nan') and float('inf').
        let mut text = serde_json::to_string(&flat()).unwrap();
        text = text.replacen("5.0,5.0,5.0", "5.0,NaN,5.0", 1);
        let e = non_finite_at(&text);
        assert_eq!(e.pointer, "/map/elevation_m/1");
        assert!(
            e.message.contains("not a finite number (NaN)"),
            "{}",
            e.message
        );

        let e = non_finite_at(r#"{"map": {}, "area": {}, "params": {"p1": Infinity}}"#);
        assert_eq!(e.pointer, "/params/p1");
        assert!(e.message.contains("(Infinity)"), "{}", e.message);
        let e = non_finite_at(r#"{"map": {}, "area": {"polygon": [[0, 0], [1, -Infinity]]}}"#);
        assert_eq!(e.pointer, "/area/polygon/1/1");
        // 1e999 is valid JSON text but no f64: the same class of error.
        let e = non_finite_at(r#"{"map": {"cell_size_m": 1e999}, "area": {}}"#);
        assert_eq!(e.pointer, "/map/cell_size_m");
        assert!(e.message.contains("1e999 overflows"), "{}", e.message);
        // Keys with escapes and pointer characters are escaped per RFC 6901.
        let e = non_finite_at(r#"{"map": {}, "a\/b~c": NaN}"#);
        assert_eq!(e.pointer, "/a~1b~0c");
        // The first of several.
        let e = non_finite_at(r#"{"map": {"datum_m": -Infinity}, "area": {"x": NaN}}"#);
        assert_eq!(e.pointer, "/map/datum_m");
    }

    #[test]
    fn nan_inside_strings_or_in_broken_json_is_not_a_number_error() {
        // "NaN" as a string is an ordinary type error at its field.
        let e = non_finite_at(r#"{"map": {"cell_size_m": "NaN"}, "area": {}}"#);
        assert_eq!(e.pointer, "/map/cell_size_m");
        assert!(e.message.contains("invalid type"), "{}", e.message);
        // Otherwise malformed bodies stay malformed, whatever they contain.
        for body in [
            r#"{"map": NaN"#,
            r#"{"map": NaN,, "area": {}}"#,
            r#"{"map": Nonsense}"#,
            r#"{"map": NaNa}"#,
            r#"[NaN] trailing"#,
        ] {
            assert!(
                matches!(
                    from_json::<PlanRequest>(body.as_bytes()),
                    Err(ReadError::Syntax(_))
                ),
                "{body}"
            );
        }
        // Deep nesting is refused without exhausting the stack.
        let deep = format!("{}NaN{}", "[".repeat(100_000), "]".repeat(100_000));
        assert!(matches!(
            from_json::<serde_json::Value>(deep.as_bytes()),
            Err(ReadError::Syntax(_))
        ));
    }
}
