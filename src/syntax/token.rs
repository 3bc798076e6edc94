//! The tokenizer: a cursor over the source that yields one token at a time,
//! so a million-number polyhedron never needs a token vector.
//!
//! Tokens are separated by any Unicode whitespace; `#` starts a comment that
//! runs to the end of the line. A token is a number, an extension attribute
//! `key=value`, or anything else (a "word", always an error where it appears).

use crate::span::Span;
use nom::branch::alt;
use nom::character::complete::{char, digit0, digit1, one_of};
use nom::combinator::{opt, recognize};
use nom::{IResult, Parser};

/// What a token is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TokenKind<'a> {
    /// A number in the format's grammar; the text keeps its source form so
    /// that integer-ness can be judged.
    Number(&'a str),
    /// `key=value`, value a number or a double-quoted string (kept with its
    /// quotes).
    Attribute { key: &'a str, value: &'a str },
    /// Anything else.
    Word(&'a str),
}

/// One token and where it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Token<'a> {
    pub kind: TokenKind<'a>,
    pub span: Span,
}

impl<'a> Token<'a> {
    /// The token's source text.
    pub fn text(&self, source: &'a str) -> &'a str {
        &source[self.span.range()]
    }
}

/// The number grammar: optional sign, digits with optional fraction (or a
/// leading-dot fraction), optional exponent.
fn number_lexeme(input: &str) -> IResult<&str, &str> {
    recognize((
        opt(one_of("+-")),
        alt((recognize((digit1, opt((char('.'), digit0)))), recognize((char('.'), digit1)))),
        opt((one_of("eE"), opt(one_of("+-")), digit1)),
    ))
    .parse(input)
}

/// Whether `text` is exactly one number of the format's grammar.
pub fn is_number(text: &str) -> bool {
    matches!(number_lexeme(text), Ok(("", _)))
}

/// `-?digits(.digits*)?`: the shape of nearly every number in real files,
/// recognised without the general grammar: it more than halved the parse
/// time of `cargo bench --bench parse` (see docs/performance.md).
/// Everything else goes through [`is_number`].
fn is_plain_decimal(bytes: &[u8]) -> bool {
    let digits = bytes.strip_prefix(b"-").unwrap_or(bytes);
    let integer_len = digits.iter().take_while(|b| b.is_ascii_digit()).count();
    if integer_len == 0 {
        return false;
    }
    match &digits[integer_len..] {
        [] => true,
        [b'.', fraction @ ..] => fraction.iter().all(u8::is_ascii_digit),
        _ => false,
    }
}

/// A cursor over the source text.
#[derive(Debug, Clone)]
pub struct Lexer<'a> {
    source: &'a str,
    pos: usize,
    peeked: Option<Option<Token<'a>>>,
}

impl<'a> Lexer<'a> {
    pub fn new(source: &'a str) -> Lexer<'a> {
        Lexer { source, pos: 0, peeked: None }
    }

    pub fn source(&self) -> &'a str {
        self.source
    }

    /// Byte offset just past the last consumed token (or peeked-over space).
    pub fn position(&self) -> usize {
        self.pos
    }

    /// An upper bound on the number of tokens left: every token takes at
    /// least one byte and is followed by a separator or the end. Used to
    /// refuse absurd counts before allocating for them.
    pub fn max_tokens_left(&self) -> usize {
        let start = match &self.peeked {
            Some(Some(token)) => token.span.start as usize,
            Some(None) => self.source.len(),
            None => self.pos,
        };
        (self.source.len() - start).div_ceil(2)
    }

    /// The span of the end of the input (for "file ended" diagnostics).
    pub fn end_span(&self) -> Span {
        let end = self.source.trim_end().len();
        Span::new(end, end)
    }

    pub fn peek(&mut self) -> Option<Token<'a>> {
        if self.peeked.is_none() {
            self.peeked = Some(self.scan());
        }
        self.peeked.unwrap_or(None)
    }

    pub fn next_token(&mut self) -> Option<Token<'a>> {
        match self.peeked.take() {
            Some(token) => token,
            None => self.scan(),
        }
    }

    fn skip_space_and_comments(&mut self) {
        let bytes = self.source.as_bytes();
        while self.pos < bytes.len() {
            let b = bytes[self.pos];
            if b == b' ' || b == b'\n' || b == b'\t' || b == b'\r' || b == 0x0b || b == 0x0c {
                self.pos += 1;
            } else if b == b'#' {
                self.pos = match memchr_newline(&bytes[self.pos..]) {
                    Some(i) => self.pos + i + 1,
                    None => bytes.len(),
                };
            } else if b < 0x80 {
                return;
            } else {
                // Non-ASCII: whitespace only if the character says so (U+00A0 etc.).
                let c = self.source[self.pos..].chars().next().unwrap_or('\u{fffd}');
                if c.is_whitespace() {
                    self.pos += c.len_utf8();
                } else {
                    return;
                }
            }
        }
    }

    fn scan(&mut self) -> Option<Token<'a>> {
        self.skip_space_and_comments();
        let bytes = self.source.as_bytes();
        let start = self.pos;
        if start >= bytes.len() {
            return None;
        }
        let mut end = start;
        let mut equals: Option<usize> = None;
        while end < bytes.len() {
            let b = bytes[end];
            if b < 0x80 {
                if b.is_ascii_whitespace() || b == 0x0b || b == b'#' {
                    break;
                }
                if b == b'=' && equals.is_none() {
                    equals = Some(end);
                    if bytes.get(end + 1) == Some(&b'"') {
                        // A quoted value may contain spaces and `#`; it runs
                        // to the closing quote (or the end of the line).
                        let value_start = end + 2;
                        let rest = &bytes[value_start..];
                        let close = rest.iter().position(|&c| c == b'"' || c == b'\n');
                        end = match close {
                            Some(i) if rest[i] == b'"' => value_start + i + 1,
                            Some(i) => value_start + i,
                            None => bytes.len(),
                        };
                        continue;
                    }
                }
                end += 1;
            } else {
                let c = self.source[end..].chars().next().unwrap_or('\u{fffd}');
                if c.is_whitespace() {
                    break;
                }
                end += c.len_utf8();
            }
        }
        self.pos = end;
        let text = &self.source[start..end];
        let span = Span::new(start, end);
        let kind = match equals {
            Some(eq) if eq > start => {
                TokenKind::Attribute { key: &self.source[start..eq], value: &self.source[eq + 1..end] }
            }
            _ if is_plain_decimal(text.as_bytes()) || is_number(text) => TokenKind::Number(text),
            _ => TokenKind::Word(text),
        };
        Some(Token { kind, span })
    }
}

fn memchr_newline(bytes: &[u8]) -> Option<usize> {
    bytes.iter().position(|&b| b == b'\n')
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(src: &str) -> Vec<TokenKind<'_>> {
        let mut lexer = Lexer::new(src);
        std::iter::from_fn(|| lexer.next_token()).map(|t| t.kind).collect()
    }

    #[test]
    fn numbers_of_every_shape() {
        for text in ["-1", ".5", "2.", "1e-3", "+4", "-.5E+2", "0"] {
            assert!(is_number(text), "{text}");
        }
        for text in ["nan", "inf", "1e", "1.2.3", "--1", ".", "e5", "1,5"] {
            assert!(!is_number(text), "{text}");
        }
    }

    #[test]
    fn the_fast_path_agrees_with_the_grammar() {
        for text in ["0", "-12", "3.25", "7.", "-0.5", "", "-", ".5", "1e3", "1-2", "--1", "1.2.3", "+1"] {
            if is_plain_decimal(text.as_bytes()) {
                assert!(is_number(text), "{text}");
            }
        }
        assert!(is_plain_decimal(b"-0.125") && is_plain_decimal(b"42") && !is_plain_decimal(b".5"));
    }

    #[test]
    fn unicode_whitespace_and_comments_separate_tokens() {
        let src = "1\u{a0}2 # three 3\n4\u{2003}5\r\n";
        assert_eq!(
            kinds(src),
            vec![
                TokenKind::Number("1"),
                TokenKind::Number("2"),
                TokenKind::Number("4"),
                TokenKind::Number("5")
            ]
        );
    }

    #[test]
    fn attributes_with_quoted_values_keep_spaces() {
        let src = "1 texture=\"my file #2.png\" radius=0.5 x";
        assert_eq!(
            kinds(src),
            vec![
                TokenKind::Number("1"),
                TokenKind::Attribute { key: "texture", value: "\"my file #2.png\"" },
                TokenKind::Attribute { key: "radius", value: "0.5" },
                TokenKind::Word("x"),
            ]
        );
    }

    #[test]
    fn spans_cover_the_token_text() {
        let src = "  12.5\t# c\n  -3 ";
        let mut lexer = Lexer::new(src);
        let a = lexer.next_token().unwrap();
        let b = lexer.next_token().unwrap();
        assert_eq!(a.text(src), "12.5");
        assert_eq!(b.text(src), "-3");
        assert!(lexer.next_token().is_none());
    }
}
