//! The tokens of a `.reward` file, comments included.
//!
//! The parser skips comments; the formatter and the language server need
//! them, and need every token's exact text (numbers are kept as written).
//! The lexer is total: any text gives tokens, and on text that parses,
//! the code tokens are exactly the grammar's terminals.

use rewardc_diagnostics::Span;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TokenKind {
    /// A name that is not a keyword (declared names, built-ins, types, sources).
    Ident,
    /// One of [`rewardc_syntax::KEYWORDS`].
    Keyword,
    Number,
    /// Operators and punctuation: `+ - * / ^ < <= > >= == != = .. . , : ( ) [ ]`.
    Punct,
    /// `#` to the end of the line (without the line terminator).
    Comment,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Token {
    pub kind: TokenKind,
    pub span: Span,
    /// For comments: nothing but whitespace precedes it on its line.
    pub own_line: bool,
}

impl Token {
    pub fn text<'a>(&self, source: &'a str) -> &'a str {
        &source[self.span.start..self.span.end]
    }
}

const TWO_CHAR: &[&str] = &["<=", ">=", "==", "!=", "..", "->"];

/// Splits `text` into tokens.
pub fn lex(text: &str) -> Vec<Token> {
    let bytes = text.as_bytes();
    let mut tokens = Vec::new();
    let mut i = 0;
    let mut line_has_code = false;
    let is_ident = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let digits = |mut j: usize| {
        while j < bytes.len() && bytes[j].is_ascii_digit() {
            j += 1;
        }
        j
    };
    while i < bytes.len() {
        let b = bytes[i];
        let start = i;
        let kind = match b {
            b'\n' => {
                line_has_code = false;
                i += 1;
                continue;
            }
            b' ' | b'\t' | b'\r' => {
                i += 1;
                continue;
            }
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                let end = start + text[start..i].trim_end().len();
                tokens.push(Token {
                    kind: TokenKind::Comment,
                    span: Span::new(start, end),
                    own_line: !line_has_code,
                });
                continue;
            }
            b if b.is_ascii_digit() => {
                i = digits(i);
                if i + 1 < bytes.len() && bytes[i] == b'.' && bytes[i + 1].is_ascii_digit() {
                    i = digits(i + 1);
                }
                if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                    let mut j = i + 1;
                    if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
                        j += 1;
                    }
                    if j < bytes.len() && bytes[j].is_ascii_digit() {
                        i = digits(j);
                    }
                }
                TokenKind::Number
            }
            b if b.is_ascii_alphabetic() || b == b'_' => {
                while i < bytes.len() && is_ident(bytes[i]) {
                    i += 1;
                }
                if rewardc_syntax::KEYWORDS.contains(&&text[start..i]) {
                    TokenKind::Keyword
                } else {
                    TokenKind::Ident
                }
            }
            _ => {
                if TWO_CHAR.iter().any(|p| text[i..].starts_with(p)) {
                    i += 2;
                } else {
                    // One character (possibly multi-byte, in text that does not parse).
                    i += text[i..].chars().next().map_or(1, char::len_utf8);
                }
                TokenKind::Punct
            }
        };
        line_has_code = true;
        tokens.push(Token {
            kind,
            span: Span::new(start, i),
            own_line: false,
        });
    }
    tokens
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<(TokenKind, &str)> {
        lex(text).iter().map(|t| (t.kind, t.text(text))).collect()
    }

    #[test]
    fn numbers_ranges_and_components() {
        use TokenKind::*;
        assert_eq!(
            kinds("0..1.5e-3 v.x 2e"),
            vec![
                (Number, "0"),
                (Punct, ".."),
                (Number, "1.5e-3"),
                (Ident, "v"),
                (Punct, "."),
                (Ident, "x"),
                (Number, "2"),
                (Ident, "e"),
            ]
        );
    }

    #[test]
    fn comments_know_their_line() {
        let t = lex("# own\nlet a = 1 # trailing  \r\n  # own again");
        let comments: Vec<_> = t.iter().filter(|t| t.kind == TokenKind::Comment).collect();
        assert_eq!(comments.len(), 3);
        assert!(comments[0].own_line && !comments[1].own_line && comments[2].own_line);
        assert_eq!(
            comments[1].text("# own\nlet a = 1 # trailing  \r\n  # own again"),
            "# trailing"
        );
    }
}
