//! Quoting user-supplied text in messages: [`excerpt`].

#[cfg(test)]
mod tests;

/// The most characters of user text a message quotes.
pub const EXCERPT_CHARS: usize = 80;

/// `text` as a message quotes it: control and invisible format characters
/// escaped (`\n`, `\t`, `\u{1b}`, `\u{202e}`), at most [`EXCERPT_CHARS`]
/// characters, and a longer text cut with an ellipsis and its total length
/// (`abc… (100000 characters)`).
/// Every message that echoes a name, a key, a value or a line the user
/// gave goes through it.
pub fn excerpt(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(4 * EXCERPT_CHARS) + 32);
    for (shown, (at, c)) in text.char_indices().enumerate() {
        if shown == EXCERPT_CHARS {
            let total = shown + text[at..].chars().count();
            out.push_str(&format!("… ({total} characters)"));
            return out;
        }
        if escaped(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Whether a message shows `c` escaped: control characters, and the
/// invisible format characters that reorder or hide text on a terminal
/// (zero-width and bidirectional marks and overrides).
fn escaped(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{200b}'..='\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{feff}')
}
